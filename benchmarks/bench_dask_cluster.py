"""Benchmark (not a test): a campaign's wall time on local workers and on Dask clusters, 1 and 2 workers.

The evaluator is the synthetic drum law with ``spin_s=S`` (each run spends S CPU seconds in a
busy loop: a cheap stand-in for a simulation); the plan has `--runs` runs. Ways to run it:

- ``local``: `doe.campaign`'s own worker processes (``--workers N``);
- ``localcluster``: a `distributed.LocalCluster` of N single-threaded worker processes;
- ``processes``: a scheduler and N workers started as separate processes with the `dask`
  command line (``dask scheduler --scheduler-file F``, ``dask worker --scheduler-file F
  --nthreads 1``), as on several machines; the campaign connects with ``--dask ADDRESS``.

Reported: the campaign's wall time (connection and scattering the evaluator included), the
start-up time of the cluster (its processes, and one warm-up run per worker that pays the
workers' imports: a cluster serving several campaigns pays them once), and the speed-up over
one worker. The local workers start with each campaign, so their wall time includes that.

    .venv/bin/python benchmarks/bench_dask_cluster.py [--runs 8] [--spin-s 2] [--workers 1 2]
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(1, str(ROOT))

from machine_info import describe  # noqa: E402

from analysis.evaluators.registry import make_evaluator  # noqa: E402
from doe.campaign import campaign_results, run_campaign  # noqa: E402

KEYS = ("pairs.seed-304.rolling_friction", "pairs.seed-seed.static_friction", "pairs.seed-seed.rolling_friction")


def _plan(n, names=KEYS):
    return pd.DataFrame({"run": range(1, n + 1), names[0]: [0.01 + 0.02 * i / max(n - 1, 1) for i in range(n)],
                         names[1]: 0.4, names[2]: 0.02})


def _dask_cli():
    exe = Path(sys.executable).with_name("dask")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "distributed.cli.dask_spec"]


def _processes(n, tmp):
    """Start `dask scheduler` and n `dask worker` processes; returns (address, procs, start_s)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""),
               NUMBA_NUM_THREADS="1", OMP_NUM_THREADS="1")
    sf = Path(tmp) / "scheduler.json"
    t0 = time.perf_counter()
    procs = [subprocess.Popen(_dask_cli() + ["scheduler", "--scheduler-file", str(sf), "--no-dashboard",
                                             "--port", "0"], env=env, cwd=tmp, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)]
    while not sf.exists():
        time.sleep(0.1)
    time.sleep(0.3)
    address = json.loads(sf.read_text())["address"]
    for _ in range(n):
        procs.append(subprocess.Popen(_dask_cli() + ["worker", "--scheduler-file", str(sf), "--nthreads", "1",
                                                     "--no-dashboard"], env=env, cwd=tmp,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
    import distributed
    with distributed.Client(address, timeout=60) as c:
        c.wait_for_workers(n, timeout=120)
    return address, procs, time.perf_counter() - t0


def _warm(plan, d, n, address, quick):
    """One quick run per worker first (the same evaluator, without its delay or spin): the
    workers' imports are paid before the timing (a cluster serving several campaigns pays them once)."""
    run_campaign(plan.iloc[:n].copy(), d, quick, seed=0, dask=address)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--spin-s", type=float, default=2.0)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--ways", nargs="+", default=["local", "localcluster", "processes"])
    ap.add_argument("--sleep", action="store_true",
                    help="runs that sleep --spin-s seconds instead of computing (the study's surface with "
                         "delay=S): parallelism without competing for this machine's cores")
    args = ap.parse_args(argv)
    import distributed

    if args.sleep:   # Table 9's quadratic as a surface evaluator that sleeps per run
        from analysis.stats.surface import SurfaceEvaluator
        from analysis.reproduce import study_factors
        from analysis.stats.rsm import fit_response_surface
        from seedcal import data
        fit = fit_response_surface(data.load_table("table9_bbd_angles"), "angle_deg", study_factors(),
                                   model="quadratic")
        ev = SurfaceEvaluator(fit.to_dict(), noise_sd=0.3, delay_s=args.spin_s, source="table9")
        quick = SurfaceEvaluator(fit.to_dict(), noise_sd=0.3, source="table9")
    else:
        ev = make_evaluator(f"synthetic,noise=0.3,spin_s={args.spin_s}")
        quick = make_evaluator("synthetic,noise=0.3")
    plan = _plan(args.runs, ("E", "F", "G") if args.sleep else KEYS)
    rows, reference = [], None
    with tempfile.TemporaryDirectory() as tmp:
        for way in args.ways:
            for n in args.workers:
                d = Path(tmp) / f"{way}-{n}"
                start = 0.0
                if way == "local":
                    t0 = time.perf_counter()
                    run_campaign(plan, d, ev, seed=1, workers=n)
                    wall = time.perf_counter() - t0
                elif way == "localcluster":
                    t0 = time.perf_counter()
                    with distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                                  dashboard_address=None, silence_logs=50) as cluster:
                        _warm(plan, Path(tmp) / f"warm-{way}-{n}", n, cluster.scheduler_address, quick)
                        start = time.perf_counter() - t0
                        t1 = time.perf_counter()
                        run_campaign(plan, d, ev, seed=1, dask=cluster.scheduler_address)
                        wall = time.perf_counter() - t1
                else:
                    sub = Path(tmp) / f"cluster-{n}"
                    sub.mkdir()
                    t0 = time.perf_counter()
                    address, procs, _ = _processes(n, sub)
                    try:
                        _warm(plan, Path(tmp) / f"warm-{way}-{n}", n, address, quick)
                        start = time.perf_counter() - t0
                        t1 = time.perf_counter()
                        run_campaign(plan, d, ev, seed=1, dask=address)
                        wall = time.perf_counter() - t1
                    finally:
                        for p in reversed(procs):
                            p.terminate()
                        for p in procs:
                            p.wait(timeout=30)
                frame = campaign_results(d).frame
                if reference is None:
                    reference = frame
                same = frame.equals(reference)
                rows.append({"way": way, "workers": n, "runs": args.runs, "wall_s": wall, "start_s": start,
                             "ideal_s": args.runs * args.spin_s / n, "same_results": same})
                shutil.rmtree(d, ignore_errors=True)
                print(f"{way} x{n}: {wall:.2f} s", file=sys.stderr)
    table = pd.DataFrame(rows)
    one = table[table["workers"] == 1].set_index("way")["wall_s"]
    table["speedup_vs_1"] = [one.get(w, float("nan")) / v for w, v in zip(table["way"], table["wall_s"])]
    print(describe())
    what = (f"surface (the study's), delay={args.spin_s} (each run sleeps {args.spin_s:g} s)" if args.sleep else
            f"synthetic,spin_s={args.spin_s} (each {args.spin_s:g} CPU s)")
    print(f"campaign: {args.runs} runs of {what}; ideal = runs x {args.spin_s:g} s / workers")
    print(table.to_string(index=False, float_format=lambda v: f"{v:.2f}"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
