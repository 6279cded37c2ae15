"""Bad input to fit_response_surface: one-line InputError naming the column and rows; and the
results object's contracts (strict JSON, no NaN, names that are not identifiers)."""
import json

import numpy as np
import pandas as pd
import pytest

from analysis.stats.rsm import fit_response_surface
from doe.factors import Factor
from seedcal.errors import InputError
from seedcal.data import load_table
from seedcal.jsonio import dumps

FACTORS = [Factor("E", 0.01, 0.03), Factor("F", 0.3, 0.5), Factor("G", 0.01, 0.03)]


@pytest.fixture
def data():
    return load_table("table9_bbd_angles")


def one_line(exc):
    msg = str(exc.value)
    assert "\n" not in msg
    return msg


def test_unknown_response(data):
    with pytest.raises(InputError) as e:
        fit_response_surface(data, "angle", FACTORS)
    assert "'angle'" in one_line(e)


def test_unknown_factor(data):
    with pytest.raises(InputError) as e:
        fit_response_surface(data, "angle_deg", [Factor("H", 0, 1)])
    assert "'H'" in one_line(e)


def test_missing_responses_named_with_rows(data):
    data.loc[[3, 9], "angle_deg"] = np.nan
    with pytest.raises(InputError) as e:
        fit_response_surface(data, "angle_deg", FACTORS, where="t9.csv")
    msg = one_line(e)
    assert "t9.csv" in msg and "'angle_deg'" in msg and "4, 10" in msg


def test_non_numeric_factor_cell(data):
    data["F"] = data["F"].astype(object)
    data.loc[5, "F"] = "abc"
    with pytest.raises(InputError) as e:
        fit_response_surface(data, "angle_deg", FACTORS)
    assert "row 6" in one_line(e) and "'F'" in one_line(e)


def test_constant_response(data):
    data["angle_deg"] = 40.0
    with pytest.raises(InputError) as e:
        fit_response_surface(data, "angle_deg", FACTORS)
    assert "constant" in one_line(e)


def test_fewer_runs_than_terms(data):
    with pytest.raises(InputError) as e:
        fit_response_surface(data.head(8), "angle_deg", FACTORS)
    assert "8 runs for 10" in one_line(e)


def test_aliased_terms(data):
    # a Box-Behnken design cannot estimate the full cubic: E^3 is aliased with E
    with pytest.raises(InputError) as e:
        fit_response_surface(data, "angle_deg", FACTORS, model=["E", "F", "G", "E^3"])
    assert "E^3" in one_line(e) and "aliased" in one_line(e)


def test_unknown_model_and_term(data):
    with pytest.raises(InputError):
        fit_response_surface(data, "angle_deg", FACTORS, model="quartic")
    with pytest.raises(InputError) as e:
        fit_response_surface(data, "angle_deg", FACTORS, model=["E", "X*F"])
    assert "'X'" in one_line(e)


def test_data_range_coding_note_and_names_not_identifiers(data):
    d = data.rename(columns={"angle_deg": "angle (deg)", "E": "yield", "F": "mu s"})
    fit = fit_response_surface(d, "angle (deg)", ["yield", "mu s", "G"])
    assert any("min/max" in n for n in fit.notes)
    assert fit.terms[:4] == ["Intercept", "yield", "mu s", "G"] and "yield*mu s" in fit.terms
    pred = fit.predict(pd.DataFrame({"yield": [0.02], "mu s": [0.4], "G": [0.02]}))
    assert pred["predicted"].iloc[0] == pytest.approx(fit.params_coded["Intercept"])


def test_to_dict_strict_json_contract(data):
    fit = fit_response_surface(data, "angle_deg", FACTORS)
    d = json.loads(dumps(fit.to_dict()))
    assert set(d) == {"response", "n_runs", "model", "terms", "factors", "coefficients", "anova", "fit", "notes",
                      "provenance", "adequacy", "transform"}
    assert d["transform"] is None and d["adequacy"]["adequate"] is True
    assert d["factors"]["E"] == {"kind": "numeric", "low": 0.01, "high": 0.03, "levels": [], "units": ""}
    assert [r["source"] for r in d["anova"]][-4:] == ["Residual", "Lack of Fit", "Pure Error", "Cor Total"]
    assert d["anova"][-1]["ms"] is None and d["anova"][-4]["f"] is None
    assert set(d["fit"]) == {"std_dev", "mean", "cv_percent", "r2", "adj_r2", "pred_r2", "press", "adeq_precision"}
    assert set(d["coefficients"]["coded"]) == set(d["terms"])
    assert "seedcal_version" in d["provenance"]


def test_saturated_model_has_no_nan():
    # 6 distinct points, full quadratic in 2 factors: no residual df
    d = pd.DataFrame({"A": [-1, 1, -1, 1, 0, 1], "B": [-1, -1, 1, 1, 0, 0], "y": [1.0, 2.0, 3.5, 4.0, 2.2, 2.0]})
    fit = fit_response_surface(d, "y", [Factor("A", -1, 1), Factor("B", -1, 1)])
    assert fit.mse is None and fit.df_resid == 0
    text = dumps(fit.to_dict())
    assert "NaN" not in text and "Infinity" not in text
    assert fit.fit_statistics["press"] is None and fit.fit_statistics["std_dev"] is None
    assert any("saturated" in n for n in fit.notes) and any("leverage 1" in n for n in fit.notes)
    pred = fit.predict(d[["A", "B"]])
    np.testing.assert_allclose(pred["predicted"], d["y"], rtol=1e-12)  # interpolates
    assert pred["ci_low"].tolist() == [None] * 6 and pred["pi_high"].tolist() == [None] * 6
    assert "Residual" in fit.summary()


def test_predict_intervals(data):
    fit = fit_response_surface(data, "angle_deg", FACTORS)
    p = fit.predict(data[["E", "F", "G"]])
    np.testing.assert_allclose(p["predicted"], fit.fitted, rtol=1e-12)
    assert (p["pi_low"] < p["ci_low"]).all() and (p["ci_high"] < p["pi_high"]).all()
    # se_fit^2 = h_ii * MSE at the design points
    np.testing.assert_allclose(p["se_fit"] ** 2, fit.leverage * fit.mse, rtol=1e-10)
    coded = pd.DataFrame({"E": [0.0], "F": [1.0], "G": [-1.0]})
    natural = pd.DataFrame({"E": [0.02], "F": [0.5], "G": [0.01]})
    assert fit.predict_coded(coded)["predicted"].iloc[0] == pytest.approx(fit.predict(natural)["predicted"].iloc[0])
    with pytest.raises(InputError):
        fit.predict(pd.DataFrame({"E": [0.02], "F": [0.5]}))
