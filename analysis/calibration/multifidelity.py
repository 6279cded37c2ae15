"""Calibration across two fidelities: ``seedcal calibrate --design multifidelity --budget-cpu-h N``.

`calibrate_multifidelity(directory, high, low, budget_cpu_s=...)` is surrogate-first: no
single-factor screening at the high fidelity; the sequential design across fidelities
(`doe.multifidelity_campaign`) covers the screening box (the lowest to the highest screening
level of each free parameter, data/single_factor_levels.toml) with the factors fixed at the
inversion held in every run (default the study's G = 0.01), then the co-kriging
(`analysis.stats.cokriging`) is fitted to all runs and inverted to the target at the high
fidelity (`analysis.stats.inversion.invert`: solution set, identifiability, uncertainty band), and its
leave-one-out over the high runs reported against the single-fidelity GP and the quadratic.

Folder: ``DIR/2_design`` is the campaign (resumable: rerun the same command), ``DIR/calibration.json``
the result. No validation runs: each would be a high run (the design's own high runs and their
cross-validation stand in); validate the chosen point with ``seedcal run`` if the budget allows.

Default low fidelity for a high-fidelity evaluator: the DEM's ``smoke`` preset for ``dem``, the
synthetic law's ``fidelity=low`` for ``synthetic``, `analysis.evaluators.synthetic.BiasedLowFidelity`
(an invented bias) for any other (the study's surface); ``--low-fidelity SPEC`` names another.
CPU seconds per run: the evaluators' ``cpu_cost_s`` (``synthetic,cost_s=S``) or
``--fidelity-cost low=S --fidelity-cost high=S``.
"""
from __future__ import annotations

import math
import os
import time
from pathlib import Path
from typing import Callable, Mapping

import numpy as np
import pandas as pd
from scipy.stats import qmc

from analysis.calibration.adaptive import RenamedEvaluator, evaluator_columns
from analysis.calibration.defaults import calibrated_response
from analysis.calibration.files import CalibrationIncomplete
from analysis.evaluators.registry import make_evaluator
from analysis.stats.inversion import invert
from analysis.stats.cokriging import compare_surrogates, fit_multifidelity, multifidelity_surrogate
from analysis.parameters import FreeParameter
from analysis.study import study_fixed, study_parameters, study_target
from analysis.evaluators.synthetic import BiasedLowFidelity
from doe.campaign import campaign_folder, run_seed
from doe.factors import Factor
from doe.multifidelity_campaign import choose_next_run, run_multifidelity_campaign
from doe.plan import coded_column
from seedcal.atomic import write_text
from seedcal.errors import InputError
from seedcal.jsonio import dumps, to_jsonable
from seedcal.provenance import stamp
from seedcal.results import SummaryMixin

__all__ = ["calibrate_multifidelity", "MultiFidelityCalibration",
           "default_low", "next_run", "fidelity_section_html", "write_report"]

RESULT_NAME = "calibration.json"
DESIGN_DIR = "2_design"


class MultiFidelityCalibration(SummaryMixin):
    """The result of `calibrate_multifidelity`.

    Attributes
    ----------
    directory : str
    evaluators : dict
        ``{"low": {spec, description}, "high": {...}}``.
    target : dict
        value, target_sd [response units].
    factors : list of Factor
        The free factors' design ranges [natural units].
    fixed : dict
        Held in every run and at the inversion [natural units].
    design : doe.multifidelity_campaign.MultiFidelityDesign
    fit : analysis.stats.cokriging.MultiFidelityFit
    inversion : analysis.stats.inversion.InversionResult
    comparison : analysis.stats.cokriging.SurrogateComparison
    chosen : dict
        The best-ranked solution (or the closest achievable point) [natural units].
    notes : tuple of str
    provenance : dict
    """

    def __init__(self, **kw):
        self.__dict__.update(kw)

    def to_dict(self) -> dict:
        return to_jsonable({
            "design": "multifidelity", "directory": self.directory, "evaluators": self.evaluators,
            "target": self.target, "factors": [f.to_dict() for f in self.factors], "fixed": self.fixed,
            "chosen": self.chosen, "reachable": bool(self.inversion.reachable),
            "multifidelity": self.design.to_dict() | {"runs": None},
            "runs": self.design.runs.astype(object).where(self.design.runs.notna(), None).to_dict(orient="records"),
            "fit": self.fit.to_dict(), "inversion": self.inversion.to_dict(),
            "comparison": self.comparison.to_dict(), "wall_s": self.wall_s, "report": self.report,
            "notes": list(self.notes),
            "provenance": self.provenance})

    def write(self, path: str | os.PathLike | None = None) -> Path:
        """``calibration.json`` (strict JSON, atomic) in the folder."""
        return write_text(Path(path) if path else Path(self.directory) / RESULT_NAME,
                          dumps(self.to_dict(), indent=2) + "\n")

    def summary(self) -> str:
        d = self.design
        lines = [f"Multi-fidelity calibration in {self.directory}",
                 f"high fidelity: {self.evaluators['high']['spec']}; low fidelity: {self.evaluators['low']['spec']}",
                 f"design: {d.n_low} low + {d.n_high} high runs, {d.spent_s / 3600:.4g} CPU h declared "
                 f"(budget {d.settings['budget_s'] / 3600:.4g} h); stopped: {d.stopped}",
                 f"co-kriging: rho {self.fit.rho:.3g} +- {self.fit.rho_sd:.2g}; high noise sd {self.fit.noise_sd:.3g}",
                 "", self.inversion.summary(), "", self.comparison.summary(),
                 "", "chosen: " + ", ".join(f"{k} = {v:.5g}" for k, v in self.chosen.items())]
        lines += [f"note: {n}" for n in self.notes]
        return "\n".join(lines)


