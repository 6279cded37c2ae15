"""The sequential design across fidelities (doe/multifidelity_campaign.py) on the synthetic law."""
import pandas as pd
import pytest

from analysis.calibration.adaptive import RenamedEvaluator
from analysis.stats.cokriging import multifidelity_surrogate
from analysis.evaluators.synthetic import SyntheticDrumEvaluator
from doe.campaign import campaign_status
from doe.factors import Factor
from doe.multifidelity_campaign import FidelityEvaluator, multifidelity_state, run_multifidelity_campaign
from seedcal.errors import InputError

COLUMN = {"E": "pairs.seed-304.rolling_friction", "F": "pairs.seed-seed.static_friction",
          "G": "pairs.seed-seed.rolling_friction"}
FACTORS = [Factor("E", 0.01, 0.05), Factor("F", 0.2, 0.6), Factor("G", 0.01, 0.05)]
COSTS = {"low": 47.0, "high": 1500.0}


def _evaluators(noise=0.0):
    high = SyntheticDrumEvaluator(noise)
    return {"low": RenamedEvaluator(high.with_fidelity("low"), COLUMN, {}), "high": RenamedEvaluator(high, COLUMN, {})}


def _run(directory, evaluators=None, **kw):
    opts = dict(costs=COSTS, budget_s=5400.0, fixed={"G": 0.01}, n_low_initial=6, n_candidates=64,
                min_information=0.0, max_runs=12)
    opts.update(kw)
    return run_multifidelity_campaign(directory, FACTORS, evaluators or _evaluators(), 38.6,
                                      multifidelity_surrogate(n_restarts=0), **opts)


class Interrupt(BaseException):
    """Stands for a kill: not an Exception, so the campaign does not record it as a failed run."""


class Stopping:
    """The synthetic law that stops the process at its `at`-th call (counted across instances)."""
    calls = 0

    def __init__(self, inner, at):
        self.inner, self.at = inner, at
        self.parameters, self.responses, self.config = inner.parameters, inner.responses, inner.config

    def __call__(self, params, seed):
        Stopping.calls += 1
        if Stopping.calls == self.at:
            raise Interrupt()
        return self.inner(params, seed)


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    return _run(tmp_path_factory.mktemp("mf") / "whole")


def test_design_respects_budget_and_nesting(uninterrupted):
    res = uninterrupted
    assert res.spent_s <= 5400.0 and res.stopped in ("budget", "max_runs")
    runs = res.runs
    assert (runs["G"] == 0.01).all()
    low = {tuple(r) for r in runs.loc[runs["fidelity"] == "low", ["E", "F"]].round(12).to_numpy()}
    high = [tuple(r) for r in runs.loc[runs["fidelity"] == "high", ["E", "F"]].round(12).to_numpy()]
    assert len(high) >= 3 and all(h in low for h in high)       # nested
    assert res.spent_s == pytest.approx(res.n_low * 47.0 + res.n_high * 1500.0)
    assert list(res.history["step"]) == list(range(len(res.history)))
    assert res.history["next_fidelity"].iloc[:-1].notna().all()
    assert multifidelity_state(res.campaign["directory"])["state"]["finished"]
    assert "Multi-fidelity design" in res.summary()
    assert res.to_dict()["n_high"] == res.n_high


def test_resume_after_a_kill_gives_the_uninterrupted_runs(tmp_path, uninterrupted):
    evs = _evaluators()
    Stopping.calls = 0
    killed = {"low": Stopping(evs["low"], 9), "high": Stopping(evs["high"], 9)}   # the 9th evaluation in all
    with pytest.raises(Interrupt):
        _run(tmp_path / "c", killed)
    status = campaign_status(tmp_path / "c")
    assert status.pending >= 1 and status.done == 8
    again = _run(tmp_path / "c", _evaluators())
    cols = ["run", "step", "fidelity", "E", "F", "seed", "angle_deg"]
    pd.testing.assert_frame_equal(again.runs[cols].reset_index(drop=True),
                                  uninterrupted.runs[cols].reset_index(drop=True), check_exact=True)
    assert again.campaign["resumed"] and again.campaign["evaluated"] == len(again.runs) - 8
    # a third call evaluates nothing: no finished run repeated
    third = _run(tmp_path / "c", _evaluators())
    assert third.campaign["evaluated"] == 0 and third.n_high == again.n_high


def test_resume_with_other_settings_is_refused(tmp_path):
    _run(tmp_path / "c", max_runs=10)
    with pytest.raises(InputError, match="this multi-fidelity campaign was started with budget_s = 5400"):
        _run(tmp_path / "c", max_runs=10, budget_s=6000.0)
    from doe.campaign import run_campaign       # a folder of another kind of campaign is refused
    run_campaign(pd.DataFrame({"E": [0.02], "F": [0.4], "G": [0.01]}), tmp_path / "plain", _evaluators()["high"], seed=0)
    with pytest.raises(InputError, match="not a multi-fidelity design: use another --dir"):
        _run(tmp_path / "plain")


