"""A runnable LIGGGHTS-PUBLIC 3.8 deck of a case (`liggghts_deck`, `write_liggghts`). Part of
`dem_core.export` (its docstring describes the formats)."""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from dem_core.export.case import (
    _E_HARD,
    _E_SOFT,
    _LIGGGHTS_LIMITS,
    DECK_NAME,
    DUMP_NAME,
    ExportResult,
    _f,
    _seedcal_bed,
)
from dem_core.export.files import _enclosing_radius, _prepare, _primes, _stamp_line
from dem_core.export.stl import _segments_for, cylinder_stl, disc_stl
from seedcal import atomic
from seedcal.errors import InputError

if TYPE_CHECKING:
    from dem_core.export.case import DrumCase


def _matrix(table, field_name, types):
    """Row-major peratomtypepair values; pairs nobody gave (wall-wall: never in contact) get a
    placeholder (friction 0, restitution 0.5)."""
    vals = []
    for a in types:
        for b in types:
            if table.has_pair(a, b):
                vals.append(getattr(table.pair(a, b), field_name))
            else:
                vals.append(0.5 if field_name == "restitution" else 0.0)
    return " ".join(_f(v) for v in vals)


def contact_model(clip_attractive=False) -> tuple:
    """(model, settings) of seedcal's law in LIGGGHTS for ``pair_style gran MODEL SETTINGS`` and
    ``fix wall/gran MODEL <wall spec> SETTINGS`` (a wall takes its settings after the mesh or
    primitive): Hertz-Mindlin, tangential history (the truncated spring), CDT rolling friction;
    settings ``limitForce on`` when the damped normal force is clipped at zero, else ""."""
    return "model hertz tangential history rolling_friction cdt", ("limitForce on" if clip_attractive else "")


def material_commands(table, types) -> tuple:
    """(global flags, property commands) for materials `types` in atom-type order (1, 2, ...):
    ``soft_particles`` / ``hard_particles`` where a Young's modulus lies outside LIGGGHTS's
    5 MPa..1 GPa, and the ``fix property/global`` of youngsModulus (E = 2 G (1 + nu)),
    poissonsRatio, coefficientRestitution, coefficientFriction, coefficientRollingFriction."""
    mats = [table.material(m) for m in types]
    E = [m.youngs_modulus for m in mats]
    flags = (["soft_particles yes"] if min(E) < _E_SOFT else []) + (["hard_particles yes"] if max(E) > _E_HARD else [])
    n = len(types)
    cmds = ["# Young's modulus E = 2 G (1 + nu) from seedcal's shear modulus G",
            f"fix m1 all property/global youngsModulus peratomtype {' '.join(_f(e) for e in E)}",
            f"fix m2 all property/global poissonsRatio peratomtype {' '.join(_f(m.poisson_ratio) for m in mats)}",
            f"fix m3 all property/global coefficientRestitution peratomtypepair {n} {_matrix(table, 'restitution', types)}",
            f"fix m4 all property/global coefficientFriction peratomtypepair {n} {_matrix(table, 'static_friction', types)}",
            f"fix m5 all property/global coefficientRollingFriction peratomtypepair {n} "
            f"{_matrix(table, 'rolling_friction', types)}"]
    return flags, cmds


def sphere_file(local, radius) -> str:
    """A ``particletemplate/multisphere`` sphere file: "x y z r" per line [m], exact reprs."""
    return "".join(f"{x!r} {y!r} {z!r} {r!r}\n" for (x, y, z), r in
                   zip(np.asarray(local, dtype=float).tolist(), np.asarray(radius, dtype=float).tolist()))


