"""Two-fidelity surrogate: Kennedy-O'Hagan autoregressive co-kriging, ``high = rho * low + delta``.

`fit_multifidelity(data, response, factors, fidelity="fidelity")` fits cheap runs (``low``,
e.g. the DEM's smoke preset) and a few expensive ones (``high``, e.g. reference) in one model
(Kennedy & O'Hagan 2000, Biometrika 87:1-13; in its recursive form, Le Gratiet & Garnier 2014,
Int. J. Uncertainty Quantification 4:365-386):

    f_high(z) = rho * f_low(z) + beta + delta(z),

z the coded factors (-1..+1), f_low a Gaussian process fitted to the low runs alone
(`analysis.stats.gp.fit_gaussian_process`: anisotropic Matern 5/2, maximum likelihood), rho a
constant scale, beta a constant and delta ~ GP(0, s_d^2 k(z, z')) with white noise (the high
fidelity's own scatter): the bias of the cheap model, a function of the factors.

Two steps (Le Gratiet & Garnier's recursive scheme):

1. the low GP by maximum marginal likelihood on the low runs alone (scikit-learn's
   `GaussianProcessRegressor`, as `analysis.stats.gp`);
2. the high runs given the low GP's mean m_low there: rho and beta are linear coefficients of
   the regressors (m_low(z), 1) with Gaussian priors, rho ~ N(1, `rho_prior_sd`^2) (the cheap
   model responds to the factors as the expensive one does, within a factor of about two by
   default) and beta ~ N(0, (3 sd of the high runs)^2) (vague); they are integrated out
   (Bayesian linear regression inside the GP, O'Hagan 1978), so the high runs are a GP with
   covariance s_d^2 k_d(z, z') + rho_prior_sd^2 m_low(z) m_low(z') + beta_prior_sd^2 plus the
   noise and, at each high run, E[rho^2] s_low(z)^2 (the low model's uncertainty there; ~0 when
   a low run is at the same setting). delta's hyperparameters (s_d^2, its length scale(s), the
   high fidelity's noise variance) maximise that marginal likelihood (L-BFGS-B from seeded
   starts, the likelihood computed here by Cholesky factors, R&W Algorithm 2.1). The posterior
   of (rho, beta) follows in closed form: `rho` and `rho_sd` are its mean and sd.

With only a handful of high runs the prior on rho is what keeps the fit from trading rho against
delta freely; a larger `rho_prior_sd` lets the high runs decide alone (with more of them).
delta's correlation is isotropic by default (one length scale, coded units): a handful of high
runs cannot resolve one length scale per factor; ``delta_kernel="anisotropic"`` gives one each.
Its length scale is bounded to 0.5 .. 2 coded units (2: the box's width): left free, the
likelihood of four or five runs prefers a near-plane delta with an sd that is far too small
between and beyond the runs (measured on the synthetic law: 43 % of a grid inside the 95 %
band with the bound at 100, all of it with the bound at 2; tests/test_multifidelity.py). Its
sd is at least a tenth of the high runs' sd (from three high runs the likelihood takes it as ~0).

Prediction: mean rho m_low(z) + beta + m_delta(z) (rho, beta their posterior means); variance of
the mean response from the joint Gaussian posterior (delta, rho and beta's uncertainty included)
plus E[rho^2] s_low(z)^2; a new high run adds the noise variance. The hyperparameters are
plugged in at their maximum-likelihood values (the notes say so). The bias surface (high minus
low) is (rho - 1) m_low + beta + m_delta.

The fit is a surface `analysis.stats.inversion.invert` takes (``factors``, ``predict``,
``surface_evaluator``), so the inversion to a target at the high fidelity gives the solution
set and uncertainty band as for the quadratic and the single-fidelity GP.
`compare_surrogates` cross-validates it (leave-one-out over the high runs, the low runs kept)
against the single-fidelity GP and the quadratic fitted to the high runs alone.
"""
from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np
import pandas as pd
from scipy import linalg, optimize, stats

from analysis.stats.gp import PosteriorSurface, correlation, correlation_grad, fit_gaussian_process
from analysis.stats.rsm import response_values
from doe.coding import coded_points
from doe.factors import Factor, as_jsonable_factors
from seedcal.checks import positive
from seedcal.errors import InputError
from seedcal.jsonio import to_jsonable
from seedcal.provenance import stamp
from seedcal.results import SummaryMixin
from analysis.stats.cross_validation import cross_validate
from analysis.stats.gp import fit_gaussian_process as fit_gp
from analysis.stats.rsm import fit_response_surface