def test_fidelity_is_chosen_by_information_per_cpu_second(tmp_path):
    # a high run tells at least what a low run at the same setting does; whether it is worth its
    # price decides: expensive -> low, nearly as cheap as low -> high
    cheap = _run(tmp_path / "cheap", costs={"low": 47.0, "high": 48.0}, budget_s=1e5, max_runs=11)
    dear = _run(tmp_path / "dear", costs={"low": 1.0, "high": 1500.0}, budget_s=1e5, max_runs=11)
    assert cheap.history["next_fidelity"].iloc[0] == "high"
    assert dear.history["next_fidelity"].iloc[0] == "low"


def test_failed_run_stops_the_design(tmp_path):
    class Broken:
        parameters = tuple(COLUMN)
        responses = ("angle_deg",)
        config = {"evaluator": "broken"}

        def __call__(self, params, seed):
            raise RuntimeError("no drum")
    res = _run(tmp_path / "b", {"low": _evaluators()["low"], "high": Broken()})
    assert res.stopped == "failed" and "no drum" in res.notes[0]


def test_fidelity_evaluator_dispatches():
    evs = _evaluators()
    fe = FidelityEvaluator(evs["low"], evs["high"])
    assert fe.parameters[-1] == "fidelity" and fe.parameter_kinds["fidelity"] == "categorical"
    p = {"E": 0.02, "F": 0.4, "G": 0.02}
    assert fe({**p, "fidelity": "high"}, 1)["angle_deg"] - fe({**p, "fidelity": "low"}, 1)["angle_deg"] \
        == pytest.approx(3.3)
    with pytest.raises(InputError, match="fidelity"):
        fe({**p, "fidelity": "mid"}, 1)
    assert fe.config["low"] != fe.config["high"]


def test_bad_settings_are_refused(tmp_path):
    with pytest.raises(InputError, match="cheaper"):
        _run(tmp_path / "x", costs={"low": 10.0, "high": 5.0})
    with pytest.raises(InputError, match="initial design"):
        _run(tmp_path / "x", budget_s=100.0)
    with pytest.raises(InputError, match="not known"):
        _run(tmp_path / "x", costs=None)


# ---------------------------------------------------------------------------------- the CLI
def test_cli_calibrate_multifidelity_runs_resumes_and_refuses_bad_input(tmp_path, capsys):
    import json

    from cli_util import run_cli
    argv = ["calibrate", "--design", "multifidelity", "--evaluator", "synthetic,cost_s=1500",
            "--fidelity-cost", "low=47", "--budget-cpu-h", "1.36", "--dir", tmp_path / "cal", "--json"]
    rc, out, err = run_cli(argv, capsys)
    assert rc == 0, err
    d = json.loads(out)
    assert d["design"] == "multifidelity" and d["provenance"]["seedcal_version"]
    assert d["evaluators"]["low"]["spec"] == "synthetic,fidelity=low" and d["evaluators"]["low"]["cpu_cost_s"] == 47
    assert d["multifidelity"]["spent_s"] <= 1.36 * 3600 and d["multifidelity"]["n_high"] <= 5
    assert set(d["chosen"]) == {"E", "F", "G"} and d["chosen"]["G"] == 0.01
    assert (tmp_path / "cal" / "calibration.json").is_file()
    page = (tmp_path / "cal" / "report.html").read_text()
    assert "Fidelities side by side" in page and "Next run by the design's criterion" in page
    assert "data:image/png;base64," in page and d["report"].endswith("report.html")
    rc, out2, _ = run_cli(argv, capsys)          # resumed: nothing evaluated again
    assert rc == 0 and json.loads(out2)["multifidelity"]["campaign"]["evaluated"] == 0
    for bad, msg in ((["--budget-cpu-h", "0"], "budget-cpu-h"), (["--fidelity-cost", "mid=3"], "levels"),
                     (["--budget-cpu-h", "0.1"], "initial design")):
        rc, _, err = run_cli(["calibrate", "--design", "multifidelity", "--evaluator", "synthetic,cost_s=1500",
                              "--fidelity-cost", "low=47", "--budget-cpu-h", "1.5", *bad, "--dir",
                              tmp_path / "bad"], capsys)
        assert rc == 2 and msg in err, (bad, err)
    rc, _, err = run_cli(["calibrate", "--design", "multifidelity", "--evaluator", "synthetic", "--dir",
                          tmp_path / "bad"], capsys)
    assert rc == 2 and "--budget-cpu-h" in err
    # its options with another design, and another design's with it, are refused, not ignored
    rc, _, err = run_cli(["calibrate", "--evaluator", "study", "--budget-cpu-h", "1", "--dir", tmp_path / "b2"], capsys)
    assert rc == 2 and "--budget-cpu-h: applies to --design multifidelity only" in err
    rc, _, err = run_cli(["calibrate", "--design", "multifidelity", "--budget", "9", "--evaluator", "synthetic",
                          "--dir", tmp_path / "b3"], capsys)
    assert rc == 2 and "--budget: applies to --design adaptive only" in err
    assert not (tmp_path / "b2").exists() and not (tmp_path / "b3").exists()
