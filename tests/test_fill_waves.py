"""Filling beyond random insertion's jam (insertion in waves), the solid fill basis, end caps
that stand still, and the new keys' neutrality for committed results."""
import json
from pathlib import Path

import numpy as np
import pytest

from dem_core import filling as F
from dem_core.drum import Drum, Filling
from dem_core.presets import load_config
from dem_core.simulate import initial_bed, simulate_drum
from seedcal.errors import InputError

from committed_baselines import BASELINE_SETS_SMOKE
from test_simulate import TINY

ROOT = Path(__file__).resolve().parents[1]
# a 40 % solid fill of the tiny drum: beyond what one random insertion places
DEEP = [s for s in TINY if not s.startswith(("output.", "time.duration_s"))] + [
    "drum.fill_basis=solid", "drum.fill_ratio=0.40", "drum.packing_fraction=0.6",
    "time.duration_s=0.2", "output.snapshots=false"]


def test_insertion_clears_the_obstacles_it_is_given():
    rng = np.random.default_rng(4)
    ps = F.particle_templates("sphere", sphere_diameter_m=0.004).with_count(60, rng)
    first = F.insert_bodies(ps, 0.025, 0.012, rng, periodic=True)
    more = F.insert_bodies(ps, 0.025, 0.012, rng, periodic=True, min_count=0,
                           obstacles=(first.sphere_pos, first.sphere_radius))
    d = more.sphere_pos[:, None, :] - first.sphere_pos[None, :, :]
    d[..., 2] -= 0.012 * np.round(d[..., 2] / 0.012)          # nearest periodic image
    gap = np.linalg.norm(d, axis=2) - more.sphere_radius[:, None] - first.sphere_radius[None, :]
    assert gap.min() > 0


def test_a_fill_beyond_one_insertion_goes_in_waves_to_its_count():
    cfg = load_config("smoke", sets=DEEP, seed=2)
    drum, fill = cfg.drum(), cfg.filling()
    ps = F.particle_templates("sphere", sphere_diameter_m=0.004)
    count = fill.seed_count(drum, ps.mean_volume_m3)
    with pytest.raises(InputError, match="only"):   # one random insertion cannot place them
        F.insert_bodies(ps.with_count(count, np.random.default_rng(0)), drum.radius, drum.length,
                        np.random.default_rng(1), periodic=True)
    res = simulate_drum(cfg, progress=False)
    assert res.n_particles == count                   # a solid fill is its count, never trimmed
    assert any("waves" in n for n in res.notes)
    assert res.bed.fill_basis == "solid"
    assert res.bed.solid_fraction == pytest.approx(0.40, rel=0.02)
    assert res.bed.fill_ratio > 0.40 / 0.74          # the bulk it settled to
    assert res.overlap_max < 0.2
    slip = res.params["slip_criterion"]
    assert slip["before"]["fill_ratio"] == pytest.approx(0.40 / 0.6)
    assert slip["settled"]["fill_ratio"] == pytest.approx(res.bed.fill_ratio)


def test_a_fill_that_fits_one_insertion_is_that_insertion_draw_for_draw():
    cfg = load_config("smoke", sets=TINY + ["drum.fill_basis=bulk"], seed=3)
    state, parts = initial_bed(cfg)
    from dem_core.simulate.bed import _draw_particles
    from dem_core.simulate.configure import interaction_table
    rng = np.random.default_rng(3)
    ps, min_count = _draw_particles(cfg, cfg.drum(), cfg.filling(), interaction_table(cfg, cfg.drum()), rng)
    direct = F.insert_bodies(ps, cfg.drum().radius, cfg.drum().length, rng, min_count=min_count,
                             periodic=True)
    assert np.array_equal(state.body_pos, direct.body_pos)
    assert np.array_equal(state.body_quat, direct.body_quat)


def test_a_fill_that_cannot_fit_is_refused_naming_the_setting():
    with pytest.raises(InputError, match="drum.packing_fraction"):
        Filling(0.5, 0.45, basis="solid")
    sets = [s for s in DEEP if not s.startswith("drum.fill_ratio")] + ["drum.fill_ratio=0.7",
                                                                       "drum.packing_fraction=0.73"]
    with pytest.raises(InputError, match="particles.count: only"):
        simulate_drum(load_config("smoke", sets=sets), progress=False)


