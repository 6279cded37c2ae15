"""Campaigns: a plan run through an evaluator, crash-safe, resumable, in parallel.

An *evaluator* is any callable ``evaluator(params, seed) -> {response: value}``: `params` maps
the evaluator's parameter names to a run's values (floats for numeric factors, level labels for
categorical ones), `seed` is the run's own random seed, and the result maps response names to
finite floats. It may carry these attributes (all optional):

- ``parameters``: the names it needs from the plan (default: every factor column of the plan);
- ``parameter_kinds``: ``{name: "numeric" | "categorical"}``;
- ``responses``: the names it returns (checked on every run);
- ``spec``: the text that rebuilds it (recorded in the store);
- ``config``: a JSON-able description whose hash identifies it (a campaign is resumed only
  with an evaluator of the same hash);
- ``uses_run_dir``: when true it is called as ``evaluator(params, seed, run_dir=PATH)`` with an
  empty folder ``DIR/runs/run-NNNNN`` for the run's files (series, snapshots); a run's files
  count only once the run is committed, and a re-run starts from an empty folder. With Dask,
  PATH is on the client's disk: workers on other machines need it on a shared file system;
- ``resume_files``: with ``uses_run_dir``, names of files in that folder from which the
  evaluator itself resumes an attempt that was killed, with the uninterrupted run's result
  bit for bit (the DEM drum's checkpoint): a pending run's folder keeps them, and only them.

It must be picklable when ``workers > 1`` (it is sent once to each worker process).

Guarantees (DESIGN.md, issue 6): one row per run in the SQLite store (`doe.campaign_store`);
a run is committed only when complete, in its own transaction, by this (client) process only;
after a ``kill -9`` at any moment, running the campaign again evaluates only the runs not yet
committed, so no finished run is repeated or lost and none is recorded twice; the per-run seed
depends only on the campaign seed and the run number (`run_seed`), so a resumed campaign gives
bitwise the results of an uninterrupted one; a second concurrent campaign on the same folder
is refused; failed runs keep their error and are re-run only when asked (``retry_failed``).

`doe` knows nothing of the DEM or of fitted surfaces: evaluators come from the caller
(`analysis.evaluators.registry.make_evaluator` builds them from a spec).
"""
from __future__ import annotations

import concurrent.futures as cf
import math
import multiprocessing
import os
import shutil
import sqlite3
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np
import pandas as pd

from doe.campaign_store import CampaignLock, CampaignStore, store_path
from doe.plan import META_COLUMNS, read_table, sidecar_path
from seedcal import __version__
from seedcal.atomic import atomic_path, check_writable
from seedcal.errors import InputError
from seedcal.jsonio import dumps, to_jsonable
from seedcal.provenance import config_hash, stamp
from seedcal.results import SummaryMixin
from doe.plan import Plan
from doe.factors import Factor

__all__ = ["run_seed", "run_dir_of", "read_plan_table", "run_campaign", "campaign_status", "campaign_results",
           "CampaignRun", "CampaignStatus", "CampaignResults", "PlanInputs", "prepare_plan",
           "campaign_folder", "open_campaign", "execute_pending", "WorkerPools"]

DEFAULT_SEED = 0
DASK_CONNECT_TIMEOUT_S = 30   # how long to try reaching a Dask scheduler [s]


# ---------------------------------------------------------------------------------- seeds

def run_seed(campaign_seed: int, run: int) -> int:
    """The seed of run `run` of a campaign seeded `campaign_seed` (a non-negative 63-bit int).

    ``numpy.random.SeedSequence(campaign_seed, spawn_key=(run,))``: the `run`-th child of
    ``SeedSequence(campaign_seed).spawn(...)``, so seeds are independent streams, reproducible,
    and do not depend on how many runs the plan has or in which order they are evaluated.
    63 bits so that it fits SQLite's signed 64-bit INTEGER.
    """
    campaign_seed, run = nonneg_int(campaign_seed, "seed"), nonneg_int(run, "run")
    hi, lo = np.random.SeedSequence(campaign_seed, spawn_key=(run,)).generate_state(2, dtype=np.uint32)
    return ((int(hi) << 32) | int(lo)) >> 1


def nonneg_int(v, what: str) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or int(v) < 0:
        raise InputError(f"{what} must be a non-negative integer, got {v!r}")
    return int(v)


# ---------------------------------------------------------------------------------- plans

def read_plan_table(path: str | os.PathLike) -> tuple[pd.DataFrame, list | None]:
    """A plan CSV (and its ``.factors.json`` sidecar, if any) as ``(frame, factors or None)``.

    Floats are parsed exactly (pandas >= 3 parses round-trip by default; checked in the tests),
    so the values evaluated are those written. A missing ``run`` column is numbered 1..n.
    """
    frame, factors = read_table(path, what="plan file")
    return _check_run_column(frame, str(path)), factors


