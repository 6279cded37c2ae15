"""Categorical factors: Type III (partial) SS with sum-to-zero (effect) coding, against R.

Reference: the kidney data (2 x 3 factorial, Duration x Weight, response log(Days + 1)) and the
R results carried in statsmodels' tests (statsmodels/stats/tests/test_anova.py, classes
TestAnova3 and TestAnovaLM; R's car::Anova with contr.sum and anova() respectively).
"""
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from analysis.stats.rsm import fit_response_surface
from doe.factors import Factor

HERE = Path(__file__).parent / "textbook"
FACTORS = [Factor("Duration", kind="categorical", levels=("1", "2")),
           Factor("Weight", kind="categorical", levels=("1", "2", "3"))]


def kidney(drop_first=0):
    d = pd.read_csv(HERE / "kidney_days.csv", comment="#").iloc[drop_first:].reset_index(drop=True)
    d["log(Days+1)"] = np.log(d["Days"] + 1)  # a response name that is not an identifier
    return d[["Duration", "Weight", "log(Days+1)"]]


def table(fit):
    return fit.anova.set_index("source")


def test_type3_unbalanced_matches_r():
    # TestAnova3 (first three rows dropped: unbalanced, disproportionate):
    #   Sum_Sq  = [151.4065 (Intercept), 2.904723, 13.45718, 0.1905093, 27.60181]
    #   Df      = [1, 1, 2, 2, 51]
    #   F       = [279.7545, 5.367071, 12.43245, 0.1760025]
    #   PR(>F)  = [2.379855e-22, 0.02457384, 3.999431e-05, 0.8391231]
    fit = fit_response_surface(kidney(3), "log(Days+1)", FACTORS, model="2fi")
    t = table(fit)
    for src, ss, df, f, p in (("Duration", 2.904723, 1, 5.367071, 0.02457384),
                              ("Weight", 13.45718, 2, 12.43245, 3.999431e-05),
                              ("Duration*Weight", 0.1905093, 2, 0.1760025, 0.8391231)):
        assert t.loc[src, "ss"] == pytest.approx(ss, abs=1e-4)
        assert t.loc[src, "df"] == df
        assert t.loc[src, "f"] == pytest.approx(f, abs=1e-4)
        assert t.loc[src, "p"] == pytest.approx(p, rel=1e-5)
    assert t.loc["Residual", "ss"] == pytest.approx(27.60181, abs=1e-4) and t.loc["Residual", "df"] == 51
    # the Type III intercept SS, b0^2 / [(X'X)^-1]_00, is R's 151.4065 too (effect coding)
    b0 = fit.params_coded["Intercept"]
    assert b0 ** 2 / (fit.bse["Intercept"] ** 2 / fit.mse) == pytest.approx(151.4065, abs=1e-3)
    # one mean per cell: no lack-of-fit degrees of freedom, and a note says so
    assert "Lack of Fit" not in t.index and any("Lack of Fit" in n for n in fit.notes)


def test_type3_does_not_depend_on_level_order():
    # effect coding: relabelling the reference level leaves partial SS unchanged
    fac = [Factor("Duration", kind="categorical", levels=("2", "1")),
           Factor("Weight", kind="categorical", levels=("3", "1", "2"))]
    a = table(fit_response_surface(kidney(3), "log(Days+1)", FACTORS, model="2fi"))
    b = table(fit_response_surface(kidney(3), "log(Days+1)", fac, model="2fi"))
    np.testing.assert_allclose(a["ss"].astype(float), b["ss"].astype(float), rtol=1e-10)


def test_type1_balanced_matches_r():
    # TestAnovaLM (all 60 rows, sequential SS, R anova()):
    #   sum_sq = [2.339693, 16.97129, 0.6356584, 28.9892], Df = [1, 2, 2, 54]
    #   F = [4.358293, 15.80674, 0.5920404], PR(>F) = [0.0415617, 3.944502e-06, 0.5567479]
    fit = fit_response_surface(kidney(0), "log(Days+1)", FACTORS, model="2fi", ss_type=1)
    t = table(fit)
    for src, ss, f, p in (("Duration", 2.339693, 4.358293, 0.0415617), ("Weight", 16.97129, 15.80674, 3.944502e-06),
                          ("Duration*Weight", 0.6356584, 0.5920404, 0.5567479)):
        assert t.loc[src, "ss"] == pytest.approx(ss, abs=1e-4)
        assert t.loc[src, "f"] == pytest.approx(f, abs=1e-4)
        assert t.loc[src, "p"] == pytest.approx(p, rel=1e-5)
    assert t.loc["Residual", "ss"] == pytest.approx(28.9892, abs=1e-4) and t.loc["Residual", "df"] == 54
    # sequential SS add up to the Model row
    assert sum(t.loc[s, "ss"] for s in ("Duration", "Weight", "Duration*Weight")) == pytest.approx(t.loc["Model", "ss"])


def test_categorical_levels_detected_and_predicted():
    d = kidney(3)
    d["Weight"] = d["Weight"].map({1: "low", 2: "mid", 3: "high"})
    fit = fit_response_surface(d, "log(Days+1)", ["Duration", "Weight"], model="2fi")
    w = {f.name: f for f in fit.factors}["Weight"]
    assert w.kind == "categorical" and set(w.levels) == {"low", "mid", "high"}
    # a saturated cell-means model predicts each cell's mean
    cell = d[(d.Duration == 1) & (d.Weight == "mid")]["log(Days+1)"].mean()
    pred = fit.predict(pd.DataFrame({"Duration": [1], "Weight": ["mid"]}))
    assert pred["predicted"].iloc[0] == pytest.approx(cell, rel=1e-12)
