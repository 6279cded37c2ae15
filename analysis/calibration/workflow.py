"""The calibration workflow as one API: ``calibrate(directory, evaluator, ...)`` (issue 6).

The study's section 4.3, run unattended through any evaluator (`doe.campaign`):

1. **Screening** (folder ``1_screening``): a single-factor sweep of every free parameter over
   its levels, the others at the baseline (`doe.single_factor`, the baseline run inside every
   sweep, so its replicates show the run-to-run scatter).
2. **Narrowing**: per factor, a window of `window` consecutive sweep levels (default 3, the
   study kept 3 of its 5 levels) chosen by a stated rule (`narrow_range`): the window that
   contains the level interval where the sweep crosses the target, centred on the crossing as
   nearly as the levels allow; when the sweep does not reach the target, the window that holds
   the level closest to it, centred on that level as nearly as the levels allow (the target is
   then not bracketed by that factor alone: said in a note). A factor to be fixed at the inversion keeps a window containing its fixed value.
3. **Design** (``2_design``): Box-Behnken (Design-Expert's 5 centre points for 3 factors) or
   a face-centred central composite design over the narrowed ranges; or (``design="adaptive"``)
   a sequential design toward the target, fitted by a Gaussian process and inverted, in place
   of steps 3-5 (`analysis.calibration.adaptive`).
4. **Fit**: the full quadratic (the model Table 10 analyses), Design-Expert's ANOVA and fit
   statistics, the fit summary, backward elimination (alpha out 0.1, hierarchical); then
   diagnostics, Box-Cox and canonical analysis of the model inverted (`analysis.stats.rsm` and
   friends).
5. **Inversion** of the model to the target: the reduced quadratic by default (as the study
   inverted Equation 2, Table 10's model with its insignificant terms struck out, and as
   Design-Expert optimises the reduced model), or the full one (``model="full"``); default
   target the study's 38.6 deg at
   10 r/min, 304, 30 %, from ``seedcal.data`` target_angle; fixed factors as the study's
   Equation 3: seed-seed rolling friction G = 0.01) with the whole solution set and the
   identifiability verdict (`analysis.stats.inversion.invert`). The best-ranked solution is the
   point validated; every point of the solution curve fits the target equally well.
6. **Validation** (``3_validation``): `validation_repeats` runs (>= 3, default the study's 5)
   at the chosen parameters, each with its own seed (packing), compared with the target: mean,
   standard deviation, relative error (the study: 39.1 deg against 38.6, "less than 1.5 %").
7. **Report**: ``report.html`` (`analysis.report.writer`), and ``calibration.json``.

Every stage is a campaign with its own SQLite store, so an interrupted calibration (even
``kill -9``) resumes where it stopped: run the same call again. The stage-1/2 settings are
recorded in ``calibration.config.json``; a rerun with other settings on the same folder is
refused with the first setting that differs.

Evaluators: anything `doe.campaign` accepts. The default, for `calibrate()` and a bare
``seedcal calibrate`` alike (`DEFAULT_EVALUATOR`, `DEFAULT_EVALUATOR_REASON`), is seedcal's DEM
drum on its default preset (smoke), with one worker process per CPU (`default_workers`), and a
target out of the surface's reach validates the closest point and says so
(`DEFAULT_IF_UNREACHABLE`). ``study_evaluator()`` is the study's own surface: the full quadratic
fitted to Table 9 (run 5 as reconciled by the audit, `data/table10_fit_statistics.toml`), plus
Gaussian noise of the standard deviation of Table 9's five centre replicates (the study's own
pure error), so that replicated points scatter as the study's did. It is a response surface, not
a DEM: the calibration then recovers the study's surface; it tests the workflow in seconds, not
a drum model.

Parameter names: a free parameter has a symbol (``E``), which is its column in every plan,
and a key (``pairs.seed-304.rolling_friction``, the `dem_core.presets` name); the evaluator
gets whichever of the two its ``parameters`` attribute names.
"""
from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np
import pandas as pd

from analysis.calibration.adaptive import adaptive_options, adaptive_stages
from analysis.calibration.defaults import (DEFAULT_EVALUATOR, DEFAULT_EVALUATOR_REASON, DEFAULT_IF_UNREACHABLE,
                                           DEFAULT_MODEL, IF_UNREACHABLE, MODELS, calibrated_response,
                                           default_workers)
from analysis.calibration.files import CONFIG_NAME, REPORT_NAME, RESULT_NAME, STAGE_DIRS, CalibrationIncomplete
from analysis.stats.canonical import canonical_analysis
from analysis.stats.diagnostics import box_cox, diagnostics
from analysis.evaluators.registry import make_evaluator
from analysis.stats.fit_summary import fit_summary
from analysis.stats.inversion import invert
from analysis.parameters import FreeParameter, evaluator_domain, resolve_names, split_fixed
from analysis.stats.reduction import backward_elimination
from analysis.report.writer import answer_lines, write_calibration_report
from analysis.stats.rsm import fit_response_surface
from analysis.study import study_fixed, study_parameters, study_target
from doe.box_behnken import box_behnken
from doe.campaign import campaign_folder, campaign_results, campaign_status, run_campaign, run_seed
from doe.campaign_store import CampaignStore
from doe.central_composite import central_composite
from doe.factors import Factor
from doe.single_factor import single_factor
from seedcal import data as sdata
from seedcal.atomic import write_text
from seedcal.checks import positive
from seedcal.errors import InputError
from seedcal.jsonio import dumps, to_jsonable
from seedcal.provenance import config_hash, stamp
from seedcal.results import ResultFile, records

__all__ = ["narrow_range", "calibrate", "reload", "CalibrationResult"]

DESIGNS = ("box_behnken", "central_composite", "adaptive")
MIN_VALIDATION = 3
_STAGE_SEED_KEY = {"screening": 1001, "design": 1002, "validation": 1003}


