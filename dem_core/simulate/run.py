"""`simulate_drum`: one run, phase by phase (the package docstring says what each does).

`_prepare` resolves the configuration into a `_Plan` (what it fixes: drum, tables, step counts,
where the outputs go) and a `_Run` (what changes as the run goes: the engine, its bed, the
notes and the record a checkpoint keeps); then `_fill` (or `_resume_turning` from a turning
checkpoint), `_turn` with its observer `_Turning`, `_analyse` of the angle series, and
`_write_outputs`.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd

from dem_core.simulate.bed import (_RESETTLE_S, _draw_particles, _dump_positions, _insert_bed, _overlaps,
                                   _placed, _replace_bed_notes, _sphere_velocities)
from dem_core.simulate.checkpoint import (CHECKPOINT_NAME, _load_checkpoint, _parts, _parts_note, _restore,
                                          _save_checkpoint)
from dem_core.simulate.configure import (build_engine, resolve_config, engine_config, interaction_table, _steps_of,
                                         drum_walls, drum_slip_criterion, phase_steps)
from dem_core.simulate.result import DrumResult, Stopped
from dem_core.simulate.snapshot import _draw_snapshot, _snapshot_data
from seedcal.errors import InputError
from seedcal.progress import SimulationProgress

__all__ = ["simulate_drum"]


def _fmt_time(s):
    return f"{s:.3f}".rstrip("0").rstrip(".").replace(".", "p")


@dataclass(frozen=True, eq=False)
class _Plan:
    """What a run's configuration fixes before its first step: the settings, the drum, its
    tables and walls, where the outputs go, and the step counts (all whole observer intervals
    of `base` steps, about 1 ms: one interval serves the ramp, the frames, the checkpoints and
    the dumps). `fill_steps` includes a trimmed bed's re-settling (`resettle_steps`)."""

    cfg: object
    drum: object
    filling: object
    slab: object
    seed: int
    cfg_hash: str
    table: object
    walls: object
    out: Path | None
    ckpt_path: Path | None
    stop: object
    slip_before: object
    trim: bool
    count: int               # bodies inserted (before any trim)
    min_count: int | None
    dt: float
    full_omega: np.ndarray   # the walls' angular velocity once spun up
    base: int
    resettle_steps: int
    fill_steps: int
    spin_steps: int
    frame_steps: int
    turn_steps: int
    ck_steps: int
    dump_steps: dict         # step -> turning time of its dump [s]
    total_steps: int


@dataclass(eq=False)
class _Run:
    """What changes as a run goes: the engine (the trimmed bed gets a new one), its state,
    particles and configuration, the notes, the record a checkpoint keeps (`rec`: frames,
    overlap sums, the engine's wall time, the settled bed, the parts), the files written, the
    snapshots, and the progress reporters."""

    engine: object
    state: object
    particles: object
    ecfg: object
    notes: list
    loaded: tuple | None
    rec: dict = None
    files: dict = field(default_factory=dict)
    snapshots: dict = field(default_factory=dict)
    bar: SimulationProgress = None
    user_progress: object = None