__all__ = ["fit_multifidelity", "MultiFidelityFit", "compare_surrogates", "SurrogateComparison",
           "multifidelity_surrogate", "FIDELITIES", "DELTA_KERNELS"]

FIDELITIES = ("low", "high")
DELTA_KERNELS = ("isotropic", "anisotropic")
RHO_PRIOR_SD = 0.5             # rho ~ N(1, 0.5^2): the cheap model's sensitivity within about a factor of 2
BETA_PRIOR_SD = 3.0            # beta ~ N(0, (3 sd of the high runs)^2): vague
_JITTER = 1e-10                # kernel diagonal [scaled units^2]
# delta's hyperparameter bounds, responses scaled by the high runs' sd: delta's sd at least 0.1
# of theirs (from 3 high runs the likelihood takes it as ~0 and the band as far too narrow: seed 2
# of bench_multifidelity.py --noise 0, sd 0.018 deg against an error of 1 deg); a length scale
# under 0.5 coded units (a quarter of the range) is not resolvable from a few runs
DELTA_SIGNAL_BOUNDS = (1e-2, 1e2)
DELTA_LENGTH_BOUNDS = (0.5, 2.0)
DELTA_NOISE_BOUNDS = (1e-6, 10.0)
_AT_BOUND = 1.02


class _Delta:
    """delta's GP with the Bayesian linear part (rho, beta) in scaled units (module docstring)."""

    def __init__(self, Zh, t, H, extra, theta, d, kind, noise_fixed, b0, P):
        self.Zh, self.t, self.H, self.extra, self.b0, self.P = Zh, t, H, extra, b0, P
        self.amp, self.ls, self.noise = _unpack(theta, d, kind, noise_fixed)
        K = self.amp * correlation("matern52", Zh, Zh, self.ls)
        K[np.diag_indices_from(K)] += self.noise + extra + _JITTER
        self.L = linalg.cholesky(K, lower=True)
        KiH = linalg.cho_solve((self.L, True), H)
        Kit = linalg.cho_solve((self.L, True), t)
        Pinv = np.diag(1.0 / np.diag(P))
        self.Sb = linalg.inv(Pinv + H.T @ KiH)          # posterior covariance of (rho, beta)
        self.b = self.Sb @ (Pinv @ b0 + H.T @ Kit)       # posterior mean
        self.alpha = linalg.cho_solve((self.L, True), t - H @ self.b)
        self.KiH = KiH

    def predict(self, Z, h):
        """Mean and variance at coded Z with regressors h (n, 2), R&W eq. 2.42 (scaled units)."""
        Ks = self.amp * correlation("matern52", Z, self.Zh, self.ls)
        mean = h @ self.b + Ks @ self.alpha
        v = linalg.solve_triangular(self.L, Ks.T, lower=True)
        R = h - Ks @ self.KiH
        var = self.amp - np.einsum("ij,ij->j", v, v) + np.einsum("ij,jk,ik->i", R, self.Sb, R)
        return mean, np.maximum(var, 0.0)

    def delta_mean(self, Z):
        return self.amp * correlation("matern52", Z, self.Zh, self.ls) @ self.alpha

    def delta_grad(self, Z):
        G = self.amp * correlation_grad("matern52", Z, self.Zh, self.ls)
        return np.einsum("ijk,j->ik", G, self.alpha)


def _unpack(theta, d, kind, noise_fixed):
    amp = math.exp(theta[0])
    nls = 1 if kind == "isotropic" else d
    ls = np.exp(theta[1:1 + nls]) * np.ones(d)
    noise = noise_fixed if noise_fixed is not None else math.exp(theta[1 + nls])
    return amp, ls, noise


def _neg_log_evidence(theta, Zh, r0, H, extra, d, kind, noise_fixed, P):
    """-log N(r0; 0, K + H P H^T): the high runs' marginal likelihood, rho and beta integrated out."""
    amp, ls, noise = _unpack(theta, d, kind, noise_fixed)
    C = amp * correlation("matern52", Zh, Zh, ls) + H @ P @ H.T
    C[np.diag_indices_from(C)] += noise + extra + _JITTER
    try:
        L = linalg.cholesky(C, lower=True)
    except linalg.LinAlgError:
        return 1e25
    a = linalg.solve_triangular(L, r0, lower=True)
    return float(0.5 * a @ a + np.sum(np.log(np.diag(L))) + 0.5 * len(r0) * math.log(2 * math.pi))


