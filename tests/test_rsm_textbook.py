"""Response-surface fits against textbook data sets with published ANOVA, lack of fit and equations.

Each reference number is the published one, with its source beside the assert; the tolerance is
half a unit in the last printed digit (the printed precision), one tolerance per quantity.
"""
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from analysis.stats.rsm import fit_response_surface
from doe.factors import Factor

HERE = Path(__file__).parent / "textbook"


def printed(text: str):
    """pytest.approx at the precision `text` was printed with (half a unit in its last digit)."""
    decimals = len(text.split(".")[1]) if "." in text else 0
    return pytest.approx(float(text), abs=0.5 * 10 ** -decimals + 1e-12)


def row(fit, source):
    r = fit.anova[fit.anova["source"] == source]
    assert len(r) == 1, f"no single ANOVA row {source!r}"
    return r.iloc[0]


# --- Montgomery, Design and Analysis of Experiments, Example 11.2 (CCD, 13 runs) ----------------

@pytest.fixture(scope="module")
def montgomery():
    d = pd.read_csv(HERE / "montgomery_ex11_2_ccd.csv", comment="#")
    # The book's design is the rotatable CCD, alpha = sqrt(2), printed as 1.414 (92.07 / 77.93);
    # Design-Expert analysed the exact design, so the coded columns (the master copy) carry sqrt(2).
    alpha = np.sqrt(2.0)
    frame = pd.DataFrame({
        "Time__coded": np.where(np.abs(d.x1) > 1.1, np.sign(d.x1) * alpha, d.x1),
        "Temperature__coded": np.where(np.abs(d.x2) > 1.1, np.sign(d.x2) * alpha, d.x2),
        "yield": d["yield"],
    })
    factors = [Factor("Time", 80, 90, units="min"), Factor("Temperature", 170, 180, units="degF")]
    return fit_response_surface(frame, "yield", factors, model="quadratic")


def test_montgomery_anova(montgomery):
    f = montgomery
    # Montgomery (2013), Example 11.2, Design-Expert ANOVA (partial SS), as transcribed on
    # reliawiki.org "Central Composite Response Surface Method":
    # Model 28.25 5 5.65 79.85 <0.0001 | A 7.92 1 111.93 | B 2.12 1 30.01 0.0009 |
    # A^2 13.18 186.22 | B^2 6.97 98.56 | AB 0.25 3.53 0.1022 | Residual 0.50 7 0.071 |
    # Lack of Fit 0.28 3 0.094 1.78 0.2897 | Pure Error 0.21 4 0.053 | Total 28.74 12
    m = row(f, "Model")
    assert m.ss == printed("28.25") and m.df == 5 and m.f == printed("79.85") and m.p < 1e-4
    for src, ss, fv in (("Time", "7.92", "111.93"), ("Temperature", "2.12", "30.01"), ("Time^2", "13.18", "186.22"),
                        ("Temperature^2", "6.97", "98.56"), ("Time*Temperature", "0.25", "3.53")):
        r = row(f, src)
        assert r.ss == printed(ss), src
        assert r.f == printed(fv), src
    assert row(f, "Temperature").p == printed("0.0009")
    assert row(f, "Time*Temperature").p == printed("0.1022")
    r = row(f, "Residual")
    assert (r.ss, r.df, r.ms) == (printed("0.50"), 7, printed("0.071"))
    lof = row(f, "Lack of Fit")
    assert (lof.ss, lof.df, lof.ms, lof.f, lof.p) == (printed("0.28"), 3, printed("0.094"), printed("1.78"),
                                                      printed("0.2897"))
    pe = row(f, "Pure Error")
    assert (pe.ss, pe.df, pe.ms) == (printed("0.21"), 4, printed("0.053"))
    assert row(f, "Cor Total").ss == printed("28.74") and row(f, "Cor Total").df == 12