# ---------------------------------------------------------------------------------------------
def _prepare(config, out_dir, resume, stop):
    """The configuration checked and resolved, the bed drawn and inserted (or a checkpoint's
    loaded), the engine built, the step counts: (`_Plan`, `_Run`)."""
    cfg = resolve_config(config)
    drum = cfg.drum()
    filling = cfg.filling()
    slab = cfg.angle_slab()
    seed = int(cfg["run.seed"])
    cfg_hash = cfg.config_hash()
    notes = []
    table = interaction_table(cfg, drum)
    if drum.periodic:
        notes.append(f"drum.periodic: a {1e3 * drum.length:g} mm axial slice of a long drum with a periodic "
                     f"axial boundary (no end caps); the angle is measured on the whole slice")
    slip_before = drum_slip_criterion(cfg, table=table)
    notes.append(slip_before.note)
    ecfg = engine_config(cfg)
    walls = drum_walls(drum)
    out = Path(out_dir) if out_dir is not None else None
    if out is not None:
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(f"--out {out}: cannot create the directory ({exc.strerror or exc})") from None
    ckpt_path = out / CHECKPOINT_NAME if out is not None else None

    rng = np.random.default_rng(seed)
    particles, min_count = _draw_particles(cfg, drum, filling, table, rng)
    trim = min_count is not None
    count = particles.n_bodies

    loaded = None
    if ckpt_path is not None and resume and ckpt_path.exists():
        loaded, why = _load_checkpoint(ckpt_path, cfg_hash)
        if why:
            notes.append(why)
    if loaded is not None:
        from dem_core.state import State
        arrays, meta = loaded
        state = State(**{k[6:]: np.ascontiguousarray(v) for k, v in arrays.items() if k.startswith("state_")})
        ecfg = replace(ecfg, dt_s=float(meta["dt_s"]))  # the step of the trimmed bed's engine
        if meta.get("phase", "turning") == "filling":      # (version-1 checkpoints: all turning)
            particles = _placed(particles, state.n_bodies)
            count = particles.n_bodies
    else:
        state, particles, wave_note = _insert_bed(cfg, drum, table, particles, rng, min_count)
        if wave_note:
            notes.append(wave_note)
        count = particles.n_bodies
    engine = build_engine(state, table, walls, ecfg)
    dt = engine.dt_s
    full_omega = engine.walls.omega.copy()
    state = engine.state
    # every step count is a multiple of `base` (about 1 ms: the spin-up ramp's update), so one
    # observer interval serves the ramp, the frames, the checkpoints and the dumps
    phases = phase_steps(cfg, dt)
    base = phases["base"]

    def steps_of(seconds, at_least=0):
        return _steps_of(seconds, base, dt, at_least)
    resettle_steps = steps_of(_RESETTLE_S, base) if trim else 0
    fill_steps = phases["fill"] + resettle_steps
    turn_steps = phases["turning"]
    ck_every = cfg["output.checkpoint_every_s"]
    ck_steps = steps_of(ck_every, base) if (ck_every and out is not None) else 0
    dump_steps = {}
    t_end = turn_steps * dt  # the turning time run (whole frame intervals)
    for t_d in cfg["output.dump_times_s"]:
        if not 0 <= t_d <= max(t_end, cfg["time.duration_s"]):
            raise InputError(f"output.dump_times_s: {t_d:g} s is outside the turning time "
                             f"0..{t_end:g} s (dump times count from the start of turning)")
        k = min(steps_of(t_d), turn_steps)
        dump_steps[fill_steps + k] = k * dt
    dump_steps[fill_steps + turn_steps] = turn_steps * dt
    plan = _Plan(cfg=cfg, drum=drum, filling=filling, slab=slab, seed=seed, cfg_hash=cfg_hash, table=table,
                 walls=walls, out=out, ckpt_path=ckpt_path, stop=stop, slip_before=slip_before, trim=trim,
                 count=count, min_count=min_count, dt=dt, full_omega=full_omega, base=base,
                 resettle_steps=resettle_steps, fill_steps=fill_steps, spin_steps=phases["spin_up"],
                 frame_steps=phases["frame_every"], turn_steps=turn_steps, ck_steps=ck_steps,
                 dump_steps=dump_steps, total_steps=fill_steps + turn_steps)
    return plan, _Run(engine=engine, state=state, particles=particles, ecfg=ecfg, notes=notes, loaded=loaded)


def _progress(progress, total_s):
    """(reporter, the caller's callable or None) for `simulate_drum`'s `progress`."""
    if callable(progress):
        return SimulationProgress(0, enabled=False), progress
    if progress is None:   # a bar on a terminal, else a line every 5 minutes (a run in the background)
        return SimulationProgress(total_s), None
    return SimulationProgress(total_s, enabled=bool(progress), tty=True), None


