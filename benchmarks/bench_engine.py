"""Benchmark: sphere-steps per second of dem_core's force + integration step.

Runs exactly the kernels the tests verify (`dem_core.engine.Engine.run`: Verlet kicks and
drift, sphere positions, `dem_core.forces._forces`, neighbour rebuilds when due) on packings of
spheres and of 8- and 32-sphere seeds, at N spheres in total, with 1 and 2 threads, and prints
the log-log slope of the cost per step against N.

Packing: bodies on a jittered lattice whose spacing is the body's extent along each axis less
0.2 of its smallest sphere radius (seeds aligned; positions jittered by 0.05 of that radius), so
every body touches its lattice neighbours with small overlaps (a few contacts per sphere, printed as "contacts/sphere");
no gravity, no walls, small random velocities. It is a dense packing for contact counting, not
a settled random packing (settling 32k spheres would cost more than the benchmark).

Usage::

    .venv/bin/python benchmarks/bench_engine.py                   # default sizes, 1 and 2 threads
    .venv/bin/python benchmarks/bench_engine.py --n 2000 8000 --shapes sphere --steps 100
    .venv/bin/python benchmarks/bench_engine.py --layers omp workqueue tbb   # threading layers
    .venv/bin/python benchmarks/bench_engine.py --periodic both      # closed and periodic in z

``--periodic yes`` makes z periodic with the lattice's own z period (the block continues across
the boundary, so pairs meet through the image arithmetic of every kernel); ``both`` runs each
case closed and periodic.

Each threading layer runs in its own process (Numba picks the layer once per process).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

from machine_info import machine

SHAPES = {"sphere": 1, "seed8": 8, "seed32": 32}


def _template(shape):
    from dem_core.lab import body_template
    if shape == "sphere":
        return body_template("sphere", diameter=4e-3)[0]
    return body_template("seed", spheres=SHAPES[shape])[0]


def _packing(shape, n_spheres, rng):
    from dem_core.state import build_state
    tpl = _template(shape)
    nb = max(2, int(round(n_spheres / tpl.n_spheres)))
    lo = (tpl.sphere_local - tpl.sphere_radius[:, None]).min(axis=0)
    hi = (tpl.sphere_local + tpl.sphere_radius[:, None]).max(axis=0)
    # neighbours overlap by at most 0.2 of the smallest radius along each axis
    ext = (hi - lo) - 0.2 * tpl.sphere_radius.min()
    # a near-cubic block of nb lattice sites
    k = np.maximum(1, np.round((nb * ext.prod() / ext ** 3) ** (1 / 3))).astype(int)
    while k.prod() < nb:
        k[np.argmin(k * ext)] += 1
    idx = np.array(np.unravel_index(np.arange(nb), k)).T
    pos = idx * ext + rng.uniform(-0.05, 0.05, (nb, 3)) * tpl.sphere_radius.min()
    vel = rng.normal(0, 0.01, (nb, 3))
    return build_state(tpl, pos, velocities=vel, materials=0), float(k[2] * ext[2])


def run_case(shape, n_spheres, threads, steps, seed=1, periodic=False):
    from dem_core.engine import Engine, EngineConfig
    from dem_core.materials import InteractionTable
    table = InteractionTable.default()
    state, z_period = _packing(shape, n_spheres, np.random.default_rng(seed))
    lo = float((state.sphere_pos[:, 2] - state.sphere_radius).min())
    period = dict(period_z_m=z_period, period_origin_m=lo) if periodic else {}
    eng = Engine(state, table, [], EngineConfig(gravity_m_s2=(0, 0, 0), threads=threads,
                                                impact_speed_m_s=0.1, **period))
    eng.run(20)  # warm-up (compilation is cached on disk; first touches of memory)
    contacts = float(eng.contacts.sum()) / state.n_spheres
    t0, c0 = time.perf_counter(), time.process_time()
    eng.run(steps)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return {"shape": shape, "n_spheres": state.n_spheres, "n_bodies": state.n_bodies,
            "threads": threads, "periodic": bool(periodic), "steps": steps, "wall_s": wall,
            "sphere_steps_per_s": state.n_spheres * steps / wall,
            # CPU time: on a shared machine a one-thread case's wall time includes waiting for a core
            "cpu_s": cpu, "sphere_steps_per_cpu_s": state.n_spheres * steps / cpu,
            "us_per_step": 1e6 * wall / steps, "contacts_per_sphere": contacts,
            "pairs_in_list": int(eng.pairs.shape[0]), "rebuilds": eng.rebuilds - 1,
            "dt_s": eng.dt_s}


def slope(rows):
    """Least-squares slope of log(us/step) against log(N)."""
    if len(rows) < 2:
        return None
    x = np.log([r["n_spheres"] for r in rows])
    y = np.log([r["us_per_step"] for r in rows])
    return float(np.polyfit(x, y, 1)[0])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[2000, 8000, 32000])
    ap.add_argument("--shapes", nargs="+", default=list(SHAPES), choices=list(SHAPES))
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--layers", nargs="+", default=None,
                    help="compare Numba threading layers (each in a subprocess)")
    ap.add_argument("--periodic", default="no", choices=("no", "yes", "both"),
                    help="z periodic with the lattice's period: no (default), yes, or both")
    ap.add_argument("--json", action="store_true", help="print the rows as JSON lines")
    args = ap.parse_args(argv)
    print("command:", " ".join([os.path.relpath(sys.executable)] + sys.argv))
    print("machine:", json.dumps(machine()))
    print("note: timings on a shared machine are only as good as its load average (above)")
    if args.layers:
        for layer in args.layers:
            env = dict(os.environ, NUMBA_THREADING_LAYER=layer)
            cmd = [sys.executable, __file__, "--n", *map(str, args.n), "--shapes", *args.shapes,
                   "--threads", *map(str, args.threads), "--steps", str(args.steps), "--json"]
            out = subprocess.run(cmd, env=env, capture_output=True, text=True)
            if out.returncode != 0:
                last = (out.stderr.strip().splitlines() or ["?"])[-1]
                print(f"layer {layer}: not available ({last})")
                continue
            for line in out.stdout.splitlines():
                if line.startswith("{"):
                    r = json.loads(line)
                    print(f"layer {layer:9s} (numba: {r['threading_layer']}) {r['shape']:7s} "
                          f"N={r['n_spheres']:7d} threads={r['threads']} "
                          f"{r['sphere_steps_per_s']:.3e} sphere-steps/s ({r['us_per_step']:.0f} us/step)")
        return 0
    import numba
    rows = []
    periodic = {"no": (False,), "yes": (True,), "both": (False, True)}[args.periodic]
    for shape in args.shapes:
        for threads in args.threads:
            if threads > numba.config.NUMBA_NUM_THREADS:
                continue
            for per in periodic:
                case = []
                for n in args.n:
                    r = run_case(shape, n, threads, args.steps, periodic=per)
                    r["threading_layer"] = numba.threading_layer()
                    case.append(r)
                    rows.append(r)
                    if args.json:
                        print(json.dumps(r), flush=True)
                    else:
                        print(f"{shape:7s} N={r['n_spheres']:7d} ({r['n_bodies']} bodies) threads={threads} "
                              f"{'periodic ' if per else ''}{r['sphere_steps_per_s']:.3e} sphere-steps/s, "
                              f"{r['us_per_step']:.0f} us/step, {r['contacts_per_sphere']:.2f} contacts/sphere, "
                              f"layer {r['threading_layer']}", flush=True)
                s = slope(case)
                if s is not None and not args.json:
                    print(f"{shape:7s} threads={threads}{' periodic' if per else ''}: "
                          f"log-log slope of cost vs N = {s:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
