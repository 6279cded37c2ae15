"""Design-Expert's screens on the command line and in --json (issue 29): fit summary,
diagnostics, Box-Cox and the transform applied, canonical and ridge analysis, model selection;
and the statsmodels measures they use, checked against the textbook formulas."""
import json
from pathlib import Path

import numpy as np
import pytest

from analysis.stats.diagnostics import box_cox, diagnostics
from analysis.stats.fit_summary import fit_summary
from analysis.stats.rsm import fit_response_surface
from seedcal.data import load_table

from cli_util import run_cli as run

FACTORS = ["--factor", "E", "--factor", "F", "--factor", "G"]


@pytest.fixture(scope="module")
def fit(table9_fit):
    return table9_fit


def test_json_carries_every_screen(table9_csv, fit, capsys):
    rc, out, err = run(["fit", table9_csv, "--response", "angle_deg", *FACTORS, "--fit-summary", "--diagnostics",
                        "--box-cox", "--canonical", "--json"], capsys)
    assert rc == 0, err
    d = json.loads(out, parse_constant=lambda c: pytest.fail(f"non-strict JSON constant {c}"))
    assert d["fit_summary"] == json.loads(json.dumps(fit_summary(fit).to_dict()))
    assert d["fit_summary"]["suggested"] == "quadratic"
    runs = d["diagnostics"]["runs"]
    assert len(runs) == 17 and [r["run"] for r in runs] == list(range(1, 18))
    assert runs[8]["cooks_distance"] == pytest.approx(diagnostics(fit).table["cooks_distance"][8])
    assert d["box_cox"]["recommended"] == box_cox(fit).recommended
    from analysis.stats.canonical import canonical_analysis
    can = canonical_analysis(fit)
    assert d["canonical"]["nature"] == can.nature == "maximum"
    assert d["canonical"]["eigenvalues"] == pytest.approx(can.eigenvalues)
    assert d["ridge"][0]["radius"] == 0 and {"E", "predicted", "pi_low"} <= set(d["ridge"][0])


def test_text_shows_every_screen(table9_csv, capsys):
    rc, out, _ = run(["fit", table9_csv, "--response", "angle_deg", *FACTORS, "--diagnostics", "--box-cox",
                      "--canonical"], capsys)
    assert rc == 0
    assert "externally_studentized" in out and "Box-Cox: best lambda" in out
    assert "Canonical analysis: maximum" in out and "Ridge analysis" in out


@pytest.mark.parametrize("method", ["backward", "forward", "stepwise"])
def test_select_on_the_command_line(table9_csv, capsys, method):
    rc, out, err = run(["fit", table9_csv, "--response", "angle_deg", *FACTORS, "--select", method, "--json"], capsys)
    assert rc == 0, err
    d = json.loads(out)
    assert d["selection"]["method"] == method
    assert d["terms"] == ["Intercept", "E", "F", "G", "E*G", "F*G", "F^2", "G^2"]


def test_transform_fits_the_transformed_response(table9, table9_csv, capsys):
    rc, out, err = run(["fit", table9_csv, "--response", "angle_deg", *FACTORS, "--transform", "log", "--json"], capsys)
    assert rc == 0, err
    d = json.loads(out)
    logged = table9.assign(ln_angle=np.log(table9.angle_deg))
    ref = fit_response_surface(logged, "ln_angle", ["E", "F", "G"])
    assert d["transform"]["lambda"] == 0 and d["transform"]["label"] == "ln(angle_deg)"
    assert d["coefficients"]["coded"] == pytest.approx(ref.to_dict()["coefficients"]["coded"])
    assert d["fit"]["r2"] == pytest.approx(ref.fit_statistics["r2"])
    # predictions come back in degrees: exp of the log-scale prediction and interval
    tr = fit_response_surface(table9, "angle_deg", ["E", "F", "G"], transform=0.0)
    p = tr.predict({"E": 0.02, "F": 0.4, "G": 0.02}).iloc[0]
    q = ref.predict({"E": 0.02, "F": 0.4, "G": 0.02}).iloc[0]
    assert p["predicted_actual"] == pytest.approx(np.exp(q["predicted"]))
    assert (p["pi_low_actual"], p["pi_high_actual"]) == pytest.approx((np.exp(q["pi_low"]), np.exp(q["pi_high"])))
    rc, _, err = run(["fit", table9_csv, "--response", "angle_deg", "--transform", "cubic-ish"], capsys)
    assert rc == 2 and "--transform" in err


def test_inverse_transform_keeps_intervals_ordered(table9):
    tr = fit_response_surface(table9, "angle_deg", ["E", "F", "G"], transform=-1.0)
    p = tr.predict({"E": 0.02, "F": 0.4, "G": 0.02}).iloc[0]
    assert p["ci_low_actual"] < p["predicted_actual"] < p["ci_high_actual"]


def test_negative_response_refused_by_log_transform(table9):
    from seedcal.errors import InputError
    with pytest.raises(InputError, match=r"row 1, column 'angle_deg'.*not positive"):
        fit_response_surface(table9.assign(angle_deg=table9.angle_deg - 48.5), "angle_deg", ["E", "F", "G"],
                             transform=0.0)


