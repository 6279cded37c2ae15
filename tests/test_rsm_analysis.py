"""Fit summary, model reduction, diagnostics, Box-Cox, canonical and ridge analysis."""
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import statsmodels.api as sm
from scipy import stats

from analysis.stats.canonical import canonical_analysis, ridge_analysis
from analysis.stats.diagnostics import box_cox, diagnostics
from analysis.stats.fit_summary import fit_summary
from analysis.stats.reduction import backward_elimination, information_criteria, select_by_criterion
from analysis.stats.rsm import fit_response_surface
from doe.factors import Factor
from seedcal.data import load_table
from seedcal.errors import InputError
from seedcal.jsonio import dumps

HERE = Path(__file__).parent / "textbook"
T9 = [Factor("E", 0.01, 0.03), Factor("F", 0.3, 0.5), Factor("G", 0.01, 0.03)]


def printed(text: str):
    decimals = len(text.split(".")[1]) if "." in text else 0
    return pytest.approx(float(text), abs=0.5 * 10 ** -decimals + 1e-12)


@pytest.fixture(scope="module")
def montgomery():
    d = pd.read_csv(HERE / "montgomery_ex11_2_ccd.csv", comment="#")
    a = np.sqrt(2.0)  # the rotatable CCD's alpha (see test_rsm_textbook.py)
    frame = pd.DataFrame({"Time__coded": np.where(np.abs(d.x1) > 1.1, np.sign(d.x1) * a, d.x1),
                          "Temperature__coded": np.where(np.abs(d.x2) > 1.1, np.sign(d.x2) * a, d.x2),
                          "yield": d["yield"]})
    return fit_response_surface(frame, "yield", [Factor("Time", 80, 90), Factor("Temperature", 170, 180)])


@pytest.fixture(scope="module")
def table9():
    return fit_response_surface(load_table("table9_bbd_angles"), "angle_deg", T9)


# --- fit summary ---------------------------------------------------------------------------------

def test_fit_summary_montgomery(montgomery):
    s = fit_summary(montgomery)
    seq = s.sequential.set_index("source")
    # the sequential SS of linear, 2FI and quadratic add up to the quadratic Model SS, which
    # Montgomery prints as 28.25; the quadratic's lack of fit is the printed 0.28, 3 df, F 1.78, p 0.2897
    total = sum(seq.loc[k, "ss"] for k in ("Linear vs Mean", "2FI vs Linear", "Quadratic vs 2FI"))
    assert total == printed("28.25")
    lof = s.lack_of_fit.set_index("source")
    assert (lof.loc["Quadratic", "ss"], lof.loc["Quadratic", "df"]) == (printed("0.28"), 3)
    assert lof.loc["Quadratic", "f"] == printed("1.78") and lof.loc["Quadratic", "p"] == printed("0.2897")
    assert lof.loc["Pure Error", "df"] == 4
    # 9 distinct points cannot carry the 10 cubic coefficients: flagged, and only the estimable
    # cubic columns are fitted (the first aliased in term order are left out)
    assert seq.loc["Cubic vs Quadratic", "aliased"] and s.aliased_terms["cubic"]
    assert seq.loc["Cubic vs Quadratic", "df"] == 4 - len(s.aliased_terms["cubic"])
    assert s.suggested == "quadratic"
    # model-summary rows agree with a direct fit of each order
    for order, label in (("linear", "Linear"), ("2fi", "2FI"), ("quadratic", "Quadratic")):
        direct = montgomery.refit(order).fit_statistics
        row = s.model_summary.set_index("source").loc[label]
        for k in ("std_dev", "r2", "adj_r2", "pred_r2", "press"):
            assert row[k] == pytest.approx(direct[k], rel=1e-9), (order, k)
    assert "NaN" not in dumps(s.to_dict())


def test_fit_summary_sequential_f_uses_larger_model_residual(table9):
    s = fit_summary(table9)
    seq = s.sequential.set_index("source")
    lin = table9.refit("linear")
    # "Linear vs Mean" is the linear model's own Model F test
    assert seq.loc["Linear vs Mean", "f"] == pytest.approx(lin.anova.set_index("source").loc["Model", "f"], rel=1e-10)
    q = seq.loc["Quadratic vs 2FI"]
    assert q.f == pytest.approx(q.ms / table9.mse, rel=1e-10)
    # Table 9's design (BBD, 17 runs): cubic aliased, residual of the cubic = pure error (4 df)
    assert seq.loc["Cubic vs Quadratic", "aliased"] and seq.loc["Residual", "df"] == 4
    assert s.suggested == "quadratic"


