"""A Dask LocalCluster of worker PROCESSES (processes=True) gives the local campaign's results.

tests/test_campaign.py runs the cluster with processes=False (threads in this process, so the
evaluator is never pickled); here every run's evaluator crosses a process boundary (pickled
once, scattered to each worker), as it does on a real multi-machine cluster (issue 6: "A Dask
LocalCluster campaign gives the same results as the local one").
"""
import pickle

import pandas as pd
import pytest

from analysis.study import study_evaluator
from analysis.evaluators.registry import make_evaluator
from analysis.evaluators.synthetic import SyntheticDrumEvaluator
from doe.campaign import campaign_results, run_campaign
from seedcal import data
from seedcal.jsonio import dumps

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def cluster():
    # two single-threaded worker processes (the same thread count as a local campaign)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=40) as c:
        yield c


def _plan(tmp_path):
    """Table 9's 17 runs (E, F, G in natural units)."""
    p = tmp_path / "plan.csv"
    data.load_table("table9_bbd_angles").drop(columns=["angle_deg"]).to_csv(p, index=False)
    return p


def _fit_file(tmp_path):
    """The study's Equation (2) over Table 8's ranges as a `seedcal fit --json` object."""
    eq = data.load_properties("equation2")
    t8 = data.load_table("table8_bbd_factor_levels").set_index("factor")
    factors = {f: {"kind": "numeric", "low": float(t8.loc[f, "level_minus1"]),
                   "high": float(t8.loc[f, "level_plus1"]), "units": "", "levels": []} for f in "EFG"}
    p = tmp_path / "fit.json"
    p.write_text(dumps({"response": eq["response"], "factors": factors,
                        "coefficients": {"coded": dict(eq["coefficients"])}}))
    return p


@pytest.mark.parametrize("which", ["surface", "study"])
def test_process_cluster_gives_the_local_results(tmp_path, cluster, which):
    plan = _plan(tmp_path)
    # noisy evaluators: each run's noise comes from its own seed, so a worker that mixed up
    # seeds or runs would show here, not only a broken pickle
    ev = make_evaluator(f"surface:{_fit_file(tmp_path)},noise=0.4") if which == "surface" else study_evaluator()
    assert pickle.loads(pickle.dumps(ev)).config == ev.config
    run_campaign(plan, tmp_path / "local", ev, seed=8)
    r = run_campaign(plan, tmp_path / "dask", ev, seed=8, dask=cluster.scheduler_address)
    assert r.complete and r.evaluated == 17 and r.status.failed == 0
    local = campaign_results(tmp_path / "local").frame
    pd.testing.assert_frame_equal(campaign_results(tmp_path / "dask").frame, local, check_exact=True)
    # the runs really went to other processes: the client's pid is not a worker's
    import os
    with distributed.Client(cluster.scheduler_address) as client:
        pids = set(client.run(os.getpid).values())
    assert len(pids) == 2 and os.getpid() not in pids


def test_process_cluster_runs_the_synthetic_drum_at_a_condition(tmp_path, cluster):
    """The wall-aware synthetic evaluator (drum settings fixed) also survives the trip."""
    ev = SyntheticDrumEvaluator(noise_sd=0.3).with_settings({"drum.wall": "ABS", "drum.rpm": 15.0})
    plan = pd.DataFrame({"run": [1, 2, 3, 4], "pairs.seed-304.rolling_friction": [0.01, 0.02, 0.03, 0.02],
                         "pairs.seed-seed.static_friction": [0.3, 0.4, 0.5, 0.4],
                         "pairs.seed-seed.rolling_friction": [0.01, 0.02, 0.03, 0.02]})
    run_campaign(plan, tmp_path / "local", ev, seed=3)
    run_campaign(plan, tmp_path / "dask", ev, seed=3, dask=cluster.scheduler_address)
    pd.testing.assert_frame_equal(campaign_results(tmp_path / "dask").frame,
                                  campaign_results(tmp_path / "local").frame, check_exact=True)
