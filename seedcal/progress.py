"""Progress of runs across the stages of a job, on stderr, with an overall count and ETA.

On a terminal: one bar that is redrawn (``\\r``). Elsewhere (a log file, nohup, a cluster job):
plain lines, at most one per `every_s` seconds and one at the end of each stage, so that a log
shows how far the job is and when it should end. The ETA is extrapolated from the runs this
process has finished, so that a resumed job's is not skewed by the runs done before it.

`RunProgress.stage(name)` is the ``progress(stage) -> progress(finished, failed)`` callable of
`analysis.calibration.workflow.calibrate`; `doe.campaign.run_campaign` sets the stage's ``total`` (its runs
to evaluate) when it starts, and an adaptive campaign sets it again for each batch.
"""
from __future__ import annotations

import math
import sys
import time
from typing import Callable, Mapping

__all__ = ["RunProgress"]


def _clock_time(eta_s: float) -> str:
    return time.strftime("%H:%M", time.localtime(time.time() + eta_s))


class _Stage:
    """``progress(finished, failed)`` of one stage; ``total`` is set by the campaign."""

    def __init__(self, owner: "RunProgress", name: str):
        self.owner, self.name = owner, name
        self._total = None
        self.base = 0          # runs finished in earlier batches of this stage
        self.finished = 0      # runs finished in the current batch
        self.failed = 0

    @property
    def done(self) -> int:
        return self.base + self.finished

    @property
    def total(self) -> int:
        return self._total or 0

    @total.setter
    def total(self, value: int) -> None:
        self.base += self.finished     # a new batch of the same stage
        self.finished = 0
        self._total = self.base + int(value)
        est = self.owner.expected.get(self.name)
        grows = self.name in self.owner.growing
        # a fixed plan's own count replaces the estimate; an adaptive design may still add batches
        self.owner.expected[self.name] = max(est or 0, self._total) if grows else self._total

    def __call__(self, finished: int, failed: int) -> None:
        self.finished, self.failed = int(finished), int(failed)
        self.owner._report(self)


class RunProgress:
    """Runs finished over all stages of a job, with the overall ETA, on `stream` (stderr).

    Parameters
    ----------
    expected : {stage: runs}, optional
        Runs each stage is expected to evaluate, in order (an estimate until the stage starts
        and its campaign says how many it has to do). Stages not named count when they start.
    growing : set of str, optional
        Stages whose count may grow batch by batch (an adaptive design): their estimate is a
        floor, not replaced by the first batch's count.
    label : str
        Prefix of each line (the command).
    tty : bool, optional
        Draw a bar (default: when `stream` is a terminal); else print lines.
    every_s : float
        Least wall time between two lines when not on a terminal [s] (stage ends always print).
    clock : callable
        Monotonic clock [s] (a test passes its own).
    """

    def __init__(self, expected: Mapping[str, int] | None = None, *, growing=(), label: str = "seedcal",
                 stream=None, tty: bool | None = None, every_s: float = 10.0,
                 clock: Callable[[], float] = time.monotonic):
        self.expected = {str(k): int(v) for k, v in (expected or {}).items()}
        self.growing = set(growing)
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        if tty is None:
            isatty = getattr(self.stream, "isatty", None)
            tty = bool(isatty()) if callable(isatty) else False
        self.tty, self.every_s, self.clock = tty, float(every_s), clock
        self.t0 = clock()
        self.last_line = -math.inf
        self.stages: dict[str, _Stage] = {}

    def stage(self, name: str) -> _Stage:
        """The progress callable of stage `name` (one per stage; a repeated name goes on counting)."""
        name = str(name)
        if name not in self.stages:
            self.stages[name] = _Stage(self, name)
            self.expected.setdefault(name, 0)
        return self.stages[name]

    __call__ = stage   # ``progress(stage)`` as calibrate calls it

    def overall(self) -> tuple[int, int]:
        """(runs finished, runs expected) over all stages, in this process."""
        done = sum(s.done for s in self.stages.values())
        total = sum(max(n, self.stages[k].done if k in self.stages else 0) for k, n in self.expected.items())
        return done, total

    def eta_s(self) -> float:
        """Seconds left for the whole job at this process's pace so far (nan before the first run)."""
        done, total = self.overall()
        elapsed = self.clock() - self.t0
        return elapsed / done * max(total - done, 0) if done else float("nan")

    def line(self, st: _Stage) -> str:
        done, total = self.overall()
        elapsed = self.clock() - self.t0
        eta = self.eta_s()
        failed = f", {st.failed} failed" if st.failed else ""
        when = (f", overall ETA {eta:.0f} s ({_clock_time(eta)})" if math.isfinite(eta) and done < total
                else "")
        return (f"{st.name} {st.done}/{st.total} runs{failed}, overall {done}/{total} runs, "
                f"{elapsed:.0f} s elapsed{when}")

    def _report(self, st: _Stage) -> None:
        end_of_stage = st.finished >= st.total - st.base
        if self.tty:
            done, total = self.overall()
            frac = done / total if total else 1.0
            n = int(round(30 * min(frac, 1.0)))
            self.stream.write(f"\r[{'#' * n}{'.' * (30 - n)}] {self.line(st)}  ")
            if end_of_stage:
                self.stream.write("\n")
        else:
            now = self.clock()
            if not end_of_stage and now - self.last_line < self.every_s:
                return
            self.last_line = now
            self.stream.write(f"{self.label}: {self.line(st)}\n")
        self.stream.flush()
