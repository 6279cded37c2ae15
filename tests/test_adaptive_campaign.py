"""`seedcal run --design adaptive` (doe.adaptive_campaign): the sequential design run as a
campaign through the campaign store and executor.

References (none computed by seedcal): the analytic bowl y = x1^2 + x2^2 (+ noise), whose
target contour y = 0.5 is the circle of radius sqrt(0.5); the in-memory `adaptive_design` with
the same settings (the campaign must choose and record the same runs, bit for bit); and an
uninterrupted campaign (a campaign killed with SIGKILL at random moments and resumed must end
with the same runs and responses, bit for bit, each run committed once).
"""
import json
import math
import sqlite3

import numpy as np
import pandas as pd
import pytest
from cli_util import cli_process, kill_at_random_moments

from analysis.cli import main
from analysis.evaluators.registry import make_evaluator
from analysis.stats.gp import gp_surrogate
from doe.adaptive import adaptive_design
from doe.adaptive_campaign import run_adaptive_campaign
from doe.campaign import campaign_results, campaign_status
from doe.campaign_store import CampaignStore, store_path
from doe.factors import Factor
from seedcal.errors import InputError
from seedcal.jsonio import dumps

R = math.sqrt(0.5)   # the contour x1^2 + x2^2 = 0.5
XY = [Factor("x1", -1.0, 1.0), Factor("x2", -1.0, 1.0)]
# settings shared by the CLI runs below: GP without restarts and 256 candidates keep them fast
FAST = ["--restarts", "0", "--candidates", "256"]


def _strict(text):
    def bad(c):
        raise AssertionError(f"non-strict JSON constant {c}")
    return json.loads(text, parse_constant=bad)


@pytest.fixture
def bowl(tmp_path):
    """y = x1^2 + x2^2 over the coded box -1..1 as a `seedcal fit --json`-shaped surface."""
    p = tmp_path / "bowl.json"
    p.write_text(dumps({"response": "y",
                        "factors": {"x1": {"kind": "numeric", "low": -1.0, "high": 1.0},
                                    "x2": {"kind": "numeric", "low": -1.0, "high": 1.0}},
                        "coefficients": {"coded": {"Intercept": 0.0, "x1^2": 1.0, "x2^2": 1.0}}}))
    return p


def _adaptive_args(d, bowl, *extra, target="0.5", budget="18", batch="2", noise="0.01", delay=None):
    spec = f"surface:{bowl},noise={noise}" + (f",delay={delay}" if delay else "")
    return ["run", "--design", "adaptive", "--dir", str(d), "--factor", "x1=-1:1", "--factor", "x2=-1:1",
            "--target", target, "--evaluator", spec, "--budget", budget, "--batch", batch, "--tolerance", "0",
            "--seed", "5", *FAST, *extra]