def _stop_here(p, r, eng, phase, wall_s, save=True):
    """Checkpoint and raise `Stopped` if a stop was asked for (between two steps: the
    state is whole here, unlike at a KeyboardInterrupt's arbitrary moment)."""
    if p.stop is None or not p.stop.is_set():
        return
    where = f"t = {eng.time_s:.6g} s (step {eng.step}, {phase})"
    if p.ckpt_path is None:   # (with an output folder a stop always checkpoints, periodic ones or not)
        raise Stopped(f"stopped at {where}; no checkpoint written (no output folder)", None, eng.time_s)
    if save:
        _save_checkpoint(p.ckpt_path, eng, r.rec, p.cfg_hash, wall_s, phase=phase)
    raise Stopped(f"stopped at {where}; checkpoint {p.ckpt_path} written: the same command "
                  f"resumes from it", p.ckpt_path, eng.time_s)


def _set_omega(p, r, step):
    """The walls' angular velocity at `step`: at rest while filling, ramped over the spin-up."""
    k = step - p.fill_steps
    f = 0.0 if k <= 0 else (1.0 if p.spin_steps == 0 or k >= p.spin_steps else k / p.spin_steps)
    r.engine.walls.omega[...] = f * p.full_omega


def _angle_of(p, eng, whole=False):
    from dem_core.angle import dynamic_angle
    st = eng.state
    return dynamic_angle(st.sphere_pos, st.sphere_radius, p.drum.radius, slab=None if whole else p.slab,
                         method=p.cfg["angle.method"], central_fraction=p.cfg["angle.central_fraction"],
                         direction=p.drum.direction)


def _write_dump(p, r, eng, t_turn):
    from dem_core import dumps
    from seedcal.provenance import stamp
    st = eng.state
    fr = dumps.ParticleFrame(_dump_positions(st, p.drum), st.sphere_radius.copy(), _sphere_velocities(st),
                             st.sphere_body.copy(), time_s=t_turn)
    stem = f"dump_t{_fmt_time(t_turn)}"
    prov = stamp(p.cfg.hash_values, p.seed)
    r.files[stem + ".csv"] = dumps.write_csv(p.out / f"{stem}.csv", fr, provenance=prov)
    if p.cfg["output.vtk"]:
        r.files[stem + ".vtk"] = dumps.write_vtk(p.out / f"{stem}.vtk", fr, title=f"seedcal drum t={t_turn:g} s")


# ---------------------------------------------------------------------------------------------
# filling
def _resume_turning(p, r):
    """The settled bed and the record of the turning so far, from a turning checkpoint."""
    from dem_core.filling import BedReport
    arrays, meta = r.loaded
    rec = r.rec
    _restore(r.engine, arrays)
    rec["frames"] = [tuple(x) for x in arrays["frames"]]
    s_, n_, m_ = arrays["overlap"]
    rec.update(ov_sum=float(s_), ov_n=int(n_), ov_max=float(m_),
               engine_wall_s=float(arrays["engine_wall_s"]), frame_errors=meta["frame_errors"],
               dumped=set(meta["dumped"]))
    if meta.get("sphere_steps_before_trim"):   # for sphere-steps/s over the whole run
        rec["sphere_steps_before_trim"] = int(meta["sphere_steps_before_trim"])
    bd = dict(meta["bed"])
    bd["notes"] = tuple(bd["notes"])
    rec["bed"] = BedReport(**bd)
    r.notes.append(f"resumed from {p.ckpt_path} at t = {r.engine.time_s:.4g} s (step {r.engine.step})")


