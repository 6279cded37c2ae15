"""A sequential design across two fidelities, as a resumable campaign.

`run_multifidelity_campaign(directory, factors, evaluators, target, surrogate, costs=...)`
starts from cheap runs on a Latin hypercube (``low``) and a few expensive runs (``high``) at
some of them (nested: the co-kriging's predictions are exact there), then adds one run at a
time, choosing its setting and its fidelity by the expected information about the
high-fidelity target contour per CPU second:

- the surrogate (``surrogate(frame) -> model``; `analysis.stats.cokriging.multifidelity_surrogate`)
  gives, over a scrambled Sobol set of candidates c of the coded box, the high fidelity's
  posterior mean m_c and sd s_c, and the variance a run at setting x of fidelity l would
  remove at c, r_l(c, x) (`model.variance_reduction`);
- the information such a run gives about the contour is
  I_l(x) = mean_c w_c * 0.5 log(s_c^2 / (s_c^2 - r_l(c, x))) [nats], with
  w_c = exp(-(m_c - T)^2 / (2 s_c^2)): the Gaussian entropy reduction at c (Cover & Thomas
  eq. 8.56), weighted by how plausibly c lies on the contour f = T;
- the run chosen maximises I_l(x) / cost_l(x), cost_l the fidelity's CPU seconds (a high run at
  a setting without a low run brings that low run along, and costs both).

Stopping: after each fit, when the credible band {c : |m_c - T| <= z s_c} covers at most
`tolerance` of the box (from the `min_steps`-th sequential run on), when the declared CPU
budget cannot pay for another run (``budget``), when no affordable run of either fidelity
would tell `min_information` nats (``information``); among those that would, the best per CPU
second is taken, or after `max_runs`; `max_high` caps the high runs.

The campaign is the campaign store's (`doe.campaign`): each run is recorded before it is
evaluated, committed on its own, kill -9 safe; one evaluator dispatches on the plan's
``fidelity`` column (`FidelityEvaluator`). Resuming replays the design: the recorded runs are
taken as recorded (pending ones evaluated), the surrogate refitted from them (deterministic:
same data, same seeds) and the first step not recorded is chosen; so a resumed design gives the
runs of an uninterrupted one. The settings (factors, fixed values, target, costs, budget,
tolerance, initial sizes, candidates, seed, surrogate) are stored in the campaign's meta and a
resume with other settings is refused, naming the first that differs.

`doe` does not import `analysis`: the surrogate is a factory over a frame of coded free
factors (``z1..zd``), ``fidelity`` and ``y``.
"""
from __future__ import annotations

import contextlib
import json
import math
import os
import time
from typing import Callable, Mapping, Sequence

import numpy as np
import pandas as pd
from scipy.stats import qmc

from doe.campaign import (WorkerPools, check_where, nonneg_int, status_from_store, campaign_folder,
                          execute_pending, open_campaign, prepare_plan)
from doe.campaign_store import CampaignLock, CampaignStore, recorded_design_runs
from doe.factors import Factor, check_factors
from doe.plan import coded_column
from seedcal.checks import positive
from seedcal.errors import InputError
from seedcal.jsonio import dumps, to_jsonable
from seedcal.provenance import stamp
from seedcal.results import SummaryMixin
from doe.adaptive_campaign import open_campaign_grow

__all__ = ["run_multifidelity_campaign", "choose_next_run", "FidelityEvaluator", "MultiFidelityDesign",
           "FIDELITY_COLUMN", "multifidelity_state", "maximin_subset"]

FIDELITY_COLUMN = "fidelity"
LEVELS = ("low", "high")
COLUMNS = ("run", "step", "point_type", FIDELITY_COLUMN)   # then the factors [natural], then <free>__coded
_Z95 = 1.959963984540054