# ------------------------------------------------------------------------------------------
# narrowing
# ------------------------------------------------------------------------------------------
def narrow_range(levels: Sequence[float], responses: Sequence[float], target: float, window: int = 3,
                 must_contain: float | None = None) -> dict:
    """Choose the window of `window` consecutive levels for the design (module docstring, step 2).

    Parameters
    ----------
    levels : ascending levels of one sweep [factor units]
    responses : mean response at each level [response units]
    target : target response [response units]
    window : number of consecutive levels kept (>= 2; all of them when there are fewer)
    must_contain : a value the window must contain (a factor fixed at the inversion)

    Returns a dict: ``low``, ``high`` (the range), ``bracketed`` (the sweep crosses the target),
    ``crossing`` (interpolated level of the crossing nearest the window's centre, or None),
    ``rule`` (one line saying which rule chose the window).
    """
    x = np.asarray(levels, dtype=float)
    y = np.asarray(responses, dtype=float)
    if x.ndim != 1 or x.shape != y.shape or len(x) < 2 or not np.all(np.diff(x) > 0):
        raise InputError("narrow_range: need at least two ascending levels with one response each")
    if not np.all(np.isfinite(y)):
        raise InputError("narrow_range: responses must be finite")
    if int(window) < 2:
        raise InputError(f"narrow_range: window must be >= 2 levels, got {window!r}")
    w = min(int(window), len(x))
    starts = list(range(len(x) - w + 1))
    if must_contain is not None:
        starts = [s for s in starts if x[s] - 1e-12 <= must_contain <= x[s + w - 1] + 1e-12]
        if not starts:
            raise InputError(f"narrow_range: no window of {w} levels contains {must_contain:g}")
    d = y - target
    crossings = []
    for i in range(len(x) - 1):
        if d[i] == 0:
            crossings.append((i, x[i]))
        elif d[i] * d[i + 1] < 0:
            crossings.append((i, x[i] + (x[i + 1] - x[i]) * d[i] / (d[i] - d[i + 1])))
    if d[-1] == 0:
        crossings.append((len(x) - 2, x[-1]))
    best = None
    for s in starts:
        lo, hi = x[s], x[s + w - 1]
        centre = 0.5 * (lo + hi)
        inside = [c for _, c in crossings if lo - 1e-12 <= c <= hi + 1e-12]
        if inside:
            c = min(inside, key=lambda v: abs(v - centre))
            key = (0, abs(c - centre) / (hi - lo), s)
            cand = (key, s, c)
        else:  # nearest level to the target; among windows that hold it, the one centred on it
            k = s + int(np.argmin(np.abs(d[s:s + w])))
            key = (1, float(np.abs(d[k])), abs(x[k] - centre) / (hi - lo), s)
            cand = (key, s, None)
        if best is None or cand[0] < best[0]:
            best = cand
    _, s, c = best
    lo, hi = float(x[s]), float(x[s + w - 1])
    if c is not None:
        rule = (f"the sweep crosses the target at {c:.4g}: the {w} consecutive levels {lo:g}..{hi:g} bracket it "
                f"as centrally as the levels allow")
    else:
        k = s + int(np.argmin(np.abs(d[s:s + w])))
        rule = (f"the sweep does not reach the target ({y.min():.4g}..{y.max():.4g}); the {w} consecutive levels "
                f"{lo:g}..{hi:g} hold the level nearest it ({y[k]:.4g} at {x[k]:g}), as centrally as the levels "
                f"allow: not bracketed by this factor alone")
    if must_contain is not None:
        rule += f"; the window keeps the fixed value {must_contain:g}"
    return {"low": lo, "high": hi, "bracketed": c is not None, "crossing": None if c is None else float(c),
            "rule": rule}