def _fill(p, r):
    """Fill: settle the inserted bed with the drum at rest (or go on from a filling checkpoint),
    number it in space, trim it to the fill ratio and re-settle, measure it, and checkpoint the
    settled bed."""
    from dem_core.filling import measure_bed
    from dem_core.neighbours import space_order
    rec, engine = r.rec, r.engine
    if r.loaded is not None:   # killed while filling: the bed goes on settling from there
        arrays, _ = r.loaded
        _restore(engine, arrays)
        rec["engine_wall_s"] = float(arrays["engine_wall_s"])
        r.notes.append(f"resumed from {p.ckpt_path} while filling, at t = {engine.time_s:.4g} s "
                       f"(step {engine.step})")
    else:
        engine.walls.omega[...] = 0.0  # the drum is at rest while the bed settles
    t0 = time.perf_counter()
    settle_end = p.fill_steps - p.resettle_steps   # the bed is then numbered in space and trimmed

    def fill_obs(eng):
        r.bar(eng.time_s, eng.time_s, "filling")
        if r.user_progress:
            r.user_progress(eng.time_s - p.fill_steps * p.dt, eng.time_s, p.total_steps * p.dt)
        if eng.step < settle_end:   # (a trimmed bed re-settling is not a filling checkpoint)
            _stop_here(p, r, eng, "filling", rec["engine_wall_s"] + time.perf_counter() - t0)

    def fill_checkpoint(eng):   # a big drum's fill is hours of CPU: not lost to a kill
        if eng.step < settle_end:
            _save_checkpoint(p.ckpt_path, eng, rec, p.cfg_hash,
                             rec["engine_wall_s"] + time.perf_counter() - t0, phase="filling")
    observers = [(p.base, fill_obs)] + ([(p.ck_steps, fill_checkpoint)] if p.ck_steps else [])
    engine.stop = p.stop   # looked at every few hundred steps: a stop is prompt at any step
    engine.run(settle_end - engine.step, observers=observers)
    _stop_here(p, r, engine, "filling", rec["engine_wall_s"] + time.perf_counter() - t0)
    # the settled bed numbered in space (LIGGGHTS's atom sort; springs kept): neighbours are
    # near in memory, and the threads' shares of bodies are slabs that few pairs cross
    order = space_order(engine.state)
    engine.renumber(order)
    r.particles = replace(r.particles, body_template=r.particles.body_template[order])
    trim_note = None
    if p.trim:
        trim_note = _trim(p, r)
        r.engine.stop = None   # the short re-settling runs to its end: its end is the bed measured
        r.engine.run(p.resettle_steps, observers=[(p.base, fill_obs)])
    rec["engine_wall_s"] += time.perf_counter() - t0
    rec["bed"] = measure_bed(r.engine.state, r.particles, p.drum, p.filling, direction=p.drum.direction)
    if trim_note:
        rec["bed"] = _replace_bed_notes(rec["bed"], trim_note)
    # the settled bed: a run killed later never fills again (the fill is a large part of a big
    # drum's cost); and a stop asked for while re-settling stops here, with this checkpoint
    if p.ck_steps or (p.ckpt_path is not None and p.stop is not None and p.stop.is_set()):
        _save_checkpoint(p.ckpt_path, r.engine, rec, p.cfg_hash)
    _stop_here(p, r, r.engine, "turning", None, save=False)   # asked for while re-settling


def _trim(p, r):
    """The settled bed trimmed to the fill ratio (a new engine on the bodies kept, at the same
    step and time); returns the note that says what was done."""
    from dem_core.filling import FILL_OVERFILL, ParticleSet, select_bodies, trim_to_fill
    engine, particles, filling = r.engine, r.particles, p.filling
    keep, f0, f1 = trim_to_fill(engine.state, p.drum, filling.fill_ratio, direction=p.drum.direction)
    if keep.all():
        return (f"filling: the bed of {int(p.count)} particles settled to a fill ratio of {f0:.3f}, at "
                f"or below the target {filling.fill_ratio:.3f}: nothing trimmed; lower "
                "drum.packing_fraction")
    step = engine.step
    r.rec["sphere_steps_before_trim"] = engine.state.n_spheres * step
    r.state = select_bodies(engine.state, keep)
    r.particles = ParticleSet(particles.templates, particles.body_template[keep], particles.shape,
                              particles.sizes_m, particles.volumes_m3, particles.density, particles.notes)
    r.ecfg = replace(r.ecfg, dt_s=p.dt)
    r.engine = build_engine(r.state, p.table, p.walls, r.ecfg)
    r.engine.walls.omega[...] = 0.0
    r.engine.step, r.engine.time_s = step, step * p.dt
    return (f"filling: {int(p.count)} particles inserted (up to {100 * FILL_OVERFILL:.0f} % over the "
            f"assumed packing fraction's {p.min_count}), settled to a fill ratio of {f0:.3f}, trimmed to "
            f"{int(keep.sum())} (fill {f1:.3f} for the target {filling.fill_ratio:.3f}) and "
            f"re-settled for {p.resettle_steps * p.dt:.3g} s")


