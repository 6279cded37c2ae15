"""Benchmark (issue 5): the same rotating-drum case in seedcal and LIGGGHTS, speed and angle.

Needs Debian's LIGGGHTS-PUBLIC 3.8 and Open MPI (``apt-get install -y liggghts openmpi-bin``).
One case definition, written for both codes by `dem_core.export` (the module that writes
``seedcal export --to liggghts``): the drum as rotating STL meshes (``fix move/mesh``), the
same spheres or clump templates (``fix multisphere``), Hertz-Mindlin with
``rolling_friction cdt`` (seedcal: ``engine.rolling_model = "cdt"``), the truncated tangential
spring of both (seedcal: ``engine.tangential_limit = "truncate_spring"``, no longer its default), the same time step, the same particle count (``particles.count`` set
explicitly, so seedcal does not trim its bed). Base: the ``quick`` preset (G = 1 MPa,
calibrated pairs, 304 wall), 10 r/min.

Cases: (a) 4 mm spheres in a 40 mm periodic slice; (b) the same spheres in the 200 mm drum
with its end caps; (c) 8-sphere seeds and (d) 32-sphere seeds in the 40 mm periodic slice.

Speed: each code fills its drum (seedcal: random insertion of the whole count, settling for
``--fill-s``; LIGGGHTS: insertion in waves, then settling: `dem_core.export`), spins it up
over ``--spin-up-s``, and then ``--steps`` steps at full speed are timed ``--repeats`` times
(LIGGGHTS: the "Loop time" of each run alone; seedcal: `Engine.run` of those steps). By default
the two codes' runs alternate: seedcal's bed is filled first, in a process that then waits
(`SeedcalWorker`); LIGGGHTS fills its own and, after each timed run, waits in a pause of its deck
(``shell``) while the benchmark stops all its processes and has seedcal time one run. Each pair
of runs thus sees the machine in the same minute, and the median of the pairs' ratios is printed
beside the ratio of the fastest runs: on this shared VM a code's rate moves by up to 30 % (once
1.9x) between processes minutes apart, but much less between two runs seconds apart. ``--blocks`` times all of LIGGGHTS's runs
first and then all of seedcal's, each in one process, as before. LIGGGHTS runs with 1 and 2 MPI ranks (``mpirun -np``,
a fill each); seedcal with 1 and 2 Numba threads in one process per threading layer
(``--layers``, default tbb and omp; the bed is filled once per process, on one thread, the same
bed for any thread count: seedcal is bitwise reproducible across thread counts). Printed:
sphere-steps per second for each (the fastest of its runs, with the slowest and fastest rates)
and the ratio seedcal / LIGGGHTS at the same core count.

Angle (``--angle``, case (a) by default): both codes run ``--angle-s`` of turning; LIGGGHTS
dumps a frame every ``angle.frame_every_s``; both series go through the same estimator
(`dem_core.angle.dynamic_angle` via `dem_core.angle_series.analyse_frames` for LIGGGHTS'
dumps; `simulate_drum` streams the same analysis: tests/test_simulate.py checks that it equals
analyse_frames on its dumps), steady mean and regime printed side by side. ``--angle-seeds``
runs several packings (``run.seed``) and prints each code's mean over packings with its
standard error; ``--angle-bed seedcal`` (spheres) starts LIGGGHTS from seedcal's own initial
bed, so that each packing gives a paired difference (fills otherwise differ: seedcal inserts
the whole count at once, LIGGGHTS in waves). ``--set NAME=VALUE`` changes a setting for both
codes (the export writes it into LIGGGHTS's deck), e.g. a seed-wall static and rolling friction
that drag the bed along so that it flows instead of slipping: a slipping bed's angle moves with
round-off by about as much as between packings, a flowing bed's steady mean much less.

Usage::

    .venv/bin/python benchmarks/bench_liggghts_drum.py                         # all cases
    .venv/bin/python benchmarks/bench_liggghts_drum.py --cases a --steps 500 --angle
    .venv/bin/python benchmarks/bench_liggghts_drum.py --no-speed --angle --angle-bed seedcal \
        --set pairs.seed-304.static_friction=0.8 --set pairs.seed-304.rolling_friction=0.2  # a flowing bed

One rank / one thread is also timed in CPU seconds (LIGGGHTS: utime + stime of its process,
read from /proc when the timed run starts and ends; seedcal: `time.process_time`), which a
loaded machine does not distort the way it distorts wall time.

The current results and how to rerun them: docs/liggghts-comparison.md.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from machine_info import describe  # noqa: E402

SLICE = ["drum.periodic=true", "drum.length_m=0.04", "angle.slab=\"all\""]
CASES = {
    "a": ("4 mm spheres, 40 mm periodic slice",
          ["particles.shape=\"sphere\"", "particles.sphere_diameter_m=0.004", *SLICE]),
    "b": ("4 mm spheres, 200 mm drum with caps",
          ["particles.shape=\"sphere\"", "particles.sphere_diameter_m=0.004", "drum.periodic=false",
           "drum.length_m=0.2", "angle.slab=\"all\""]),
    "c": ("8-sphere seeds, 40 mm periodic slice", ["particles.spheres_per_seed=8", *SLICE]),
    "d": ("32-sphere seeds, 40 mm periodic slice", ["particles.spheres_per_seed=32", *SLICE]),
}


def case_config(name, fill_s, spin_up_s, extra=(), count=None):
    """The resolved configuration of a case (its count: the export's nominal count)."""
    from dem_core.export import export_case
    from dem_core.presets import load_config
    # one angle frame after the spin-up: the timing decks end with a short run
    # LIGGGHTS's tangential law, under its old name, and the bulk fill: the configuration (and its
    # hash) is the one the committed results ran, when both were the presets' defaults
    sets = ["engine.rolling_model=\"cdt\"", "engine.tangential_limit=\"truncate_spring\"", "drum.fill_basis=\"bulk\"",
            *CASES[name][1], f"time.fill_s={fill_s}",
            f"time.spin_up_s={spin_up_s}", f"time.duration_s={spin_up_s + 0.002}", "angle.frame_every_s=0.002",
            *extra]
    if count is None:
        count = export_case(load_config("quick", sets=sets)).n_particles
    return load_config("quick", sets=sets + [f"particles.count={int(count)}"])


def config_sets(cfg):
    """A resolved configuration as ``--set`` strings (its texts left out), to rebuild it with
    `load_config` in another process or with more settings on top."""
    return [f"{k}={json.dumps(v)}" for k, v in cfg.values.items() if k not in ("description", "simplifies")]


# ---------------------------------------------------------------------------------------------
# LIGGGHTS
def _mpi(ranks):
    if ranks == 1:
        return []
    cmd = [shutil.which("mpirun"), "-np", str(ranks), "--oversubscribe"]
    if os.geteuid() == 0:
        cmd.append("--allow-run-as-root")
    return cmd


# LIGGGHTS stops here after its timed run k (the deck's ``shell sh pause.sh k``, run by rank 0) and
# waits until the benchmark lets it go on; the benchmark stops LIGGGHTS's whole process tree
# meanwhile (the other MPI ranks would otherwise spin in their next collective)
PAUSE_SCRIPT = """touch paused_$1
while [ ! -e go_$1 ]; do sleep 0.01; done
"""


def timed_runs(steps, repeats, pause=False) -> list[str]:
    """The deck's timed runs (`dem_core.export.liggghts_deck`'s ``before_turning``): `repeats` runs
    of `steps` steps at full speed, each timed alone by its "Loop time" line; with `pause`,
    ``shell sh pause.sh K`` after run K, where `run_liggghts` stops LIGGGHTS to time seedcal."""
    if isinstance(steps, bool) or int(steps) != steps or steps < 1:
        raise ValueError(f"steps: {steps!r} must be a whole number >= 1")
    if isinstance(repeats, bool) or int(repeats) != repeats or repeats < 1:
        raise ValueError(f"repeats: {repeats!r} must be a whole number >= 1")
    out = [f"# timed run(s) ({int(repeats)} x {int(steps)} steps at full speed)"]
    for k in range(1, int(repeats) + 1):
        out.append(f"run {int(steps)}")
        if pause:
            out.append(f"shell sh pause.sh {k}")
    return out


def run_liggghts(cfg, ranks, steps, *, dump=False, keep=None, timeout=3600, settle_s=0.3, wave_fraction=0.12,
                 bed="insert", segments=None, repeats=1, between=None):
    """Run the exported deck; returns {loop_s of the fastest of `repeats` timed runs (one after the
    other in the same process) and every run's rate, atoms, wall_s, folder}.

    between : a function of k (1, 2, ...) called after LIGGGHTS's timed run k with all its
    processes stopped (SIGSTOP), before its next run starts: the other code's run k is timed there,
    so that each pair of runs shares the machine's state of the moment; its results are returned
    as ``between``."""
    from dem_core.export import export_case, write_liggghts
    case = export_case(cfg)
    work = keep or tempfile.mkdtemp(prefix="bench_liggghts_drum_")
    procs = None
    if ranks > 1:  # split along x for a slice, along the axis for a long drum
        procs = f"{ranks} 1 1" if case.drum.periodic or case.drum.length < 0.1 else f"1 1 {ranks}"
    if between is not None:
        Path(work, "pause.sh").write_text(PAUSE_SCRIPT)
    exp = write_liggghts(case, work, processors=procs, dump=dump,
                         before_turning=() if dump else timed_runs(steps, repeats, pause=between is not None),
                         settle_s=settle_s, wave_fraction=wave_fraction, bed=bed, segments=segments)
    t0 = time.perf_counter()
    # one rank: the CPU time of each timed run too (utime + stime of the process, read from /proc when
    # LIGGGHTS announces a run and when it reports its loop time): robust to a loaded machine
    line_buffered = [shutil.which("stdbuf"), "-oL"] if shutil.which("stdbuf") and ranks == 1 else []
    proc = subprocess.Popen(line_buffered + _mpi(ranks) + [shutil.which("liggghts"), "-in", "in.drum", "-log", "log.drum"],
                            cwd=work, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, errors="replace")
    lines, cpu_marks = [], []   # CPU time at each run's start and end (one rank)

    def read():
        for line in proc.stdout:
            lines.append(line)
            if ranks == 1 and (line.startswith("Setting up run") or line.startswith("Loop time")):
                cpu_marks.append(_cpu_s(proc.pid))
    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    paired = []
    try:
        for k in range(1, repeats + 1 if between is not None else 1):
            paused = Path(work, f"paused_{k}")
            while not paused.exists():
                if proc.poll() is not None:
                    break
                if time.perf_counter() - t0 > timeout:
                    raise subprocess.TimeoutExpired(proc.args, timeout)
                time.sleep(0.01)
            else:
                tree = _process_tree(proc.pid)
                _stop_all(tree)
                try:
                    paired.append(between(k))
                finally:
                    _signal_all(tree, signal.SIGCONT)
                    Path(work, f"go_{k}").touch()
                continue
            break   # LIGGGHTS ended before its pause: its output says why
        proc.wait(timeout=max(1.0, timeout - (time.perf_counter() - t0)))
    except BaseException:
        _signal_all(_process_tree(proc.pid), signal.SIGKILL)
        raise
    reader.join()
    wall = time.perf_counter() - t0
    text = "".join(lines)
    if proc.returncode != 0 or "ERROR" in text:
        raise RuntimeError(f"LIGGGHTS failed in {work}:\n" + "\n".join(text.strip().splitlines()[-8:]))
    loops = re.findall(r"Loop time of (\S+) on (\d+) procs for (\d+) steps with (\d+) atoms", text)
    # the deck's own check line (dem_core.export: fix insert's count after the insertion run)
    placed = re.findall(r"seedcal: inserted (\S+) of (\d+) particles", text)
    inserted = int(float(placed[-1][0])) if placed else None
    res = {"ranks": ranks, "wall_s": wall, "atoms": int(loops[-1][3]), "folder": work, "case": case,
           "phases": exp.phases, "inserted": inserted, "same_count": inserted == case.n_particles,
           "between": paired}
    if not dump:
        # the runs after the spin-up (the deck's last run is one frame)
        timed = loops[-1 - repeats:-1]
        assert len(timed) == repeats and all(int(t[2]) == steps for t in timed), timed
        atoms = int(timed[0][3])
        rates = [atoms * steps / float(t[0]) for t in timed]
        best = int(np.argmax(rates))
        res.update(loop_s=float(timed[best][0]), sphere_steps_per_s=rates[best], rates=rates)
        if len(cpu_marks) == 2 * len(loops):   # run k's marks: 2k (start), 2k + 1 (end)
            k = len(loops) - 1 - repeats + best
            cpu = cpu_marks[2 * k + 1] - cpu_marks[2 * k]
            if cpu > 0:
                res["cpu_s"] = cpu
                res["sphere_steps_per_cpu_s"] = atoms * steps / cpu
    return res


def _process_tree(pid):
    """pid and all its descendants (Linux /proc): mpirun starts its ranks in process groups of
    their own, so stopping mpirun's group would leave them running."""
    children = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        fields = _proc_stat(stat.parent.name)
        if fields:
            children.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    tree, todo = [], [pid]
    while todo:
        p = todo.pop()
        tree.append(p)
        todo += children.get(p, [])
    return tree


def _signal_all(pids, sig):
    for p in pids:
        try:
            os.kill(p, sig)
        except ProcessLookupError:
            pass


def _stop_all(pids, wait_s=5.0):
    """SIGSTOP to each process, then wait until each has stopped (a signal to a process running on
    another CPU takes effect a moment later: seen in a CI run, a rank still running when read)."""
    _signal_all(pids, signal.SIGSTOP)
    t0 = time.perf_counter()
    for p in pids:
        while time.perf_counter() - t0 < wait_s:
            fields = _proc_stat(p)
            if not fields or fields[0] in "tTZX":   # stopped, or ended
                break
            time.sleep(0.001)


def _spread(rates):
    """'k runs a-b; ' (the slowest and fastest of several timed runs), or '' for one."""
    return f"{len(rates)} runs {min(rates):.3g}-{max(rates):.3g}; " if len(rates) > 1 else ""


def _proc_stat(pid):
    """The fields of /proc/PID/stat after the command name (state first, then the parent's pid,
    ...; `man 5 proc` numbers them from 3), or [] when the process has ended."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return []


def _cpu_s(pid):
    """utime + stime of a process [s] (Linux /proc)."""
    f = _proc_stat(pid)
    return (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")


# ---------------------------------------------------------------------------------------------
# seedcal
def filled_engine(cfg_sets):
    """The case's bed filled, settled and spun up to full speed: (engine, its config, wall s)."""
    from dataclasses import replace
    from dem_core import simulate as S
    from dem_core.filling import insert_bodies, particle_templates
    from dem_core.neighbours import space_order
    from dem_core.presets import load_config
    cfg = load_config("quick", sets=cfg_sets)
    drum = cfg.drum()
    table = S.interaction_table(cfg, drum)
    rng = np.random.default_rng(int(cfg["run.seed"]))
    mat = cfg["particles.material"]
    parts = particle_templates(cfg["particles.shape"], spheres_per_seed=cfg["particles.spheres_per_seed"],
                               size=cfg["particles.size"], size_variants=cfg["particles.size_variants"],
                               sphere_diameter_m=cfg["particles.sphere_diameter_m"],
                               density=table.material(mat).density, rng=rng)
    parts = parts.with_count(int(cfg["particles.count"]), rng)
    kw = {"periodic": True} if drum.periodic and "periodic" in insert_bodies.__code__.co_varnames else {}
    state = insert_bodies(parts, drum.radius, drum.length, rng, materials=table.index(mat), **kw)
    # the fill on one thread: parallel regions crawl on an oversubscribed machine (and the bed is
    # the same for any thread count)
    ecfg = replace(S.engine_config(cfg), threads=1)
    eng = S.build_engine(state, table, S.drum_walls(drum), ecfg)
    full = eng.walls.omega.copy()
    dt = eng.dt_s
    t0 = time.perf_counter()
    eng.walls.omega[...] = 0.0
    eng.run(int(round(cfg["time.fill_s"] / dt)))
    eng.renumber(space_order(eng.state))   # as dem_core.simulate numbers the settled bed
    spin = int(round(cfg["time.spin_up_s"] / dt))
    every = max(1, int(round(1e-3 / dt)))
    for k in range(0, spin, every):   # the ramp of dem_core.simulate: updated every ~1 ms
        eng.walls.omega[...] = full * min(1.0, (k + every) / spin)
        eng.run(min(every, spin - k))
    eng.walls.omega[...] = full
    return eng, ecfg, time.perf_counter() - t0


def _timed_run(eng, ecfg, threads, steps):
    """(wall s, CPU s) of `steps` steps of `eng` on `threads` threads (after 20 untimed steps when
    the thread count changes: first touches, the thread pool's start)."""
    from dataclasses import replace
    if eng.config.threads != threads:
        eng.config = replace(ecfg, threads=threads)
        eng.run(20)
    c1, t1 = time.process_time(), time.perf_counter()
    eng.run(steps)
    return time.perf_counter() - t1, time.process_time() - c1


def _timing_row(state, steps, threads, runs):
    """The fastest of `runs` [(wall s, CPU s)], with every run's rate."""
    import numba
    wall, cpu = min(runs)
    return {"threads": threads, "wall_s": wall, "cpu_s": cpu, "load": os.getloadavg()[0],
            "sphere_steps_per_s": state.n_spheres * steps / wall,
            "sphere_steps_per_cpu_s": state.n_spheres * steps / cpu,
            "rates": [state.n_spheres * steps / w for w, _ in runs],
            "layer": numba.threading_layer() if threads > 1 else "serial"}


def _bed_facts(eng, fill_wall):
    st = eng.state
    return {"n_spheres": st.n_spheres, "n_bodies": st.n_bodies, "dt_s": eng.dt_s, "fill_wall_s": fill_wall}


def seedcal_timing(cfg_sets, steps, threads, repeats=1):
    """Fill, spin up, then time `steps` steps `repeats` times for each thread count (this
    process's layer); the fastest run is reported, with every run's rate."""
    eng, ecfg, fill_wall = filled_engine(cfg_sets)
    rows = [_timing_row(eng.state, steps, th, [_timed_run(eng, ecfg, th, steps) for _ in range(repeats)])
            for th in threads]
    return {**_bed_facts(eng, fill_wall), "rows": rows, "profile": profile(eng, steps, threads)}


def seedcal_worker(cfg_sets, steps):
    """The process behind `SeedcalWorker`: fill and spin up, print the bed's facts (one JSON line),
    then answer each line of stdin: ``run THREADS`` -> {wall_s, cpu_s} of one timed run;
    ``row THREADS`` -> the `_timing_row` of the runs so far on that many threads; ``profile
    THREADS ...``; ``quit``. Between two commands it only waits on its stdin."""
    eng, ecfg, fill_wall = filled_engine(cfg_sets)
    print(json.dumps(_bed_facts(eng, fill_wall)), flush=True)
    runs = {}
    for line in sys.stdin:
        cmd, *arg = line.split()
        threads = [int(a) for a in arg]
        if cmd == "run":
            wall, cpu = _timed_run(eng, ecfg, threads[0], steps)
            runs.setdefault(threads[0], []).append((wall, cpu))
            out = {"wall_s": wall, "cpu_s": cpu, "sphere_steps_per_s": eng.state.n_spheres * steps / wall}
        elif cmd == "row":
            out = _timing_row(eng.state, steps, threads[0], runs[threads[0]])
        elif cmd == "profile":
            out = profile(eng, steps, threads)
        else:
            return
        print(json.dumps(out), flush=True)


class SeedcalWorker:
    """seedcal's bed in a process of its own (its own Numba threading layer), filled once, that
    times one run of `steps` steps each time it is asked (`run`): the paired timing of `main`
    asks it between two of LIGGGHTS's timed runs."""

    def __init__(self, cfg, steps, layer, timeout=3600):
        env = dict(os.environ, NUMBA_THREADING_LAYER=layer)
        cmd = [sys.executable, os.path.abspath(__file__), "--_seedcal_worker",
               json.dumps({"sets": config_sets(cfg), "steps": steps})]
        self.proc = subprocess.Popen(cmd, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True)
        self.facts = self._answer()

    def _answer(self):
        line = self.proc.stdout.readline()
        if not line:
            self.proc.wait()
            raise RuntimeError("seedcal worker failed:\n" + "\n".join(self.proc.stderr.read().strip().splitlines()[-8:]))
        return json.loads(line)

    def ask(self, *words):
        self.proc.stdin.write(" ".join(map(str, words)) + "\n")
        self.proc.stdin.flush()
        return self._answer()

    def run(self, threads):
        return self.ask("run", threads)

    def close(self):
        if self.proc.poll() is None:
            self.proc.stdin.write("quit\n")
            self.proc.stdin.close()
            self.proc.wait(timeout=60)


def profile(eng, steps, threads, calls=20, rounds=3):
    """Where a step's time goes, per thread count [us/step; CPU time for one thread, wall time
    for more]: contact forces (`_compute_forces`:
    pairs, walls, gravity), neighbour-list rebuilds (`_rebuild`, times the rebuilds a run of
    `steps` needed), and the rest of `Engine.run` (Verlet kicks and drift, sphere positions, wall
    motion, state checks: the total less the two). The steps and the force calls are timed in
    `rounds` alternating parts, and the fastest of each kept, so that a slow spell of a shared
    machine does not fall on one of them only; a rest below zero is reported as None (the parts
    still out of step). Run after the timings: the extra force calls advance the tangential
    springs."""
    import numba
    from dataclasses import replace
    out = []
    for th in threads:
        eng.config = replace(eng.config, threads=th)
        numba.set_num_threads(th)
        clock = time.process_time if th == 1 else time.perf_counter   # CPU time: robust to the load
        part = max(1, steps // rounds)
        r0 = eng.rebuilds
        total = forces = float("inf")
        for _ in range(rounds):
            t0 = clock()
            eng.run(part)
            total = min(total, (clock() - t0) / part)
            t0 = clock()
            for _ in range(calls):
                eng._compute_forces()
            forces = min(forces, (clock() - t0) / calls)
        rebuilds = eng.rebuilds - r0
        t0 = clock()
        for _ in range(3):
            eng._rebuild()
        rebuild = (clock() - t0) / 3
        eng._compute_forces()
        neigh = rebuild * rebuilds / (part * rounds)
        rest = total - forces - neigh
        out.append({"threads": th, "total_us": 1e6 * total, "forces_us": 1e6 * forces,
                    "neighbours_us": 1e6 * neigh, "rebuilds": rebuilds, "steps": part * rounds,
                    "rest_us": 1e6 * rest if rest >= 0 else None})
    return out


def run_seedcal(cfg, steps, layer, threads=(1, 2), timeout=3600, repeats=1):
    sets = config_sets(cfg)
    env = dict(os.environ, NUMBA_THREADING_LAYER=layer)
    cmd = [sys.executable, os.path.abspath(__file__), "--_seedcal", json.dumps({"sets": sets, "steps": steps,
                                                                                "threads": list(threads),
                                                                                "repeats": repeats})]
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout)
    if out.returncode != 0:
        raise RuntimeError(f"seedcal ({layer}) failed:\n" + "\n".join(out.stderr.strip().splitlines()[-8:]))
    return json.loads(out.stdout.strip().splitlines()[-1])


# ---------------------------------------------------------------------------------------------
def angles(cfg, angle_s, ranks, settle_s=0.3, wave_fraction=0.12, codes=("seedcal", "liggghts"), bed="insert",
           segments=None):
    """Steady angles of both codes (or of `codes`) for `angle_s` of turning, on the same estimator
    (bed "seedcal": LIGGGHTS starts from seedcal's own initial bed, `dem_core.export.liggghts_deck`)."""
    from dataclasses import replace as dc_replace
    from dem_core.angle_series import analyse_frames
    from dem_core.dumps import read_liggghts
    from dem_core.presets import load_config
    from dem_core.simulate import simulate_drum
    c = load_config("quick", sets=config_sets(cfg) + [f"time.duration_s={angle_s}", "angle.frame_every_s=0.05"])
    out = {}
    if "seedcal" in codes:
        t0 = time.perf_counter()
        s = simulate_drum(c)
        out["seedcal"] = {"angle_mean_deg": s.angle_mean_deg, "angle_deg": s.angle_deg, "sem": s.angle_sem_deg,
                          "regime": s.regime, "n_spheres": s.n_spheres, "wall_s": time.perf_counter() - t0,
                          "frames": len(s.angle_series)}
    if "liggghts" not in codes:
        return out
    lig = run_liggghts(c, ranks, 0, dump=True, settle_s=settle_s, wave_fraction=wave_fraction, bed=bed,
                       segments=segments)
    case = lig["case"]
    frames = read_liggghts(os.path.join(lig["folder"], "dump.drum"), dt=case.dt_s)
    t_turn = lig["phases"]["turning_starts_at"] * case.dt_s   # seedcal's clock: from the start of turning
    frames = [dc_replace(f, time_s=f.time_s - t_turn) for f in frames]
    la = analyse_frames(frames, case.drum, method=c["angle.method"], central_fraction=c["angle.central_fraction"])
    if not os.environ.get("KEEP_LIGGGHTS"):
        shutil.rmtree(lig["folder"], ignore_errors=True)
    out["liggghts"] = {"angle_mean_deg": la.series.angle_mean_deg, "angle_deg": la.angle_deg,
                       "sem": la.series.angle_sem_deg, "regime": la.regime.regime, "n_spheres": lig["atoms"],
                       "wall_s": lig["wall_s"], "frames": len(frames),
                       "note": "" if lig["same_count"] else f"NOT THE SAME CASE: inserted {lig['inserted']} of "
                                                            f"{case.n_particles}"}
    return out


def packing_summary(name, per_seed, paired=False):
    """Each code's mean steady angle over packings with its standard error (the spread between
    packings: a slipping bed keeps the angle its packing settled to, so packings, not frames,
    are the independent samples), and the difference of the two means with its standard error
    (the codes' packings are independent: sqrt(se1^2 + se2^2)); `paired` (both codes started
    from the same bed per seed): also the mean of the per-packing differences and its standard
    error from their spread."""
    lines, means = [], {}
    for code in per_seed[0]:
        x = np.array([a[code]["angle_mean_deg"] for a in per_seed])
        se = x.std(ddof=1) / np.sqrt(x.size)
        means[code] = (x.mean(), se)
        lines.append(f"{name:4s} {code:8s} over {x.size} packings: {x.mean():6.2f} deg (s.e. {se:.2f}, "
                     f"s.d. {x.std(ddof=1):.2f})")
    if len(means) == 2:
        (ms, ss), (ml, sl) = means["seedcal"], means["liggghts"]
        lines.append(f"{name:4s} difference seedcal - LIGGGHTS over packings: {ms - ml:+.2f} deg "
                     f"(s.e. {np.hypot(ss, sl):.2f})")
        if paired:
            d = np.array([a["seedcal"]["angle_mean_deg"] - a["liggghts"]["angle_mean_deg"] for a in per_seed])
            lines.append(f"{name:4s} paired (same bed per seed): mean difference {d.mean():+.2f} deg (s.e. "
                         f"{d.std(ddof=1) / np.sqrt(d.size):.2f}, s.d. {d.std(ddof=1):.2f})")
    return "\n".join(lines)


# the settings that make two angle runs the same comparison (all but which seeds and codes ran):
# those of both codes, and those of LIGGGHTS alone (its fill, ranks and wall mesh), which must
# agree only between the files whose LIGGGHTS rows are combined
BOTH_CODES = ("angle_s", "fill_s", "spin_up_s", "angle_bed", "sets")
LIGGGHTS_ONLY = ("settle_s", "wave_fraction", "ranks", "segments")
SAME_COMPARISON = BOTH_CODES + LIGGGHTS_ONLY
_PACKING_LINE = re.compile(r"^(\S+)\s+(seedcal|liggghts)\s+seed (\d+)\s+steady mean\s+(-?[\d.]+) deg")


def read_packings(path):
    """(settings, {case: {seed: {code: {"angle_mean_deg": x}}}}) of a saved output of this
    benchmark's ``--angle`` runs: the settings parsed from its "command:" line (`SAME_COMPARISON`),
    the steady means from its per-seed lines (printed to 0.01 deg)."""
    text = Path(path).read_text()
    cmd = next((ln for ln in text.splitlines() if ln.startswith("command:")), None)
    if cmd is None:
        raise SystemExit(f"{path}: no 'command:' line (not an output of this benchmark)")
    words = shlex.split(cmd[len("command:"):])
    at = next((i for i, w in enumerate(words) if w.endswith("bench_liggghts_drum.py")), None)
    if at is None:
        raise SystemExit(f"{path}: its command is not bench_liggghts_drum.py")
    opts = vars(_parser().parse_args(words[at + 1:]))
    settings = {k: opts[k] if k != "ranks" else max(opts[k]) for k in SAME_COMPARISON}
    found = {}
    for ln in text.splitlines():
        m = _PACKING_LINE.match(ln)
        if m:
            case, code, seed, mean = m.group(1), m.group(2), int(m.group(3)), float(m.group(4))
            found.setdefault(case, {}).setdefault(seed, {})[code] = {"angle_mean_deg": mean}
    if not found:
        raise SystemExit(f"{path}: no per-seed angle lines")
    return settings, found


def combine(paths):
    """The packing summary (`packing_summary`) over the seeds of several saved outputs of the
    same comparison: refuses outputs run with other settings (LIGGGHTS's own settings are compared
    only between files whose LIGGGHTS rows are used) and a seed given twice with other angles;
    ``PATH::seedcal`` (or ``::liggghts``) uses one code's rows of that file alone; seeds where one
    code is missing are left out (and said)."""
    settings, first, merged, lines = {}, {}, {}, []
    for spec in paths:
        path, _, only = str(spec).partition("::")
        s, found = read_packings(path)
        if only:   # PATH::seedcal takes that file's seedcal rows alone
            keep = set(only.split(","))
            if not keep <= {"seedcal", "liggghts"}:
                raise SystemExit(f"{spec}: after '::' name seedcal, liggghts or both (comma-separated)")
            found = {case: {seed: {c: v for c, v in codes.items() if c in keep} for seed, codes in seeds.items()}
                     for case, seeds in found.items()}
        ran_liggghts = any("liggghts" in codes for seeds in found.values() for codes in seeds.values())
        for k in BOTH_CODES + (LIGGGHTS_ONLY if ran_liggghts else ()):
            if k not in settings:
                settings[k], first[k] = s[k], path
            elif s[k] != settings[k]:
                raise SystemExit(f"{path}: not the same comparison as {first[k]}: {k} {s[k]!r} against "
                                 f"{settings[k]!r}")
        for case, seeds in found.items():
            for seed, codes in seeds.items():
                have = merged.setdefault(case, {}).setdefault(seed, {})
                for code, v in codes.items():
                    if code in have and have[code] != v:
                        raise SystemExit(f"{path}: case {case} seed {seed} {code}: {v['angle_mean_deg']} here, "
                                         f"{have[code]['angle_mean_deg']} in an earlier file")
                    have[code] = v
    lines.append("combined (from the printed 0.01 deg steady means): " + " ".join(str(p) for p in paths))
    lines.append("settings: " + ", ".join(f"{k}={settings.get(k)}" for k in SAME_COMPARISON))
    for case, seeds in merged.items():
        whole = sorted(k for k, v in seeds.items() if len(v) == 2)
        part = sorted(set(seeds) - set(whole))
        lines.append(f"{case:4s} packing seeds {' '.join(map(str, whole))}"
                     + (f" (left out, one code only: {' '.join(map(str, part))})" if part else ""))
        if len(whole) > 1:
            lines.append(packing_summary(case, [seeds[k] for k in whole], paired=settings["angle_bed"] == "seedcal"))
    return "\n".join(lines)


def _parser():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--steps", type=int, default=1000, help="timed steps after the fill and spin-up")
    ap.add_argument("--fill-s", type=float, default=0.5, help="seedcal's settling time (LIGGGHTS: at least this)")
    ap.add_argument("--spin-up-s", type=float, default=0.1)
    ap.add_argument("--settle-s", type=float, default=0.3, help="LIGGGHTS: settling after the last insertion wave")
    ap.add_argument("--wave-fraction", type=float, default=0.12,
                    help="LIGGGHTS: solid fraction of the insertion box per wave (dem_core.export)")
    ap.add_argument("--ranks", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--repeats", type=int, default=3,
                    help="timed runs of --steps each, one after the other, per code and core count: the fastest is "
                         "reported (this machine's rates move between runs)")
    ap.add_argument("--layers", nargs="+", default=["tbb", "omp"])
    ap.add_argument("--angle", action="store_true", help="also compare the steady angles (costly)")
    ap.add_argument("--no-speed", action="store_true", help="skip the speed table (with --angle: angles only)")
    ap.add_argument("--angle-cases", nargs="+", default=["a"], choices=list(CASES))
    ap.add_argument("--angle-s", type=float, default=4.0, help="turning time for the angle comparison [s]")
    ap.add_argument("--angle-seeds", type=int, nargs="+", default=[1],
                    help="packing seeds (run.seed) for the angle comparison: each code fills its own bed per "
                         "seed; with two or more, the means over packings and their standard errors")
    ap.add_argument("--angle-bed", choices=["insert", "seedcal"], default="insert",
                    help="LIGGGHTS's initial bed for the angles: its own insertion in waves, or seedcal's own "
                         "random insertion (spheres only), so that both codes settle the same bed and each "
                         "packing gives a paired difference")
    ap.add_argument("--angle-codes", nargs="+", default=["seedcal", "liggghts"], choices=["seedcal", "liggghts"],
                    help="run the angle of these codes only (e.g. the two in parallel processes)")
    ap.add_argument("--segments", type=int, default=None,
                    help="facets of LIGGGHTS's cylinder mesh (default: dem_core.export's rule)")
    ap.add_argument("--combine", nargs="+", metavar="OUTPUT[::CODE]",
                    help="print the packing summary over the seeds of saved outputs of the same --angle "
                         "comparison (nothing is run)")
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="NAME=VALUE",
                    help="a configuration setting for both codes on top of the case (repeatable, as "
                         "seedcal simulate --set): e.g. pairs.seed-304.static_friction=0.8 for a bed that "
                         "the wall drags along instead of letting it slip")
    ap.add_argument("--blocks", action="store_true",
                    help="time all of LIGGGHTS's runs, then all of seedcal's (one process each), instead of "
                         "pairs: each LIGGGHTS run followed by a seedcal run while LIGGGHTS is stopped")
    ap.add_argument("--_seedcal", help=argparse.SUPPRESS)
    ap.add_argument("--_seedcal_worker", help=argparse.SUPPRESS)
    return ap


