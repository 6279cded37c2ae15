"""The design, fit and inversion stages of ``calibrate(design="adaptive")`` (`analysis.calibration.workflow`).

Instead of a Box-Behnken over the narrowed ranges, the design stage (folder ``2_design``) is an
adaptive campaign (`doe.adaptive_campaign`): a Latin hypercube, then batches placed where the
target contour is least certain, with the factors fixed at the inversion held at their values
in every run (the study's G = 0.01: the design looks for the E-F curve of Equation 3 directly).
The fit is a Gaussian process (`analysis.stats.gp`) over the free factors, inverted to the target
(`analysis.stats.inversion.invert`, which takes a GP); the validation stage is the calibration's own.

Settings (``adaptive`` of `calibrate`, all optional): ``budget`` (runs, default 17: the
Box-Behnken's count for three factors, so the two designs cost the same), ``batch_size``
(default 1), ``tolerance`` (band fraction, default 0: the whole budget is spent; the band
fraction of a short contour at the edge of the box, as the study's is, is small from the start,
so a tolerance stop can come before the contour is placed), ``n_initial``, ``n_candidates``
(default 1024), ``kernel`` (default matern52), ``n_restarts`` (default 2).
"""
from __future__ import annotations

from pathlib import Path
from typing import Mapping

from analysis.calibration.files import STAGE_DIRS, CalibrationIncomplete
from analysis.stats.gp import fit_gaussian_process, gp_surrogate
from analysis.stats.inversion import invert
from analysis.parameters import resolve_names
from analysis.study import study_parameters
from doe.adaptive_campaign import run_adaptive_campaign, stored_settings
from doe.campaign import campaign_status
from doe.campaign_store import CampaignStore
from doe.factors import Factor
from seedcal.errors import InputError

__all__ = ["ADAPTIVE_DEFAULTS", "adaptive_options", "adaptive_stages", "RenamedEvaluator", "evaluator_columns",
           "evaluator_for_factors"]

ADAPTIVE_DEFAULTS = {"budget": 17, "batch_size": 1, "tolerance": 0.0, "n_initial": None, "n_candidates": 1024,
                     "kernel": "matern52", "n_restarts": 2}


def adaptive_options(options: Mapping | None) -> dict:
    """The adaptive design's settings: the defaults updated by `options` (unknown keys refused)."""
    out = dict(ADAPTIVE_DEFAULTS)
    for k, v in (options or {}).items():
        if k not in out:
            raise InputError(f"adaptive: unknown setting {k!r} ({', '.join(ADAPTIVE_DEFAULTS)})")
        out[k] = v
    return out


class RenamedEvaluator:
    """An evaluator seen through the free parameters' symbols: a run's ``{E: ..}`` is passed on
    as the evaluator's own names (``pairs.seed-304.rolling_friction``) plus the constants held
    in every run. Module level, so worker processes can unpickle it."""

    def __init__(self, evaluator, column: Mapping[str, str], constants: Mapping[str, float]):
        self.evaluator, self.column, self.constants = evaluator, dict(column), dict(constants)
        self.parameters = tuple(self.column)
        self.responses = getattr(evaluator, "responses", None)
        self.default_response = getattr(evaluator, "default_response", None)
        self.spec = str(getattr(evaluator, "spec", None) or type(evaluator).__name__)
        base = getattr(evaluator, "config", None) or {"evaluator": self.spec}
        trivial = all(k == v for k, v in self.column.items()) and not self.constants
        self.config = base if trivial else {"evaluator": base, "columns": self.column, "constants": self.constants}
        self.uses_run_dir = bool(getattr(evaluator, "uses_run_dir", False))

    def __call__(self, params, seed, **kw):
        mapped = {self.column[k]: v for k, v in params.items()}
        mapped.update(self.constants)
        return self.evaluator(mapped, seed, **kw)


class _Named:
    """A factor as `analysis.parameters.resolve_names` sees a free parameter: a name and a key."""

    def __init__(self, name: str, key: str):
        self.name, self.key = name, key