def test_montgomery_equations_and_statistics(montgomery):
    f = montgomery
    # Actual-unit equation printed with the ANOVA (reliawiki transcription of the book):
    # Yield = -1430.52285 + 7.80749 time + 13.27053 temp - 0.05505 time^2 - 0.04005 temp^2 + 0.01 time*temp
    a = f.params_actual
    assert a["Intercept"] == printed("-1430.52285")
    assert a["Time"] == printed("7.80749")
    assert a["Temperature"] == printed("13.27053")
    assert a["Time^2"] == printed("-0.05505")
    assert a["Temperature^2"] == printed("-0.04005")
    assert a["Time*Temperature"] == printed("0.01")
    # coded equation (Montgomery 2013, eq. after Table 11.7): 79.94 + 0.99 x1 + 0.52 x2 - 1.38 x1^2 - 1.00 x2^2 + 0.25 x1x2
    c = f.params_coded
    for name, txt in (("Intercept", "79.94"), ("Time", "0.99"), ("Temperature", "0.52"), ("Time^2", "-1.38"),
                      ("Temperature^2", "-1.00"), ("Time*Temperature", "0.25")):
        assert c[name] == pytest.approx(float(txt), abs=0.0051), name
    # The fit-statistics block of this example is not in the transcription cited above, so it is
    # not asserted here; Problem 11.1 below checks every statistic against a printed output.
    # What the printed ANOVA does fix: Std. Dev. = sqrt(MS_Residual 0.071) and R2 = 28.25 / 28.74.
    s = f.fit_statistics
    assert s["std_dev"] == pytest.approx(np.sqrt(0.071), abs=0.5 * 0.001 / (2 * np.sqrt(0.071)))
    assert s["r2"] == pytest.approx(28.25 / 28.74, abs=0.0003)  # rounding of both printed sums


def test_press_is_leave_one_out(montgomery):
    # PRESS = sum (e_i / (1 - h_ii))^2 is the sum of squared leave-one-out prediction errors; check
    # the closed form against brute-force refits without each run (an identity, not a reference).
    f = montgomery
    X, y = f.X, f.y
    errs = []
    for i in range(len(y)):
        keep = np.arange(len(y)) != i
        b, *_ = np.linalg.lstsq(X[keep], y[keep], rcond=None)
        errs.append(y[i] - X[i] @ b)
    press = float(np.sum(np.square(errs)))
    assert f.fit_statistics["press"] == pytest.approx(press, rel=1e-10)
    ss = row(f, "Model").ss + row(f, "Residual").ss
    assert f.fit_statistics["pred_r2"] == pytest.approx(1 - press / ss, rel=1e-12)


def test_montgomery_natural_units_same_surface():
    # Coding from the printed natural values (92.07 = 85 + 5 * 1.414) moves the axial points to
    # +/-1.414 instead of sqrt(2): the ANOVA shifts in the third digit (F 79.67, not 79.85). This is
    # why DESIGN.md makes the coded design the master copy.
    d = pd.read_csv(HERE / "montgomery_ex11_2_ccd.csv", comment="#")
    f = fit_response_surface(d[["Time", "Temperature", "yield"]], "yield",
                             [Factor("Time", 80, 90), Factor("Temperature", 170, 180)])
    assert row(f, "Model").f == pytest.approx(79.67, abs=0.01)
    assert row(f, "Model").f != printed("79.85")


# --- Myers & Montgomery, Response Surface Methodology, Example 7.5 (Box-Behnken, 15 runs) -------

@pytest.fixture(scope="module")
def myers():
    d = pd.read_csv(HERE / "myers_montgomery_ex7_5_bbd.csv", comment="#")
    factors = [Factor("A", 150, 200), Factor("B", 5, 10), Factor("C", 15, 25)]
    frame = d.rename(columns={"A": "A__coded", "B": "B__coded", "C": "C__coded"})
    return fit_response_surface(frame, "y", factors)


