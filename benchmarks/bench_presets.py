"""Drum presets at the study's baseline, and the study's trends, with several packing seeds.

Runs `dem_core.simulate.simulate_drum` (exactly what `seedcal simulate` runs) for each preset and
packing seed, and prints per run: angle, batch-means SEM, regime, wall time, sphere-steps/s; per
preset: the mean angle over the seeds with its standard error across seeds (sd / sqrt(k): the
packing-to-packing spread, which is what a yardstick needs), and its difference from the
`reference` preset when that was run too. The command line and the machine are printed first.

Trends (``--trend friction|speed|wall``), each at two levels on the chosen preset, every other
setting at the study's baseline; an effect counts as shown when it exceeds twice its standard
error (SE of a difference of two means over independent packings):

- friction: seed-seed static friction 0.2 -> 0.6 (the angle should rise);
- speed: 5 -> 15 r/min (the angle should rise);
- wall: ABS -> Q235 wall (the angle should be higher with Q235).

Examples::

    .venv/bin/python benchmarks/bench_presets.py --presets smoke --seeds 1 2 3
    .venv/bin/python benchmarks/bench_presets.py --cost --presets smoke quick reference paper
    .venv/bin/python benchmarks/bench_presets.py --presets quick reference --seeds 1 2 3 --json out.json
    .venv/bin/python benchmarks/bench_presets.py --presets smoke --trend friction --seeds 1 2 3
    .venv/bin/python benchmarks/bench_presets.py --presets smoke --set particles.shape=sphere ...
    .venv/bin/python benchmarks/bench_presets.py --offsets benchmarks/results/*_baseline.json \
        --write dem_core/preset_offsets.json

``--offsets`` runs nothing: it computes the docs' table of each preset's distance from
`reference` from committed result files (and with ``--write`` the record the DEM evaluator
reads). Not part of the test run: a `reference` run takes about an hour on 2 cores.
"""
from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

TRENDS = {
    "friction": ("pairs.seed-seed.static_friction", 0.2, 0.6, "rises"),
    "speed": ("drum.rpm", 5.0, 15.0, "rises"),
    "wall": ("drum.wall", "ABS", "Q235", "higher with Q235"),
}


def machine() -> str:
    import numba
    import numpy
    try:
        load = ", ".join(f"{v:.1f}" for v in os.getloadavg())
    except OSError:
        load = "n/a"
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return (f"{platform.node()}: {cpu}, {os.cpu_count()} CPUs, load average {load}; Python "
            f"{platform.python_version()}, numpy {numpy.__version__}, numba {numba.__version__} "
            f"({numba.config.NUMBA_NUM_THREADS} threads, layer {numba.config.THREADING_LAYER})")


def mean_se(values):
    k = len(values)
    m = sum(values) / k
    if k < 2:
        return m, None
    sd = math.sqrt(sum((v - m) ** 2 for v in values) / (k - 1))
    return m, sd / math.sqrt(k)


def run_one(preset, seed, sets, out_dir=None):
    from dem_core.presets import load_config
    from dem_core.simulate import simulate_drum
    cfg = load_config(preset, sets=sets, seed=seed)
    t0 = time.perf_counter()
    res = simulate_drum(cfg, out_dir=out_dir, progress=False, resume=False)
    wall = time.perf_counter() - t0
    sem = "  n/a" if res.angle_sem_deg is None else f"{res.angle_sem_deg:5.2f}"
    print(f"  {preset:10s} seed {seed:3d}  angle {res.angle_deg:6.2f} deg  (mean {res.angle_mean_deg:6.2f}, "
          f"SEM {sem})  {res.regime:9s}  bed rotation {res.regime_result.bed_rotation:5.2f}  "
          f"{res.n_particles} particles / {res.n_spheres} spheres  dt {res.dt_s:.3g} s  "
          f"wall {wall:7.1f} s  {res.sphere_steps_per_s:.3g} sphere-steps/s", flush=True)
    return {"preset": preset, "seed": seed, "sets": list(sets), "angle_deg": res.angle_deg,
            "angle_mean_deg": res.angle_mean_deg, "angle_sem_deg": res.angle_sem_deg,
            "regime": res.regime, "bed_rotation": res.regime_result.bed_rotation,
            "steady_detected": res.series.steady_detected, "n_particles": res.n_particles,
            "n_spheres": res.n_spheres, "dt_s": res.dt_s, "steps": res.steps, "wall_s": wall,
            "sphere_steps_per_s": res.sphere_steps_per_s, "fill_ratio": res.bed.fill_ratio,
            "bulk_density_kg_m3": res.bed.bulk_density_kg_m3, "config_hash": res.params["config_hash"],
            "notes": list(res.notes)}