def _check_run_column(frame: pd.DataFrame, where: str) -> pd.DataFrame:
    if len(frame) == 0:
        raise InputError(f"{where}: the plan has no runs")
    frame = frame.copy()
    if "run" not in frame.columns:
        frame.insert(0, "run", np.arange(1, len(frame) + 1))
        return frame
    runs = pd.to_numeric(frame["run"], errors="coerce")
    for i, (raw, v) in enumerate(zip(frame["run"], runs)):
        if not (np.isfinite(v) and float(v).is_integer() and v >= 1):
            raise InputError(f"{where}, row {i + 1}, column 'run': {raw!r} is not a run number (1, 2, ...)")
    runs = runs.astype(int)
    dup = runs[runs.duplicated()]
    if len(dup):
        i = int(np.flatnonzero(runs.duplicated().to_numpy())[0])
        raise InputError(f"{where}, row {i + 1}, column 'run': run {int(dup.iloc[0])} appears twice")
    frame["run"] = runs
    return frame


def _plan_parameters(frame: pd.DataFrame, factors, evaluator, where: str) -> list[str]:
    wanted = getattr(evaluator, "parameters", None)
    if wanted is None:  # every factor column of the plan
        if factors:
            wanted = [f.name for f in factors]
        else:
            wanted = [c for c in frame.columns if c not in META_COLUMNS and not str(c).endswith("__coded")]
    wanted = [str(w) for w in wanted]
    missing = [w for w in wanted if w not in frame.columns]
    if missing:
        raise InputError(f"{where}: no column for the evaluator's parameter{'s' if len(missing) > 1 else ''} "
                         f"{', '.join(map(repr, missing))} (plan columns: {', '.join(map(str, frame.columns))})")
    if not wanted:
        raise InputError(f"{where}: the plan has no factor columns to evaluate")
    return wanted


def _params_of_row(frame: pd.DataFrame, i: int, names: Sequence[str], kinds: Mapping, where: str) -> dict:
    out = {}
    for name in names:
        raw = frame[name].iloc[i]
        kind = kinds.get(name) or ("numeric" if pd.api.types.is_numeric_dtype(frame[name]) else "categorical")
        if kind == "numeric":
            try:
                v = float(raw)
            except (TypeError, ValueError):
                v = math.nan
            if not math.isfinite(v):
                what = "value missing (empty or NA)" if pd.isna(raw) else f"{str(raw)!r} is not a finite number"
                raise InputError(f"{where}, row {i + 1}, column {name!r}: {what}")
            out[name] = v
        else:
            if pd.isna(raw) or str(raw).strip() == "":
                raise InputError(f"{where}, row {i + 1}, column {name!r}: level missing")
            out[name] = str(raw).strip()
    return out


def _plan_row(frame: pd.DataFrame, i: int) -> dict:
    row = {}
    for c in frame.columns:
        v = frame[c].iloc[i]
        row[str(c)] = None if (not isinstance(v, str) and pd.isna(v)) else to_jsonable(v)
    return row


# ---------------------------------------------------------------------------------- results objects

@dataclass(frozen=True)
class CampaignStatus(SummaryMixin):
    """Where a campaign stands (`campaign_status`, ``seedcal status``).

    Attributes: ``directory``; ``evaluator`` (its spec); ``config_hash``; ``seed`` (campaign
    seed); ``seedcal_version`` (that created the store); ``created_at`` [s since the epoch];
    ``n_runs``; ``done``, ``failed``, ``pending``; ``responses`` (names); ``runs`` (per run:
    run, status, seed, attempts, wall_s [s], error); ``notes``; ``adaptive`` (an adaptive
    campaign's settings and state: stopped, n_runs, batches, band_fraction, finished; None for a
    fixed plan).
    """

    directory: str
    evaluator: str
    config_hash: str
    seed: int
    seedcal_version: str
    created_at: float
    n_runs: int
    done: int
    failed: int
    pending: int
    responses: tuple
    runs: tuple
    notes: tuple = ()
    adaptive: dict | None = None

    @property
    def complete(self) -> bool:
        """Every run recorded so far is done (an adaptive campaign may still add batches: see
        ``adaptive['state']['finished']``)."""
        return self.done == self.n_runs

    def to_frame(self) -> pd.DataFrame:
        return pd.DataFrame(list(self.runs), columns=["run", "status", "seed", "attempts", "wall_s", "error"])

    def to_dict(self) -> dict:
        d = {k: getattr(self, k) for k in ("directory", "evaluator", "config_hash", "seed", "seedcal_version",
                                           "created_at", "n_runs", "done", "failed", "pending")}
        d["complete"] = self.complete
        d["responses"] = list(self.responses)
        d["runs"] = [dict(r) for r in self.runs]
        d["notes"] = list(self.notes)
        d["design"] = "adaptive" if self.adaptive else "plan"
        d["adaptive"] = self.adaptive
        return to_jsonable(d)

    def summary(self) -> str:
        lines = [f"Campaign {self.directory}: {self.done}/{self.n_runs} runs done, {self.failed} failed, "
                 f"{self.pending} pending",
                 f"  evaluator: {self.evaluator} (config {self.config_hash}), campaign seed {self.seed}, "
                 f"created by seedcal {self.seedcal_version}"]
        walls = [r["wall_s"] for r in self.runs if r["status"] == "done" and r["wall_s"] is not None]
        if walls:
            lines.append(f"  run time: {sum(walls):.3g} s in total, {np.mean(walls):.3g} s per run")
        if self.adaptive:
            cfg, state = self.adaptive["settings"], self.adaptive["state"]
            lines.append(f"  adaptive design toward {cfg.get('response')} = {cfg.get('target')}: budget "
                         f"{cfg.get('budget')} runs, batches of {cfg.get('batch_size')}, tolerance {cfg.get('tolerance')}")
            if state is None:
                lines.append("  the design has not finished a pass yet: rerun `seedcal run --design adaptive` to go on")
            else:
                how = ("finished" if state.get("finished") else "interrupted") + f" ({state.get('stopped')})"
                lines.append(f"  {how} after batch {state.get('batches')} with {state.get('n_runs')} runs, band "
                             f"fraction {state.get('band_fraction')}")
        failed = [r for r in self.runs if r["status"] == "failed"]
        for r in failed[:10]:
            lines.append(f"  run {r['run']} failed (attempt {r['attempts']}): {r['error']}")
        if len(failed) > 10:
            lines.append(f"  ... and {len(failed) - 10} more failed runs")
        if failed:
            lines.append("  rerun with --retry-failed to evaluate the failed runs again")
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)

    def _repr_html_(self) -> str:
        import html
        return f"<pre>{html.escape(self.summary())}</pre>" + self.to_frame().to_html(index=False, na_rep="")


