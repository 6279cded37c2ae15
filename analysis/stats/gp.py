"""Gaussian-process surrogate over the coded factors: `fit_gaussian_process` and its results.

The model (Rasmussen & Williams 2006, "Gaussian Processes for Machine Learning", ch. 2 and 5):
the response, standardised to zero mean and unit variance, is y = f(z) + e with z the coded
factors (-1..+1, the same coding as the quadratic fit), f ~ GP(0, s^2 k(z, z')) with an
anisotropic Matern 5/2 (default), Matern 3/2 or squared-exponential (RBF) correlation, one
length scale per factor [coded units], and e ~ N(0, sigma^2) white noise: the packing scatter
that replicated DEM runs measure. s^2, the length scales and sigma^2 are chosen by maximum
marginal likelihood (scikit-learn's `GaussianProcessRegressor`, L-BFGS-B, restarts from
log-uniform random starts, seeded).

Predictions are computed here from the fitted kernel (R&W Algorithm 2.1, Cholesky), so the
latent part and the noise are kept apart:

- ``predicted`` = posterior mean of f, ``se_fit`` = posterior sd of f;
- ``ci_low``/``ci_high`` = mean -/+ z se_fit: the credible interval of the mean response;
- ``pi_low``/``pi_high`` = mean -/+ z sqrt(se_fit^2 + sigma^2): a new run's predictive interval;

z the normal quantile (the same columns as `ResponseSurfaceFit.predict`). The hyperparameters
are plugged in at their maximum-likelihood values (not integrated over), so the intervals are
somewhat narrow for small designs; the fit's `notes` say so.

Degenerate data are refused (InputError), never interpolated silently: fewer distinct points
than factors + 2, copied rows (same settings and same response), a constant response,
categorical factors. A fit whose noise level ends at its lower bound interpolates the data;
it is flagged (`interpolating`) and explained in `notes`.
"""
from __future__ import annotations

import math
import warnings
from typing import Mapping, Sequence

import numpy as np
import pandas as pd
from scipy import linalg, stats

from analysis.stats.rsm import factor_names, response_values
from doe.coding import coded_points, resolve_coding
from doe.factors import Factor, as_jsonable_factors
from seedcal.checks import positive
from seedcal.errors import InputError
from seedcal.provenance import stamp
from seedcal.jsonio import to_jsonable

__all__ = ["fit_gaussian_process", "GaussianProcessFit", "KERNELS", "gp_surrogate", "contour_band", "ContourBand"]

KERNELS = ("matern52", "matern32", "rbf")
_NU = {"matern52": 2.5, "matern32": 1.5, "rbf": math.inf}
_JITTER = 1e-10  # added to the kernel diagonal for the Cholesky factor [standardised units^2]
# Bounds of the hyperparameters, response standardised to unit variance, factors coded -1..+1.
# A length scale below 0.1 (one twentieth of the range) would let f wiggle between the design
# points; a noise variance below 1e-6 of the response variance is interpolation.
SIGNAL_BOUNDS = (1e-2, 1e2)
LENGTH_SCALE_BOUNDS = (0.1, 100.0)
NOISE_BOUNDS = (1e-6, 10.0)
_AT_BOUND = 1.02  # a hyperparameter within 2 % of a bound (in ratio) is reported as at the bound


def _kernel(name: str, d: int, length_scale_bounds, noise_bounds, noise_fixed: float | None):
    from sklearn.gaussian_process.kernels import RBF, ConstantKernel, Matern, WhiteKernel
    ls = np.ones(d)
    corr = RBF(ls, length_scale_bounds) if name == "rbf" else Matern(ls, length_scale_bounds, nu=_NU[name])
    if noise_fixed is None:
        noise = WhiteKernel(1e-2, noise_bounds)
    else:
        noise = WhiteKernel(noise_fixed, "fixed")
    return ConstantKernel(1.0, SIGNAL_BOUNDS) * corr + noise


def correlation(name: str, A: np.ndarray, B: np.ndarray, ls: np.ndarray) -> np.ndarray:
    """Correlation matrix k(a_i, b_j) (unit variance) of the named kernel."""
    D = (A[:, None, :] - B[None, :, :]) / ls
    r2 = np.einsum("ijk,ijk->ij", D, D)
    if name == "rbf":
        return np.exp(-0.5 * r2)
    r = np.sqrt(r2)
    if name == "matern52":
        s = math.sqrt(5.0) * r
        return (1.0 + s + s * s / 3.0) * np.exp(-s)
    s = math.sqrt(3.0) * r
    return (1.0 + s) * np.exp(-s)