def default_low(high, cost_s: float | None = None):
    """The low fidelity that goes with `high` (module docstring)."""
    kind = getattr(high, "kind", None)
    if kind == "dem":
        spec = str(high.spec)
        low_spec = ",".join(p for p in spec.split(",") if not p.startswith("preset=")) + ",preset=smoke"
        if "preset=smoke" in spec.split(","):
            raise InputError(f"--design multifidelity: the high fidelity {spec} is already smoke, the cheapest preset; "
                             f"name a finer one (--preset reference)")
        return make_evaluator(low_spec)
    if kind == "synthetic" and hasattr(high, "with_fidelity"):
        return high.with_fidelity("low", cost_s=cost_s)
    return BiasedLowFidelity(high, cost_s=cost_s)


def calibrate_multifidelity(directory: str | os.PathLike, high: Callable, low: Callable | None = None, *,
                            budget_cpu_s: float, costs: Mapping[str, float] | None = None,
                            parameters=None, target: float | None = None, target_sd: float | None = None,
                            fixed: Mapping[str, float] | None = None, response: str | None = None,
                            tolerance: float = 0.0, max_high: int | None = 5, noise_variance: float | None = None,
                            workers: int = 1, dask=None, seed: int = 0, alpha: float = 0.05,
                            report: bool = True, progress: Callable | None = None) -> MultiFidelityCalibration:
    """Run (or resume) the multi-fidelity calibration in `directory` (module docstring).

    Parameters
    ----------
    directory : path
        Calibration folder (created if missing; its parent must exist).
    high, low : evaluator
        The two fidelities (`doe.campaign` evaluators); `low` default `default_low(high)`.
    budget_cpu_s : float
        Declared CPU seconds the design may spend [s].
    costs : {"low": s, "high": s}, optional
        CPU seconds per run; default the evaluators' ``cpu_cost_s``.
    parameters : sequence of analysis.parameters.FreeParameter, optional
        Default the study's E, F, G.
    target, target_sd, fixed, response, alpha, seed, workers :
        As in `analysis.calibration.workflow.calibrate` (target default the study's 38.6 deg; fixed default
        the study's G = 0.01).
    tolerance, max_high :
        As in `doe.multifidelity_campaign.run_multifidelity_campaign` (max_high default 5).
    noise_variance : float, optional
        Known variance of a run's scatter, for both fidelities [response units^2].
    report : bool
        Write ``report.html`` (`write_report`: the summary and the fidelities side by side).
    """
    t0 = time.perf_counter()

    parameters = tuple(parameters) if parameters is not None else study_parameters()
    if not parameters or not all(isinstance(p, FreeParameter) for p in parameters):
        raise InputError("parameters: give FreeParameter objects (at least one)")
    names = [p.name for p in parameters]
    st = study_target()
    target = float(st["value"] if target is None else target)
    if not math.isfinite(target):
        raise InputError("--target: must be finite")
    if fixed is None:
        fixed = {k: v for k, v in study_fixed().items() if k in names}
    unknown = [k for k in fixed if k not in names]
    if unknown:
        raise InputError(f"--fix {unknown[0]}: --design multifidelity fixes free parameters only ({', '.join(names)})")
    if low is None:
        low = default_low(high)
    high_ev, high_col = evaluator_columns(names, high)
    low_ev, low_col = evaluator_columns(names, low)
    factors = [Factor(p.name, min(p.levels), max(p.levels), units=p.units) for p in parameters]
    evaluators = {"low": RenamedEvaluator(low_ev, low_col, {}), "high": RenamedEvaluator(high_ev, high_col, {})}
    cost = {k: (costs or {}).get(k, getattr(e, "cpu_cost_s", None)) for k, e in (("low", low_ev), ("high", high_ev))}
    response = calibrated_response(high_ev, response, st["response"])
    known = {} if noise_variance is None else {"noise_variance": noise_variance, "low_noise_variance": noise_variance}
    directory = campaign_folder(directory)
    design = run_multifidelity_campaign(
        directory / DESIGN_DIR, factors, evaluators, target, multifidelity_surrogate(seed=0, **known), costs=cost,
        budget_s=budget_cpu_s, response=response, fixed=fixed, tolerance=tolerance, max_high=max_high,
        seed=run_seed(seed, 1002), workers=workers, dask=dask, progress=progress)
    if design.stopped == "failed":
        raise CalibrationIncomplete(f"stage design: runs failed ({design.notes[0]}); see `seedcal status "
                                    f"{directory / DESIGN_DIR}`; rerun to retry them")
    free = [f for f in factors if f.name not in fixed]
    runs = design.runs
    fit = fit_multifidelity(runs[[f.name for f in free] + ["fidelity", response]], response, free,
                            where=str(directory / DESIGN_DIR), **known)
    inv = invert(fit, target, target_sd=target_sd, alpha=alpha)
    comparison = compare_surrogates(fit)
    chosen = {**{n: float(v) for n, v in zip(inv.free, inv.x)}, **{k: float(v) for k, v in fixed.items()}}
    notes = [f"surrogate-first: no screening; the design covers the screening levels' range of each free "
             f"parameter with {', '.join(f'{k} = {v:g}' for k, v in fixed.items()) or 'nothing'} held",
             "no validation runs (each would be a high-fidelity run): the high runs' leave-one-out stands in"]
    if not inv.reachable:
        notes.append("target not reachable at the high fidelity inside the box: `chosen` is the closest point")
    res = MultiFidelityCalibration(
        directory=str(directory),
        evaluators={k: {"spec": str(getattr(e, "spec", None) or type(e).__name__),
                        "description": getattr(e, "description", None), "cpu_cost_s": cost[k]}
                    for k, e in (("low", low_ev), ("high", high_ev))},
        target={"response": response, "value": target, "target_sd": target_sd}, factors=factors, fixed=dict(fixed),
        design=design, fit=fit, inversion=inv, comparison=comparison, chosen=chosen, notes=tuple(notes), report=None,
        wall_s=time.perf_counter() - t0,
        provenance=stamp({"design": design.settings, "target": target, "target_sd": target_sd,
                          "evaluators": {"low": getattr(low_ev, "config", None),
                                         "high": getattr(high_ev, "config", None)}},
                         seed))
    if report:
        res.report = str(write_report(res))
    res.write()
    return res