@dataclass(frozen=True)
class CampaignRun(SummaryMixin):
    """What one call of `run_campaign` did, and where the campaign stands after it.

    Attributes: ``status`` (`CampaignStatus`); ``evaluated`` (runs evaluated by this call),
    ``skipped_done`` (already committed before), ``retried`` (failed runs re-run),
    ``skipped_failed`` (failed runs left alone), ``resumed`` (the store existed),
    ``wall_s`` [s], ``notes``.
    """

    status: CampaignStatus
    evaluated: int
    skipped_done: int
    retried: int
    skipped_failed: int
    resumed: bool
    wall_s: float
    notes: tuple = ()

    @property
    def complete(self) -> bool:
        return self.status.complete

    def to_frame(self) -> pd.DataFrame:
        return self.status.to_frame()

    def to_dict(self) -> dict:
        d = self.status.to_dict()
        d.pop("runs")
        d.update({"evaluated": self.evaluated, "skipped_done": self.skipped_done, "retried": self.retried,
                  "skipped_failed": self.skipped_failed, "resumed": self.resumed, "wall_s": self.wall_s})
        d["notes"] = list(self.status.notes) + list(self.notes)
        return to_jsonable(d)

    def summary(self) -> str:
        head = (f"{'Resumed' if self.resumed else 'Ran'} campaign: evaluated {self.evaluated} runs in "
                f"{self.wall_s:.3g} s ({self.skipped_done} already done"
                + (f", {self.retried} failed runs retried" if self.retried else "")
                + (f", {self.skipped_failed} failed runs not retried" if self.skipped_failed else "") + ")")
        return head + "\n" + self.status.summary() + "".join(f"\n  note: {n}" for n in self.notes)


# ---------------------------------------------------------------------------------- evaluation

def _evaluate(evaluator: Callable, run: int, params: dict, seed: int, responses: Sequence[str] | None,
              run_dir: str | None = None) -> dict:
    """Evaluate one run and describe the outcome; never raises (errors are the outcome)."""
    started, t0, c0 = time.time(), time.perf_counter(), time.process_time()
    try:
        if run_dir is None:
            out = evaluator(dict(params), int(seed))
        else:
            out = evaluator(dict(params), int(seed), run_dir=run_dir)
        values = _check_responses(out, responses)
        result = {"status": "done", "responses": values, "error": None, "traceback": None}
    except Exception as exc:  # a failed run is recorded, not fatal
        msg = " ".join(str(exc).split()) or type(exc).__name__
        result = {"status": "failed", "responses": None, "error": f"{type(exc).__name__}: {msg}"[:1000],
                  "traceback": traceback.format_exc()[-20000:]}
    result.update(started_at=started, finished_at=time.time(), wall_s=time.perf_counter() - t0,
                  cpu_s=time.process_time() - c0)
    return result


def _check_responses(out: Any, responses: Sequence[str] | None) -> dict:
    if not isinstance(out, Mapping) or not out:
        raise TypeError(f"the evaluator returned {type(out).__name__}, not a dict of responses")
    values = {}
    for k, v in out.items():
        try:
            fv = float(v)
        except (TypeError, ValueError):
            raise ValueError(f"response {k!r} is not a number ({v!r})") from None
        if not math.isfinite(fv):
            raise ValueError(f"response {k!r} is not finite ({fv!r})")
        values[str(k)] = fv
    if responses:
        missing = [r for r in responses if r not in values]
        if missing:
            raise ValueError(f"the evaluator did not return response {missing[0]!r}")
    return values


_WORKER_EVALUATOR = None
_PR_SET_PDEATHSIG = 1   # <linux/prctl.h>