class FidelityEvaluator:
    """Two evaluators behind one campaign evaluator: the plan's ``fidelity`` column says which runs.

    Parameters
    ----------
    low, high : callable
        Campaign evaluators (`doe.campaign`) taking the same parameters and returning the response.
    """

    def __init__(self, low: Callable, high: Callable):
        if not callable(low) or not callable(high):
            raise InputError("FidelityEvaluator: low and high must be evaluators (callables)")
        self.evaluators = {"low": low, "high": high}
        pl, ph = getattr(low, "parameters", None), getattr(high, "parameters", None)
        if (pl is None) != (ph is None) or (pl is not None and set(map(str, pl)) != set(map(str, ph))):
            raise InputError(f"FidelityEvaluator: the fidelities take different parameters ({pl} and {ph})")
        self.parameters = None if pl is None else tuple(map(str, pl)) + (FIDELITY_COLUMN,)
        kinds = dict(getattr(high, "parameter_kinds", None) or {})
        self.parameter_kinds = {**kinds, FIDELITY_COLUMN: "categorical"}
        rl, rh = (tuple(getattr(e, "responses", None) or ()) for e in (low, high))
        self.responses = tuple(r for r in rh if r in rl) if rl and rh else (rh or rl)
        self.uses_run_dir = any(getattr(e, "uses_run_dir", False) for e in (low, high))
        self.resume_files = tuple(sorted({f for e in (low, high) for f in getattr(e, "resume_files", ())}))
        specs = {k: str(getattr(e, "spec", None) or type(e).__qualname__) for k, e in self.evaluators.items()}
        self.spec = f"fidelities(low={specs['low']};high={specs['high']})"
        self.config = {"evaluator": "fidelities",
                       **{k: to_jsonable(getattr(e, "config", None) or {"evaluator": specs[k]})
                          for k, e in self.evaluators.items()}}
        self.kind = "fidelities"

    def __call__(self, params: Mapping, seed: int, run_dir: str | None = None) -> dict:
        params = dict(params)
        level = str(params.pop(FIDELITY_COLUMN, ""))
        if level not in self.evaluators:
            raise InputError(f"fidelity {level!r}: not one of {', '.join(LEVELS)}")
        ev = self.evaluators[level]
        if getattr(ev, "uses_run_dir", False):
            return ev(params, seed, run_dir=run_dir)
        return ev(params, seed)

    def __repr__(self) -> str:
        return f"<FidelityEvaluator {self.spec}>"


class MultiFidelityDesign(SummaryMixin):
    """The outcome of a multi-fidelity sequential design.

    Attributes
    ----------
    runs : DataFrame
        One row per run: run, step, point_type, fidelity, the factors [natural], the coded free
        factors, seed, the response, and ``cost_s`` (the declared CPU cost) [s].
    history : DataFrame
        One row per fit: step, n_low, n_high, spent_s (declared CPU) [s], band_fraction,
        rho, and the choice made after it (fidelity, information_nats, information_per_cpu_s).
    stopped : str
        ``tolerance``, ``budget``, ``information``, ``max_runs``, ``max_high`` or ``failed``.
    converged : bool
        The band met the tolerance.
    model : object
        The last fitted surrogate.
    spent_s : float
        Declared CPU seconds of the runs [s].
    measured_cpu_s : float or None
        CPU seconds the runs took as recorded by the campaign [s] (None if not recorded).
    settings : dict
    campaign : dict
    notes : tuple of str
    """

    def __init__(self, **kw):
        self.__dict__.update(kw)

    @property
    def n_low(self) -> int:
        return int((self.runs[FIDELITY_COLUMN] == "low").sum())

    @property
    def n_high(self) -> int:
        return int((self.runs[FIDELITY_COLUMN] == "high").sum())

    def to_frame(self, table: str = "runs") -> pd.DataFrame:
        if table == "runs":
            return self.runs.copy()
        if table == "history":
            return self.history.copy()
        raise InputError(f"to_frame: unknown table {table!r} (runs, history)")

    def to_dict(self) -> dict:
        return to_jsonable({"design": "multifidelity", "stopped": self.stopped, "converged": self.converged,
                            "n_low": self.n_low, "n_high": self.n_high, "spent_s": self.spent_s,
                            "measured_cpu_s": self.measured_cpu_s, "settings": self.settings,
                            "history": self.history.to_dict(orient="records"),
                            "runs": self.runs.to_dict(orient="records"), "campaign": self.campaign,
                            "notes": list(self.notes), "provenance": self.provenance})

    def summary(self) -> str:
        last = self.history.iloc[-1] if len(self.history) else None
        lines = [f"Multi-fidelity design toward {self.settings['response']} = {self.settings['target']:g}: "
                 f"{self.n_low} low + {self.n_high} high runs, {self.spent_s:.6g} CPU s declared "
                 f"(budget {self.settings['budget_s']:.6g} s); stopped: {self.stopped}"]
        if last is not None:
            lines.append(f"band covers {100 * float(last['band_fraction']):.1f} % of the box "
                         f"(tolerance {100 * self.settings['tolerance']:g} %); rho {float(last['rho']):.3g}")
        lines.append(self.history.drop(columns=[c for c in ("x",) if c in self.history]).to_string(
            index=False, float_format=lambda v: f"{v:.4g}"))
        lines += [f"note: {n}" for n in self.notes]
        return "\n".join(lines)

    def __repr__(self) -> str:
        return f"<MultiFidelityDesign {self.n_low} low + {self.n_high} high, stopped {self.stopped}>"


