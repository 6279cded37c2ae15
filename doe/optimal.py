"""Optimal designs from a candidate set: D-optimal (maximise |X'X|) or I-optimal (minimise the
average prediction variance over the region), for mixed numeric and categorical factors and a
given model, by exchange algorithms.

- ``fedorov``: the modified Fedorov exchange (Cook & Nachtsheim 1980, Technometrics 22, 315):
  for each design point in turn, swap it for the candidate point that improves the criterion
  most; passes repeat until no swap improves it.
- ``coordinate``: coordinate exchange (Meyer & Nachtsheim 1995, Technometrics 37, 60): for each
  design point and each factor in turn, try every level of that factor. Each pass costs
  n x (sum of the factors' level counts) criterion evaluations instead of n x (number of
  candidates); the level grid's model matrix is held in memory (up to 200000 combinations).

Both start from `n_starts` random designs (seeded) and keep the best. As Design-Expert, the
runs beyond the model's p columns go by default to 5 replicate points (copies of the
highest-leverage optimal points: pure error) and 5 lack-of-fit points (candidates as far as
possible from the others), so the design can test its model's lack of fit. Criteria are evaluated
on the information matrix M = X'X of the model matrix in coded units (effect-coded categorical
factors, `doe.terms`), regularised as M + 1e-9 trace(M)/p I so that a singular starting design
still has a finite criterion; the returned design is checked to be of full rank.

The candidate set is by default the full factorial of each factor's levels: categorical
labels; numeric factors their own natural levels (``speed=5/10/15``) or `n_levels` equally
spaced levels from low to high. The study's Table 1 case (variety 2 categories, speed
5/10/15 r/min, wall 3 categories, fill 30/35 %) has 2 x 3 x 3 x 2 = 36 candidates.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Sequence

import numpy as np
import pandas as pd

from doe.evaluation import region_moments
from doe.factorial import mixed_levels, check_count, factor_levels
from doe.factors import Factor, check_factors
from doe.plan import Plan
from doe.terms import MODELS, model_matrix, model_terms, parse_terms, term_name
from seedcal.errors import InputError

__all__ = ["optimal_design", "candidate_set", "CRITERIA", "ALGORITHMS"]

CRITERIA = ("D", "I")
ALGORITHMS = ("fedorov", "coordinate")
_REGULARISE = 1e-9   # relative ridge on M during the search (see module docstring)
_IMPROVE = 1e-10     # relative improvement below which a swap is not taken (stops cycling)
_MAX_GRID = 200_000  # level combinations held as a model matrix (200000 x 36 columns: 58 MB)


def candidate_set(factors: Sequence[Factor], n_levels: int = 3) -> pd.DataFrame:
    """Full factorial of the factors' levels: coded numeric values, categorical labels."""
    levels = [factor_levels(f, n_levels) for f in factors]
    idx = mixed_levels([len(lv) for lv in levels])
    return pd.DataFrame({f.name: [lv[i] for i in idx[:, j]] for j, (f, lv) in enumerate(zip(factors, levels))})


def _coded_candidates(candidates: pd.DataFrame, factors: Sequence[Factor]) -> pd.DataFrame:
    """User candidates in natural units -> coded numeric columns, validated labels."""
    out = {}
    for f in factors:
        if f.name not in candidates.columns:
            raise InputError(f"optimal_design: candidates have no column {f.name!r}")
        col = candidates[f.name]
        if f.is_numeric:
            vals = pd.to_numeric(col, errors="coerce")
            if vals.isna().any():
                i = int(np.flatnonzero(vals.isna().to_numpy())[0])
                raise InputError(f"optimal_design: candidates, row {i + 1}, column {f.name!r}: {col.iloc[i]!r} is not a number")
            out[f.name] = f.to_coded(vals.to_numpy(dtype=float))
        else:
            labels = col.astype(str).to_numpy()
            bad = sorted(set(labels) - set(f.levels))
            if bad:
                raise InputError(f"optimal_design: candidates, column {f.name!r}: {bad[0]!r} is not a level of {f.name!r}")
            out[f.name] = labels
    return pd.DataFrame(out)


class _Criterion:
    """Criterion to minimise over stacks of information matrices: -log|M| (D) or tr(M^-1 W) (I)."""

    def __init__(self, kind: str, W: np.ndarray | None, p: int):
        self.kind, self.W, self.p = kind, W, p

    def __call__(self, Ms: np.ndarray) -> np.ndarray:
        ridge = _REGULARISE * np.trace(Ms, axis1=-2, axis2=-1)[..., None, None] / self.p + 1e-300
        Mr = Ms + ridge * np.eye(self.p)
        if self.kind == "D":
            sign, logdet = np.linalg.slogdet(Mr)
            return np.where(sign > 0, -logdet, np.inf)
        inv = np.linalg.inv(Mr)
        return np.einsum("...ij,ji->...", inv, self.W)