def _die_with_parent(parent: int) -> None:
    """End this worker process when the client `parent` dies, whatever the timing (issue 30).

    A worker whose client was killed (kill -9) would otherwise wait for work forever, holding
    its memory and the caller's stdout. On Linux the kernel sends SIGKILL when the parent
    goes (``prctl(PR_SET_PDEATHSIG)``); the parent's pid is passed in, not read here, so a
    parent that died while this worker started (its pid then already 1 or a subreaper's) is
    seen by the check after the prctl. Elsewhere a thread polls the parent's pid.
    """
    import signal
    import threading
    try:
        import ctypes
        libc = ctypes.CDLL(None, use_errno=True)
        armed = libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
    except (OSError, AttributeError):   # not Linux
        armed = False
    if os.getppid() != parent:   # the parent died before the prctl (or before this worker ran)
        os._exit(0)
    if armed:
        return

    def watch():
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(0)

    threading.Thread(target=watch, daemon=True).start()


def _init_worker(evaluator, parent: int | None = None):
    global _WORKER_EVALUATOR
    _die_with_parent(os.getppid() if parent is None else parent)
    _WORKER_EVALUATOR = evaluator


def _evaluate_in_worker(run, params, seed, responses, run_dir):
    return _evaluate(_WORKER_EVALUATOR, run, params, seed, responses, run_dir)


def _execute(store: CampaignStore, evaluator, todo: list[dict], workers: int, responses, progress,
             pools: "WorkerPools | None" = None) -> None:
    """Evaluate `todo` and commit each outcome as it arrives (the client is the only writer)."""
    finished = failed = 0

    def commit(run, outcome):
        nonlocal finished, failed
        store.record(run, outcome)
        finished += 1
        failed += outcome["status"] == "failed"
        if progress:
            progress(finished, failed)

    if workers == 1:
        for r in todo:
            commit(r["run"], _evaluate(evaluator, r["run"], r["params"], r["seed"], responses, r["run_dir"]))
        return
    queue = list(todo)
    while queue:
        pool = pools.get() if pools is not None else WorkerPools(evaluator, workers).get()
        try:
            in_flight: dict[cf.Future, dict] = {}
            broken = False
            while (queue or in_flight) and not broken:
                while queue and len(in_flight) < 2 * workers:  # bounded: results stream back in order
                    r = queue.pop(0)
                    in_flight[pool.submit(_evaluate_in_worker, r["run"], r["params"], r["seed"], responses,
                                          r["run_dir"])] = r
                done, _ = cf.wait(in_flight, return_when=cf.FIRST_COMPLETED)
                for fut in sorted(done, key=lambda f: in_flight[f]["run"]):
                    if fut.exception() is not None:
                        broken = True   # a worker died (segfault, out of memory): the pool is gone
                        break
                    commit(in_flight.pop(fut)["run"], fut.result())
            if broken:
                # which in-flight run killed its worker is unknown: all of them are recorded as
                # failed (kept for --retry-failed) and a fresh pool takes the rest of the queue
                for r in sorted(in_flight.values(), key=lambda r: r["run"]):
                    commit(r["run"], {"status": "failed", "responses": None, "traceback": None,
                                      "error": "a worker process died while this run was in flight",
                                      "started_at": None, "finished_at": time.time(), "wall_s": None,
                                      "cpu_s": None})
                in_flight.clear()
        except BaseException:
            # interrupted (SIGTERM, Ctrl-C): the runs in flight are abandoned, not awaited (a DEM
            # run takes hours); they stay pending, and a rerun evaluates them (from their checkpoints)
            _kill_workers(pool)
            broken = True
            raise
        finally:
            if pools is None or broken:
                pool.shutdown(wait=True, cancel_futures=True)
                if pools is not None:
                    pools.pool = None


def _kill_workers(pool: cf.ProcessPoolExecutor) -> None:
    # (ProcessPoolExecutor has no public way to stop its workers before Python 3.14)
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        try:
            proc.kill()
        except (OSError, ValueError, AttributeError):   # already gone
            pass


class WorkerPools:
    """A process pool kept across calls of `execute_pending` (an adaptive campaign's batches), so
    that workers start (imports, JIT compilation) once; a broken pool is replaced. Close it
    with `close` (or use it as a context manager)."""

    def __init__(self, evaluator, workers: int):
        self.evaluator, self.workers, self.pool = evaluator, int(workers), None

    def get(self) -> cf.ProcessPoolExecutor:
        if self.pool is None:
            # spawn, not fork: a forked child would inherit the parent's threads (Numba, BLAS) mid-state
            self.pool = cf.ProcessPoolExecutor(max_workers=self.workers, mp_context=multiprocessing.get_context("spawn"),
                                               initializer=_init_worker, initargs=(self.evaluator, os.getpid()))
        return self.pool

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown(wait=True, cancel_futures=True)
            self.pool = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _execute_dask(store: CampaignStore, evaluator, todo: list[dict], dask, responses, progress) -> None:
    """Evaluate `todo` on a Dask distributed cluster; results come back here to be committed.

    `dask` is a scheduler address (``tcp://host:port``) or a ``distributed.Client``. The
    evaluator is scattered once to every worker; each run is one task running the same
    `_evaluate` as local workers, so results are those of a local campaign (given the same
    thread counts inside the evaluator).
    """
    try:
        import distributed
    except ImportError:
        raise InputError("--dask needs the dask[distributed] package (pip install 'seedcal[dask]')") from None
    own = not isinstance(dask, distributed.Client)
    try:
        client = distributed.Client(dask, timeout=DASK_CONNECT_TIMEOUT_S) if own else dask
    except (OSError, TimeoutError, ValueError) as exc:
        raise InputError(f"--dask {dask}: cannot reach the scheduler ({' '.join(str(exc).split())})") from None
    finished = failed = 0
    try:
        ev = client.scatter(evaluator, broadcast=True)
        futures = {client.submit(_evaluate, ev, r["run"], r["params"], r["seed"], responses, r["run_dir"],
                                 pure=False,
                                 key=f"seedcal-run-{r['run']}-{os.getpid()}-{time.time_ns()}"): r for r in todo}
        for fut in distributed.as_completed(futures):
            r = futures[fut]
            # result(), not status: a finished task whose worker dies before the result is
            # gathered goes back to pending and is recomputed elsewhere, and result() waits for that
            try:
                outcome = fut.result()
            except Exception as exc:  # the task itself failed (e.g. its worker was lost too often: KilledWorker)
                outcome = {"status": "failed", "responses": None, "traceback": None,
                           "error": f"{type(exc).__name__}: {' '.join(str(exc).split())}"[:1000],
                           "started_at": None, "finished_at": time.time(), "wall_s": None, "cpu_s": None}
            store.record(r["run"], outcome)
            finished += 1
            failed += outcome["status"] == "failed"
            if progress:
                progress(finished, failed)
    finally:
        if own:
            client.close()