# ----------------------------------------------------------------------------------------------
# report: the fidelities side by side (for analysis.report.writer to include)
# ----------------------------------------------------------------------------------------------
def next_run(result: MultiFidelityCalibration) -> dict | None:
    """Where the design's criterion would put the next run after the last fit: ``{fidelity,
    <free factors> [natural units], information_nats, information_per_cpu_s}``, or None when no
    affordable run remains (budget spent)."""
    d = result.design
    st = d.settings
    free = [f for f in result.factors if f.name not in result.fixed]
    cand = 2.0 * qmc.Sobol(len(free), scramble=True, seed=st["seed"]).random_base2(
        int(math.ceil(math.log2(st["n_candidates"])))) - 1.0
    m, s = d.model.mean_and_sd(cand)
    low_pts = d.runs.loc[d.runs["fidelity"] == "low", [coded_column(f.name) for f in free]].to_numpy(float)
    choice, _ = choose_next_run(d.model, cand, low_pts, m, s, st["target"], st["costs_s"],
                        st["budget_s"] - d.spent_s, d.n_high < (st["max_high"] or 10 ** 9), 0.0)
    if choice is None:   # nothing affordable: where it would go with the budget renewed
        choice, _ = choose_next_run(d.model, cand, low_pts, m, s, st["target"], st["costs_s"], math.inf, True, 0.0)
    if choice is None:
        return None
    zc, level, info, per_s, _ = choice
    return {"fidelity": level, **{f.name: float(f.centre + f.half_range * z) for f, z in zip(free, zc)},
            "information_nats": info, "information_per_cpu_s": per_s,
            "within_budget": bool(st["costs_s"][level] <= st["budget_s"] - d.spent_s)}