def _liggghts_line(name, r, res):
    cpu = (f"; per CPU second {res['sphere_steps_per_cpu_s']:.4g}" if "sphere_steps_per_cpu_s" in res else "")
    print(f"{name:4s} {'LIGGGHTS':8s} {r:5d} {'mpi':9s} {res['atoms']:7d} {1e6 * res['case'].dt_s:8.3f} "
          f"{res['sphere_steps_per_s']:14.4g} {'':>16s}  ({_spread(res['rates'])}load "
          f"{os.getloadavg()[0]:.1f}{cpu}; inserted "
          f"{res['inserted']} of {res['case'].n_particles}{'' if res['same_count'] else ': NOT THE SAME CASE'}; "
          f"{res['wall_s']:.0f} s in all)", flush=True)


def _seedcal_lines(name, layer, facts, row, ref):
    """seedcal's row and its ratio to LIGGGHTS's `ref` (same core count; None: not run)."""
    ratio = row["sphere_steps_per_s"] / ref["sphere_steps_per_s"] if ref else float("nan")
    if row["threads"] == 1 and ref and "sphere_steps_per_cpu_s" in ref:
        print(f"{name:4s} per CPU second (1 core): seedcal {row['sphere_steps_per_cpu_s']:.4g}, LIGGGHTS "
              f"{ref['sphere_steps_per_cpu_s']:.4g}, ratio "
              f"{row['sphere_steps_per_cpu_s'] / ref['sphere_steps_per_cpu_s']:.2f}", flush=True)
    print(f"{name:4s} {'seedcal':8s} {row['threads']:5d} {row['layer'] if row['threads'] > 1 else layer:9s} "
          f"{facts['n_spheres']:7d} {1e6 * facts['dt_s']:8.3f} {row['sphere_steps_per_s']:14.4g} {ratio:16.2f}"
          f"  ({_spread(row['rates'])}CPU {row['cpu_s'] / row['wall_s']:.2f} x wall, load "
          f"{row['load']:.1f}; fill + spin-up "
          f"{facts['fill_wall_s']:.0f} s)", flush=True)