def test_solid_fill_counts_the_seeds_volume():
    d = Drum(diameter=0.15, length=0.2, rpm=10)
    solid = Filling(0.3, 0.42, basis="solid")
    bulk = Filling(0.3, 0.42)
    v = 1e-6
    assert solid.seed_count(d, v) == round(0.3 * d.volume / v)
    assert bulk.seed_count(d, v) == round(0.3 * 0.42 * d.volume / v)
    assert solid.bulk_fill_ratio == pytest.approx(0.3 / 0.42)
    with pytest.raises(InputError, match="fill_basis"):
        Filling(0.3, basis="volume")


def test_caps_that_stand_still():
    d = Drum(diameter=0.15, length=0.2, rpm=10, caps_turn=False)
    cyl, back, front = d.walls()
    assert cyl.omega != 0
    assert np.allclose(back.omega, 0) and np.allclose(front.omega, 0)
    turning = Drum(diameter=0.15, length=0.2, rpm=10).walls()
    assert not np.allclose(turning[2].omega, 0)


def test_new_keys_at_their_old_behaviour_keep_the_committed_hashes():
    # the committed smoke baselines ran a bulk fill under the LIGGGHTS tangential law, before
    # drum.fill_basis and drum.caps_turn existed (and at smoke's old step): with those set as
    # they ran, the hash is theirs
    old = BASELINE_SETS_SMOKE
    with open(ROOT / "benchmarks" / "results" / "smoke_baseline.json") as fh:
        committed = {r["seed"]: r["config_hash"] for r in json.load(fh)["runs"] if not r.get("sets")}
    for seed, h in committed.items():
        assert load_config("smoke", seed=seed, sets=old).config_hash() == h
        assert load_config("smoke", seed=seed, sets=old + ["drum.caps_turn=true"]).config_hash() == h
    assert load_config("smoke", seed=1, sets=old[:1]).config_hash() != committed[1]   # the solid default
    assert load_config("smoke", sets=old + ["drum.caps_turn=false"], seed=1).config_hash() != committed[1]


def test_a_faceted_wall_is_planes_turning_with_the_drum():
    d = Drum(diameter=0.15, length=0.2, rpm=10, wall_facets=36)
    walls = d.walls()
    assert len(walls) == 36 + 2 and d.inner_radius == pytest.approx(0.075 * np.cos(np.pi / 36))
    for w in walls[:36]:
        p, n = np.array(w.point), np.array(w.normal)
        assert np.linalg.norm(p) == pytest.approx(d.inner_radius) and np.allclose(n, -p / np.linalg.norm(p))
        assert np.allclose(w.omega, (0, 0, d.omega))
    with pytest.raises(InputError, match="wall_facets"):
        Drum(diameter=0.15, length=0.2, rpm=10, wall_facets=2)


def test_a_faceted_wall_drags_a_bed_that_a_smooth_frictionless_wall_lets_slip():
    # no wall or cap friction at all: the smooth cylinder cannot drag the bed, a hexagon's facets
    # push it round by their geometry alone (measured: bed rotation 0.27 of the drum's against 0.002)
    def bed_rotation(facets):
        sets = [s for s in TINY if not s.startswith(("output.", "angle.slab"))] + [
            "drum.periodic=false", "angle.slab=front", "angle.slab_thickness_m=0.006", f"drum.wall_facets={facets}",
            "pairs.seed-304.static_friction=0", "pairs.seed-304.rolling_friction=0",
            "pairs.seed-PMMA.static_friction=0", "pairs.seed-PMMA.rolling_friction=0", "output.snapshots=false"]
        res = simulate_drum(load_config("smoke", sets=sets, seed=3), progress=False)
        assert res.params["drum"]["wall_facets"] == facets
        return res.regime_result.bed_rotation
    smooth, hexagon = bed_rotation(0), bed_rotation(6)
    assert abs(smooth) < 0.02 and hexagon > 0.1