def estimate(preset, sets):
    """Particles, spheres, recommended step and sphere-steps of a preset, from its set-up only
    (templates, the auto count before the fill's overfill and trim, the engine's time step)."""
    import numpy as np
    from dem_core.simulate import configure as S
    from dem_core.filling import insert_bodies, particle_templates
    from dem_core.presets import load_config
    cfg = load_config(preset, sets=sets)
    drum, filling = cfg.drum(), cfg.filling()
    table = S.interaction_table(cfg, drum)
    rng = np.random.default_rng(cfg["run.seed"])
    mat = cfg["particles.material"]
    ps = particle_templates(cfg["particles.shape"], spheres_per_seed=cfg["particles.spheres_per_seed"],
                            size=cfg["particles.size"], size_variants=cfg["particles.size_variants"],
                            sphere_diameter_m=cfg["particles.sphere_diameter_m"],
                            density=table.material(mat).density, rng=rng)
    count = cfg["particles.count"]
    n = filling.seed_count(drum, ps.mean_volume_m3) if count == "auto" else int(count)
    bodies = ps.with_count(n, rng)
    # (the bodies one insertion places are enough for the engine's step; a deep fill goes in in
    # waves, dem_core.simulate.bed._insert_bed, and jams in a single insertion: the counts are of all n)
    st = insert_bodies(bodies, drum.radius, drum.length, rng, materials=table.index(mat), min_count=0)
    eng = S.build_engine(st, table, S.drum_walls(drum), S.engine_config(cfg))
    total = cfg["time.fill_s"] + cfg["time.duration_s"]
    steps = total / eng.dt_s
    ts = eng.time_step
    print(f"  {preset:10s} {n:6d} particles {bodies.n_spheres:7d} spheres  dt {eng.dt_s:.3g} s "
          f"(limited by {ts.limited_by}; Rayleigh {ts.rayleigh_s:.3g} s, Hertz {ts.hertz_s:.3g} s)  "
          f"{total:g} s simulated -> {steps:.3g} steps, {steps * bodies.n_spheres:.3g} sphere-steps", flush=True)
    return {"preset": preset, "particles": n, "spheres": bodies.n_spheres, "dt_s": eng.dt_s,
            "steps": steps, "sphere_steps": steps * bodies.n_spheres}


def summarise(rows, label):
    angles = [r["angle_deg"] for r in rows]
    m, se = mean_se(angles)
    regimes = sorted({r["regime"] for r in rows})
    se_txt = "n/a (one seed)" if se is None else f"{se:.2f}"
    print(f"  {label}: angle {m:.2f} deg, SE over {len(rows)} packings {se_txt}; regimes {', '.join(regimes)}; "
          f"wall {sum(r['wall_s'] for r in rows) / len(rows):.0f} s per run")
    return m, se


def minus_reference(presets):
    """Add each preset's difference from `reference` (and its SE, where both have one) to
    `presets` ({name: {"angle_deg", "se_deg", ...}}) and print them."""
    ref = presets.get("reference")
    if ref is None:
        return
    print("difference from reference (preset - reference):")
    for name, v in presets.items():
        if name == "reference":
            continue
        if ref["se_deg"] is None:
            se, se_txt = None, "n/a: reference has one packing"
        elif v["se_deg"] is None:
            se, se_txt = None, f"n/a: {name} has one packing"
        else:
            se = math.hypot(v["se_deg"], ref["se_deg"])
            se_txt = f"{se:.2f}"
        v["minus_reference_deg"] = v["angle_deg"] - ref["angle_deg"]
        v["minus_reference_se_deg"] = se
        print(f"  {name}: {v['minus_reference_deg']:+.2f} deg (SE {se_txt})")


