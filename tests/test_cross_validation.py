"""Cross-validated comparison (analysis.stats.cross_validation): the study's published predicted R2,
the closed-form expectation of the leave-one-out error of least squares, analytic functions
with noise, k-fold folds, failed folds and bad input."""
import json

import numpy as np
import pandas as pd
import pytest

from analysis.stats.cross_validation import cross_validate
from analysis.stats.rsm import fit_response_surface
from doe.factors import Factor
from seedcal.data import load_properties, load_table
from seedcal.errors import InputError
from seedcal.jsonio import dumps

STUDY = [Factor("E", 0.01, 0.03), Factor("F", 0.3, 0.5), Factor("G", 0.01, 0.03)]
XY = [Factor("x1", -1.0, 1.0), Factor("x2", -1.0, 1.0)]


def _table9_reconciled():
    t = load_table("table9_bbd_angles")
    rec = load_properties("table10_fit_statistics")["table9_reconstruction"]
    t.loc[t["run"] == rec["run"], "angle_deg"] = rec["angle_deg_reproducing_table10"]
    return t


def _quad(z):
    return 45.0 + 3.0 * z[:, 0] - 1.5 * z[:, 1] + 1.2 * z[:, 0] * z[:, 1] - 2.0 * z[:, 1] ** 2


def _ridge(z):
    # not a quadratic: a smooth step across the square (a regime change)
    return 40.0 + 4.0 * np.tanh(3.0 * (z[:, 0] + 0.5 * z[:, 1])) + 0.5 * z[:, 1]


def _lhs(n, seed):
    from scipy.stats import qmc
    return 2 * qmc.LatinHypercube(d=2, rng=seed).random(n) - 1


def test_loo_quadratic_reproduces_the_studys_predicted_r2():
    t = _table9_reconciled()
    cv = cross_validate(t, "angle_deg", STUDY, models=("quadratic", "reduced"))
    # study, section 4.3.3 (text after Table 10): Predicted R2 = 0.8815 (data/table10_fit_statistics.toml)
    published = load_properties("table10_fit_statistics")["pred_r2"]
    assert round(cv.metric("quadratic", "pred_r2"), 4) == published
    # the refitting LOO equals the hat-matrix PRESS of the fit itself
    fit = fit_response_surface(t, "angle_deg", STUDY)
    assert cv.metric("quadratic", "press") == pytest.approx(fit.fit_statistics["press"], rel=1e-9)
    assert cv.k == 17 and cv.best in ("quadratic", "reduced")
    assert cv.metric("reduced", "rmse") > 0


def test_table9_gp_beside_the_quadratics():
    t = load_table("table9_bbd_angles")  # as printed
    cv = cross_validate(t, "angle_deg", STUDY, gp_options={"n_restarts": 0})
    tab = cv.to_frame()
    assert list(tab["model"]) == ["quadratic", "reduced", "gp"]
    assert (tab["folds_failed"] == 0).all()
    # every held-out prediction is a number and the figures agree with them
    pred = cv.to_frame("predictions")
    e = pred["observed"] - pred["gp"].astype(float)
    assert cv.metric("gp", "rmse") == pytest.approx(float(np.sqrt(np.mean(e ** 2))), rel=1e-12)
    d = cv.to_dict()
    json.loads(dumps(d))
    assert set(d["models"]) == {"quadratic", "reduced", "gp"}
    assert "leave-one-out" in cv.summary()


def test_loo_error_of_a_true_quadratic_matches_its_expectation():
    # For least squares with a correct model, E[e_(i)^2] = sigma^2 / (1 - h_ii) exactly
    # (e_(i) = e_i / (1 - h_ii), Var e_i = sigma^2 (1 - h_ii)); averaged over noise draws.
    rng = np.random.default_rng(11)
    Z = _lhs(20, 3)
    sigma = 0.4
    base = pd.DataFrame({"x1": Z[:, 0], "x2": Z[:, 1]})
    lev = fit_response_surface(base.assign(y=_quad(Z) + rng.normal(0, sigma, 20)), "y", XY).leverage
    expected = sigma ** 2 * np.mean(1.0 / (1.0 - lev))
    mse = [cross_validate(base.assign(y=_quad(Z) + rng.normal(0, sigma, 20)), "y", XY,
                          models=("quadratic",)).metric("quadratic", "press") / 20 for _ in range(12)]
    # 12 draws x 20 runs: the mean of the MSEs is within ~20 % of its expectation
    assert np.mean(mse) == pytest.approx(expected, rel=0.25)