class MultiFidelityFit(SummaryMixin):
    """The co-kriging surrogate ``high = rho * low + beta + delta`` (module docstring).

    Attributes
    ----------
    response : str
    factors : tuple of Factor
        The coding (low/high are the natural values coded -1/+1).
    low_fit : analysis.stats.gp.GaussianProcessFit
        The low fidelity's GP (its own results object).
    rho : float
        Scale of the low fidelity in the high one [-].
    rho_sd : float
        Posterior sd of rho [-].
    rho_interval : tuple of float
        rho -/+ 1.96 rho_sd [-].
    rho_prior_sd : float
    beta : float
        Constant part of the bias [response units].
    delta_signal_variance : float
        Variance of delta [response units^2].
    delta_length_scales : dict
        ``{factor: length scale}`` of delta [coded units] (one value for all when isotropic).
    noise_variance, noise_sd : float
        The high fidelity's white noise (delta's) [response units^2, response units].
    n_low, n_high : int
        Runs of each fidelity.
    nested : bool
        Every high run's setting has a low run too (the predictions are then exact given the
        hyperparameters).
    y : ndarray
        The high runs' responses [response units].
    data : DataFrame
        All runs (with the fidelity column).
    log_marginal_likelihood : float
        Of the high runs given the low GP, rho and beta integrated out [response units].
    notes : list of str
    """

    surrogate = "multifidelity"

    def __init__(self, **kw):
        self.__dict__.update(kw)

    # -- prediction -------------------------------------------------------------------------
    def _parts(self, Z):
        Z = np.atleast_2d(np.asarray(Z, dtype=float))
        ml, sl = self.low_fit.mean_and_sd(Z)
        h = np.column_stack([(ml - self._centre) / self._scale, np.ones(len(Z))])
        mean, var = self._delta.predict(Z, h)
        var = var + self._rho2 * (sl / self._scale) ** 2
        return Z, ml, self._centre + self._scale * mean, self._scale * np.sqrt(var)

    def mean_and_sd(self, Z) -> tuple[np.ndarray, np.ndarray]:
        """Posterior mean and sd of the high fidelity's mean response at coded points `Z` (n, d)."""
        _, _, mean, sd = self._parts(Z)
        return mean, sd

    def low_mean_and_sd(self, Z) -> tuple[np.ndarray, np.ndarray]:
        """Posterior mean and sd of the low fidelity at coded points `Z`."""
        return self.low_fit.mean_and_sd(np.atleast_2d(np.asarray(Z, dtype=float)))

    def posterior_mean(self, Z) -> np.ndarray:
        """The high fidelity's posterior mean at coded points `Z` [response units]."""
        return self.mean_and_sd(Z)[0]

    def mean_gradient(self, Z) -> np.ndarray:
        """Gradient of the high fidelity's posterior mean in coded units, (n, d)."""
        Z = np.atleast_2d(np.asarray(Z, dtype=float))
        return self.rho * self.low_fit.mean_gradient(Z) + self._scale * self._delta.delta_grad(Z)

    def variance_reduction(self, Zc, Zr) -> dict:
        """Variance of the high fidelity's mean response at coded points `Zc` removed by one run
        at each coded setting of `Zr`: ``{"low": (nc, nr), "high": (nc, nr)}`` [response units^2].

        A low run at x observes the low GP there (its posterior covariance, times E[rho^2]); a
        high run at x observes that and the bias beta + rho-part + delta there (the nested
        scheme: it comes with a low run at the same setting).
        """
        Zc, Zr = np.atleast_2d(np.asarray(Zc, float)), np.atleast_2d(np.asarray(Zr, float))
        lf = self.low_fit
        ys2 = lf._yscale ** 2

        def low_cov(A, B):
            KA = lf._amp * correlation(lf.kernel, lf._Z, A, lf._ls)
            KB = lf._amp * correlation(lf.kernel, lf._Z, B, lf._ls)
            vA = linalg.solve_triangular(lf._L, KA, lower=True)
            vB = linalg.solve_triangular(lf._L, KB, lower=True)
            return ys2 * (lf._amp * correlation(lf.kernel, A, B, lf._ls) - vA.T @ vB)

        cl = low_cov(Zc, Zr)
        vl = np.diag(low_cov(Zr, Zr))
        red_low = self._rho2 * cl ** 2 / (np.maximum(vl, 0.0) + lf.noise_variance)
        dl = self._delta

        def parts(Z):
            ml, _ = lf.mean_and_sd(Z)
            h = np.column_stack([(ml - self._centre) / self._scale, np.ones(len(Z))])
            Ks = dl.amp * correlation("matern52", Z, dl.Zh, dl.ls)
            return Ks, linalg.solve_triangular(dl.L, Ks.T, lower=True), h - Ks @ dl.KiH

        Kc, vc, Rc = parts(Zc)
        Kr, vr, Rr = parts(Zr)
        cd = dl.amp * correlation("matern52", Zc, Zr, dl.ls) - vc.T @ vr + Rc @ dl.Sb @ Rr.T
        vd = dl.amp - np.einsum("ij,ij->j", vr, vr) + np.einsum("ij,jk,ik->i", Rr, dl.Sb, Rr)
        red_high = red_low + self._scale ** 2 * cd ** 2 / (np.maximum(vd, 0.0) + dl.noise)
        return {"low": red_low, "high": red_high}

    def coded(self, points) -> np.ndarray:
        """Coded array (n, d) of natural-unit points (a DataFrame or a mapping of scalars)."""
        return coded_points(points, self.factors, where="predict")[0]

    def predict(self, points: pd.DataFrame, alpha: float = 0.05) -> pd.DataFrame:
        """High-fidelity predictions at natural-unit points: predicted, se_fit, ci_low, ci_high,
        pi_low, pi_high [response units] (``ci``: the mean response; ``pi``: a new high run)."""
        if not (isinstance(alpha, (int, float)) and 0 < alpha < 1):
            raise InputError(f"alpha must be between 0 and 1, got {alpha!r}")
        index = points.index if isinstance(points, pd.DataFrame) else None
        mean, sd = self.mean_and_sd(self.coded(points))
        z = float(stats.norm.ppf(1 - alpha / 2))
        sp = np.sqrt(sd ** 2 + self.noise_variance)
        return pd.DataFrame({"predicted": mean, "se_fit": sd, "ci_low": mean - z * sd, "ci_high": mean + z * sd,
                             "pi_low": mean - z * sp, "pi_high": mean + z * sp}, index=index)

    def bias(self, points: pd.DataFrame) -> pd.DataFrame:
        """The bias surface high - low at natural-unit points: ``low`` (the low GP's mean),
        ``high`` (the co-kriging mean), ``bias`` = high - low [response units]."""
        Z = self.coded(points)
        ml, _ = self.low_fit.mean_and_sd(Z)
        mh, _ = self.mean_and_sd(Z)
        return pd.DataFrame({"low": ml, "high": mh, "bias": mh - ml},
                            index=points.index if isinstance(points, pd.DataFrame) else None)

    def surface_evaluator(self, free: Sequence[str], fixed: Mapping[str, float]):
        """The high fidelity's posterior mean over the `free` factors (natural units), the
        others at `fixed`: ``value(X)``, ``grad(X)`` as `analysis.stats.inversion` needs."""
        return PosteriorSurface(self, free, fixed)

    # -- cross-validation ---------------------------------------------------------------------
    def loo(self) -> pd.DataFrame:
        """Leave-one-out over the high runs: each refitted without it (low runs all kept; rho and
        delta re-estimated), with its prediction, sd and the standardised residual."""
        rows = []
        high = self.data[self.data[self.fidelity_column] == self.high_label]
        for i in high.index:
            sub = self.data.drop(index=i)
            try:
                f = fit_multifidelity(sub, self.response, self.factors, fidelity=self.fidelity_column,
                                      low=self.low_label, high=self.high_label, kernel=self.kernel,
                                      delta_kernel=self.delta_kernel, n_restarts=self.n_restarts, seed=self.seed,
                                      rho_prior_sd=self.rho_prior_sd, noise_variance=self._noise_fixed_input,
                                      low_noise_variance=self._low_noise_input,
                                      where=self.where)
            except InputError:
                rows.append({"row": int(i), "observed": float(self.data.at[i, self.response]), "predicted": np.nan,
                             "sd": np.nan})
                continue
            p = f.predict(self.data.loc[[i]])
            sd = float((p["pi_high"].iloc[0] - p["predicted"].iloc[0]) / stats.norm.ppf(0.975))
            rows.append({"row": int(i), "observed": float(self.data.at[i, self.response]),
                         "predicted": float(p["predicted"].iloc[0]), "sd": sd})
        out = pd.DataFrame(rows)
        out["residual"] = out["observed"] - out["predicted"]
        out["standardised"] = out["residual"] / out["sd"]
        return out

    # -- output -----------------------------------------------------------------------------
    def to_frame(self, table: str = "parameters") -> pd.DataFrame:
        """``parameters`` (rho, beta, delta's hyperparameters) or ``runs``."""
        if table == "parameters":
            rows = [("rho", "", self.rho), ("rho_sd", "", self.rho_sd), ("rho_interval_low", "", self.rho_interval[0]),
                    ("rho_interval_high", "", self.rho_interval[1]), ("beta", "", self.beta),
                    ("delta_signal_variance", "", self.delta_signal_variance)]
            rows += [("delta_length_scale", n, v) for n, v in self.delta_length_scales.items()]
            rows += [("noise_variance", "", self.noise_variance)]
            return pd.DataFrame(rows, columns=["parameter", "factor", "value"])
        if table == "runs":
            out = self.data.copy()
            mean, sd = self.mean_and_sd(self.coded(out))
            out["high_predicted"] = mean
            out["high_se_fit"] = sd
            return out
        raise InputError(f"to_frame: unknown table {table!r} (parameters, runs)")

    def to_dict(self) -> dict:
        d = {"surrogate": "multifidelity", "model": "autoregressive co-kriging (Kennedy-O'Hagan, recursive)",
             "response": self.response, "factors": as_jsonable_factors(self.factors),
             "fidelity_column": self.fidelity_column, "n_low": self.n_low, "n_high": self.n_high,
             "nested": bool(self.nested), "rho": self.rho, "rho_sd": self.rho_sd,
             "rho_interval": list(self.rho_interval), "rho_prior_sd": self.rho_prior_sd,
             "beta": self.beta, "delta": {"kernel": f"matern52-{self.delta_kernel}",
                                          "signal_variance": self.delta_signal_variance,
                                          "length_scales": dict(self.delta_length_scales)},
             "noise_variance": self.noise_variance, "noise_sd": self.noise_sd,
             "log_marginal_likelihood": self.log_marginal_likelihood,
             "low": self.low_fit.to_dict(), "notes": list(self.notes)}
        d["provenance"] = stamp({"response": self.response, "kernel": self.kernel, "delta_kernel": self.delta_kernel,
                                 "factors": d["factors"], "n_restarts": self.n_restarts,
                                 "rho_prior_sd": self.rho_prior_sd}, self.seed)
        return to_jsonable(d)

    def summary(self) -> str:
        lines = [f"Multi-fidelity co-kriging: {self.response}[high] = rho {self.response}[low] + beta + delta(z); "
                 f"{self.n_low} low runs, {self.n_high} high runs ({'nested' if self.nested else 'not nested'})"]
        lines += ["  " + f.describe() for f in self.factors]
        lines += ["", f"{'rho':<24}{self.rho:>12.5g}  (sd {self.rho_sd:.3g}; prior 1 +- {self.rho_prior_sd:g})",
                  f"{'beta':<24}{self.beta:>12.5g}",
                  f"{'delta signal sd':<24}{math.sqrt(self.delta_signal_variance):>12.5g}"]
        lines += [f"{'delta length ' + n:<24}{v:>12.5g}  (coded)" for n, v in self.delta_length_scales.items()]
        lines += [f"{'high noise sd':<24}{self.noise_sd:>12.5g}",
                  f"{'low noise sd':<24}{self.low_fit.noise_sd:>12.5g}",
                  f"{'log marginal lik.':<24}{self.log_marginal_likelihood:>12.5g}"]
        lines += [f"note: {n}" for n in self.notes]
        return "\n".join(lines)

    def __repr__(self) -> str:
        return (f"<MultiFidelityFit {self.response}: rho {self.rho:.3g}, {self.n_low} low + {self.n_high} high runs>")