# ---------------------------------------------------------------------------------- the campaign

def run_dir_of(directory: str | os.PathLike, run: int) -> Path:
    """The folder of run `run`'s files (series, snapshots): ``DIR/runs/run-00017``."""
    return Path(directory) / "runs" / f"run-{int(run):05d}"


def _fresh_run_dir(directory, run: int, keep=()) -> str:
    # files left by an attempt that was never committed (killed, failed) are not results:
    # start the run in an empty folder, but for `keep` (the evaluator's resume files of a
    # killed attempt: hours of a big drum)
    d = run_dir_of(directory, run)
    if d.exists():
        for f in d.iterdir():
            if f.name in keep and f.is_file():
                continue
            shutil.rmtree(f) if f.is_dir() and not f.is_symlink() else f.unlink()
    d.mkdir(parents=True, exist_ok=True)
    return str(d)


def _evaluator_identity(evaluator) -> tuple[str, dict, str]:
    spec = str(getattr(evaluator, "spec", None) or getattr(evaluator, "__qualname__", None)
               or type(evaluator).__qualname__)
    config = getattr(evaluator, "config", None)
    if config is None:
        config = {"evaluator": spec}
    return spec, to_jsonable(config), config_hash(config)


def run_campaign(plan, directory: str | os.PathLike, evaluator: Callable, *, workers: int = 1,
                 seed: int | None = None, retry_failed: bool = False, progress: Callable | None = None,
                 plan_factors=None, plan_source: str | None = None, dask=None) -> CampaignRun:
    """Run (or resume) the campaign of `plan` through `evaluator` in folder `directory`.

    Parameters
    ----------
    plan : str, path, `doe.Plan` or DataFrame
        The runs: a plan CSV (with its optional ``.factors.json`` sidecar), a Plan, or a frame
        with a ``run`` column and the evaluator's parameter columns [natural units].
    directory : path
        Campaign folder (created if missing; its parent must exist). Holds ``campaign.sqlite``.
    evaluator : callable
        ``evaluator(params, seed) -> {response: value}`` (see the module docstring).
    workers : int
        1: evaluate in this process; N > 1: N worker processes.
    seed : int, optional
        Campaign seed (default 0 for a new campaign; on resume, the stored one, and a different
        value is refused). Run r gets ``run_seed(seed, r)``.
    retry_failed : bool
        Also re-run runs that failed before (their previous error is overwritten).
    progress : callable, optional
        ``progress(finished, failed)`` after each committed run (e.g. a stage of `seedcal.progress.RunProgress`).
    dask : str or distributed.Client, optional
        Evaluate on a Dask distributed cluster (scheduler address or client) instead of local
        workers; this process still writes the store.

    Returns a `CampaignRun`. Raises `InputError` for bad input, a plan that does not match the
    campaign already in `directory`, an evaluator of another configuration, a corrupt or
    foreign store, or another campaign running on the folder; nothing recorded is changed then.
    """
    t0 = time.perf_counter()
    check_where(workers, dask)
    if seed is not None:
        seed = nonneg_int(seed, "seed")
    inputs = prepare_plan(plan, evaluator, plan_factors, plan_source)
    directory = campaign_folder(directory)
    notes: list[str] = []
    with CampaignLock(directory):
        store, seed, resumed = open_campaign(directory, inputs, seed)
        with store:
            counts = execute_pending(store, directory, evaluator, inputs.responses, workers=workers, dask=dask,
                                     retry_failed=retry_failed, progress=progress)
            if counts["failed"] and not retry_failed:
                notes.append(f"{counts['failed']} runs failed before and were not retried "
                             f"(use retry_failed / --retry-failed)")
            status = status_from_store(store, directory)
    return CampaignRun(status=status, evaluated=counts["evaluated"], skipped_done=counts["done"],
                       retried=counts["failed"] if retry_failed else 0,
                       skipped_failed=0 if retry_failed else counts["failed"], resumed=resumed,
                       wall_s=time.perf_counter() - t0, notes=tuple(notes))