def test_cli_adaptive_campaign_end_to_end(tmp_path, bowl, capsys):
    d = tmp_path / "c"
    assert main(_adaptive_args(d, bowl, "--json")) == 0
    out = _strict(capsys.readouterr().out)
    assert out["design"] == "adaptive" and out["stopped"] == "budget" and out["reachable"] is True
    assert out["n_runs"] == 18 and out["n_evaluations"] == 18 and out["campaign"]["resumed"] is False
    runs = pd.DataFrame(out["runs"])
    assert runs["run"].tolist() == list(range(1, 19))
    # the initial 7 (2 d + 3), then batches of 2 until the budget leaves room for 1
    assert runs.groupby("batch").size().tolist() == [7, 2, 2, 2, 2, 2, 1]

    # the same settings in memory choose the same runs and get the same responses, bit for bit
    ref = adaptive_design(XY, make_evaluator(f"surface:{bowl},noise=0.01"), 0.5, gp_surrogate(n_restarts=0),
                          batch_size=2, budget=18, tolerance=0.0, seed=5, n_candidates=256)
    for c in ("x1", "x2", "y", "seed"):
        assert [float(v).hex() for v in runs[c]] == [float(v).hex() for v in ref.runs[c]], c
    assert [h["band_fraction"] for h in out["history"]] == ref.history["band_fraction"].tolist()

    # contour accuracy: the adaptive runs sit on the circle (closed form) far nearer than the
    # space-filling start, and the final GP's contour (|mean - 0.5| < 0.02 on a grid) lies within
    # 0.05 of it; the band narrows
    r = np.hypot(runs["x1"], runs["x2"])
    d_init = np.median(np.abs(r[runs["batch"] == 0] - R))
    d_adapt = np.median(np.abs(r[runs["batch"] > 0] - R))
    assert d_adapt < 0.5 * d_init and d_adapt < 0.1
    g = np.stack(np.meshgrid(np.linspace(-1, 1, 81), np.linspace(-1, 1, 81)), -1).reshape(-1, 2)
    m, _ = ref.surrogate.predict(g)
    near = g[np.abs(m - 0.5) < 0.02]
    assert len(near) > 20 and np.max(np.abs(np.hypot(near[:, 0], near[:, 1]) - R)) < 0.05
    assert out["history"][-1]["band_fraction"] < 0.5 * out["history"][0]["band_fraction"]

    # status and results work on it
    assert main(["status", str(d), "--json"]) == 0
    st = _strict(capsys.readouterr().out)
    assert st["design"] == "adaptive" and (st["n_runs"], st["done"], st["pending"]) == (18, 18, 0)
    assert st["adaptive"]["state"]["stopped"] == "budget" and st["adaptive"]["state"]["finished"] is True
    assert st["adaptive"]["settings"]["budget"] == 18 and st["adaptive"]["settings"]["target"] == 0.5
    assert main(["status", str(d)]) == 0
    assert "finished (budget) after batch 6 with 18 runs" in capsys.readouterr().out
    assert main(["results", str(d), "--out", str(tmp_path / "r.csv")]) == 0
    capsys.readouterr()
    exported = pd.read_csv(tmp_path / "r.csv")
    assert exported.columns.tolist() == ["run", "batch", "point_type", "x1", "x2", "x1__coded", "x2__coded", "y"]
    assert [v.hex() for v in exported["y"]] == [float(v).hex() for v in runs["y"]]

    # rerunning the finished campaign evaluates nothing and replays the same design; the options
    # left out on a resume take the campaign's own values
    assert main(["run", "--design", "adaptive", "--dir", str(d), "--json"]) == 0
    again = _strict(capsys.readouterr().out)
    assert again["n_evaluations"] == 0 and again["campaign"]["resumed"] is True
    assert again["runs"] == out["runs"] and again["history"] == out["history"]


def test_resume_with_other_settings_or_mode_is_refused(tmp_path, bowl, capsys):
    d = tmp_path / "c"
    assert main(_adaptive_args(d, bowl, budget="9")) == 0
    capsys.readouterr()
    before = campaign_status(d).to_dict()
    for change, what in ((["--budget", "12"], "budget"), (["--target", "0.6"], "target"),
                         (["--batch", "3"], "batch_size"), (["--kernel", "rbf"], "surrogate"),
                         (["--fix", "x2=0.1"], "fixed"), (["--seed", "6"], "seed")):
        args = _adaptive_args(d, bowl, budget="9") + change
        assert main(args) == 2, change
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and "this adaptive campaign was started with" in err and what in err, err
    # another factor range: refused too
    args = _adaptive_args(d, bowl, budget="9")
    args[args.index("x1=-1:1")] = "x1=-1:0.5"
    assert main(args) == 2 and "factors" in capsys.readouterr().err
    # a plain plan on the adaptive folder, and an adaptive design on a plain campaign's folder
    plan = tmp_path / "plan.csv"
    pd.DataFrame({"x1": [0.0, 0.5], "x2": [0.1, 0.2]}).to_csv(plan, index=False)
    assert main(["run", str(plan), "--dir", str(d), "--evaluator", f"surface:{bowl},noise=0.01"]) == 2
    assert "holds an adaptive campaign" in capsys.readouterr().err
    p = tmp_path / "plain"
    assert main(["run", str(plan), "--dir", str(p), "--evaluator", f"surface:{bowl}"]) == 0
    capsys.readouterr()
    assert main(_adaptive_args(p, bowl, noise="0")) == 2
    assert "not an adaptive design" in capsys.readouterr().err
    # nothing recorded was changed by the refusals
    assert campaign_status(d).to_dict()["runs"] == before["runs"]
    # options that do not belong to the mode
    assert main(["run", str(plan), "--dir", str(tmp_path / "x"), "--evaluator", f"surface:{bowl}",
                 "--target", "0.5"]) == 2
    assert "--target: applies to --design adaptive only" in capsys.readouterr().err
    assert main(_adaptive_args(tmp_path / "y", bowl) + [str(plan)]) == 2
    assert "takes no PLAN.csv" in capsys.readouterr().err