def test_myers_bbd_anova(myers):
    f = myers
    # Myers & Montgomery (2002), Example 7.5, ANOVA (partial SS), as transcribed on reliawiki.org
    # "Box Behnken RSM":
    # Model 882.48 9 98.05 9.57 0.0114 | A 8 0.78 0.4174 | B 55.12 5.38 0.0681 | C 45.13 4.40 0.09 |
    # A^2 200.83 19.59 0.0069 | B^2 12.98 1.27 0.3115 | C^2 48.52 4.73 0.0816 | AB 16.00 1.56 0.2668 |
    # AC 484.00 47.22 0.001 | BC 12.25 1.22 0.3241 | Residual 51.25 5 10.25 |
    # Lack of Fit 33.25 3 11.08 1.23 0.4774 | Pure error 18 2 9.00 | Cor total 933.73 14
    m = row(f, "Model")
    assert (m.ss, m.df, m.ms, m.f, m.p) == (printed("882.48"), 9, printed("98.05"), printed("9.57"),
                                            printed("0.0114"))
    table = {"A": ("8", "0.78", "0.4174"), "B": ("55.12", "5.38", "0.0681"), "C": ("45.13", "4.40", "0.09"),
             "A^2": ("200.83", "19.59", "0.0069"), "B^2": ("12.98", "1.27", "0.3115"),
             "C^2": ("48.52", "4.73", "0.0816"), "A*B": ("16.00", "1.56", "0.2668"),
             "A*C": ("484.00", "47.22", "0.001")}
    for src, (ss, fv, p) in table.items():
        r = row(f, src)
        assert r.ss == printed(ss) and r.f == printed(fv) and r.p == printed(p), src
    # BC: SS 12.25 and p 0.3241 match; the printed F 1.22 does not: 12.25 / 10.25 = 1.195, and
    # p = 0.3241 is the p of F = 1.195 on (1, 5) df, so 1.22 is a misprint (F 1.20 at 2 decimals).
    bc = row(f, "B*C")
    assert bc.ss == printed("12.25") and bc.p == printed("0.3241")
    assert bc.f == pytest.approx(12.25 / 10.25, rel=1e-12) and bc.f != printed("1.22")
    r = row(f, "Residual")
    assert (r.ss, r.df, r.ms) == (printed("51.25"), 5, printed("10.25"))
    lof = row(f, "Lack of Fit")
    assert (lof.ss, lof.df, lof.ms, lof.f, lof.p) == (printed("33.25"), 3, printed("11.08"),
                                                      printed("1.23"), printed("0.4774"))
    pe = row(f, "Pure Error")
    assert (pe.ss, pe.df, pe.ms) == (printed("18"), 2, printed("9.00"))
    assert row(f, "Cor Total").ss == printed("933.73") and row(f, "Cor Total").df == 14


def test_myers_actual_equation_is_exact_expansion(myers):
    # The actual-unit polynomial must give the coded one's predictions everywhere (exact algebra).
    f = myers
    rng = np.random.default_rng(7)
    pts = pd.DataFrame({"A": rng.uniform(150, 200, 20), "B": rng.uniform(5, 10, 20), "C": rng.uniform(15, 25, 20)})
    pred = f.predict(pts)["predicted"].to_numpy()
    a = f.params_actual
    A, B, C = pts.A.to_numpy(), pts.B.to_numpy(), pts.C.to_numpy()
    manual = (a["Intercept"] + a["A"] * A + a["B"] * B + a["C"] * C + a["A*B"] * A * B + a["A*C"] * A * C
              + a["B*C"] * B * C + a["A^2"] * A ** 2 + a["B^2"] * B ** 2 + a["C^2"] * C ** 2)
    np.testing.assert_allclose(manual, pred, rtol=1e-10)


# --- Montgomery (2017), Problem 11.1: 2^2 factorial + 4 centre points, first-order model ----------