# ---------------------------------------------------------------------------------------------
# turning
class _Turning:
    """The turning's observer, every `base` steps: the spin-up ramp, an angle frame (angle, flow
    measures, overlaps) every `frame_steps` after the spin-up, the dumps, the periodic
    checkpoints, the progress, and a stop asked for. `t0`: the turning's start (wall clock)."""

    def __init__(self, p, r):
        from dem_core.angle_series import flow_metrics
        self.p, self.r, self.t0, self.flow_metrics = p, r, None, flow_metrics

    def __call__(self, eng):
        p, r, rec = self.p, self.r, self.r.rec
        step = eng.step
        k = step - p.fill_steps
        if k <= p.spin_steps + p.base:
            _set_omega(p, r, step)
        t_turn = k * p.dt
        if k >= p.spin_steps and (k - p.spin_steps) % p.frame_steps == 0:
            try:
                res = _angle_of(p, eng)
            except InputError:
                rec["frame_errors"] += 1
            else:
                st = eng.state
                v = _sphere_velocities(st)
                # the regime is judged on the whole drum, as `angle_series.analyse_frames` does for
                # dumps (so `seedcal angle` on this run's dumps judges it the same way)
                fit = res.fit if p.slab is None else _angle_of(p, eng, whole=True).fit
                fm = self.flow_metrics(st.sphere_pos, v, st.sphere_radius, p.drum.radius, p.drum.omega, fit,
                                       direction=p.drum.direction)
                ov = _overlaps(eng)
                if ov.size:
                    rec["ov_sum"] += float(ov.sum())
                    rec["ov_n"] += int(ov.size)
                    rec["ov_max"] = max(rec["ov_max"], float(ov.max()))
                rec["frames"].append((t_turn, res.angle_deg, fm.bed_rotation, fm.surface_speed,
                                      fm.profile_deviation, fm.n_passive, fm.n_surface, res.fit.n_fit))
        if p.out is not None and step in p.dump_steps and step not in rec["dumped"]:
            _write_dump(p, r, eng, p.dump_steps[step])
            rec["dumped"].add(step)
        if p.ck_steps and k > 0 and k % p.ck_steps == 0:
            # with the turning's wall time so far: a run resumed from here reports its
            # sphere-steps per second over all its steps and all their time
            _save_checkpoint(p.ckpt_path, eng, rec, p.cfg_hash, rec["engine_wall_s"] + time.perf_counter() - self.t0)
        r.bar(eng.time_s, eng.time_s, "turning")
        if r.user_progress:
            r.user_progress(t_turn, eng.time_s, p.total_steps * p.dt)
        _stop_here(p, r, eng, "turning", rec["engine_wall_s"] + time.perf_counter() - self.t0)
        return False


def _turn(p, r, filled):
    """Spin up and turn to the end (the start snapshot first, unless resumed while turning)."""
    engine = r.engine
    remaining = p.total_steps - engine.step
    start_png = p.out / "snapshot_start.png" if p.out is not None else None
    if p.out is not None and p.cfg["output.snapshots"]:
        if not filled:
            try:
                res0 = _angle_of(p, engine)
            except InputError:
                res0 = None
            r.snapshots["start"] = _snapshot_data(engine, p.drum, res0, 0.0)
            _draw_snapshot(start_png, r.snapshots["start"], "start (settled bed)")
        if start_png.exists():
            r.files["snapshot_start.png"] = start_png
    _set_omega(p, r, engine.step)
    observer = _Turning(p, r)
    observer.t0 = time.perf_counter()
    engine.stop = p.stop
    try:
        engine.run(remaining, observers=[(p.base, observer)])
    finally:
        r.rec["engine_wall_s"] += time.perf_counter() - observer.t0
        r.bar.close()
    _stop_here(p, r, engine, "turning", r.rec["engine_wall_s"])


