"""Argument parsing shared by several `seedcal` subcommands (one place for each rule)."""
from __future__ import annotations

import contextlib
import signal
import threading
from pathlib import Path
from typing import TYPE_CHECKING

from seedcal.errors import InputError

if TYPE_CHECKING:   # doe (pandas, pyDOE3, scipy.stats) is imported where a command runs, not to build the parser
    import pandas as pd


def read_data(path: str) -> tuple[pd.DataFrame, list | None]:
    """A results CSV and the factors of its sidecar (None without one); InputError if unreadable."""
    from doe.plan import read_table
    return read_table(path)


def factor_arguments(frame: pd.DataFrame, specs, sidecar, responses, extra_skip=()) -> tuple[list, list[str]]:
    """Factors for `fit_response_surface` and notes on how they were chosen.

    ``--factor NAME`` (coding from coded columns, the sidecar or the data), ``NAME=LOW:HIGH`` or
    ``NAME=a,b,c`` name the factors: those and no others (the API notes the columns left out).
    Without --factor: the sidecar's factors, else every column that is not a response, a plan
    column (any spelling: Run, Std, Block ...), a coded column or in `extra_skip`, with a note.
    """
    from doe.factors import parse_factor_spec
    from doe.plan import coded_column, factor_candidates
    side = {f.name: f for f in (sidecar or [])}
    if specs:
        given, order = {}, []
        for s in specs:
            name = str(s).strip()
            f = parse_factor_spec(s) if "=" in name else None
            name = f.name if f is not None else name
            if not name:
                raise InputError(f"--factor {s!r}: expected NAME, NAME=LOW:HIGH or NAME=a,b,c")
            if name in given:
                raise InputError(f"--factor {name!r} given twice")
            given[name] = f
            order.append(name)
        missing = [n for n in order if n not in frame.columns and coded_column(n) not in frame.columns]
        if missing:
            raise InputError(f"--factor {missing[0]!r}: no such factor column "
                             f"(columns: {', '.join(map(str, frame.columns))})")
        return [given[n] or side.get(n) or n for n in order], []
    if sidecar:
        return list(sidecar), []
    names = factor_candidates(frame, exclude=[*responses, *extra_skip])
    if not names:
        raise InputError("no factor columns besides the response(s); name them with --factor NAME")
    return names, [f"factors not given: taken as every column other than the response and the plan columns "
                   f"({', '.join(names)}); name the factors with --factor NAME to leave other columns out"]


def model_argument(text: str):
    if text in ("mean", "linear", "2fi", "quadratic", "cubic"):
        return text
    terms = [t.strip() for t in text.split(",") if t.strip()]
    if not terms:
        raise InputError(f"--model {text!r}: give linear, 2fi, quadratic, cubic or a comma-separated term list")
    return terms


def comma_numbers(text, n: int, what: str, cast=float) -> list:
    """``"1,2,3"`` -> ``[1.0, 2.0, 3.0]``, exactly `n` of them; InputError naming the option."""
    try:
        vals = [cast(v) for v in str(text).split(",")]
    except ValueError:
        raise InputError(f"{what}: {text!r} is not {n} comma-separated numbers") from None
    if len(vals) != n:
        raise InputError(f"{what}: {text!r} is not {n} comma-separated numbers")
    return vals


def number_assignments(items, option: str, form: str = "NAME=VALUE") -> dict:
    """``["NAME=VALUE", ...]`` -> {NAME: float} (``--fix``, ``--angle``); InputError naming the option."""
    out = {}
    for item in items or []:
        name, eq, value = item.partition("=")
        if not eq or not name.strip():
            raise InputError(f"{option} {item!r}: expected {form}")
        if name.strip() in out:
            raise InputError(f"{option} {name.strip()!r} given twice")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise InputError(f"{option} {item!r}: {value.strip()!r} is not a number") from None
    return out


def output_folder(text: str, option: str = "--out") -> Path:
    """An output folder that exists or can be created (its parent exists)."""
    out = Path(text)
    if out.exists() and not out.is_dir():
        raise InputError(f"{option} {out}: exists and is not a folder")
    if not out.exists() and not out.parent.is_dir():
        raise InputError(f"{option} {out}: folder {out.parent} does not exist")
    return out


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread (`sigterm_raises`). A KeyboardInterrupt, not an
    Exception, so that no evaluator's error handling records it as a failed run."""


@contextlib.contextmanager
def sigterm_raises():
    """Within: SIGTERM raises `Terminated` in the main thread, so that `finally` blocks run.

    Left to its default action SIGTERM ends the process at once: its worker pool is not shut
    down and multiprocessing's resource tracker warns of leaked semaphores. Outside the main
    thread (which alone may set handlers) nothing changes.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        raise Terminated

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextlib.contextmanager
def no_empty_folder_left(path):
    """Within: if `path` did not exist before and the command fails, remove the folders it left
    there that are empty (bottom up), so that a refused input leaves nothing behind. Files are
    never removed (but a blank campaign lock): a folder holding any is kept whole."""
    path = Path(path)
    existed = path.exists()
    try:
        yield path
    except BaseException:
        if not existed and path.is_dir():
            _remove_empty_tree(path)
        raise


def _remove_empty_tree(path: Path) -> bool:
    """Remove `path` if it holds only (nested) empty folders, or a campaign lock file that never
    saw a store (`doe.campaign_store.blank_lock`); True when it was removed."""
    from doe.campaign_store import blank_lock
    try:
        empty = all(_remove_empty_tree(p) if p.is_dir() and not p.is_symlink() else blank_lock(p)
                    for p in list(path.iterdir()))
        if empty:
            path.rmdir()
        return empty
    except OSError:
        return False