def test_degenerate_inputs(tmp_path, bowl, capsys):
    # a budget smaller than the initial design
    assert main(_adaptive_args(tmp_path / "a", bowl, "--initial", "10", budget="8")) == 2
    err = capsys.readouterr().err
    assert "budget: 8 runs is less than the 10 runs of the initial plan" in err
    assert not store_path(tmp_path / "a").exists()   # refused before anything is recorded
    # an unreachable target: the bowl never exceeds 2 on the box; 5 is stated unreachable and no run
    # is spent beyond the initial plan
    assert main(_adaptive_args(tmp_path / "b", bowl, "--json", target="5")) == 0
    out = _strict(capsys.readouterr().out)
    assert out["reachable"] is False and out["stopped"] == "unreachable" and out["n_runs"] == 7
    assert any("unreachable" in n for n in out["notes"])
    # a factor fixed outside its range, a fixed factor that is not a factor, no factors at all
    assert main(_adaptive_args(tmp_path / "c", bowl, "--fix", "x2=3")) == 2
    assert "outside its range" in capsys.readouterr().err
    assert main(["run", "--design", "adaptive", "--dir", str(tmp_path / "d"), "--target", "0.5",
                 "--evaluator", f"surface:{bowl}"]) == 2
    assert "--factor NAME=LOW:HIGH is needed" in capsys.readouterr().err
    # an initial plan carrying the response: refused (the campaign evaluates what it records)
    init = tmp_path / "init.csv"
    pd.DataFrame({"x1": [0.0, 0.5, -0.5, 0.2], "x2": [0.1, 0.2, 0.3, -0.4], "y": [1, 2, 3, 4]}).to_csv(init, index=False)
    assert main(_adaptive_args(tmp_path / "e", bowl, "--initial", str(init))) == 2
    assert "drop the column" in capsys.readouterr().err


def test_initial_plan_and_failed_runs(tmp_path, bowl):
    """A given initial plan is batch 0; a failing run stops the design (stopped 'failed'), is kept,
    and is retried on request, after which the design goes on as if nothing had failed."""
    init = pd.DataFrame({"x1": [0.0, 0.5, -0.5, 0.9, -0.9], "x2": [0.1, 0.2, 0.3, -0.4, 0.8]})
    ev = make_evaluator(f"surface:{bowl},noise=0.01")

    class Flaky:
        """Fails on the first adaptive run while `fail` is set (module state, in-process only)."""

        parameters, responses, spec, config = ev.parameters, ev.responses, ev.spec, ev.config
        fail = True

        def __call__(self, params, seed):
            if Flaky.fail and not any(np.isclose(params["x1"], init["x1"])):
                raise RuntimeError("solver diverged")
            return ev(params, seed)

    kw = dict(initial=init, budget=9, batch_size=2, tolerance=0.0, seed=2, n_candidates=256)
    d = tmp_path / "f"
    r = run_adaptive_campaign(d, XY, Flaky(), 0.5, gp_surrogate(n_restarts=0), **kw)
    assert r.stopped == "failed" and r.reachable is None and r.n_runs == 5
    assert r.campaign["failed"] == 2 and any("retry_failed" in n for n in r.notes)
    assert "stopped: failed" in r.summary()
    dumps(r.to_dict())
    Flaky.fail = False
    r2 = run_adaptive_campaign(d, XY, Flaky(), 0.5, gp_surrogate(n_restarts=0), retry_failed=True, **kw)
    ref = run_adaptive_campaign(tmp_path / "ref", XY, ev, 0.5, gp_surrogate(n_restarts=0), **kw)
    assert r2.stopped == "budget" and r2.n_runs == 9 and r2.n_evaluations == 4
    pd.testing.assert_frame_equal(r2.runs, ref.runs, check_exact=True)
    assert r2.runs["point_type"].tolist()[:5] == ["initial"] * 5
    np.testing.assert_array_equal(r2.runs["x1"].to_numpy()[:5], init["x1"].to_numpy())


