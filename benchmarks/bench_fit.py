"""Benchmark (not a test): fit + ANOVA + fit statistics of the study's 17-run Box-Behnken design.

Goal (issue 3): under 50 ms per fit. Baseline measured in the same run: a bare numpy lstsq of
the same 17 x 10 model matrix, so the ratio says what the statistics, the coding and the results
object cost on top of the least-squares solve.

    .venv/bin/python benchmarks/bench_fit.py [--repeat N]
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np

from machine_info import describe


def timed(fn, repeat: int) -> list[float]:
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=200)
    args = ap.parse_args(argv)

    from analysis.stats.rsm import fit_response_surface
    from doe.factors import Factor
    from seedcal.data import load_table

    data = load_table("table9_bbd_angles")
    factors = [Factor("E", 0.01, 0.03), Factor("F", 0.3, 0.5), Factor("G", 0.01, 0.03)]

    def full():
        fit = fit_response_surface(data, "angle_deg", factors, model="quadratic")
        return fit.anova, fit.fit_statistics

    first = timed(full, 1)[0]  # includes lazy imports inside statsmodels
    fit = fit_response_surface(data, "angle_deg", factors)
    X, y = fit.X, fit.y

    def bare():
        return np.linalg.lstsq(X, y, rcond=None)

    t_full = timed(full, args.repeat)
    t_bare = timed(bare, args.repeat * 10)
    med_full, med_bare = statistics.median(t_full), statistics.median(t_bare)
    print(f"command: {sys.executable} {' '.join(sys.argv)}")
    print(f"machine: {describe()}")
    print(f"fit + ANOVA + fit statistics, 17 runs x 10 terms: median {med_full * 1e3:.2f} ms "
          f"(min {min(t_full) * 1e3:.2f}, max {max(t_full) * 1e3:.2f}, n = {args.repeat}; first call {first * 1e3:.1f} ms)")
    print(f"baseline numpy lstsq of the same model matrix:  median {med_bare * 1e6:.1f} us (n = {args.repeat * 10})")
    print(f"ratio full / baseline: {med_full / med_bare:.0f}x; goal < 50 ms: {'met' if med_full < 0.05 else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