def multifidelity_state(directory: str | os.PathLike) -> dict | None:
    """A multi-fidelity campaign's stored settings and state (None: none in `directory`)."""
    if not CampaignStore.exists(directory):
        return None
    with CampaignStore.open(directory, readonly=True) as store:
        meta = store.meta
        if meta.get("design") != "multifidelity":
            return None
        return {"settings": json.loads(meta.get("multifidelity") or "{}"),
                "state": json.loads(meta.get("multifidelity_state") or "null")}


def _costs(costs, evaluators) -> dict:
    out = {}
    for level in LEVELS:
        c = (costs or {}).get(level)
        if c is None:
            c = getattr(evaluators[level], "cpu_cost_s", None)
        if c is None:
            raise InputError(f"costs: the {level} fidelity's CPU seconds per run are not known (give costs="
                             f"{{'{level}': S}}, or an evaluator with cpu_cost_s)")
        out[level] = positive(c, f"costs[{level!r}]")
    if out["low"] >= out["high"]:
        raise InputError(f"costs: the low fidelity ({out['low']:g} s) must be cheaper than the high "
                         f"({out['high']:g} s)")
    return out


def maximin_subset(Z: np.ndarray, k: int) -> list[int]:
    """k rows of Z (coded points, one per row) spread out: the one nearest the centre, then each
    farthest from those chosen (the sequential design's start, and a replay's)."""
    chosen = [int(np.argmin(np.sum(Z ** 2, axis=1)))]
    while len(chosen) < min(k, len(Z)):
        d = np.min(np.sum((Z[:, None, :] - Z[None, chosen, :]) ** 2, axis=2), axis=1)
        d[chosen] = -1.0
        chosen.append(int(np.argmax(d)))
    return chosen