def fit_multifidelity(data: pd.DataFrame, response: str, factors: Sequence[Factor], *, fidelity: str = "fidelity",
                      low: str = "low", high: str = "high", kernel: str = "matern52",
                      delta_kernel: str = "isotropic", n_restarts: int = 2, seed: int = 0,
                      rho_prior_sd: float = RHO_PRIOR_SD, noise_variance: float | None = None,
                      low_noise_variance: float | None = None, where: str = "data") -> MultiFidelityFit:
    """Fit the two-fidelity co-kriging surrogate (module docstring).

    Parameters
    ----------
    data : DataFrame
        One row per run: the factor columns [natural units], the response, and the `fidelity`
        column saying ``low`` or ``high`` (labels `low` / `high`).
    response : str
        Response column [response units].
    factors : sequence of Factor
        Numeric factors and their coding (the same for both fidelities).
    kernel : str
        The low GP's correlation (`analysis.stats.gp.KERNELS`); delta's is Matern 5/2.
    delta_kernel : {"isotropic", "anisotropic"}
    n_restarts, seed : int
        Restarts of the likelihood optimisers (from seeded random starts) and their seed.
    rho_prior_sd : float
        sd of rho's Gaussian prior around 1 [-].
    noise_variance, low_noise_variance : float, optional
        Known variance of a high (low) run's scatter, e.g. from replicated packings
        [response units^2]; default fitted.
    where : str
        Name of the data's origin for messages.

    Raises
    ------
    InputError
        Missing columns, an unknown fidelity label, fewer than 3 distinct high points, a low
        fidelity the single-fidelity GP refuses (too few points, copied rows, constant).
    """
    if not isinstance(data, pd.DataFrame) or len(data) == 0:
        raise InputError(f"{where}: data must be a non-empty DataFrame")
    factors = list(factors or ())
    if not factors or not all(isinstance(f, Factor) and f.is_numeric for f in factors):
        raise InputError("factors: give the numeric Factor definitions (their coding is shared by both fidelities)")
    if delta_kernel not in DELTA_KERNELS:
        raise InputError(f"delta_kernel: {delta_kernel!r} is not one of {', '.join(DELTA_KERNELS)}")
    if isinstance(n_restarts, bool) or not isinstance(n_restarts, (int, np.integer)) or n_restarts < 0:
        raise InputError(f"n_restarts: must be a non-negative integer, got {n_restarts!r}")
    tau = positive(rho_prior_sd, "rho_prior_sd")
    if fidelity not in data.columns:
        raise InputError(f"{where}: no column {fidelity!r} saying each run's fidelity ({low} or {high})")
    frame = data.copy()
    labels = frame[fidelity].astype(str)
    bad = [i for i, v in zip(frame.index, labels) if v not in (low, high)]
    if bad:
        raise InputError(f"{where}, row {int(bad[0]) + 1}, column {fidelity!r}: {frame.at[bad[0], fidelity]!r} "
                         f"is not {low!r} or {high!r}")
    response_values(frame, response, where)
    lo_rows, hi_rows = frame[labels == low], frame[labels == high]
    names = [f.name for f in factors]
    if len(lo_rows) == 0:
        raise InputError(f"{where}: no {low!r} runs")
    low_fit = fit_gaussian_process(lo_rows[names + [response]].reset_index(drop=True), response, factors,
                                   kernel=kernel, n_restarts=n_restarts, seed=seed, noise_variance=low_noise_variance,
                                   where=f"{where} (low fidelity)")
    Zh = coded_points(hi_rows, factors, where=f"{where} (high fidelity)", label_rows=True)[0]
    yh = hi_rows[response].to_numpy(dtype=float)
    n_distinct = len({tuple(z) for z in np.round(Zh, 9)})
    if n_distinct < 3:
        raise InputError(f"{where}: {n_distinct} distinct high-fidelity points; the bias model (rho, beta, delta) "
                         f"needs at least 3")
    d = len(factors)
    ml, sl = low_fit.mean_and_sd(Zh)
    centre = float(np.mean(low_fit.y))
    scale = float(np.std(yh)) or float(np.std(low_fit.y))
    t = (yh - centre) / scale
    H = np.column_stack([(ml - centre) / scale, np.ones(len(yh))])
    b0 = np.array([1.0, 0.0])
    P = np.diag([tau ** 2, BETA_PRIOR_SD ** 2])
    rho2 = 1.0 + tau ** 2                 # E[rho^2] under the prior, for the low model's variance at the runs
    extra = rho2 * (sl / scale) ** 2
    noise_fixed = None
    if noise_variance is not None:
        noise_fixed = positive(noise_variance, "noise_variance [response units^2]") / scale ** 2
    nls = 1 if delta_kernel == "isotropic" else d
    bounds = [tuple(np.log(DELTA_SIGNAL_BOUNDS))] + [tuple(np.log(DELTA_LENGTH_BOUNDS))] * nls
    if noise_fixed is None:
        bounds.append(tuple(np.log(DELTA_NOISE_BOUNDS)))
    lo_b, hi_b = np.array(bounds).T
    start0 = np.array([math.log(0.1)] + [0.0] * nls + ([math.log(1e-2)] if noise_fixed is None else []))
    rng = np.random.default_rng(int(seed))
    starts = [start0] + [rng.uniform(lo_b, hi_b) for _ in range(int(n_restarts))]
    r0 = t - H @ b0
    args = (Zh, r0, H, extra, d, delta_kernel, noise_fixed, P)
    best = min((optimize.minimize(_neg_log_evidence, x0, args=args, method="L-BFGS-B", bounds=bounds)
                for x0 in starts), key=lambda r: r.fun)
    theta = np.clip(best.x, lo_b, hi_b)
    delta = _Delta(Zh, t, H, extra, theta, d, delta_kernel, noise_fixed, b0, P)
    rho, beta_s = float(delta.b[0]), float(delta.b[1])
    rho_sd = math.sqrt(max(float(delta.Sb[0, 0]), 0.0))
    beta = (1.0 - rho) * centre + scale * beta_s       # in y_high = rho y_low + beta + delta, response units

    low_keys = {tuple(z) for z in np.round(low_fit._Z, 9)}
    nested = all(tuple(z) in low_keys for z in np.round(Zh, 9))
    notes = []
    if not nested:
        notes.append("not nested: some high runs have no low run at their setting; the low model's uncertainty "
                     "there is added to the high runs' noise (an approximation of the recursive co-kriging)")
    amp_lo, amp_hi = DELTA_SIGNAL_BOUNDS
    if delta.amp <= amp_lo * _AT_BOUND:
        notes.append("delta's signal variance is at its lower bound: the high runs show no bias beyond rho low + beta")
    if max(delta.ls) >= DELTA_LENGTH_BOUNDS[1] / _AT_BOUND:
        notes.append(f"delta's length scale at its upper bound ({DELTA_LENGTH_BOUNDS[1]:g} coded units, the box's "
                     f"width): the high runs would take the bias as smoother; the bound keeps its sd honest between "
                     f"them")
    if noise_fixed is None and delta.noise <= DELTA_NOISE_BOUNDS[0] * _AT_BOUND:
        notes.append("the high fidelity's noise is at its lower bound: the co-kriging interpolates the high runs")
    if noise_fixed is not None:
        notes.append(f"high-fidelity noise variance fixed at {noise_variance:.6g} (not fitted)")
    notes.append(f"rho ~ N(1, {tau:g}^2) a priori, posterior {rho:.3g} +- {rho_sd:.2g} from {len(yh)} high runs")
    notes.append(f"delta: {delta_kernel} Matern 5/2; hyperparameters at their maximum-likelihood values, held as known "
                 f"in the intervals (rho's and beta's uncertainty is included)")
    return MultiFidelityFit(
        response=response, factors=tuple(factors), low_fit=low_fit, rho=rho, rho_sd=rho_sd,
        rho_interval=(rho - 1.959963984540054 * rho_sd, rho + 1.959963984540054 * rho_sd), rho_prior_sd=tau,
        beta=float(beta), delta_signal_variance=delta.amp * scale ** 2,
        delta_length_scales={f.name: float(v) for f, v in zip(factors, delta.ls)},
        noise_variance=delta.noise * scale ** 2, noise_sd=math.sqrt(delta.noise) * scale, n_low=len(lo_rows),
        n_high=len(hi_rows), nested=nested, y=yh, data=frame,
        log_marginal_likelihood=-float(best.fun) - len(yh) * math.log(scale),
        notes=notes, kernel=kernel, delta_kernel=delta_kernel, n_restarts=int(n_restarts), seed=int(seed),
        fidelity_column=fidelity, low_label=low, high_label=high, where=where,
        _noise_fixed_input=noise_variance, _low_noise_input=low_noise_variance, _delta=delta, _centre=centre,
        _scale=scale,
        _rho2=rho ** 2 + rho_sd ** 2)


