"""Inversion and desirability on analytic surfaces whose solution sets are known in closed form.

References: the geometry of the level sets (a circle of radius r has length 2 pi r; a line and a
circle meet at points solvable by hand), Derringer & Suich (1980) for the desirability ramps.
"""
import math

import numpy as np
import pandas as pd
import pytest

from analysis.stats.desirability import Goal, individual_desirability, maximize_desirability, overall_desirability
from analysis.stats.surface import PolynomialSurface
from analysis.stats.inversion import invert
from doe.factors import Factor
from seedcal.errors import InputError
from seedcal.jsonio import dumps

A = Factor("A", -1.0, 1.0)
B = Factor("B", -1.0, 1.0)
C = Factor("C", -1.0, 1.0)


class BandSurface(PolynomialSurface):
    """A polynomial surface with a constant interval half-width `w` (a stand-in for a fit)."""

    def __init__(self, factors, coefficients, w, response="y"):
        super().__init__(factors, coefficients, response)
        self.w = w

    def predict(self, points, alpha=0.05):
        out = super().predict(points, alpha)
        y = out["predicted"]
        out["se_fit"] = self.w / 2
        out["ci_low"], out["ci_high"] = y - self.w / 2, y + self.w / 2
        out["pi_low"], out["pi_high"] = y - self.w, y + self.w
        return out


def circle():
    return PolynomialSurface([A, B], {"Intercept": 0.0, "A^2": 1.0, "B^2": 1.0}, response="r2")


# -- desirability (Derringer & Suich 1980, eqs. for "target" and one-sided goals) ---------------
def test_target_desirability_ramps():
    g = Goal("y", "target", low=0.0, high=10.0, target=4.0)
    # linear ramps: halfway below T -> 0.5; 3/6 of the way above T -> 1 - 0.5 = 0.5
    np.testing.assert_allclose(individual_desirability([2.0, 4.0, 7.0, -1.0, 11.0], g), [0.5, 1.0, 0.5, 0.0, 0.0])
    g2 = Goal("y", "target", low=0.0, high=10.0, target=4.0, weight_low=2.0, weight_high=0.5)
    np.testing.assert_allclose(individual_desirability([2.0, 7.0], g2), [0.25, math.sqrt(0.5)])


def test_one_sided_and_overall_desirability():
    gmax = Goal("a", "maximize", low=0.0, high=4.0)
    gmin = Goal("b", "minimize", low=0.0, high=4.0)
    np.testing.assert_allclose(individual_desirability([-1, 1, 5], gmax), [0.0, 0.25, 1.0])
    np.testing.assert_allclose(individual_desirability([-1, 1, 5], gmin), [1.0, 0.75, 0.0])
    # geometric mean with importances 1 and 3: (0.25^1 * 0.75^3)^(1/4)
    g1 = Goal("a", "maximize", 0.0, 4.0, importance=1)
    D = overall_desirability([1.0, 1.0], [g1, gmin])
    assert D == pytest.approx((0.25 * 0.75 ** 3) ** 0.25, rel=1e-12)
    assert overall_desirability([-1.0, 1.0], [g1, gmin]) == 0.0


def test_multistart_finds_target_on_plain_callable():
    g = Goal("y", "target", low=-1.0, high=1.0, target=0.3)
    sols = maximize_desirability(lambda X: X[:, :1] ** 3, [g], [[-1.0, 1.0]], n_starts=8, seed=3)
    # x^3 = 0.3 -> x = 0.3^(1/3) = 0.669433
    assert sols[0].x[0] == pytest.approx(0.3 ** (1 / 3), abs=1e-4)
    assert sols[0].desirability == pytest.approx(1.0, abs=1e-4)
    with pytest.raises(InputError):
        Goal("y", "target", low=0.0, high=1.0, target=2.0)


# -- the solution set --------------------------------------------------------------------------
def test_circle_contour_length_and_ranges():
    res = invert(circle(), 0.25)
    # level set A^2 + B^2 = 0.25: a circle of radius 0.5, length 2 pi 0.5 = pi (coded units)
    assert res.reachable and res.success
    assert res.set_dimension == 1 and not res.identifiable
    assert res.curve_length == pytest.approx(math.pi, rel=2e-4)
    r = np.hypot(res.curve[:, 0], res.curve[:, 1])
    np.testing.assert_allclose(r, 0.5, atol=1e-8)
    for n in ("A", "B"):
        assert res.ranges[n][0] == pytest.approx(-0.5, abs=1e-3)
        assert res.ranges[n][1] == pytest.approx(0.5, abs=1e-3)
    assert "curve" in res.identifiability and "not identifiable" in res.identifiability
    # every ranked solution lies on the circle with desirability 1
    sols = res.to_frame()
    np.testing.assert_allclose(np.hypot(sols.A, sols.B), 0.5, atol=1e-8)
    np.testing.assert_allclose(sols.desirability, 1.0, atol=1e-8)
    assert sols.ci_low.isna().all()  # a published equation has no intervals
    d = res.to_dict()
    dumps(d)  # strict JSON
    assert d["target"] == 0.25 and d["free"] == ["A", "B"] and d["reachable"] is True


