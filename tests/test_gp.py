"""Gaussian-process surrogate (analysis.stats.gp): against scikit-learn's own predictor, Rasmussen &
Williams' closed-form leave-one-out, finite differences, the study's Table 10 pure error, and
analytic functions with known noise; degenerate inputs refused."""
import math

import numpy as np
import pandas as pd
import pytest
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, Matern, WhiteKernel

from analysis.stats.gp import KERNELS, correlation, correlation_grad, fit_gaussian_process
from analysis.stats.rsm import fit_response_surface
from doe.factors import Factor
from seedcal.data import load_table
from seedcal.errors import InputError
from seedcal.jsonio import dumps

from cli_util import run_cli

STUDY = [Factor("E", 0.01, 0.03), Factor("F", 0.3, 0.5), Factor("G", 0.01, 0.03)]
XY = [Factor("x1", -1.0, 1.0), Factor("x2", -1.0, 1.0)]


def _branin_like(z):
    """A smooth, non-quadratic analytic surface over the coded square [-1, 1]^2."""
    z = np.atleast_2d(z)
    return 40.0 + 3.0 * np.sin(2.0 * z[:, 0]) + 2.0 * np.tanh(2.5 * (z[:, 1] - 0.2)) + z[:, 0] * z[:, 1]


def _frame(Z, y):
    return pd.DataFrame({"x1": Z[:, 0], "x2": Z[:, 1], "y": y})


@pytest.fixture(scope="module")
def table9_gp():
    return fit_gaussian_process(load_table("table9_bbd_angles"), "angle_deg", STUDY, n_restarts=2, seed=0)