def multifidelity_surrogate(kernel: str = "matern52", delta_kernel: str = "isotropic", n_restarts: int = 2,
                            seed: int = 0, rho_prior_sd: float = RHO_PRIOR_SD, noise_variance: float | None = None,
                            low_noise_variance: float | None = None):
    """A surrogate factory for `doe.multifidelity_campaign`: ``(frame) -> MultiFidelityFit`` over
    a frame of coded free factors ``z1..zd``, ``fidelity`` and ``y``. Rows repeating a setting,
    its fidelity and its response (a deterministic evaluator) are kept once."""
    def factory(frame: pd.DataFrame) -> MultiFidelityFit:
        zs = [c for c in frame.columns if c.startswith("z") and c[1:].isdigit()]
        frame = frame.loc[~frame.round(12).duplicated()].reset_index(drop=True)
        return fit_multifidelity(frame, "y", [Factor(c, -1.0, 1.0) for c in zs], kernel=kernel,
                                 delta_kernel=delta_kernel, n_restarts=n_restarts, seed=seed,
                                 rho_prior_sd=rho_prior_sd, noise_variance=noise_variance,
                                 low_noise_variance=low_noise_variance, where="multi-fidelity design")

    factory.config = {"surrogate": "multifidelity", "kernel": kernel, "delta_kernel": delta_kernel,
                      "n_restarts": int(n_restarts), "seed": int(seed), "rho_prior_sd": float(rho_prior_sd),
                      "noise_variance": None if noise_variance is None else float(noise_variance),
                      "low_noise_variance": None if low_noise_variance is None else float(low_noise_variance)}
    return factory


