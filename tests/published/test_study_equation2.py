"""The study's Equation 2 and the optimum of Equation 3 (G = 0.01, target 38.6 deg).

Reference: the study, section 4.3.3, Equation (2) as printed (coded factors):
Y = 46.69 + 0.64E + 3.74F - 0.74EG - 1.07FG - 1.52F^2 - 1.73G^2; section 4.3.4: the optimum
E = 0.012, F = 0.31, G = 0.010 for 38.6 deg; Table 8: E 0.01..0.03, F 0.30..0.50, G 0.01..0.03.
"""
import numpy as np
import pandas as pd
import pytest

from analysis.stats.surface import PolynomialSurface
from analysis.reproduce import study_factors

EQ2 = {"Intercept": 46.69, "E": 0.64, "F": 3.74, "E*G": -0.74, "F*G": -1.07, "F^2": -1.52, "G^2": -1.73}


def test_equation2_is_the_full_model_with_terms_struck_out(study):
    e = study.equation2.set_index("term")
    for term, v in EQ2.items():
        # the full quadratic's coefficient, rounded to the 2 printed decimals
        assert e.loc[term, "full_reconciled"] == pytest.approx(v, abs=0.005 + 1e-9), term
    # a refit of the reduced model would print 46.65 for the intercept, not 46.69
    assert abs(e.loc["Intercept", "reduced_refit"] - 46.69) > 0.005
    facts = study.equation2_facts
    assert facts["full_model_coefficients_rounded_equal_published"] is True
    assert facts["reduced_refit_equal_published"] is False
    # it keeps E*G and F*G (and G^2) without G: not hierarchical
    assert facts["hierarchical"] is False and facts["hierarchy_missing"] == ["G"]
    assert set(facts["omitted_terms"]) == {"G", "E*F", "E^2"}
    assert all(p > 0.05 for p in facts["omitted_terms_p"].values()) and facts["max_p_kept"] < 0.05


def test_equation2_at_the_published_optimum():
    surf = PolynomialSurface(study_factors(), EQ2, response="angle_deg")
    y = surf.predict(pd.DataFrame([{"E": 0.012, "F": 0.31, "G": 0.01}]))["predicted"].iloc[0]
    # by hand, coded E = -0.8, F = -0.9, G = -1: 46.69 - 0.512 - 3.366 - 0.592 - 0.963 - 1.2312 - 1.73
    assert y == pytest.approx(38.2958, abs=1e-9)


def test_optimum_is_a_curve_for_every_model(study):
    o = study.optimum.set_index("model")
    assert study.default_model in o.index
    for name, res in study.inversions.items():
        assert res.reachable and not res.identifiable and res.set_dimension == 1, name
        assert res.fixed == {"G": 0.01}
        c = res.curve_frame()
        pred = study.inversions[name].solutions["predicted"]
        np.testing.assert_allclose(pred, 38.6, atol=1e-6)
        assert c.E.between(0.01, 0.03).all() and c.F.between(0.3, 0.5).all()
        # along the curve F stays near the low end of its range while E spans half of its own
        assert (o.loc[name, "E_max"] - o.loc[name, "E_min"]) > 0.4 * 0.02
        assert (o.loc[name, "F_max"] - o.loc[name, "F_min"]) < 0.15 * 0.2


def test_published_optimum_lies_on_equation2s_curve(study):
    o = study.optimum.set_index("model")
    # E = 0.012 and F = 0.31 as printed: Equation 2's 38.6 deg curve passes through settings that
    # print so; the full quadratic's does not (it needs F = 0.316 at E = 0.012)
    assert o.loc["Equation 2 as published", "curve_rounds_to_study"] is True
    assert o.loc[study.default_model, "curve_rounds_to_study"] is False
    assert o.loc[study.default_model, "nearest_to_study_F"] > 0.315
