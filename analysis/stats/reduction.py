"""Model reduction: backward, forward and stepwise selection by p-value keeping hierarchy, and
AICc/BIC selection.

Backward elimination (Design-Expert's "Backward", alpha out 0.10 by default): at each step the
term with the largest partial (Type III) p-value is removed if that p exceeds `alpha_out`,
among the terms whose removal keeps the model hierarchical (a term is protected while a
higher-order term that contains it is in the model); then the model is refitted. Terms left
with p > alpha_out only because they are protected are reported as kept for hierarchy.

Forward selection (Design-Expert's "Forward", alpha in 0.10): from the mean model, at each step
every term of the start model not yet in is tried, with the hierarchy parents it lacks; the one
with the smallest partial p-value in the enlarged model enters (its parents with it) if that p
is below `alpha_in`. Stepwise (Design-Expert's "Stepwise", alpha in = alpha out =
0.10): a forward step, then backward steps (as above, with `alpha_out`) on the result, until
neither changes the model (a model met before ends it).

Information criteria (statsmodels' convention, so the numbers can be checked against it):
-2 log L = n ln(2 pi RSS / n) + n, k = number of coefficients (intercept and blocks included),
AIC = -2 log L + 2k, AICc = AIC + 2k(k + 1) / (n - k - 1), BIC = -2 log L + k ln n. Selection
searches every hierarchical sub-model of the start model when it has at most `max_exhaustive`
terms, otherwise goes backward one term at a time while the criterion falls.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from analysis.stats.rsm import ResponseSurfaceFit
from doe.terms import hierarchy_parents, is_hierarchical, term_name
from seedcal.errors import InputError
from analysis.stats.rsm import fit_response_surface

__all__ = ["ReductionResult", "backward_elimination", "forward_selection", "stepwise_selection",
           "select_by_criterion", "information_criteria"]


@dataclass(frozen=True)
class ReductionResult:
    """Outcome of a model reduction.

    Attributes
    ----------
    method : str
        ``backward``, ``forward``, ``stepwise`` (p-values), ``aicc`` or ``bic``.
    start_terms, final_terms : list of str
        Term names (``Intercept`` first).
    removed : list of dict
        In removal order: term, p (backward) or criterion value after removal.
    kept_for_hierarchy : list of str
        Final terms with p > alpha_out that stay only because a higher-order term contains them.
    steps : DataFrame
        One row per step: step, removed, p or criterion, n_terms.
    fit : ResponseSurfaceFit
        The reduced model, refitted.
    """

    method: str
    start_terms: list
    final_terms: list
    removed: list
    kept_for_hierarchy: list
    steps: pd.DataFrame
    fit: ResponseSurfaceFit
    alpha_out: float | None = None
    notes: tuple = field(default=())
    added: list = field(default_factory=list)
    alpha_in: float | None = None

    def to_frame(self) -> pd.DataFrame:
        return self.steps.copy()

    def to_dict(self) -> dict:
        return {"method": self.method, "alpha_in": self.alpha_in, "alpha_out": self.alpha_out,
                "start_terms": list(self.start_terms), "final_terms": list(self.final_terms),
                "added": [dict(r) for r in self.added], "removed": [dict(r) for r in self.removed],
                "kept_for_hierarchy": list(self.kept_for_hierarchy), "fit": self.fit.to_dict(),
                "notes": list(self.notes)}

    def summary(self) -> str:
        lines = [f"Model reduction ({self.method}" + (f", alpha in {self.alpha_in:g}" if self.alpha_in else "")
                 + (f", alpha out {self.alpha_out:g}" if self.alpha_out else "") + ")",
                 "  start: " + (" + ".join(self.start_terms[1:]) or "the mean"),
                 "  final: " + (" + ".join(self.final_terms[1:]) or "the mean")]
        for r in self.added:
            lines.append(f"  added {r['term']} (p = {r['p']:.4g})"
                         + (f" with {', '.join(r['with_parents'])} for hierarchy" if r.get("with_parents") else ""))
        for r in self.removed:
            val = r.get("p", r.get("criterion"))
            lines.append(f"  removed {r['term']} ({'p' if 'p' in r else self.method} = {val:.4g})")
        if self.kept_for_hierarchy:
            lines.append("  kept only for hierarchy: " + ", ".join(self.kept_for_hierarchy))
        lines += [f"note: {n}" for n in self.notes]
        return "\n".join(lines)


def _term_p(fit: ResponseSurfaceFit) -> dict:
    t = fit.anova_table(ss_type=3).table
    names = set(fit.terms[1:])
    return {r["source"]: r["p"] for r in t.to_dict(orient="records") if r["source"] in names}


def _protected(terms: list) -> set:
    """Terms that are a hierarchy parent of another term in the model."""
    out = set()
    for t in terms:
        stack = list(hierarchy_parents(t))
        while stack:
            par = stack.pop()
            if par and par not in out:
                out.add(par)
                stack.extend(hierarchy_parents(par))
    return out


def backward_elimination(fit: ResponseSurfaceFit, alpha_out: float = 0.1, hierarchy: bool = True) -> ReductionResult:
    """Backward elimination by partial p-value (module docstring). `hierarchy=False` lets any
    term go (Design-Expert's behaviour without hierarchy; the model may then not be hierarchical)."""
    if not isinstance(fit, ResponseSurfaceFit):
        raise InputError("backward_elimination: expected a fitted response surface")
    if not (0 < alpha_out < 1):
        raise InputError(f"alpha_out must be between 0 and 1, got {alpha_out!r}")
    if fit.df_resid <= 0:
        raise InputError("backward_elimination: the start model is saturated (no residual df); no p-values")
    current = fit
    removed, steps, notes = [], [], []
    while True:
        terms = list(current._terms)
        pvals = _term_p(current)
        prot = _protected(terms) if hierarchy else set()
        cand = [(pvals[term_name(t)], term_name(t)) for t in terms[1:]
                if t not in prot and pvals.get(term_name(t)) is not None]
        if not cand:
            break
        p, worst = max(cand)
        if p <= alpha_out:
            break
        keep = [term_name(t) for t in terms[1:] if term_name(t) != worst]
        removed.append({"term": worst, "p": float(p)})
        steps.append({"step": len(steps) + 1, "removed": worst, "p": float(p), "n_terms": len(keep)})
        if not keep:
            notes.append("every term removed: the mean model remains")
            current = _mean_fit(current)
            break
        current = current.refit(keep)
    pvals = _term_p(current) if current.df_resid > 0 else {}
    prot = _protected(list(current._terms)) if hierarchy else set()
    kept = [term_name(t) for t in current._terms[1:]
            if t in prot and pvals.get(term_name(t)) is not None and pvals[term_name(t)] > alpha_out]
    if not hierarchy and not is_hierarchical(current._terms):
        notes.append("the reduced model is not hierarchical")
    return ReductionResult(method="backward", start_terms=list(fit.terms), final_terms=list(current.terms),
                           removed=removed, kept_for_hierarchy=kept,
                           steps=pd.DataFrame(steps, columns=["step", "removed", "p", "n_terms"]), fit=current,
                           alpha_out=alpha_out, notes=tuple(notes))


def _refit(fit, names):
    return fit.refit(names) if names else _mean_fit(fit)


def _forward_step(fit, current, pool, alpha_in, hierarchy):
    """The term of `pool` with the smallest partial p when added to `current` (hierarchy
    parents in), and that fit; None when none has p < alpha_in."""
    have = set(current._terms)
    best = None
    for t in pool:
        if t in have:
            continue
        need = [par for par in _ancestors(t) if par not in have] if hierarchy else []
        order = {term_name(u): i for i, u in enumerate(fit._terms)}  # the start model's term order
        names = sorted({term_name(u) for u in [*current._terms[1:], *need, t]}, key=lambda n: order.get(n, len(order)))
        try:
            cand = fit.refit(names)
        except InputError:  # aliased in this design, or too many terms for the runs
            continue
        if cand.df_resid <= 0:
            continue
        p = _term_p(cand).get(term_name(t))
        if p is not None and (best is None or p < best[0]):
            best = (float(p), t, cand)
    if best is None or best[0] >= alpha_in:
        return None
    return best


def _backward_step(current, alpha_out, hierarchy):
    if current.df_resid <= 0 or len(current._terms) <= 1:
        return None
    pvals = _term_p(current)
    prot = _protected(list(current._terms)) if hierarchy else set()
    cand = [(pvals[term_name(t)], term_name(t)) for t in current._terms[1:]
            if t not in prot and pvals.get(term_name(t)) is not None]
    if not cand:
        return None
    p, worst = max(cand)
    if p <= alpha_out:
        return None
    return float(p), worst, _refit(current, [term_name(t) for t in current._terms[1:] if term_name(t) != worst])


def _ancestors(term) -> list:
    """Every lower-order term that `term` needs for hierarchy, lowest order first."""
    out, stack = [], list(hierarchy_parents(term))
    while stack:
        par = stack.pop()
        if par and par not in out:
            out.append(par)
            stack.extend(hierarchy_parents(par))
    return sorted(out, key=lambda t: sum(pw for _, pw in t))


def _check_alphas(**alphas):
    for k, a in alphas.items():
        if not (isinstance(a, (int, float)) and 0 < a < 1):
            raise InputError(f"{k} must be between 0 and 1, got {a!r}")


def forward_selection(fit: ResponseSurfaceFit, alpha_in: float = 0.1, hierarchy: bool = True) -> ReductionResult:
    """Forward selection by partial p-value from the mean model over the terms of `fit`
    (module docstring)."""
    if not isinstance(fit, ResponseSurfaceFit):
        raise InputError("forward_selection: expected a fitted response surface")
    _check_alphas(alpha_in=alpha_in)
    return _select(fit, "forward", alpha_in, None, hierarchy)


def stepwise_selection(fit: ResponseSurfaceFit, alpha_in: float = 0.1, alpha_out: float = 0.1,
                       hierarchy: bool = True) -> ReductionResult:
    """Stepwise selection: forward steps (alpha in) each followed by backward steps (alpha out)
    (module docstring)."""
    if not isinstance(fit, ResponseSurfaceFit):
        raise InputError("stepwise_selection: expected a fitted response surface")
    _check_alphas(alpha_in=alpha_in, alpha_out=alpha_out)
    return _select(fit, "stepwise", alpha_in, alpha_out, hierarchy)


def _select(fit, method, alpha_in, alpha_out, hierarchy):
    pool = list(fit._terms[1:])
    current = _mean_fit(fit)
    added, removed, steps, notes = [], [], [], []
    seen = {tuple(current.terms)}
    while True:
        step = _forward_step(fit, current, pool, alpha_in, hierarchy)
        if step is None:
            break
        before = set(current.terms)
        p, t, current = step
        with_it = [u for u in current.terms[1:] if u not in before and u != term_name(t)]
        added.append({"term": term_name(t), "p": p, **({"with_parents": with_it} if with_it else {})})
        steps.append({"step": len(steps) + 1, "added": ", ".join([*with_it, term_name(t)]), "removed": None, "p": p,
                      "n_terms": len(current.terms) - 1})
        while method == "stepwise":
            back = _backward_step(current, alpha_out, hierarchy)
            if back is None:
                break
            p, worst, current = back
            removed.append({"term": worst, "p": p})
            steps.append({"step": len(steps) + 1, "added": None, "removed": worst, "p": p,
                          "n_terms": len(current.terms) - 1})
        key = tuple(current.terms)
        if key in seen:
            notes.append("the selection returned to a model met before: stopped there")
            break
        seen.add(key)
    final = set(current.terms)
    left_out = [term_name(t) for t in pool if term_name(t) not in final]
    if left_out:
        notes.append("not entered: " + ", ".join(left_out))
    return ReductionResult(method=method, start_terms=list(fit.terms), final_terms=list(current.terms),
                           removed=removed, kept_for_hierarchy=[],
                           steps=pd.DataFrame(steps, columns=["step", "added", "removed", "p", "n_terms"]),
                           fit=current, alpha_out=alpha_out, notes=tuple(notes), added=added, alpha_in=alpha_in)


def _mean_fit(fit):
    return fit_response_surface(fit.data, fit.response, list(fit.factors), model="mean", block=fit.block,
                                where=fit.where)


def information_criteria(rss: float, n: int, k: int) -> dict:
    """AIC, AICc, BIC of a Gaussian linear model with `k` coefficients and residual SS `rss`.

    For callers holding only the residual SS; the selection itself (`_criterion`) takes the
    same numbers from the statsmodels fit (tests/test_rsm_analysis.py checks they agree).
    """
    if rss <= 0:
        return {"aic": None, "aicc": None, "bic": None}
    m2ll = n * np.log(2 * np.pi * rss / n) + n
    aic = m2ll + 2 * k
    aicc = aic + 2 * k * (k + 1) / (n - k - 1) if n - k - 1 > 0 else None
    return {"aic": float(aic), "aicc": None if aicc is None else float(aicc), "bic": float(m2ll + k * np.log(n))}


def _criterion(fit: ResponseSurfaceFit, name: str):
    """AIC, AICc or BIC of `fit` from statsmodels (`OLSResults.aic`, `bic`;
    `eval_measures.aicc`), k = number of coefficients, intercept and blocks included; None for
    an exact fit (residual SS 0) and, for AICc, when n - k - 1 <= 0."""
    from statsmodels.tools.eval_measures import aicc
    ols = fit._ols
    if not float(ols.ssr) > 0:
        return None
    k = int(ols.df_model + ols.k_constant)
    if name == "aicc":
        return float(aicc(ols.llf, ols.nobs, k)) if ols.nobs - k - 1 > 0 else None
    return float({"aic": ols.aic, "bic": ols.bic}[name])


def select_by_criterion(fit: ResponseSurfaceFit, criterion: str = "aicc", hierarchy: bool = True,
                        max_exhaustive: int = 12) -> ReductionResult:
    """The sub-model of `fit` (hierarchical unless `hierarchy=False`) with the smallest AICc or BIC."""
    if criterion not in ("aicc", "bic"):
        raise InputError(f"criterion must be 'aicc' or 'bic', got {criterion!r}")
    terms = list(fit._terms[1:])
    notes = []
    best_val, best_fit = _criterion(fit, criterion), fit
    if best_val is None:
        raise InputError(f"select_by_criterion: {criterion} undefined for the start model (too few runs or exact fit)")
    evaluated = 0
    if len(terms) <= max_exhaustive:
        for r in range(len(terms)):  # r = number of terms kept (the full model is the start value)
            for subset in itertools.combinations(terms, r):
                subset = list(subset)
                if hierarchy and not is_hierarchical([()] + subset):
                    continue
                try:
                    cand = fit.refit([term_name(t) for t in subset]) if subset else _mean_fit(fit)
                except InputError:
                    continue
                evaluated += 1
                v = _criterion(cand, criterion)
                if v is not None and v < best_val - 1e-12:
                    best_val, best_fit = v, cand
        notes.append(f"exhaustive search over {evaluated + 1} {'hierarchical ' if hierarchy else ''}sub-models")
    else:
        current, improved = fit, True
        while improved and len(current._terms) > 1:
            improved = False
            prot = _protected(list(current._terms)) if hierarchy else set()
            for t in [t for t in current._terms[1:] if t not in prot]:
                keep = [term_name(u) for u in current._terms[1:] if u != t]
                cand = current.refit(keep) if keep else _mean_fit(current)
                v = _criterion(cand, criterion)
                if v is not None and v < best_val - 1e-12:
                    best_val, best_fit, improved = v, cand, True
            current = best_fit
        notes.append(f"more than {max_exhaustive} terms: greedy backward search")
    final = set(best_fit.terms)
    removed = [{"term": t, "criterion": float(best_val)} for t in fit.terms[1:] if t not in final]
    steps = pd.DataFrame([{"step": 1, "removed": ", ".join(r["term"] for r in removed), "p": None,
                           "n_terms": len(best_fit.terms) - 1}], columns=["step", "removed", "p", "n_terms"])
    return ReductionResult(method=criterion, start_terms=list(fit.terms), final_terms=list(best_fit.terms),
                           removed=removed, kept_for_hierarchy=[], steps=steps, fit=best_fit, notes=tuple(notes))