def test_store_append_keeps_recorded_runs_immutable(tmp_path, bowl):
    d = tmp_path / "s"
    run_adaptive_campaign(d, XY, make_evaluator(f"surface:{bowl}"), 0.5, gp_surrogate(n_restarts=0), budget=8,
                          tolerance=0.0, seed=1, n_candidates=64)
    with CampaignStore.open(d) as store:
        before = store.runs()
        row = {"run": 3, "plan_row": {"x1": 0.0}, "params": {"x1": 0.0, "x2": 0.0}, "seed": 1, "config_hash": "x"}
        with pytest.raises(InputError, match="already recorded"):
            store.append([{**row, "run": 9}, row])   # one new, one recorded: the whole batch is refused
        assert store.runs() == before and store.meta["n_runs"] == "8"
        with pytest.raises(ValueError):
            store.set_meta("campaign_seed", "3")


# ---------------------------------------------------------------------------------- kill -9

def test_sigkill_at_random_moments_then_resume_is_bitwise_identical(tmp_path, bowl, capsys):
    n = 20
    ref_dir = tmp_path / "ref"   # uninterrupted, in this process (the CLI's run is the same: test above)
    assert main(_adaptive_args(ref_dir, bowl, "--json", budget=str(n))) == 0
    ref_json = _strict(capsys.readouterr().out)

    d = tmp_path / "killed"
    # delay changes timing only, not the evaluator's config hash (the settings match the reference)
    args = _adaptive_args(d, bowl, "--json", budget=str(n), delay="0.03")
    # killed at a random moment: a run, a GP fit, an append
    mid = kill_at_random_moments(args, d, n, max_pause=0.3)
    assert mid >= 2, "the kills never landed inside the campaign: the test proves nothing"

    final = cli_process(*args)
    out, err = final.communicate(timeout=300)
    assert final.returncode == 0, err.decode()
    got = _strict(out.decode())
    con = sqlite3.connect(store_path(d))
    rows = con.execute("SELECT run, status, attempts FROM runs ORDER BY run").fetchall()
    con.close()
    assert [r[0] for r in rows] == list(range(1, n + 1))    # every run, exactly once
    assert {r[1] for r in rows} == {"done"} and {r[2] for r in rows} == {1}   # each committed once
    assert got["runs"] == ref_json["runs"]                  # the same points, seeds and responses
    assert got["history"] == ref_json["history"]
    a, b = campaign_results(d).frame, campaign_results(ref_dir).frame
    assert [v.hex() for v in a["y"]] == [v.hex() for v in b["y"]]
    pd.testing.assert_frame_equal(a, b, check_exact=True)


def test_worker_processes_give_the_same_campaign(tmp_path, bowl, capsys):
    # batches evaluated by 2 worker processes (the campaign executor's pool): the same runs and
    # responses as in-process evaluation, bit for bit
    one, two = tmp_path / "one", tmp_path / "two"
    assert main(_adaptive_args(one, bowl, "--json", budget="9")) == 0
    a = _strict(capsys.readouterr().out)
    assert main(_adaptive_args(two, bowl, "--json", "--workers", "2", budget="9")) == 0
    b = _strict(capsys.readouterr().out)
    assert a["runs"] == b["runs"] and a["history"] == b["history"] and b["n_runs"] == 9


