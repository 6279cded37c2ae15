"""Progress on stderr: of runs across the stages of a job (`RunProgress`) and of one simulation's
simulated time (`SimulationProgress`), with the time elapsed and an ETA.

On a terminal: one bar that is redrawn (``\\r``). Elsewhere (a log file, nohup, a cluster job):
plain lines, at most one per `every_s` seconds, so that a log shows how far the job is and when
it should end (its clock time). The ETA is extrapolated from this process's own rate, so that a
resumed job's is not skewed by the work done before it started. `_Reporter` holds that logic
once (terminal or log, throttling, the bar, the ETA and its clock time); the two reporters say
what is counted.

`RunProgress.stage(name)` is the ``progress(stage) -> progress(finished, failed)`` callable of
`analysis.calibration.workflow.calibrate`; `doe.campaign.run_campaign` sets the stage's ``total`` (its runs
to evaluate) when it starts, and an adaptive campaign sets it again for each batch. A stage is
also the ``progress(finished, failed)`` of one campaign (`seedcal run`).

`SimulationProgress` is ``progress(sim_s, done_s, phase)`` of `dem_core.simulate.simulate_drum`:
a bar redrawn at most every 0.5 s on a terminal, else a line every `LOG_EVERY_S` (5 minutes).
"""
from __future__ import annotations

import math
import sys
import time
from typing import Callable, Mapping

__all__ = ["RunProgress", "SimulationProgress", "LOG_EVERY_S"]

LOG_EVERY_S = 300.0    # wall seconds between a simulation's progress lines when not on a terminal


def clock_time(eta_s: float, date: bool = False) -> str:
    """The local clock time `eta_s` seconds from now (``?`` for an unknown ETA); with `date`, the day too."""
    if not math.isfinite(eta_s):
        return "?"
    return time.strftime("%Y-%m-%d %H:%M" if date else "%H:%M", time.localtime(time.time() + eta_s))