def _fedorov(Xc: np.ndarray, design: np.ndarray, crit: _Criterion, max_passes: int) -> tuple[np.ndarray, float]:
    design = design.copy()
    M = Xc[design].T @ Xc[design]
    outer = np.einsum("ni,nj->nij", Xc, Xc)  # each candidate's x x'
    value = float(crit(M[None])[0])
    for _ in range(max_passes):
        improved = False
        for i in range(len(design)):
            trial = M - outer[design[i]] + outer  # swap row i for every candidate
            vals = crit(trial)
            j = int(np.argmin(vals))
            if vals[j] < value - _IMPROVE * max(1.0, abs(value)):
                M = trial[j]
                design[i] = j
                value = float(vals[j])
                improved = True
        if not improved:
            break
    return design, value


def _coordinate(Xc: np.ndarray, strides: np.ndarray, n_levels: Sequence[int], design: np.ndarray,
                crit: _Criterion, max_passes: int) -> tuple[np.ndarray, float]:
    """Coordinate exchange on the level grid: design rows are indices into the full grid `Xc`
    (Yates order, factor f's level index times strides[f]), so changing one factor's level is
    an index shift and no model matrix is rebuilt."""
    design = design.copy()
    M = Xc[design].T @ Xc[design]
    value = float(crit(M[None])[0])
    for _ in range(max_passes):
        improved = False
        for i in range(len(design)):
            for stride, nl in zip(strides, n_levels):
                current = (design[i] // stride) % nl
                trials = design[i] + (np.arange(nl) - current) * stride
                Xt = Xc[trials]
                xi = Xc[design[i]]
                Ms = M - np.outer(xi, xi) + np.einsum("ni,nj->nij", Xt, Xt)
                vals = crit(Ms)
                j = int(np.argmin(vals))
                if vals[j] < value - _IMPROVE * max(1.0, abs(value)):
                    design[i] = trials[j]
                    M = Ms[j]
                    value = float(vals[j])
                    improved = True
        if not improved:
            break
    return design, value


_DE_EXTRA = 5  # Design-Expert's default lack-of-fit points, and replicate points


def _extra_points(n_runs, p, replicate_points, lack_of_fit_points):
    """(replicates, lack-of-fit points, notes) out of `n_runs` for a p-column model."""
    spare = n_runs - p
    notes = []
    given = {"replicate_points": replicate_points, "lack_of_fit_points": lack_of_fit_points}
    for k, v in given.items():
        if v is not None:
            check_count(v, k, "optimal_design")
    if replicate_points is not None and lack_of_fit_points is not None:
        if replicate_points + lack_of_fit_points > spare:
            raise InputError(f"optimal_design: {n_runs} runs for {p} model columns leave {spare} for "
                             f"{replicate_points} replicate and {lack_of_fit_points} lack-of-fit points")
        return replicate_points, lack_of_fit_points, notes
    rep = replicate_points if replicate_points is not None else min(_DE_EXTRA, max(spare, 0))
    if rep > spare:
        raise InputError(f"optimal_design: {n_runs} runs for {p} model columns leave {spare} for {rep} replicates")
    lof = lack_of_fit_points if lack_of_fit_points is not None else min(_DE_EXTRA, spare - rep)
    if lof > spare - rep:
        raise InputError(f"optimal_design: {n_runs} runs for {p} model columns and {rep} replicates leave "
                         f"{spare - rep} for {lof} lack-of-fit points")
    if rep + lof < 2 * _DE_EXTRA and (replicate_points is None or lack_of_fit_points is None):
        notes.append(f"{n_runs} runs for {p} model columns: {rep} replicate and {lof} lack-of-fit points "
                     f"(Design-Expert's default is {_DE_EXTRA} each, {p + 2 * _DE_EXTRA} runs)"
                     + ("; no pure error: the lack of fit cannot be tested" if rep == 0 else ""))
    return rep, lof, notes


def _far_points(cand: pd.DataFrame, design: pd.DataFrame, factors, k: int) -> pd.DataFrame:
    """`k` candidates added one at a time, each the farthest (coded distance; a different
    categorical level counts 1) from every design point and those already added."""
    def dist(a: pd.DataFrame, b_row) -> np.ndarray:
        d2 = np.zeros(len(a))
        for f in factors:
            col = a[f.name].to_numpy()
            d2 += (col.astype(float) - float(b_row[f.name])) ** 2 if f.is_numeric else (col != b_row[f.name]) * 1.0
        return d2
    near = np.full(len(cand), np.inf)
    for _, row in design.iterrows():
        near = np.minimum(near, dist(cand, row))
    picked = []
    for _ in range(k):
        i = int(np.argmax(near))
        picked.append(i)
        near = np.minimum(near, dist(cand, cand.iloc[i]))
    return cand.iloc[picked].reset_index(drop=True)


def optimal_design(factors: Sequence[Factor], n_runs: int, model: str = "linear", terms: Sequence[str] | None = None,
                   criterion: str = "D", algorithm: str = "fedorov", candidates: pd.DataFrame | None = None,
                   n_levels: int = 3, n_starts: int = 20, seed: int = 0, max_passes: int = 100,
                   randomize: bool = False, lack_of_fit_points: int | None = None,
                   replicate_points: int | None = None) -> Plan:
    """D- or I-optimal design of `n_runs` runs for a model, with Design-Expert's lack-of-fit and
    replicate points.

    Parameters
    ----------
    factors : sequence of Factor
        Numeric and categorical factors.
    n_runs : int
        Runs in the design (>= the number of model columns p).
    model : {"mean", "linear", "2fi", "quadratic", "cubic"}
        Standard model (`doe.terms.model_terms`; ``linear`` = main effects), unless `terms`.
    terms : sequence of str, optional
        Model terms by name (``"B"``, ``"B^2"``, ``"A*C"``); the intercept is added.
    criterion : {"D", "I"}
    algorithm : {"fedorov", "coordinate"}
    candidates : DataFrame, optional
        Candidate points in natural units (categorical labels); default the full factorial of
        the factors' levels (module docstring). Fedorov exchange only.
    n_levels : int
        Levels of numeric factors without levels of their own.
    n_starts : int
        Random starting designs; the best result is kept.
    seed : int
        Seed of the starting designs (and of the run order when `randomize`).
    max_passes : int
        Upper bound on exchange passes per start.
    lack_of_fit_points, replicate_points : int, optional
        Of the `n_runs`, this many are candidate points as far as possible from the others
        (``lack_of_fit``: they test the model away from its optimal points) and copies of the
        highest-leverage optimal points (``replicate``: pure error for the lack-of-fit test);
        the rest are the optimal points. Default: Design-Expert's 5 and 5, fewer where `n_runs`
        leaves fewer runs beyond the model's p columns (replicates first, with a note); give 0
        for a purely optimal design.

    Returns
    -------
    Plan with ``point_type`` ``optimal``, ``lack_of_fit``, ``replicate``; options record the
    model terms, the criterion value (of the whole design) and the search settings.
    """
    factors = check_factors(factors, min_count=1, design="optimal_design")
    n_runs = check_count(n_runs, "n_runs", "optimal_design", minimum=1)
    n_starts = check_count(n_starts, "n_starts", "optimal_design", minimum=1)
    max_passes = check_count(max_passes, "max_passes", "optimal_design", minimum=1)
    n_levels = check_count(n_levels, "n_levels", "optimal_design", minimum=2)
    seed = check_count(seed, "seed", "optimal_design")
    crit_name = str(criterion).upper()
    if crit_name not in CRITERIA:
        raise InputError(f"optimal_design: criterion must be D or I, got {criterion!r}")
    if algorithm not in ALGORITHMS:
        raise InputError(f"optimal_design: algorithm must be one of {', '.join(ALGORITHMS)}, got {algorithm!r}")
    if terms is not None:
        tlist, model_name = parse_terms(list(terms), factors), "custom"
    else:
        if model not in MODELS:
            raise InputError(f"optimal_design: unknown model {model!r}; choose one of {', '.join(MODELS)}")
        tlist, model_name = model_terms(factors, model), model
    level_lists = [factor_levels(f, n_levels) for f in factors]
    for f, lv in zip(factors, level_lists):
        if f.is_numeric:
            need = max([p for t in tlist for nm, p in t if nm == f.name] + [0]) + 1
            if len(lv) < need:
                raise InputError(f"optimal_design: factor {f.name!r} has {len(lv)} levels; the model's power "
                                 f"{need - 1} in it needs at least {need}")
    if candidates is not None:
        if algorithm != "fedorov":
            raise InputError("optimal_design: a candidate set is used by the fedorov algorithm only")
        if not isinstance(candidates, pd.DataFrame) or candidates.empty:
            raise InputError("optimal_design: candidates must be a non-empty DataFrame")
        cand = _coded_candidates(candidates, factors)
    else:
        size = math.prod(len(lv) for lv in level_lists)
        if size > _MAX_GRID:
            raise InputError(f"optimal_design: {size} level combinations is too many (limit {_MAX_GRID}); "
                             "give fewer levels or a candidate set")
        cand = candidate_set(factors, n_levels)
    strides = np.cumprod([1] + [len(lv) for lv in level_lists[:-1]])
    Xc, columns, _ = model_matrix(cand, factors, tlist)
    p = Xc.shape[1]
    if n_runs < p:
        raise InputError(f"optimal_design: {n_runs} runs cannot estimate {p} model columns ({', '.join(columns)})")
    if np.linalg.matrix_rank(Xc) < p:
        raise InputError(f"optimal_design: the candidate set cannot estimate the model ({p} columns, "
                         f"rank {np.linalg.matrix_rank(Xc)})")
    n_rep, n_lof, notes = _extra_points(n_runs, p, replicate_points, lack_of_fit_points)
    n_model = n_runs - n_rep - n_lof
    W = region_moments(factors, tlist)[0] if crit_name == "I" else None
    crit = _Criterion(crit_name, W, p)
    rng = np.random.default_rng(seed)
    best_rows, best_value = None, np.inf
    for _ in range(n_starts):
        start = rng.integers(0, len(cand), n_model)
        if algorithm == "fedorov":
            design, value = _fedorov(Xc, start, crit, max_passes)
            rows = cand.iloc[design].reset_index(drop=True)
        else:
            design, value = _coordinate(Xc, strides, [len(lv) for lv in level_lists], start, crit, max_passes)
            rows = cand.iloc[design].reset_index(drop=True)
        if value < best_value - _IMPROVE * max(1.0, abs(best_value)) or best_rows is None:
            best_rows, best_value = rows, value
    X, _, _ = model_matrix(best_rows, factors, tlist)
    if np.linalg.matrix_rank(X) < p:
        raise InputError(f"optimal_design: no full-rank design of {n_runs} runs was found for the model; "
                         "add runs or starts")
    types = ["optimal"] * len(best_rows)
    if n_lof:
        lof = _far_points(cand, best_rows, factors, n_lof)
        best_rows = pd.concat([best_rows, lof], ignore_index=True)
        types += ["lack_of_fit"] * len(lof)
    if n_rep:
        # Design-Expert replicates the points with the highest leverage under the model
        h = np.einsum("ij,jk,ik->i", X, np.linalg.pinv(X.T @ X), X)
        first = ~best_rows.iloc[: len(X)].duplicated().to_numpy()
        pick = [i for i in np.argsort(-h, kind="stable") if first[i]][:n_rep]
        pick += [i for i in np.argsort(-h, kind="stable") if i not in pick][: n_rep - len(pick)]
        best_rows = pd.concat([best_rows, best_rows.iloc[pick]], ignore_index=True)
        types += ["replicate"] * len(pick)
    X, _, _ = model_matrix(best_rows, factors, tlist)
    best_rows = best_rows.assign(_type=types)
    # standard order: sort the runs by the candidate order (Yates order of the levels)
    key = best_rows.copy()
    for f, lv in zip(factors, level_lists):
        pos = {(round(v, 12) if f.is_numeric else v): i for i, v in enumerate(lv)}
        key[f.name] = [pos.get(round(float(v), 12) if f.is_numeric else v, len(lv)) for v in best_rows[f.name]]
    order = np.lexsort([key[f.name].to_numpy() for f in factors]
                       + [pd.Categorical(best_rows["_type"], ["optimal", "lack_of_fit", "replicate"]).codes])
    best_rows = best_rows.iloc[order].reset_index(drop=True)
    types = best_rows.pop("_type").tolist()
    sign, logdet = np.linalg.slogdet(X.T @ X)
    value = float(logdet) if crit_name == "D" else float(np.trace(np.linalg.inv(X.T @ X) @ W))
    plan = Plan.from_points(best_rows, factors, "optimal", point_type=types, randomize=randomize, seed=seed,
                            notes=notes,
                            options={"criterion": crit_name, "algorithm": algorithm, "model": model_name,
                                     "terms": [term_name(t) for t in tlist], "n_runs": n_runs,
                                     "model_points": n_model, "lack_of_fit_points": n_lof,
                                     "replicate_points": n_rep,
                                     "n_candidates": len(cand) if algorithm == "fedorov" else None,
                                     "n_starts": n_starts, "search_seed": seed,
                                     "log_det_information" if crit_name == "D" else "i_criterion": value,
                                     "d_efficiency": float(100 * math.exp(float(logdet) / p) / n_runs)})
    return dataclasses.replace(plan, seed=seed)
