"""The study's Table 9 (17-run Box-Behnken) fitted with the full quadratic, against its Table 10.

Table 10 and Equation (2) are NOT all reproduced by Table 9's responses: the study is internally
inconsistent (Table 10 agrees with itself: 145.99 + 2.2 = 148.19, 0.9777 + 1.23 = 2.21,
R2 = 145.99 / 148.2 = 0.9851, as the text prints; but several of its sums of squares are not
those of Table 9's data). This test asserts what matches, at the printed precision, and pins
what does not (so a change in the data or in the statistics is noticed); the reconciliation is
another module's job (audit / reproduce).

Published numbers are the study's (section 4.3.3, Table 10 and Equation 2), typed from the text.
"""
import numpy as np
import pytest

from analysis.stats.rsm import fit_response_surface
from doe.factors import Factor
from seedcal.data import load_table


def printed(text: str):
    decimals = len(text.split(".")[1]) if "." in text else 0
    return pytest.approx(float(text), abs=0.5 * 10 ** -decimals + 1e-12)


@pytest.fixture(scope="module")
def fit():
    data = load_table("table9_bbd_angles")
    factors = [Factor("E", 0.01, 0.03), Factor("F", 0.3, 0.5), Factor("G", 0.01, 0.03)]  # Table 8
    return fit_response_surface(data, "angle_deg", factors, model="quadratic")


def ss(fit, source):
    return fit.anova.loc[fit.anova["source"] == source, "ss"].item()


def test_design_and_degrees_of_freedom(fit):
    # Table 10: every term 1 df, Residual 7, Lack of fit 3, Pure error 4, Cor total 16
    df = dict(zip(fit.anova["source"], fit.anova["df"]))
    assert df == {"Model": 9, "E": 1, "F": 1, "G": 1, "E*F": 1, "E*G": 1, "F*G": 1, "E^2": 1, "F^2": 1,
                  "G^2": 1, "Residual": 7, "Lack of Fit": 3, "Pure Error": 4, "Cor Total": 16}
    assert fit.n_runs == 17
    # Box-Behnken with 5 centre points: orthogonal linear and interaction columns (VIF 1)
    assert all(v == pytest.approx(1.0) for v in fit.vif[["E", "F", "G", "E*F", "E*G", "F*G"]])


def test_what_matches_table10(fit):
    # Table 10: G 0.0545 | EG 2.22 | FG 4.58 | Pure error 1.23
    assert ss(fit, "G") == printed("0.0545")
    assert ss(fit, "E*G") == printed("2.22")
    assert ss(fit, "F*G") == printed("4.58")
    assert ss(fit, "Pure Error") == printed("1.23")  # the five centre runs agree with the study
    # Equation (2): Y = 46.69 + ... - 0.74 EG - 1.07 FG ...
    c = fit.params_coded
    assert c["Intercept"] == printed("46.69")
    assert c["F*G"] == printed("-1.07")
    assert c["E*G"] == pytest.approx(-0.745, abs=1e-9)  # printed -0.74: -0.745 rounded half to even


def test_what_does_not_match_table10(fit):
    # Recomputed from Table 9 vs Table 10 as printed: each is outside the printed precision.
    # These are inconsistencies of the study, not tolerances.
    published = {"Model": "145.99", "E": "3.3", "F": "111.9", "E*F": "0.0016", "E^2": "0.0451", "F^2": "9.71",
                 "G^2": "12.65", "Residual": "2.2", "Lack of Fit": "0.9777", "Cor Total": "148.2"}
    for source, text in published.items():
        assert ss(fit, source) != printed(text), f"{source} unexpectedly matches Table 10"
    # Independent of the fitting code: in a Box-Behnken design a main effect's coefficient is the
    # contrast (sum of y at +1 - sum at -1) / 8 and its SS is 8 b^2 (4 runs at each level).
    d = load_table("table9_bbd_angles")
    for name in ("E", "F", "G"):
        hi, lo = d[name].max(), d[name].min()
        b = (d.loc[d[name] == hi, "angle_deg"].sum() - d.loc[d[name] == lo, "angle_deg"].sum()) / 8
        assert fit.params_coded[name] == pytest.approx(b, rel=1e-12)
        assert ss(fit, name) == pytest.approx(8 * b * b, rel=1e-12)
    # Cor Total is the data's own sum of squares about the mean
    y = d["angle_deg"].to_numpy()
    assert ss(fit, "Cor Total") == pytest.approx(float(((y - y.mean()) ** 2).sum()), rel=1e-12)
    # Equation (2) prints 0.64 E and 3.74 F; Table 9 gives 0.73 and 3.8275 (above). Table 10's
    # own SS give sqrt(111.9 / 8) = 3.74 for F: Equation (2) and Table 10 agree with each other,
    # not with Table 9.
    assert fit.params_coded["E"] != printed("0.64") and fit.params_coded["F"] != printed("3.74")
    assert np.sqrt(111.9 / 8) == printed("3.74")
    # Fit statistics printed in the text: R2 0.9851, adjusted 0.9660, predicted 0.8815, Adeq 25.29
    s = fit.fit_statistics
    assert s["r2"] != printed("0.9851") and s["adj_r2"] != printed("0.9660")
    assert s["pred_r2"] != printed("0.8815") and s["adeq_precision"] != printed("25.29")