def evaluator_columns(names, evaluator):
    """The evaluator's parameter for each factor name, as `analysis.calibration.workflow.calibrate` maps its
    free parameters (the same function, `analysis.parameters.resolve_names`).

    A name the evaluator takes is passed as it is (a configuration key such as
    ``pairs.seed-304.rolling_friction``, a fitted surface's factor ``E``); one of the study's
    symbols E, F, G (`analysis.study.study_parameters`, data/single_factor_levels.toml)
    stands for its key. An evaluator that takes any configuration key (``with_parameters``: the
    DEM, the synthetic law) is extended by the keys it does not list yet and need not be given
    every key it lists (those keep its own values: the DEM's preset); any other evaluator must
    get each of its parameters from a factor.

    Returns ``(evaluator, {factor name: evaluator parameter})``; raises `InputError` naming the
    factor the evaluator does not take, or the parameter no factor gives.
    """
    names = [str(n) for n in names]
    spec = str(getattr(evaluator, "spec", None) or type(evaluator).__name__)
    symbols = {p.name: p.key for p in study_parameters()}
    named = [_Named(n, symbols.get(n, n)) for n in names]
    wanted = getattr(evaluator, "parameters", None)
    open_ended = wanted is not None and hasattr(evaluator, "with_parameters")
    if open_ended:
        for p in named:
            if p.name not in evaluator.parameters and p.key not in evaluator.parameters:
                try:   # the evaluator checks the key (InputError for one its configuration lacks)
                    evaluator = evaluator.with_parameters([p.key])
                except InputError as exc:
                    raise InputError(f"--factor {p.name}: evaluator {spec} does not take it ({exc}); name a "
                                     f"configuration key (e.g. pairs.seed-304.rolling_friction) or one of the "
                                     f"study's symbols {', '.join(symbols)}") from None
    elif wanted is not None:
        given = set(names) | {p.key for p in named}
        missing = [str(w) for w in wanted if str(w) not in given]
        if missing:
            raise InputError(f"evaluator {spec}: needs parameter {missing[0]!r}, which no --factor gives (add "
                             f"--factor {missing[0]}=LOW:HIGH, with --fix {missing[0]}=VALUE to hold it)")
    column = resolve_names(named, evaluator, {}, {}, require_all=not open_ended)
    return evaluator, column


def evaluator_for_factors(names, evaluator):
    """The evaluator a design over factors `names` runs: `evaluator` itself when it takes exactly
    those names, else a `RenamedEvaluator` passing each factor on under the evaluator's name
    (`evaluator_columns`)."""
    evaluator, column = evaluator_columns(names, evaluator)
    wanted = getattr(evaluator, "parameters", None)
    if all(k == v for k, v in column.items()) and (wanted is None or set(map(str, wanted)) == set(column)):
        return evaluator   # the campaign's identity unchanged
    return RenamedEvaluator(evaluator, column, {})


def adaptive_stages(directory, dfactors, evaluator, target, *, at_inversion, column, constants, response,
                    seed, workers, progress, options, resume_only, target_sd, alpha, notes):
    """Run (or resume) the adaptive design stage, fit the GP and invert it.

    Returns ``(design_frame, fit, inversion, stage_record)``; raises `CalibrationIncomplete`
    when runs failed.
    """

    opts = adaptive_options(options)
    stage_dir = Path(directory) / STAGE_DIRS["design"]
    if resume_only and (not CampaignStore.exists(stage_dir) or not campaign_status(stage_dir).adaptive
                        or not (campaign_status(stage_dir).adaptive["state"] or {}).get("finished")):
        raise InputError(f"{directory}: stage design is not finished; run seedcal calibrate --dir {directory} "
                         f"to finish it")
    ev = RenamedEvaluator(evaluator, column, constants)
    res = run_adaptive_campaign(
        stage_dir, dfactors, ev, target, gp_surrogate(kernel=opts["kernel"], n_restarts=int(opts["n_restarts"])),
        response=response, fixed=at_inversion, n_initial=opts["n_initial"], batch_size=opts["batch_size"],
        budget=opts["budget"], tolerance=opts["tolerance"], seed=seed, n_candidates=opts["n_candidates"],
        workers=workers, retry_failed=True, progress=progress("design") if callable(progress) else None)
    if res.stopped == "failed":
        c = res.campaign
        raise CalibrationIncomplete(f"stage design: {c['failed']} runs of the adaptive design failed "
                                    f"({res.notes[0]}); see `seedcal status {stage_dir}`; rerun calibrate to retry them")
    names = [f.name for f in dfactors]
    design_frame = res.runs[["run", "batch", "point_type"] + names + [response]].copy()
    free = [f for f in dfactors if f.name not in at_inversion]
    fit = fit_gaussian_process(design_frame, response, free, kernel=opts["kernel"],
                               n_restarts=int(opts["n_restarts"]), where=str(stage_dir))
    # the factors fixed at the inversion were held in every design run: the GP is over the free ones
    inv = invert(fit, target, target_sd=target_sd, alpha=alpha)
    notes.append(f"design: adaptive campaign of {res.n_runs} runs toward {target:g} ({res.stopped}"
                 + (f"; {', '.join(f'{k} = {v:g}' for k, v in at_inversion.items())} in every run" if at_inversion
                    else "") + "), fitted by a Gaussian process; no ANOVA, reduction, diagnostics, Box-Cox or "
                 "canonical analysis (they belong to the quadratic)")
    record = {"folder": str(stage_dir), "runs": res.n_runs, "evaluated": res.n_evaluations,
              "resumed": res.campaign["resumed"], "wall_s": res.campaign["wall_s"],
              "adaptive": {"stopped": res.stopped, "converged": res.converged, "reachable": res.reachable,
                           "settings": opts, "history": res.history.astype(object).to_dict(orient="records")}}
    return design_frame, fit, inv, record