def test_montgomery_p11_1_fit_statistics():
    # Design-Expert's "Curvature" row for a factorial with centre points is the 1-df contrast of the
    # centre points against the factorial points, entered before the model terms and kept out of
    # R2, as a block is; seedcal has no curvature row, so it is reproduced as a two-level block
    # (centre / factorial). The block coding (sum-to-zero) moves the intercept, so only the slopes
    # and the statistics are compared.
    d = pd.read_csv(HERE / "montgomery_p11_1_purity.csv", comment="#")
    d["centre"] = np.where(d.Temperature == -220, "centre", "factorial")
    f = fit_response_surface(d, "purity", [Factor("Temperature", -225, -215), Factor("Pressure_ratio", 1.1, 1.3)],
                             model="linear", block="centre")
    # Solutions manual, Problem 11.1, "ANOVA for Selected Factorial Model [Partial sum of squares]":
    # Model 3.14 2 1.57 26.17 0.0050 | A 2.89 48.17 0.0023 | B 0.25 4.17 0.1108 | Curvature 0.080 1 |
    # Residual 0.24 4 0.060 | Lack of Fit 0.040 1 0.040 0.60 0.4950 | Pure Error 0.20 3 0.067 | Cor Total 3.46 7
    m = row(f, "Model")
    assert (m.ss, m.df, m.ms, m.f, m.p) == (printed("3.14"), 2, printed("1.57"), printed("26.17"), printed("0.0050"))
    a, b = row(f, "Temperature"), row(f, "Pressure_ratio")
    assert (a.ss, a.f, a.p) == (printed("2.89"), printed("48.17"), printed("0.0023"))
    assert (b.ss, b.f, b.p) == (printed("0.25"), printed("4.17"), printed("0.1108"))
    assert row(f, "Block").ss == printed("0.080")
    r = row(f, "Residual")
    assert (r.ss, r.df, r.ms) == (printed("0.24"), 4, printed("0.060"))
    lof = row(f, "Lack of Fit")
    assert (lof.ss, lof.df, lof.f, lof.p) == (printed("0.040"), 1, printed("0.60"), printed("0.4950"))
    pe = row(f, "Pure Error")
    assert (pe.ss, pe.df, pe.ms) == (printed("0.20"), 3, printed("0.067"))
    assert row(f, "Cor Total").ss == printed("3.46")
    # Std. Dev. 0.24, Mean 84.10, C.V. 0.29, PRESS 1.00, R-Squared 0.9290, Adj R-Squared 0.8935,
    # Pred R-Squared 0.7123, Adeq Precision 12.702
    s = f.fit_statistics
    assert s["std_dev"] == printed("0.24")
    assert s["mean"] == printed("84.10")
    assert s["cv_percent"] == printed("0.29")
    assert s["press"] == printed("1.00")
    assert s["r2"] == printed("0.9290")
    assert s["adj_r2"] == printed("0.8935")
    # The printed 0.7123 is 1 - PRESS / Cor Total: this (older) Design-Expert output kept the
    # curvature row in the denominator. Stat-Ease documents 1 - PRESS / (Model + Residual), blocks
    # and curvature out, which seedcal follows for its blocks (here standing in for curvature):
    assert 1 - s["press"] / row(f, "Cor Total").ss == printed("0.7123")
    assert s["pred_r2"] == pytest.approx(1 - s["press"] / (m.ss + r.ss)) and s["pred_r2"] == printed("0.7055")
    assert s["adeq_precision"] == printed("12.702")
    # Coded A 0.85, B 0.25 (SE 0.12); actual +0.17000 * Temperature +2.50000 * Pressure Ratio
    assert f.params_coded["Temperature"] == printed("0.85") and f.params_coded["Pressure_ratio"] == printed("0.25")
    assert f.bse["Temperature"] == printed("0.12")
    # 95% CI Low / High: A 0.51 / 1.19, B -0.090 / 0.59; VIF 1.00
    ci = f.conf_int()
    assert (ci.loc["Temperature", "low"], ci.loc["Temperature", "high"]) == (printed("0.51"), printed("1.19"))
    assert (ci.loc["Pressure_ratio", "low"], ci.loc["Pressure_ratio", "high"]) == (printed("-0.090"), printed("0.59"))
    assert f.vif["Temperature"] == printed("1.00") and f.vif["Pressure_ratio"] == printed("1.00")
    assert f.params_actual["Temperature"] == printed("0.17000")
    assert f.params_actual["Pressure_ratio"] == printed("2.50000")


# --- R rsm's ChemReact: a CCD in two blocks --------------------------------------------------------

def test_chemreact_blocked_predicted_r2_excludes_blocks():
    """Predicted R2 of a blocked fit: Stat-Ease's 1 - PRESS / (SS_Cor-Total - SS_Block), the same
    denominator as R2 (issue 29: it used Cor Total, block SS in, and gave 0.992 for 0.973)."""
    d = pd.read_csv(HERE / "rsm_chemreact.csv", comment="#")
    f = fit_response_surface(d, "Yield", [Factor("Time", 80, 90), Factor("Temp", 170, 180)], block="Block")
    # rsm vignette (Lenth 2009), summary of the second-order fit: Lack of fit 3 df, F 0.5307, p 0.6851
    lof = row(f, "Lack of Fit")
    assert lof.df == 3 and round(lof.f, 4) == 0.5307 and round(lof.p, 4) == 0.6851
    s = f.fit_statistics
    ss_block, ss_total = row(f, "Block").ss, row(f, "Cor Total").ss
    assert s["pred_r2"] == pytest.approx(1 - s["press"] / (ss_total - ss_block))
    assert round(s["pred_r2"], 3) == 0.973 and s["pred_r2"] < s["r2"]
    assert round(1 - s["press"] / ss_total, 3) == 0.992  # the old denominator, the blocks' SS in it
    # the fit summary's quadratic row gives the same predicted R2 and PRESS as the ANOVA
    from analysis.stats.fit_summary import fit_summary
    quad = fit_summary(f).to_frame("model_summary").set_index("source").loc["Quadratic"]
    assert quad["press"] == pytest.approx(s["press"], rel=1e-9)
    assert quad["pred_r2"] == pytest.approx(s["pred_r2"], rel=1e-9)