def multisphere_template(fix_id, seed, path, template, density, inertia_tensor=None, atom_type=1,
                         multisphere_type=1) -> str:
    """``fix particletemplate/multisphere`` of `template` (a `RigidTemplate`, spheres in `path`)
    with seedcal's union mass and inertia (``use_density``: volume = mass / density), so that
    LIGGGHTS does not estimate them by Monte Carlo; `inertia_tensor` (3x3) for a template
    written in a rotated frame, default the principal moments; `multisphere_type`: unique per
    template (LIGGGHTS refuses two templates of one type)."""
    I = np.diag(template.inertia) if inertia_tensor is None else np.asarray(inertia_tensor, dtype=float)
    return (f"fix {fix_id} all particletemplate/multisphere {int(seed)} atom_type {int(atom_type)} density constant "
            f"{_f(density)} nspheres {template.n_spheres} ntry 1000000 spheres file {path} scale 1.0 "
            f"type {int(multisphere_type)} "
            f"mass {_f(template.mass)} inertia_tensor {_f(I[0, 0])} {_f(I[0, 1])} {_f(I[0, 2])} {_f(I[1, 1])} "
            f"{_f(I[1, 2])} {_f(I[2, 2])} use_density")


def _insertion_plan(case, rb, gap, wave_fraction, settle_s) -> dict:
    """LIGGGHTS's insertion of `case`'s particles (bounding radius `rb`): waves into the drum's
    upper part, each wave falling out of the region before the next (random sequential insertion
    of the whole count at once jams well below it, with bounding spheres). The region holds the
    bodies' centres: the circle of radius R - gap - rb (all_in alone let clumps be placed
    against the wall, and their tip spheres were pushed through the mesh), above a floor at the
    settled surface plus a bounding radius, or at the axis if that is lower. A deep bed (a solid
    fill of 0.3 is about 0.7 bulk) grows into the region, and the overlap checks then place each
    wave in the room left above the bed's current surface, up to the top of the drum. Returns
    the region, the waves and their steps; InputError if the drum has no room."""
    cfg, drum = case.config, case.drum
    R, L = drum.radius, drum.length
    rc = R - gap - rb
    yb = min(case.filling.surface_offset(drum) + rb, 0.0)
    if rc <= 0 or rc - yb < 2 * rb or L - 2 * gap <= 2 * rb:
        raise InputError(f"drum: {1e3 * drum.diameter:g} x {1e3 * L:g} mm has no room to insert particles of "
                         f"bounding radius {1e3 * rb:.3g} mm")
    box_z = (0.0, L) if drum.periodic else (gap, L - gap)
    c = yb / rc                              # the region: the circle's segment above yb
    area = rc * rc * (math.acos(c) - c * math.sqrt(1 - c * c))
    region_volume = area * (box_z[1] - box_z[0] - 2 * rb)
    per_wave = max(1, min(case.n_particles, int(wave_fraction * region_volume / case.particles.mean_volume_m3)))
    g_ = float(np.linalg.norm(cfg["engine.gravity_m_s2"])) or 9.81
    every = max(1, int(math.ceil(math.sqrt(2 * (rc - yb) / g_) / case.dt_s)))
    waves = int(math.ceil(case.n_particles / per_wave))
    # a wave may place fewer than asked (no room found in ntry_mc tries: 472 of 583 seeds in one
    # 2-rank run, and late waves of a deep bed find part of the region taken); fix insert then
    # goes on inserting every `every` steps until the whole count is in (LIGGGHTS'
    # FixInsert::pre_exchange), so the insertion run allows spare waves; it stops inserting once
    # the count is reached and the rest of the run is settling
    spare = max(2, int(math.ceil(0.5 * waves)))
    return {"radius": rc, "y": (yb, rc), "z": box_z, "per_wave": per_wave, "every": every, "waves": waves,
            "spare": spare, "insert_steps": (waves + spare) * every,
            "settle_steps": int(math.ceil(settle_s / case.dt_s))}