# ------------------------------------------------------------------------------------------
# the result
# ------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class CalibrationResult(ResultFile):
    """Everything a calibration found, stage by stage (`calibrate`, ``seedcal calibrate``).

    Attributes
    ----------
    directory : str
    evaluator : dict
        spec, description, config_hash.
    fidelity : dict
        kind (surface, dem, ...), preset, offset_vs_reference_deg (None: not measured),
        statement (what the calibrated parameters belong to).
    target : dict
        response, value [deg], target_sd [deg] or None, conditions, source.
    parameters : tuple of FreeParameter
    fixed : dict
        Free parameters fixed at the inversion [-].
    constants : dict
        Other evaluator parameters held constant in every run [-].
    screening : DataFrame
        The sweep runs: run, sweep, factor columns, response.
    narrowing : DataFrame
        Per factor: levels, mean responses, low, high, bracketed, crossing, rule.
    ranges : dict
        {factor: (low, high)} of the design [-].
    design : DataFrame
        The design's runs with their responses.
    design_name : str
    fit :
        The model inverted and validated against: the reduced quadratic (``model="reduced"``,
        the default, where backward elimination struck out terms), else the full one; or the
        Gaussian process (``design="adaptive"``).
    full_fit :
        The full quadratic over the design (the model Table 10 analyses); None for a GP.
    model : str
        "reduced" or "full": which quadratic `fit` is ("gp" for a Gaussian process).
    fit_summary, reduction, diagnostics, box_cox, canonical :
        `analysis` results over the design (the reduction of `full_fit`; diagnostics, Box-Cox
        and the canonical analysis of `fit`).
    inversion : InversionResult
        `fit` inverted to the target.
    chosen : dict
        The parameters validated (free and fixed) [-].
    validation : DataFrame
        The validation runs: run, seed, response.
    validation_summary : dict
        n, mean, sd, sem, min, max [deg], relative_error_percent (signed, mean against the
        target), abs_relative_error_percent, predicted, pi_low, pi_high at the chosen point,
        study_claim_percent, study_simulated_deg, study_relative_error_percent.
    stages : dict
        Per stage: folder, runs, evaluated, resumed, wall_s [s].
    wall_s : float [s]
    notes : tuple of str
    provenance : dict
    report : str or None
        Path of the HTML report.
    """

    directory: str
    evaluator: dict
    fidelity: dict
    target: dict
    parameters: tuple
    fixed: dict
    constants: dict
    screening: pd.DataFrame
    narrowing: pd.DataFrame
    ranges: dict
    design: pd.DataFrame
    design_name: str
    fit: Any
    full_fit: Any
    model: str
    fit_summary: Any
    reduction: Any
    diagnostics: Any
    box_cox: Any
    canonical: Any
    inversion: Any
    chosen: dict
    validation: pd.DataFrame
    validation_summary: dict
    stages: dict
    wall_s: float
    notes: tuple = ()
    provenance: dict = field(default_factory=dict)
    report: str | None = None

    FILE_NAME = RESULT_NAME

    @property
    def response(self) -> str:
        return self.target["response"]

    def to_frame(self, table: str = "validation") -> pd.DataFrame:
        """``screening``, ``narrowing``, ``design``, ``anova``, ``coefficients`` (of the model
        inverted), ``full_anova``, ``full_coefficients`` (of the full quadratic), ``solutions``,
        ``curve``, ``validation``."""
        if table in ("screening", "narrowing", "design", "validation"):
            return getattr(self, table).copy()
        if table in ("anova", "coefficients"):
            return self.fit.to_frame(table)
        if table in ("full_anova", "full_coefficients"):
            return (self.fit if self.full_fit is None else self.full_fit).to_frame(table.removeprefix("full_"))
        if table == "solutions":
            return self.inversion.to_frame()
        if table == "curve":
            return self.inversion.curve_frame()
        raise InputError(f"to_frame: unknown table {table!r} (screening, narrowing, design, anova, coefficients, "
                         f"full_anova, full_coefficients, solutions, curve, validation)")

    def to_dict(self) -> dict:
        return to_jsonable({
            "directory": self.directory,
            "evaluator": self.evaluator,
            "fidelity": self.fidelity,
            "target": self.target,
            "parameters": [p.to_dict() for p in self.parameters],
            "fixed": self.fixed,
            "constants": self.constants,
            "screening": records(self.screening),
            "narrowing": records(self.narrowing.drop(columns=["levels", "responses"]))
            if len(self.narrowing) else [],
            "ranges": {k: list(v) for k, v in self.ranges.items()},
            "design_name": self.design_name,
            "design": records(self.design),
            "fit": self.fit.to_dict(),
            "model": self.model,
            "full_fit": self.full_fit.to_dict() if self.full_fit is not None and self.full_fit is not self.fit else None,
            "reduction": {k: v for k, v in self.reduction.to_dict().items() if k != "fit"}
            if self.reduction is not None else None,
            "canonical": self.canonical.to_dict() if self.canonical is not None else None,
            "box_cox": self.box_cox.to_dict() if self.box_cox is not None else None,
            "inversion": self.inversion.to_dict(),
            "chosen": self.chosen,
            "validation": records(self.validation),
            "validation_summary": self.validation_summary,
            "stages": self.stages,
            "wall_s": self.wall_s,
            "report": self.report,
            "notes": list(self.notes),
            "provenance": self.provenance,
        })

    def summary(self) -> str:
        t, v = self.target, self.validation_summary
        lines = [f"Calibration in {self.directory}", *answer_lines(self), "Details:",
                 f"  evaluator: {self.evaluator['spec']} ({self.evaluator.get('description') or 'no description'})",
                 f"  fidelity: {self.fidelity.get('statement', '')}",
                 *([f"  {self.fidelity['slip_criterion']['note']}"] if self.fidelity.get("slip_criterion") else []),
                 f"  target: {t['response']} = {t['value']:g}"
                 + (f" +/- {t['target_sd']:g}" if t.get("target_sd") else " (SD not given)")
                 + (f" at {t['conditions']}" if t.get("conditions") else ""),
                 f"  fixed at the inversion: {', '.join(f'{k} = {x:g}' for k, x in self.fixed.items()) or 'none'}"
                 + (f"; held in every run: {', '.join(f'{k} = {x:g}' for k, x in self.constants.items())}"
                    if self.constants else "")]
        for st, d in self.stages.items():
            lines.append(f"  stage {st}: {d['runs']} runs in {d['folder']} ({d['evaluated']} evaluated now, "
                         f"{d['wall_s']:.3g} s{', resumed' if d['resumed'] else ''})")
        lines.append("Screening -> design ranges:")
        for r in self.narrowing.itertuples():
            lines.append(f"  {r.factor}: {r.low:g}..{r.high:g} ({r.rule})")
        fs = self.fit.fit_statistics
        if not hasattr(self.fit, "coded_equation"):   # a Gaussian process (design adaptive): no equation
            g = lambda k: "n/a" if fs.get(k) is None else f"{fs[k]:.4g}"  # noqa: E731
            lines.append(f"Fit ({self.design_name}, {self.fit.n_runs} runs, Gaussian process): R2 at the runs "
                         f"{g('r2')}, pred. R2 (LOO) {g('pred_r2')}, LOO RMSE {g('loo_rmse')}, noise SD {g('noise_sd')}")
        else:
            full = self.full_fit if self.full_fit is not None else self.fit
            for what, f_ in (("full quadratic", full), ("reduced quadratic", self.fit if self.model == "reduced" else None)):
                if f_ is None:
                    continue
                st_ = f_.fit_statistics
                g = lambda k: "n/a" if st_.get(k) is None else f"{st_[k]:.4g}"  # noqa: E731
                inverted = " (inverted)" if f_ is self.fit else ""
                lines.append(f"Fit ({self.design_name}, {f_.n_runs} runs, {what}{inverted}): R2 {g('r2')}, adj. R2 "
                             f"{g('adj_r2')}, pred. R2 {g('pred_r2')}, adeq. precision {g('adeq_precision')}")
                lines.append("  coded: " + f_.coded_equation)
        if self.reduction is not None:
            lines.append("  reduced (backward, alpha out 0.1, hierarchical): "
                         + (" + ".join(self.reduction.final_terms[1:]) or "the mean only (no term has p < 0.1)")
                         + ("" if self.model == "reduced" else "; the full quadratic is inverted"))
        inv = self.inversion
        lines.append(f"Inversion: {inv.message}")
        lines.append(f"  identifiability: {inv.identifiability}")
        if inv.ranges:
            lines.append("  solution set spans: " + "; ".join(f"{k} {a:.4g}..{b:.4g}" for k, (a, b) in inv.ranges.items()))
        if self.chosen:
            lines.append(("  chosen (best ranked): " if inv.reachable else "  closest achievable (validated): ")
                         + ", ".join(f"{k} = {x:.4g}" for k, x in self.chosen.items()))
        if not v.get("n"):
            lines.append(f"Validation: not run ({v.get('reason', '')})")
        else:
            lines.append(f"Validation: {v['n']} runs, mean {v['mean']:.4g} deg (SD "
                         + ("n/a" if v.get("sd") is None else f"{v['sd']:.3g}")
                         + f"), target {t['value']:g}: relative error {v['relative_error_percent']:+.3g} % "
                         f"(the study: {v.get('study_relative_error_percent') or float('nan'):.3g} %, claimed < "
                         f"{v.get('study_claim_percent')} %)")
        if self.report:
            lines.append(f"Report: {self.report}")
        lines += [f"note: {n}" for n in self.notes]
        lines.append(f"({self.wall_s:.3g} s)")
        return "\n".join(lines)