# ----------------------------------------------------------------------------------------------
# cross-validation against the single-fidelity surrogates
# ----------------------------------------------------------------------------------------------
class SurrogateComparison(SummaryMixin):
    """Leave-one-out errors over the high runs: the co-kriging (low runs all kept) against the
    single-fidelity GP and the quadratic fitted to the high runs alone; and, where a test set
    of known high-fidelity values is given, each model's error there.

    Attributes
    ----------
    table : DataFrame
        One row per model: ``model``, ``runs_used``, ``loo_rmse``, ``loo_mae``, ``test_rmse``,
        ``test_max_abs`` [response units] (NaN where the model cannot be fitted), ``note``.
    loo : DataFrame
        The co-kriging's leave-one-out predictions (`MultiFidelityFit.loo`).
    """

    def __init__(self, table, loo, notes):
        self.table, self.loo, self.notes = table, loo, tuple(notes)

    def to_frame(self) -> pd.DataFrame:
        return self.table.copy()

    def to_dict(self) -> dict:
        return to_jsonable({"models": self.table.to_dict(orient="records"), "notes": list(self.notes)})

    def summary(self) -> str:
        t = self.table.copy()
        lines = ["Cross-validation over the high-fidelity runs (RMSE, MAE in response units)",
                 t.to_string(index=False, float_format=lambda v: f"{v:.4g}")]
        return "\n".join(lines + [f"note: {n}" for n in self.notes])


