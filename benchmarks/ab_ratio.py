"""Paired ratios (new over old) from the output of benchmarks/bench_ab.sh run with a benchmark
that prints JSON lines (bench_engine.py --json): per case, the median, range and geometric mean
with a 95 % interval (t on the log ratios) of one rate, paired by round.

    python benchmarks/ab_ratio.py benchmarks/results/period_one_type_ab_2core.txt [--key sphere_steps_per_cpu_s]
"""
from __future__ import annotations

import argparse
import collections
import json
import math
import statistics

from scipy import stats

CASE = ("shape", "n_spheres", "threads", "periodic")


def ratios(lines, key):
    """{case: [new/old per round]} from bench_ab.sh's 'SIDE ROUND {json}' lines."""
    rate = collections.defaultdict(dict)
    for line in lines:
        parts = line.split(" ", 2)
        if len(parts) < 3 or parts[0] not in ("old", "new") or not parts[2].startswith("{"):
            continue
        row = json.loads(parts[2])
        rate[(tuple(row.get(c) for c in CASE), parts[1])][parts[0]] = row[key]
    out = collections.defaultdict(list)
    for (case, _), v in sorted(rate.items()):
        if "old" in v and "new" in v:
            out[case].append(v["new"] / v["old"])
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file")
    ap.add_argument("--key", default="sphere_steps_per_cpu_s")
    a = ap.parse_args(argv)
    with open(a.file) as f:
        by = ratios(f, a.key)
    print(f"{a.key}, new / old, paired by round")
    for case, r in by.items():
        logs = [math.log(x) for x in r]
        m = statistics.mean(logs)
        half = stats.t.ppf(0.975, len(logs) - 1) * statistics.stdev(logs) / math.sqrt(len(logs)) if len(logs) > 1 else math.nan
        label = ", ".join(f"{c}={v}" for c, v in zip(CASE, case))
        print(f"{label}: {len(r)} rounds, median {statistics.median(r):.3f} (range {min(r):.3f}-{max(r):.3f}), "
              f"geometric mean {math.exp(m):.3f} (95 % {math.exp(m - half):.3f}-{math.exp(m + half):.3f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