# The pieces of `run_campaign`, shared with the adaptive campaign (`doe.adaptive_campaign`),
# whose plan grows by batches through the same store and the same executor.

@dataclass(frozen=True)
class PlanInputs:
    """A plan checked against an evaluator: what the store records for each run."""

    frame: pd.DataFrame
    factors: list | None
    where: str
    parameters: list
    params: list
    spec: str
    config: dict
    chash: str
    responses: list


def check_where(workers, dask) -> None:
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise InputError(f"workers must be a positive integer, got {workers!r}")
    if dask is not None and workers != 1:
        raise InputError("give either workers (local processes) or dask (a cluster), not both")


def prepare_plan(plan, evaluator, plan_factors=None, plan_source=None) -> PlanInputs:
    """Check `plan` against `evaluator`: its parameters per run, the evaluator's identity."""
    frame, factors, where = _as_frame(plan, plan_factors, plan_source)
    parameters = _plan_parameters(frame, factors, evaluator, where)
    kinds = dict(getattr(evaluator, "parameter_kinds", None) or {})
    params = [_params_of_row(frame, i, parameters, kinds, where) for i in range(len(frame))]
    spec, config, chash = _evaluator_identity(evaluator)
    responses = [str(r) for r in (getattr(evaluator, "responses", None) or [])]
    clash = [r for r in responses if r in frame.columns]
    if clash:   # the export is plan + responses: one name cannot be both
        raise InputError(f"{where}: column {clash[0]!r} has the name of the evaluator's response; "
                         f"drop it from the plan")
    return PlanInputs(frame=frame, factors=factors, where=where, parameters=parameters, params=params, spec=spec,
                      config=config, chash=chash, responses=responses)


def campaign_folder(directory) -> Path:
    """The campaign folder, created if missing (its parent must exist)."""
    directory = Path(directory)
    if not directory.exists():
        if not directory.parent.is_dir():
            raise InputError(f"--dir {directory}: its parent folder does not exist")
        try:
            directory.mkdir()
        except FileExistsError:   # made meanwhile (another run starting): the lock decides
            pass
        except OSError as exc:   # a read-only folder or file system, no permission, a full disk
            raise InputError(f"--dir {directory}: cannot create the campaign folder ({exc.strerror})") from None
    elif not directory.is_dir():
        raise InputError(f"--dir {directory}: not a folder")
    return directory


def store_rows(inputs: PlanInputs, seed: int, indices) -> list[dict]:
    frame = inputs.frame
    return [{"run": int(frame["run"].iloc[i]), "plan_row": _plan_row(frame, i), "params": inputs.params[i],
             "seed": run_seed(seed, int(frame["run"].iloc[i])), "config_hash": inputs.chash} for i in indices]


def open_campaign(directory: Path, inputs: PlanInputs, seed: int | None, *, extra_meta: Mapping | None = None,
                  grow: bool = False) -> tuple[CampaignStore, int, bool]:
    """Open the campaign of `inputs` in `directory` (the caller holds its `CampaignLock`), or create it.

    On resume the stored runs must be those of the plan (same numbers, same parameters) and
    the evaluator of the same configuration; with ``grow`` the plan may add runs after the
    stored ones (appended pending, `CampaignStore.append`; the stored ones are immutable).
    `extra_meta` is recorded at creation (e.g. an adaptive design's settings). Returns
    ``(store, campaign seed, resumed)``.
    """
    resumed = CampaignStore.exists(directory)
    if resumed:
        store = CampaignStore.open(directory)
        try:
            if store.meta.get("design") == "adaptive" and not grow:
                raise InputError(f"{directory}: this folder holds an adaptive campaign; continue it with "
                                 f"`seedcal run --design adaptive --dir {directory}` and its settings")
            seed, new = check_same_campaign(store, inputs.frame, inputs.params, inputs.chash, inputs.spec, seed,
                                             grow=grow)
            if new:
                store.append(store_rows(inputs, seed, new), n_runs=len(inputs.frame))
        except BaseException:
            store.close()
            raise
        return store, seed, True
    seed = DEFAULT_SEED if seed is None else seed
    meta = {"campaign_seed": seed, "evaluator_spec": inputs.spec, "config_hash": inputs.chash,
            "evaluator_config": dumps(inputs.config), "parameters": dumps(inputs.parameters),
            "responses": dumps(inputs.responses), "plan_columns": dumps([str(c) for c in inputs.frame.columns]),
            "plan_factors": dumps([f.to_dict() for f in inputs.factors] if inputs.factors else None),
            "plan_source": inputs.where, "n_runs": len(inputs.frame), **dict(extra_meta or {})}
    store = CampaignStore.create(directory, meta, store_rows(inputs, seed, range(len(inputs.frame))))
    return store, seed, False


