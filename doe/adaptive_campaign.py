"""The adaptive design as a campaign: `doe.adaptive`'s batches run through the campaign store.

`run_adaptive_campaign(directory, factors, evaluator, target, surrogate, ...)` is
``seedcal run --design adaptive``. Each batch the sequential design chooses (the initial
Latin hypercube is batch 0) is appended to the campaign's plan (`CampaignStore.append`, one
transaction) and evaluated by the campaign executor (`doe.campaign.execute_pending`: local
workers or Dask), each run committed on its own with its seed ``run_seed(seed, run)``; so an
adaptive campaign has every guarantee of a plain one (kill -9 safe, no finished run repeated,
one writer, `seedcal status` / `seedcal results` work on it).

Resuming: the design is replayed from the store. A batch already recorded is taken as
recorded (its rows are immutable; its pending or, with `retry_failed`, failed runs are
evaluated); the surrogate is refitted from the recorded responses (deterministic: same data,
same seeds), and the first batch not recorded is chosen and appended. A resumed campaign thus
gives bitwise the runs and responses of an uninterrupted one. The settings that shape the
design (factors, fixed values, target, response, budget, batch size, tolerance, initial plan,
candidates, band quantile, seed, surrogate) are stored in the campaign's meta (``adaptive``);
a resume with any of them different is refused, naming the first that differs.

If runs of a batch fail, the design cannot go on (the surrogate needs their responses): it
stops with ``stopped = "failed"`` and the runs stay in the store, to be retried.
"""
from __future__ import annotations

import contextlib
import os
import time
from typing import Any, Callable, Mapping, Sequence

import pandas as pd

from doe.adaptive import AdaptiveDesign, StopDesign, design_settings, batch_rows, design_loop, design_result
from doe.campaign import (WorkerPools, adaptive_meta, check_where, nonneg_int, status_from_store, campaign_folder,
                          execute_pending, open_campaign, prepare_plan)
from doe.campaign_store import CampaignLock, CampaignStore, recorded_design_runs
from doe.factors import Factor
from doe.plan import coded_column
from seedcal.errors import InputError
from seedcal.jsonio import dumps, to_jsonable
from seedcal.provenance import config_hash
from doe.campaign import check_same_campaign, store_rows

__all__ = ["run_adaptive_campaign", "adaptive_state", "stored_settings", "ADAPTIVE_COLUMNS"]

ADAPTIVE_COLUMNS = ("run", "batch", "point_type")   # then the factors [natural], then <free>__coded


def _initial_identity(initial) -> Any:
    """What identifies the initial plan in the stored settings: None (the default Latin
    hypercube) or the hash of the given points."""
    if initial is None:
        return None
    frame = initial.frame if hasattr(initial, "frame") else initial
    if not isinstance(frame, pd.DataFrame):
        return repr(type(initial))
    return {"given": len(frame), "hash": config_hash(to_jsonable(frame.to_dict(orient="list")))}


def _surrogate_config(surrogate, surrogate_config) -> dict:
    cfg = surrogate_config if surrogate_config is not None else getattr(surrogate, "config", None)
    if cfg is None:
        raise InputError("surrogate_config: describe the surrogate (a JSON-able dict, e.g. gp_surrogate's .config) "
                         "so that a resumed campaign can be checked to use the same one")
    return to_jsonable(dict(cfg))


def adaptive_state(directory: str | os.PathLike) -> dict | None:
    """An adaptive campaign's stored settings and state (None for a campaign of a fixed plan)."""
    with CampaignStore.open(directory, readonly=True) as store:
        return adaptive_meta(store.meta)


def stored_settings(directory: str | os.PathLike) -> dict | None:
    """The settings an adaptive campaign in `directory` was started with (None: no adaptive campaign there)."""
    if not CampaignStore.exists(directory):
        return None
    state = adaptive_state(directory)
    return None if state is None else state["settings"]