# ---------------------------------------------------------------------------------------------
# analysis and outputs
def _analyse(p, r):
    """The angle frames, the steady part, the regime and the reported angle (package docstring):
    (frames, times, angles, series, regime result, Froude number)."""
    from dem_core import angle_series as AS
    rec, notes = r.rec, r.notes
    frames = pd.DataFrame(rec["frames"], columns=["t_s", "angle_deg", "bed_rotation", "surface_speed",
                                                  "profile_deviation", "n_passive", "n_surface", "n_fit"])
    if rec["frame_errors"]:
        notes.append(f"{rec['frame_errors']} frame(s) had no measurable surface and were skipped")
    if len(frames) < 2:
        raise InputError(f"time.duration_s: {len(frames)} angle frame(s) after the spin-up; lengthen "
                         f"time.duration_s or shorten angle.frame_every_s")
    t_arr, a_arr = frames["t_s"].to_numpy(), frames["angle_deg"].to_numpy()
    first = AS.analyse_angle_series(t_arr, a_arr)
    steady = slice(first.steady_index, None)
    metrics = [AS.FlowMetrics(*row) for row in frames[["bed_rotation", "surface_speed", "profile_deviation",
                                                       "n_passive", "n_surface"]].iloc[steady].itertuples(index=False)]
    froude = p.drum.froude()
    try:
        reg = AS.classify_regime(metrics, froude=froude)
    except InputError as exc:
        raise InputError(f"angle: cannot classify the flow regime ({exc}); the bed has no passive "
                         f"part or no surface layer in the steady frames") from None
    series = AS.analyse_angle_series(t_arr, a_arr, regime=reg.regime)
    if reg.regime == "slipping":
        notes.append(f"SLIPPING BED: {reg.reason}; it is held by wall friction and slides on the wall, "
                     f"so angle_deg ({series.angle_deg:.1f} deg) is a wall-friction angle, NOT a dynamic "
                     f"angle of repose")
    notes += list(series.notes)
    return frames, t_arr, a_arr, series, reg, froude


def _params(p, r, slip_settled):
    """Everything that defined the run (`DrumResult.params`)."""
    from seedcal.provenance import stamp
    return {"preset": p.cfg.preset, "config": p.cfg.to_dict(), "config_hash": p.cfg_hash,
            "drum": p.drum.to_dict(), "filling": p.filling.to_dict(), "particles": r.particles.to_dict(),
            "interactions": p.table.to_dict(), "time_step": r.engine.time_step.to_dict(),
            "engine": r.ecfg.to_dict(), "slab_m": None if p.slab is None else list(p.slab),
            "turning_started_at_s": p.fill_steps * p.dt, "provenance": stamp(p.cfg.hash_values, p.seed),
            "slip_criterion": {"before": p.slip_before.to_dict(), "settled": slip_settled.to_dict()},
            "parts": r.rec["parts"]}


def _write_outputs(p, r, frames):
    """angle_series.csv and the end snapshot (result.json is written last, by `simulate_drum`)."""
    from seedcal.atomic import atomic_path
    from seedcal.provenance import stamp
    out = p.out
    with atomic_path(out / "angle_series.csv") as tmp:
        with open(tmp, "w", encoding="utf-8", newline="") as fh:
            for k, v in stamp(p.cfg.hash_values, p.seed).items():
                fh.write(f"# {k} = {v}\n")
            frames.to_csv(fh, index=False, float_format="%.10g", lineterminator="\n")
    r.files["angle_series.csv"] = out / "angle_series.csv"
    if p.cfg["output.snapshots"]:
        try:
            res1 = _angle_of(p, r.engine)
        except InputError:
            res1 = None
        r.snapshots["end"] = _snapshot_data(r.engine, p.drum, res1, p.turn_steps * p.dt)
        _draw_snapshot(out / "snapshot_end.png", r.snapshots["end"], "end")
        r.files["snapshot_end.png"] = out / "snapshot_end.png"
    r.files["result.json"] = out / "result.json"