class _Reporter:
    """Where and how often progress is written, and the ETA from this process's rate.

    `stream` (default stderr), `tty` (None: whether `stream` is a terminal) decides between a
    redrawn bar and plain lines prefixed with `label`; a bar is redrawn at most every
    `bar_every_s`, a line written at most every `every_s` of `clock` time (a forced report is
    always written); `log_at_start`: a log's first line at the first report, else only once
    `every_s` has passed. The ETA extrapolates the rate since `start` (by default the first
    report's amount done)."""

    def __init__(self, *, label: str, stream=None, tty: bool | None = None, every_s: float,
                 bar_every_s: float = 0.0, log_at_start: bool = True,
                 clock: Callable[[], float] = time.monotonic, width: int = 30):
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        if tty is None:
            isatty = getattr(self.stream, "isatty", None)
            tty = bool(isatty()) if callable(isatty) else False
        self.tty, self.every_s, self.bar_every_s = bool(tty), float(every_s), float(bar_every_s)
        self.clock, self.width = clock, int(width)
        self.t0 = clock()
        self.last = -math.inf if (log_at_start or self.tty) else self.t0
        self.done0 = None

    def start(self, done0: float) -> None:
        """The amount already done when this process started (its rate counts from there)."""
        self.done0 = done0

    def elapsed_s(self) -> float:
        return self.clock() - self.t0

    def due(self, force: bool = False) -> bool:
        """Whether to report now (the throttle); a report that is due resets it."""
        now = self.clock()
        if not force and now - self.last < (self.bar_every_s if self.tty else self.every_s):
            return False
        self.last = now
        return True

    def eta_s(self, done: float, total: float) -> float:
        """Seconds left for `total` at this process's rate so far (nan before any progress)."""
        if self.done0 is None:
            self.done0 = done
        elapsed = self.elapsed_s()
        rate = (done - self.done0) / elapsed if elapsed > 0 else 0.0
        return max(0.0, total - done) / rate if rate > 0 else float("nan")

    def bar(self, frac: float) -> str:
        n = int(self.width * min(max(frac, 0.0), 1.0))
        return f"[{'#' * n}{'.' * (self.width - n)}]"

    def draw(self, frac: float, text: str, end: bool = False) -> None:
        """Redraw the bar (a terminal) with `text`; `end`: the line ends."""
        self.stream.write(f"\r{self.bar(frac)} {text}  " + ("\n" if end else ""))
        self.stream.flush()

    def line(self, text: str) -> None:
        """One plain line (a log)."""
        self.stream.write(f"{self.label}: {text}\n")
        self.stream.flush()

    def end_bar(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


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
    overall : bool
        Name the stage and the overall count in each report (default); False for a job of one
        stage (a campaign: ``3/17 runs, 1 failed, 30 s elapsed, ETA 140 s (12:30)``).
    """

    def __init__(self, expected: Mapping[str, int] | None = None, *, growing=(), label: str = "seedcal",
                 stream=None, tty: bool | None = None, every_s: float = 10.0,
                 clock: Callable[[], float] = time.monotonic, overall: bool = True):
        self.expected = {str(k): int(v) for k, v in (expected or {}).items()}
        self.growing = set(growing)
        self.show_overall = bool(overall)
        self._out = _Reporter(label=label, stream=stream, tty=tty, every_s=every_s, clock=clock)
        self._out.start(0)     # the stages count this process's runs only
        self.stages: dict[str, _Stage] = {}

    @property
    def tty(self) -> bool:
        return self._out.tty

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
        return self._out.eta_s(*self.overall())

    def line(self, st: _Stage) -> str:
        done, total = self.overall()
        elapsed = self._out.elapsed_s()
        eta = self.eta_s()
        failed = f", {st.failed} failed" if st.failed else ""
        known = math.isfinite(eta) and done < total
        if not self.show_overall:
            when = f", ETA {eta:.0f} s ({clock_time(eta)})" if known else ""
            return f"{st.done}/{st.total} runs{failed}, {elapsed:.0f} s elapsed{when}"
        when = f", overall ETA {eta:.0f} s ({clock_time(eta)})" if known else ""
        return (f"{st.name} {st.done}/{st.total} runs{failed}, overall {done}/{total} runs, "
                f"{elapsed:.0f} s elapsed{when}")

    def _report(self, st: _Stage) -> None:
        end_of_stage = st.finished >= st.total - st.base
        out = self._out
        if not out.due(force=end_of_stage):
            return
        if out.tty:
            done, total = self.overall()
            out.draw(done / total if total else 1.0, self.line(st), end=end_of_stage)
        else:
            out.line(self.line(st))


class SimulationProgress:
    """Simulated time of one simulation run, on `stream` (stderr): ``progress(sim_s, done_s,
    phase)`` with the time shown `sim_s` and the time done `done_s` of `total_s` [s].

    On a terminal (`tty`, default: whether `stream` is one) a one-line bar, redrawn at most
    every `bar_every_s` of wall time; else (a run whose stderr is a file: a long run in the
    background) one plain line every `every_s` of wall time, the first after one interval,
    with the ETA's date and clock time. The ETA is extrapolated from this process's own rate,
    so that a resumed run's is not skewed by the simulated time done before it started.
    `enabled` False: nothing is written. `clock`: a monotonic clock [s] (a test passes its own).
    """

    def __init__(self, total_s: float, *, enabled: bool = True, label: str = "seedcal simulate", stream=None,
                 tty: bool | None = None, every_s: float = LOG_EVERY_S, bar_every_s: float = 0.5,
                 clock: Callable[[], float] = time.perf_counter):
        self.total = total_s
        self.enabled = bool(enabled)
        self._out = _Reporter(label=label, stream=stream, tty=tty, every_s=every_s, bar_every_s=bar_every_s,
                              log_at_start=False, clock=clock)

    @property
    def tty(self) -> bool:
        return self._out.tty

    def __call__(self, sim_s: float, done_s: float, phase: str, force: bool = False) -> None:
        if not self.enabled:
            return
        out = self._out
        if out.done0 is None:
            out.start(done_s)       # the rate counts from this process's first report
        if not out.due(force):
            return
        frac = min(1.0, done_s / self.total) if self.total > 0 else 1.0
        el = out.elapsed_s()
        eta = out.eta_s(done_s, self.total)
        if out.tty:
            out.draw(frac, f"{phase:8s} t = {sim_s:7.3f} s of {self.total:.3g} s, {el:6.0f} s elapsed, "
                           f"ETA {eta:6.0f} s")
        else:
            out.line(f"{phase} t = {sim_s:.4g} s of {self.total:.4g} s ({100 * frac:.1f} %), {el:.0f} s "
                     f"elapsed, ETA {eta:.0f} s ({clock_time(eta, date=True)})")

    def close(self) -> None:
        """End the bar's line (a terminal)."""
        if self.enabled:
            self._out.end_bar()