def _profile_lines(name, layer, prof, steps):
    for p in prof:
        print(f"{name:4s} seedcal profile, {layer}, {p['threads']} thread(s): {p['total_us']:.0f} us/step = "
              f"forces {p['forces_us']:.0f} ({100 * p['forces_us'] / p['total_us']:.0f} %) + neighbour "
              f"rebuilds {p['neighbours_us']:.0f} ({p['rebuilds']} in {p.get('steps', steps)} steps) + integration "
              f"and the rest {'n/a (the parts timed out of step)' if p['rest_us'] is None else round(p['rest_us'])}",
              flush=True)


def paired_ratios(liggghts_rates, seedcal_rates):
    """seedcal / LIGGGHTS of each pair of runs timed one right after the other, and their median."""
    ratios = [s / g for s, g in zip(seedcal_rates, liggghts_rates, strict=True)]
    return ratios, float(np.median(ratios))


def speed_blocks(name, cfg, args):
    """`--blocks`: LIGGGHTS's timed runs for each rank count, then seedcal's, each code in its own
    process, and the ratio of the fastest runs."""
    lig = {}
    for r in args.ranks:
        res = run_liggghts(cfg, r, args.steps, settle_s=args.settle_s, wave_fraction=args.wave_fraction,
                           segments=args.segments, repeats=args.repeats)
        lig[r] = res
        _liggghts_line(name, r, res)
        shutil.rmtree(res["folder"], ignore_errors=True)
    for layer in args.layers:
        s = run_seedcal(cfg, args.steps, layer, threads=args.ranks, repeats=args.repeats)
        for row in s["rows"]:
            _seedcal_lines(name, layer, s, row, lig.get(row["threads"]))
        _profile_lines(name, layer, s.get("profile", []), args.steps)


