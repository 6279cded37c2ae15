"""The bed: its particles drawn from the run's seed (templates, then each body's template), their
random insertion in waves (`_insert_bed`), the bed a run starts from (`initial_bed`), and the
spheres' velocities, dump positions and overlaps now."""
from __future__ import annotations

import math

import numpy as np

from dem_core.simulate.configure import build_engine, resolve_config, engine_config, interaction_table, drum_walls
from seedcal.errors import InputError

__all__ = ["initial_bed", "draw_templates"]
_RESETTLE_S = 0.1                   # settling after the bed was trimmed to the fill ratio [s]
_WAVE_SETTLE_S = 0.3                # settling of each insertion wave before the next (a drop across a 150 mm drum takes 0.17 s) [s]
_MAX_WAVES = 12                     # insertion waves before a fill that does not fit is refused


def draw_templates(cfg, table, rng):
    """The particle templates (`dem_core.filling.particle_templates`), the first draws from `rng`
    of a run: an export drawing them from the same seed gets the simulation's templates."""
    from dem_core.filling import particle_templates
    return particle_templates(cfg["particles.shape"], spheres_per_seed=cfg["particles.spheres_per_seed"],
                              size=cfg["particles.size"], size_variants=cfg["particles.size_variants"],
                              sphere_diameter_m=cfg["particles.sphere_diameter_m"],
                              density=table.material(cfg["particles.material"]).density, rng=rng)


def _draw_particles(cfg, drum, filling, table, rng, count=None):
    """The particles `simulate_drum` inserts, drawn from `rng` in its order (the templates, then
    each body's template): (particles with their count, min_count), min_count None unless
    ``particles.count = auto``, which overfills by `filling.FILL_OVERFILL` to trim the settled
    bed to the fill ratio later (`dem_core.filling`, 4b) and accepts a jam at min_count.
    `count` (an int) overrides ``particles.count``."""
    from dem_core.filling import FILL_OVERFILL
    particles = draw_templates(cfg, table, rng)
    count = cfg["particles.count"] if count is None else int(count)
    trim = count == "auto" and filling.basis == "bulk"   # a solid fill is its count: never trimmed
    if count == "auto" and not trim:
        count = filling.seed_count(drum, particles.mean_volume_m3)
    if trim:
        count = filling.seed_count(drum, particles.mean_volume_m3)
    filling.check_count(drum, count, particles.mean_volume_m3)
    min_count = None
    if trim:
        min_count = int(count)
        count = int(math.ceil(count * (1 + FILL_OVERFILL)))
    return particles.with_count(int(count), rng), min_count


def _insert_bed(cfg, drum, table, particles, rng, min_count):
    """`simulate_drum`'s random insertion of `particles` (the draws after `_draw_particles`):
    (state, particles, note), both cut to the bodies placed when an overfill jammed.

    Random sequential addition into the empty drum jams near a solid fraction of 0.3 of its
    volume, short of deep fills (a 70 % bulk fill, or 30 % of the drum's volume in seeds). So the
    fill goes in waves: what fits is inserted, settles for `_WAVE_SETTLE_S` with the drum at rest
    (the same engine and walls as the run), and the next bodies are inserted above it, clear of
    the settled spheres, until every body is placed (or, with `min_count`, until a wave places
    none and at least `min_count` are in). A fill that fits in one wave is the single insertion
    it always was, draw for draw. `note` (None for one wave) says how many waves it took; a run
    killed during the waves inserts them again (they are before the first checkpoint)."""
    from dem_core.filling import ParticleSet, insert_bodies
    from dem_core.state import build_state
    mat = table.index(cfg["particles.material"])
    need = particles.n_bodies if min_count is None else int(min_count)
    state = insert_bodies(particles, drum.inner_radius, drum.length, rng, materials=mat, min_count=0,
                          periodic=drum.periodic)
    placed = state.n_bodies
    waves, settled_s = 1, 0.0
    while placed < particles.n_bodies and waves < _MAX_WAVES:
        ecfg = engine_config(cfg)
        engine = build_engine(state, table, drum_walls(drum), ecfg)
        engine.walls.omega[...] = 0.0
        n_steps = max(1, int(round(_WAVE_SETTLE_S / engine.dt_s)))
        engine.run(n_steps)
        settled_s += n_steps * engine.dt_s
        st = engine.state
        rest = ParticleSet(particles.templates, particles.body_template[placed:], particles.shape,
                           particles.sizes_m, particles.volumes_m3, particles.density, particles.notes)
        new = insert_bodies(rest, drum.inner_radius, drum.length, rng, materials=mat, min_count=0,
                            periodic=drum.periodic, obstacles=(st.sphere_pos, st.sphere_radius))
        if new is None:
            if placed >= need:
                break
            solid = float(np.sum(particles.volumes_m3[particles.body_template[:placed]]))
            raise InputError(
                f"particles.count: only {placed} of {need} particles fit the drum after {waves} insertion "
                f"waves (solid fraction {solid / drum.volume:.2f} of the drum reached); lower "
                f"drum.fill_ratio, drum.packing_fraction or particles.count")
        waves += 1
        k = new.n_bodies
        state = build_state(particles.templates, np.vstack([st.body_pos, new.body_pos]),
                            np.vstack([st.body_quat, new.body_quat]),
                            velocities=np.vstack([st.body_vel, new.body_vel]),
                            angular_velocities=np.vstack([st.body_angvel, new.body_angvel]),
                            body_template=particles.body_template[:placed + k], materials=mat)
        placed += k
    if placed < need:
        raise InputError(f"particles.count: only {placed} of {need} particles fit the drum in {_MAX_WAVES} "
                         f"insertion waves; lower drum.fill_ratio, drum.packing_fraction or particles.count")
    note = None
    if waves > 1:
        note = (f"filling: {placed} particles inserted in {waves} waves (each wave settled "
                f"{_WAVE_SETTLE_S:g} s with the drum at rest before the next; {settled_s:.3g} s in all, "
                f"before time.fill_s)")
    return state, _placed(particles, placed), note


