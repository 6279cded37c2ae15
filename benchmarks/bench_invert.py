"""Benchmark (not a test): inversion of the study's surface with its whole solution set.

Goal (issue 3): under 1 s for the inversion with its solution set. Case: the full quadratic of
Table 9 (17 runs), G fixed at 0.01, target 38.6 deg: multi-start desirability search (32
starts), the contour on a 201 x 201 grid refined onto the level set, CI/PI of the solutions, the
PI and target-spread bands on the grid. Also timed: the same with three free factors (sampled
set on a 41^3 grid) and a joint inversion of two responses.

    .venv/bin/python benchmarks/bench_invert.py [--repeat N]
"""
from __future__ import annotations

import argparse
import statistics
import time

from machine_info import describe


def timed(fn, repeat):
    fn()  # warm-up (imports, caches)
    out = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return statistics.median(out), min(out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)

    from analysis.stats.inversion import invert
    from analysis.stats.rsm import fit_response_surface
    from doe.factors import Factor
    from seedcal.data import load_table

    d = load_table("table9_bbd_angles")
    fs = [Factor("E", 0.01, 0.03), Factor("F", 0.3, 0.5), Factor("G", 0.01, 0.03)]
    fit = fit_response_surface(d, "angle_deg", fs)
    d2 = d.assign(angle_b=d["angle_deg"] + 2.0 * (d["E"] - 0.02) / 0.01 - 1.5 * (d["G"] - 0.02) / 0.01)
    fit_b = fit_response_surface(d2, "angle_b", fs)
    cases = {
        "2 free (G = 0.01), contour + bands": lambda: invert(fit, 38.6, fixed={"G": 0.01}, target_sd=0.5),
        "3 free, sampled set + bands": lambda: invert(fit, 38.6),
        "joint, 2 responses, 3 free": lambda: invert([fit, fit_b], [42.0, 42.0]),
    }
    print(f"bench_invert, median/min of {args.repeat}; machine: {describe()}")
    for name, fn in cases.items():
        med, best = timed(fn, args.repeat)
        flag = "" if med < 1.0 else "  (over the 1 s goal)"
        print(f"  {name:<38} median {med * 1000:8.1f} ms   min {best * 1000:8.1f} ms{flag}")


if __name__ == "__main__":
    main()