def test_unreachable_target_gives_closest_corner():
    res = invert(circle(), 3.0)
    # max of A^2 + B^2 on the square is 2, at the four corners
    assert not res.reachable and not res.success
    assert res.closest is not None
    assert abs(res.closest["A"]) == pytest.approx(1.0) and abs(res.closest["B"]) == pytest.approx(1.0)
    assert res.closest["predicted"] == pytest.approx(2.0)
    assert res.response_range["r2"] == pytest.approx((0.0, 2.0), abs=1e-9)
    assert len(res.curve) == 0 and res.to_dict()["curve"] == []


def test_one_free_factor_roots_and_identifiability():
    res = invert(circle(), 0.25, fixed={"B": 0.0})
    # A^2 = 0.25 -> A = -0.5, +0.5: two isolated roots, not a single point
    np.testing.assert_allclose(np.sort(res.curve[:, 0]), [-0.5, 0.5], atol=1e-12)
    assert res.set_dimension == 0 and not res.identifiable
    res1 = invert(circle(), 0.25, fixed={"B": 0.0}, bounds={"A": (0.0, 1.0)})
    np.testing.assert_allclose(res1.curve[:, 0], [0.5], atol=1e-12)
    assert res1.identifiable and res1.x[0] == pytest.approx(0.5, abs=1e-9)


def test_joint_inversion_intersects_and_narrows():
    line = PolynomialSurface([A, B], {"A": 1.0, "B": -1.0}, response="diff")
    res = invert([circle(), line], [0.25, 0.0], bounds={"A": (0.0, 1.0)})
    # circle r = 0.5 meets A = B at A = B = 0.5/sqrt(2) = 0.353553 (A >= 0)
    assert res.set_dimension == 0 and res.identifiable
    np.testing.assert_allclose(res.curve, [[0.5 / math.sqrt(2)] * 2], atol=1e-8)
    # each response alone spans more: the quarter... half circle A in [0, 0.5]
    assert res.per_response["r2"]["A"][1] == pytest.approx(0.5, abs=1e-3)
    assert res.narrowing["A"] == pytest.approx(0.0, abs=1e-6)
    d = res.to_dict()
    assert d["targets"] == {"r2": 0.25, "diff": 0.0} and "target" not in d
    assert set(d["solutions"][0]["predicted"]) == {"r2", "diff"}
    dumps(d)


def test_three_free_factors_sampled_plane():
    plane = PolynomialSurface([A, B, C], {"A": 1.0, "B": 1.0, "C": 1.0}, response="s")
    res = invert(plane, 0.0)
    assert res.set_dimension == 2 and not res.identifiable
    np.testing.assert_allclose(res.curve.sum(axis=1), 0.0, atol=1e-7)
    # A + B + C = 0 in the cube reaches A = -1 (B = C = 0.5) and A = +1
    assert res.ranges["A"][0] == pytest.approx(-1.0, abs=0.02)
    assert res.ranges["A"][1] == pytest.approx(1.0, abs=0.02)


def test_uncertainty_bands_closed_form():
    surf = BandSurface([A, B], {"A": 1.0}, w=0.2)
    res = invert(surf, 0.0, target_sd=0.1)
    # PI [A - 0.2, A + 0.2] contains 0 for |A| <= 0.2; B is not constrained
    step = 2.0 / 200  # the band's grid step
    assert res.uncertainty["A"][0] == pytest.approx(-0.2, abs=step)
    assert res.uncertainty["A"][1] == pytest.approx(0.2, abs=step)
    assert res.uncertainty["B"] == pytest.approx((-1.0, 1.0))
    # |A| <= 1.959964 * 0.1
    assert res.uncertainty_target["A"][1] == pytest.approx(0.1959964, abs=step)
    sol = res.to_frame().iloc[0]
    assert sol.pi_low == pytest.approx(sol.predicted - 0.2) and sol.predicted == pytest.approx(0.0, abs=1e-9)


