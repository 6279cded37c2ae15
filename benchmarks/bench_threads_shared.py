"""Benchmark: two Numba threads on an idle and on a shared machine, by libgomp's wait policy.

Numba's OpenMP layer (dem_core's first choice) leaves libgomp's default: a thread that reaches
the end of a parallel region spins for a while before it sleeps. On idle cores that is the
fastest; when another process holds a core, the spinning thread takes turns with it and with
its partner. ``OMP_WAIT_POLICY=PASSIVE`` makes it sleep at once. This measures both, with and
without ``--busy`` CPU-bound processes beside the run, on one case of
`bench_liggghts_drum` (filled, settled and spun up once, then the same bed for every timing).

Each timing is a fresh process (libgomp reads the variable when it starts), alternating
between the settings, ``--repeats`` rounds; printed: us per step of `Engine.run` over
``--steps`` steps, every round, and the best and the median, with one thread as the baseline of
the same round.

Usage::

    .venv/bin/python benchmarks/bench_threads_shared.py --case a --busy 0 1 --repeats 3
"""
from __future__ import annotations

import argparse
import os
import pickle
import statistics
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from machine_info import describe  # noqa: E402

POLICIES = {"default": None, "passive": "PASSIVE"}


def _time_saved(path, threads, steps):
    """us per step of `steps` steps of the pickled engine at `path` on `threads` threads."""
    from dataclasses import replace
    import numba
    with open(path, "rb") as f:
        eng = pickle.load(f)
    numba.set_num_threads(threads)
    eng.config = replace(eng.config, threads=threads)
    eng.run(20)   # the thread pool started, first touches done
    t0 = time.perf_counter()
    eng.run(steps)
    return 1e6 * (time.perf_counter() - t0) / steps


def _timed(path, threads, steps, policy):
    env = dict(os.environ)
    env.pop("OMP_WAIT_POLICY", None)
    if POLICIES[policy]:
        env["OMP_WAIT_POLICY"] = POLICIES[policy]
    out = subprocess.run([sys.executable, os.path.abspath(__file__), "--_time", path, str(threads), str(steps)],
                         env=env, capture_output=True, text=True, timeout=1800)
    if out.returncode != 0:
        raise RuntimeError("timing failed:\n" + out.stderr[-2000:])
    return float(out.stdout.strip().splitlines()[-1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="a", help="a case of bench_liggghts_drum.py")
    ap.add_argument("--busy", type=int, nargs="+", default=[0, 1], help="CPU-bound processes beside the run")
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--fill-s", type=float, default=0.25)
    ap.add_argument("--spin-up-s", type=float, default=0.05)
    ap.add_argument("--_time", nargs=3, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args._time:
        print(_time_saved(args._time[0], int(args._time[1]), int(args._time[2])))
        return 0
    import bench_liggghts_drum as B
    print("command:", " ".join([os.path.relpath(sys.executable)] + sys.argv))
    print("machine:", describe())
    cfg = B.case_config(args.case, args.fill_s, args.spin_up_s)
    eng, _, fill_s = B.filled_engine(B.config_sets(cfg))
    print(f"case {args.case}: {eng.state.n_spheres} spheres, {eng.state.n_bodies} bodies, filled in {fill_s:.0f} s; "
          f"us per step over {args.steps} steps")
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "engine.pkl")
        with open(path, "wb") as f:
            pickle.dump(eng, f)
        for busy in args.busy:
            hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(busy)]
            try:
                got = {("1 thread", "default"): [], **{("2 threads", p): [] for p in POLICIES}}
                for r in range(args.repeats):
                    got[("1 thread", "default")].append(_timed(path, 1, args.steps, "default"))
                    for p in POLICIES:
                        got[("2 threads", p)].append(_timed(path, 2, args.steps, p))
                    print(f"busy {busy} round {r + 1}: " + ", ".join(f"{t} {p} {v[-1]:.0f}" for (t, p), v in got.items()),
                          flush=True)
            finally:
                for hog in hogs:
                    hog.kill()
            for (t, p), v in got.items():
                print(f"busy {busy}: {t:9s} {p:8s} best {min(v):7.0f} median {statistics.median(v):7.0f} us/step"
                      f"  (load {os.getloadavg()[0]:.1f})", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