def fidelity_section_html(result: MultiFidelityCalibration, n: int = 61) -> str:
    """An HTML section showing the fidelities side by side: each fidelity's runs (table and map),
    the bias surface high - low, and where the next run would go. For `analysis.report.writer` to
    include in a calibration's report; self-contained (a base64 PNG, no scripts)."""
    import html

    from analysis.report.plots import subplots, figure_base64

    d, fit = result.design, result.fit
    free = [f for f in result.factors if f.name not in result.fixed]
    resp = result.target["response"]
    runs = d.runs
    counts = runs.groupby("fidelity").agg(runs=("run", "size"), cpu_s_declared=("cost_s", "sum"),
                                           mean_response=(resp, "mean")).reset_index()
    nxt = next_run(result)
    parts = ["<h2>Fidelities side by side</h2>",
             f"<p>{html.escape(result.evaluators['low']['spec'])} (low) and "
             f"{html.escape(result.evaluators['high']['spec'])} (high) in one co-kriging: high = rho low + beta + "
             f"delta, rho = {fit.rho:.3g} &plusmn; {fit.rho_sd:.2g}, beta = {fit.beta:.4g}.</p>",
             counts.to_html(index=False, float_format=lambda v: f"{v:.5g}")]
    if len(free) == 2:
        a, b = free
        ga, gb = np.linspace(a.low, a.high, n), np.linspace(b.low, b.high, n)
        A, B = np.meshgrid(ga, gb, indexing="xy")
        pts = pd.DataFrame({a.name: A.ravel(), b.name: B.ravel()})
        bias = fit.bias(pts)
        high = bias["high"].to_numpy().reshape(A.shape)
        fig, axes = subplots((13, 4.2), 1, 3)
        for ax, title, Zv in ((axes[0], f"runs; high-fidelity {resp}", high),
                              (axes[1], "bias high - low", bias["bias"].to_numpy().reshape(A.shape))):
            cs = ax.contourf(A, B, Zv, levels=14, cmap="viridis")
            fig.colorbar(cs, ax=ax)
            ax.contour(A, B, high, levels=[result.target["value"]], colors="#c0392b", linestyles="--")
            ax.set_title(title)
        for level, marker, colour in (("low", "o", "white"), ("high", "s", "#e67e22")):
            sel = runs[runs["fidelity"] == level]
            axes[0].scatter(sel[a.name], sel[b.name], marker=marker, facecolors="none" if level == "low" else colour,
                            edgecolors=colour if level == "low" else "black", s=40, label=f"{level} ({len(sel)})")
        axes[0].legend(loc="best", fontsize=8)
        ax = axes[2]
        m, s = fit.predict(pts)["predicted"].to_numpy(), fit.predict(pts)["se_fit"].to_numpy()
        closeness = np.exp(-0.5 * ((m - result.target["value"]) / np.maximum(s, 1e-12)) ** 2).reshape(A.shape)
        cs = ax.contourf(A, B, closeness, levels=np.linspace(0, 1, 11), cmap="Greys")
        fig.colorbar(cs, ax=ax)
        ax.set_title("where the contour may lie (weight of the criterion)")
        if nxt is not None:
            ax.scatter([nxt[a.name]], [nxt[b.name]], marker="*", s=200, color="#c0392b",
                       label=f"next run: {nxt['fidelity']}")
            ax.legend(loc="best", fontsize=8)
        for ax in axes:
            ax.set_xlabel(a.name)
            ax.set_ylabel(b.name)
        parts.append(f'<div class="fig"><img alt="fidelities side by side" '
                     f'src="data:image/png;base64,{figure_base64(fig)}"></div>')
    else:
        parts.append("<p>(maps need exactly two free factors)</p>")
    if nxt is not None:
        where = ", ".join(f"{f.name} = {nxt[f.name]:.5g}" for f in free)
        parts.append(f"<p>Next run by the design's criterion: {nxt['fidelity']} fidelity at {html.escape(where)} "
                     f"({nxt['information_nats']:.3g} nats, {nxt['information_per_cpu_s']:.3g} nats per CPU s"
                     f"{'' if nxt['within_budget'] else '; beyond the budget'}).</p>")
    parts.append(runs.to_html(index=False, float_format=lambda v: f"{v:.5g}", max_rows=200))
    return "\n".join(parts)


def write_report(result: MultiFidelityCalibration, path: str | os.PathLike | None = None) -> Path:
    """A self-contained ``report.html``: the calibration's summary and `fidelity_section_html`."""
    import html
    path = Path(path) if path else Path(result.directory) / "report.html"
    body = (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>seedcal multi-fidelity calibration</title>"
            f"<style>body{{font-family:sans-serif;max-width:1300px;margin:auto}} pre{{white-space:pre-wrap}} "
            f"table{{border-collapse:collapse;font-size:12px}} td,th{{border:1px solid #ccc;padding:2px 5px}}"
            f"</style></head><body><h1>Multi-fidelity calibration</h1><pre>{html.escape(result.summary())}</pre>"
            f"{fidelity_section_html(result)}<p>provenance: {html.escape(dumps(result.provenance))}</p>"
            f"</body></html>\n")
    return write_text(path, body)
