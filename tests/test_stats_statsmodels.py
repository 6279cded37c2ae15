"""Which statistics of analysis.stats come from statsmodels, and where Design-Expert differs (issue 28).

The first tests show that the ANOVA, coefficient and fit-statistic numbers are statsmodels' own
(computed here independently from a plain `sm.OLS` fit). Each later test names one place where
seedcal keeps its own code because Design-Expert's definition differs from statsmodels' or
statsmodels has no counterpart, and shows the difference on a data set.
"""
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import statsmodels.api as sm
import statsmodels.formula.api as smf
from scipy import stats
from statsmodels.stats.anova import anova_lm
from statsmodels.stats.outliers_influence import variance_inflation_factor
from statsmodels.tools.sm_exceptions import SingularMatrixWarning

from analysis.stats.anova import aliased_columns, partial_ss, sequential_ss
from analysis.stats.rsm import fit_response_surface
from doe.factors import Factor
from seedcal.data import load_table

HERE = Path(__file__).parent / "textbook"
T9 = [Factor("E", 0.01, 0.03), Factor("F", 0.3, 0.5), Factor("G", 0.01, 0.03)]


@pytest.fixture(scope="module")
def table9():
    return fit_response_surface(load_table("table9_bbd_angles"), "angle_deg", T9)


@pytest.fixture(scope="module")
def chemreact():
    d = pd.read_csv(HERE / "rsm_chemreact.csv", comment="#")
    return fit_response_surface(d, "Yield", [Factor("Time", 80, 90), Factor("Temp", 170, 180)], block="Block")


def rows(fit):
    return fit.anova.set_index("source")


def unit_rows(k, cols):
    R = np.zeros((len(cols), k))
    R[np.arange(len(cols)), cols] = 1.0
    return R


# --- taken from statsmodels ------------------------------------------------------------------------

def test_unblocked_anova_and_statistics_are_statsmodels(table9):
    f, t = table9, rows(table9)
    ols = sm.OLS(f.y, f.X).fit()  # independent fit of the same coded model matrix
    infl = ols.get_influence()
    assert t.loc["Residual", "ss"] == pytest.approx(ols.ssr, rel=1e-12) and t.loc["Residual", "df"] == ols.df_resid
    assert t.loc["Cor Total", "ss"] == pytest.approx(ols.centered_tss, rel=1e-12)
    assert t.loc["Model", "ss"] == pytest.approx(ols.ess, rel=1e-12) and t.loc["Model", "df"] == ols.df_model
    assert t.loc["Model", "f"] == pytest.approx(ols.fvalue, rel=1e-12)
    assert t.loc["Model", "p"] == pytest.approx(ols.f_pvalue, rel=1e-9)
    # partial (Type III) SS of a term = its f_test F x df x MS_Residual (here 1-df terms: t^2)
    for j, name in enumerate(f.columns[1:], start=1):
        ft = ols.f_test(unit_rows(len(ols.params), [j]))
        assert t.loc[name, "ss"] == pytest.approx(float(np.squeeze(ft.fvalue)) * ols.scale, rel=1e-10), name
        assert t.loc[name, "f"] == pytest.approx(ols.tvalues[j] ** 2, rel=1e-10), name
        assert t.loc[name, "p"] == pytest.approx(ols.pvalues[j], rel=1e-9), name
    # the public quadratic form is the same number
    assert partial_ss(ols.params, ols.normalized_cov_params, [1]) == pytest.approx(t.loc["E", "ss"], rel=1e-12)
    np.testing.assert_allclose(f.bse.to_numpy(dtype=float), ols.bse, rtol=1e-12)
    np.testing.assert_allclose(f.conf_int(0.1).to_numpy(dtype=float), ols.conf_int(0.1), rtol=1e-12)
    np.testing.assert_allclose(f.leverage, infl.hat_matrix_diag, rtol=1e-12)
    s = f.fit_statistics
    assert s["press"] == pytest.approx(infl.ess_press, rel=1e-12)
    assert s["std_dev"] == pytest.approx(np.sqrt(ols.scale), rel=1e-12)
    # unblocked, Design-Expert's R2 and adjusted R2 are statsmodels' (blocked they differ, below)
    assert s["r2"] == pytest.approx(ols.rsquared, rel=1e-12)
    assert s["adj_r2"] == pytest.approx(ols.rsquared_adj, rel=1e-12)
    vif = [variance_inflation_factor(f.X, j) for j in range(1, f.X.shape[1])]
    np.testing.assert_allclose(f.vif.iloc[1:].to_numpy(dtype=float), vif, rtol=1e-12)
    pred = f.predict_coded(f.coded[["E", "F", "G"]].iloc[:3])
    sf = ols.get_prediction(f.X[:3]).summary_frame(alpha=0.05)
    np.testing.assert_allclose(pred[["ci_low", "ci_high", "pi_low", "pi_high"]].to_numpy(dtype=float),
                               sf[["mean_ci_lower", "mean_ci_upper", "obs_ci_lower", "obs_ci_upper"]], rtol=1e-12)