def execute_pending(store: CampaignStore, directory, evaluator, responses, *, workers: int = 1, dask=None,
                    retry_failed: bool = False, progress: Callable | None = None, runs: Sequence[int] | None = None,
                    pools: "WorkerPools | None" = None) -> dict:
    """Evaluate the pending runs of `store` (and the failed ones with `retry_failed`), committing each.

    `runs` limits the work to these run numbers; `pools` keeps the worker processes between
    calls (`WorkerPools`). Returns the counts before this call:
    ``evaluated``, ``done`` (already committed), ``failed`` (failed before).
    """
    wanted = None if runs is None else set(int(r) for r in runs)
    stored = [r for r in store.runs() if wanted is None or r["run"] in wanted]
    done = [r for r in stored if r["status"] == "done"]
    failed = [r for r in stored if r["status"] == "failed"]
    todo = [r for r in stored if r["status"] == "pending"] + (failed if retry_failed else [])
    todo.sort(key=lambda r: r["run"])
    keep = tuple(getattr(evaluator, "resume_files", ()))
    for r in todo:   # a failed run is re-run from the start: its checkpoint could only fail again
        r["run_dir"] = (_fresh_run_dir(directory, r["run"], keep if r["status"] == "pending" else ())
                        if getattr(evaluator, "uses_run_dir", False) else None)
    if progress and hasattr(progress, "total"):
        progress.total = len(todo)
    try:
        if todo and dask is not None:
            _execute_dask(store, evaluator, todo, dask, responses, progress)
        elif todo:
            _execute(store, evaluator, todo, int(workers), responses, progress, pools)
    except sqlite3.OperationalError as exc:   # disk full, I/O error: stop, keep what is committed
        raise InputError(f"{store.path}: cannot record a run ({exc}); the runs already recorded are "
                         f"kept: fix the cause and rerun to resume") from None
    return {"evaluated": len(todo), "done": len(done), "failed": len(failed)}


def _as_frame(plan, plan_factors, plan_source):
    if isinstance(plan, (str, os.PathLike)):
        frame, factors = read_plan_table(plan)
        return frame, factors, plan_source or str(plan)
    if isinstance(plan, Plan):
        return _check_run_column(plan.frame, plan_source or "plan"), list(plan.factors), plan_source or "plan"
    if isinstance(plan, pd.DataFrame):
        return _check_run_column(plan, plan_source or "plan"), plan_factors, plan_source or "plan"
    raise InputError(f"plan must be a CSV path, a Plan or a DataFrame, not {type(plan).__name__}")


def check_same_campaign(store: CampaignStore, frame, params, chash, spec, seed, grow: bool = False
                         ) -> tuple[int, list[int]]:
    """The stored seed, and the plan rows (indices) to append (only with `grow`)."""
    meta = store.meta
    where = str(store.path)
    if meta["config_hash"] != chash:
        raise InputError(f"{where}: this campaign was started with evaluator {meta['evaluator_spec']!r} "
                         f"(config {meta['config_hash']}); {spec!r} has config {chash}: use another --dir")
    stored_seed = int(meta["campaign_seed"])
    if seed is not None and seed != stored_seed:
        raise InputError(f"{where}: this campaign has seed {stored_seed}; --seed {seed} would change its runs: "
                         f"use another --dir")
    stored = {r["run"]: r for r in store.runs()}
    given = {int(frame["run"].iloc[i]): params[i] for i in range(len(frame))}
    new: list[int] = []
    if grow:   # a growing plan keeps every stored run and adds runs numbered after them
        lost = sorted(set(stored) - set(given))
        if lost:
            raise InputError(f"{where}: run {lost[0]} of this campaign is not in the plan; a growing plan keeps "
                             f"every recorded run: use the original settings or another --dir")
        last = max(stored, default=0)
        early = sorted(r for r in set(given) - set(stored) if r < last)
        if early:
            raise InputError(f"{where}: run {early[0]} is new but numbered before the campaign's last run {last}")
        new = [i for i in range(len(frame)) if int(frame["run"].iloc[i]) not in stored]
    elif set(stored) != set(given):
        extra = sorted(set(given) - set(stored)) or sorted(set(stored) - set(given))
        raise InputError(f"{where}: the plan's runs differ from this campaign's (run {extra[0]} is in only one); "
                         f"use the original plan or another --dir")
    for run, p in given.items():
        if run not in stored:
            continue
        if dumps(p) != dumps(stored[run]["params"]):
            name = next((k for k in p if dumps(p.get(k)) != dumps(stored[run]["params"].get(k))), "?")
            raise InputError(f"{where}: run {run}, column {name!r}: the plan has {p.get(name)!r}, the campaign "
                             f"{stored[run]['params'].get(name)!r}; use the original plan or another --dir")
    return stored_seed, new