def test_categorical_factor_fixed_and_bad_input():
    V = Factor("V", kind="categorical", levels=("a", "b"))
    surf = PolynomialSurface([A, V], {"Intercept": 1.0, "A": 1.0, "V[1]": 0.5}, response="y")
    # V = a -> effect column +1: y = 1.5 + A = 1 at A = -0.5; V = b -> y = 0.5 + A = 1 at A = 0.5
    assert invert(surf, 1.0, fixed={"V": "a"}).x[0] == pytest.approx(-0.5, abs=1e-9)
    assert invert(surf, 1.0, fixed={"V": "b"}).x[0] == pytest.approx(0.5, abs=1e-9)
    with pytest.raises(InputError, match="categorical factor 'V' must be fixed"):
        invert(surf, 1.0)
    with pytest.raises(InputError, match="not a level"):
        invert(surf, 1.0, fixed={"V": "c"})
    with pytest.raises(InputError, match="outside its range"):
        invert(circle(), 0.25, fixed={"B": 2.0})
    with pytest.raises(InputError, match="not a factor"):
        invert(circle(), 0.25, fixed={"Z": 0.0})
    with pytest.raises(InputError, match="outside the design range"):
        invert(circle(), 0.25, bounds={"A": (-2.0, 1.0)})
    with pytest.raises(InputError, match="nothing to invert"):
        invert(circle(), 0.25, fixed={"A": 0.0, "B": 0.0})
    with pytest.raises(InputError, match="not a number"):
        invert(circle(), "abc")
    with pytest.raises(InputError, match="2 targets for 1"):
        invert(circle(), [1.0, 2.0])


# -- the compiled evaluator against the fit's own prediction (its slow, obviously correct twin) ----
def test_evaluator_equals_fit_predict_and_its_gradient_is_exact():
    from analysis.stats.surface import CompiledSurface
    from analysis.stats.rsm import fit_response_surface
    from seedcal.data import load_table

    rng = np.random.default_rng(7)
    t9 = load_table("table9_bbd_angles")
    fs = [Factor("E", 0.01, 0.03), Factor("F", 0.3, 0.5), Factor("G", 0.01, 0.03)]
    fit = fit_response_surface(t9, "angle_deg", fs, model="quadratic")
    ev = CompiledSurface(fit, ("E", "F"), {"G": 0.013})
    X = np.column_stack([rng.uniform(0.01, 0.03, 50), rng.uniform(0.3, 0.5, 50)])
    ref = fit.predict(pd.DataFrame({"E": X[:, 0], "F": X[:, 1], "G": 0.013}))["predicted"].to_numpy()
    np.testing.assert_allclose(ev.value(X), ref, rtol=1e-12)
    h = np.array([1e-7, 1e-6])
    for j in range(2):
        dX = np.zeros_like(X)
        dX[:, j] = h[j]
        fd = (ev.value(X + dX) - ev.value(X - dX)) / (2 * h[j])
        np.testing.assert_allclose(ev.grad(X)[:, j], fd, rtol=1e-6)
    # categorical factors fixed at a level: Table 2's main-effects model
    t2 = load_table("table2_external_factor_angles").astype({"speed_rpm": str})
    cat = [Factor("variety", kind="categorical", levels=("confectionary", "oil")),
           Factor("speed_rpm", kind="categorical", levels=("5", "10", "15")),
           Factor("wall", kind="categorical", levels=("ABS", "Q235", "304")), Factor("fill_percent", 30, 35)]
    fit2 = fit_response_surface(t2, "angle_deg", cat, model="linear")
    fixed = {"variety": "oil", "speed_rpm": "10", "wall": "Q235"}
    ev2 = CompiledSurface(fit2, ("fill_percent",), fixed)
    x = np.linspace(30, 35, 7)[:, None]
    ref2 = fit2.predict(pd.DataFrame({"fill_percent": x[:, 0], **fixed}))["predicted"].to_numpy()
    np.testing.assert_allclose(ev2.value(x), ref2, rtol=1e-12)


def test_more_responses_than_free_factors():
    lin = PolynomialSurface([A, B], {"A": 1.0}, response="a")
    sq = PolynomialSurface([A, B], {"A^2": 1.0}, response="b")
    # consistent targets: A = 0.5 meets A = 0.5 and A^2 = 0.25
    res = invert([lin, sq], [0.5, 0.25], fixed={"B": 0.0})
    assert res.reachable and res.identifiable and res.set_dimension == 0
    np.testing.assert_allclose(res.curve, [[0.5]], atol=1e-9)
    # inconsistent targets (A = 0.5 and A^2 = 0.5): unreachable; the closest point minimises
    # ((A - 0.5)/2)^2 + ((A^2 - 0.5)/1)^2 (spans of a and b over the box: 2 and 1), i.e. the real
    # root of 4A^3 - 1.5A - 0.25 = 0
    res = invert([lin, sq], [0.5, 0.5], fixed={"B": 0.0})
    assert not res.reachable and res.closest is not None
    root = max(r.real for r in np.roots([4.0, 0.0, -1.5, -0.25]) if abs(r.imag) < 1e-12)
    assert res.closest["A"] == pytest.approx(root, abs=1e-6)