def test_sequential_ss_are_anova_lm_of_nested_fits(table9):
    f = table9
    fits = [sm.OLS(f.y, f.X[:, :k]).fit() for k in range(1, f.X.shape[1] + 1)]
    ss_diff = anova_lm(*fits)["ss_diff"].to_numpy()[1:]
    groups = [[j] for j in range(1, f.X.shape[1])]
    np.testing.assert_allclose(sequential_ss(f.X, f.y, groups), ss_diff, rtol=1e-10)
    np.testing.assert_allclose(f.anova_table(1).table.set_index("source").loc[f.columns[1:], "ss"].astype(float),
                               ss_diff, rtol=1e-10)


# --- own code: Design-Expert differs, or statsmodels has nothing ------------------------------------

def test_type_i_p_uses_the_full_models_residual_df_not_anova_lm_pr(table9):
    """Type I p: Design-Expert tests each sequential MS against the full model's MS_Residual on the
    full model's residual df. statsmodels' anova_lm(*models) divides by the full model's scale but
    takes Pr(>F) on each step's own residual df, so its p-values are not Design-Expert's."""
    f = table9
    fits = [sm.OLS(f.y, f.X[:, :k]).fit() for k in range(1, f.X.shape[1] + 1)]
    lm = anova_lm(*fits).iloc[1:]
    t = f.anova_table(1).table.set_index("source").loc[f.columns[1:]]
    np.testing.assert_allclose(t["f"].astype(float), lm["F"], rtol=1e-10)  # the F agrees
    de_p = stats.f.sf(t["f"].astype(float), 1, f.df_resid)
    np.testing.assert_allclose(t["p"].astype(float), de_p, rtol=1e-10)
    # anova_lm's p for "E" (first step, 15 residual df there against the model's 7) is another number
    assert abs(lm["Pr(>F)"].iloc[0] - t["p"].iloc[0]) > 1e-3
    assert lm["Pr(>F)"].iloc[0] == pytest.approx(stats.f.sf(lm["F"].iloc[0], 1, fits[1].df_resid), rel=1e-10)


def test_partial_ss_are_coded_units_not_anova_lm_typ3_of_natural_formula(table9):
    """Design-Expert's partial SS are those of the coded model. statsmodels' anova_lm(typ=3) of the
    same quadratic written in natural units (the usual formula) gives other SS for the main
    effects (the intercept and linear columns change meaning when the squares are not centred);
    on the coded columns it agrees with seedcal."""
    d = load_table("table9_bbd_angles")
    quad = "angle_deg ~ E + F + G + E:F + E:G + F:G + I(E**2) + I(F**2) + I(G**2)"
    natural = anova_lm(smf.ols(quad, data=d).fit(), typ=3)
    coded = pd.DataFrame(table9.coded[["E", "F", "G"]].to_numpy(dtype=float), columns=["E", "F", "G"])
    coded["angle_deg"] = table9.y
    coded_tab = anova_lm(smf.ols(quad, data=coded).fit(), typ=3)
    t = rows(table9)
    assert coded_tab.loc["E", "sum_sq"] == pytest.approx(t.loc["E", "ss"], rel=1e-9)
    assert coded_tab.loc["I(F ** 2)", "sum_sq"] == pytest.approx(t.loc["F^2", "ss"], rel=1e-9)
    assert natural.loc["E", "sum_sq"] != pytest.approx(t.loc["E", "ss"], rel=1e-3)
    # the highest-order terms do not depend on the coding
    assert natural.loc["E:G", "sum_sq"] == pytest.approx(t.loc["E*G", "ss"], rel=1e-6)