def compare_surrogates(fit: MultiFidelityFit, test: pd.DataFrame | None = None) -> SurrogateComparison:
    """Cross-validate `fit` against the single-fidelity GP and the quadratic on its high runs.

    `test` (optional): natural-unit points with the true high-fidelity response column, e.g.
    the synthetic law on a grid; each model fitted to all its runs is scored there.
    """

    names = [f.name for f in fit.factors]
    high = fit.data[fit.data[fit.fidelity_column] == fit.high_label][names + [fit.response]].reset_index(drop=True)
    loo = fit.loo()
    rows, notes = [], []

    def test_scores(predict):
        if test is None:
            return np.nan, np.nan
        e = test[fit.response].to_numpy(dtype=float) - predict(test)
        return float(np.sqrt(np.mean(e ** 2))), float(np.max(np.abs(e)))

    ok = loo["predicted"].notna()
    t_rmse, t_max = test_scores(lambda p: fit.predict(p)["predicted"].to_numpy())
    rows.append({"model": "multifidelity", "runs_used": f"{fit.n_low} low + {fit.n_high} high",
                 "loo_rmse": float(np.sqrt(np.mean(loo.loc[ok, "residual"] ** 2))) if ok.any() else np.nan,
                 "loo_mae": float(np.mean(np.abs(loo.loc[ok, "residual"]))) if ok.any() else np.nan,
                 "test_rmse": t_rmse, "test_max_abs": t_max,
                 "note": "" if ok.all() else f"{int((~ok).sum())} folds could not be fitted"})
    for model in ("gp", "quadratic"):
        note = ""
        loo_rmse = loo_mae = np.nan
        try:
            cv = cross_validate(high, fit.response, list(fit.factors), models=(model,), method="loo",
                                seed=fit.seed, gp_options={"n_restarts": fit.n_restarts})
            loo_rmse, loo_mae = cv.metric(model, "rmse"), cv.metric(model, "mae")
            loo_rmse = np.nan if loo_rmse is None else loo_rmse
            loo_mae = np.nan if loo_mae is None else loo_mae
            if np.isnan(loo_rmse):
                note = "; ".join(cv.notes) or "not fittable in the folds"
        except InputError as exc:
            note = str(exc)
        try:
            if model == "gp":
                g = fit_gp(high, fit.response, list(fit.factors), n_restarts=fit.n_restarts, seed=fit.seed)
            else:
                g = fit_response_surface(high, fit.response, list(fit.factors), model="quadratic")
            t_rmse, t_max = test_scores(lambda p: g.predict(p)["predicted"].to_numpy())
        except (InputError, ValueError, np.linalg.LinAlgError) as exc:
            t_rmse = t_max = np.nan
            note = note or " ".join(str(exc).split())
        rows.append({"model": f"{model} (high only)", "runs_used": f"{len(high)} high", "loo_rmse": loo_rmse,
                     "loo_mae": loo_mae, "test_rmse": t_rmse, "test_max_abs": t_max, "note": note[:160]})
    notes.append("the co-kriging's folds refit rho and delta without the held-out high run and keep every low run "
                 "(a low run costs little); the single-fidelity models see the high runs only")
    return SurrogateComparison(pd.DataFrame(rows), loo, notes)