# ---------------------------------------------------------------------------------------------
def simulate_drum(config=None, *, out_dir=None, progress=None, resume=True, stop=None,
                  on_start=None) -> DrumResult:
    """Run the drum simulation of `config` (`dem_core.simulate`'s docstring) and measure its
    dynamic angle.

    Parameters
    ----------
    config : SimulationConfig (`dem_core.presets.load_config`) or a preset name (default smoke)
    out_dir : path, optional
        Directory for the outputs (angle series CSV, dumps, snapshots, result.json,
        checkpoint); None: nothing is written and no checkpoint kept.
    progress : bool or callable, optional
        True: a progress bar on stderr; None: the bar if stderr is a terminal, else a progress
        line every 5 minutes of wall time (a run in the background); False: none
        (`seedcal.progress.SimulationProgress`). A callable ``progress(t_s, done_s, total_s)``
        is called every millisecond of simulated time instead (it may raise to abort the run:
        the last checkpoint stays).
    resume : bool
        Resume from ``out_dir/checkpoint.npz`` when it belongs to the same configuration.
    stop : threading.Event, optional
        Once set (by a signal handler, another thread), the run writes a checkpoint at the next
        millisecond of simulated time and raises `Stopped` (`seedcal simulate` sets it on
        SIGTERM and Ctrl-C); while the trimmed bed re-settles, at the end of that instead.

    on_start : callable, optional
        ``on_start(slip_criterion)`` once the configuration has passed every check and the bed
        is inserted, before the first step (`seedcal simulate` prints the criterion then, so that
        a refused configuration still gets its one-line error).

    Raises `InputError` (naming the setting) for a bad configuration, and
    `dem_core.engine.SimulationError` (naming the step, time and body) when the run blows up.
    """
    t_start = time.perf_counter()
    p, r = _prepare(config, out_dir, resume, stop)
    if on_start is not None:
        on_start(p.slip_before)
    r.rec = {"frames": [], "ov_sum": 0.0, "ov_n": 0, "ov_max": 0.0, "engine_wall_s": 0.0,
             "frame_errors": 0, "dumped": set(), "turn_step0": p.fill_steps, "bed": None,
             "parts": _parts(r.loaded, p.dt)}
    r.bar, r.user_progress = _progress(progress, p.total_steps * p.dt)

    filled = r.loaded is not None and r.loaded[1].get("phase", "turning") == "turning"
    if filled:
        _resume_turning(p, r)
    else:
        _fill(p, r)
    bed = r.rec["bed"]
    r.notes += list(bed.notes)
    slip_settled = drum_slip_criterion(p.cfg, table=p.table, fill_ratio=bed.fill_ratio)
    if slip_settled.flows != p.slip_before.flows or p.filling.basis == "solid":
        r.notes.append(f"settled bed: {slip_settled.note}")

    _turn(p, r, filled)
    frames, t_arr, a_arr, series, reg, froude = _analyse(p, r)
    notes, rec, engine = r.notes, r.rec, r.engine
    notes += engine.notes   # a contact faster than the step was set for (dem_core.engine)
    steps = engine.step
    ov_mean = rec["ov_sum"] / rec["ov_n"] if rec["ov_n"] else 0.0
    pre = rec.get("sphere_steps_before_trim", 0)
    sphere_steps = pre + r.state.n_spheres * (steps - (p.fill_steps - p.resettle_steps if pre else 0))
    sps = sphere_steps / rec["engine_wall_s"] if rec["engine_wall_s"] > 0 else 0.0
    params = _params(p, r, slip_settled)
    why = _parts_note(rec["parts"])
    if why:
        notes.append(why)

    if p.out is not None:
        _write_outputs(p, r, frames)
    result = DrumResult(
        angle_deg=series.angle_deg, angle_mean_deg=series.angle_mean_deg, angle_max_deg=series.angle_max_deg,
        angle_std_deg=series.angle_std_deg, angle_sem_deg=series.angle_sem_deg, regime=reg.regime,
        froude=froude, angle_series=tuple(zip(t_arr.tolist(), a_arr.tolist())),
        n_particles=r.state.n_bodies, n_spheres=r.state.n_spheres, dt_s=p.dt, steps=steps,
        simulated_s=steps * p.dt, wall_s=time.perf_counter() - t_start, sphere_steps_per_s=sps,
        overlap_mean=ov_mean, overlap_max=rec["ov_max"], params=params, notes=tuple(notes),
        series=series, regime_result=reg, bed=bed, frames=frames, files=r.files, snapshots=r.snapshots)
    if p.out is not None:
        from seedcal.atomic import write_text
        from seedcal.jsonio import dumps as jdumps
        write_text(p.out / "result.json", jdumps(result.to_dict()) + "\n")
    return result