def _placed(particles, n):
    """`particles` cut to its first `n` bodies: those `insert_bodies` placed when an overfill
    jammed (it places them in order), as a bed resumed from a filling checkpoint holds."""
    if n == particles.n_bodies:
        return particles
    from dem_core.filling import ParticleSet
    return ParticleSet(particles.templates, particles.body_template[:n], particles.shape,
                       particles.sizes_m, particles.volumes_m3, particles.density, particles.notes)


def initial_bed(config=None, count=None):
    """The bed `simulate_drum` starts from for this configuration and seed, before it settles:
    (`dem_core.state.State` at rest, `dem_core.filling.ParticleSet`). The same draws in the same
    order, so another code can start from seedcal's own insertion (`dem_core.export`). `count`
    (an int) overrides ``particles.count``: with ``auto`` seedcal overfills and trims its settled
    bed, which another code cannot, so a deck passes its own count (then not simulate's bed)."""
    cfg = resolve_config(config)
    drum = cfg.drum()
    table = interaction_table(cfg, drum)
    rng = np.random.default_rng(int(cfg["run.seed"]))
    particles, min_count = _draw_particles(cfg, drum, cfg.filling(), table, rng, count)
    state, particles, _ = _insert_bed(cfg, drum, table, particles, rng, min_count)
    return state, particles


def _replace_bed_notes(bed, first_note):
    from dataclasses import replace
    notes = [first_note] + [n for n in bed.notes if "drum.packing_fraction" not in n or "trimmed" in first_note]
    return replace(bed, notes=tuple(notes))


# ---------------------------------------------------------------------------------------------
# the spheres now
def _sphere_velocities(st):
    b = st.sphere_body
    arm = st.sphere_pos - st.body_pos[b]
    return st.body_vel[b] + np.cross(st.body_angvel[b], arm)


def _dump_positions(st, drum):
    """Sphere centres for a dump [m]; in a periodic slice each sphere's z wrapped into [0, length)."""
    pos = st.sphere_pos.copy()
    if drum.periodic:
        L = drum.length
        pos[:, 2] -= L * np.floor(pos[:, 2] / L)
        pos[pos[:, 2] >= L, 2] -= L   # round-off at the upper end
    return pos


def _overlaps(engine):
    """Relative overlaps of the touching sphere pairs now (delta / smaller radius)."""
    if engine.pairs.shape[0] == 0:
        return np.zeros(0)
    d = engine.pair_overlap
    r = engine.state.sphere_radius
    rel = d / np.minimum(r[engine.pairs[:, 0]], r[engine.pairs[:, 1]])
    return rel[d > 0]