@pytest.mark.parametrize("name", KERNELS)
def test_correlation_equals_sklearn_kernels(name):
    rng = np.random.default_rng(1)
    A, B = rng.uniform(-1, 1, (7, 3)), rng.uniform(-1, 1, (5, 3))
    ls = np.array([0.4, 1.3, 2.2])
    ref = RBF(ls) if name == "rbf" else Matern(ls, nu={"matern52": 2.5, "matern32": 1.5}[name])
    # reference: scikit-learn's kernel classes (independent implementation)
    np.testing.assert_allclose(correlation(name, A, B, ls), ref(A, B), rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("name", KERNELS)
def test_correlation_gradient_equals_finite_differences(name):
    rng = np.random.default_rng(2)
    A, B = rng.uniform(-1, 1, (4, 2)), rng.uniform(-1, 1, (6, 2))
    B[0] = A[0]  # r = 0 included: the closed form must be finite (zero) there
    ls = np.array([0.7, 1.9])
    G = correlation_grad(name, A, B, ls)
    h = 1e-6
    for k in range(2):
        e = np.zeros(2)
        e[k] = h
        fd = (correlation(name, A + e, B, ls) - correlation(name, A - e, B, ls)) / (2 * h)
        np.testing.assert_allclose(G[:, :, k], fd, atol=1e-8)


def test_predictions_equal_sklearn_predict_with_the_fitted_kernel(table9_gp):
    g = table9_gp
    # an independent predictor: scikit-learn with the fitted kernel held fixed (optimizer=None)
    amp, ls, noise = g._amp, g._ls, g._noise
    kern = ConstantKernel(amp) * Matern(ls, nu=2.5) + WhiteKernel(noise)
    ref = GaussianProcessRegressor(kern, alpha=1e-10, optimizer=None).fit(g._Z, (g.y - g.y.mean()) / g.y.std())
    rng = np.random.default_rng(3)
    Zs = rng.uniform(-1, 1, (50, 3))
    mu, sd = ref.predict(Zs, return_std=True)
    p = g.predict_coded(pd.DataFrame(Zs, columns=["E", "F", "G"]))
    scale = g.y.std()
    np.testing.assert_allclose(p["predicted"], g.y.mean() + scale * mu, rtol=1e-10)
    # sklearn's std includes the WhiteKernel term (its diag); ours keeps f and noise apart
    np.testing.assert_allclose(p["se_fit"] ** 2 + g.noise_variance, (scale * sd) ** 2, rtol=1e-8)
    z = 1.959963984540054  # scipy.stats.norm.ppf(0.975)
    np.testing.assert_allclose(p["pi_high"] - p["predicted"], z * scale * sd, rtol=1e-8)
    np.testing.assert_allclose(p["ci_high"] - p["predicted"], z * p["se_fit"], rtol=1e-12)


def test_loo_closed_form_equals_refitting_without_each_run(table9_gp):
    # Rasmussen & Williams (2006) eq. 5.12: mu_-i = y_i - [K^-1 y]_i / [K^-1]_ii, hyperparameters held
    g = table9_gp
    kern = ConstantKernel(g._amp) * Matern(g._ls, nu=2.5) + WhiteKernel(g._noise)
    yt = (g.y - g.y.mean()) / g.y.std()
    brute = []
    for i in range(g.n_runs):
        keep = np.arange(g.n_runs) != i
        m = GaussianProcessRegressor(kern, alpha=1e-10, optimizer=None).fit(g._Z[keep], yt[keep])
        brute.append(m.predict(g._Z[i:i + 1])[0])
    np.testing.assert_allclose(g.loo_predicted, g.y.mean() + g.y.std() * np.array(brute), rtol=1e-9)


def test_mean_gradient_equals_finite_differences(table9_gp):
    g = table9_gp
    Z = np.array([[0.1, -0.3, 0.5], [0.0, 0.0, 0.0], [-0.9, 0.8, -0.2]])
    G = g.mean_gradient(Z)
    h = 1e-6
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        np.testing.assert_allclose(G[:, k], (g._mean(Z + e) - g._mean(Z - e)) / (2 * h), rtol=1e-6, atol=1e-7)
    ev = g.surface_evaluator(["E", "F"], {"G": 0.01})
    X = np.array([[0.015, 0.35], [0.025, 0.45]])
    gn = ev.grad(X)
    for k, step in enumerate((1e-7, 1e-6)):
        e = np.zeros(2)
        e[k] = step
        np.testing.assert_allclose(gn[:, k], (ev.value(X + e) - ev.value(X - e)) / (2 * step), rtol=1e-5)


def test_table9_pure_error_and_noise(table9_gp):
    g = table9_gp
    # the study's Table 10: Pure Error SS 1.23 on 4 df (the 5 centre runs; run 5 does not enter)
    assert g.pure_error_df == 4
    assert round(g.pure_error_variance * 4, 2) == 1.23
    # ML noise close to the replicate scatter (it is not interpolating the centre runs)
    assert not g.interpolating
    assert 0.5 < g.noise_variance / g.pure_error_variance < 2.0
    assert g.n_distinct == 13 and g.n_runs == 17
    out = g.to_dict()
    assert dumps(out)  # strict JSON
    assert set(out["kernel"]["length_scales"]) == {"E", "F", "G"}
    assert "pure error" in g.summary()
    assert list(g.to_frame("runs").columns[-3:]) == ["fitted", "residual", "loo_predicted"]


def test_recovers_known_noise_and_covers_the_truth():
    # analytic surface plus N(0, 0.3^2) noise, 30 Latin-hypercube-like points, each run twice
    rng = np.random.default_rng(7)
    Z = rng.uniform(-1, 1, (30, 2))
    Z = np.vstack([Z, Z])
    sd = 0.3
    y = _branin_like(Z) + rng.normal(0, sd, len(Z))
    g = fit_gaussian_process(_frame(Z, y), "y", XY, n_restarts=2, seed=1)
    # noise sd recovered within 25 % (30 replicate df alone give a chi-square 95 % band of +/-25 %)
    assert abs(g.noise_sd / sd - 1) < 0.25
    Zt = rng.uniform(-0.9, 0.9, (400, 2))
    p = g.predict_coded(pd.DataFrame(Zt, columns=["x1", "x2"]))
    truth = _branin_like(Zt)
    inside = np.mean((p["ci_low"] <= truth) & (truth <= p["ci_high"]))
    # a 95 % credible band of f should cover the true surface at most points
    assert inside > 0.85
    assert np.sqrt(np.mean((p["predicted"] - truth) ** 2)) < sd


def test_noise_free_data_is_flagged_as_interpolating():
    rng = np.random.default_rng(4)
    Z = rng.uniform(-1, 1, (20, 2))
    g = fit_gaussian_process(_frame(Z, _branin_like(Z)), "y", XY, n_restarts=1, seed=0)
    assert g.interpolating
    assert any("interpolates" in n for n in g.notes)


def test_fixed_noise_variance():
    rng = np.random.default_rng(5)
    Z = rng.uniform(-1, 1, (15, 2))
    y = _branin_like(Z) + rng.normal(0, 0.2, 15)
    g = fit_gaussian_process(_frame(Z, y), "y", XY, noise_variance=0.04, n_restarts=1)
    assert math.isclose(g.noise_variance, 0.04, rel_tol=1e-12)
    assert any("fixed" in n for n in g.notes)


def test_degenerate_inputs():
    rng = np.random.default_rng(6)
    Z = rng.uniform(-1, 1, (3, 2))
    with pytest.raises(InputError, match="3 distinct design points .* at least factors \\+ 2 = 4"):
        fit_gaussian_process(_frame(Z, _branin_like(Z)), "y", XY)
    # six runs at three points: replicates do not add distinct points
    Z6 = np.vstack([Z, Z])
    with pytest.raises(InputError, match="3 distinct design points \\(6 runs\\)"):
        fit_gaussian_process(_frame(Z6, rng.normal(size=6)), "y", XY)
    Z5 = rng.uniform(-1, 1, (6, 2))
    y5 = _branin_like(Z5)
    copied = _frame(np.vstack([Z5, Z5[2:3]]), np.append(y5, y5[2]))
    with pytest.raises(InputError, match="rows 3 and 7: the same settings and the same response"):
        fit_gaussian_process(copied, "y", XY)
    with pytest.raises(InputError, match="response is constant"):
        fit_gaussian_process(_frame(Z5, np.full(6, 2.0)), "y", XY)
    with pytest.raises(InputError, match="kernel"):
        fit_gaussian_process(_frame(Z5, y5), "y", XY, kernel="cubic")
    with pytest.raises(InputError, match="noise_variance"):
        fit_gaussian_process(_frame(Z5, y5), "y", XY, noise_variance=-1)
    cat = _frame(Z5, y5).assign(w=["a", "b"] * 3)
    with pytest.raises(InputError, match="categorical"):
        fit_gaussian_process(cat, "y", XY + [Factor("w", kind="categorical", levels=("a", "b"))])
    bad = _frame(Z5, y5)
    bad.loc[3, "y"] = np.nan
    with pytest.raises(InputError, match="row\\(s\\) 4"):
        fit_gaussian_process(bad, "y", XY)


# --- inversion on the GP: agreement with the quadratic where the quadratic fits ----------------

def _agree(gp, quad, target, fixed):
    from analysis.stats.inversion import invert
    rg, rq = invert(gp, target, fixed=fixed), invert(quad, target, fixed=fixed)
    assert rg.reachable and rq.reachable and rg.pieces == rq.pieces == 1
    free = list(rg.free)
    pts = pd.DataFrame(rg.curve, columns=free).assign(**fixed)
    pg, pq = gp.predict(pts), quad.predict(pts)
    # on the GP's contour the GP predicts the target; the quadratic's prediction there lies inside
    # the GP's 95 % credible interval of the mean, and the GP's target inside the quadratic's CI
    np.testing.assert_allclose(pg["predicted"], target, atol=1e-6)
    assert np.all((pg["ci_low"] <= pq["predicted"]) & (pq["predicted"] <= pg["ci_high"]))
    assert np.all((pq["ci_low"] <= target) & (target <= pq["ci_high"]))
    return rg, rq


def test_gp_contour_agrees_with_the_quadratic_on_table9(table9_gp):
    t = load_table("table9_bbd_angles")
    quad = fit_response_surface(t, "angle_deg", STUDY)
    lof = quad.anova.set_index("source").loc["Lack of Fit", "p"]
    assert lof > 0.05  # the quadratic fits (study, Table 10: lack of fit p = 0.4579 with run 5 reconciled)
    rg, rq = _agree(table9_gp, quad, 38.6, {"G": 0.01})  # the study's target and fixed G (section 4.3.3)
    out = rg.to_dict()
    assert out["reachable"] and out["uncertainty"] and set(out) >= {"target", "fixed", "free", "solutions", "curve",
                                                                   "ranges", "identifiable", "closest", "notes"}
    assert not rg.identifiable and rg.set_dimension == 1


def test_gp_contour_agrees_with_a_true_quadratic_and_the_closed_form_contour():
    # y = 45 + 3 x1 - 1.5 x2 - 2 x2^2 + noise 0.3, 5 x 5 grid with 4 centre replicates
    rng = np.random.default_rng(21)
    g1, g2 = np.meshgrid(np.linspace(-1, 1, 5), np.linspace(-1, 1, 5))
    Z = np.vstack([np.column_stack([g1.ravel(), g2.ravel()]), np.zeros((4, 2))])

    def f(z):
        return 45 + 3 * z[:, 0] - 1.5 * z[:, 1] - 2 * z[:, 1] ** 2
    d = _frame(Z, f(Z) + rng.normal(0, 0.3, len(Z)))
    gp = fit_gaussian_process(d, "y", XY, n_restarts=2, seed=0)
    quad = fit_response_surface(d, "y", XY)
    assert quad.anova.set_index("source").loc["Lack of Fit", "p"] > 0.05
    rg, _ = _agree(gp, quad, 44.0, {})
    # closed-form contour: x1 = (44 - 45 + 1.5 x2 + 2 x2^2) / 3; the GP's within 0.1 coded of it
    x1, x2 = rg.curve[:, 0], rg.curve[:, 1]
    assert np.max(np.abs(x1 - (44 - 45 + 1.5 * x2 + 2 * x2 ** 2) / 3)) < 0.1


def test_unreachable_target_on_a_gp(table9_gp):
    from analysis.stats.inversion import invert
    r = invert(table9_gp, 60.0, fixed={"G": 0.01})
    assert not r.reachable and r.to_dict()["reachable"] is False
    assert r.closest is not None and r.closest["predicted"] < 60


# --- command line: seedcal fit / invert --surrogate gp ------------------------------------------

RANGES = ["--factor", "E=0.01:0.03", "--factor", "F=0.3:0.5", "--factor", "G=0.01:0.03"]


def test_cli_fit_gp_json_is_the_api_object(table9_csv, tmp_path, capsys):
    import json
    out_file = tmp_path / "gp.json"
    rc, out, err = run_cli(["fit", table9_csv, "--response", "angle_deg", *RANGES, "--surrogate", "gp", "--restarts", "1",
                         "--json", "--out", out_file], capsys)
    assert rc == 0 and out.count("\n") == 1
    got = json.loads(out, parse_constant=lambda c: pytest.fail(f"non-strict JSON constant {c}"))
    api = fit_gaussian_process(load_table("table9_bbd_angles"), "angle_deg", STUDY, n_restarts=1, seed=0).to_dict()
    assert got["surrogate"] == "gp"
    assert got["kernel"]["noise_variance"] == pytest.approx(api["kernel"]["noise_variance"], rel=1e-9)
    assert got["kernel"]["length_scales"] == pytest.approx(api["kernel"]["length_scales"], rel=1e-9)
    assert json.loads(out_file.read_text()) == got


def test_cli_invert_gp_has_the_invert_shape(table9_csv, capsys):
    import json
    rc, out, _ = run_cli(["invert", table9_csv, "--response", "angle_deg", "--target", "38.6", "--fix", "G=0.01", *RANGES,
                       "--surrogate", "gp", "--restarts", "1", "--json"], capsys)
    assert rc == 0
    d = json.loads(out)
    rc, out, _ = run_cli(["invert", table9_csv, "--response", "angle_deg", "--target", "38.6", "--fix", "G=0.01", *RANGES,
                       "--json"], capsys)
    q = json.loads(out)
    assert set(d) == set(q) and d["reachable"] is True and d["uncertainty"]
    rc, out, _ = run_cli(["invert", table9_csv, "--response", "angle_deg", "--target", "60", "--fix", "G=0.01", *RANGES,
                       "--surrogate", "gp", "--restarts", "0", "--json"], capsys)
    assert rc == 0 and json.loads(out)["reachable"] is False


def test_cli_gp_bad_input_is_one_line_exit_2(table9_csv, tmp_path, capsys):
    rc, out, err = run_cli(["fit", table9_csv, "--response", "angle_deg", "--surrogate", "gp", "--reduce"], capsys)
    assert rc == 2 and out == "" and err.count("\n") == 1 and "--reduce" in err
    rc, _, err = run_cli(["fit", table9_csv, "--response", "angle_deg", "--surrogate", "gp", "--kernel", "x"], capsys)
    assert rc == 2 and "--kernel" in err
    few = tmp_path / "few.csv"
    load_table("table9_bbd_angles").iloc[[0, 1, 2, 3]].to_csv(few, index=False)
    rc, _, err = run_cli(["fit", few, "--response", "angle_deg", *RANGES, "--surrogate", "gp"], capsys)
    assert rc == 2 and "distinct design points" in err and err.count("\n") == 1


def test_contour_band_edges_and_half_width(table9_gp):
    from analysis.stats.gp import contour_band
    from analysis.stats.inversion import invert
    band = contour_band(table9_gp, 38.6, {"G": 0.01})
    assert len(band.contour) == 1 and band.edges and 0 < band.band_fraction < 1
    half = np.array([0.01, 0.1])  # half ranges of E and F
    C = band.contour[0] / half
    E = np.vstack(band.edges) / half
    # the linearised half-width z sd / |grad| is the coded distance from the contour to the band's edge
    dist = np.min(np.linalg.norm(E[:, None, :] - C[None, :, :], axis=2), axis=1)
    assert np.median(dist) == pytest.approx(np.median(band.half_width), rel=0.25)
    # the band's reach in F is the inversion's prediction-interval band (same 201 x 201 grid, other code)
    inv = invert(table9_gp, 38.6, fixed={"G": 0.01})
    step = 0.2 / 200
    assert abs(np.vstack(band.edges)[:, 1].max() - inv.uncertainty["F"][1]) <= step
    assert band.to_dict()["reachable"] and "branch" in band.summary()
    none = contour_band(table9_gp, 60.0, {"G": 0.01})
    assert none.to_dict()["reachable"] is False and none.half_width.size == 0
    with pytest.raises(InputError, match="two free factors"):
        contour_band(table9_gp, 38.6)