def liggghts_deck(case: DrumCase, *, segments=None, processors=None, dump=True, before_turning=(),
                  settle_s=0.3, wave_fraction=0.12, bed="insert") -> tuple:
    """(deck text, {auxiliary file name: text}, notes, phases) of the LIGGGHTS case of `case`.

    segments : facets of the cylinder (default: `_segments_for`); processors : "Px Py Pz" or
    None (LIGGGHTS's choice); dump : write the angle frames during the turning; before_turning :
    LIGGGHTS commands (one line each; ``#`` lines are comments) written once the drum turns at
    full speed, before the turning run (benchmarks/bench_liggghts_drum.py times runs there, each
    "Loop time" line timing one run alone); settle_s : settling after the last
    insertion wave, at least [s] (the fill lasts ``time.fill_s`` or longer); wave_fraction : solid
    fraction of the insertion box filled by one wave (more: fewer waves, but LIGGGHTS may place
    fewer than asked; it says so in its log); bed : "insert" (LIGGGHTS inserts the particles
    in waves, as above) or "seedcal" (spheres only: LIGGGHTS starts from seedcal's own random
    insertion, the bed `simulate_drum` starts from, `_seedcal_bed`, written to ``bed.in``, and
    settles it for ``time.fill_s`` as seedcal does; settle_s and wave_fraction then do nothing),
    so that both codes settle the same initial bed.
    """
    if not (isinstance(wave_fraction, (int, float)) and 0 < wave_fraction < 0.5):
        raise InputError(f"wave_fraction: {wave_fraction!r} must be in (0, 0.5)")
    if not (isinstance(settle_s, (int, float)) and math.isfinite(settle_s) and settle_s >= 0):
        raise InputError(f"settle_s: {settle_s!r} must be >= 0 [s]")
    if isinstance(before_turning, str) or not all(isinstance(c, str) and c.strip() and "\n" not in c
                                                   for c in before_turning):
        raise InputError(f"before_turning: {before_turning!r} must be a sequence of one-line LIGGGHTS commands")
    if bed not in ("insert", "seedcal"):
        raise InputError(f"bed: {bed!r} is not 'insert' or 'seedcal'")
    if bed == "seedcal" and case.particles.shape != "sphere":
        raise InputError("bed = 'seedcal': only for particles.shape = sphere (the deck places clumps "
                         "through fix insert, not at given positions)")
    cfg, drum, st = case.config, case.drum, case.steps
    types = case.materials
    tid = {m: i + 1 for i, m in enumerate(types)}
    tpls = case.particles.templates
    r_min = min(float(t.sphere_radius.min()) for t in tpls)
    r_max = max(float(t.sphere_radius.max()) for t in tpls)
    n_seg = _segments_for(drum.radius, r_min, segments)
    sag = drum.radius * (1 - math.cos(math.pi / n_seg))
    R, L = drum.radius, drum.length
    width = 2 * math.pi * R / n_seg
    axial = max(1, int(math.ceil(L / (4 * width))))   # triangles at most ~4:1
    aux = {"drum_wall.stl": cylinder_stl(R, 0.0, L, n_seg, axial, "drum_wall")}
    if not drum.periodic:
        aux["drum_back.stl"] = disc_stl(R, 0.0, n_seg, 1, "drum_back")
        aux["drum_front.stl"] = disc_stl(R, L, n_seg, -1, "drum_front")
    multi = case.particles.shape != "sphere"
    for k, t in enumerate(tpls):
        if multi:
            aux[f"template_{k}.txt"] = sphere_file(t.sphere_local, t.sphere_radius)
    seeds = _primes(15485863 + 1000 * int(cfg["run.seed"]), len(tpls) + 2)
    margin = 2 * r_max + 1e-3
    zlo, zhi = (0.0, L) if drum.periodic else (-margin, L + margin)
    gap = 0.02 * r_min
    rb = max(_enclosing_radius(t) for t in tpls)   # LIGGGHTS's bounding sphere of a template
    if drum.periodic and L <= 2 * rb + 2 * r_min:
        # LIGGGHTS inserts nothing into a (sub-)domain shorter than a body's bounding diameter,
        # and a body longer than the periodic box would touch its own image
        raise InputError(f"drum.length_m: the periodic slice of {1e3 * L:g} mm is not longer than the particles' "
                         f"bounding diameter plus a sphere ({1e3 * (2 * rb + 2 * r_min):.3g} mm): LIGGGHTS cannot "
                         f"insert them; set drum.length_m above that")
    if bed == "seedcal":   # seedcal's bed, settled for seedcal's fill: no insertion phase
        plan, fill_steps = None, st["fill"]
    else:
        plan = _insertion_plan(case, rb, gap, wave_fraction, settle_s)
        fill_steps = max(st["fill"], plan["insert_steps"] + plan["settle_steps"])
    omega = abs(drum.omega)
    axis = f"0. 0. {1 if drum.direction > 0 else -1}."
    flags, mat_cmds = material_commands(case.table, types)
    model, settings = contact_model(cfg["engine.clip_attractive"])
    tail = f" {settings}" if settings else ""
    meshes = [m for m in ("wall", "back", "front") if f"drum_{m}.stl" in aux]
    mesh_type = {"wall": tid[drum.wall_material]}
    if not drum.periodic:
        mesh_type.update(back=tid[drum.back_cap], front=tid[drum.front_cap_material])
    g = np.asarray(cfg["engine.gravity_m_s2"], dtype=float)
    gmag = float(np.linalg.norm(g))
    gdir = " ".join(_f(c) for c in (g / gmag if gmag > 0 else np.array([0.0, -1.0, 0.0])))
    rm = cfg["engine.rolling_model"]
    L_ = []
    w = L_.append
    w(f"# seedcal drum case (preset {cfg.preset}, config hash {cfg.config_hash()}), written by dem_core.export")
    w(f"# {_stamp_line(case)}")
    if case.calibration_warning:
        w(f"# {case.calibration_warning}")
    w("# coordinates as seedcal's: drum axis z (0 <= z <= length), gravity along -y; SI units")
    w(f"# {drum.summary()}")
    if rm != "cdt":
        w(f"# NOTE: seedcal's rolling model here is {rm} (EDEM's); LIGGGHTS has none such: rolling_friction cdt")
        w("#       (lever R*, relative angular velocity) is used. engine.rolling_model = cdt runs this law in seedcal.")
    tl = cfg["engine.tangential_limit"]
    if tl not in _LIGGGHTS_LIMITS:
        w(f"# NOTE: seedcal's tangential limit {tl} has no LIGGGHTS counterpart (LIGGGHTS truncates the spring;"
          " engine.tangential_limit = liggghts_truncate_spring runs this law in seedcal)")
    if drum.periodic:
        w("# periodic in z: an axial slice of a long drum, no end caps")
    w(f"# the wall is a {n_seg}-gon: its largest gap to the cylinder is {sag * 1e6:.3g} um "
      f"({100 * sag / r_min:.2g} % of the smallest sphere radius)")
    w("echo log")   # the log records every command (what was read, for checks)
    w("atom_style sphere")
    w("atom_modify map array sort 0 0")
    w(f"boundary f f {'p' if drum.periodic else 'f'}")
    w("newton off")
    w("communicate single vel yes")
    if processors:
        w(f"processors {processors}")
    w("units si")
    for flag in flags:
        w(flag)
    w(f"region domain block {_f(-R - margin)} {_f(R + margin)} {_f(-R - margin)} {_f(R + margin)} "
      f"{_f(zlo)} {_f(zhi)} units box")
    w(f"create_box {len(types)} domain")
    # 0.4 r_min for every shape: LIGGGHTS's faster skin in the side-by-side benchmark (on 2
    # ranks, 32-sphere seeds ran at 8.6e6 sphere-steps/s with it and 6.7e6 with seedcal's 0.8
    # for clumps; benchmarks/bench_liggghts_drum.py), so each code runs at its own best skin
    w(f"neighbor {_f(0.4 * r_min)} bin")
    w("neigh_modify delay 0")
    w("# materials as atom types: " + ", ".join(f"{tid[m]} = {m} ({case.roles[m]})" for m in types))
    for c in mat_cmds:
        w(c)
    w(f"pair_style gran {model}{tail}")
    w("pair_coeff * *")
    w(f"timestep {_f(case.dt_s)}")
    w(f"fix gravi all gravity {_f(gmag)} vector {gdir}")
    for m in meshes:
        w(f"fix {m} all mesh/surface file drum_{m}.stl type {mesh_type[m]}")
    w(f"fix walls all wall/gran {model} mesh n_meshes {len(meshes)} meshes {' '.join(meshes)}{tail}")
    rho = case.particles.density
    if bed == "seedcal":
        state, _ = _seedcal_bed(case)
        aux["bed.in"] = _bed_commands(state, rho, _stamp_line(case))
        w(f"# the bed: seedcal's own random insertion of {state.n_bodies} spheres (bed.in), settled as seedcal's")
        w("include bed.in")
    else:
        pnames = []
        for k, t in enumerate(tpls):
            if multi:
                w(multisphere_template(f"pts{k}", seeds[k], f"template_{k}.txt", t, rho, multisphere_type=k + 1))
            else:
                w(f"fix pts{k} all particletemplate/sphere {seeds[k]} atom_type 1 density constant {_f(rho)} "
                  f"radius constant {_f(t.sphere_radius[0])}")
            pnames.append(f"pts{k} {_f(1.0 / len(tpls))}")
        # numberbased: seedcal draws each body's template uniformly by number (plain 'discrete' is by mass)
        w(f"fix pdd1 all particledistribution/discrete/numberbased {seeds[-2]} {len(tpls)} {' '.join(pnames)}")
        rad, (yb, yt), (z0, z1) = plan["radius"], plan["y"], plan["z"]
        every, per_wave = plan["every"], plan["per_wave"]
        # the centres' circle above the floor yb: a cylinder intersected with a block
        w(f"region ins_drum cylinder z 0. 0. {_f(rad)} {_f(z0)} {_f(z1)} units box")
        w(f"region ins_above block {_f(-rad)} {_f(rad)} {_f(yb)} {_f(yt)} {_f(z0)} {_f(z1)} units box")
        w("region ins intersect 2 ins_drum ins_above")
        orient = " orientation random" if multi else ""
        w(f"# {case.n_particles} particles in {plan['waves']} wave(s) of {per_wave}, one every {every} steps "
          f"({plan['spare']} spare waves in case some fall short)")
        w(f"fix ins all insert/rate/region seed {seeds[-1]} distributiontemplate pdd1 nparticles {case.n_particles} "
          f"particlerate {_f(per_wave / (every * case.dt_s))} insert_every {every} overlapcheck yes all_in yes "
          f"vel constant 0. 0. 0.{orient} region ins ntry_mc 100000")
    w("fix integr all multisphere" if multi else "fix integr all nve/sphere")
    w("thermo_style custom step atoms ke")
    w(f"thermo {max(1, st['fill'] // 10)}")
    w("thermo_modify lost ignore norm no flush yes")   # flushed: progress visible while it runs
    if bed == "seedcal":
        w(f"# fill: settling with the drum at rest ({fill_steps} steps, seedcal's fill)")
        w(f"run {fill_steps}")
        w("variable placed equal atoms")
        w(f'print "seedcal: inserted ${{placed}} of {case.n_particles} particles"')
    else:
        ins_steps = plan["insert_steps"]
        w(f"# fill: insertion ({ins_steps} steps), then settling with the drum at rest (to step {fill_steps})")
        w(f"run {ins_steps}")
        w("variable placed equal f_ins[1]")   # the count fix insert placed (its global vector)
        w(f'print "seedcal: inserted ${{placed}} of {case.n_particles} particles"')
        w("unfix ins")
        if fill_steps > ins_steps:
            w(f"run {fill_steps - ins_steps}")
    w(f"# spin-up: the angular velocity ramps linearly to {_f(omega)} rad/s over {st['spin_up']} steps "
      "(seedcal: in 1 ms steps)")
    if st["spin_up"] > 0:
        # a formula in `time` (LIGGGHTS evaluates the variable between runs, where ramp() fails)
        w(f"variable wramp equal {_f(omega)}*(time-{_f(fill_steps * case.dt_s)})/{_f(st['spin_up'] * case.dt_s)}")
        for m in meshes:
            w(f"fix spin_{m} all move/mesh mesh {m} rotate/variable origin 0. 0. 0. axis {axis} omega v_wramp")
        w(f"run {st['spin_up']}")
        for m in meshes:
            w(f"unfix spin_{m}")
    w(f"# turning at {drum.rpm:g} r/min (period {_f(60.0 / drum.rpm)} s)")
    for m in meshes:
        w(f"fix turn_{m} all move/mesh mesh {m} rotate origin 0. 0. 0. axis {axis} period {_f(60.0 / drum.rpm)}")
    for command in before_turning:
        w(command)
    if dump:
        w(f"# one frame every {st['frame_every']} steps ({_f(st['frame_every'] * case.dt_s)} s): x y z radius for "
          f"dem_core.angle")
        w(f"dump dmp all custom {st['frame_every']} {DUMP_NAME} id x y z vx vy vz radius")
        w('dump_modify dmp sort id format "%d %.10g %.10g %.10g %.10g %.10g %.10g %.10g"')
    w(f"run {st['turning'] - st['spin_up']}")
    notes = []
    if rm != "cdt":
        notes.append(f"engine.rolling_model = {rm}: LIGGGHTS has no such model; the deck uses rolling_friction cdt "
                     f"(lever R*, relative angular velocity); set engine.rolling_model = cdt for the same law in seedcal")
    if tl not in _LIGGGHTS_LIMITS:
        notes.append(f"engine.tangential_limit = {tl}: LIGGGHTS 3.8 truncates the spring at the Coulomb "
                     f"limit (liggghts_truncate_spring); the deck cannot reproduce {tl}")
    if cfg["engine.wall_rolling"] != "own":
        notes.append(f"engine.wall_rolling = {cfg['engine.wall_rolling']}: LIGGGHTS's rolling friction against a "
                     "wall uses the particle's own angular velocity (engine.wall_rolling = own); the deck cannot "
                     "take it relative to the wall's rotation")
    if drum.periodic:
        notes.append("drum.periodic: a periodic boundary in z (boundary f f p)")
    notes += [f"the wall is a {n_seg}-gon of {axial} ring(s): largest gap to the cylinder {sag * 1e6:.3g} um "
             f"({100 * sag / r_min:.2g} % of the smallest sphere radius)",
             (f"LIGGGHTS starts from seedcal's own random insertion (bed.in) and settles it for {fill_steps} steps, "
              f"as seedcal does" if bed == "seedcal" else
              f"LIGGGHTS fills for {fill_steps} steps ({_f(fill_steps * case.dt_s)} s: {plan['waves']} insertion "
              f"wave(s), {plan['spare']} spare ones, and >= {settle_s:g} s of settling), seedcal for {st['fill']} (its random "
              f"insertion places the whole count at once)") + "; both count the angle series' time from the start "
             "of turning"]
    phases = {"fill": fill_steps, "spin_up": st["spin_up"],
              "turning": st["turning"] - st["spin_up"], "turning_starts_at": fill_steps}
    return "\n".join(L_) + "\n", aux, notes, phases