# The defaults of a stand-alone adaptive campaign (``seedcal run --design adaptive``), read by its
# arguments too; a resumed campaign takes its own stored values instead.
RUN_ADAPTIVE_DEFAULTS = {"budget": 30, "batch_size": 1, "tolerance": 0.02, "n_candidates": 1024,
                         "kernel": "matern52", "n_restarts": 2, "seed": 0}


def run_adaptive_design(directory, evaluator, *, factors=None, target: float | None = None,
                        fixed: Mapping | None = None, response: str | None = None, initial=None,
                        n_initial: int | None = None, batch_size: int | None = None, budget: int | None = None,
                        tolerance: float | None = None, n_candidates: int | None = None, kernel: str | None = None,
                        n_restarts: int | None = None, seed: int | None = None, workers: int = 1, dask=None,
                        retry_failed: bool = False, progress=None):
    """Start or resume an adaptive design toward `target` in `directory` with a GP surrogate
    (`doe.adaptive_campaign.run_adaptive_campaign`, `analysis.stats.gp.gp_surrogate`).

    Every setting left None takes the campaign's stored value when `directory` holds one (a
    resume), else `RUN_ADAPTIVE_DEFAULTS`; a setting given with another value than the stored one
    is refused by the campaign. `factors` (sequence of Factor) and `target` are needed to start.
    Factor names may be the evaluator's parameters or the study's E, F, G
    (`evaluator_for_factors`). `initial` is a plan frame; with neither it nor `n_initial`, the
    initial Latin hypercube of the stored campaign, or of 2 d + 3 runs. Returns the
    `AdaptiveDesign`."""

    old = stored_settings(directory) or {}
    if factors is None:
        if not old:
            raise InputError("--factor NAME=LOW:HIGH is needed to start an adaptive campaign (repeat for each "
                             "factor; factors= in the API)")
        factors = [Factor.from_dict(d) for d in old["factors"]]
    fixed = dict(fixed) if fixed is not None else old.get("fixed", {})
    target = target if target is not None else old.get("target")
    if target is None:
        raise InputError("--target is needed to start an adaptive campaign (target= in the API)")
    sur = old.get("surrogate") or {}

    def pick(value, stored, key):
        return value if value is not None else stored.get(key, RUN_ADAPTIVE_DEFAULTS[key])
    if initial is None and n_initial is None and old and old.get("initial") is None:
        n_initial = old.get("n_initial")
    evaluator = evaluator_for_factors([f.name for f in factors], evaluator)
    # (the GP's own optimiser seed stays 0: the campaign seed picks packings, not hyperparameters)
    surrogate = gp_surrogate(kernel=pick(kernel, sur, "kernel"), n_restarts=pick(n_restarts, sur, "n_restarts"),
                             seed=0)
    return run_adaptive_campaign(
        directory, factors, evaluator, target, surrogate, response=response or old.get("response"), fixed=fixed,
        initial=initial, n_initial=n_initial, batch_size=pick(batch_size, old, "batch_size"),
        budget=pick(budget, old, "budget"), tolerance=pick(tolerance, old, "tolerance"),
        seed=pick(seed, old, "seed"), n_candidates=pick(n_candidates, old, "n_candidates"), workers=workers,
        dask=dask, retry_failed=retry_failed, progress=progress)
