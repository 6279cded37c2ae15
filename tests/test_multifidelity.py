"""The two-fidelity co-kriging surrogate (analysis/stats/cokriging.py) on the synthetic drum law."""
import json
import time

import numpy as np
import pandas as pd
import pytest
from scipy.stats import qmc

from analysis.evaluators.registry import make_evaluator
from analysis.stats.inversion import invert
from analysis.stats.cokriging import compare_surrogates, fit_multifidelity
from analysis.evaluators.synthetic import SyntheticDrumEvaluator
from doe.factors import Factor
from seedcal.errors import InputError

E, F = "pairs.seed-304.rolling_friction", "pairs.seed-seed.static_friction"
FACTORS = [Factor("E", 0.01, 0.05), Factor("F", 0.2, 0.6)]


def _natural(Z):
    return [[f.centre + f.half_range * v for f, v in zip(FACTORS, z)] for z in Z]


def _runs(high=None, n_low=12, high_rows=(0, 3, 6, 9), low=None):
    """Low runs on a Latin hypercube, high runs at some of them (nested)."""
    high = SyntheticDrumEvaluator() if high is None else high
    low = low or high.with_fidelity("low")
    X = _natural(qmc.LatinHypercube(2, seed=1).random(n_low) * 2 - 1)
    rows = [{"E": e, "F": f, "fidelity": "low", "angle_deg": low({E: e, F: f}, k)["angle_deg"]}
            for k, (e, f) in enumerate(X)]
    rows += [{"E": X[i][0], "F": X[i][1], "fidelity": "high",
              "angle_deg": high({E: X[i][0], F: X[i][1]}, 100 + i)["angle_deg"]} for i in high_rows]
    return pd.DataFrame(rows)


def _grid(n=11):
    g = np.linspace(-1, 1, n)
    return pd.DataFrame(_natural([(a, b) for a in g for b in g]), columns=["E", "F"])


@pytest.fixture(scope="module")
def fitted():
    return fit_multifidelity(_runs(), "angle_deg", FACTORS)


def test_low_law_has_the_documented_bias():
    hi = SyntheticDrumEvaluator()
    lo = make_evaluator("synthetic,fidelity=low,cost_s=47")
    assert lo.cpu_cost_s == 47.0 and lo.fidelity_level == "low"
    ref = {E: 0.02, F: 0.4}
    assert hi.angle(ref) - lo.angle(ref) == pytest.approx(3.3)
    corner = {E: 0.05, F: 0.6}
    assert hi.angle(corner) - lo.angle(corner) == pytest.approx(hi.bias_deg(corner))
    assert hi.bias_deg(corner) != pytest.approx(hi.bias_deg(ref), abs=0.3)   # it varies across the factors
    # the plain law keeps its identity (campaigns already recorded resume)
    assert "fidelity" not in hi.config and "cost_s" not in hi.config
    assert lo.config["fidelity"] == "low"
    assert make_evaluator(lo.spec).config == lo.config


def test_spin_spends_cpu_time():
    ev = make_evaluator("synthetic,spin_s=0.2")
    c0 = time.process_time()
    ev({E: 0.02}, 1)
    assert time.process_time() - c0 >= 0.2


def test_bad_fidelity_option_is_refused():
    with pytest.raises(InputError, match="fidelity"):
        make_evaluator("synthetic,fidelity=medium")
    with pytest.raises(InputError, match="cost_s"):
        make_evaluator("synthetic,cost_s=-1")


def test_cokriging_predicts_the_high_law_within_its_band_and_beats_high_only(fitted):
    hi = SyntheticDrumEvaluator()
    grid = _grid()
    truth = np.array([hi.angle({E: e, F: f}) for e, f in zip(grid["E"], grid["F"])])
    p = fitted.predict(grid)
    inside = np.mean((p["ci_low"] - 1e-9 <= truth) & (truth <= p["ci_high"] + 1e-9))
    assert inside >= 0.95
    comp = compare_surrogates(fitted, grid.assign(angle_deg=truth)).to_frame().set_index("model")
    mf = comp.loc["multifidelity", "test_rmse"]
    assert mf < 0.5 * comp.loc["gp (high only)", "test_rmse"]
    # and the low law alone is off by its bias: the co-kriging removed most of it
    low_only = fitted.low_fit.predict(grid)["predicted"].to_numpy()
    assert mf < 0.25 * float(np.sqrt(np.mean((low_only - truth) ** 2)))
    # the quadratic cannot be fitted to 4 high runs: said, not invented
    assert np.isnan(comp.loc["quadratic (high only)", "test_rmse"])
    assert "could not be fitted" in comp.loc["quadratic (high only)", "note"]