def _physics(values):
    """A configuration's values without the ``output.*`` keys, which choose the files written
    and the checkpoints taken, never the trajectory (a resumed run continues it bit for bit)."""
    return {k: v for k, v in values.items() if not k.startswith("output.")}


def committed_runs(paths):
    """The baseline runs in result files (``bench_presets.py --json`` or ``seedcal simulate
    --json``), each checked against the preset as it is now: a run whose config hash differs
    from ``load_config(preset, seed=seed)``'s (a --set, or the preset changed since) is set aside,
    unless only its ``output.*`` settings differ (a long run checkpointed more often: it is the
    preset's run, recorded under the preset's hash).
    Returns (current runs, [(file, preset, seed, why) set aside])."""
    import json
    from dem_core.presets import _flatten, load_config
    from seedcal.errors import InputError
    kept, aside = [], []
    for path in paths:
        with open(path) as fh:
            d = json.load(fh)
        if "runs" in d:
            runs = d["runs"]
        else:   # one `seedcal simulate --json`
            prm = d["params"]
            runs = [{"preset": prm["preset"], "seed": prm["provenance"]["seed"], "sets": [],
                     "config_hash": prm["config_hash"], "angle_deg": d["angle_deg"], "regime": d["regime"]}]
            try:   # (a key no longer known: compared by hash alone)
                runs[0]["values"] = _flatten(prm["config"], str(path))
            except InputError:
                pass
        for r in runs:
            cfg = load_config(r["preset"], seed=r["seed"])
            now = cfg.config_hash()
            if (not r.get("sets") and r["config_hash"] != now and "values" in r
                    and _physics(r["values"]) == _physics(cfg.values)):
                r = dict(r, config_hash=now, run_config_hash=r["config_hash"])
            r.pop("values", None)
            if r.get("sets") or r["config_hash"] != now:
                aside.append((str(path), r["preset"], r["seed"],
                              f"settings {r['sets']}" if r.get("sets") else
                              f"config {r['config_hash']} is not the preset's now ({now})"))
            else:
                kept.append(dict(r, file=str(path)))
    return kept, aside