# ------------------------------------------------------------------------------------------
# the workflow
# ------------------------------------------------------------------------------------------
def _plan_columns(frame: pd.DataFrame, parameters, column, constants) -> pd.DataFrame:
    """Add the evaluator's names (keys) and the constants to a plan frame with symbol columns."""
    out = frame.copy()
    for p in parameters:
        if column[p.name] != p.name:
            out[column[p.name]] = out[p.name]
    for k, v in constants.items():
        out[k] = v
    return out


def _run_stage(name, directory, plan, evaluator, seed, workers, progress, plan_factors=None, resume_only=False):
    stage_dir = Path(directory) / STAGE_DIRS[name]
    if resume_only:
        if not CampaignStore.exists(stage_dir) or not campaign_status(stage_dir).complete:
            raise InputError(f"{directory}: stage {name} is not finished; run seedcal calibrate --dir {directory} "
                             f"to finish it")
    # failed runs of an earlier call are retried: the calibration cannot go on without them
    res = run_campaign(plan, stage_dir, evaluator, workers=workers, seed=run_seed(seed, _STAGE_SEED_KEY[name]),
                       retry_failed=True, progress=progress(name) if callable(progress) else None,
                       plan_factors=plan_factors, plan_source=f"calibrate:{name}")
    if res.status.failed or not res.status.complete:
        bad = [r for r in res.status.runs if r["status"] == "failed"]
        first = f" (run {bad[0]['run']}: {bad[0]['error']})" if bad else ""
        raise CalibrationIncomplete(f"stage {name}: {res.status.failed} of {res.status.n_runs} runs failed{first}; "
                                    f"see `seedcal status {stage_dir}`; rerun calibrate to retry them")
    return res, stage_dir


def _stage_record(res, stage_dir) -> dict:
    return {"folder": str(stage_dir), "runs": res.status.n_runs, "evaluated": res.evaluated,
            "resumed": res.resumed, "wall_s": res.wall_s}


def _check_config(directory: Path, config: dict) -> None:
    path = directory / CONFIG_NAME
    if path.is_file():
        try:
            old = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as exc:
            raise InputError(f"{path}: not a calibration settings file ({exc}); use another --dir") from None
        for k in sorted(set(old) | set(config)):
            if k == "provenance":
                continue
            if dumps(old.get(k)) != dumps(config.get(k)):
                raise InputError(f"{directory}: this calibration was started with other settings ({k}: "
                                 f"{dumps(old.get(k))[:80]} here {dumps(config.get(k))[:80]}); use another --dir")
    else:
        write_text(path, dumps({**config, "provenance": stamp(config)}, indent=2) + "\n")


def default_evaluator():
    """`DEFAULT_EVALUATOR` built (`analysis.evaluators.registry.make_evaluator`)."""
    return make_evaluator(DEFAULT_EVALUATOR)