def test_constant_bias_is_recovered():
    hi = SyntheticDrumEvaluator()

    class Shifted:   # low = high - 2 deg exactly: rho 1, beta 2, no delta
        def __call__(self, params, seed):
            return {"angle_deg": hi.angle(params) - 2.0}

    data = _runs(low=Shifted())
    fit = fit_multifidelity(data, "angle_deg", FACTORS)
    assert fit.rho == pytest.approx(1.0, abs=0.05)
    grid = _grid(7)
    bias = fit.bias(grid)["bias"].to_numpy()
    assert np.allclose(bias, 2.0, atol=0.1)


def test_mean_gradient_matches_finite_differences(fitted):
    Z = np.array([[0.1, -0.3], [-0.7, 0.5]])
    g = fitted.mean_gradient(Z)
    h = 1e-6
    for j in range(2):
        dz = np.zeros(2)
        dz[j] = h
        fd = (fitted.mean_and_sd(Z + dz)[0] - fitted.mean_and_sd(Z - dz)[0]) / (2 * h)
        assert np.allclose(g[:, j], fd, rtol=1e-5, atol=1e-6)


def test_inversion_at_high_fidelity(fitted):
    hi = SyntheticDrumEvaluator()
    inv = invert(fitted, 38.6)
    assert inv.reachable and len(inv.curve) > 10 and inv.uncertainty
    sol = inv.solutions
    truth = np.array([hi.angle({E: e, F: f}) for e, f in zip(sol["E"], sol["F"])])
    # the true high-fidelity angle at each solution lies inside the solution's own interval
    assert np.all((sol["ci_low"] <= truth) & (truth <= sol["ci_high"]))


def test_results_object(fitted):
    d = fitted.to_dict()
    json.dumps(d, allow_nan=False)
    assert d["n_low"] == 12 and d["n_high"] == 4 and d["nested"] is True
    assert "provenance" in d and d["rho_sd"] > 0
    assert "rho" in fitted.summary()
    t = fitted.to_frame("parameters")
    assert set(t["parameter"]) >= {"rho", "beta", "delta_signal_variance", "noise_variance"}
    assert len(fitted.to_frame("runs")) == 16
    loo = fitted.loo()
    assert len(loo) == 4 and loo["predicted"].notna().all()


def test_bad_input_is_refused():
    data = _runs()
    with pytest.raises(InputError, match="no column 'fidelity'"):
        fit_multifidelity(data.drop(columns="fidelity"), "angle_deg", FACTORS)
    bad = data.copy()
    bad.loc[3, "fidelity"] = "medium"
    with pytest.raises(InputError, match="row 4, column 'fidelity'"):
        fit_multifidelity(bad, "angle_deg", FACTORS)
    with pytest.raises(InputError, match="at least 3"):
        fit_multifidelity(_runs(high_rows=(0, 1)), "angle_deg", FACTORS)
    with pytest.raises(InputError, match="rho_prior_sd"):
        fit_multifidelity(data, "angle_deg", FACTORS, rho_prior_sd=0)


def test_biased_low_fidelity_of_the_study_surface():
    from analysis.study import study_evaluator
    from analysis.evaluators.synthetic import BiasedLowFidelity
    study = study_evaluator(False)
    low = BiasedLowFidelity(study, cost_s=47)
    p = {"E": 0.02, "F": 0.4, "G": 0.02}
    y = study(p, 1)["angle_deg"]
    assert low(p, 1)["angle_deg"] == pytest.approx(37 + 0.8 * (y - 37) - 3.3)
    q = {"E": 0.03, "F": 0.5, "G": 0.01}
    yq = study(q, 1)["angle_deg"]
    assert low(q, 1)["angle_deg"] == pytest.approx(37 + 0.8 * (yq - 37) - 3.3 + 5 * 0.1 + 250 * 0.01 * 0.1)
    assert low.cpu_cost_s == 47 and low.parameters == study.parameters and low.config["base"] == study.config
    with pytest.raises(InputError, match="takes no 'F2'"):
        BiasedLowFidelity(study, static="F2")