def offsets_table(paths, write=None):
    """The docs' table: each preset's baseline angle over its committed packings and its
    distance from `reference`, from result files only (nothing is run). `write`: also write
    the record `dem_core.presets.measured_offset` reads (dem_core/preset_offsets.json)."""
    runs, aside = committed_runs(paths)
    presets = {}
    for name in sorted({r["preset"] for r in runs}, key=lambda n: (n != "reference", n)):
        rows = sorted((r for r in runs if r["preset"] == name), key=lambda r: r["seed"])
        m, se = mean_se([r["angle_deg"] for r in rows])
        presets[name] = {"angle_deg": m, "se_deg": se, "seeds": [r["seed"] for r in rows],
                         "angles_deg": [r["angle_deg"] for r in rows], "regimes": [r["regime"] for r in rows],
                         "files": sorted({r["file"] for r in rows}),
                         "config_hash": rows[0]["config_hash"], "hash_seed": rows[0]["seed"]}
    minus_reference(presets)
    print("\n| preset | packing seeds | angle_deg per packing | mean (SE over packings) | regimes | minus reference |")
    print("|---|---|---|---|---|---|")
    for name, v in presets.items():
        se = "one packing" if v["se_deg"] is None else f"{v['se_deg']:.2f}"
        if name == "reference":
            off = "-"
        else:
            ose = v.get("minus_reference_se_deg")
            off = (f"{v['minus_reference_deg']:+.2f}" + (f" +- {ose:.2f}" if ose is not None else "")
                   if "minus_reference_deg" in v else "no reference run")
        print(f"| {name} | {', '.join(map(str, v['seeds']))} | {', '.join(f'{a:.2f}' for a in v['angles_deg'])} | "
              f"{v['angle_deg']:.2f} ({se}) | {', '.join(sorted(set(v['regimes'])))} | {off} |")
    for f, name, seed, why in aside:
        print(f"set aside: {f}: {name} seed {seed}: {why}")
    if write:
        if "reference" not in presets:
            raise SystemExit("--write: no current reference run among the files")
        from seedcal import __version__
        from seedcal.atomic import write_text
        from seedcal.jsonio import dumps
        keep = ("angle_deg", "se_deg", "seeds", "angles_deg", "regimes", "files", "config_hash", "hash_seed")
        # each result file holds its own runs' machine, version, config and seed
        doc = {"measured": {"command": " ".join(["benchmarks/bench_presets.py", *sys.argv[1:]]),
                            "seedcal_version": __version__, "date": time.strftime("%Y-%m-%d")},
               "reference": {k: presets["reference"][k] for k in keep},
               "offsets": {n: {**{k: v[k] for k in keep}, "minus_reference_deg": v["minus_reference_deg"],
                               "minus_reference_se_deg": v["minus_reference_se_deg"]}
                           for n, v in presets.items() if n != "reference"}}
        write_text(write, dumps(doc, indent=1) + "\n")
        print(f"wrote {write}")
    return presets, aside


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--presets", nargs="+", default=["smoke"], help="presets to run (default smoke)")
    p.add_argument("--seeds", nargs="+", type=int, default=[1, 2, 3], help="packing seeds")
    p.add_argument("--set", action="append", default=[], dest="sets", metavar="NAME=VALUE",
                   help="extra setting for every run (repeatable)")
    p.add_argument("--trend", choices=sorted(TRENDS), action="append", default=[],
                   help="run a trend at two levels on the first preset (repeatable)")
    p.add_argument("--cost", action="store_true",
                   help="only estimate each preset's size and sphere-steps from its set-up (no steps run)")
    p.add_argument("--json", metavar="FILE", help="write every run and summary as strict JSON")
    p.add_argument("--out", metavar="DIR", help="keep each run's outputs in DIR/<preset>-<seed>")
    p.add_argument("--offsets", nargs="+", metavar="JSON",
                   help="run nothing: the table of each preset's distance from reference, from these result files")
    p.add_argument("--write", metavar="FILE", help="with --offsets: write the offsets record (dem_core/preset_offsets.json)")
    args = p.parse_args(argv)
    if args.offsets:
        offsets_table(args.offsets, args.write)
        return

    print("command: " + " ".join([Path(sys.executable).name, *sys.argv]))
    print("machine: " + machine())
    from seedcal import __version__
    print(f"seedcal {__version__}")
    report = {"command": sys.argv, "machine": machine(), "runs": [], "presets": {}, "trends": {}}

    if args.cost:
        print("set-up estimates (no steps run):")
        report["cost"] = [estimate(p_, args.sets) for p_ in args.presets]
        args.trend, args.presets = [], []

    def out_for(name, seed):
        return None if not args.out else Path(args.out) / f"{name}-{seed}"

    if not args.trend:
        for preset in args.presets:
            print(f"preset {preset}:")
            rows = [run_one(preset, s, args.sets, out_for(preset, s)) for s in args.seeds]
            report["runs"] += rows
            m, se = summarise(rows, preset)
            report["presets"][preset] = {"angle_deg": m, "se_deg": se,
                                         "regimes": sorted({r["regime"] for r in rows})}
        minus_reference(report["presets"])
    for trend in args.trend:
        key, low, high, expect = TRENDS[trend]
        preset = args.presets[0]
        print(f"trend {trend}: {key} {low} -> {high} on preset {preset} (the angle should be {expect})")
        levels = {}
        for level in (low, high):
            sets = args.sets + [f"{key}={level}"]
            rows = [run_one(preset, s, sets, out_for(f"{preset}-{trend}-{level}", s)) for s in args.seeds]
            report["runs"] += rows
            levels[level] = summarise(rows, f"{key} = {level}")
        (m0, s0), (m1, s1) = levels[low], levels[high]
        effect = m1 - m0
        se = math.hypot(s0, s1) if s0 is not None and s1 is not None else None
        shown = se is not None and effect > 2 * se
        print(f"  effect {effect:+.2f} deg, SE {'n/a' if se is None else f'{se:.2f}'}: "
              f"{'SHOWN (> 2 SE, right sign)' if shown else 'NOT shown'}")
        report["trends"][trend] = {"key": key, "low": low, "high": high, "effect_deg": effect,
                                   "se_deg": se, "shown": shown}
    if args.json:
        from seedcal.atomic import write_text
        from seedcal.jsonio import dumps
        write_text(args.json, dumps(report, indent=1) + "\n")
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