def test_blocked_model_r2_and_f_leave_blocks_out_unlike_statsmodels(chemreact):
    """Blocked fit: Design-Expert's Model is the terms after the blocks. statsmodels' ess, fvalue,
    rsquared and rsquared_adj count the block column as model; the Model F is instead statsmodels'
    f_test of the model columns, and R2 / adjusted R2 / predicted R2 use Cor Total less Block."""
    f, t = chemreact, rows(chemreact)
    ols = f._ols  # exog: intercept, block, model columns
    model_cols = list(range(2, len(ols.params)))
    ft = ols.f_test(unit_rows(len(ols.params), model_cols))
    assert t.loc["Model", "ss"] == pytest.approx(ols.ess - t.loc["Block", "ss"], rel=1e-12)
    assert t.loc["Model", "f"] == pytest.approx(float(np.squeeze(ft.fvalue)), rel=1e-10)
    assert t.loc["Model", "f"] != pytest.approx(ols.fvalue, rel=1e-3)
    s = f.fit_statistics
    assert s["r2"] != pytest.approx(ols.rsquared, abs=1e-4)
    assert s["adj_r2"] != pytest.approx(ols.rsquared_adj, abs=1e-4)
    ss_tm = t.loc["Cor Total", "ss"] - t.loc["Block", "ss"]
    assert s["r2"] == pytest.approx(t.loc["Model", "ss"] / ss_tm, rel=1e-12)
    press = ols.get_influence().ess_press
    assert s["press"] == pytest.approx(press, rel=1e-12)
    assert s["pred_r2"] == pytest.approx(1 - press / ss_tm, rel=1e-12)
    assert s["pred_r2"] != pytest.approx(1 - press / ols.centered_tss, abs=1e-3)


def test_pred_r2_and_adequate_precision_have_no_statsmodels_counterpart(table9):
    """statsmodels has PRESS (OLSInfluence.ess_press) but neither predicted R2 nor adequate
    precision; both are computed by seedcal from statsmodels' pieces."""
    f = table9
    ols = sm.OLS(f.y, f.X).fit()
    names = {n.lower() for n in dir(ols)} | {n.lower() for n in dir(ols.get_influence())}
    assert not {n for n in names if "pred" in n and "rsq" in n}
    assert not {n for n in names if "adeq" in n or "precision" in n}
    s = f.fit_statistics
    assert s["pred_r2"] == pytest.approx(1 - ols.get_influence().ess_press / ols.centered_tss, rel=1e-12)
    # adequate precision: range of the fitted values over the mean prediction standard error
    # at the design points, sqrt(p MS_E / n) = sqrt(mean se_mean^2) (sum h_ii = p)
    se = ols.get_prediction(f.X).se_mean
    assert s["adeq_precision"] == pytest.approx(np.ptp(ols.fittedvalues) / np.sqrt(np.mean(se ** 2)), rel=1e-10)


def test_pure_error_needs_seedcals_design_points(table9):
    """statsmodels has no pure error / lack of fit of its own (it does not know which runs are
    replicates). Given the cell-means model that seedcal builds from the design points, the
    lack-of-fit test is statsmodels' nested comparison."""
    f, t = table9, rows(table9)
    ols = sm.OLS(f.y, f.X).fit()
    assert not [n for n in dir(ols) if "lack" in n.lower() or "pure" in n.lower()]
    d = pd.DataFrame({"y": f.y, "point": [str(k) for k in f.point_keys()]})
    cells = smf.ols("y ~ C(point)", data=d).fit()
    lof = anova_lm(ols, cells).iloc[1]
    assert (t.loc["Pure Error", "ss"], t.loc["Pure Error", "df"]) == (pytest.approx(cells.ssr, rel=1e-10),
                                                                     cells.df_resid)
    assert t.loc["Lack of Fit", "ss"] == pytest.approx(lof["ss_diff"], rel=1e-9)
    assert t.loc["Lack of Fit", "f"] == pytest.approx(lof["F"], rel=1e-9)
    assert t.loc["Lack of Fit", "p"] == pytest.approx(lof["Pr(>F)"], rel=1e-9)


def test_aliased_columns_are_named_statsmodels_only_counts_rank():
    """statsmodels fits an aliased model matrix by pseudo-inverse and reports its rank; Design-Expert
    (and seedcal) name the aliased columns, the later of each aliased set in model order."""
    X = np.column_stack([np.ones(6), [-1, 1, -1, 1, 0, 0], [1, 1, -1, -1, 0, 0], [-1, -1, 1, 1, 0, 0]])
    with pytest.warns(SingularMatrixWarning):  # a warning, no names
        ols = sm.OLS(np.arange(6.0), X).fit()
    assert ols.df_model + ols.k_constant == 3  # rank 3 of 4 columns, no column named
    assert aliased_columns(X) == [3]
