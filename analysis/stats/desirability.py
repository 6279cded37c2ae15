"""Desirability functions and a multi-start desirability search, on a plain callable.

The individual desirabilities are those of Derringer & Suich (1980), "Simultaneous
optimization of several response variables", J. Quality Technology 12(4):214-219, in the form
Design-Expert's numerical optimization uses (Design-Expert 13 help, "Optimization: numerical,
desirability"): with lower limit L, upper limit U, target T and weights s (below T) and t
(above T),

- goal "target":   d = ((y - L)/(T - L))^s for L <= y <= T, ((U - y)/(U - T))^t for
  T <= y <= U, 0 outside [L, U];
- goal "maximize": d = 0 below L, ((y - L)/(U - L))^s between, 1 above U;
- goal "minimize": d = 1 below L, ((U - y)/(U - L))^t between, 0 above U;
- goal "in_range": d = 1 inside [L, U], 0 outside.

The overall desirability is the importance-weighted geometric mean
D = (prod d_i^r_i)^(1 / sum r_i), r_i in 1..5 (Design-Expert's "+" .. "+++++", default 3).

The search (`maximize_desirability`) starts a bounded Nelder-Mead simplex from many points
(a seeded scrambled Sobol sample of the box), as Design-Expert does from random starts, and
returns the distinct optima ranked by D. `optimize` runs it over fitted surfaces (one goal per
response, factors searched over their design ranges or given bounds, others fixed) and reports
each optimum's predictions with prediction intervals (``seedcal optimize``). Where D is 0 (outside every [L, U]) it is flat, so the
objective adds a small pull towards the targets, 1e-3 times the squared distance to the target
in units of (U - L): it moves a start out of the flat region and does not change which points
have D = 1.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Sequence

import numpy as np
from scipy.optimize import minimize
from scipy.stats import qmc

from analysis.stats.surface import CompiledSurface
from seedcal.errors import InputError
from seedcal.provenance import stamp
from analysis.stats.rsm import back_transform

if TYPE_CHECKING:          # (annotations only: pandas is imported where a frame is built)
    import pandas as pd

__all__ = ["Goal", "individual_desirability", "overall_desirability", "maximize_desirability", "optimize",
           "OptimizationResult", "DesirabilitySolution"]

GOALS = ("target", "maximize", "minimize", "in_range")
_PULL = 1e-3  # weight of the pull towards the target where D is flat (see module docstring)


@dataclass(frozen=True)
class Goal:
    """The goal of one response.

    Parameters
    ----------
    name : str
        Response name (for tables).
    kind : {"target", "maximize", "minimize", "in_range"}
    low, high : float
        Lower and upper limits L < U [response units]; d is 0 (or 1) beyond them.
    target : float or None
        Target T (goal "target" only), L <= T <= U [response units].
    weight_low, weight_high : float
        Exponents s (below the target, or the whole ramp of "maximize") and t (above the
        target, or "minimize"), > 0; 1 is a linear ramp.
    importance : int
        r in 1..5 (Design-Expert's default is 3).
    """

    name: str
    kind: str
    low: float
    high: float
    target: float | None = None
    weight_low: float = 1.0
    weight_high: float = 1.0
    importance: int = 3

    def __post_init__(self):
        if self.kind not in GOALS:
            raise InputError(f"goal of {self.name!r}: unknown kind {self.kind!r} ({', '.join(GOALS)})")
        for label in ("low", "high", "weight_low", "weight_high"):
            v = getattr(self, label)
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InputError(f"goal of {self.name!r}: {label} must be a finite number, got {v!r}")
        if not self.low < self.high:
            raise InputError(f"goal of {self.name!r}: need low < high, got {self.low:g}:{self.high:g}")
        if self.weight_low <= 0 or self.weight_high <= 0:
            raise InputError(f"goal of {self.name!r}: weights must be positive")
        if self.importance not in (1, 2, 3, 4, 5):
            raise InputError(f"goal of {self.name!r}: importance must be 1..5, got {self.importance!r}")
        if self.kind == "target":
            if self.target is None or not math.isfinite(float(self.target)):
                raise InputError(f"goal of {self.name!r}: goal 'target' needs a finite target")
            if not self.low <= self.target <= self.high:
                raise InputError(f"goal of {self.name!r}: target {self.target:g} outside its limits "
                                 f"{self.low:g}:{self.high:g}")

    def desirability(self, y) -> np.ndarray:
        return individual_desirability(y, self)


def individual_desirability(y, goal: Goal) -> np.ndarray:
    """d(y) of one response for `goal` (module docstring), elementwise, in [0, 1]."""
    y = np.asarray(y, dtype=float)
    L, U, s, t = goal.low, goal.high, goal.weight_low, goal.weight_high
    d = np.zeros_like(y)
    if goal.kind == "target":
        T = float(goal.target)
        below = (y >= L) & (y <= T)
        above = (y > T) & (y <= U)
        # T == L (or U) leaves no ramp on that side: d is 1 at T and 0 beyond.
        d[below] = 1.0 if T == L else ((y[below] - L) / (T - L)) ** s
        d[above] = 1.0 if T == U else ((U - y[above]) / (U - T)) ** t
        if T == L:
            d[y == T] = 1.0
    elif goal.kind == "maximize":
        inside = (y > L) & (y < U)
        d[inside] = ((y[inside] - L) / (U - L)) ** s
        d[y >= U] = 1.0
    elif goal.kind == "minimize":
        inside = (y > L) & (y < U)
        d[inside] = ((U - y[inside]) / (U - L)) ** t
        d[y <= L] = 1.0
    else:  # in_range
        d[(y >= L) & (y <= U)] = 1.0
    return d


def overall_desirability(y, goals: Sequence[Goal]) -> np.ndarray:
    """D = (prod d_i^r_i)^(1/sum r_i) for responses `y` of shape (n, m) (or (m,))."""
    y = np.asarray(y, dtype=float)
    single = y.ndim == 1
    y = np.atleast_2d(y)
    if y.shape[1] != len(goals):
        raise InputError(f"overall desirability: {y.shape[1]} responses but {len(goals)} goals")
    r = np.array([g.importance for g in goals], dtype=float)
    d = np.column_stack([individual_desirability(y[:, k], g) for k, g in enumerate(goals)])
    with np.errstate(divide="ignore"):
        logd = np.where(d > 0, np.log(np.where(d > 0, d, 1.0)), -np.inf)
    D = np.exp((logd * r).sum(axis=1) / r.sum())
    return D[0] if single else D


@dataclass(frozen=True)
class DesirabilitySolution:
    """One optimum of the search: coordinates `x` (the callable's units), responses, d per
    response, overall D, and how many starts converged to it."""

    x: tuple
    responses: tuple
    desirabilities: tuple
    desirability: float
    starts: int


def _target_distance(y: np.ndarray, goals: Sequence[Goal]) -> float:
    acc = 0.0
    for k, g in enumerate(goals):
        span = g.high - g.low
        if g.kind == "target":
            acc += ((y[k] - g.target) / span) ** 2
        elif g.kind == "maximize":
            acc += (max(0.0, g.high - y[k]) / span) ** 2
        elif g.kind == "minimize":
            acc += (max(0.0, y[k] - g.low) / span) ** 2
        else:
            acc += (max(0.0, g.low - y[k], y[k] - g.high) / span) ** 2
    return acc


def maximize_desirability(func: Callable[[np.ndarray], np.ndarray], goals: Sequence[Goal], bounds,
                          n_starts: int = 32, seed: int = 0, distinct: float = 0.02,
                          starts: np.ndarray | None = None) -> list[DesirabilitySolution]:
    """Multi-start search for the maxima of the overall desirability.

    Parameters
    ----------
    func : callable
        ``func(X)`` with X of shape (n, d) returns the responses, shape (n, m), one column per
        goal (vectorised; called with n = 1 inside the simplex).
    goals : sequence of Goal
    bounds : array-like (d, 2)
        Box [low, high] per coordinate (the search stays inside it).
    n_starts : int
        Number of starting points (a scrambled Sobol sample of the box, seeded by `seed`).
    distinct : float
        Two optima closer than this fraction of the box diagonal are one solution.
    starts : array (k, d), optional
        Extra starting points (e.g. the design points), used before the random ones.

    Returns
    -------
    list of DesirabilitySolution, best first (D descending, then distance to the targets).
    """
    goals = list(goals)
    if not goals:
        raise InputError("desirability search: no goals")
    bounds = np.asarray(bounds, dtype=float)
    if bounds.ndim != 2 or bounds.shape[1] != 2 or bounds.shape[0] < 1:
        raise InputError(f"desirability search: bounds must have shape (d, 2), got {bounds.shape}")
    if not np.all(np.isfinite(bounds)) or np.any(bounds[:, 0] > bounds[:, 1]):
        raise InputError("desirability search: bounds must be finite with low <= high")
    if int(n_starts) < 1:
        raise InputError(f"desirability search: n_starts must be >= 1, got {n_starts}")
    d = bounds.shape[0]
    lo, hi = bounds[:, 0], bounds[:, 1]
    width = np.where(hi > lo, hi - lo, 1.0)
    sampler = qmc.Sobol(d, scramble=True, seed=seed)
    n_pow = max(1, int(math.ceil(math.log2(max(int(n_starts), 2)))))
    x0s = lo + sampler.random_base2(n_pow)[: int(n_starts)] * (hi - lo)
    if starts is not None:
        x0s = np.vstack([np.clip(np.atleast_2d(np.asarray(starts, dtype=float)), lo, hi), x0s])

    # the simplex works in unit coordinates u = (x - lo) / width, so tolerances mean the same
    # in every direction whatever the units
    def objective(u):
        y = np.asarray(func((lo + u * width)[None, :]), dtype=float)[0]
        return -float(overall_desirability(y, goals)) + _PULL * _target_distance(y, goals)

    found: list[list] = []  # [x, count]
    scale = math.sqrt(d)
    for x0 in x0s:
        ub = [(0.0, 1.0 if h > l else 0.0) for l, h in zip(lo, hi)]
        res = minimize(objective, (x0 - lo) / width, method="Nelder-Mead", bounds=ub,
                       options={"xatol": 1e-5, "fatol": 1e-9, "maxiter": 200 * d})
        x = np.clip(lo + res.x * width, lo, hi)
        u = (x - lo) / width
        for item in found:
            if np.linalg.norm(u - (item[0] - lo) / width) < distinct * scale:
                item[1] += 1
                break
        else:
            found.append([x, 1])
    if not found:
        return []
    X = np.array([f[0] for f in found])
    Y = np.atleast_2d(np.asarray(func(X), dtype=float))
    D = overall_desirability(Y, goals)
    dist = np.array([_target_distance(y, goals) for y in Y])
    order = np.lexsort((dist, -np.round(D, 12)))
    out = []
    for i in order:
        dk = tuple(float(individual_desirability(Y[i, k:k + 1], g)[0]) for k, g in enumerate(goals))
        out.append(DesirabilitySolution(tuple(map(float, X[i])), tuple(map(float, Y[i])), dk, float(D[i]),
                                        int(found[i][1])))
    return out


# -- numerical optimisation of fitted surfaces (Design-Expert's "Optimization: numerical") -------
@dataclass(frozen=True)
class OptimizationResult:
    """The ranked optima of the overall desirability over fitted surfaces (`optimize`).

    Attributes
    ----------
    goals : tuple of Goal
        One per response, in order; limits L, U [response units].
    factors : tuple of str
        Every factor of the surfaces; `free` are searched, `fixed` held.
    free : tuple of str
    fixed : dict
        Held factors and their values (natural units or level labels).
    bounds : dict
        ``{free factor: (low, high)}`` searched [natural units].
    solutions : DataFrame
        Best first: the factors, each response's prediction with its 100(1-alpha) % prediction
        interval (``<response>``, ``<response>_pi_low``, ``<response>_pi_high``), each d
        (``d_<response>``), ``desirability`` (overall D) and ``starts`` (how many starts found it).
    alpha : float
    seed : int
    notes : tuple of str
    provenance : dict
    """

    goals: tuple
    factors: tuple
    free: tuple
    fixed: dict
    bounds: dict
    solutions: "pd.DataFrame"
    alpha: float
    seed: int
    notes: tuple = ()
    provenance: dict | None = None

    @property
    def best(self) -> dict:
        """The best solution's row as a dict (empty when none was found)."""
        return {} if self.solutions.empty else self.solutions.iloc[0].to_dict()

    def to_frame(self) -> "pd.DataFrame":
        return self.solutions.copy()

    def to_dict(self) -> dict:
        def clean(v):
            if isinstance(v, (np.floating, float)):
                return float(v) if math.isfinite(v) else None
            if isinstance(v, np.integer):
                return int(v)
            return v
        return {"goals": [{"response": g.name, "goal": g.kind, "low": g.low, "high": g.high, "target": g.target,
                           "weight_low": g.weight_low, "weight_high": g.weight_high, "importance": g.importance}
                          for g in self.goals],
                "free": list(self.free), "fixed": dict(self.fixed),
                "bounds": {k: list(v) for k, v in self.bounds.items()},
                "solutions": [{k: clean(v) for k, v in r.items()} for r in self.solutions.to_dict(orient="records")],
                "alpha": self.alpha, "seed": self.seed, "notes": list(self.notes), "provenance": self.provenance}

    def summary(self) -> str:
        lines = ["Numerical optimisation (desirability, Derringer & Suich as Design-Expert)"]
        for g in self.goals:
            what = f"target {g.target:g}" if g.kind == "target" else g.kind.replace("_", " ")
            lines.append(f"  {g.name}: {what}, limits {g.low:g}..{g.high:g}, weights {g.weight_low:g}/{g.weight_high:g}, "
                         f"importance {g.importance}")
        lines.append("  search: " + ", ".join(f"{k} {a:g}..{b:g}" for k, (a, b) in self.bounds.items())
                     + ("; fixed " + ", ".join(f"{k} = {v}" for k, v in self.fixed.items()) if self.fixed else ""))
        if self.solutions.empty:
            lines.append("  no solution found")
        else:
            b = self.best
            lines.append(f"Best: D = {b['desirability']:.4g} at " + ", ".join(f"{k} = {b[k]:.5g}" for k in self.free))
            for g in self.goals:
                lo, hi = b.get(g.name + "_pi_low"), b.get(g.name + "_pi_high")
                pi = "" if lo is None or hi is None or lo != lo else f" (PI {lo:.5g} .. {hi:.5g})"
                lines.append(f"  {g.name} = {b[g.name]:.5g}{pi}, d = {b['d_' + g.name]:.4g}")
            lines.append(f"Solutions ({len(self.solutions)}):")
            lines.append(self.solutions.to_string(index=False, float_format=lambda v: f"{v:.5g}"))
        lines += [f"note: {n}" for n in self.notes]
        return "\n".join(lines)


def optimize(fits, goals: Sequence[Goal], fixed=None, bounds=None, n_starts: int = 32, seed: int = 0,
             alpha: float = 0.05, max_solutions: int = 10) -> OptimizationResult:
    """Maximise the overall desirability of fitted surfaces (Design-Expert's numerical optimisation).

    Parameters
    ----------
    fits : fitted surface or sequence of them
        One per goal, in the same order, over the same factors (`analysis.stats.rsm` fits, or any
        object with ``factors`` and ``predict(points, alpha)`` giving ``predicted``, ``pi_low``,
        ``pi_high``).
    goals : sequence of Goal
        One per fit (`Goal.name` is the response's label).
    fixed : mapping, optional
        Factors held at a value (natural units) or a level (categorical factors must be fixed).
    bounds : mapping, optional
        ``{factor: (low, high)}`` searched [natural units]; default each factor's design range.
    n_starts, seed : int
        Starting points of the search (a seeded Sobol sample; the design points come first).
    alpha : float
        1 - confidence of the prediction intervals reported.
    max_solutions : int
        Distinct optima kept.
    """
    import pandas as pd


    fits = list(fits) if isinstance(fits, (list, tuple)) else [fits]
    goals = list(goals)
    if len(fits) != len(goals) or not fits:
        raise InputError(f"optimize: {len(fits)} surfaces for {len(goals)} goals (give one goal per surface)")
    factors = tuple(fits[0].factors)
    names = [f.name for f in factors]
    for k, f in enumerate(fits[1:], start=2):
        if [g.name for g in f.factors] != names:
            raise InputError(f"optimize: surface {k} has factors {[g.name for g in f.factors]}, not {names}")
    fixed = dict(fixed or {})
    bounds = dict(bounds or {})
    for k in list(fixed) + list(bounds):
        if k not in names:
            raise InputError(f"optimize: {k!r} is not a factor ({', '.join(names)})")
    fmap = {f.name: f for f in factors}
    loose = [n for n in names if not fmap[n].is_numeric and n not in fixed]
    if loose:
        raise InputError(f"optimize: categorical factor {loose[0]!r} must be fixed at a level "
                         f"({', '.join(fmap[loose[0]].levels)})")
    free = [n for n in names if n not in fixed]
    if not free:
        raise InputError("optimize: every factor is fixed; nothing to search")
    box = []
    for n in free:
        lo, hi = bounds.get(n, (fmap[n].low, fmap[n].high))
        lo, hi = float(lo), float(hi)
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise InputError(f"optimize: bound of {n!r} must be finite with low < high, got {lo:g}:{hi:g}")
        box.append((lo, hi))

    def frame(X):
        X = np.atleast_2d(X)
        cols = {n: X[:, j] for j, n in enumerate(free)}
        cols.update({n: [v] * len(X) for n, v in fixed.items()})
        return pd.DataFrame(cols)[names]

    fast = _fast_surfaces(fits, free, fixed)

    def func(X):
        if fast is not None:  # a polynomial in the free factors: no table per simplex step
            return np.column_stack([e(np.atleast_2d(X)) for e in fast])
        pts = frame(X)
        return np.column_stack([_predicted(f.predict(pts, alpha=alpha)) for f in fits])

    starts = None
    data = getattr(fits[0], "data", None)
    if isinstance(data, pd.DataFrame) and all(n in data.columns for n in free):
        starts = data[free].to_numpy(dtype=float)
    found = maximize_desirability(func, goals, np.array(box), n_starts=n_starts, seed=seed, starts=starts)
    found = found[: int(max_solutions)]
    rows = []
    for sol in found:
        pts = frame(np.array([sol.x]))
        row = {n: float(v) for n, v in zip(free, sol.x)}
        row.update({n: v for n, v in fixed.items()})
        for f, g, dk in zip(fits, goals, sol.desirabilities):
            pr = f.predict(pts, alpha=alpha).iloc[0]
            sfx = "_actual" if "predicted_actual" in pr.index else ""  # a transformed fit: response units
            row[g.name] = float(pr["predicted" + sfx])
            for k in ("pi_low", "pi_high"):
                v = pr[k + sfx]
                row[f"{g.name}_{k}"] = None if v is None or pd.isna(v) else float(v)
            row["d_" + g.name] = dk
        row["desirability"] = sol.desirability
        row["starts"] = sol.starts
        rows.append(row)
    notes = []
    if rows and rows[0]["desirability"] == 0:
        notes.append("no setting inside the bounds meets every goal's limits (D = 0): the best is the closest")
    cfg = {"goals": [g.__dict__ for g in goals], "fixed": fixed, "bounds": dict(zip(free, box)),
           "n_starts": n_starts, "alpha": alpha}
    return OptimizationResult(goals=tuple(goals), factors=tuple(names), free=tuple(free), fixed=fixed,
                              bounds=dict(zip(free, box)), solutions=pd.DataFrame(rows), alpha=alpha, seed=seed,
                              notes=tuple(notes), provenance=stamp(cfg, seed))


def _predicted(table):
    col = "predicted_actual" if "predicted_actual" in table.columns else "predicted"
    return table[col].to_numpy(dtype=float)


def _fast_surfaces(fits, free, fixed):
    """Each fit as a vectorised function of the free factors [natural units] in the response's
    units (back-transformed when the fit is), or None when a fit is not a polynomial surface."""
    out = []
    for f in fits:
        if not hasattr(f, "params_coded") or not hasattr(f, "terms"):
            return None
        ev = CompiledSurface(f, free, fixed)
        tr = getattr(f, "transform", None)
        if tr is None:
            out.append(ev.value)
        else:
            out.append(lambda X, ev=ev, tr=tr: back_transform(ev.value(X), tr))
    return out