# --- reduction -----------------------------------------------------------------------------------

def test_backward_elimination_table9(table9):
    r = backward_elimination(table9, alpha_out=0.1)
    # E*F then E^2 leave; G stays only because E*G, F*G and G^2 contain it
    assert [x["term"] for x in r.removed] == ["E*F", "E^2"]
    assert r.final_terms == ["Intercept", "E", "F", "G", "E*G", "F*G", "F^2", "G^2"]
    assert r.kept_for_hierarchy == ["G"]
    p = r.fit.anova.set_index("source")["p"]
    assert all(p[t] <= 0.1 for t in r.final_terms[1:] if t not in r.kept_for_hierarchy)
    for x in r.removed:
        assert x["p"] > 0.1
    # without hierarchy G goes too, leaving exactly the terms of the study's Equation (2)
    # (E, F, EG, FG, F^2, G^2): the study evidently reduced without hierarchy
    nh = backward_elimination(table9, alpha_out=0.1, hierarchy=False)
    assert nh.final_terms == ["Intercept", "E", "F", "E*G", "F*G", "F^2", "G^2"]
    assert any("not hierarchical" in n for n in nh.notes)


def test_information_criteria_match_statsmodels(table9):
    ols = sm.OLS(table9.y, table9.X).fit()
    ic = information_criteria(float(ols.ssr), int(ols.nobs), ols.X.shape[1] if hasattr(ols, "X") else table9.X.shape[1])
    assert ic["aic"] == pytest.approx(ols.aic, rel=1e-12)
    assert ic["bic"] == pytest.approx(ols.bic, rel=1e-12)
    k, n = table9.X.shape[1], table9.n_runs
    assert ic["aicc"] == pytest.approx(ols.aic + 2 * k * (k + 1) / (n - k - 1), rel=1e-12)


def test_select_by_criterion_is_exhaustive_minimum(table9):
    r = select_by_criterion(table9, "aicc")
    from analysis.stats.reduction import _criterion
    best = _criterion(r.fit, "aicc")
    # no hierarchical single-term deletion or addition (within the start model) does better
    for t in r.fit.terms[1:]:
        keep = [u for u in r.fit.terms[1:] if u != t]
        try:
            cand = table9.refit(keep)
        except InputError:
            continue
        from doe.terms import is_hierarchical
        if is_hierarchical(cand._terms):
            assert _criterion(cand, "aicc") >= best - 1e-9
    assert _criterion(table9, "aicc") >= best
    with pytest.raises(InputError):
        select_by_criterion(table9, "cp")


# --- diagnostics ---------------------------------------------------------------------------------

def test_diagnostics_match_statsmodels_influence(montgomery):
    d = diagnostics(montgomery).table
    inf = sm.OLS(montgomery.y, montgomery.X).fit().get_influence()  # independent implementation
    np.testing.assert_allclose(d["leverage"].astype(float), inf.hat_matrix_diag, rtol=1e-10)
    np.testing.assert_allclose(d["internally_studentized"].astype(float), inf.resid_studentized_internal, rtol=1e-10)
    np.testing.assert_allclose(d["externally_studentized"].astype(float), inf.resid_studentized_external, rtol=1e-10)
    np.testing.assert_allclose(d["cooks_distance"].astype(float), inf.cooks_distance[0], rtol=1e-10)
    np.testing.assert_allclose(d["dffits"].astype(float), inf.dffits[0], rtol=1e-10)
    # CCD leverages in closed form: factorial and axial points 0.625, centre points 1/5
    assert sorted(set(np.round(d["leverage"].astype(float), 12))) == [0.2, 0.625]
    assert d["run"].tolist() == list(range(1, 14))


