"""Benchmark: the neighbour-list skin against the cost of a drum step (issue 5, speed).

The skin trades neighbour-list rebuilds (fewer with a larger skin) against pairs in the list
(more with a larger skin: each is visited every step, touching or not). It changes no result:
a pair that is not touching adds nothing to its body's sums, so the trajectory is the same bits
for any skin (tests/test_engine.py::test_results_identical_for_thread_counts_and_neighbour_skins).
This benchmark fills a case of `bench_liggghts_drum.py` once (the same bed, filled, settled and
spun up to full speed), then from that same state runs ``--steps`` steps for each skin (a
multiple of the smallest sphere radius, as `dem_core.engine.EngineConfig.skin_m` defaults to)
and thread count, and prints sphere-steps per second, the rebuilds, the pairs in the list and
each rate's ratio to the engine's default skin measured in the same run.

Usage::

    .venv/bin/python benchmarks/bench_skin.py --cases c d --skins 0.4 0.8 1.2 1.6 2.4
    .venv/bin/python benchmarks/bench_skin.py --cases a --steps 500 --threads 1

Wall time with 2 threads (the 2-core goal), CPU time with one; run it on an idle machine.
"""
from __future__ import annotations

import argparse
import copy
import os
import sys
import time
from dataclasses import replace

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_liggghts_drum import CASES, case_config, config_sets, filled_engine  # noqa: E402
from machine_info import describe  # noqa: E402


def time_skins(eng, skins, steps, threads, methods=("bodies",)):
    """Rows of {skin_factor, method, threads, sphere_steps_per_s, rebuilds, pairs, rebuild_us}
    from one state (rebuild_us: the mean wall time of one neighbour-list rebuild)."""
    import numba
    r_min = float(eng.state.sphere_radius.min())
    rows = []
    for f, method, th in [(f, m, t) for f in skins for m in methods for t in threads]:
        e = copy.deepcopy(eng)  # the same state for every skin, search and thread count
        e.skin_m = f * r_min
        e.neighbour_search = method
        e.config = replace(e.config, threads=th)
        numba.set_num_threads(th)
        t0 = time.perf_counter()
        for _ in range(3):
            e._rebuild()
        rebuild_us = 1e6 * (time.perf_counter() - t0) / 3
        e.run(5)  # thread pool start, first touches
        r0, pairs = e.rebuilds, []
        clock = time.process_time if th == 1 else time.perf_counter
        t0 = clock()
        e.run(steps, observers=[(max(1, steps // 20), lambda x: pairs.append(x.pairs.shape[0]))])
        dt = clock() - t0
        rows.append({"skin_factor": f, "skin_m": f * r_min, "method": method, "threads": th,
                     "sphere_steps_per_s": e.state.n_spheres * steps / dt,
                     "rebuilds": e.rebuilds - r0, "pairs": sum(pairs) / len(pairs),
                     "rebuild_us": rebuild_us,
                     "layer": numba.threading_layer() if th > 1 else "serial"})
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=["c", "d"], choices=list(CASES))
    ap.add_argument("--skins", type=float, nargs="+", default=[0.4, 0.8, 1.2, 1.6, 2.4],
                    help="skins as multiples of the smallest sphere radius")
    ap.add_argument("--methods", nargs="+", default=["bodies", "spheres"], choices=["bodies", "spheres"],
                    help="neighbour searches (EngineConfig.neighbour_method)")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--fill-s", type=float, default=0.25)
    ap.add_argument("--spin-up-s", type=float, default=0.05)
    args = ap.parse_args(argv)
    print("command:", " ".join([os.path.relpath(sys.executable)] + sys.argv))
    print("machine:", describe())
    print("CPU time at 1 thread, wall at more; 'vs default': against the engine's default skin and "
          "search for the case, same state, same run")
    print(f"{'case':4s} {'skin/r_min':>10s} {'skin [mm]':>9s} {'search':>7s} {'threads':>7s} "
          f"{'sphere-steps/s':>14s} {'vs default':>10s} {'rebuilds':>8s} {'pairs':>8s} {'rebuild [us]':>12s}")
    for name in args.cases:
        cfg = case_config(name, args.fill_s, args.spin_up_s)
        eng, _, fill_s = filled_engine(config_sets(cfg))
        # the baseline: the engine's defaults for this case (skin and search)
        base = eng.skin_m / float(eng.state.sphere_radius.min())
        search = eng.neighbour_search
        print(f"{name:4s} engine default: skin {base:g} x the smallest sphere radius, {search} search")
        rows = time_skins(eng, sorted(set(args.skins) | {base}), args.steps, args.threads,
                          sorted(set(args.methods) | {search}))
        ref = {r["threads"]: r["sphere_steps_per_s"] for r in rows
               if r["skin_factor"] == base and r["method"] == search}
        for r in rows:
            vs = f"{r['sphere_steps_per_s'] / ref[r['threads']]:10.2f}" if r["threads"] in ref else f"{'':>10s}"
            print(f"{name:4s} {r['skin_factor']:10.2f} {1e3 * r['skin_m']:9.3f} {r['method']:>7s} {r['threads']:7d} "
                  f"{r['sphere_steps_per_s']:14.4g} {vs} {r['rebuilds']:8d} {r['pairs']:8.0f} "
                  f"{r['rebuild_us']:12.0f}", flush=True)
        print(f"{name:4s} ({CASES[name][0]}; {eng.state.n_spheres} spheres, {eng.state.n_bodies} bodies, "
              f"fill + spin-up {fill_s:.0f} s, {args.steps} steps each)", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