def calibrate(directory: str | os.PathLike, evaluator: Callable | None = None, *,
              parameters: Sequence[FreeParameter] | None = None, target: float | None = None,
              target_sd: float | None = None, fixed: Mapping[str, float] | None = None,
              response: str | None = None, design: str = "box_behnken", model: str = DEFAULT_MODEL, window: int = 3,
              validation_repeats: int | None = None, workers: int | None = None, seed: int = 0,
              report: bool = True, progress: Callable | None = None, alpha: float = 0.05,
              resume_only: bool = False, if_unreachable: str = DEFAULT_IF_UNREACHABLE,
              adaptive: Mapping | None = None, allow_slipping: bool = False) -> CalibrationResult:
    """Run (or resume) the whole calibration in folder `directory` (module docstring).

    Parameters
    ----------
    directory : path
        Calibration folder (created if missing; its parent must exist).
    evaluator : callable, optional
        ``evaluator(params, seed) -> {response: value}`` (`doe.campaign`); default
        `default_evaluator()`, the DEM drum on preset smoke (`DEFAULT_EVALUATOR_REASON`);
        `study_evaluator()` is the study's surface (say so wherever results are shown).
    parameters : sequence of FreeParameter, optional
        Default `study_parameters()` (E, F, G of section 4.3.2).
    target : float, optional
        Physical response to match [deg]; default the study's 38.6 (data/target_angle.toml).
    target_sd : float, optional
        Standard uncertainty of the target [deg] (for a mean of n repeats with SD s: s/sqrt(n));
        not published by the study, so no default.
    fixed : {name or key: value}, optional
        Free parameters held at a value for the inversion (the study: G = 0.01, the default),
        and other evaluator parameters held in every run. ``{}`` fixes nothing.
    response : str, optional
        Response to calibrate; default the evaluator's ``default_response`` (the DEM drum's:
        ``angle_mean_deg``, the steady mean, as the study read its EDEM runs off the stable
        stage's profile), else its first.
    model : {"reduced", "full"}
        The quadratic inverted and validated against: the model reduced by backward elimination
        (alpha out 0.1, hierarchical; the default, as the study inverted Equation 2) or the full
        one. Where the reduction strikes out nothing, or everything, the full one is used.
    design : {"box_behnken", "central_composite", "adaptive"}
        The response-surface design over the narrowed ranges (CCD face-centred: its axial
        points stay inside the screened levels); ``adaptive``: a sequential design toward the
        target, fitted by a Gaussian process (`analysis.calibration.adaptive`).
    adaptive : dict, optional
        Settings of the adaptive design (`analysis.calibration.adaptive.ADAPTIVE_DEFAULTS`).
    window : int
        Consecutive screening levels kept per factor (>= 2; default 3).
    validation_repeats : int, optional
        Validation runs at the chosen point (>= 3; default the study's 5 repeats).
    workers : int, optional
        Local worker processes per stage; default `default_workers(evaluator)` (one per CPU
        for the DEM, 1 otherwise).
    seed : int
        Calibration seed; every stage and run derives its own seed from it.
    report : bool
        Write ``report.html`` (and ``calibration.json`` always).
    progress : callable, optional
        ``progress(stage_name) -> progress(finished, failed)`` callable (e.g. a `seedcal.progress.RunProgress`).
    alpha : float
        1 - confidence level of intervals.
    if_unreachable : {"closest", "error"}
        When the fitted surface cannot reach the target: ``closest`` (default) validates the
        closest achievable point and says so; ``error`` writes the report of the stages run (no
        validation) and raises `InputError`.
    resume_only : bool
        Evaluate nothing and write nothing: rebuild the result of a finished calibration from
        its stores (``seedcal report``); a stage not finished is an error.
    allow_slipping : bool
        Go on past a screening whose DEM beds mostly slipped on the wall (their angle is a
        wall-friction angle that the parameters cannot move); default: stop there with an
        `InputError` that says which fill or wall friction would flow (`dem_core.slip`).

    Raises
    ------
    InputError
        Bad settings, an evaluator without the free parameters, an unreachable target (the
        stages already run are kept: rerun with another target to reuse them).
    CalibrationIncomplete
        A stage has failed runs.
    """
    t0 = time.perf_counter()
    c = _set_up(directory, evaluator, parameters=parameters, target=target, target_sd=target_sd, fixed=fixed,
                response=response, design=design, model=model, window=window, validation_repeats=validation_repeats,
                workers=workers, seed=seed, report=report, progress=progress, alpha=alpha, resume_only=resume_only,
                if_unreachable=if_unreachable, adaptive=adaptive, allow_slipping=allow_slipping, t0=t0)
    screening = _screen(c)
    narrowing, ranges = _narrow(c, screening)
    a = _design_and_fit(c, ranges)
    inv = a["inversion"]
    chosen = {f: float(x) for f, x in zip(inv.free, inv.x)}  # the closest point when unreachable
    chosen.update(c.at_inversion)
    chosen = {p.name: chosen[p.name] for p in c.parameters}
    if not inv.reachable:
        lo, hi = next(iter(inv.response_range.values()))
        why = (f"target {c.target:g}: not reachable, the fitted surface spans {lo:.4g}..{hi:.4g} over the design "
               f"ranges with {', '.join(f'{k} = {v:g}' for k, v in c.at_inversion.items()) or 'nothing'} fixed")
        closest = ", ".join(f"{k} = {v:.4g}" for k, v in chosen.items())
        if c.if_unreachable == "error":
            c.notes.append(why + f"; closest achievable: {closest}; no validation run")
            not_run = pd.DataFrame(columns=["run", "seed"] + c.names + [c.response])
            res_ = _finish(c, screening, narrowing, ranges, a, {}, not_run, {"n": 0, "status": "not run", "reason": why})
            if c.resume_only:  # `seedcal report` of a calibration that stopped here
                return res_
            where = f"; report {res_.report}" if res_.report else ""
            raise InputError(f"{why}; the screening and design runs in {c.directory} are kept (rerun with another "
                             f"target, or --if-unreachable closest to validate the closest point){where}")
        c.notes.append(why + f": the validation runs are at the closest achievable point ({closest}) "
                           f"(if_unreachable='closest', the default; 'error' stops instead)")

    validation, vsum = _validate(c, chosen, a["fit"], inv)
    return _finish(c, screening, narrowing, ranges, a, chosen, validation, vsum)


@dataclass
class _Calibration:
    """What every stage of one `calibrate` call reads: its inputs checked and resolved
    (`_set_up`), and what the stages add (notes, stage records)."""
    directory: Path
    evaluator: Any
    parameters: tuple
    column: dict
    constants: dict
    at_inversion: dict
    swept: list
    response: str
    target: float
    target_sd: float | None
    target_info: dict
    design: str
    model: str
    adaptive: Mapping | None
    window: int
    validation_repeats: int
    seed: int
    workers: int
    progress: Callable | None
    alpha: float
    resume_only: bool
    report: bool
    if_unreachable: str
    allow_slipping: bool
    slip: Any
    spec: str
    config: dict
    t0: float
    notes: list = field(default_factory=list)
    stages: dict = field(default_factory=dict)

    @property
    def names(self) -> list:
        return [p.name for p in self.parameters]