def test_box_cox_matches_scipy_mle():
    # For the intercept-only model the Box-Cox profile likelihood is scipy's boxcox_normmax(mle)
    rng = np.random.default_rng(3)
    y = rng.lognormal(mean=1.0, sigma=0.5, size=40)
    fit = fit_response_surface(pd.DataFrame({"x": rng.uniform(-1, 1, 40), "y": y}), "y", [Factor("x", -1, 1)],
                               model="mean")
    bc = box_cox(fit)
    assert bc.lambda_best == pytest.approx(stats.boxcox_normmax(y, method="mle"), abs=1e-5)
    # interval: ln SS at its ends equals the threshold; lognormal data -> log recommended
    assert bc.ci_low < bc.lambda_best < bc.ci_high and not (bc.ci_low <= 1 <= bc.ci_high)
    assert bc.recommended == 0.0 and bc.recommended_name == "natural log"


def test_box_cox_interval_definition(table9):
    bc = box_cox(table9)
    df = table9.df_resid
    t = stats.t.ppf(0.975, df)
    assert bc.ln_ss_threshold == pytest.approx(bc.ln_ss_min + np.log(1 + t * t / df), rel=1e-12)
    if bc.ci_low is not None and bc.ci_low <= 1 <= (bc.ci_high or np.inf):
        assert bc.recommended == 1.0 and bc.recommended_name == "none"
    with pytest.raises(InputError):
        box_cox(fit_response_surface(pd.DataFrame({"x": [-1, 0, 1, 1], "y": [-1.0, 2, 3, 3.5]}), "y",
                                     [Factor("x", -1, 1)], model="linear"))


# --- canonical and ridge analysis ----------------------------------------------------------------

def test_canonical_montgomery(montgomery):
    c = canonical_analysis(montgomery)
    # Montgomery (2013), Example 11.2: stationary point x1 = 0.389, x2 = 0.306 (Time 86.95 min,
    # Temperature 176.53 degF), predicted yield 80.21; canonical form y = 80.21 - 0.9634 w1^2 - 1.4141 w2^2.
    # (reliawiki's transcription: maximum 80.21 at time 87 min, temperature 176.5 degF)
    assert c.stationary_coded["Time"] == printed("0.389") and c.stationary_coded["Temperature"] == printed("0.306")
    assert c.stationary_actual["Time"] == printed("86.95") and c.stationary_actual["Temperature"] == printed("176.53")
    assert c.predicted == printed("80.21")
    assert c.eigenvalues == [printed("-0.9634"), printed("-1.4141")]
    assert c.nature == "maximum" and not c.ridge and c.inside_design


def test_canonical_saddle_and_errors(table9):
    c = canonical_analysis(table9)
    lam = np.array(c.eigenvalues)
    assert c.nature == ("maximum" if np.all(lam < 0) else "minimum" if np.all(lam > 0) else "saddle")
    # eigen decomposition reproduces B
    B = c.eigenvectors.to_numpy() @ np.diag(lam) @ c.eigenvectors.to_numpy().T
    assert B[1, 2] == pytest.approx(table9.params_coded["F*G"] / 2)
    with pytest.raises(InputError):
        canonical_analysis(table9.refit("linear"))


def test_ridge_analysis_is_the_constrained_maximum(montgomery):
    r = ridge_analysis(montgomery, radii=[0.0, 0.25, 0.5, 1.0, 1.4])
    # brute force twin: maximum of the fitted surface over 20000 points on each circle
    theta = np.linspace(0, 2 * np.pi, 20000, endpoint=False)
    for _, row in r.iterrows():
        pts = pd.DataFrame({"Time": row.radius * np.cos(theta), "Temperature": row.radius * np.sin(theta)})
        best = montgomery.predict_coded(pts)["predicted"].max()
        assert row.predicted == pytest.approx(best, abs=1e-6)
        assert np.hypot(row["Time__coded"], row["Temperature__coded"]) == pytest.approx(row.radius, abs=1e-9)
    # the maximum on each circle grows toward, and never exceeds, the stationary (global) maximum
    top = canonical_analysis(montgomery).predicted
    assert r.predicted.iloc[1] < r.predicted.iloc[2] <= top + 1e-12 and r.predicted.iloc[3] < r.predicted.iloc[2]
    lo = ridge_analysis(montgomery, radii=[1.0], direction="min")
    assert lo.predicted.iloc[0] < r.predicted.iloc[3]