def _bed_commands(state, density, stamp) -> str:
    """LIGGGHTS commands that create `state`'s spheres (atom type 1, at rest) with their
    diameters and `density` (diameter before density: LIGGGHTS sets each mass from both)."""
    lines = [f"# seedcal's random insertion: {state.n_spheres} spheres; {stamp}"]
    for x, y, z in state.sphere_pos.tolist():
        lines.append(f"create_atoms 1 single {x!r} {y!r} {z!r} units box")
    d = 2.0 * state.sphere_radius
    if np.all(d == d[0]):
        lines.append(f"set group all diameter {float(d[0])!r}")
    else:   # atom ids follow the order of creation
        lines += [f"set atom {k + 1} diameter {v!r}" for k, v in enumerate(d.tolist())]
    lines.append(f"set group all density {_f(density)}")
    return "\n".join(lines) + "\n"


def write_liggghts(case: DrumCase, out_dir, **options) -> ExportResult:
    """Write the LIGGGHTS deck of `case` (`liggghts_deck` options) and its STL and template
    files into `out_dir`, each atomically; run it with ``liggghts -in in.drum`` from there."""
    out = _prepare(out_dir)
    deck, aux, notes, phases = liggghts_deck(case, **options)
    files = {}
    for name, text in aux.items():
        files[name] = atomic.write_text(out / name, text)
    files["config.toml"] = atomic.write_text(out / "config.toml", case.config.to_toml())
    files[DECK_NAME] = atomic.write_text(out / DECK_NAME, deck)
    return ExportResult("liggghts", str(out), files, case, case.notes + tuple(notes), phases)