def test_statsmodels_measures_match_the_textbook_formulas(fit):
    """diagnostics(), VIF and the intervals come from statsmodels; here they are recomputed from
    Montgomery's formulas (the definitions Design-Expert prints)."""
    X = fit._ols.model.exog
    n, p = X.shape
    e, h, mse = fit.resid, fit.leverage, fit.mse
    H = X @ np.linalg.inv(X.T @ X) @ X.T
    np.testing.assert_allclose(h, np.diag(H), rtol=1e-10)
    r = e / np.sqrt(mse * (1 - h))
    s2_i = ((n - p) * mse - e ** 2 / (1 - h)) / (n - p - 1)
    t = e / np.sqrt(s2_i * (1 - h))
    d = diagnostics(fit).table
    np.testing.assert_allclose(d["internally_studentized"].astype(float), r, rtol=1e-10)
    np.testing.assert_allclose(d["externally_studentized"].astype(float), t, rtol=1e-10)
    np.testing.assert_allclose(d["cooks_distance"].astype(float), r ** 2 * h / (p * (1 - h)), rtol=1e-10)
    np.testing.assert_allclose(d["dffits"].astype(float), t * np.sqrt(h / (1 - h)), rtol=1e-10)
    # VIF: 1 / (1 - R_j^2) of each column on the others, intercept in
    for j, name in enumerate(fit.columns[1:], start=1):
        others = np.delete(X, j, axis=1)
        coef, *_ = np.linalg.lstsq(others, X[:, j], rcond=None)
        res = X[:, j] - others @ coef
        r2 = 1 - res @ res / np.sum((X[:, j] - X[:, j].mean()) ** 2)
        assert fit.vif[name] == pytest.approx(1 / (1 - r2), rel=1e-9)
    # PRESS: sum (e / (1 - h))^2 equals statsmodels' ess_press
    assert fit.fit_statistics["press"] == pytest.approx(fit._ols.get_influence().ess_press, rel=1e-12)
    # intervals: yhat +/- t sqrt(x'(X'X)^-1 x MSE) and +/- t sqrt(MSE (1 + x'(X'X)^-1 x))
    from scipy import stats
    x0 = fit.model_matrix(fit.coded.iloc[[0]])[0]
    q = x0 @ np.linalg.inv(X.T @ X) @ x0
    tq = stats.t.ppf(0.975, n - p)
    pr = fit.predict_coded(fit.coded.iloc[[0]]).iloc[0]
    assert pr["ci_high"] - pr["predicted"] == pytest.approx(tq * np.sqrt(q * mse), rel=1e-10)
    assert pr["pi_high"] - pr["predicted"] == pytest.approx(tq * np.sqrt(mse * (1 + q)), rel=1e-10)


def test_where_design_expert_differs_from_statsmodels():
    """R2, adjusted and predicted R2 are seedcal's own code because Design-Expert leaves the
    blocks out of them; statsmodels' rsquared counts the blocks as explained. Unblocked, they agree."""
    from pathlib import Path

    import pandas as pd

    from doe.factors import Factor
    d = pd.read_csv(Path(__file__).parent / "textbook" / "rsm_chemreact.csv", comment="#")
    f = fit_response_surface(d, "Yield", [Factor("Time", 80, 90), Factor("Temp", 170, 180)], block="Block")
    t = f.anova.set_index("source")
    ss_m, ss_r, ss_b, ss_t = (float(t.loc[k, "ss"]) for k in ("Model", "Residual", "Block", "Cor Total"))
    s = f.fit_statistics
    assert s["r2"] == pytest.approx(ss_m / (ss_m + ss_r))
    assert f._ols.rsquared == pytest.approx((ss_b + ss_m) / ss_t) and f._ols.rsquared > s["r2"] + 0.004
    df_m, df_r = int(t.loc["Model", "df"]), int(t.loc["Residual", "df"])
    assert s["adj_r2"] == pytest.approx(1 - (ss_r / df_r) / ((ss_m + ss_r) / (df_m + df_r)))
    assert f._ols.rsquared_adj != pytest.approx(s["adj_r2"])
    plain = fit_response_surface(load_table("table9_bbd_angles"), "angle_deg", ["E", "F", "G"])
    assert plain.fit_statistics["r2"] == pytest.approx(plain._ols.rsquared)
    assert plain.fit_statistics["adj_r2"] == pytest.approx(plain._ols.rsquared_adj)


def test_fit_plots_writes_the_interaction_and_cube_graphs(tmp_path, capsys):
    # issue 29: Design-Expert's interaction and cube graphs from the command line
    from analysis.cli import main
    from seedcal import data
    csv = tmp_path / "t9.csv"
    data.load_table("table9_bbd_angles").to_csv(csv, index=False)
    assert main(["fit", str(csv), "--response", "angle_deg", "--factor", "E", "--factor", "F", "--factor", "G",
                 "--plots", str(tmp_path / "plots"), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    names = sorted(Path(p).name for p in d["plots"])
    assert names == ["cube_E_F_G.png", "interaction_E_F.png", "interaction_E_G.png", "interaction_F_G.png"]
    for p in d["plots"]:
        assert Path(p).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