def test_dask_cluster_gives_the_same_campaign(tmp_path, bowl, capsys):
    distributed = pytest.importorskip("distributed")
    assert main(_adaptive_args(tmp_path / "local", bowl, "--json", budget="9")) == 0
    a = _strict(capsys.readouterr().out)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        assert main(_adaptive_args(tmp_path / "dask", bowl, "--json", "--dask", cluster.scheduler_address,
                                   budget="9")) == 0
    b = _strict(capsys.readouterr().out)
    assert a["runs"] == b["runs"] and a["history"] == b["history"] and b["n_runs"] == 9


# -- factor names: the study's symbols or the evaluator's configuration keys -----------------------
def test_factor_names_map_to_the_evaluators_parameters_as_calibrate_maps_them(tmp_path, capsys):
    """`seedcal run --design adaptive` maps E, F, G to the DEM's keys the way `seedcal calibrate`
    does (one function); reference: the study's Table 8 (E: rolling friction seed-304, F: static
    friction seed-seed, G: rolling friction seed-seed) and, end to end, the synthetic drum law
    written out here from analysis/evaluators/synthetic.py's docstring."""
    from analysis.calibration.adaptive import RenamedEvaluator, evaluator_columns, evaluator_for_factors
    dem = make_evaluator("dem,preset=smoke")
    ev, col = evaluator_columns(["E", "pairs.seed-seed.static_friction", "G"], dem)
    assert col == {"E": "pairs.seed-304.rolling_friction", "pairs.seed-seed.static_friction":
                   "pairs.seed-seed.static_friction", "G": "pairs.seed-seed.rolling_friction"}
    # a key the DEM does not list is added; the keys no factor gives keep the preset's values
    ev, col = evaluator_columns(["pairs.seed-seed.restitution"], dem)
    assert col == {"pairs.seed-seed.restitution": "pairs.seed-seed.restitution"}
    assert "pairs.seed-seed.restitution" in ev.parameters
    wrapped = evaluator_for_factors(["E"], dem)
    assert isinstance(wrapped, RenamedEvaluator) and wrapped.parameters == ("E",) and wrapped.spec == dem.spec
    # an evaluator over exactly the names is used as it is (its campaigns keep their identity)
    study = make_evaluator("study")
    assert evaluator_for_factors(["E", "F", "G"], study) is study
    # unknown names and parameters no factor gives: one line naming them
    with pytest.raises(InputError, match=r"^--factor Q: evaluator dem,preset=smoke does not take it \(--set: "
                                         r"unknown key 'Q'\)"):
        evaluator_columns(["E", "Q"], dem)
    with pytest.raises(InputError, match="takes parameters E, F, G, not the free parameter Q"):
        evaluator_columns(["E", "F", "G", "Q"], study)
    with pytest.raises(InputError, match="needs parameter 'G', which no --factor gives"):
        evaluator_columns(["E", "F"], study)
    assert main(["run", "--design", "adaptive", "--dir", str(tmp_path / "q"), "--evaluator", "dem,preset=smoke",
                 "--factor", "Q=0:1", "--target", "38"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("seedcal run: --factor Q: evaluator dem,preset=smoke does not")
    # end to end: a short name and a key, run by the synthetic law (noise 0), which takes the keys
    d = tmp_path / "syn"
    assert main(["run", "--design", "adaptive", "--dir", str(d), "--evaluator", "synthetic", "--factor", "E=0.01:0.03",
                 "--factor", "pairs.seed-seed.static_friction=0.3:0.5", "--target", "37", "--budget", "8", *FAST,
                 "--json"]) == 0
    out = _strict(capsys.readouterr().out)
    runs = pd.DataFrame(out["runs"])
    assert len(runs) == 8 and list(out["free"]) == ["E", "pairs.seed-seed.static_friction"]
    # the law at 304, 10 r/min, 30 % with seed-seed rolling friction at its reference 0.02:
    # 37 + 150 (E - 0.02) + 20 (F - 0.4) [deg]
    law = 37 + 150 * (runs["E"] - 0.02) + 20 * (runs["pairs.seed-seed.static_friction"] - 0.4)
    np.testing.assert_allclose(runs["angle_deg"], law, rtol=0, atol=1e-12)


@pytest.mark.validate
def test_run_adaptive_on_the_dem_smoke_cut_short(tmp_path, capsys):
    """`seedcal run --design adaptive --evaluator dem` with E (a short name) and a configuration key
    held by --fix: 3 drum runs of 0.3 s turning (smoke preset, config TOML), each run's drum
    given the run's E as seed-304 rolling friction and 0.4 as seed-seed static friction."""
    cfg = tmp_path / "short.toml"
    cfg.write_text("[time]\nduration_s = 0.3\nfill_s = 0.2\n")
    d = tmp_path / "dem"
    argv = ["run", "--design", "adaptive", "--dir", str(d), "--evaluator", f"dem,preset=smoke,config={cfg}",
            "--factor", "E=0.01:0.03", "--factor", "pairs.seed-seed.static_friction=0.3:0.5",
            "--fix", "pairs.seed-seed.static_friction=0.4", "--target", "38.6", "--budget", "3", "--initial", "3",
            *FAST, "--json"]
    assert main(argv) == 0
    out = _strict(capsys.readouterr().out)
    # 0.3 s of turning leaves the bed far below 38.6 deg (measured 11.4, 10.1, 9.8 deg), so the GP
    # calls the target unreachable; either way the design ends after its 3 initial runs
    assert out["stopped"] in ("budget", "unreachable") and len(out["runs"]) == 3
    for r in out["runs"]:
        assert math.isfinite(r["angle_deg"]) and r["pairs.seed-seed.static_friction"] == 0.4
        res = json.loads((d / "runs" / f"run-{r['run']:05d}" / "result.json").read_text())
        pairs = res["params"]["config"]["pairs"]
        assert pairs["seed-304"]["rolling_friction"] == r["E"] and pairs["seed-seed"]["static_friction"] == 0.4
        assert res["params"]["config"]["time"]["duration_s"] == 0.3
    # resumed with nothing left: every run kept, none evaluated again
    assert main(argv) == 0
    assert _strict(capsys.readouterr().out)["n_evaluations"] == 0


def test_run_adaptive_design_resumes_with_the_stored_settings(tmp_path, bowl):
    """The API behind `seedcal run --design adaptive`: settings left out on a resume are the
    campaign's own (issue 28: that logic lived only in the CLI)."""
    from analysis.calibration.adaptive import RUN_ADAPTIVE_DEFAULTS, run_adaptive_design
    from doe.adaptive_campaign import stored_settings
    ev = make_evaluator(f"surface:{bowl},noise=0.01")
    factors = [Factor("x1", -1.0, 1.0), Factor("x2", -1.0, 1.0)]
    first = run_adaptive_design(tmp_path / "a", ev, factors=factors, target=0.5, budget=9, batch_size=2,
                                n_restarts=0, n_candidates=64, tolerance=0.0, seed=5)
    st = stored_settings(tmp_path / "a")
    assert st["budget"] == 9 and st["n_candidates"] == 64 and st["seed"] == 5
    assert RUN_ADAPTIVE_DEFAULTS["budget"] != 9 and first.n_evaluations == len(first.runs) == 9
    again = run_adaptive_design(tmp_path / "a", ev)      # factors, target, budget, seed: the stored ones
    assert again.n_evaluations == 0
    pd.testing.assert_frame_equal(again.runs, first.runs)
    with pytest.raises(InputError, match="--factor NAME=LOW:HIGH is needed"):
        run_adaptive_design(tmp_path / "b", ev, target=0.5)
    with pytest.raises(InputError, match="--target is needed"):
        run_adaptive_design(tmp_path / "b", ev, factors=factors)
