"""`seedcal predict` (CI/PI at given points) and `seedcal optimize` (desirability goals), issue 29."""
import json

import numpy as np
import pandas as pd
import pytest

from analysis.stats.desirability import Goal, individual_desirability, optimize
from analysis.stats.rsm import fit_response_surface

from cli_util import run_cli as run

FACTORS = ["--factor", "E", "--factor", "F", "--factor", "G"]


@pytest.fixture(scope="module")
def fit(table9_fit):
    return table9_fit


def test_predict_is_the_api(table9_csv, fit, capsys):
    rc, out, err = run(["predict", table9_csv, "--response", "angle_deg", *FACTORS, "--at", "E=0.02,F=0.4,G=0.02",
                        "--at", "E=0.012,F=0.31,G=0.01", "--alpha", "0.1", "--json"], capsys)
    assert rc == 0, err
    d = json.loads(out)
    api = fit.predict(pd.DataFrame({"E": [0.02, 0.012], "F": [0.4, 0.31], "G": [0.02, 0.01]}), alpha=0.1)
    for row, (_, ref) in zip(d["points"], api.iterrows()):
        for k in ("predicted", "se_fit", "ci_low", "ci_high", "pi_low", "pi_high"):
            assert row[k] == pytest.approx(ref[k])
    # the centre prediction is the centre points' fitted mean, and the PI is wider than the CI
    assert d["points"][0]["pi_low"] < d["points"][0]["ci_low"] < d["points"][0]["predicted"]
    assert d["adequacy"]["adequate"] is True and "seedcal_version" in d["provenance"]


def test_predict_points_file_and_coded(table9_csv, fit, tmp_path, capsys):
    pts = tmp_path / "pts.csv"
    pd.DataFrame({"E": [0.0, 1.0], "F": [0.0, -1.0], "G": [0.0, 1.0]}).to_csv(pts, index=False)
    rc, out, err = run(["predict", table9_csv, "--response", "angle_deg", *FACTORS, "--points", pts, "--coded",
                        "--json"], capsys)
    assert rc == 0, err
    got = [p["predicted"] for p in json.loads(out)["points"]]
    ref = fit.predict(pd.DataFrame({"E": [0.02, 0.03], "F": [0.4, 0.3], "G": [0.02, 0.03]}))["predicted"]
    assert got == pytest.approx(ref.tolist())


@pytest.mark.parametrize("argv, fragment", [
    ([], "give the points with --at"),
    (["--at", "E=0.02,F=0.4"], "no value for factor 'G'"),
    (["--at", "E=0.02,E=0.03,F=0.4,G=0.02"], "'E' given twice"),
    (["--at", "E=0.02,F=0.4,G=0.02,H=1"], "'H' is not a factor"),
    (["--at", "E=0.02,F=x,G=0.02"], "column 'F'"),
])
def test_predict_bad_input(table9_csv, capsys, argv, fragment):
    rc, out, err = run(["predict", table9_csv, "--response", "angle_deg", *FACTORS, *argv], capsys)
    assert rc == 2 and out == "" and err.count("\n") == 1 and fragment in err


def test_optimize_target_meets_it_on_the_contour(table9_csv, fit, capsys):
    rc, out, err = run(["optimize", table9_csv, *FACTORS, "--goal", "angle_deg=target:38.6", "--fix", "G=0.01",
                        "--json"], capsys)
    assert rc == 0, err
    d = json.loads(out)
    best = d["solutions"][0]
    assert best["desirability"] == pytest.approx(1.0, abs=1e-6)
    pred = fit.predict(pd.DataFrame([{k: best[k] for k in ("E", "F", "G")}]))["predicted"].iloc[0]
    assert pred == pytest.approx(38.6, abs=0.01) and best["angle_deg"] == pytest.approx(pred)
    assert best["G"] == 0.01 and d["goals"][0]["low"] == 38.06  # observed range: Design-Expert's default limits


def test_optimize_maximize_and_minimize_reach_the_surface_extremes(fit):
    """On a grid of the design cube, no point beats the maximize (minimize) optimum."""
    grid = np.stack(np.meshgrid(*[np.linspace(-1, 1, 21)] * 3), -1).reshape(-1, 3)
    yg = fit.predict_coded(pd.DataFrame(grid, columns=["E", "F", "G"]))["predicted"].to_numpy()
    hi = optimize(fit, [Goal("angle_deg", "maximize", float(yg.min()), float(yg.max()) + 5)], seed=1)
    lo = optimize(fit, [Goal("angle_deg", "minimize", float(yg.min()) - 5, float(yg.max()))], seed=1)
    assert hi.best["angle_deg"] >= yg.max() - 1e-6
    assert lo.best["angle_deg"] <= yg.min() + 1e-6


def test_optimize_two_goals_with_importance(table9):
    """Two responses that pull apart: raising one goal's importance moves the optimum its way."""
    data = table9.assign(cost=100 * table9.F)  # a second response, rising with F as the angle does
    f1 = fit_response_surface(data, "angle_deg", ["E", "F", "G"])
    f2 = fit_response_surface(data, "cost", ["E", "F", "G"], model="linear")
    ga = Goal("angle_deg", "maximize", 38.06, 49.24)
    even = optimize([f1, f2], [ga, Goal("cost", "minimize", 30, 50)], seed=0)
    cheap = optimize([f1, f2], [ga, Goal("cost", "minimize", 30, 50, importance=5)], seed=0)
    costly = optimize([f1, f2], [ga, Goal("cost", "minimize", 30, 50, importance=1)], seed=0)
    assert costly.best["cost"] > even.best["cost"] > cheap.best["cost"]
    d = individual_desirability(np.array([even.best["cost"]]), Goal("cost", "minimize", 30, 50))[0]
    assert even.best["d_cost"] == pytest.approx(d)
    assert "Best: D =" in even.summary() and len(even.to_frame()) >= 1


@pytest.mark.parametrize("goal, fragment", [
    ("angle_deg=sideways", "unknown goal 'sideways'"),
    ("angle_deg=target", "needs its value"),
    ("angle_deg=maximize,importance=9", "importance must be 1..5"),
    ("angle_deg=maximize,colour=2", "KEY one of"),
    ("nosuch=maximize", "no response column 'nosuch'"),
])
def test_optimize_bad_goals(table9_csv, capsys, goal, fragment):
    rc, out, err = run(["optimize", table9_csv, *FACTORS, "--goal", goal], capsys)
    assert rc == 2 and out == "" and fragment in err