def test_dem_benchmark_held_out_errors_on_a_known_offset():
    """benchmarks/bench_multifidelity_dem.py's held-out comparison, fed Table 9 as the low
    fidelity and Table 9 + 2 deg at five of its points as the high: a constant offset is what
    low_plus_offset models exactly, and the co-kriging (rho ~ 1, beta ~ 2) comes close."""
    import sys
    from pathlib import Path

    from seedcal.data import load_table
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    import bench_multifidelity_dem as D
    sys.path.pop(0)
    t9 = load_table("table9_bbd_angles").assign(angle_mean_deg=lambda f: f["angle_deg"])
    high = t9[t9["run"].isin([1, 5, 8, 14, 16])].assign(angle_deg=lambda f: f["angle_deg"] + 2.0).reset_index(drop=True)
    f = D.held_out_errors(t9, high, "angle_deg", n_restarts=0)
    assert list(f["run"]) == [1, 5, 8, 14, 16] and f["cokriging"].notna().all()
    from analysis.stats.rsm import fit_response_surface
    quad = fit_response_surface(t9, "angle_deg", factors=D._factors(), model="quadratic")
    r = (t9["angle_deg"] - quad.predict(t9)["predicted"]).to_numpy()[high["run"].to_numpy() - 1]
    # held out: the low quadratic + the other points' mean offset (2 + their residuals' mean)
    expected = [-r[i] + np.mean(np.delete(r, i)) for i in range(len(r))]
    np.testing.assert_allclose(f["low_plus_offset"] - f["observed"], expected, atol=1e-9)
    assert D.rmse(f, "cokriging") < D.rmse(f, "high_mean")


def test_dem_benchmark_pool_calibration_learns_a_constant_offset():
    """bench_multifidelity_dem.py's calibration replayed over a pool of finished runs: Table 9
    as the low fidelity (cost 1) and Table 9 - 5 deg as the high (cost 10). The plain design is
    the high quadratic; the design takes low and high runs from the pool within a quarter of
    its cost, each high run where a low one is, never the same high point twice, and the
    co-kriging finds the offset (rho ~ 1) and a curve at the plain answer."""
    import sys
    from pathlib import Path

    from seedcal.data import load_table
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    import bench_multifidelity_dem as D
    sys.path.pop(0)
    t9 = load_table("table9_bbd_angles")
    cal = D.pool_calibration(t9.assign(sphere_steps=1.0),
                             t9.assign(angle_deg=t9["angle_deg"] - 5.0, sphere_steps=10.0), "angle_deg", 38.6)
    mf = cal["multifidelity"]
    assert cal["plain_cost_sphere_steps"] == 170.0 and cal["plain"]["reachable"]
    assert 3 <= mf["n_high"] <= 5 and mf["cost_share_of_plain"] <= 0.25
    assert mf["cost_share_of_plain"] == pytest.approx((mf["n_low"] + 10 * mf["n_high"]) / 170)
    assert set(mf["high_runs"]) <= set(mf["low_runs"]) and len(set(mf["low_runs"])) == mf["n_low"]
    centre = {3, 7, 11, 12, 17}    # one coded point: at most one high run there
    assert len(centre & set(mf["high_runs"])) <= 1
    assert mf["rho"] == pytest.approx(1.0, abs=0.1)
    assert mf["reachable"] and mf["vs_plain_max_deg"] < 1.5 and mf["plain_inside_band"] > 0.5
    # "mid-box": the high quadratic's value at E, F mid-range with G at the study's 0.01
    from analysis.stats.rsm import fit_response_surface
    quad = fit_response_surface(t9, "angle_deg", factors=D._factors(), model="quadratic")
    mid = D.pool_calibration(t9.assign(sphere_steps=1.0), t9.assign(angle_deg=t9["angle_deg"] - 5.0, sphere_steps=10.0),
                             "angle_deg", "mid-box")
    expected = float(quad.predict(pd.DataFrame({"E": [0.02], "F": [0.4], "G": [0.01]}))["predicted"].iloc[0]) - 5.0
    assert mid["target"] == pytest.approx(expected, abs=1e-9) and mid["plain"]["reachable"]