def speed_paired(name, cfg, args):
    """The default: seedcal's bed is filled first (in a `SeedcalWorker`); then for each core count,
    LIGGGHTS fills its own and runs its timed runs, and after each of them, with LIGGGHTS stopped,
    seedcal times a run of its own. Each pair of runs sees the machine as it is at that moment,
    so their ratio does not carry the minutes-long swings of a shared machine between the two."""
    for layer in args.layers:
        worker = SeedcalWorker(cfg, args.steps, layer)
        try:
            for r in args.ranks:
                res = run_liggghts(cfg, r, args.steps, settle_s=args.settle_s, wave_fraction=args.wave_fraction,
                                   segments=args.segments, repeats=args.repeats, between=lambda k: worker.run(r))
                shutil.rmtree(res["folder"], ignore_errors=True)
                _liggghts_line(name, r, res)
                _seedcal_lines(name, layer, worker.facts, worker.ask("row", r), res)
                ratios, median = paired_ratios(res["rates"], [b["sphere_steps_per_s"] for b in res["between"]])
                print(f"{name:4s} paired runs, {r} core(s), {layer}: seedcal/LIGGGHTS "
                      f"{' '.join(f'{q:.2f}' for q in ratios)}, median {median:.2f}", flush=True)
            _profile_lines(name, layer, worker.ask("profile", *args.ranks), args.steps)
        finally:
            worker.close()