def test_table10_internal_consistency():
    # The published table against itself (no data involved): Model + Residual = Cor Total,
    # Lack of fit + Pure error = Residual, R2 and adjusted R2 of the text from its SS.
    assert 145.99 + 2.2 == printed("148.2")
    assert 0.9777 + 1.23 == pytest.approx(2.2, abs=0.05)
    assert 145.99 / 148.2 == printed("0.9851")
    # with the Residual printed to 2 digits (2.2) adjusted R2 is 0.96607; with Lack of fit +
    # Pure error (2.2077) it is the printed 0.9660
    assert 1 - ((0.9777 + 1.23) / 7) / (148.2 / 16) == printed("0.9660")


# --- with the reconciled run 5 (data/table10_fit_statistics.toml [table9_reconstruction]) -----------

def test_reconciled_table9_reproduces_table10_and_its_statistics():
    # The audit found that run 5 = 40.86 (printed 40.16) reproduces Table 10; with it, every
    # published figure must come out at its printed precision: this checks the ANOVA and, above
    # all, predicted R2 and adequate precision against Design-Expert 13's own output.
    # Published values are read as text (data/), so the printed precision is the file's.
    import re

    import pandas as pd

    from seedcal.data import load_properties, path

    stats_pub = load_properties("table10_fit_statistics")
    literal = dict(re.findall(r"^(\w+)\s*=\s*([-0-9.]+)\s*$", path("table10_fit_statistics").read_text(), re.M))
    rec = stats_pub["table9_reconstruction"]
    d = load_table("table9_bbd_angles")
    assert d.loc[d.run == rec["run"], "angle_deg"].item() == rec["angle_deg_printed"]
    d.loc[d.run == rec["run"], "angle_deg"] = rec["angle_deg_reproducing_table10"]
    fit = fit_response_surface(d, "angle_deg", [Factor("E", 0.01, 0.03), Factor("F", 0.3, 0.5),
                                                Factor("G", 0.01, 0.03)])
    got = fit.anova.set_index("source")
    with path("table10_anova").open("r", encoding="utf-8") as fh:
        pub = pd.read_csv(fh, comment="#", dtype=str, keep_default_na=False)
    for r in pub.to_dict(orient="records"):
        src = r["source"]
        assert got.loc[src, "ss"] == printed(r["ss"]), src
        assert got.loc[src, "df"] == int(r["df"]), src
        if r["f"]:
            assert got.loc[src, "f"] == printed(r["f"]), src
        if r["p_printed"].startswith("<"):
            assert got.loc[src, "p"] < float(r["p_printed"][1:]), src
        elif r["p_printed"] != "-":
            assert got.loc[src, "p"] == printed(r["p_printed"]), src
    s = fit.fit_statistics
    for key in ("r2", "adj_r2", "pred_r2", "adeq_precision"):  # 0.9851, 0.9660, 0.8815, 25.29
        assert s[key] == printed(literal[key]), key
    assert got.loc["Lack of Fit", "p"] == printed(literal["lack_of_fit_p"])  # 0.4579
    # Equation (2)'s printed coefficients are the full model's (data/equation2.toml)
    eq = load_properties("equation2")["coefficients"]
    eq_text = dict(re.findall(r'^"?([\w*^]+)"?\s*=\s*([-0-9.]+)\s*$', path("equation2").read_text(), re.M))
    for term in eq:
        if term == "E*G":  # -0.745 exactly in the data: printed -0.74 (half to even)
            assert fit.params_coded[term] == pytest.approx(-0.745, abs=1e-9)
            continue
        assert fit.params_coded[term] == printed(eq_text[term]), term