def _set_up(directory, evaluator, *, parameters, target, target_sd, fixed, response, design, model, window,
            validation_repeats, workers, seed, report, progress, alpha, resume_only, if_unreachable, adaptive,
            allow_slipping, t0) -> "_Calibration":
    """`calibrate`'s inputs checked and resolved (defaults, names, the evaluator's domain, the
    folder and its recorded settings): what every stage reads."""
    notes: list[str] = []
    if evaluator is None:
        evaluator = default_evaluator()
        notes.append(f"no evaluator given: {DEFAULT_EVALUATOR_REASON}")
    if not callable(evaluator):
        raise InputError(f"evaluator must be callable, got {type(evaluator).__name__}")
    if workers is None:
        workers = default_workers(evaluator)
    parameters = tuple(parameters) if parameters is not None else study_parameters()
    if not parameters or not all(isinstance(p, FreeParameter) for p in parameters):
        raise InputError("parameters: give FreeParameter objects (at least one)")
    names = [p.name for p in parameters]
    if len(set(names)) != len(names):
        raise InputError(f"parameters: duplicate name in {names}")
    if design not in DESIGNS:
        raise InputError(f"design: {design!r} is not one of {', '.join(DESIGNS)}")
    if design == "box_behnken" and not 3 <= len(parameters) <= 7:
        raise InputError(f"design box_behnken needs 3 to 7 free parameters, got {len(parameters)}; "
                         f"use central_composite")
    if design == "central_composite" and len(parameters) < 2:
        raise InputError("design central_composite needs at least 2 free parameters")
    if model not in MODELS:
        raise InputError(f"model: {model!r} is not one of {', '.join(MODELS)}")
    if if_unreachable not in IF_UNREACHABLE:
        raise InputError(f"if_unreachable: {if_unreachable!r} is not 'error' or 'closest'")
    if isinstance(window, bool) or not isinstance(window, (int, np.integer)) or window < 2:
        raise InputError(f"window: must be an integer >= 2, got {window!r}")
    st = study_target()
    if target is None:
        target = st["value"]
        conditions, tsource = st["conditions"], st["source"]
    else:
        conditions, tsource = None, "given"
    try:
        target = float(target)
    except (TypeError, ValueError):
        raise InputError(f"--target: {target!r} is not a number") from None
    if not math.isfinite(target):
        raise InputError(f"--target: must be finite, got {target!r}")
    if target_sd is not None:
        target_sd = positive(target_sd, "--target-sd [deg]")
    if validation_repeats is None:
        validation_repeats = st["repeats"]
    if isinstance(validation_repeats, bool) or not isinstance(validation_repeats, (int, np.integer)) \
            or validation_repeats < MIN_VALIDATION:
        raise InputError(f"validation_repeats: at least {MIN_VALIDATION} packings are needed, got {validation_repeats!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"seed: must be a non-negative integer, got {seed!r}")
    if fixed is None:  # the study's Equation 3 (G = 0.01), where G is one of the free parameters
        fixed = {k: v for k, v in study_fixed().items() if k in names}
    fixed = dict(fixed)
    at_inversion, constants = split_fixed(fixed, parameters)
    if constants and hasattr(evaluator, "with_parameters"):  # the DEM takes any configuration key
        evaluator = evaluator.with_parameters(list(constants))
    column = resolve_names(parameters, evaluator, at_inversion, constants)
    slip = evaluator.slip_criterion(target) if hasattr(evaluator, "slip_criterion") else None
    if slip is not None:
        notes.append(slip.note)
    response = calibrated_response(evaluator, response, st["response"])
    meaning = (getattr(evaluator, "response_descriptions", None) or {}).get(response)
    if meaning:
        notes.append(f"response {response}: {meaning}")

    # the evaluator's own domain (a fitted surface is not extrapolated)
    domain = evaluator_domain(evaluator)
    swept = []
    for p in parameters:
        lo, hi = domain.get(column[p.name], (-math.inf, math.inf))
        keep = tuple(v for v in p.levels if lo - 1e-12 <= v <= hi + 1e-12)
        if len(keep) < len(p.levels):
            notes.append(f"{p.name}: screening levels outside the evaluator's domain {lo:g}..{hi:g} dropped "
                         f"({', '.join(f'{v:g}' for v in p.levels if v not in keep)}): a fitted surface is not "
                         f"extrapolated")
        if len(keep) < 2:
            raise InputError(f"{p.name}: fewer than two screening levels inside the evaluator's domain {lo:g}..{hi:g}")
        if not lo - 1e-12 <= p.baseline <= hi + 1e-12:
            raise InputError(f"{p.name}: baseline {p.baseline:g} outside the evaluator's domain {lo:g}..{hi:g}")
        if p.name in at_inversion and not keep[0] <= at_inversion[p.name] <= keep[-1]:
            raise InputError(f"--fix {p.name}={at_inversion[p.name]:g}: outside the screening levels inside the "
                             f"evaluator's domain ({keep[0]:g}..{keep[-1]:g})")
        swept.append((p, keep))

    directory = Path(directory)
    if resume_only and not (directory / CONFIG_NAME).is_file():
        raise InputError(f"{directory}: no {CONFIG_NAME}: not a calibration folder")
    directory = campaign_folder(directory)   # created if missing; its parent must exist
    spec = str(getattr(evaluator, "spec", None) or type(evaluator).__name__)
    ev_config = getattr(evaluator, "config", None) or {"evaluator": spec}
    config = {"evaluator_config_hash": config_hash(ev_config), "parameters": [p.to_dict() for p in parameters],
              "swept_levels": {p.name: list(k) for p, k in swept}, "constants": constants, "design": design,
              "window": int(window), "seed": int(seed), "response": response}
    if model != "full":   # absent for the full model, the only one before the choice: older folders resume
        config["model"] = model
    if design == "adaptive":   # its settings too (absent for the other designs: older folders resume)
        config["adaptive"] = adaptive_options(adaptive)
    _check_config(directory, config)

    return _Calibration(
        directory=directory, evaluator=evaluator, parameters=parameters, column=column, constants=constants,
        at_inversion=at_inversion, swept=swept, response=response, target=target, target_sd=target_sd,
        target_info={"conditions": conditions, "source": tsource, "definition": st["definition"]}, design=design,
        model=model, adaptive=adaptive, window=int(window), validation_repeats=int(validation_repeats), seed=seed,
        workers=workers, progress=progress, alpha=alpha, resume_only=resume_only, report=report,
        if_unreachable=if_unreachable, allow_slipping=allow_slipping, slip=slip, spec=spec, config=config,
        t0=t0, notes=notes)


def _screen(c: "_Calibration") -> pd.DataFrame:
    """Stage 1: the single-factor sweeps; stops (InputError) where most beds slipped, unless allowed."""
    names = c.names
    sf_factors = [Factor(p.name, keep[0], keep[-1], units=p.units, levels=keep) for p, keep in c.swept]
    sf_plan = single_factor(sf_factors, baseline={p.name: p.baseline for p in c.parameters},
                            shared_baseline="per_factor")
    sframe = _plan_columns(sf_plan.frame, c.parameters, c.column, c.constants)
    res, sdir = _run_stage("screening", c.directory, sframe, c.evaluator, c.seed, c.workers, c.progress,
                           sf_plan.factors, c.resume_only)
    c.stages["screening"] = _stage_record(res, sdir)
    sres = campaign_results(sdir).frame
    if c.response not in sres.columns:
        raise InputError(f"stage screening: the evaluator returned no response {c.response!r}")
    screening = sres[["run", "sweep", "point_type"] + names + [c.response] + _flags(sres)].copy()
    _note_slipping(screening, "screening", c.notes)
    if "slipping" in screening.columns and not c.allow_slipping:
        n_slip = int((screening["slipping"] > 0.5).sum())
        if 2 * n_slip > len(screening):
            advice = f"; {c.slip.advice}" if c.slip is not None else ""
            raise InputError(f"stage screening: {n_slip} of {len(screening)} beds SLIPPED on the wall as a block, so "
                             f"their angle is a wall-friction angle the calibrated parameters cannot move{advice}; "
                             f"the screening runs in {c.directory} are kept (--allow-slipping goes on regardless)")

    return screening


def _narrow(c: "_Calibration", screening: pd.DataFrame) -> tuple[pd.DataFrame, dict]:
    """Stage 2: each factor's range for the design, leaning toward the target (`narrow_range`)."""
    rows, ranges = [], {}
    for p, keep in c.swept:
        sw = screening[screening["sweep"] == p.name]
        means = sw.groupby(p.name)[c.response].mean()
        lv = [v for v in keep if any(np.isclose(v, means.index.to_numpy(dtype=float)))]
        ys = [float(means[means.index[np.isclose(means.index.to_numpy(dtype=float), v)][0]]) for v in lv]
        nr = narrow_range(lv, ys, c.target, window=c.window, must_contain=c.at_inversion.get(p.name))
        ranges[p.name] = (nr["low"], nr["high"])
        rows.append({"factor": p.name, "levels": lv, "responses": ys, **nr})
    narrowing = pd.DataFrame(rows)
    if not narrowing["bracketed"].any():
        c.notes.append("no single-factor sweep reaches the target from the baseline: the design ranges lean toward it "
                       "but the target may lie at the edge of the design, as it does in the study's Table 9")

    return narrowing, ranges


def _design_and_fit(c: "_Calibration", ranges: dict) -> dict:
    """Stages 3-5: the design over the narrowed ranges, its fit and analyses, the inversion; a
    dict of design_frame, fit, inversion and the quadratic's fit_summary, reduction, diagnostics,
    box_cox, canonical (None for an adaptive design: its GP has its own)."""
    dfactors = [Factor(p.name, ranges[p.name][0], ranges[p.name][1], units=p.units) for p in c.parameters]
    if c.design == "adaptive":   # steps 3-5: adaptive campaign, Gaussian process, its inversion
        design_frame, fit, inv, c.stages["design"] = adaptive_stages(
            c.directory, dfactors, c.evaluator, c.target, at_inversion=c.at_inversion, column=c.column,
            constants=c.constants, response=c.response, seed=run_seed(c.seed, _STAGE_SEED_KEY["design"]),
            workers=c.workers, progress=c.progress, options=c.adaptive, resume_only=c.resume_only, target_sd=c.target_sd, alpha=c.alpha, notes=c.notes)
        fsum = red = diag = bc = canon = None   # the quadratic's analyses; the report has the GP's own sections
        full_fit, model = None, "gp"
    else:
        plan = box_behnken(dfactors) if c.design == "box_behnken" else central_composite(dfactors, alpha="face")
        dframe = _plan_columns(plan.frame, c.parameters, c.column, c.constants)
        res, ddir = _run_stage("design", c.directory, dframe, c.evaluator, c.seed, c.workers, c.progress,
                               plan.factors, c.resume_only)
        c.stages["design"] = _stage_record(res, ddir)
        dres = campaign_results(ddir).frame
        design_frame = dres[list(plan.frame.columns) + [c.response]].copy()
        if _flags(dres):  # kept beside the design, out of the fit's way
            design_flags = dres[["run"] + _flags(dres)]
            _note_slipping(design_flags, "design", c.notes)

        # 4. fit
        fit = fit_response_surface(design_frame, c.response, dfactors, model="quadratic", where=str(ddir))
        y_ss = float(np.sum((fit.y - fit.y.mean()) ** 2))
        if fit.mse is not None and fit.mse * fit.df_resid <= 1e-20 * y_ss:
            c.notes.append("the quadratic fits the design runs exactly (a noiseless quadratic evaluator): the "
                           "residuals are rounding error, so the ANOVA's F and p values, the lack-of-fit test, the "
                           "diagnostics and Box-Cox say nothing here")
        fsum = _maybe(lambda: fit_summary(fit), c.notes, "fit summary")
        red = _maybe(lambda: backward_elimination(fit, alpha_out=0.1, hierarchy=True), c.notes, "model reduction")
        full_fit, model = fit, "full"
        if c.model == "reduced" and red is not None:
            if not red.removed:
                c.notes.append("model reduction struck out no term: the full quadratic is inverted")
            elif len(red.final_terms) <= 1:
                c.notes.append("model reduction struck out every term (none has p < 0.1: the response does not "
                               "resolve the factors from the noise): the full quadratic is inverted")
            else:
                fit, model = red.fit, "reduced"
        diag = _maybe(lambda: diagnostics(fit), c.notes, "diagnostics")
        bc = _maybe(lambda: box_cox(fit), c.notes, "Box-Cox")
        canon = _maybe(lambda: canonical_analysis(fit), c.notes, "canonical analysis")

        # 5. inversion
        inv = invert(fit, c.target, fixed=c.at_inversion, target_sd=c.target_sd, alpha=c.alpha)

    return {"design_frame": design_frame, "fit": fit, "full_fit": full_fit, "model": model, "inversion": inv, "fit_summary": fsum, "reduction": red,
            "diagnostics": diag, "box_cox": bc, "canonical": canon}


def _validate(c: "_Calibration", chosen: dict, fit, inv) -> tuple[pd.DataFrame, dict]:
    """Stage 6: the validation runs (packings) at the chosen point, and their summary."""
    names = c.names
    vframe = pd.DataFrame({"run": np.arange(1, int(c.validation_repeats) + 1), "point_type": "validation",
                           **{n: [chosen[n]] * int(c.validation_repeats) for n in names}})
    vframe = _plan_columns(vframe, c.parameters, c.column, c.constants)
    res, vdir = _run_stage("validation", c.directory, vframe, c.evaluator, c.seed, c.workers, c.progress,
                           resume_only=c.resume_only)
    c.stages["validation"] = _stage_record(res, vdir)
    vres = campaign_results(vdir).frame
    with_seeds = {r["run"]: r["seed"] for r in res.status.runs}
    validation = vres[["run"] + names + [c.response] + _flags(vres)].copy()
    _note_slipping(validation, "validation", c.notes)
    validation.insert(1, "seed", [with_seeds[int(r)] for r in validation["run"]])
    vsum = _validation_summary(validation[c.response].to_numpy(dtype=float), c.target, fit, chosen, c.alpha)
    vsum["status"] = "done" if inv.reachable else "done at the closest achievable point (target not reachable)"
    return validation, vsum


def _finish(c: "_Calibration", screening, narrowing, ranges, a: dict, chosen, validation,
            vsum) -> "CalibrationResult":
    """The result object, report and calibration.json (also for an unreachable target)."""
    fidelity = dict(getattr(c.evaluator, "fidelity", None) or {})
    if not fidelity:
        kind = getattr(c.evaluator, "kind", None) or c.spec.split(":")[0].split(",")[0]
        fidelity = {"kind": kind, "preset": getattr(c.evaluator, "preset", None),
                    "offset_vs_reference_deg": getattr(c.evaluator, "offset_vs_reference_deg", None),
                    "statement": f"Parameters calibrated with evaluator {c.spec} belong to that model; where it "
                                 f"simplifies the physical drum, they are not the physical seed's parameters."}
    if c.slip is not None:
        fidelity["slip_criterion"] = c.slip.to_dict()
    if fidelity.get("offset_vs_reference_deg") is None and fidelity.get("kind") == "dem":
        c.notes.append("the preset's offset against the reference preset is not known (not measured here)")
    info = c.target_info
    tgt = {"response": c.response, "value": c.target, "target_sd": c.target_sd, "conditions": info["conditions"],
           "source": info["source"], "definition": info["definition"] if info["source"] != "given" else None}
    if c.target_sd is None:
        c.notes.append("the target's standard deviation is not given (the study does not publish it): no "
                       "target-spread band")
    prov = stamp({**c.config, "target": c.target, "target_sd": c.target_sd, "fixed": c.at_inversion,
                  "validation_repeats": int(c.validation_repeats), "evaluator": c.spec,
                  "if_unreachable": c.if_unreachable}, c.seed)
    result = CalibrationResult(
        directory=str(c.directory),
        evaluator={"spec": c.spec, "description": getattr(c.evaluator, "description", None),
                   "config_hash": c.config["evaluator_config_hash"]},
        fidelity=fidelity, target=tgt, parameters=c.parameters, fixed=c.at_inversion, constants=c.constants,
        screening=screening, narrowing=narrowing, ranges=ranges, design=a["design_frame"], design_name=c.design,
        fit=a["fit"], full_fit=a["full_fit"], model=a["model"], fit_summary=a["fit_summary"], reduction=a["reduction"], diagnostics=a["diagnostics"],
        box_cox=a["box_cox"], canonical=a["canonical"], inversion=a["inversion"],
        chosen=chosen, validation=validation, validation_summary=vsum, stages=c.stages,
        wall_s=time.perf_counter() - c.t0, notes=tuple(c.notes), provenance=prov, report=None)
    if c.resume_only:
        return result
    if c.report:
        path = c.directory / REPORT_NAME
        object.__setattr__(result, "report", str(path))
        write_calibration_report(result, path)
    object.__setattr__(result, "wall_s", time.perf_counter() - c.t0)
    result.write()
    return result


def _flags(frame) -> list:
    """Run-quality columns an evaluator may return beside the response (the DEM's `slipping`)."""
    return [c for c in ("slipping",) if c in frame.columns]


def _note_slipping(frame, stage, notes) -> None:
    if "slipping" in frame.columns:
        n = int((frame["slipping"] > 0.5).sum())
        if n:
            runs = frame.loc[frame["slipping"] > 0.5, "run"].astype(int).tolist()
            notes.append(f"stage {stage}: {n} of {len(frame)} runs SLIPPED (the bed slid on the wall as a block; "
                         f"their angle is a wall-friction angle, not a dynamic angle of repose): runs "
                         f"{', '.join(map(str, runs[:20]))}{' ...' if n > 20 else ''}")


def _maybe(fn, notes, what):
    """Run an optional analysis; an InputError (undefined for these data) becomes a note."""
    try:
        return fn()
    except InputError as exc:
        notes.append(f"{what} not available: {exc}")
        return None


def _validation_summary(y: np.ndarray, target: float, fit, chosen: dict, alpha: float) -> dict:
    cal = sdata.load_properties("calibrated_parameters").get("validation", {})
    n = len(y)
    mean = float(np.mean(y))
    sd = float(np.std(y, ddof=1)) if n > 1 else None
    rel = 100.0 * (mean - target) / target
    pred = fit.predict(pd.DataFrame([chosen]), alpha=alpha).iloc[0]
    out = {"n": n, "mean": mean, "sd": sd, "sem": None if sd is None else sd / math.sqrt(n),
           "min": float(np.min(y)), "max": float(np.max(y)), "target": target,
           "relative_error_percent": rel, "abs_relative_error_percent": abs(rel),
           "predicted": float(pred["predicted"]),
           "pi_low": None if pd.isna(pred["pi_low"]) else float(pred["pi_low"]),
           "pi_high": None if pd.isna(pred["pi_high"]) else float(pred["pi_high"])}
    if cal:
        sim, phys = float(cal["simulated_angle_deg"]), float(cal["physical_angle_deg"])
        out.update(study_simulated_deg=sim, study_physical_deg=phys,
                   study_relative_error_percent=100.0 * (sim - phys) / phys,
                   study_claim_percent=cal.get("claimed_relative_error_below_percent"))
    return out


def reload(directory: str | os.PathLike) -> CalibrationResult:
    """The result of a finished calibration folder, rebuilt from its saved files and campaigns
    with the settings it ran with; evaluates nothing (every run is read from the stage stores).
    ``seedcal report DIR`` renders it (`analysis.report_folder`)."""
    d = Path(directory)
    if not d.is_dir():
        raise InputError(f"{d}: no such folder")
    if not (d / RESULT_NAME).is_file():
        raise InputError(f"{d}: the calibration is not finished (no {RESULT_NAME}); run seedcal calibrate --dir {d}")
    saved = json.loads((d / RESULT_NAME).read_text(encoding="utf-8"))
    cfg = json.loads((d / CONFIG_NAME).read_text(encoding="utf-8"))
    ev = make_evaluator(saved["evaluator"]["spec"])
    return calibrate(d, ev, parameters=[FreeParameter.from_dict(p) for p in saved["parameters"]],
                     target=saved["target"]["value"] if saved["target"].get("source") == "given" else None,
                     target_sd=saved["target"].get("target_sd"),
                     fixed={**saved.get("fixed", {}), **saved.get("constants", {})},
                     response=saved["target"]["response"], design=cfg["design"], window=cfg["window"],
                     model=cfg.get("model", "full"),   # a folder from before the choice inverted the full one
                     validation_repeats=max(len(saved["validation"]), 3), seed=cfg["seed"],
                     if_unreachable="closest" if "closest" in str(saved["validation_summary"].get("status"))
                     else "error",
                     adaptive=cfg.get("adaptive"), report=False, resume_only=True)