def main(argv=None):
    args = _parser().parse_args(argv)
    if args.combine:
        print(combine(args.combine))
        return 0
    if args._seedcal:
        spec = json.loads(args._seedcal)
        print(json.dumps(seedcal_timing(spec["sets"], spec["steps"], spec["threads"], spec["repeats"])))
        return 0
    if args._seedcal_worker:
        spec = json.loads(args._seedcal_worker)
        seedcal_worker(spec["sets"], spec["steps"])
        return 0
    if args.repeats < 1:
        print(f"--repeats: {args.repeats} must be >= 1")
        return 2
    if shutil.which("liggghts") is None or (max(args.ranks) > 1 and shutil.which("mpirun") is None):
        print("liggghts / mpirun not found: apt-get install -y liggghts openmpi-bin")
        return 2
    print("command:", " ".join([os.path.relpath(sys.executable)] + sys.argv))
    print("machine:", describe())
    print(f"{'case':4s} {'code':8s} {'cores':>5s} {'layer':9s} {'spheres':>7s} {'dt [us]':>8s} "
          f"{'sphere-steps/s':>14s} {'seedcal/LIGGGHTS':>16s}")
    for name in ([] if args.no_speed else args.cases):
        cfg = case_config(name, args.fill_s, args.spin_up_s, extra=args.sets)
        (speed_blocks if args.blocks else speed_paired)(name, cfg, args)
    if args.angle:
        print(f"\nsteady angles ({args.angle_s:g} s of turning, LIGGGHTS on {max(args.ranks)} ranks; same estimator; "
              f"packing seeds {' '.join(map(str, args.angle_seeds))}; LIGGGHTS's initial bed: "
              f"{'seedcal' + chr(39) + 's own' if args.angle_bed == 'seedcal' else 'its own insertion'})")
        for name in args.angle_cases:
            per_seed = []
            for seed in args.angle_seeds:
                cfg = case_config(name, args.fill_s, args.spin_up_s, extra=[*args.sets, f"run.seed={seed}"])
                a = angles(cfg, args.angle_s, max(args.ranks), args.settle_s, args.wave_fraction, args.angle_codes,
                           bed=args.angle_bed, segments=args.segments)
                per_seed.append(a)
                for code, d in a.items():
                    sem = "n/a" if d["sem"] is None else f"{d['sem']:.2f}"
                    print(f"{name:4s} {code:8s} seed {seed:<3d} steady mean {d['angle_mean_deg']:6.2f} deg (s.e. {sem}), "
                          f"reported {d['angle_deg']:6.2f} deg, {d['regime']}, {d['n_spheres']} spheres, "
                          f"{d['frames']} frames, {d['wall_s']:.0f} s {d.get('note', '')}", flush=True)
                if len(a) == 2:
                    print(f"{name:4s} seed {seed:<3d} difference seedcal - LIGGGHTS: "
                          f"{a['seedcal']['angle_mean_deg'] - a['liggghts']['angle_mean_deg']:+.2f} deg (steady means)",
                          flush=True)
            if len(per_seed) > 1:
                print(packing_summary(name, per_seed, paired=args.angle_bed == "seedcal"), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