def run_multifidelity_campaign(directory: str | os.PathLike, factors: Sequence[Factor], evaluators: Mapping,
                               target: float, surrogate: Callable, *, surrogate_config: Mapping | None = None,
                               costs: Mapping | None = None, budget_s: float, response: str | None = None,
                               fixed: Mapping[str, float] | None = None, n_low_initial: int | None = None,
                               n_high_initial: int = 3, tolerance: float = 0.0, max_high: int | None = None,
                               max_runs: int = 200, min_steps: int = 1, min_information: float = 1e-3,
                               n_candidates: int = 256, seed: int = 0,
                               z: float = _Z95, workers: int = 1, dask=None, retry_failed: bool = False,
                               progress: Callable | None = None) -> MultiFidelityDesign:
    """Run (or resume) the two-fidelity sequential design toward `target` in `directory`.

    Parameters
    ----------
    directory : path
        Campaign folder (created if missing; its parent must exist).
    factors : sequence of Factor
        Numeric factors; their ranges bound the design [natural units].
    evaluators : {"low": evaluator, "high": evaluator}
        Campaign evaluators of the two fidelities (`doe.campaign`), or a `FidelityEvaluator`.
    target : float
        Contour level of the high fidelity [response units].
    surrogate : callable
        ``surrogate(frame) -> model`` over a frame of ``z1..zd`` (coded free factors),
        ``fidelity`` and ``y``; the model has ``mean_and_sd(Z)`` (high fidelity), ``rho``, and
        ``variance_reduction(Zc, Zr) -> {"low": (nc, nr), "high": (nc, nr)}``.
    surrogate_config : dict, optional
        What identifies the surrogate (stored; compared on resume); default ``surrogate.config``.
    costs : {"low": s, "high": s}, optional
        CPU seconds of a run of each fidelity; default the evaluators' ``cpu_cost_s``.
    budget_s : float
        Declared CPU seconds the design may spend, initial runs included [s].
    response : str, optional
        Default the evaluators' first response.
    fixed : {factor: value}, optional
        Factors held in every run (those fixed at the inversion) [natural units].
    n_low_initial : int, optional
        Low runs of the initial Latin hypercube; default 2 d + 2 (d free factors).
    n_high_initial : int
        High runs of the initial design, at a spread-out subset of the low runs (>= 3).
    tolerance : float
        Stop when the credible band covers at most this share of the box (0: spend the budget).
    max_high : int, optional
        At most this many high runs (initial included).
    max_runs : int
        At most this many runs in all.
    min_steps : int
        Sequential runs before the tolerance may stop the design.
    min_information : float
        Stop when the best run would tell less than this about the contour [nats] (0: never).
    n_candidates : int
        Sobol candidates (a power of 2 is used) over the coded box, for the criterion and the band.
    seed : int
        Campaign seed (run r gets ``run_seed(seed, r)``) and seed of the initial plan and candidates.
    z : float
        Normal quantile of the band.
    workers, dask, retry_failed, progress :
        As in `doe.campaign.run_campaign`.
    """
    t0 = time.perf_counter()
    check_where(workers, dask)
    seed = nonneg_int(seed, "seed")
    ev = evaluators if isinstance(evaluators, FidelityEvaluator) else None
    if ev is None:
        if not isinstance(evaluators, Mapping) or set(evaluators) != set(LEVELS):
            raise InputError("evaluators: give {'low': evaluator, 'high': evaluator}")
        ev = FidelityEvaluator(evaluators["low"], evaluators["high"])
    cost = _costs(costs, ev.evaluators)
    budget_s = positive(budget_s, "budget_s")
    if not callable(surrogate):
        raise InputError("surrogate: a factory surrogate(frame) -> model is needed")
    scfg = surrogate_config if surrogate_config is not None else getattr(surrogate, "config", None)
    if scfg is None:
        raise InputError("surrogate_config: describe the surrogate (a JSON-able dict) so that a resume can be checked")
    if response is None:
        if not ev.responses:
            raise InputError("response: the evaluators do not say what they return; name the response")
        response = ev.responses[0]
    elif ev.responses and response not in ev.responses:
        raise InputError(f"response {response!r}: the evaluators return {', '.join(ev.responses)}")
    factors = check_factors(factors, min_count=1, design="multifidelity design", numeric_only=True)
    fmap = {f.name: f for f in factors}
    fixed = dict(fixed or {})
    for k, v in fixed.items():
        if k not in fmap:
            raise InputError(f"fixed: {k!r} is not a factor ({', '.join(fmap)})")
        v = float(v)
        if not (fmap[k].low <= v <= fmap[k].high):
            raise InputError(f"fixed: {k}={v:g} is outside its range {fmap[k].low:g}..{fmap[k].high:g}")
        fixed[k] = v
    free = [f for f in factors if f.name not in fixed]
    if not free:
        raise InputError("fixed: every factor is fixed, nothing to design")
    d = len(free)
    n_low_initial = 2 * d + 2 if n_low_initial is None else n_low_initial
    for name, v, lo in (("n_low_initial", n_low_initial, d + 2), ("n_high_initial", n_high_initial, 3),
                        ("max_runs", max_runs, 1), ("min_steps", min_steps, 0), ("n_candidates", n_candidates, 16)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
            raise InputError(f"{name}: need an integer >= {lo}, got {v!r}")
    if n_high_initial > n_low_initial:
        raise InputError(f"n_high_initial: {n_high_initial} high runs need as many low runs (n_low_initial "
                         f"{n_low_initial})")
    if max_high is not None and (isinstance(max_high, bool) or not isinstance(max_high, (int, np.integer))
                                 or max_high < n_high_initial):
        raise InputError(f"max_high: need an integer >= n_high_initial ({n_high_initial}), got {max_high!r}")
    if isinstance(tolerance, bool) or not (isinstance(tolerance, (int, float)) and 0 <= tolerance < 1):
        raise InputError(f"tolerance: a band fraction in [0, 1), got {tolerance!r}")
    if isinstance(min_information, bool) or not (isinstance(min_information, (int, float)) and min_information >= 0):
        raise InputError(f"min_information: a non-negative number [nats], got {min_information!r}")
    start_cost = n_low_initial * cost["low"] + n_high_initial * cost["high"]
    if start_cost > budget_s:
        raise InputError(f"budget: {budget_s:g} CPU s is less than the initial design's {start_cost:g} s "
                         f"({n_low_initial} low and {n_high_initial} high runs)")
    names = [f.name for f in free]
    centre = np.array([f.centre for f in free])
    half = np.array([f.half_range for f in free])
    cand = 2.0 * qmc.Sobol(d, scramble=True, seed=seed).random_base2(int(math.ceil(math.log2(n_candidates)))) - 1.0
    settings = {"factors": [f.to_dict() for f in factors], "fixed": fixed, "target": float(target),
                "response": response, "costs_s": cost, "budget_s": budget_s, "tolerance": float(tolerance),
                "n_low_initial": int(n_low_initial), "n_high_initial": int(n_high_initial),
                "max_high": None if max_high is None else int(max_high), "max_runs": int(max_runs),
                "min_steps": int(min_steps), "min_information": float(min_information), "n_candidates": len(cand),
                "seed": seed, "z": float(z),
                "surrogate": to_jsonable(dict(scfg))}
    columns = list(COLUMNS) + [f.name for f in factors] + [coded_column(n) for n in names]

    def rows_for(points, levels, step, kind, first_run):
        out = []
        for i, (zc, level) in enumerate(zip(np.atleast_2d(points), levels)):
            x = centre + half * zc
            out.append({"run": first_run + i, "step": step, "point_type": kind, FIDELITY_COLUMN: level,
                        **{n: float(v) for n, v in zip(names, x)}, **fixed,
                        **{coded_column(n): float(c) for n, c in zip(names, zc)}})
        return out

    directory = campaign_folder(directory)
    with CampaignLock(directory):
        frame = recorded_design_runs(directory, "multifidelity", "multi-fidelity", settings, columns)
        if frame is None:
            Z0 = 2.0 * qmc.LatinHypercube(d, seed=seed).random(int(n_low_initial)) - 1.0
            hi_idx = maximin_subset(Z0, int(n_high_initial))
            frame = pd.DataFrame.from_records(
                rows_for(Z0, ["low"] * len(Z0), 0, "initial", 1)
                + rows_for(Z0[hi_idx], ["high"] * len(hi_idx), 0, "initial", len(Z0) + 1), columns=columns)
        inputs = prepare_plan(frame, ev, plan_factors=list(factors), plan_source="multifidelity design")
        meta = {"design": "multifidelity", "multifidelity": dumps(settings)}
        store, seed_, resumed = open_campaign(directory, inputs, seed, extra_meta=meta, grow=True)
        pools = WorkerPools(ev, workers) if workers > 1 and dask is None else None
        history, notes = [], []
        stopped, model, evaluated = None, None, 0
        with store, (pools or contextlib.nullcontext()):
            step = 0
            while True:
                runs = [int(r) for r in frame.loc[frame["step"].astype(int) == step, "run"]]
                c = execute_pending(store, directory, ev, inputs.responses, workers=workers, dask=dask,
                                    retry_failed=retry_failed, progress=progress, runs=runs, pools=pools)
                evaluated += c["evaluated"]
                stored = {r["run"]: r for r in store.runs()}
                bad = [r for r in frame["run"].astype(int) if stored[r]["status"] != "done"]
                if bad:
                    rec = stored[bad[0]]
                    stopped = "failed"
                    notes.append(f"run {bad[0]}: {rec['status']}{': ' + rec['error'] if rec['error'] else ''}; the "
                                 f"design cannot go on without it: rerun with retry_failed (--retry-failed)")
                    break
                done = _done_frame(frame, stored, names, response, cost)
                model = surrogate(_surrogate_frame(done, names, response))
                m, s = model.mean_and_sd(cand)
                band = float(np.mean(np.abs(m - target) <= z * s))
                spent = float(done["cost_s"].sum())
                n_high = int((done[FIDELITY_COLUMN] == "high").sum())
                n_seq = step   # sequential steps evaluated so far
                h = {"step": step, "n_low": int(len(done) - n_high), "n_high": n_high, "spent_s": spent,
                     "band_fraction": band, "rho": float(getattr(model, "rho", math.nan)),
                     "next_fidelity": None, "information_nats": None, "information_per_cpu_s": None}
                history.append(h)
                next_rows = frame[frame["step"].astype(int) == step + 1]
                if len(next_rows) == 0:   # not recorded yet: decide whether to go on, and where
                    if tolerance > 0 and n_seq >= min_steps and band <= tolerance:
                        stopped = "tolerance"
                        break
                    if len(done) >= max_runs:
                        stopped = "max_runs"
                        break
                    allow_high = max_high is None or n_high < max_high
                    low_pts = done.loc[done[FIDELITY_COLUMN] == "low", [coded_column(n) for n in names]].to_numpy(float)
                    choice, best_info = choose_next_run(model, cand, low_pts, m, s, target, cost, budget_s - spent,
                                                allow_high, min_information)
                    if choice is None:
                        if best_info is not None:
                            stopped = "information"
                            notes.append(f"the most informative affordable run would tell {best_info:.2g} nats about "
                                         f"the contour, less than min_information {min_information:g}")
                        else:
                            stopped = "budget" if allow_high or budget_s - spent < cost["low"] else "max_high"
                        break
                    zc, level, info, per_s, with_low = choice
                    h.update(next_fidelity=level, information_nats=info, information_per_cpu_s=per_s)
                    pts = [zc, zc] if with_low else [zc]
                    levels = ["low", "high"] if with_low else [level]
                    new = pd.DataFrame.from_records(rows_for(np.array(pts), levels, step + 1, "sequential",
                                                             int(frame["run"].max()) + 1), columns=columns)
                    frame = pd.concat([frame, new], ignore_index=True)
                    grown = prepare_plan(frame, ev, plan_factors=list(factors), plan_source="multifidelity design")
                    open_campaign_grow(store, grown, seed_)
                else:
                    lv = list(next_rows[FIDELITY_COLUMN])
                    h["next_fidelity"] = "high" if "high" in lv else "low"
                step += 1
            finished = stopped in ("tolerance", "budget", "max_runs", "max_high", "information")
            store.set_meta("multifidelity_state", dumps({"stopped": stopped, "finished": finished,
                                                         "steps": step, "n_runs": int(len(frame))}))
            status = status_from_store(store, directory)
            stored = {r["run"]: r for r in store.runs()}
        done = _done_frame(frame, stored, names, response, cost) if stopped != "failed" else frame
        measured = [stored[r]["cpu_s"] for r in frame["run"].astype(int) if stored[r].get("cpu_s") is not None]
    campaign = {"directory": str(directory), "evaluator": inputs.spec, "config_hash": inputs.chash, "seed": seed_,
                "resumed": resumed, "evaluated": evaluated, "done": status.done, "failed": status.failed,
                "pending": status.pending, "wall_s": time.perf_counter() - t0}
    hist = pd.DataFrame(history)
    spent = float(done["cost_s"].sum()) if "cost_s" in done else float("nan")
    if stopped == "budget":
        notes.append(f"the budget ({budget_s:g} CPU s) cannot pay for another useful run")
    return MultiFidelityDesign(runs=done, history=hist, stopped=stopped, converged=stopped == "tolerance",
                               model=model, spent_s=spent,
                               measured_cpu_s=float(sum(measured)) if len(measured) == len(frame) else None,
                               settings=settings, campaign=campaign, notes=tuple(notes),
                               provenance=stamp(settings, seed))


def _done_frame(frame, stored, names, response, cost) -> pd.DataFrame:
    out = frame.copy()
    out["seed"] = [stored[int(r)]["seed"] for r in out["run"]]
    out[response] = [float((stored[int(r)]["responses"] or {}).get(response, math.nan)) for r in out["run"]]
    out["cost_s"] = [cost[str(v)] for v in out[FIDELITY_COLUMN]]
    out["cpu_s"] = [stored[int(r)].get("cpu_s") for r in out["run"]]
    if out[response].isna().any():
        r = int(out.loc[out[response].isna(), "run"].iloc[0])
        raise InputError(f"run {r}: the evaluator returned no response {response!r}")
    return out


def _surrogate_frame(done, names, response) -> pd.DataFrame:
    cols = {f"z{i + 1}": done[coded_column(n)].astype(float).to_numpy() for i, n in enumerate(names)}
    return pd.DataFrame({**cols, FIDELITY_COLUMN: done[FIDELITY_COLUMN].astype(str).to_numpy(),
                         "y": done[response].astype(float).to_numpy()})


def choose_next_run(model, cand, low_pts, m, s, target, cost, left_s, allow_high, min_information, *,
                    runs=None, high_pts=None):
    """The best run affordable with `left_s` among those telling at least `min_information`:
    ``((coded point, fidelity, information [nats], information per CPU s, add a low run), None)``;
    ``(None, best information)`` when no affordable run tells enough; ``(None, None)`` when none
    is affordable.

    The runs considered are at `runs` (coded), by default the candidates and the low runs'
    points. `high_pts`, when given, hold a high run already and are not offered one again (a
    pool of finished runs, one packing per point; a live design may repeat a high run)."""
    v = np.maximum(s ** 2, 1e-300)
    w = np.exp(-0.5 * ((m - target) / np.sqrt(v)) ** 2)
    if runs is not None:
        R = np.atleast_2d(np.asarray(runs, dtype=float))
    else:
        R = np.vstack([cand, low_pts]) if len(low_pts) else cand
    red = model.variance_reduction(cand, R)
    key = {tuple(np.round(p, 9)) for p in low_pts}
    has_low = np.array([tuple(np.round(p, 9)) in key for p in R])
    hkey = {tuple(np.round(p, 9)) for p in (high_pts if high_pts is not None else [])}
    has_high = np.array([tuple(np.round(p, 9)) in hkey for p in R])
    best, best_info = None, None
    for level in LEVELS:
        if level == "high" and not allow_high:
            continue
        r = np.clip(red[level], 0.0, v[:, None] * (1 - 1e-12))
        info = np.mean(w[:, None] * 0.5 * np.log(v[:, None] / (v[:, None] - r)), axis=0)
        c = np.full(len(R), cost[level]) + (0.0 if level == "low" else np.where(has_low, 0.0, cost["low"]))
        if level == "low":   # a low run where one already is would repeat it
            info = np.where(has_low, 0.0, info)
        else:
            info = np.where(has_high, 0.0, info)
        ok = c <= left_s + 1e-9
        if not ok.any():
            continue
        best_info = max(best_info or 0.0, float(info[ok].max()))
        ok &= (info >= min_information) & (info > 0)
        if not ok.any():
            continue
        score = np.where(ok, info / c, -np.inf)
        j = int(np.argmax(score))
        if best is None or score[j] > best[3]:
            best = (R[j].copy(), level, float(info[j]), float(score[j]), level == "high" and not has_low[j])
    return (best, None) if best is not None else (None, best_info)