def status_from_store(store: CampaignStore, directory) -> CampaignStatus:
    meta, runs = store.meta, store.runs()
    counts = {s: sum(r["status"] == s for r in runs) for s in ("done", "failed", "pending")}
    responses = _json_list(meta.get("responses"))
    if not responses:
        seen: dict[str, None] = {}
        for r in runs:
            for k in (r["responses"] or {}):
                seen[k] = None
        responses = list(seen)
    notes = []
    other = sorted({r["seedcal_version"] for r in runs if r["seedcal_version"]} - {__version__})
    if other:
        notes.append(f"some runs were computed by another seedcal version ({', '.join(other)})")
    return CampaignStatus(
        directory=str(directory), evaluator=meta["evaluator_spec"], config_hash=meta["config_hash"],
        seed=int(meta["campaign_seed"]), seedcal_version=meta["seedcal_version"],
        created_at=float(meta["created_at"]), n_runs=len(runs), done=counts["done"], failed=counts["failed"],
        pending=counts["pending"], responses=tuple(responses),
        runs=tuple({"run": r["run"], "status": r["status"], "seed": r["seed"], "attempts": r["attempts"],
                    "wall_s": r["wall_s"], "error": r["error"]} for r in runs),
        notes=tuple(notes), adaptive=adaptive_meta(meta))


def adaptive_meta(meta) -> dict | None:
    """An adaptive campaign's settings and state from the store's meta (`doe.adaptive_campaign`)."""
    import json
    if meta.get("design") != "adaptive":
        return None
    return {"settings": json.loads(meta.get("adaptive") or "{}"),
            "state": json.loads(meta.get("adaptive_state") or "null")}


def _json_list(text):
    import json
    return list(json.loads(text)) if text and text != "null" else []


def campaign_status(directory: str | os.PathLike) -> CampaignStatus:
    """Progress of the campaign in `directory` (read-only; works while the campaign runs)."""
    with CampaignStore.open(directory, readonly=True) as store:
        return status_from_store(store, directory)


# ---------------------------------------------------------------------------------- export

@dataclass(frozen=True)
class CampaignResults:
    """Plan + responses of a campaign's finished runs, loadable by ``seedcal fit``.

    Attributes: ``frame`` (plan columns in the plan's order, then one column per response,
    finished runs only, in run order); ``factors`` (the plan's sidecar factors, or empty);
    ``omitted`` (run numbers not finished: pending or failed); ``provenance``; ``notes``.
    """

    frame: pd.DataFrame
    factors: tuple
    responses: tuple
    omitted: tuple
    provenance: dict
    notes: tuple = ()

    def to_frame(self) -> pd.DataFrame:
        return self.frame.copy()

    def to_dict(self) -> dict:
        return to_jsonable({"n_runs": len(self.frame) + len(self.omitted), "n_exported": len(self.frame),
                            "responses": list(self.responses), "omitted": list(self.omitted),
                            "provenance": self.provenance, "notes": list(self.notes)})

    def summary(self) -> str:
        s = (f"{len(self.frame)} finished runs with responses {', '.join(self.responses)}"
             + (f"; {len(self.omitted)} runs not finished and left out" if self.omitted else ""))
        return s + "".join(f"\n  note: {n}" for n in self.notes)

    def to_csv(self, path: str | os.PathLike) -> Path:
        """Write the CSV and its ``.factors.json`` sidecar (factors + provenance), atomically."""
        path = check_writable(path)
        side = check_writable(sidecar_path(path))
        sidecar = {"factors": [f.to_dict() for f in self.factors], "design": "campaign",
                   "n_runs": len(self.frame), "responses": list(self.responses), **self.provenance}
        with atomic_path(path) as tmp_csv, atomic_path(side) as tmp_json:
            self.frame.to_csv(tmp_csv, index=False)
            tmp_json.write_text(dumps(sidecar, indent=2) + "\n", encoding="utf-8")
        return path


def campaign_results(directory: str | os.PathLike) -> CampaignResults:
    """The finished runs of the campaign in `directory` as plan + responses."""
    import json

    with CampaignStore.open(directory, readonly=True) as store:
        meta, runs = store.meta, store.runs()
    columns = _json_list(meta.get("plan_columns"))
    status = {r["run"]: r["status"] for r in runs}
    done = [r for r in runs if r["status"] == "done"]
    responses: dict[str, None] = {k: None for k in _json_list(meta.get("responses"))}
    for r in done:
        for k in r["responses"]:
            responses.setdefault(k, None)
    clash = [k for k in responses if k in columns]
    notes = []
    if clash:
        raise InputError(f"{store_path(directory)}: response {clash[0]!r} has the name of a plan column")
    records = [{**{c: r["plan_row"].get(c) for c in columns}, **r["responses"]} for r in done]
    frame = pd.DataFrame.from_records(records, columns=columns + list(responses))
    omitted = tuple(run for run, s in status.items() if s != "done")
    if omitted:
        notes.append(f"{len(omitted)} runs are not finished ({sum(status[r] == 'failed' for r in omitted)} failed) "
                     f"and are not exported")
    raw = meta.get("plan_factors")
    factors = tuple(Factor.from_dict(d) for d in (json.loads(raw) or [])) if raw else ()
    if not factors:
        notes.append("the plan had no .factors.json sidecar: the sidecar written beside the results has no factors")
    prov = stamp(json.loads(meta["evaluator_config"]), int(meta["campaign_seed"]))
    prov["campaign"] = {"directory": str(directory), "evaluator": meta["evaluator_spec"],
                        "config_hash": meta["config_hash"], "plan_source": meta.get("plan_source")}
    return CampaignResults(frame=frame, factors=factors, responses=tuple(responses), omitted=omitted,
                           provenance=prov, notes=tuple(notes))
