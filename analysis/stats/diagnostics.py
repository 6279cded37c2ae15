"""Regression diagnostics of a fitted surface, and the Box-Cox plot's recommendation.

Per run (Design-Expert's "Diagnostics" report; Montgomery, Design and Analysis of Experiments,
section 10.7, and Myers, Montgomery & Anderson-Cook, section 2.7), with e_i the residual,
h_ii the leverage, p the number of coefficients, MS_E the residual mean square:

- internally studentised residual r_i = e_i / sqrt(MS_E (1 - h_ii));
- externally studentised residual t_i = e_i / sqrt(S_(i)^2 (1 - h_ii)), with
  S_(i)^2 = ((n - p) MS_E - e_i^2 / (1 - h_ii)) / (n - p - 1), the variance without run i;
- Cook's distance D_i = r_i^2 h_ii / (p (1 - h_ii));
- DFFITS_i = t_i sqrt(h_ii / (1 - h_ii)).

These are statsmodels' `OLSInfluence` measures of the fit's OLS model (blocks included in p),
which is what `diagnostics` returns; tests/test_rsm_analysis.py checks them against the
formulas above.

Box-Cox (Box & Cox 1964, as Montgomery section 15.1.1 and Design-Expert): for each lambda the
response is replaced by y(lambda) = (y^lambda - 1) / (lambda g^(lambda - 1)) (g ln y at 0), g the
geometric mean, so residual sums of squares are comparable; the best lambda minimises
ln SS_E(lambda); the 100(1 - alpha) % interval is where SS_E(lambda) <= SS* =
SS_min (1 + t^2_{alpha/2, df} / df). A transform is recommended only when the interval
excludes 1 (no transform); the recommended value is the conventional one (-1, -0.5, 0, 0.5, 1,
2, ...) inside the interval nearest the best lambda.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy import optimize, stats

from analysis.stats.rsm import ResponseSurfaceFit
from seedcal.errors import InputError

__all__ = ["Diagnostics", "diagnostics", "BoxCox", "box_cox"]

_LEVERAGE_ONE = 1.0 - 1e-9
_CONVENTIONAL = (-3.0, -2.0, -1.0, -0.5, 0.0, 0.5, 1.0, 2.0, 3.0)
_NAMES = {-1.0: "inverse", -0.5: "inverse square root", 0.0: "natural log", 0.5: "square root", 1.0: "none",
          2.0: "square", 3.0: "cube", -2.0: "inverse square", -3.0: "inverse cube"}


@dataclass(frozen=True)
class Diagnostics:
    """Per-run diagnostics (`table`: run, actual, predicted, residual, leverage,
    internally_studentized, externally_studentized, cooks_distance, dffits); undefined cells
    (a run with leverage 1, no residual df) are None with a note."""

    table: pd.DataFrame
    notes: tuple = field(default=())

    def to_frame(self) -> pd.DataFrame:
        return self.table.copy()

    def to_dict(self) -> dict:
        return {"runs": [{k: (None if v is None or (isinstance(v, float) and not np.isfinite(v)) else v)
                          for k, v in r.items()} for r in self.table.to_dict(orient="records")],
                "notes": list(self.notes)}

    def summary(self) -> str:
        return self.table.to_string(index=False, na_rep="", float_format=lambda v: f"{v:.4g}") + "".join(
            f"\nnote: {n}" for n in self.notes)

    def _repr_html_(self) -> str:
        return self.table.to_html(index=False, na_rep="")


def diagnostics(fit: ResponseSurfaceFit, run_column: str = "run") -> Diagnostics:
    """Diagnostics of every run of `fit`, in the data's row order, with the run order column
    (`run_column` of the data when present, else the row number)."""
    if not isinstance(fit, ResponseSurfaceFit):
        raise InputError("diagnostics: expected a fitted response surface")
    n = fit.n_runs
    e = fit.resid
    h = fit.leverage
    notes = []
    run = fit.data[run_column].tolist() if run_column in fit.data.columns else list(range(1, n + 1))
    cols = {"run": run, "actual": fit.y, "predicted": fit.fitted, "residual": e, "leverage": h}
    bad = h >= _LEVERAGE_ONE
    if fit.mse is None or fit.df_resid < 2:
        notes.append("studentised residuals, Cook's distance and DFFITS need at least 2 residual degrees of freedom")
        for k in ("internally_studentized", "externally_studentized", "cooks_distance", "dffits"):
            cols[k] = [None] * n
    else:
        # statsmodels' influence measures are these definitions (Design-Expert's too); runs with
        # leverage 1 come out inf/nan there and are blanked below
        with np.errstate(divide="ignore", invalid="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            infl = fit._ols.get_influence()
            r = np.asarray(infl.resid_studentized_internal, dtype=float)
            t = np.asarray(infl.resid_studentized_external, dtype=float)
            cook = np.asarray(infl.cooks_distance[0], dtype=float)
            dff = np.asarray(infl.dffits[0], dtype=float)
        for v in (r, t, cook, dff):
            v[bad] = np.nan
        for k, v in (("internally_studentized", r), ("externally_studentized", t), ("cooks_distance", cook),
                     ("dffits", dff)):
            cols[k] = [None if not np.isfinite(x) else float(x) for x in v]
        if bad.any():
            notes.append(f"run(s) at row(s) {(np.flatnonzero(bad) + 1).tolist()} have leverage 1: their studentised "
                         f"residuals, Cook's distance and DFFITS are undefined")
    table = pd.DataFrame(cols).astype(object)
    table = table.where(table.notna(), None)
    return Diagnostics(table=table, notes=tuple(notes))


@dataclass(frozen=True)
class BoxCox:
    """Box-Cox analysis: `curve` (lambda, ln_ss_resid), best lambda, its interval, recommendation."""

    lambda_best: float
    ci_low: float | None
    ci_high: float | None
    current: float
    recommended: float
    recommended_name: str
    ln_ss_min: float
    ln_ss_threshold: float
    curve: pd.DataFrame
    alpha: float
    notes: tuple = field(default=())

    def to_frame(self) -> pd.DataFrame:
        return self.curve.copy()

    def to_dict(self) -> dict:
        return {"lambda_best": self.lambda_best, "ci_low": self.ci_low, "ci_high": self.ci_high,
                "current": self.current, "recommended": self.recommended, "recommended_name": self.recommended_name,
                "ln_ss_min": self.ln_ss_min, "ln_ss_threshold": self.ln_ss_threshold, "alpha": self.alpha,
                "notes": list(self.notes)}

    def summary(self) -> str:
        ci = "(open)" if self.ci_low is None or self.ci_high is None else f"[{self.ci_low:.3g}, {self.ci_high:.3g}]"
        return (f"Box-Cox: best lambda {self.lambda_best:.3g}, {100 * (1 - self.alpha):g} % interval {ci}, current "
                f"{self.current:g}; recommended {self.recommended:g} ({self.recommended_name})"
                + "".join(f"\nnote: {n}" for n in self.notes))


def _ss_for_lambda(X: np.ndarray, y: np.ndarray, lam: float, gm: float) -> float:
    if abs(lam) < 1e-12:
        z = gm * np.log(y)
    else:
        z = (y ** lam - 1.0) / (lam * gm ** (lam - 1.0))
    coef, *_ = np.linalg.lstsq(X, z, rcond=None)
    r = z - X @ coef
    return float(r @ r)


def box_cox(fit: ResponseSurfaceFit, lambdas=None, alpha: float = 0.05, shift: float = 0.0) -> BoxCox:
    """Box-Cox analysis of the response of `fit` for its model (module docstring).

    `shift` is added to the response first (it must make every value positive).
    """
    if not isinstance(fit, ResponseSurfaceFit):
        raise InputError("box_cox: expected a fitted response surface")
    y = fit.y + float(shift)
    if np.any(y <= 0):
        raise InputError(f"box_cox: response {fit.response!r} must be positive (min {y.min():g}); give shift=")
    if fit.df_resid <= 0:
        raise InputError("box_cox: the model has no residual degrees of freedom")
    X = fit._ols.model.exog
    gm = float(np.exp(np.mean(np.log(y))))
    grid = np.linspace(-3, 3, 121) if lambdas is None else np.asarray(lambdas, dtype=float)
    ss = np.array([_ss_for_lambda(X, y, lam, gm) for lam in grid])
    i = int(np.argmin(ss))
    # refine the minimum inside the grid cell around it
    lo_b, hi_b = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
    res = optimize.minimize_scalar(lambda lam: _ss_for_lambda(X, y, lam, gm), bounds=(lo_b, hi_b), method="bounded",
                                   options={"xatol": 1e-8})
    lam_best, ss_min = (float(res.x), float(res.fun)) if res.fun <= ss[i] else (float(grid[i]), float(ss[i]))
    df = fit.df_resid
    t = stats.t.ppf(1 - alpha / 2, df)
    ss_star = ss_min * (1 + t * t / df)
    notes = []
    if lam_best <= grid.min() + 1e-9 or lam_best >= grid.max() - 1e-9:
        notes.append(f"the best lambda is at the edge of the searched range [{grid.min():g}, {grid.max():g}]")
    f = lambda lam: _ss_for_lambda(X, y, lam, gm) - ss_star  # noqa: E731
    ci_low = ci_high = None
    lo_edge, hi_edge = float(grid.min()), float(grid.max())
    if f(lo_edge) > 0:
        ci_low = float(optimize.brentq(f, lo_edge, lam_best, xtol=1e-10))
    else:
        notes.append(f"the interval extends below lambda = {lo_edge:g}")
    if f(hi_edge) > 0:
        ci_high = float(optimize.brentq(f, lam_best, hi_edge, xtol=1e-10))
    else:
        notes.append(f"the interval extends above lambda = {hi_edge:g}")
    low = lo_edge if ci_low is None else ci_low
    high = hi_edge if ci_high is None else ci_high
    if low <= 1.0 <= high:
        rec = 1.0
    else:
        inside = [c for c in _CONVENTIONAL if low <= c <= high]
        rec = min(inside, key=lambda c: abs(c - lam_best)) if inside else round(lam_best * 2) / 2
    curve = pd.DataFrame({"lambda": grid, "ln_ss_resid": np.log(ss)})
    return BoxCox(lambda_best=lam_best, ci_low=ci_low, ci_high=ci_high, current=1.0, recommended=float(rec),
                  recommended_name=_NAMES.get(float(rec), f"power {rec:g}"), ln_ss_min=float(np.log(ss_min)),
                  ln_ss_threshold=float(np.log(ss_star)), curve=curve, alpha=alpha, notes=tuple(notes))
