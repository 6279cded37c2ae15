"""Sequential design toward a target contour (doe.adaptive): the expected-improvement criterion
against numerical integration, runs placed on a closed-form contour, batches, resuming,
fixed factors, an unreachable target and bad input."""
import math
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from scipy import integrate
from scipy.stats import norm

from analysis.stats.gp import gp_surrogate
from doe.adaptive import adaptive_design, band_fraction, contour_expected_improvement
from doe.factors import Factor
from seedcal.errors import InputError
from seedcal.jsonio import dumps

XY = [Factor("x1", -1.0, 1.0), Factor("x2", -1.0, 1.0)]
R = math.sqrt(0.5)  # the target contour x1^2 + x2^2 = 0.5 is the circle of radius sqrt(0.5)


def _bowl(params, seed):
    """Analytic test function, noise sd 0.01 drawn from the run's seed."""
    noise = np.random.default_rng(seed).normal(0, 0.01)
    return {"y": params["x1"] ** 2 + params["x2"] ** 2 + noise}


def _radius(runs):
    return np.hypot(runs["x1"].to_numpy(), runs["x2"].to_numpy())


@pytest.mark.parametrize("m, s, t", [(0.0, 1.0, 0.0), (1.3, 0.4, 1.0), (-2.0, 0.7, 0.5), (5.0, 0.5, 0.0)])
def test_expected_improvement_equals_numerical_integration(m, s, t):
    # E[max(0, eps^2 - (Y - T)^2)], Y ~ N(m, s^2), eps = 2 s: by quadrature over the interval where it is > 0
    eps = 2.0 * s
    ref, _ = integrate.quad(lambda y: (eps ** 2 - (y - t) ** 2) * norm.pdf(y, m, s), t - eps, t + eps,
                            epsabs=1e-13, epsrel=1e-11)
    assert contour_expected_improvement(m, s, t)[()] == pytest.approx(ref, rel=1e-8, abs=1e-14)


def test_expected_improvement_at_zero_sd_and_band_fraction():
    assert contour_expected_improvement([1.0, 2.0], [0.0, 0.0], 1.0).tolist() == [0.0, 0.0]
    # half the candidates have the target 1 sd away (inside the 1.96 sd band), half 3 sd away
    assert band_fraction([1.0, 1.0, 3.0, 3.0], [1.0, 1.0, 0.5, 0.5], 0.0) == 0.5


@pytest.fixture(scope="module")
def circle():
    return adaptive_design(XY, _bowl, 0.5, gp_surrogate(n_restarts=0), budget=18, batch_size=1, tolerance=0.0,
                           seed=3, n_candidates=512)


def test_runs_go_to_the_contour(circle):
    r = circle
    assert r.stopped == "budget" and r.n_runs == 18 and r.n_evaluations == 18
    runs = r.runs
    init, adapt = runs[runs.point_type == "initial"], runs[runs.point_type == "adaptive"]
    assert len(init) == 7  # 2 d + 3
    # the adaptive runs lie much nearer the closed-form contour than the space-filling start
    d_init = np.median(np.abs(_radius(init) - R))
    d_adapt = np.median(np.abs(_radius(adapt) - R))
    assert d_adapt < 0.5 * d_init and d_adapt < 0.1
    # the final surrogate's contour: grid points with |m - T| < 0.02 sit on the circle within 0.05
    g = np.stack(np.meshgrid(np.linspace(-1, 1, 81), np.linspace(-1, 1, 81)), -1).reshape(-1, 2)
    m, s = r.surrogate.predict(g)
    near = g[np.abs(m - 0.5) < 0.02]
    assert len(near) > 20 and np.max(np.abs(np.hypot(near[:, 0], near[:, 1]) - R)) < 0.05
    # the band narrows as runs are added
    h = r.history
    assert h["band_fraction"].iloc[-1] < 0.5 * h["band_fraction"].iloc[0]
    assert h["criterion_max"].iloc[-1] is None
    dumps(r.to_dict())
    assert "stopped: budget" in r.summary()
    plan = r.to_plan()
    np.testing.assert_allclose(plan.frame["x1"], runs["x1"], rtol=1e-11)


def test_resuming_from_the_runs_gives_the_same_design(circle):
    done = circle.runs.iloc[:10][["x1", "x2", "y"]]
    again = adaptive_design(XY, _bowl, 0.5, gp_surrogate(n_restarts=0), initial=done, budget=18, tolerance=0.0,
                            seed=3, n_candidates=512)
    assert again.n_evaluations == 8  # the 10 runs given with their response are not re-run
    np.testing.assert_allclose(again.runs[["x1", "x2", "y"]].to_numpy(), circle.runs[["x1", "x2", "y"]].to_numpy(),
                               rtol=1e-12, atol=1e-14)


