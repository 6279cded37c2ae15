"""A run's set-up from its configuration: the configuration itself, the interaction table, the
walls, the engine's configuration and the engine, the phases' step counts (`phase_steps`) and
the drum's slip criterion before it runs (`drum_slip_criterion`, `dem_core.slip`)."""
from __future__ import annotations

from seedcal.errors import InputError

__all__ = ["resolve_config", "interaction_table", "drum_walls", "engine_config", "build_engine", "phase_steps",
           "drum_slip_criterion"]
_RAMP_EVERY_S = 1e-3                # spin-up ramp update and observer interval [s]


def resolve_config(config):
    """`config` as a `dem_core.presets.SimulationConfig`: a preset name is loaded, None is smoke."""
    from dem_core import presets
    if isinstance(config, str):
        return presets.load_config(config)
    if config is None:
        return presets.load_config("smoke")
    if not isinstance(config, presets.SimulationConfig):
        raise InputError("config: expected a preset name or a dem_core.presets.SimulationConfig "
                         "(dem_core.presets.load_config)")
    return config


def interaction_table(cfg, drum):
    """The run's `dem_core.materials.InteractionTable`: the configured pair set with the run's
    material overrides; every material the particles, wall and caps name must be in it."""
    from dem_core.materials import InteractionTable
    table = InteractionTable.default(cfg["interactions.pairs"])
    for name, value in cfg.material_overrides():
        table = table.set(name, value)
    particle = cfg["particles.material"]
    try:
        table.index(particle)
    except InputError:
        raise InputError(f"particles.material: unknown material {particle!r}; known: "
                         f"{', '.join(table.names)}") from None
    for key, mat in (("drum.wall", drum.wall_material), ("drum.front_cap", drum.front_cap_material),
                     ("drum.back_cap", drum.back_cap)):
        if drum.periodic and key != "drum.wall":
            continue
        try:
            table.index(mat)
        except InputError:
            raise InputError(f"{key}: unknown material {mat!r}; known: {', '.join(table.names)}") from None
        if not table.has_pair(particle, mat):
            raise InputError(f"{key}: no contact properties for {particle}-{mat}; set them with "
                             f"--set pairs.{particle}-{mat}.restitution=... (and static_friction, "
                             f"rolling_friction)")
    return table


def drum_walls(drum):
    """The drum's walls: cylinder and end caps, or the cylinder alone for a periodic slice."""
    return drum.walls()


def engine_config(cfg):
    """The `dem_core.engine.EngineConfig` of a configuration (step, periodic axis, gravity, laws,
    threads)."""
    from dem_core.engine import EngineConfig
    dt = cfg["time.dt_s"]
    threads = cfg["engine.threads"]
    drum = cfg.drum()
    return EngineConfig(dt_s=None if dt == "auto" else float(dt),
                        period_z_m=drum.length if drum.periodic else 0.0,
                        gravity_m_s2=tuple(cfg["engine.gravity_m_s2"]),
                        rolling_model=cfg["engine.rolling_model"],
                        wall_rolling=cfg["engine.wall_rolling"],
                        tangential_limit=cfg["engine.tangential_limit"],
                        clip_attractive=cfg["engine.clip_attractive"],
                        safety=cfg["time.safety"],
                        threads=None if threads == "auto" else int(threads))


def build_engine(state, table, walls, ecfg):
    """The `dem_core.engine.Engine` of a run; a time-step error names ``time.dt_s``."""
    from dem_core.engine import Engine
    try:
        return Engine(state, table, walls, ecfg)
    except InputError as exc:
        msg = str(exc)
        if msg.startswith("time step"):
            raise InputError(f"time.dt_s: {msg}") from None
        raise


def _steps_of(seconds, base, dt, at_least=0):
    """Steps of `dt` in `seconds`, a whole number of `base` (the observer interval), >= at_least."""
    return max(at_least, base * int(round(seconds / (base * dt))))


def phase_steps(cfg, dt) -> dict:
    """The step counts of a run's phases at step `dt` [s], in whole observer intervals (``base``,
    about 1 ms): ``fill`` (before any trim's re-settling), ``spin_up``, ``frame_every``,
    ``frames`` and ``turning`` (spin-up and the frames: it ends on a frame), ``total`` (fill and
    turning). One rule for `simulate_drum` and the decks `dem_core.export` writes."""
    base = max(1, int(round(_RAMP_EVERY_S / dt)))
    fill = _steps_of(cfg["time.fill_s"], base, dt)
    spin = _steps_of(cfg["time.spin_up_s"], base, dt)
    frame = _steps_of(cfg["angle.frame_every_s"], base, dt, base)
    # the turning ends on a frame (the duration is rounded to whole frame intervals after spin-up)
    n_frames = int(round((cfg["time.duration_s"] - spin * dt) / (frame * dt)))
    if n_frames < 1:
        raise InputError(f"time.duration_s: {cfg['time.duration_s']:g} s leaves no turning time after "
                         f"the spin-up of {cfg['time.spin_up_s']:g} s")
    turning = spin + n_frames * frame
    return {"base": base, "fill": fill, "spin_up": spin, "turning": turning, "frame_every": frame,
            "frames": n_frames, "total": fill + turning}


def drum_slip_criterion(config=None, *, table=None, fill_ratio=None, target_angle_deg=None):
    """The analytic slip criterion (`dem_core.slip`) of a configuration's drum before it runs:
    the wall friction its bed needs to stand at the target angle (default the study's physical
    angle, data/target_angle.toml) at its bulk fill (`fill_ratio`, default the configured one, or
    for a solid fill its estimate at the assumed packing fraction)."""
    from dem_core.slip import slip_criterion
    from seedcal import data
    cfg = resolve_config(config)
    drum = cfg.drum()
    filling = cfg.filling()
    table = interaction_table(cfg, drum) if table is None else table
    mu_w = table.pair(cfg["particles.material"], drum.wall_material).static_friction
    target = data.load_properties("target_angle")["angle_deg"] if target_angle_deg is None else target_angle_deg
    basis = ("settled" if fill_ratio is not None else
             "bulk" if filling.basis == "bulk" else
             f"solid {filling.fill_ratio:g} at packing {filling.packing_fraction:g}")
    return slip_criterion(filling.bulk_fill_ratio if fill_ratio is None else fill_ratio, mu_w, target,
                          fill_basis=basis)
