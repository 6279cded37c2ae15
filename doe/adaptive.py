"""Sequential design toward a target contour: run where the contour is least certain.

`adaptive_design(factors, evaluator, target, surrogate, ...)` starts from a small
space-filling plan (a Latin hypercube, or any plan given, e.g. the single-factor sweeps), fits
a surrogate to the runs so far, and chooses the next batch of runs where they most reduce the
uncertainty of the contour {x : f(x) = target}; it stops when the contour's credible band is
thin enough or the run budget is spent.

Criterion: the expected improvement for contour estimation of Ranjan, Bingham & Michailidis
(2008, Technometrics 50:527-541, eq. 6): with the surrogate's posterior f(x) ~ N(m, s^2),
eps = a s and improvement I = max(0, eps^2 - (f - T)^2),

    E[I] = (eps^2 - (m - T)^2 - s^2) (Phi(u2) - Phi(u1)) + s^2 (u2 phi(u2) - u1 phi(u1))
           + 2 (m - T) s (phi(u2) - phi(u1)),   u1,2 = (T - m -/+ eps) / s,

large where the posterior straddles the target with a wide spread. It is maximised over a
scrambled Sobol candidate set of the coded box. A batch of q runs for parallel workers is
chosen by the "kriging believer" heuristic (Ginsbourger, Le Riche & Carraro 2010): after each
pick the surrogate is refitted with its own mean taken as the response there, which shrinks
s near the pick, so the next pick goes elsewhere; the batch is then evaluated together.

Band and stopping: the credible band is the part of the box where the target lies inside
m -/+ z s (the sign of f - T is uncertain); its volume fraction `band_fraction` (estimated on
the candidates) is compared with `tolerance` after each batch, from the `min_batches`-th
adaptive batch on (a fit to the space-filling start alone is often overconfident). For two free factors the band
fraction times the box area over the contour length is the band's mean width. If after a batch
the whole box is confidently above or below the target (no candidate within m -/+ z s and all
m - T of one sign), the target is declared unreachable and the design stops.

`doe` does not import `analysis`: the surrogate is a factory ``surrogate(Z, y) -> model`` with
Z the coded free factors (n, d) and y the responses (n,), the model having
``predict(Z) -> (mean, sd)`` (posterior mean and sd of f, not including noise) at coded points.
`analysis.stats.gp.gp_surrogate` builds one from the Gaussian process. The evaluator follows the
campaign contract (`doe.campaign`): ``evaluator(params, seed) -> {response: value}``, each
run with its own seed `doe.campaign.run_seed(seed, run)`.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np
import pandas as pd
from scipy.stats import norm, qmc

from doe.campaign import run_seed
from doe.factors import Factor, check_factors
from doe.plan import Plan, coded_column
from seedcal.errors import InputError
from seedcal.jsonio import to_jsonable
from seedcal.provenance import stamp
from seedcal.results import SummaryMixin
from doe.latin_hypercube import latin_hypercube

__all__ = ["adaptive_design", "AdaptiveDesign", "contour_expected_improvement", "band_fraction", "DesignSettings",
           "design_loop", "design_result", "batch_rows", "StopDesign"]

_EPS_FACTOR = 2.0  # a in eps = a s (Ranjan et al. use a multiple of s; 2 ~ a 95 % band)


def contour_expected_improvement(mean, sd, target: float, eps_factor: float = _EPS_FACTOR) -> np.ndarray:
    """Ranjan et al. (2008) expected improvement for estimating the contour f = `target`.

    Parameters
    ----------
    mean, sd : array_like
        Posterior mean and sd of f at the candidates [response units].
    target : float
        Contour level [response units].
    eps_factor : float
        a in eps = a * sd.

    Returns
    -------
    ndarray of E[max(0, eps^2 - (f - T)^2)] [response units^2]; 0 where sd is 0.
    """
    m = np.asarray(mean, dtype=float)
    s = np.asarray(sd, dtype=float)
    out = np.zeros(np.broadcast(m, s).shape)
    ok = s > 0
    m, s = np.broadcast_to(m, out.shape)[ok], np.broadcast_to(s, out.shape)[ok]
    eps = eps_factor * s
    u1, u2 = (target - m - eps) / s, (target - m + eps) / s
    P = norm.cdf(u2) - norm.cdf(u1)
    p1, p2 = norm.pdf(u1), norm.pdf(u2)
    ei = (eps ** 2 - (m - target) ** 2 - s ** 2) * P + s ** 2 * (u2 * p2 - u1 * p1) + 2 * (m - target) * s * (p2 - p1)
    out[ok] = np.maximum(ei, 0.0)
    return out


def band_fraction(mean, sd, target: float, z: float = 1.959963984540054) -> float:
    """Fraction of the candidates where the target lies inside mean -/+ z sd (the credible band)."""
    m, s = np.asarray(mean, dtype=float), np.asarray(sd, dtype=float)
    return float(np.mean(np.abs(m - target) <= z * s))


@dataclass(frozen=True)
class AdaptiveDesign(SummaryMixin):
    """The runs of a sequential design and how it ended.

    Attributes
    ----------
    factors : tuple of Factor
        All factors (free and fixed).
    free : tuple of str
        Factors the design varies.
    fixed : dict
        Factors held at a value [natural units].
    response : str
    target : float
        [response units]
    runs : DataFrame
        One row per run in evaluation order: run, batch (0 = initial plan), point_type
        (``initial`` or ``adaptive``), the factors in natural units, ``<factor>__coded`` for the
        free factors, the response, and the run's seed.
    history : DataFrame
        One row per batch: batch, n_runs (cumulative), band_fraction, band_sd_max (largest
        posterior sd inside the band [response units], None when the band is empty),
        criterion_max (largest expected improvement of the next pick, None at the end).
    stopped : str
        ``tolerance`` (band fraction <= tolerance), ``budget`` (run budget spent),
        ``unreachable`` (the surrogate puts the whole box on one side of the target) or, in a
        campaign, ``failed`` (runs of a batch failed: rerun with retry_failed).
    converged : bool
        Stopped on the tolerance.
    reachable : bool or None
        False when stopped as unreachable; None when stopped on failed runs (not known).
    n_evaluations : int
        Runs evaluated by this call (rows given with a response are not re-evaluated).
    surrogate : object
        The last fitted surrogate model (not serialised).
    notes : tuple of str
    provenance : dict
    campaign : dict or None
        For a campaign (`doe.adaptive_campaign`): directory, evaluator, config_hash, seed,
        resumed, done, failed, pending, wall_s [s].
    """

    factors: tuple
    free: tuple
    fixed: dict
    response: str
    target: float
    runs: pd.DataFrame
    history: pd.DataFrame
    stopped: str
    converged: bool
    reachable: bool
    n_evaluations: int
    tolerance: float
    budget: int
    batch_size: int
    surrogate: Any = field(default=None, repr=False, compare=False)
    notes: tuple = ()
    provenance: dict = field(default_factory=dict)
    campaign: dict | None = None

    @property
    def n_runs(self) -> int:
        return len(self.runs)

    def to_frame(self, table: str = "runs") -> pd.DataFrame:
        """``runs`` or ``history``."""
        if table == "runs":
            return self.runs.copy()
        if table == "history":
            return self.history.copy()
        raise InputError(f"to_frame: unknown table {table!r} (runs, history)")

    def to_plan(self) -> Plan:
        """The runs as a `Plan` (design ``adaptive``), e.g. to write with its sidecar."""
        pts = {f.name: (self.runs[coded_column(f.name)] if f.name in self.free
                        else np.full(len(self.runs), float(f.to_coded(self.fixed[f.name]))))
               for f in self.factors}
        return Plan.from_points(pd.DataFrame(pts), self.factors, "adaptive",
                                point_type=list(self.runs["point_type"]),
                                options={"target": self.target, "tolerance": self.tolerance,
                                         "budget": self.budget, "batch_size": self.batch_size})

    def to_dict(self) -> dict:
        return to_jsonable({
            "design": "adaptive", "response": self.response, "target": self.target, "free": list(self.free),
            "fixed": dict(self.fixed), "n_runs": self.n_runs, "n_evaluations": self.n_evaluations,
            "stopped": self.stopped, "converged": self.converged, "reachable": self.reachable,
            "tolerance": self.tolerance, "budget": self.budget, "batch_size": self.batch_size,
            "runs": self.runs.to_dict(orient="records"), "history": self.history.to_dict(orient="records"),
            "campaign": self.campaign, "notes": list(self.notes), "provenance": dict(self.provenance)})

    def summary(self) -> str:
        if len(self.history):
            last = self.history.iloc[-1]
            batches, band = int(last["batch"]), f"band fraction {last['band_fraction']:.4g}"
        else:  # the initial runs never all finished
            batches, band = 0, "no surrogate fitted"
        lines = [f"Adaptive design toward {self.response} = {self.target:g}: {self.n_runs} runs "
                 f"({self.n_evaluations} evaluated here) in {batches} batches after the initial plan",
                 f"free: {', '.join(self.free)}; fixed: {', '.join(f'{k} = {v:g}' for k, v in self.fixed.items()) or 'none'}",
                 f"stopped: {self.stopped} ({band}, tolerance {self.tolerance:g}; budget {self.budget})"]
        if self.campaign:
            c = self.campaign
            lines.append(f"campaign {c['directory']}: evaluator {c['evaluator']} (config {c['config_hash']}), seed "
                         f"{c['seed']}{', resumed' if c['resumed'] else ''}; {c['done']} runs done, {c['failed']} "
                         f"failed, {c['pending']} pending")
        if len(self.history):
            lines += ["", self.history.to_string(index=False)]
        lines += [f"note: {n}" for n in self.notes]
        return "\n".join(lines)

    def _repr_html_(self) -> str:
        import html
        return f"<pre>{html.escape(self.summary())}</pre>" + self.history.to_html(index=False, na_rep="")


def _initial_frame(initial, free_f, n_initial, seed, response):
    """The initial runs as natural values (and responses where known)."""
    if initial is None:
        plan = latin_hypercube(free_f, n_initial, seed=seed, optimization="random-cd")
        return plan.frame[[f.name for f in free_f]].reset_index(drop=True)
    frame = initial.frame if isinstance(initial, Plan) else initial
    if not isinstance(frame, pd.DataFrame):
        raise InputError("initial: give a Plan or a DataFrame with one column per free factor")
    cols = {}
    for f in free_f:
        cc = coded_column(f.name)
        if cc in frame.columns:
            cols[f.name] = f.to_natural(pd.to_numeric(frame[cc], errors="coerce").to_numpy(dtype=float))
        elif f.name in frame.columns:
            cols[f.name] = pd.to_numeric(frame[f.name], errors="coerce").to_numpy(dtype=float)
        else:
            raise InputError(f"initial: no column {f.name!r} for factor {f.name!r}")
        bad = np.flatnonzero(~np.isfinite(cols[f.name]))
        if bad.size:
            raise InputError(f"initial, row {bad[0] + 1}, column {f.name!r}: not a finite number")
        tol = 1e-9 * (f.high - f.low)
        out = np.flatnonzero((cols[f.name] < f.low - tol) | (cols[f.name] > f.high + tol))
        if out.size:
            raise InputError(f"initial, row {out[0] + 1}, column {f.name!r}: {cols[f.name][out[0]]:g} is outside "
                             f"{f.low:g}..{f.high:g}")
    out = pd.DataFrame(cols)
    if response in frame.columns:
        out[response] = pd.to_numeric(frame[response], errors="coerce").to_numpy(dtype=float)
    if len(out) == 0:
        raise InputError("initial: the plan has no runs")
    return out


def _run_one(evaluator, keys, row):
    """One run through the evaluator (module level, so process pools can pickle it)."""
    return evaluator({k: row[k] for k in keys}, row["seed"])


def _value(result, response, run):
    if not isinstance(result, Mapping) or response not in result:
        raise InputError(f"evaluator: run {run} returned no response {response!r}")
    v = float(result[response])
    if not math.isfinite(v):
        raise InputError(f"evaluator: run {run} returned a non-finite {response!r} ({v!r})")
    return v


def adaptive_design(factors: Sequence[Factor], evaluator: Callable, target: float,
                    surrogate: Callable[[np.ndarray, np.ndarray], Any], *, response: str = "y",
                    fixed: Mapping[str, float] | None = None, initial=None, n_initial: int | None = None,
                    batch_size: int = 1, budget: int = 30, tolerance: float = 0.02, seed: int = 0,
                    n_candidates: int = 1024, executor=None, z: float = 1.959963984540054,
                    min_batches: int = 1, callback: Callable | None = None) -> AdaptiveDesign:
    """Sequential design that places runs where the target contour is least certain.

    Parameters
    ----------
    factors : sequence of Factor
        Numeric factors; their ranges bound the search.
    evaluator : callable
        ``evaluator(params, seed) -> {response: value}`` (the campaign contract).
    target : float
        The level whose contour is sought, e.g. a measured angle of repose [response units].
    surrogate : callable
        ``surrogate(Z, y) -> model`` with ``model.predict(Z) -> (mean, sd)`` at coded points.
    response : str
        Name of the response in the evaluator's output.
    fixed : {factor: value}, optional
        Factors held at a value [natural units]; the others are free.
    initial : Plan or DataFrame, optional
        The starting runs (natural columns or ``<factor>__coded``); rows that already carry
        the response are taken as done (so a design can be resumed from its runs). Default: a
        Latin hypercube (centred-discrepancy optimised) of `n_initial` runs.
    n_initial : int, optional
        Runs of the default Latin hypercube; default 2 d + 3 (d free factors), at least d + 2.
    batch_size : int
        Runs chosen per step (evaluated together, e.g. by parallel workers).
    budget : int
        Largest total number of runs (initial ones included).
    tolerance : float
        Stop when the band fraction (share of the box where the target is inside the
        credible interval of f) is at most this [0..1].
    min_batches : int
        Adaptive batches run before a tolerance stop is taken (default 1): a surrogate fitted
        to the space-filling start alone is often overconfident (the study's surface, 2 free
        factors: band fraction 0.010 after the 7-run start, 0.062 after one more run).
    seed : int
        Seed of the Latin hypercube, the candidate set and the runs' seeds.
    n_candidates : int
        Sobol candidates over the coded box (rounded up to a power of 2).
    executor : object with ``map(fn, iterable)``, optional
        Evaluates a batch (e.g. a `concurrent.futures` executor); default: in turn.
    z : float
        Normal quantile of the credible band (1.96: 95 %).
    callback : callable, optional
        Called as ``callback(batch, runs, model)`` after each surrogate fit (progress, or a
        benchmark's accuracy trace).

    Returns
    -------
    AdaptiveDesign
    """
    st = design_settings(factors, target, response=response, fixed=fixed, initial=initial, n_initial=n_initial,
                   batch_size=batch_size, budget=budget, tolerance=tolerance, seed=seed, n_candidates=n_candidates,
                   z=z, min_batches=min_batches)
    if not callable(evaluator) or not callable(surrogate):
        raise InputError("evaluator and surrogate must be callables")
    mapper = executor.map if executor is not None else map
    keys = list(st.names) + list(st.fixed)
    known = st.start[response].to_numpy(dtype=float) if response in st.start.columns else None
    n_eval = 0

    def take(batch, kind, first_run, propose):
        nonlocal n_eval
        rows = batch_rows(st, propose(), batch, kind, first_run)
        todo = []
        for i, row in enumerate(rows):
            if kind == "initial" and known is not None and np.isfinite(known[i]):
                row[response] = float(known[i])
            else:
                todo.append(row)
        results = list(mapper(functools.partial(_run_one, evaluator, keys), todo))
        for row, res in zip(todo, results):
            row[response] = _value(res, response, row["run"])
        n_eval += len(todo)
        return rows

    out = design_loop(st, surrogate, take, callback)
    return design_result(st, out, n_eval)


# ------------------------------------------------------------------------------------------
# the pieces, shared with the campaign mode (`doe.adaptive_campaign`)
# ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class DesignSettings:
    """A sequential design's checked settings and what follows from them (candidates, start)."""

    factors: tuple
    free: tuple            # the free Factor objects
    names: tuple           # their names
    fixed: dict
    response: str
    target: float
    batch_size: int
    budget: int
    tolerance: float
    seed: int
    z: float
    min_batches: int
    start: pd.DataFrame    # the initial runs [natural units] (and responses where given)
    centre: np.ndarray
    half: np.ndarray
    cand: np.ndarray       # Sobol candidates [coded units]

    def to_config(self) -> dict:
        """The settings that determine the design (stored by a campaign, compared on resume)."""
        return to_jsonable({"target": self.target, "response": self.response, "fixed": self.fixed,
                            "free": list(self.names), "budget": self.budget, "batch_size": self.batch_size,
                            "tolerance": self.tolerance, "min_batches": self.min_batches,
                            "n_candidates": len(self.cand), "z": self.z,
                            "seed": self.seed, "factors": [f.to_dict() for f in self.factors]})


def design_settings(factors, target, *, response, fixed, initial, n_initial, batch_size, budget, tolerance, seed,
              n_candidates, z, min_batches=1) -> DesignSettings:
    factors = check_factors(factors, min_count=1, design="adaptive_design", numeric_only=True)
    fmap = {f.name: f for f in factors}
    fixed = dict(fixed or {})
    for k, v in fixed.items():
        if k not in fmap:
            raise InputError(f"fixed: {k!r} is not a factor ({', '.join(fmap)})")
        try:
            v = float(v)
        except (TypeError, ValueError):
            raise InputError(f"fixed: {k}={v!r} is not a number") from None
        f = fmap[k]
        if not (f.low <= v <= f.high):
            raise InputError(f"fixed: {k}={v:g} is outside its range {f.low:g}..{f.high:g}")
        fixed[k] = v
    free_f = [f for f in factors if f.name not in fixed]
    if not free_f:
        raise InputError("fixed: every factor is fixed, nothing to design")
    d = len(free_f)
    try:
        target = float(target)
    except (TypeError, ValueError):
        raise InputError(f"target: {target!r} is not a number") from None
    if not math.isfinite(target):
        raise InputError("target: must be finite")
    if not isinstance(response, str) or not response:
        raise InputError(f"response: a column name is needed, got {response!r}")
    for name, v, lo in (("batch_size", batch_size, 1), ("budget", budget, d + 2), ("seed", seed, 0),
                        ("n_candidates", n_candidates, 16), ("min_batches", min_batches, 0)):
        if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or v < lo:
            raise InputError(f"{name}: need an integer >= {lo}, got {v!r}")
    if isinstance(tolerance, bool) or not (isinstance(tolerance, (int, float)) and 0 <= tolerance < 1):
        raise InputError(f"tolerance: a band fraction in [0, 1), got {tolerance!r}")
    if not (isinstance(z, (int, float)) and math.isfinite(z) and z > 0):
        raise InputError(f"z: a positive normal quantile, got {z!r}")
    n_initial_given = n_initial is not None
    if n_initial is None:
        n_initial = 2 * d + 3
    if isinstance(n_initial, bool) or not isinstance(n_initial, (int, np.integer)) or n_initial < d + 2:
        raise InputError(f"n_initial: need at least free factors + 2 = {d + 2} runs, got {n_initial!r}")
    if n_initial_given and initial is None and n_initial > budget:
        raise InputError(f"budget: {budget} runs is less than the {n_initial} runs of the initial plan (n_initial)")
    # the default initial size (2 d + 3) shrinks to a smaller budget
    start = _initial_frame(initial, free_f, min(int(n_initial), int(budget)), int(seed), response)
    if len(start) > budget:
        raise InputError(f"budget: {budget} runs is less than the {len(start)} runs of the initial plan")
    lo = np.array([f.low for f in free_f])
    hi = np.array([f.high for f in free_f])
    cand = 2.0 * qmc.Sobol(d, scramble=True, seed=int(seed)).random_base2(int(math.ceil(math.log2(n_candidates)))) - 1.0
    return DesignSettings(factors=tuple(factors), free=tuple(free_f), names=tuple(f.name for f in free_f), fixed=fixed,
                          response=response, target=target, batch_size=int(batch_size), budget=int(budget),
                          tolerance=float(tolerance), seed=int(seed), z=float(z), min_batches=int(min_batches),
                          start=start, centre=(lo + hi) / 2,
                          half=(hi - lo) / 2, cand=cand)


def batch_rows(st: DesignSettings, points: np.ndarray, batch: int, kind: str, first_run: int) -> list[dict]:
    """The rows of one batch: run, batch, point_type, factors [natural], coded free factors, seed."""
    rows = []
    for i, x in enumerate(np.asarray(points, dtype=float)):
        run = first_run + i
        params = {**{n: float(v) for n, v in zip(st.names, x)}, **st.fixed}
        rows.append({"run": run, "batch": batch, "point_type": kind, **params,
                     **{coded_column(n): float(c) for n, c in zip(st.names, (x - st.centre) / st.half)},
                     "seed": run_seed(st.seed, run)})
    return rows


@dataclass
class LoopOutcome:
    rows: list
    history: list
    stopped: str
    notes: list
    model: Any


class StopDesign(Exception):
    """Raised by a batch provider to end the design early (e.g. a campaign's failed runs)."""

    def __init__(self, stopped: str, note: str):
        super().__init__(note)
        self.stopped, self.note = stopped, note


def design_loop(st: DesignSettings, surrogate, take: Callable, callback: Callable | None = None) -> LoopOutcome:
    """The sequential design: fit, check the band, pick a batch, repeat.

    ``take(batch, kind, first_run, propose) -> rows`` supplies each batch's rows with their
    responses; ``propose()`` computes the batch's points [natural units] (a provider that has
    the batch already, e.g. recorded in a campaign, need not call it). It may raise
    `StopDesign`.
    """
    names, target, z, cand = st.names, st.target, st.z, st.cand
    rows: list[dict] = []
    history: list[dict] = []
    notes: list[str] = []
    model = None
    batch = 0
    try:
        rows += take(0, "initial", 1, lambda: st.start[list(names)].to_numpy(dtype=float))
        while True:
            Z = np.array([[r[coded_column(n)] for n in names] for r in rows])
            y = np.array([r[st.response] for r in rows])
            model = surrogate(Z, y)
            if callback is not None:
                callback(batch, pd.DataFrame(rows), model)
            m, s = model.predict(cand)
            frac = band_fraction(m, s, target, z)
            inside = np.abs(m - target) <= z * s
            entry = {"batch": batch, "n_runs": len(rows), "band_fraction": frac,
                     "band_sd_max": float(s[inside].max()) if inside.any() else None, "criterion_max": None}
            history.append(entry)
            if not inside.any() and (np.all(m > target) or np.all(m < target)):
                stopped = "unreachable"
                notes.append(f"the surrogate puts the whole box {'above' if m.min() > target else 'below'} the "
                             f"target (predicted {m.min():.4g} .. {m.max():.4g}, no candidate within {z:.3g} sd): "
                             f"unreachable")
                break
            if frac <= st.tolerance and batch >= st.min_batches:
                stopped = "tolerance"
                break
            room = st.budget - len(rows)
            if room <= 0:
                stopped = "budget"
                break
            q = min(st.batch_size, room)
            ei0 = contour_expected_improvement(m, s, target)
            entry["criterion_max"] = float(ei0.max())

            def propose(m=m, s=s, Z=Z, y=y, q=q, ei0=ei0):
                picks = []
                Zb, yb, mb = Z, y, model
                for j in range(q):
                    mj, sj = (m, s) if j == 0 else mb.predict(cand)
                    ei = ei0 if j == 0 else contour_expected_improvement(mj, sj, target)
                    k = int(np.argmax(ei))
                    picks.append(cand[k])
                    if j + 1 < q:  # kriging believer: the surrogate's own mean as the fantasised response
                        Zb = np.vstack([Zb, cand[k]])
                        yb = np.append(yb, mj[k])
                        mb = surrogate(Zb, yb)
                return st.centre + np.array(picks) * st.half

            batch += 1
            rows += take(batch, "adaptive", len(rows) + 1, propose)
    except StopDesign as stop:
        stopped = stop.stopped
        notes.append(stop.note)
    return LoopOutcome(rows=rows, history=history, stopped=stopped, notes=notes, model=model)


def design_result(st: DesignSettings, out: LoopOutcome, n_eval: int, extra_notes=(), campaign=None) -> "AdaptiveDesign":
    runs = pd.DataFrame(out.rows)
    # object columns keep None (a float column would turn it into NaN)
    hist = pd.DataFrame({c: pd.Series([h[c] for h in out.history], dtype=object if c in ("band_sd_max", "criterion_max")
                                      else None) for c in ("batch", "n_runs", "band_fraction", "band_sd_max",
                                                           "criterion_max")})
    notes = list(out.notes)
    notes.append(f"band fraction estimated on {len(st.cand)} Sobol candidates of the coded box (seed {st.seed})")
    if out.stopped == "budget":
        notes.append(f"run budget {st.budget} spent before the band fraction reached {st.tolerance:g}")
    notes += list(extra_notes)
    return AdaptiveDesign(factors=st.factors, free=st.names, fixed=dict(st.fixed), response=st.response,
                          target=st.target, runs=runs, history=hist, stopped=out.stopped,
                          converged=out.stopped == "tolerance",
                          reachable=None if out.stopped == "failed" else out.stopped != "unreachable",
                          n_evaluations=int(n_eval), tolerance=st.tolerance, budget=st.budget,
                          batch_size=st.batch_size, surrogate=out.model, notes=tuple(notes),
                          provenance=stamp(st.to_config(), st.seed), campaign=campaign)