def test_batches_and_fixed_factors_and_a_tolerance_stop():
    seen = []

    def ev(params, seed):
        seen.append(params["G"])
        return {"angle": 40 + 5 * params["E"] + 8 * params["F"] ** 2 + np.random.default_rng(seed).normal(0, 0.05)}
    fs = [Factor("E", -1.0, 1.0), Factor("F", -1.0, 1.0), Factor("G", 0.01, 0.03)]
    trace = []
    r = adaptive_design(fs, ev, 42.0, gp_surrogate(n_restarts=0), response="angle", fixed={"G": 0.01},
                        batch_size=3, budget=25, tolerance=0.05, seed=1, n_candidates=256,
                        callback=lambda b, runs, model: trace.append((b, len(runs))))
    assert set(seen) == {0.01} and r.free == ("E", "F")
    ad = r.runs[r.runs.point_type == "adaptive"]
    assert (ad.groupby("batch").size() <= 3).all() and (ad.groupby("batch").size().iloc[:-1] == 3).all()
    # a batch's picks are distinct points (the believer refit moves each next pick away)
    for _, b in ad.groupby("batch"):
        assert len(b[["E", "F"]].round(9).drop_duplicates()) == len(b)
    assert trace[0] == (0, 7) and len(trace) == len(r.history)
    if r.stopped == "tolerance":
        assert r.converged and r.history["band_fraction"].iloc[-1] <= 0.05
    else:
        assert r.n_runs == 25


def test_unreachable_target_stops_with_reachable_false():
    r = adaptive_design(XY, _bowl, 5.0, gp_surrogate(n_restarts=0), budget=30, seed=0, n_candidates=256)
    assert r.stopped == "unreachable" and r.reachable is False and r.to_dict()["reachable"] is False
    assert r.n_runs == 7  # no run spent beyond the initial plan
    assert any("unreachable" in n for n in r.notes)


def test_bad_input():
    s = gp_surrogate(n_restarts=0)
    with pytest.raises(InputError, match="budget"):
        adaptive_design(XY, _bowl, 0.5, s, budget=3)
    with pytest.raises(InputError, match="n_initial"):
        adaptive_design(XY, _bowl, 0.5, s, n_initial=2)
    with pytest.raises(InputError, match="tolerance"):
        adaptive_design(XY, _bowl, 0.5, s, tolerance=1.5)
    with pytest.raises(InputError, match="fixed"):
        adaptive_design(XY, _bowl, 0.5, s, fixed={"x3": 0.0})
    with pytest.raises(InputError, match="every factor is fixed"):
        adaptive_design(XY, _bowl, 0.5, s, fixed={"x1": 0.0, "x2": 0.0})
    with pytest.raises(InputError, match="outside"):
        adaptive_design(XY, _bowl, 0.5, s, initial=pd.DataFrame({"x1": [0.0, 2.0], "x2": [0.0, 0.0]}))
    with pytest.raises(InputError, match="no response 'y'"):
        adaptive_design(XY, lambda p, seed: {"z": 1.0}, 0.5, s)
    with pytest.raises(InputError, match="batch_size"):
        adaptive_design(XY, _bowl, 0.5, s, batch_size=0)


def test_doe_does_not_import_analysis():
    code = "import sys, doe.adaptive; print(any(m == 'analysis' or m.startswith('analysis.') for m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_no_tolerance_stop_on_the_space_filling_start_alone():
    # the study's surface over E, F at G = 0.01 (its contour 38.6 is short, at the edge F = 0.3 of
    # the box): the GP of the 7-run start claims a band of ~1 % of the box; with min_batches=0 the
    # design would stop there, before one run was placed near the contour
    from analysis.study import study_evaluator
    ev = study_evaluator()
    fs = [Factor("E", 0.01, 0.03), Factor("F", 0.3, 0.5), Factor("G", 0.01, 0.03)]
    kw = dict(response="angle_deg", fixed={"G": 0.01}, budget=12, tolerance=0.02, seed=0, n_candidates=1024)
    early = adaptive_design(fs, ev, 38.6, gp_surrogate(), min_batches=0, **kw)
    assert early.stopped == "tolerance" and early.n_runs == 7 and early.history["band_fraction"].iloc[0] <= 0.02
    r = adaptive_design(fs, ev, 38.6, gp_surrogate(), **kw)   # min_batches=1, the default
    assert r.history["band_fraction"].iloc[0] <= 0.02 and r.n_runs > 7
    assert r.history["band_fraction"].iloc[1] > 0.02          # one run near the contour widens the band
