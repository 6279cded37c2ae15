"""Inversion of response surfaces to measured targets, with the whole solution set.

`invert(fit, target, fixed=..., bounds=..., target_sd=...)` answers "which factor settings give
this response?" the way a calibration needs it answered:

- whether the target is reachable inside the bounds (the predicted range over the box);
- ranked solutions from a multi-start desirability search with goal "target"
  (`analysis.stats.desirability`, Design-Expert's numerical optimization), each projected exactly
  onto the target level set, with its predicted value, confidence and prediction intervals;
- the whole solution set: for one free factor the roots, for two the target contour (traced on
  a grid with contourpy, matplotlib's contour generator, then every vertex refined onto the
  level set by Newton steps along the gradient), for more a sampled set (a Sobol sample of the
  box projected onto the level set); the range each free factor spans on it;
- identifiability: the dimension of the solution set (free factors minus responses); when it
  is a curve or surface rather than a point, the verdict says so, quantifies it (ranges, curve
  length in coded units) and says which extra information would pin it down;
- several responses, one target each: joint inversion (overall desirability, intersection of
  the level sets) and how much it narrows the set against each response alone;
- parameter uncertainty: the band of factor values whose prediction interval contains the
  target, and the band within z * target_sd of it (the target's own measurement spread).

A "fit" is any object with ``factors`` (doe.Factor), ``terms`` (doe.terms tuples or names),
``params_coded`` (coefficients by model-matrix column) and ``predict(points, alpha)``
(natural-unit DataFrame -> predicted, se_fit, ci_low, ci_high, pi_low, pi_high), as
`analysis.stats.rsm.fit_response_surface` returns; `PolynomialSurface` wraps a published equation
(coefficients only, so no intervals). The search itself runs on a compiled polynomial
(`analysis.stats.surface.CompiledSurface`), so it does not build DataFrames per step. A non-polynomial surface (e.g.
`analysis.stats.gp.GaussianProcessFit`) instead of ``terms``/``params_coded`` provides
``surface_evaluator(free, fixed)``: an object with ``value(X)`` and ``grad(X)`` over the free
factors' natural values, used in place of `CompiledSurface`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np
import pandas as pd
from scipy.optimize import brentq, minimize
from scipy.stats import norm, qmc

from analysis.stats.desirability import Goal, individual_desirability, maximize_desirability
from analysis.stats.surface import CompiledSurface, PolynomialSurface
from seedcal.checks import positive
from seedcal.errors import InputError
from seedcal.jsonio import to_jsonable
from seedcal.provenance import stamp
from seedcal.results import SummaryMixin

__all__ = ["invert", "InversionResult", "PolynomialSurface"]

_NEWTON_TOL = 1e-10  # |y - T| accepted as on the level set [response units], relative to span
_GRID = {1: 2001, 2: 201, 3: 41}  # grid points per free factor by number of free factors
_SAMPLES = 2 ** 14  # Sobol points for four or more free factors


# --------------------------------------------------------------------------------------------
# result
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class InversionResult(SummaryMixin):
    """Result of `invert`, shaped like SciPy's OptimizeResult plus the solution set.

    Attributes
    ----------
    x : ndarray
        Best solution (natural units of the free factors, in `free` order); the closest
        achievable point when the target is unreachable.
    success : bool
        The target is reachable inside the bounds.
    message : str
        One line saying what was found.
    targets : dict
        ``{response: target}`` [response units].
    fixed : dict
        Fixed factors and their values (natural units or level labels).
    free : tuple
        The free factors, in the order of `x` and of the curve's columns.
    bounds : dict
        ``{free factor: (low, high)}`` searched [natural units].
    reachable : bool
    solutions : DataFrame
        Ranked solutions: one column per free factor, then per response ``predicted``,
        ``ci_low``, ``ci_high``, ``pi_low``, ``pi_high`` (prefixed ``<response>:`` when there
        are several responses) and ``desirability``.
    curve : ndarray (n, len(free))
        The solution set: the target contour (two free factors, ordered along the curve), the
        roots (one), or a sample of the set (more) [natural units].
    pieces : int
        Number of separate branches of the contour (two free factors; else 0).
    ranges : dict
        ``{free factor: (min, max)}`` on the solution set [natural units].
    set_dimension : int
        Free factors minus responses: 0 points, 1 a curve, 2 a surface.
    curve_length : float or None
        Length of the contour in coded units (solution set a curve in two free factors).
    identifiable : bool
        The solution set is a single point.
    identifiability : str
        The verdict in words, with what would pin the set down.
    uncertainty : dict
        ``{free factor: (low, high)}``: the band of settings whose prediction interval contains
        the target (every target, for several responses); empty when the surface has no
        intervals [natural units].
    uncertainty_target : dict
        ``{free factor: (low, high)}``: the band whose prediction lies within z * target_sd
        of the target (z the two-sided normal quantile at `alpha`); empty without target_sd.
    closest : dict or None
        Unreachable target: the achievable point nearest to it (factor values, predicted
        values, distance in units of each response's range over the box).
    response_range : dict
        ``{response: (min, max)}`` predicted over the bounds box.
    per_response : dict
        Several responses: each one's solution-set ranges alone, for comparison with the joint
        ones (`narrowing`).
    narrowing : dict
        ``{free factor: joint width / narrowest single-response width}`` (several responses).
    notes : tuple of str
    provenance : dict
    """

    x: np.ndarray
    success: bool
    message: str
    targets: dict
    fixed: dict
    free: tuple
    bounds: dict
    reachable: bool
    solutions: pd.DataFrame
    curve: np.ndarray
    pieces: int
    ranges: dict
    set_dimension: int
    curve_length: float | None
    identifiable: bool
    identifiability: str
    uncertainty: dict
    uncertainty_target: dict
    closest: dict | None
    response_range: dict
    per_response: dict = field(default_factory=dict)
    narrowing: dict = field(default_factory=dict)
    notes: tuple = ()
    provenance: dict = field(default_factory=dict)

    # OptimizeResult-like access
    def __getitem__(self, key):
        return getattr(self, key)

    def keys(self):
        return [f for f in self.__dataclass_fields__]

    @property
    def responses(self) -> tuple:
        return tuple(self.targets)

    def to_frame(self) -> pd.DataFrame:
        """The ranked solutions (one row each)."""
        return self.solutions.copy()

    def curve_frame(self) -> pd.DataFrame:
        """The solution set as a DataFrame, one column per free factor [natural units]."""
        return pd.DataFrame(self.curve, columns=list(self.free))

    def to_dict(self) -> dict:
        """The `seedcal invert --json` object of DESIGN.md (strict-JSON-able)."""
        single = len(self.targets) == 1
        sols = []
        for _, row in self.solutions.iterrows():
            s = {f: row[f] for f in self.free}
            for key in ("predicted", "ci_low", "ci_high", "pi_low", "pi_high"):
                if single:
                    s[key] = row[key]
                else:
                    s[key] = {r: row[f"{r}:{key}"] for r in self.targets}
            s["desirability"] = row["desirability"]
            sols.append(s)
        out = {}
        if single:
            out["response"] = next(iter(self.targets))
            out["target"] = next(iter(self.targets.values()))
        out.update({
            "targets": dict(self.targets),
            "fixed": dict(self.fixed),
            "free": list(self.free),
            "bounds": {k: list(v) for k, v in self.bounds.items()},
            "reachable": bool(self.reachable),
            "success": bool(self.success),
            "message": self.message,
            "x": {f: float(v) for f, v in zip(self.free, self.x)},
            "solutions": sols,
            "curve": self.curve.tolist(),
            "pieces": self.pieces,
            "ranges": {k: list(v) for k, v in self.ranges.items()},
            "set_dimension": self.set_dimension,
            "curve_length": self.curve_length,
            "identifiable": bool(self.identifiable),
            "identifiability": self.identifiability,
            "uncertainty": {k: list(v) for k, v in self.uncertainty.items()},
            "uncertainty_target": {k: list(v) for k, v in self.uncertainty_target.items()},
            "closest": self.closest,
            "response_range": {k: list(v) for k, v in self.response_range.items()},
        })
        if not single:
            out["per_response"] = {r: {k: list(v) for k, v in d.items()} for r, d in self.per_response.items()}
            out["narrowing"] = dict(self.narrowing)
        out["notes"] = list(self.notes)
        out["provenance"] = dict(self.provenance)
        return to_jsonable(out)

    def summary(self) -> str:
        lines = []
        tgt = ", ".join(f"{r} = {v:g}" for r, v in self.targets.items())
        fx = ", ".join(f"{k} = {v}" for k, v in self.fixed.items()) or "none"
        lines.append(f"Inversion to {tgt}; fixed: {fx}; free: {', '.join(self.free)}")
        rr = "; ".join(f"{r}: {lo:.4g} .. {hi:.4g}" for r, (lo, hi) in self.response_range.items())
        lines.append(f"Predicted range over the bounds: {rr}")
        lines.append(f"Reachable: {'yes' if self.reachable else 'no'}. {self.message}")
        lines.append(f"Identifiability: {self.identifiability}")
        if self.ranges:
            lines.append("Solution set spans: " + "; ".join(f"{k} {lo:.4g} .. {hi:.4g}" for k, (lo, hi) in self.ranges.items()))
        if self.uncertainty:
            lines.append("Prediction-interval band: " + "; ".join(f"{k} {lo:.4g} .. {hi:.4g}" for k, (lo, hi) in self.uncertainty.items()))
        if self.uncertainty_target:
            lines.append("Target-spread band: " + "; ".join(f"{k} {lo:.4g} .. {hi:.4g}" for k, (lo, hi) in self.uncertainty_target.items()))
        if self.narrowing:
            lines.append("Joint / single-response width: " + "; ".join(f"{k} {v:.3g}" for k, v in self.narrowing.items()))
        if self.closest:
            lines.append(f"Closest achievable: {self.closest}")
        if len(self.solutions):
            lines.append("Ranked solutions:")
            lines.append(self.solutions.to_string(index=False, float_format=lambda v: f"{v:.5g}"))
        for n in self.notes:
            lines.append(f"Note: {n}")
        return "\n".join(lines)

    def _repr_html_(self):
        import html
        head = html.escape(self.summary().split("Ranked solutions:")[0]).replace("\n", "<br>")
        return f"<div><p>{head}</p>{self.solutions.to_html(index=False)}</div>"


# --------------------------------------------------------------------------------------------
# validation
# --------------------------------------------------------------------------------------------
def _as_list(fit, target, target_sd):
    fits = list(fit) if isinstance(fit, (list, tuple)) else [fit]
    if isinstance(target, Mapping):
        names = [str(getattr(f, "response", f"y{k + 1}")) for k, f in enumerate(fits)]
        missing = [n for n in names if n not in target]
        if missing:
            raise InputError(f"target: no target for response {missing[0]!r}")
        target = [target[n] for n in names]
    targets = list(target) if isinstance(target, (list, tuple, np.ndarray)) else [target]
    if len(targets) != len(fits):
        raise InputError(f"target: {len(targets)} targets for {len(fits)} responses (give one per response)")
    if target_sd is None or isinstance(target_sd, (int, float, np.floating)):
        sds = [target_sd] * len(fits)
    else:
        if isinstance(target_sd, Mapping):
            sds = [target_sd.get(str(getattr(f, "response", f"y{k + 1}"))) for k, f in enumerate(fits)]
        else:
            sds = list(target_sd)
        if len(sds) != len(fits):
            raise InputError(f"target_sd: {len(sds)} values for {len(fits)} responses")
    out_t = []
    for t in targets:
        try:
            t = float(t)
        except (TypeError, ValueError):
            raise InputError(f"target: {t!r} is not a number") from None
        if not math.isfinite(t):
            raise InputError("target: must be finite")
        out_t.append(t)
    out_sd = []
    for s in sds:
        if s is None:
            out_sd.append(None)
            continue
        out_sd.append(positive(s, "target_sd"))
    names = []
    for k, f in enumerate(fits):
        needed = ("factors", "predict") if hasattr(f, "surface_evaluator") else \
            ("factors", "terms", "params_coded", "predict")
        for attr in needed:
            if not hasattr(f, attr):
                raise InputError(f"fit {k + 1}: not a fitted surface (no {attr!r})")
        name = str(getattr(f, "response", f"y{k + 1}"))
        if name in names:
            name = f"{name}#{k + 1}"
        names.append(name)
    return fits, names, out_t, out_sd


def _resolve_factors(fits, fixed, bounds):
    first = {f.name: f for f in fits[0].factors}
    for k, fit in enumerate(fits[1:], start=2):
        names = {f.name for f in fit.factors}
        if names != set(first):
            raise InputError(f"fit {k}: factors {sorted(names)} differ from the first fit's {sorted(first)}")
    fixed = dict(fixed or {})
    clean_fixed = {}
    for name, v in fixed.items():
        if name not in first:
            raise InputError(f"fixed: {name!r} is not a factor ({', '.join(first)})")
        f = first[name]
        if f.is_numeric:
            try:
                v = float(v)
            except (TypeError, ValueError):
                raise InputError(f"fixed: {name}={v!r} is not a number") from None
            for fit in fits:
                g = {h.name: h for h in fit.factors}[name]
                tol = 1e-9 * (g.high - g.low)
                if not (g.low - tol <= v <= g.high + tol):
                    raise InputError(f"fixed: {name}={v:g} is outside its range {g.low:g}..{g.high:g}")
            clean_fixed[name] = v
        else:
            if str(v) not in f.levels:
                raise InputError(f"fixed: {name}={v!r} is not a level of {name!r} ({', '.join(f.levels)})")
            clean_fixed[name] = str(v)
    unfixed_cat = [f.name for f in fits[0].factors if not f.is_numeric and f.name not in clean_fixed]
    if unfixed_cat:
        raise InputError(f"fixed: categorical factor {unfixed_cat[0]!r} must be fixed to one of its levels "
                         f"({', '.join(first[unfixed_cat[0]].levels)})")
    free = tuple(f.name for f in fits[0].factors if f.is_numeric and f.name not in clean_fixed)
    if not free:
        raise InputError("fixed: every factor is fixed, nothing to invert")
    bounds = dict(bounds or {})
    unknown = [b for b in bounds if b not in free]
    if unknown:
        raise InputError(f"bounds: {unknown[0]!r} is not a free factor ({', '.join(free)})")
    box = {}
    for name in free:
        f = first[name]
        lo, hi = bounds.get(name, (f.low, f.high))
        try:
            lo, hi = float(lo), float(hi)
        except (TypeError, ValueError):
            raise InputError(f"bounds: {name}: {lo!r}:{hi!r} are not numbers") from None
        tol = 1e-9 * (f.high - f.low)
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise InputError(f"bounds: {name}: need finite low < high, got {lo:g}:{hi:g}")
        if lo < f.low - tol or hi > f.high + tol:
            raise InputError(f"bounds: {name}: {lo:g}:{hi:g} reaches outside the design range "
                             f"{f.low:g}..{f.high:g} (the surface is not known there)")
        box[name] = (lo, hi)
    return clean_fixed, free, box


# --------------------------------------------------------------------------------------------
# geometry of the level sets
# --------------------------------------------------------------------------------------------
def _grid(lo, hi, d):
    if d in _GRID:
        n = _GRID[d]
        axes = [np.linspace(lo[i], hi[i], n) for i in range(d)]
        mesh = np.meshgrid(*axes, indexing="ij")
        return axes, np.column_stack([m.ravel() for m in mesh])
    sample = qmc.Sobol(d, scramble=True, seed=0).random_base2(int(math.log2(_SAMPLES)))
    return None, lo + sample * (hi - lo)


def _project(evals, targets, X, lo, hi, span, iters=30):
    """Gauss-Newton, minimum-norm steps onto {y_k(x) = T_k}; returns points and convergence."""
    X = np.array(X, dtype=float)
    T = np.asarray(targets)
    active = np.arange(len(X))
    for _ in range(iters):
        if not len(active):
            break
        Xa = X[active]
        F = np.column_stack([e.value(Xa) for e in evals]) - T  # (n, m)
        todo = ~np.all(np.abs(F) <= _NEWTON_TOL * span, axis=1)
        active, Xa, F = active[todo], Xa[todo], F[todo]
        if not len(active):
            break
        J = np.stack([e.grad(Xa) for e in evals], axis=1)  # (n, m, d)
        # minimum-norm step: dx = -J^T (J J^T)^-1 F
        JJt = np.einsum("nmd,nkd->nmk", J, J)
        JJt += 1e-300 + 1e-14 * np.trace(JJt, axis1=1, axis2=2)[:, None, None] * np.eye(len(evals))
        lam = np.linalg.solve(JJt, F[:, :, None])[:, :, 0]
        X[active] = np.clip(Xa - np.einsum("nmd,nm->nd", J, lam), lo, hi)
    F = np.column_stack([e.value(X) for e in evals]) - T
    ok = np.all(np.abs(F) <= 1e-7 * span, axis=1)
    return X, ok


def _dedupe(X, lo, hi, tol=1e-4):
    if len(X) == 0:
        return X
    from scipy.spatial import cKDTree
    U = (X - lo) / (hi - lo)
    tree = cKDTree(U)
    taken = np.zeros(len(U), dtype=bool)
    keep = []
    for i in range(len(U)):  # greedy, in input order (so ranked input keeps its best first)
        if taken[i]:
            continue
        keep.append(i)
        taken[tree.query_ball_point(U[i], tol)] = True
    return X[keep]


def _solution_set(evals, targets, lo, hi, span, axes, grid_pts, grid_vals):
    """The level set: (points (n, d), pieces, length in coded units of the first fit or None)."""
    d = len(lo)
    m = len(evals)
    if m == 1 and d == 1:
        x, g = axes[0], grid_vals[:, 0] - targets[0]
        roots = list(x[g == 0])
        idx = np.flatnonzero(np.sign(g[:-1]) * np.sign(g[1:]) < 0)
        f = lambda t: evals[0].value([[t]])[0] - targets[0]  # noqa: E731
        roots += [brentq(f, x[i], x[i + 1], xtol=1e-14) for i in idx]
        pts = np.sort(np.array(roots)).reshape(-1, 1)
        return _dedupe(pts, lo, hi), 0, None
    if m == 1 and d == 2:
        import contourpy
        z = grid_vals[:, 0].reshape(len(axes[0]), len(axes[1]))
        # contourpy wants z indexed [y, x]; our grid is [x0, x1]
        gen = contourpy.contour_generator(axes[0], axes[1], z.T, line_type=contourpy.LineType.Separate)
        lines = [np.asarray(l, dtype=float) for l in gen.lines(targets[0]) if len(l) >= 2]
        pieces, length, out = 0, 0.0, []
        half = evals[0].half
        for line in lines:
            pts, ok = _project(evals, targets, line, lo, hi, span)
            pts = pts[ok]
            if len(pts) < 2:
                continue
            pieces += 1
            length += float(np.sum(np.linalg.norm(np.diff(pts / half, axis=0), axis=1)))
            out.append(pts)
        pts = np.vstack(out) if out else np.zeros((0, 2))
        return pts, pieces, length
    # general: project a sample of the box (plus the grid points nearest the level set)
    F = np.abs(grid_vals - np.asarray(targets)) / span
    score = F.max(axis=1)
    near = grid_pts[np.argsort(score)[: 1500]]
    sample = qmc.Sobol(d, scramble=True, seed=1).random_base2(9)
    start = np.vstack([near, lo + sample * (hi - lo)])
    pts, ok = _project(evals, targets, start, lo, hi, span, iters=50)
    pts = pts[ok]
    if d - m == 0:
        pts = _dedupe(pts, lo, hi)
    else:
        pts = _dedupe(pts, lo, hi, tol=1e-3)
    return pts, 0, None


def _response_range(ev, grid_pts, vals, lo, hi):
    """Min and max of one surface over the box (grid, then polished by L-BFGS-B)."""
    out = []
    for sign in (1.0, -1.0):
        i = int(np.argmin(sign * vals))
        best = sign * vals[i]
        res = minimize(lambda x: sign * ev.value(x[None, :])[0], grid_pts[i],
                       jac=lambda x: sign * ev.grad(x[None, :])[0], method="L-BFGS-B", bounds=list(zip(lo, hi)))
        out.append(sign * min(best, float(res.fun)))  # res.fun is a value at a point inside the box
    return out[0], out[1]


def _band(mask, pts, free):
    if not np.any(mask):
        return {}
    sel = pts[mask]
    return {name: (float(sel[:, i].min()), float(sel[:, i].max())) for i, name in enumerate(free)}


def _predict_table(fits, names, free, fixed, X, alpha):
    base = pd.DataFrame(X, columns=list(free))
    for k, v in fixed.items():
        base[k] = v
    out = {}
    for fit, name in zip(fits, names):
        p = fit.predict(base, alpha=alpha)
        out[name] = p.reset_index(drop=True)
    return out


# --------------------------------------------------------------------------------------------
# the inversion
# --------------------------------------------------------------------------------------------
def invert(fit, target, fixed: Mapping[str, Any] | None = None, bounds: Mapping[str, tuple] | None = None,
           target_sd=None, *, alpha: float = 0.05, limits: Mapping[str, tuple] | None = None,
           n_starts: int = 32, max_solutions: int = 10, seed: int = 0, _detail: bool = True) -> InversionResult:
    """Invert one or several fitted response surfaces to measured targets.

    Parameters
    ----------
    fit : fitted surface or sequence of them
        `analysis.stats.rsm.fit_response_surface` results (or `PolynomialSurface`); several fits
        (same factors) are inverted jointly, one target each.
    target : float, sequence of float, or {response: float}
        Target value(s) [response units], e.g. the physical dynamic angle of repose 38.6 [deg].
    fixed : {factor: value}, optional
        Factors held at a value [natural units] (categorical: a level label; every
        categorical factor must be fixed). Must lie inside the factor's range.
    bounds : {factor: (low, high)}, optional
        Search box of the free factors [natural units]; default and limit: the design range.
    target_sd : float, sequence or {response: float}, optional
        Standard uncertainty of each target [response units] (for a mean of n repeats with
        standard deviation s, pass s / sqrt(n)). Gives `uncertainty_target`.
    alpha : float
        1 - confidence level of the intervals and bands (0.05: 95 %).
    limits : {response: (L, U)}, optional
        Desirability limits; default: the observed range of the response in the fit's data
        (Design-Expert's default; the predicted range over the box for a surface without
        data), widened to include the target.
    n_starts : int
        Starting points of the desirability search.
    max_solutions : int
        Ranked solutions reported.
    seed : int
        Seed of the search's starting points (recorded in `provenance`).

    Returns
    -------
    InversionResult
    """
    fits, names, targets, sds = _as_list(fit, target, target_sd)
    if not (isinstance(alpha, (int, float)) and 0 < alpha < 1):
        raise InputError(f"alpha: must be in (0, 1), got {alpha!r}")
    if int(max_solutions) < 1:
        raise InputError(f"max_solutions: must be >= 1, got {max_solutions!r}")
    fixed, free, box = _resolve_factors(fits, fixed, bounds)
    d, m = len(free), len(fits)
    lo = np.array([box[n][0] for n in free])
    hi = np.array([box[n][1] for n in free])
    evals = [f.surface_evaluator(free, fixed) if hasattr(f, "surface_evaluator") else CompiledSurface(f, free, fixed)
             for f in fits]
    notes: list[str] = []

    axes, grid_pts = _grid(lo, hi, d)
    grid_vals = np.column_stack([e.value(grid_pts) for e in evals])
    rng_ = [_response_range(e, grid_pts, grid_vals[:, k], lo, hi) for k, e in enumerate(evals)]
    span = np.array([max(b - a, 1e-12 * max(1.0, abs(a))) for a, b in rng_])
    response_range = {n: (float(a), float(b)) for n, (a, b) in zip(names, rng_)}
    each_reachable = [a - 1e-9 * s <= t <= b + 1e-9 * s for (a, b), t, s in zip(rng_, targets, span)]

    pts, pieces, length = _solution_set(evals, targets, lo, hi, span, axes, grid_pts, grid_vals)
    reachable = bool(all(each_reachable) and len(pts) > 0)
    set_dim = max(d - m, 0) if reachable else 0  # more responses than free factors: points at best
    if not reachable:
        pts = np.zeros((0, d))
        pieces, length = 0, None
    ranges = {n: (float(pts[:, i].min()), float(pts[:, i].max())) for i, n in enumerate(free)} if len(pts) else {}

    # desirability search (goal "target" for every response)
    goals = []
    observed = []
    for k, (name, t) in enumerate(zip(names, targets)):
        y_obs = getattr(fits[k], "y", None)
        # Design-Expert's default limits: the observed range of the response in the data
        default = (float(np.min(y_obs)), float(np.max(y_obs))) if y_obs is not None and len(y_obs) else rng_[k]
        observed.append(y_obs is not None and len(y_obs) > 0)
        L, U = (limits or {}).get(name, default)
        L, U = min(float(L), t), max(float(U), t)
        if U <= L:
            U = L + 1.0
        goals.append(Goal(name, "target", L, U, target=t))
    if limits is None:
        src = "the observed range of each response in the data (Design-Expert's default)" if all(observed) else \
            "the predicted range of each response over the bounds box (the surface carries no data)"
        notes.append(f"desirability limits L, U: {src}, widened to include the target")

    def fvec(X):
        return np.column_stack([e.value(X) for e in evals])

    found = maximize_desirability(fvec, goals, np.column_stack([lo, hi]), n_starts=n_starts, seed=seed) if _detail else []
    if reachable and found:
        X = np.array([s.x for s in found])
        Xp, ok = _project(evals, targets, X, lo, hi, span)
        X = np.where(ok[:, None], Xp, X)
        X = _dedupe(X, lo, hi, tol=1e-3)[: int(max_solutions)]
    elif found:
        X = np.array([found[0].x])
    else:
        X = np.zeros((0, d))

    closest = None
    if not reachable:
        def dist2(x):
            y = fvec(x[None, :])[0]
            return float(np.sum(((y - targets) / span) ** 2))
        score = np.sum(((grid_vals - np.asarray(targets)) / span) ** 2, axis=1)
        cands = grid_pts[np.argsort(score)[:8]]
        best = min((minimize(dist2, c, method="L-BFGS-B", bounds=list(zip(lo, hi))) for c in cands),
                   key=lambda r: r.fun)
        xc = np.clip(best.x, lo, hi)
        yc = fvec(xc[None, :])[0]
        closest = {n: float(v) for n, v in zip(free, xc)}
        closest.update({"predicted": {nm: float(v) for nm, v in zip(names, yc)} if m > 1 else float(yc[0]),
                        "distance": float(math.sqrt(best.fun))})
        X = xc[None, :]
        notes.append("target unreachable inside the bounds: `closest` is the achievable point nearest to it "
                     "(distance in units of each response's predicted range over the box); the one solution "
                     "listed is that point")

    # solutions with intervals
    sol = pd.DataFrame(X, columns=list(free))
    if _detail and len(X):
        preds = _predict_table(fits, names, free, fixed, X, alpha)
        Y = fvec(X)
        D = np.ones(len(X))
        for k, (name, g) in enumerate(zip(names, goals)):
            pr = preds[name]
            prefix = "" if m == 1 else f"{name}:"
            for key in ("predicted", "ci_low", "ci_high", "pi_low", "pi_high"):
                sol[prefix + key] = pr[key].to_numpy(dtype=float)
            D *= individual_desirability(Y[:, k], g) ** (1.0 / m)  # equal importance
        sol["desirability"] = D
        if sol.drop(columns=list(free)).isna().any().any():
            notes.append("intervals absent (null): the surface carries no residual variance "
                         "(e.g. a published equation)")

    # uncertainty bands on the grid
    uncertainty, uncertainty_target = {}, {}
    if _detail:
        preds = _predict_table(fits, names, free, fixed, grid_pts, alpha)
        mask = np.ones(len(grid_pts), dtype=bool)
        have_pi = True
        for name, t in zip(names, targets):
            pl = preds[name]["pi_low"].to_numpy(dtype=float)
            ph = preds[name]["pi_high"].to_numpy(dtype=float)
            if np.isnan(pl).all():
                have_pi = False
                break
            mask &= (pl <= t) & (t <= ph)
        if have_pi:
            uncertainty = _band(mask, grid_pts, free)
            if not uncertainty:
                notes.append("no setting inside the bounds has a prediction interval containing the target")
        else:
            notes.append("uncertainty band absent: the surface has no prediction intervals")
        if any(s is not None for s in sds):
            z = float(norm.ppf(1 - alpha / 2))
            mask = np.ones(len(grid_pts), dtype=bool)
            for k, (t, s) in enumerate(zip(targets, sds)):
                if s is not None:
                    mask &= np.abs(grid_vals[:, k] - t) <= z * s
            uncertainty_target = _band(mask, grid_pts, free)
            notes.append(f"uncertainty_target: settings whose prediction lies within {z:.3f} target_sd of the "
                         f"target (surface taken as exact)")
        else:
            notes.append("uncertainty_target absent: give target_sd (the target's standard uncertainty) for it")
        for band, label in ((uncertainty, "uncertainty"), (uncertainty_target, "uncertainty_target")):
            edge = [n for n, (a, b) in band.items() if a <= box[n][0] + 1e-12 or b >= box[n][1] - 1e-12]
            if edge:
                notes.append(f"{label}: the band reaches the bounds for {', '.join(edge)} (it is cut by them)")
        if d in _GRID:
            step = [(hi[i] - lo[i]) / (_GRID[d] - 1) for i in range(d)]
            notes.append("bands are resolved on a grid of step " + ", ".join(f"{n} {s:.3g}" for n, s in zip(free, step)))

    # several responses: each alone, and the narrowing
    per_response, narrowing = {}, {}
    if m > 1 and _detail:
        for f, name, t in zip(fits, names, targets):
            alone = invert(f, t, fixed=fixed, bounds=box, alpha=alpha, _detail=False)
            per_response[name] = alone.ranges
        for n in free:
            widths = [r[n][1] - r[n][0] for r in per_response.values() if n in r]
            if widths and n in ranges and min(widths) > 0:
                narrowing[n] = float((ranges[n][1] - ranges[n][0]) / min(widths))

    ident, verdict = _verdict(reachable, set_dim, pts, free, box, length, pieces, m, names, evals)
    if reachable:
        message = f"target reachable: {len(pts)} points on the solution set, {len(sol)} ranked solutions"
        x = sol[list(free)].to_numpy()[0] if len(sol) else pts[0]
    else:
        message = "target not reachable inside the bounds; closest achievable point reported"
        x = X[0]
    config = {"targets": dict(zip(names, targets)), "fixed": fixed, "bounds": box, "alpha": alpha,
              "n_starts": n_starts, "target_sd": sds}
    return InversionResult(
        x=np.asarray(x, dtype=float), success=reachable, message=message, targets=dict(zip(names, targets)),
        fixed=fixed, free=free, bounds=box, reachable=reachable, solutions=sol, curve=pts, pieces=pieces,
        ranges=ranges, set_dimension=set_dim, curve_length=length, identifiable=ident, identifiability=verdict,
        uncertainty=uncertainty, uncertainty_target=uncertainty_target, closest=closest,
        response_range=response_range, per_response=per_response, narrowing=narrowing, notes=tuple(notes),
        provenance=stamp(config, seed))


def _verdict(reachable, set_dim, pts, free, box, length, pieces, m, names, evals):
    if not reachable:
        return False, "not identifiable: the target is not reachable inside the bounds"
    def frac(i, n):
        return (pts[:, i].max() - pts[:, i].min()) / (box[n][1] - box[n][0])
    spans = ", ".join(f"{n} over {100 * frac(i, n):.0f} % of its range" for i, n in enumerate(free))
    if set_dim == 0:
        if len(pts) == 1:
            return True, "identifiable: the target is met at a single point"
        return False, (f"not identifiable: {len(pts)} isolated points meet the target(s); a further response "
                       f"or a narrower bound would choose between them")
    widest = max(range(len(free)), key=lambda i: frac(i, free[i]))
    if set_dim == 1:
        shape = f"a curve ({pieces} branch{'es' if pieces > 1 else ''}, " if pieces else "a curve ("
        size = f"length {length:.3g} in coded units" if length is not None else f"{len(pts)} sampled points"
        return False, (f"not identifiable: the settings that meet the target form {shape}{size}), not a point; "
                       f"{spans}. One more piece of information pins it down: fix one free factor (e.g. "
                       f"{free[widest]}, measured independently) or add a second response with its own target "
                       f"(joint inversion)")
    return False, (f"not identifiable: the settings that meet the target form a {set_dim}-dimensional set "
                   f"({len(pts)} sampled points); {spans}. It takes {set_dim} more pieces of information "
                   f"(fixed factors or further responses with targets) to reduce it to a point")