def run_adaptive_campaign(directory: str | os.PathLike, factors: Sequence[Factor], evaluator: Callable,
                          target: float, surrogate: Callable, *, surrogate_config: Mapping | None = None,
                          response: str | None = None, fixed: Mapping[str, float] | None = None, initial=None,
                          n_initial: int | None = None, batch_size: int = 1, budget: int = 30,
                          tolerance: float = 0.02, seed: int = 0, n_candidates: int = 1024,
                          z: float = 1.959963984540054, min_batches: int = 1, workers: int = 1, dask=None,
                          retry_failed: bool = False,
                          progress: Callable | None = None, callback: Callable | None = None) -> AdaptiveDesign:
    """Run (or resume) an adaptive design toward `target` as a campaign in `directory`.

    Parameters
    ----------
    directory : path
        Campaign folder (created if missing; its parent must exist).
    factors : sequence of Factor
        Numeric factors; their ranges bound the design [natural units].
    evaluator : callable
        ``evaluator(params, seed) -> {response: value}`` (the campaign contract, `doe.campaign`).
    target : float
        Contour level [response units].
    surrogate : callable
        ``surrogate(Z, y) -> model`` (`doe.adaptive`), e.g. ``analysis.stats.gp.gp_surrogate()``.
    surrogate_config : dict, optional
        What identifies the surrogate (stored; compared on resume); default ``surrogate.config``.
    response : str, optional
        The response to design for; default the evaluator's first ``responses`` entry.
    fixed, initial, n_initial, batch_size, budget, tolerance, seed, n_candidates, z, min_batches, callback :
        As in `doe.adaptive.adaptive_design`; `seed` is also the campaign seed (run r gets
        ``run_seed(seed, r)``). An `initial` plan's runs are evaluated as batch 0 (a response
        column in it is refused: the campaign evaluates every run it records).
    workers, dask, retry_failed, progress :
        As in `doe.campaign.run_campaign` (`progress` is reset for each batch).

    Returns
    -------
    AdaptiveDesign, with ``campaign`` filled in. Raises `InputError` for bad input, a folder
    holding another campaign, or a resume with other settings (nothing recorded is changed).
    """
    t0 = time.perf_counter()
    check_where(workers, dask)
    seed = nonneg_int(seed, "seed")
    if not callable(evaluator) or not callable(surrogate):
        raise InputError("evaluator and surrogate must be callables")
    responses = [str(r) for r in (getattr(evaluator, "responses", None) or [])]
    if response is None:
        if not responses:
            raise InputError("response: the evaluator does not say what it returns; name the response")
        response = responses[0]
    elif responses and response not in responses:
        raise InputError(f"response {response!r}: the evaluator returns {', '.join(responses)}")
    st = design_settings(factors, target, response=response, fixed=fixed, initial=initial, n_initial=n_initial,
                   batch_size=batch_size, budget=budget, tolerance=tolerance, seed=seed, n_candidates=n_candidates,
                   z=z, min_batches=min_batches)
    if response in st.start.columns:
        raise InputError(f"initial: the plan has a column {response!r} (the response); an adaptive campaign "
                         f"evaluates every run it records: drop the column")
    settings = {**st.to_config(), "initial": _initial_identity(initial),
                "n_initial": len(st.start), "surrogate": _surrogate_config(surrogate, surrogate_config)}
    names = list(st.names)
    columns = list(ADAPTIVE_COLUMNS) + [f.name for f in st.factors] + [coded_column(n) for n in names]
    directory = campaign_folder(directory)

    with CampaignLock(directory):
        frame = recorded_design_runs(directory, "adaptive", "adaptive", settings, columns)
        if frame is None:
            frame = pd.DataFrame.from_records(batch_rows(st, st.start[names].to_numpy(dtype=float), 0, "initial", 1),
                                              columns=columns)
        inputs = prepare_plan(frame, evaluator, plan_factors=list(st.factors), plan_source="adaptive design")
        meta = {"design": "adaptive", "adaptive": dumps(settings)}
        store, seed_, resumed = open_campaign(directory, inputs, seed, extra_meta=meta, grow=True)
        counts = {"evaluated": 0}
        used: set[int] = set()

        def take(batch, kind, first_run, propose):
            nonlocal frame
            have = frame[frame["batch"].astype(int) == batch]
            if len(have) == 0:   # not recorded yet: choose it, then record it (one transaction) before running it
                new = pd.DataFrame.from_records(batch_rows(st, propose(), batch, kind, first_run), columns=columns)
                frame = pd.concat([frame, new], ignore_index=True)
                grown = prepare_plan(frame, evaluator, plan_factors=list(st.factors), plan_source="adaptive design")
                open_campaign_grow(store, grown, seed_)
                have = new
            runs = [int(r) for r in have["run"]]
            if runs != list(range(first_run, first_run + len(runs))):
                raise InputError(f"{store.path}: batch {batch} holds runs {runs[0]}..{runs[-1]}, the replayed design "
                                 f"expects them from run {first_run}; the store does not belong to these settings")
            used.update(runs)
            c = execute_pending(store, directory, evaluator, inputs.responses, workers=workers, dask=dask,
                                retry_failed=retry_failed, progress=progress, runs=runs, pools=pools)
            counts["evaluated"] += c["evaluated"]
            stored = {r["run"]: r for r in store.runs() if r["run"] in set(runs)}
            bad = [r for r in runs if stored[r]["status"] != "done"]
            if bad:
                first = stored[bad[0]]
                raise StopDesign("failed", f"batch {batch}: {len(bad)} of {len(runs)} runs not done (run {bad[0]}: "
                                           f"{first['status']}{': ' + first['error'] if first['error'] else ''}); "
                                           f"the design cannot go on without them: rerun with retry_failed "
                                           f"(--retry-failed)")
            out = []
            for r in runs:
                rec = stored[r]
                if st.response not in (rec["responses"] or {}):
                    raise StopDesign("failed", f"run {r}: the evaluator returned no response {st.response!r}")
                row = {c: rec["plan_row"][c] for c in columns}
                row["seed"] = rec["seed"]
                row[st.response] = float(rec["responses"][st.response])
                out.append(row)
            return out

        # worker processes start once for all batches (imports, JIT compilation)
        pools = WorkerPools(evaluator, workers) if workers > 1 and dask is None else None
        with store, (pools or contextlib.nullcontext()):
            loop = design_loop(st, surrogate, take, callback)
            extra = []
            unused = sorted(set(int(r) for r in frame["run"]) - used)
            if unused:
                extra.append(f"runs {unused[0]}..{unused[-1]} are recorded but the replayed design stopped before "
                             f"them (the surrogate's fits differ from those that chose them): they are kept in the "
                             f"store and left out here")
            last = loop.history[-1] if loop.history else None
            store.set_meta("adaptive_state", dumps({
                "stopped": loop.stopped, "n_runs": len(loop.rows), "batches": (last or {}).get("batch"),
                "band_fraction": (last or {}).get("band_fraction"), "budget": st.budget,
                "tolerance": st.tolerance, "finished": loop.stopped in ("tolerance", "budget", "unreachable")}))
            status = status_from_store(store, directory)
    campaign = {"directory": str(directory), "evaluator": inputs.spec, "config_hash": inputs.chash, "seed": seed_,
                "resumed": resumed, "done": status.done, "failed": status.failed, "pending": status.pending,
                "wall_s": time.perf_counter() - t0}
    return design_result(st, loop, counts["evaluated"], extra, campaign=campaign)


def open_campaign_grow(store: CampaignStore, inputs, seed: int) -> None:
    """Append the runs of `inputs` that the store does not hold (the plan grew by a batch)."""
    seed, new = check_same_campaign(store, inputs.frame, inputs.params, inputs.chash, inputs.spec, seed, grow=True)
    if new:
        store.append(store_rows(inputs, seed, new), n_runs=len(inputs.frame))