def correlation_grad(name: str, A: np.ndarray, B: np.ndarray, ls: np.ndarray) -> np.ndarray:
    """d k(a_i, b_j) / d a_ik, shape (len(A), len(B), d): closed form, finite at r = 0.

    RBF: -k (a - b)/l^2. Matern 5/2: -(5/3)(1 + sqrt5 r) exp(-sqrt5 r) (a - b)/l^2.
    Matern 3/2: -3 exp(-sqrt3 r) (a - b)/l^2 (r the scaled distance).
    """
    diff = A[:, None, :] - B[None, :, :]
    D = diff / ls
    r = np.sqrt(np.einsum("ijk,ijk->ij", D, D))
    if name == "rbf":
        g = np.exp(-0.5 * r * r)
    elif name == "matern52":
        g = (5.0 / 3.0) * (1.0 + math.sqrt(5.0) * r) * np.exp(-math.sqrt(5.0) * r)
    else:
        g = 3.0 * np.exp(-math.sqrt(3.0) * r)
    return -g[:, :, None] * diff / ls ** 2


class GaussianProcessFit:
    """A Gaussian-process surrogate fitted in coded units.

    Attributes
    ----------
    response : str
    factors : tuple of Factor
        The coding (low/high are the natural values coded -1/+1).
    coding_source : dict
    kernel : str
        ``matern52``, ``matern32`` or ``rbf``.
    n_runs, n_distinct : int
        Runs, and distinct design points among them.
    y : ndarray
        The response per run [response units].
    coded : DataFrame
        The coded design (one column per factor).
    signal_variance : float
        Variance of f [response units^2].
    length_scales : dict
        ``{factor: length scale}`` [coded units]; a long one means the response hardly changes
        with that factor.
    noise_variance, noise_sd : float
        Fitted white-noise variance and its root [response units^2, response units].
    pure_error_variance : float or None
        Variance among replicated runs (None without replicates) [response units^2].
    pure_error_df : int
    log_marginal_likelihood : float
        At the fitted hyperparameters (standardised response, as scikit-learn reports it).
    interpolating : bool
        The noise ended at its lower bound: the surface passes through the data.
    fitted, resid : ndarray
        Posterior mean at the runs, and y minus it [response units].
    loo_predicted, loo_resid : ndarray
        Leave-one-out predictions (closed form, R&W eq. 5.12, hyperparameters held) [response units].
    loo_sd : ndarray
        Their predictive sd, ``sigma_-i = 1 / sqrt([K^-1]_ii)`` (R&W eq. 5.12, noise included):
        ``loo_resid / loo_sd`` are the standardised LOO residuals [response units].
    notes : list of str
    seed, n_restarts : int
    """

    surrogate = "gp"

    def __init__(self, *, response, factors, coding_source, kernel, Z, y, coded, data, gpr, noise_fixed,
                 seed, n_restarts, notes, where):
        self.response = response
        self.factors = tuple(factors)
        self.coding_source = dict(coding_source)
        self.kernel = kernel
        self.where = where
        self.data = data
        self.coded = coded
        self._Z = np.asarray(Z, dtype=float)
        self.y = np.asarray(y, dtype=float)
        self.n_runs = len(y)
        self.n_distinct = len({tuple(np.round(z, 9)) for z in self._Z})
        self.seed = int(seed)
        self.n_restarts = int(n_restarts)
        self._ymean = float(np.mean(y))
        self._yscale = float(np.std(y))
        k = gpr.kernel_
        self._amp = float(k.k1.k1.constant_value)
        self._ls = np.atleast_1d(np.asarray(k.k1.k2.length_scale, dtype=float)) * np.ones(self._Z.shape[1])
        self._noise = float(k.k2.noise_level)
        self.log_marginal_likelihood = float(gpr.log_marginal_likelihood_value_)
        self.signal_variance = self._amp * self._yscale ** 2
        self.length_scales = {f.name: float(v) for f, v in zip(self.factors, self._ls)}
        self.noise_variance = self._noise * self._yscale ** 2
        self.noise_sd = math.sqrt(self.noise_variance)
        # R&W Algorithm 2.1 on the standardised response
        K = self._amp * correlation(kernel, self._Z, self._Z, self._ls)
        K[np.diag_indices_from(K)] += self._noise + _JITTER
        self._L = linalg.cholesky(K, lower=True)
        yt = (self.y - self._ymean) / self._yscale
        self._alpha = linalg.cho_solve((self._L, True), yt)
        Kinv = linalg.cho_solve((self._L, True), np.eye(len(yt)))
        loo_t = yt - self._alpha / np.diag(Kinv)  # R&W eq. 5.12
        self.loo_predicted = self._ymean + self._yscale * loo_t
        self.loo_resid = self.y - self.loo_predicted
        self.loo_sd = self._yscale * np.sqrt(1.0 / np.diag(Kinv))
        self.fitted = self._mean(self._Z)
        self.resid = self.y - self.fitted
        self.pure_error_variance, self.pure_error_df = _pure_error(self._Z, self.y)
        self.notes = list(notes)
        self.interpolating = False
        self._bound_notes(noise_fixed)

    # -- diagnostics of the fit -------------------------------------------------------------
    def _bound_notes(self, noise_fixed):
        notes = self.notes
        lo, hi = LENGTH_SCALE_BOUNDS
        for name, v in self.length_scales.items():
            if v >= hi / _AT_BOUND:
                notes.append(f"length scale of {name!r} at its upper bound ({hi:g} coded units): the response "
                             f"shows no dependence on {name!r} the data can resolve")
            elif v <= lo * _AT_BOUND:
                notes.append(f"length scale of {name!r} at its lower bound ({lo:g} coded units): the data ask for "
                             f"more wiggle than the design can resolve; treat predictions between runs with care")
        if noise_fixed is None:
            if self._noise <= NOISE_BOUNDS[0] * _AT_BOUND:
                self.interpolating = True
                notes.append("the fitted noise variance is at its lower bound: the GP interpolates the data "
                             "(every run's scatter is taken as signal); replicate runs to measure the scatter, "
                             "or give the noise variance (noise=...)")
            elif self._noise >= NOISE_BOUNDS[1] / _AT_BOUND:
                notes.append("the fitted noise variance is at its upper bound: the data show no signal above the "
                             "noise")
        else:
            notes.append(f"noise variance fixed at {self.noise_variance:.6g} (not fitted)")
        if self.pure_error_variance is None:
            notes.append("no replicated runs: the noise level is identified only through the smoothness of the "
                         "surface (weakly for small designs)")
        else:
            notes.append(f"pure error from replicates: variance {self.pure_error_variance:.6g} on "
                         f"{self.pure_error_df} df; fitted noise variance {self.noise_variance:.6g}")
        notes.append("intervals use the maximum-likelihood hyperparameters as if known (plug-in): they do not "
                     "include the hyperparameters' own uncertainty")

    # -- prediction -----------------------------------------------------------------------------
    def _coded_array(self, points, coded: bool, where: str) -> tuple[np.ndarray, pd.Index]:
        return coded_points(points, self.factors, where=where, coded=coded)

    def _mean(self, Z: np.ndarray) -> np.ndarray:
        Ks = self._amp * correlation(self.kernel, np.atleast_2d(Z), self._Z, self._ls)
        return self._ymean + self._yscale * (Ks @ self._alpha)

    posterior_mean = _mean   # (the mean alone: the inversion's walk needs no sd)

    def mean_and_sd(self, Z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Posterior mean and sd of f at coded points `Z` (n, d) [response units]."""
        Z = np.atleast_2d(np.asarray(Z, dtype=float))
        Ks = self._amp * correlation(self.kernel, Z, self._Z, self._ls)
        mean = self._ymean + self._yscale * (Ks @ self._alpha)
        v = linalg.solve_triangular(self._L, Ks.T, lower=True)
        var = self._amp - np.einsum("ij,ij->j", v, v)
        return mean, self._yscale * np.sqrt(np.maximum(var, 0.0))

    def mean_gradient(self, Z: np.ndarray) -> np.ndarray:
        """Gradient of the posterior mean with respect to the coded factors, (n, d) [response units]."""
        Z = np.atleast_2d(np.asarray(Z, dtype=float))
        G = self._amp * correlation_grad(self.kernel, Z, self._Z, self._ls)
        return self._yscale * np.einsum("ijk,j->ik", G, self._alpha)

    def _predict(self, Z: np.ndarray, index, alpha: float) -> pd.DataFrame:
        if not (isinstance(alpha, (int, float)) and 0 < alpha < 1):
            raise InputError(f"alpha must be between 0 and 1, got {alpha!r}")
        mean, sd = self.mean_and_sd(Z)
        z = float(stats.norm.ppf(1 - alpha / 2))
        sp = np.sqrt(sd ** 2 + self.noise_variance)
        return pd.DataFrame({"predicted": mean, "se_fit": sd, "ci_low": mean - z * sd, "ci_high": mean + z * sd,
                             "pi_low": mean - z * sp, "pi_high": mean + z * sp}, index=index)

    def predict(self, points: pd.DataFrame, alpha: float = 0.05) -> pd.DataFrame:
        """Predictions at natural-unit points with 100(1-alpha) % credible and predictive intervals.

        Columns predicted, se_fit, ci_low, ci_high, pi_low, pi_high [response units], as
        `ResponseSurfaceFit.predict`: ``ci`` is for the mean response (f), ``pi`` for a new run
        (f plus the noise).
        """
        Z, index = self._coded_array(points, coded=False, where="predict")
        return self._predict(Z, index, alpha)

    def predict_coded(self, coded: pd.DataFrame, alpha: float = 0.05) -> pd.DataFrame:
        """As `predict`, at coded points (factors at -1..+1)."""
        Z, index = self._coded_array(coded, coded=True, where="predict_coded")
        return self._predict(Z, index, alpha)

    def surface_evaluator(self, free: Sequence[str], fixed: Mapping[str, float]):
        """The posterior mean as a function of the `free` factors' natural values, the others held
        at `fixed` (natural units): an object with ``value(X)`` and ``grad(X)`` over (n, len(free))
        arrays, the interface `analysis.stats.inversion` traces level sets with."""
        return PosteriorSurface(self, free, fixed)

    # -- statistics -------------------------------------------------------------------------------
    @property
    def fit_statistics(self) -> dict:
        """noise_sd, mean, r2 (at the runs), loo_rmse, pred_r2 (1 - LOO PRESS / SS total)."""
        sst = float(np.sum((self.y - self.y.mean()) ** 2))
        press = float(np.sum(self.loo_resid ** 2))
        return {"noise_sd": self.noise_sd, "mean": float(self.y.mean()),
                "r2": 1.0 - float(np.sum(self.resid ** 2)) / sst,
                "loo_rmse": math.sqrt(press / self.n_runs), "press": press, "pred_r2": 1.0 - press / sst}

    # -- output -----------------------------------------------------------------------------------
    def to_frame(self, table: str = "kernel") -> pd.DataFrame:
        """One table: ``kernel`` (hyperparameters), ``fit`` (statistics), ``runs`` (per run)."""
        if table == "kernel":
            rows = [("signal_variance", "", self.signal_variance)]
            rows += [("length_scale", n, v) for n, v in self.length_scales.items()]
            rows += [("noise_variance", "", self.noise_variance)]
            return pd.DataFrame(rows, columns=["parameter", "factor", "value"])
        if table == "fit":
            return pd.DataFrame({"statistic": list(self.fit_statistics), "value": list(self.fit_statistics.values())})
        if table == "runs":
            out = self.data.copy()
            out["fitted"] = self.fitted
            out["residual"] = self.resid
            out["loo_predicted"] = self.loo_predicted
            return out
        raise InputError(f"to_frame: unknown table {table!r} (kernel, fit, runs)")

    def to_dict(self) -> dict:
        """Strict-JSON-able description (the `seedcal fit --surrogate gp --json` object)."""
        d = {
            "surrogate": "gp",
            "response": self.response,
            "n_runs": self.n_runs,
            "n_distinct": self.n_distinct,
            "model": f"gp-{self.kernel}",
            "factors": as_jsonable_factors(self.factors),
            "kernel": {"name": self.kernel, "signal_variance": self.signal_variance,
                       "length_scales": dict(self.length_scales), "noise_variance": self.noise_variance,
                       "noise_sd": self.noise_sd},
            "log_marginal_likelihood": self.log_marginal_likelihood,
            "fit": dict(self.fit_statistics),
            "pure_error": {"variance": self.pure_error_variance, "df": self.pure_error_df},
            "interpolating": bool(self.interpolating),
            "notes": list(self.notes),
        }
        d["provenance"] = stamp({"response": self.response, "kernel": self.kernel, "factors": d["factors"],
                                 "n_restarts": self.n_restarts}, self.seed)
        return d

    def summary(self) -> str:
        lines = [f"Gaussian process: {self.response} ~ GP({self.kernel}) + noise, {self.n_runs} runs "
                 f"({self.n_distinct} distinct points)"]
        lines += ["  " + f.describe() + f"  [coding: {self.coding_source.get(f.name, '')}]" for f in self.factors]
        lines += ["", f"{'Signal sd':<22}{math.sqrt(self.signal_variance):>12.5g}"]
        lines += [f"{'Length scale ' + n:<22}{v:>12.5g}  (coded)" for n, v in self.length_scales.items()]
        lines += [f"{'Noise sd':<22}{self.noise_sd:>12.5g}"]
        if self.pure_error_variance is not None:
            lines.append(f"{'Pure-error sd':<22}{math.sqrt(self.pure_error_variance):>12.5g}  ({self.pure_error_df} df)")
        lines.append(f"{'Log marginal lik.':<22}{self.log_marginal_likelihood:>12.5g}")
        for k, v in self.fit_statistics.items():
            lines.append(f"{k:<22}{v:>12.5g}")
        lines += [f"note: {n}" for n in self.notes]
        return "\n".join(lines)

    def __repr__(self) -> str:
        return f"<GaussianProcessFit {self.response} ~ GP({self.kernel}): {self.n_runs} runs>"

    def _repr_html_(self) -> str:
        notes = "".join(f"<li>{n}</li>" for n in self.notes)
        return (f"<h4>{self.response} ~ GP({self.kernel}) ({self.n_runs} runs)</h4>"
                + self.to_frame("kernel").to_html(index=False) + self.to_frame("fit").to_html(index=False)
                + (f"<ul>{notes}</ul>" if notes else ""))


class PosteriorSurface:
    """Posterior mean over the free factors in natural units (value and gradient), for any fit
    with ``factors``, ``posterior_mean(Z)`` and ``mean_gradient(Z)`` in coded units (a GP, a
    multi-fidelity fit): what `analysis.stats.inversion.invert` walks."""

    def __init__(self, fit: GaussianProcessFit, free, fixed):
        self.fit = fit
        names = [f.name for f in fit.factors]
        self._free_idx = [names.index(n) for n in free]
        fmap = {f.name: f for f in fit.factors}
        self._base = np.array([0.0 if f.name in free else float(f.to_coded(fixed[f.name])) for f in fit.factors])
        self.centre = np.array([fmap[n].centre for n in free])
        self.half = np.array([fmap[n].half_range for n in free])

    def _Z(self, X):
        X = np.atleast_2d(np.asarray(X, dtype=float))
        Z = np.tile(self._base, (len(X), 1))
        Z[:, self._free_idx] = (X - self.centre) / self.half
        return Z

    def value(self, X) -> np.ndarray:
        return self.fit.posterior_mean(self._Z(X))

    def grad(self, X) -> np.ndarray:
        return self.fit.mean_gradient(self._Z(X))[:, self._free_idx] / self.half


def _pure_error(Z: np.ndarray, y: np.ndarray):
    groups: dict = {}
    for z, v in zip(np.round(Z, 9), y):
        groups.setdefault(tuple(z), []).append(v)
    ss = sum(float(np.sum((np.asarray(g) - np.mean(g)) ** 2)) for g in groups.values() if len(g) > 1)
    df = sum(len(g) - 1 for g in groups.values())
    return (ss / df, df) if df > 0 else (None, 0)


def fit_gaussian_process(data: pd.DataFrame, response: str, factors: Sequence[Factor] | None = None, *,
                         kernel: str = "matern52", noise_variance: float | None = None, n_restarts: int = 5,
                         seed: int = 0, sidecar: Sequence[Factor] | None = None,
                         where: str = "data") -> GaussianProcessFit:
    """Fit a Gaussian-process surrogate by maximum marginal likelihood, in coded units.

    Parameters
    ----------
    data : DataFrame
        One row per run: numeric factor columns (natural units, or ``<factor>__coded``) and the
        response column.
    response : str
        Response column [response units].
    factors : sequence of Factor (or names), optional
        Factors and their coding, with the same precedence as `fit_response_surface`.
    kernel : {"matern52", "matern32", "rbf"}
        Correlation function, anisotropic (one length scale per factor).
    noise_variance : float, optional
        Known noise variance (e.g. measured by replicated DEM packings) [response units^2];
        default: fitted by maximum likelihood together with the other hyperparameters.
    n_restarts : int
        Restarts of the likelihood optimiser from random starts (0: one start).
    seed : int
        Seed of the restarts (recorded in the provenance).
    sidecar : sequence of Factor, optional
    where : str
        Name of the data's origin for messages.

    Raises
    ------
    InputError
        Unknown columns, non-numeric or missing cells, categorical factors, fewer distinct
        points than factors + 2, copied rows, a constant response.
    """
    if kernel not in KERNELS:
        raise InputError(f"kernel: {kernel!r} is not one of {', '.join(KERNELS)}")
    if not isinstance(n_restarts, (int, np.integer)) or n_restarts < 0:
        raise InputError(f"n_restarts: must be a non-negative integer, got {n_restarts!r}")
    if not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"seed: must be a non-negative integer, got {seed!r}")
    if not isinstance(data, pd.DataFrame):
        raise InputError(f"{where}: data must be a pandas DataFrame, got {type(data).__name__}")
    if len(data) == 0:
        raise InputError(f"{where}: no runs")
    frame = data.reset_index(drop=True)
    y = response_values(frame, response, where)
    names, options, notes = factor_names(frame, response, factors, sidecar, None)
    if response in names:
        raise InputError(f"{where}: column {response!r} is both the response and a factor")
    coding = resolve_coding(frame, names, options=options, sidecar=sidecar, where=where)
    notes = list(notes) + list(coding.notes)
    cat = [f.name for f in coding.factors if not f.is_numeric]
    if cat:
        raise InputError(f"{where}: factor {cat[0]!r} is categorical; the Gaussian process takes numeric factors "
                         f"only (fit one per level, or use the quadratic)")
    Z = np.column_stack([coding.coded[f.name].to_numpy(dtype=float) for f in coding.factors])
    d = Z.shape[1]
    keys = [tuple(z) for z in np.round(Z, 9)]
    n_distinct = len(set(keys))
    if n_distinct < d + 2:
        raise InputError(f"{where}: {n_distinct} distinct design points ({len(y)} runs) for {d} factors; a Gaussian "
                         f"process needs at least factors + 2 = {d + 2} distinct points")
    seen: dict = {}
    for i, (k, v) in enumerate(zip(keys, y)):
        if (k, v) in seen:
            raise InputError(f"{where}, rows {seen[(k, v)] + 1} and {i + 1}: the same settings and the same response "
                             f"{v:g}: a copied row, not a replicate (it would understate the noise); drop one")
        seen[(k, v)] = i
    if float(np.ptp(y)) == 0.0:
        raise InputError(f"{where}, column {response!r}: the response is constant ({y[0]:g}); nothing to fit")
    scale = float(np.std(y))
    noise_fixed = None
    if noise_variance is not None:
        noise_fixed = positive(noise_variance, "noise_variance [response units^2]") / scale ** 2
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.gaussian_process import GaussianProcessRegressor

    gpr = GaussianProcessRegressor(kernel=_kernel(kernel, d, LENGTH_SCALE_BOUNDS, NOISE_BOUNDS, noise_fixed),
                                   alpha=_JITTER, normalize_y=False, n_restarts_optimizer=int(n_restarts),
                                   random_state=int(seed))
    with warnings.catch_warnings():
        # hyperparameters at a bound are reported in notes, in the field's words
        warnings.simplefilter("ignore", ConvergenceWarning)
        gpr.fit(Z, (y - y.mean()) / scale)
    return GaussianProcessFit(response=response, factors=coding.factors, coding_source=coding.source, kernel=kernel,
                              Z=Z, y=y, coded=coding.coded, data=frame, gpr=gpr, noise_fixed=noise_fixed,
                              seed=seed, n_restarts=n_restarts, notes=notes, where=where)


class _CodedModel:
    """A fitted GP seen through `doe.adaptive`'s protocol: predict(Z) -> (mean, sd of f)."""

    def __init__(self, fit: GaussianProcessFit):
        self.fit = fit

    def predict(self, Z):
        return self.fit.mean_and_sd(Z)


def gp_surrogate(kernel: str = "matern52", n_restarts: int = 2, seed: int = 0,
                 noise_variance: float | None = None):
    """A surrogate factory for `doe.adaptive.adaptive_design`: ``(Z, y) -> model`` fitting
    `fit_gaussian_process` on coded points Z (n, d) [coded units] and responses y, with
    ``model.predict(Z) -> (mean, sd)`` the posterior of f. Rows repeating both the settings and
    the response (a deterministic evaluator run twice at one point) are kept once: they carry no
    new information about f or the noise."""
    if kernel not in KERNELS:
        raise InputError(f"kernel: {kernel!r} is not one of {', '.join(KERNELS)}")

    def factory(Z, y):
        Z = np.atleast_2d(np.asarray(Z, dtype=float))
        y = np.asarray(y, dtype=float)
        names = [f"z{i + 1}" for i in range(Z.shape[1])]
        frame = pd.DataFrame(Z, columns=names).assign(y=y)
        frame = frame.loc[~frame.round(12).duplicated()]
        fit = fit_gaussian_process(frame, "y", [Factor(n, -1.0, 1.0) for n in names], kernel=kernel,
                                   noise_variance=noise_variance, n_restarts=n_restarts, seed=seed,
                                   where="adaptive design")
        return _CodedModel(fit)

    # what identifies this surrogate (an adaptive campaign stores it and checks it on resume)
    factory.config = {"surrogate": "gp", "kernel": kernel, "n_restarts": int(n_restarts), "seed": int(seed),
                      "noise_variance": None if noise_variance is None else float(noise_variance)}
    return factory


class ContourBand:
    """The target contour of a GP and its credible band (two free factors).

    Attributes
    ----------
    target : float
        [response units]
    free : tuple of str
        The two free factors (columns of the curves) [natural units].
    fixed : dict
        The other factors' values [natural units].
    interval : str
        ``pi`` (a new run's predictive interval, default) or ``ci`` (the mean response's).
    alpha : float
    contour : list of ndarray
        Branches of the contour mean = target, each (n, 2) [natural units].
    edges : list of ndarray
        Branches of the band's edges: where the interval's lower or upper end equals the target.
    band_fraction : float
        Share of the box (on the grid) where the target lies inside the interval.
    half_width : ndarray
        At each contour point (branches concatenated), the band's half-width normal to the
        contour, z sd / |grad mean|, in coded units (1 = half the factor range).
    notes : tuple of str
    """

    def __init__(self, **kw):
        self.__dict__.update(kw)

    def to_frame(self) -> pd.DataFrame:
        """Contour points (branch, the free factors) with the band half-width there."""
        rows = []
        for b, c in enumerate(self.contour):
            rows.append(pd.DataFrame(c, columns=list(self.free)).assign(branch=b + 1))
        out = pd.concat(rows, ignore_index=True) if rows else pd.DataFrame(columns=[*self.free, "branch"])
        out["half_width_coded"] = self.half_width
        return out

    def to_dict(self) -> dict:
        return to_jsonable({"target": self.target, "free": list(self.free), "fixed": dict(self.fixed),
                            "interval": self.interval, "alpha": self.alpha, "reachable": bool(len(self.contour)),
                            "contour": [c.tolist() for c in self.contour], "edges": [e.tolist() for e in self.edges],
                            "band_fraction": self.band_fraction,
                            "half_width_coded": {"min": float(self.half_width.min()) if self.half_width.size else None,
                                                 "max": float(self.half_width.max()) if self.half_width.size else None},
                            "notes": list(self.notes)})

    def summary(self) -> str:
        hw = (f"half-width {self.half_width.min():.3g} .. {self.half_width.max():.3g} coded units"
              if self.half_width.size else "no contour inside the box")
        lines = [f"Contour {self.target:g} of the GP over {', '.join(self.free)} "
                 f"(fixed: {', '.join(f'{k} = {v:g}' for k, v in self.fixed.items()) or 'none'}): "
                 f"{len(self.contour)} branch(es); band ({self.interval}, {100 * (1 - self.alpha):g} %) covers "
                 f"{100 * self.band_fraction:.1f} % of the box; {hw}"]
        lines += [f"note: {n}" for n in self.notes]
        return "\n".join(lines)

    def __repr__(self):
        return f"<ContourBand {self.target:g}: {len(self.contour)} branch(es), band {100 * self.band_fraction:.1f} % of box>"


def contour_band(fit: GaussianProcessFit, target: float, fixed: Mapping[str, float] | None = None,
                 alpha: float = 0.05, interval: str = "pi", grid: int = 201) -> ContourBand:
    """The contour mean = `target` of a GP over two free factors, with its credible band.

    The band is the set of settings whose `interval` (``pi``: a new run's predictive interval,
    ``ci``: the mean response's credible interval) contains the target; its edges are the
    contours where the interval's ends equal the target (traced with contourpy on a `grid` x
    `grid` grid of the box, as `analysis.stats.inversion` traces the contour).
    """
    import contourpy
    if not isinstance(fit, GaussianProcessFit):
        raise InputError("contour_band: needs a GaussianProcessFit (analysis.stats.gp.fit_gaussian_process)")
    if interval not in ("pi", "ci"):
        raise InputError(f"interval: 'pi' or 'ci', got {interval!r}")
    if not (isinstance(alpha, (int, float)) and 0 < alpha < 1):
        raise InputError(f"alpha must be between 0 and 1, got {alpha!r}")
    try:
        target = float(target)
    except (TypeError, ValueError):
        raise InputError(f"target: {target!r} is not a number") from None
    fixed = dict(fixed or {})
    fmap = {f.name: f for f in fit.factors}
    for k, v in fixed.items():
        if k not in fmap:
            raise InputError(f"fixed: {k!r} is not a factor ({', '.join(fmap)})")
        if not (fmap[k].low <= float(v) <= fmap[k].high):
            raise InputError(f"fixed: {k}={v} is outside its range {fmap[k].low:g}..{fmap[k].high:g}")
        fixed[k] = float(v)
    free = [f.name for f in fit.factors if f.name not in fixed]
    if len(free) != 2:
        raise InputError(f"contour_band: needs exactly two free factors, got {len(free)} ({', '.join(free)}); "
                         f"fix the others")
    a0 = np.linspace(fmap[free[0]].low, fmap[free[0]].high, grid)
    a1 = np.linspace(fmap[free[1]].low, fmap[free[1]].high, grid)
    X = np.column_stack([m.ravel() for m in np.meshgrid(a0, a1, indexing="ij")])
    pts = pd.DataFrame(X, columns=free).assign(**fixed)
    p = fit.predict(pts, alpha=alpha)
    lo, hi = p[f"{interval}_low"].to_numpy(), p[f"{interval}_high"].to_numpy()
    shape = (grid, grid)

    def lines(values):
        gen = contourpy.contour_generator(a0, a1, values.reshape(shape).T, line_type=contourpy.LineType.Separate)
        return [np.asarray(line, dtype=float) for line in gen.lines(target) if len(line) >= 2]

    contour = lines(p["predicted"].to_numpy())
    edges = lines(lo) + lines(hi)
    frac = float(np.mean((lo <= target) & (target <= hi)))
    if contour:
        C = np.vstack(contour)
        ev = fit.surface_evaluator(free, fixed)
        g_coded = ev.grad(C) * ev.half
        q = fit.predict(pd.DataFrame(C, columns=free).assign(**fixed), alpha=alpha)
        z = float(stats.norm.ppf(1 - alpha / 2))
        sd = q["se_fit"].to_numpy() if interval == "ci" else (q["pi_high"] - q["predicted"]).to_numpy() / z
        half_width = z * sd / np.maximum(np.linalg.norm(g_coded, axis=1), 1e-300)
    else:
        half_width = np.zeros(0)
    notes = [] if contour else ["the contour does not cross the box: the target is not reached (reachable false)"]
    notes.append(f"traced on a {grid} x {grid} grid; half-width = z sd / |gradient| (linearised, coded units)")
    return ContourBand(target=target, free=tuple(free), fixed=fixed, interval=interval, alpha=alpha,
                       contour=contour, edges=edges, band_fraction=frac, half_width=half_width, notes=tuple(notes))
