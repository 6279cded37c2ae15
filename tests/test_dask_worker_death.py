"""A Dask worker process that dies mid-run: the run is retried on another worker, from its
checkpoint in the run's folder, and nothing is lost or recorded twice (issue 31, item 4).

The worker is killed with SIGKILL by the evaluator itself, at a known run, so the test is
deterministic; a LocalCluster's nanny starts a fresh worker and the scheduler gives the lost
tasks to the live ones (its default allows 3 such losses per task before KilledWorker, which the
campaign records as a failed run to retry)."""
import os
import signal
from pathlib import Path

import pandas as pd
import pytest

from analysis.evaluators.synthetic import SyntheticDrumEvaluator
from doe.campaign import campaign_results, campaign_status, run_campaign

distributed = pytest.importorskip("distributed")

KEYS = ("pairs.seed-304.rolling_friction", "pairs.seed-seed.static_friction", "pairs.seed-seed.rolling_friction")


class Checkpointing:
    """The synthetic law in two halves with a checkpoint between them, like the DEM drum.

    Each attempt appends its worker's pid to ``attempts`` in the run's folder. The first
    attempt of run `die_at` writes the checkpoint (the first half's result) and then kills
    its own worker process (SIGKILL: no cleanup, as an out-of-memory kill or a lost machine);
    a later attempt that finds the checkpoint takes the first half from it.
    """

    uses_run_dir = True
    resume_files = ("checkpoint.txt",)
    responses = ("angle_deg",)
    parameters = KEYS

    def __init__(self, die_at: int):
        self.die_at = die_at
        self.law = SyntheticDrumEvaluator(noise_sd=0.3)
        self.config = {"evaluator": "checkpointing synthetic", "law": self.law.config}

    def __call__(self, params, seed, run_dir):
        d = Path(run_dir)
        with open(d / "attempts", "a") as fh:
            fh.write(f"{os.getpid()}\n")
        ck = d / "checkpoint.txt"
        if ck.exists():
            first = float(ck.read_text())
            (d / "resumed_from_checkpoint").write_text("yes")
        else:
            first = 0.5 * self.law(params, seed)["angle_deg"]
            ck.write_text(repr(first))
            if params[KEYS[0]] == self.die_at * 0.001 and len((d / "attempts").read_text().split()) == 1:
                os.kill(os.getpid(), signal.SIGKILL)
        return {"angle_deg": first + 0.5 * self.law(params, seed)["angle_deg"]}


def _plan(n=6):
    return pd.DataFrame({"run": range(1, n + 1), KEYS[0]: [0.001 * (r + 10) for r in range(1, n + 1)],
                         KEYS[1]: 0.4, KEYS[2]: 0.02})


def test_killed_worker_run_is_retried_elsewhere_from_its_checkpoint(tmp_path):
    plan = _plan()
    ev = Checkpointing(die_at=13)          # run 3 (E = 0.013) kills its worker once
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=50) as cluster:
        r = run_campaign(plan, tmp_path / "dask", ev, seed=5, dask=cluster.scheduler_address)
    errors = [(s["run"], s["status"], s.get("error")) for s in campaign_status(tmp_path / "dask").runs
              if s["status"] != "done"]
    assert r.complete and r.evaluated == 6 and r.status.failed == 0, errors
    attempts = (tmp_path / "dask" / "runs" / "run-00003" / "attempts").read_text().split()
    assert len(attempts) == 2 and attempts[0] != attempts[1]          # killed, then another worker
    assert (tmp_path / "dask" / "runs" / "run-00003" / "resumed_from_checkpoint").is_file()
    # a run that had finished on the dead worker but whose result was not fetched yet is
    # computed again (Dask keeps results on the worker until the client gathers them); the store
    # records each run once all the same
    for run in (1, 2, 4, 5, 6):
        assert 1 <= len((tmp_path / "dask" / "runs" / f"run-{run:05d}" / "attempts").read_text().split()) <= 2
    # nothing lost, nothing twice: one committed record per run, the uninterrupted campaign's values
    status = campaign_status(tmp_path / "dask")
    assert [s["run"] for s in status.runs] == [1, 2, 3, 4, 5, 6]
    assert all(s["status"] == "done" and s["attempts"] == 1 for s in status.runs)
    run_campaign(plan, tmp_path / "local", Checkpointing(die_at=-1), seed=5)
    pd.testing.assert_frame_equal(campaign_results(tmp_path / "dask").frame,
                                  campaign_results(tmp_path / "local").frame, check_exact=True)


def test_multifidelity_design_on_a_process_cluster_gives_the_local_runs(tmp_path):
    from analysis.calibration.adaptive import RenamedEvaluator
    from analysis.stats.cokriging import multifidelity_surrogate
    from doe.factors import Factor
    from doe.multifidelity_campaign import run_multifidelity_campaign
    column = {"E": KEYS[0], "F": KEYS[1], "G": KEYS[2]}
    high = SyntheticDrumEvaluator(noise_sd=0.3)
    evs = {"low": RenamedEvaluator(high.with_fidelity("low"), column, {}), "high": RenamedEvaluator(high, column, {})}
    factors = [Factor("E", 0.01, 0.05), Factor("F", 0.2, 0.6), Factor("G", 0.01, 0.05)]
    opts = dict(costs={"low": 47.0, "high": 1500.0}, budget_s=5000.0, fixed={"G": 0.01}, n_low_initial=6,
                n_candidates=64, max_runs=11)
    local = run_multifidelity_campaign(tmp_path / "local", factors, evs, 38.6, multifidelity_surrogate(n_restarts=0),
                                       **opts)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=50) as cluster:
        remote = run_multifidelity_campaign(tmp_path / "dask", factors, evs, 38.6,
                                            multifidelity_surrogate(n_restarts=0), dask=cluster.scheduler_address,
                                            **opts)
    cols = ["run", "step", "fidelity", "E", "F", "seed", "angle_deg"]
    pd.testing.assert_frame_equal(remote.runs[cols], local.runs[cols], check_exact=True)
    assert remote.n_high >= 3 and remote.campaign["evaluated"] == len(remote.runs)