def test_analytic_functions_with_noise():
    rng = np.random.default_rng(12)
    Z = _lhs(18, 5)
    sigma = 0.3
    base = pd.DataFrame({"x1": Z[:, 0], "x2": Z[:, 1]})
    quad = cross_validate(base.assign(y=_quad(Z) + rng.normal(0, sigma, 18)), "y", XY,
                          models=("quadratic", "gp"), gp_options={"n_restarts": 0})
    # the quadratic is the true model: its LOO RMSE is about sigma; the GP is close behind
    assert quad.metric("quadratic", "rmse") < 2 * sigma
    assert quad.metric("gp", "rmse") < 2.5 * sigma
    ridge = cross_validate(base.assign(y=_ridge(Z) + rng.normal(0, sigma, 18)), "y", XY,
                           models=("quadratic", "gp"), gp_options={"n_restarts": 0})
    # a step the quadratic cannot follow: the GP predicts held-out runs better
    assert ridge.metric("gp", "rmse") < 0.7 * ridge.metric("quadratic", "rmse")
    assert ridge.best == "gp"


def test_kfold_keeps_replicates_together_and_reports_failed_folds():
    t = load_table("table9_bbd_angles")
    cv = cross_validate(t, "angle_deg", STUDY, models=("quadratic",), method="kfold", k=5, seed=0)
    pred = cv.to_frame("predictions")
    centre = (t["E"] == 0.02) & (t["F"] == 0.4) & (t["G"] == 0.02)
    assert pred.loc[centre.to_numpy(), "fold"].nunique() == 1  # the 5 centre runs share a fold
    assert cv.k == 5
    # holding out 3-4 of a Box-Behnken's 13 points leaves some quadratic terms aliased: absent, said why
    row = cv.to_frame().iloc[0]
    assert row["folds_failed"] > 0 and row["rmse"] is None and row["pred_r2"] is None
    assert any("could not be fitted" in n and "aliased" in n for n in cv.notes)
    assert cv.best is None
    json.loads(dumps(cv.to_dict()))  # None, not NaN
    with pytest.raises(InputError, match="folds for 13 distinct design points"):
        cross_validate(t, "angle_deg", STUDY, models=("quadratic",), method="kfold", k=14)


def test_bad_input():
    t = load_table("table9_bbd_angles")
    with pytest.raises(InputError, match="models"):
        cross_validate(t, "angle_deg", STUDY, models=("cubic",))
    with pytest.raises(InputError, match="method"):
        cross_validate(t, "angle_deg", STUDY, method="bootstrap")
    with pytest.raises(InputError, match="k: need"):
        cross_validate(t, "angle_deg", STUDY, method="kfold", k=1)
    with pytest.raises(InputError, match="constant"):
        cross_validate(t.assign(angle_deg=1.0), "angle_deg", STUDY)
    with pytest.raises(InputError, match="factors"):
        cross_validate(t, "angle_deg", [])
    with pytest.raises(InputError, match="no response column"):
        cross_validate(t, "angle", STUDY)


def test_cli_fit_surrogate_auto(tmp_path, capsys):
    from analysis.cli import main
    p = tmp_path / "t9.csv"
    load_table("table9_bbd_angles").to_csv(p, index=False)
    rc = main(["fit", str(p), "--response", "angle_deg", "--factor", "E=0.01:0.03", "--factor", "F=0.3:0.5",
               "--factor", "G=0.01:0.03", "--surrogate", "auto", "--restarts", "0", "--json"])
    out, err = capsys.readouterr()
    assert rc == 0 and out.count("\n") == 1
    d = json.loads(out, parse_constant=lambda c: pytest.fail(f"non-strict JSON constant {c}"))
    cv = d["cross_validation"]
    assert set(cv["models"]) == {"quadratic", "reduced", "gp"}
    best = min(cv["models"], key=lambda m: cv["models"][m]["rmse"])
    assert d["surrogate"] == best == cv["best"]
    assert any("chosen by leave-one-out" in n for n in d["notes"])
    rc = main(["fit", str(p), "--response", "angle_deg", "--surrogate", "auto", "--model", "linear"])
    assert rc == 2 and "--model" in capsys.readouterr().err


def test_choose_surrogate_is_what_the_cli_prints(tmp_path, capsys):
    """`seedcal fit --surrogate auto` is choose_surrogate() printed (the logic is in the API)."""
    from analysis import choose_surrogate
    from analysis.cli import main
    t = load_table("table9_bbd_angles")
    p = tmp_path / "t9.csv"
    t.to_csv(p, index=False)
    choice = choose_surrogate(t, "angle_deg", STUDY, gp_options={"n_restarts": 0})
    assert choice.chosen == choice.cross_validation.best
    assert choice.chosen == choice.to_frame().sort_values("rmse")["model"].iloc[0]
    assert main(["fit", str(p), "--response", "angle_deg", "--factor", "E=0.01:0.03", "--factor", "F=0.3:0.5",
                 "--factor", "G=0.01:0.03", "--surrogate", "auto", "--restarts", "0", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["cross_validation"]["best"] == choice.chosen
    assert d["notes"][-1] == choice.notes[-1] == f"surrogate chosen by leave-one-out RMSE: {choice.chosen}"
    assert choice.summary().startswith("Cross-validation (leave-one-out) of angle_deg, 17 runs")
    with pytest.raises(InputError, match="no response column"):
        choose_surrogate(t, "angle", STUDY)
