"""dem_core.export and `seedcal export`: CSV tables that round-trip, LIGGGHTS decks that run.

References: the study's published values (data/ through `seedcal.data`: Tables 4-6 and the
calibrated set), the presets' own settings (dem_core/presets.toml), closed-form geometry (the
area of a regular polygon prism and of a regular polygon), and LIGGGHTS-PUBLIC 3.8 itself
(Debian's package: its log must report the inserted particle count and atom count, no ERROR).
"""
from __future__ import annotations

import json
import math
import re
import shutil
import subprocess

import numpy as np
import pandas as pd
import pytest

from dem_core.export import (cylinder_stl, disc_stl, export, export_case,
                             write_liggghts)
from dem_core.presets import load_config
from seedcal import data
from seedcal.errors import InputError

LIGGGHTS = shutil.which("liggghts")
YADE = shutil.which("yade")
needs_liggghts = pytest.mark.skipif(LIGGGHTS is None, reason="LIGGGHTS not installed (apt-get install liggghts)")

# a few steps of each phase: fill (and insertion), spin-up, turning with frames
SHORT = ["time.fill_s=0.002", "time.spin_up_s=0.001", "time.duration_s=0.004", "angle.frame_every_s=0.001"]


def _read(path):
    return pd.read_csv(path, comment="#")


def _facets(stl):
    """(normals (n,3), vertices (n,3,3)) of an ASCII STL."""
    normals = np.array([[float(v) for v in ln.split()[2:]] for ln in stl.splitlines()
                        if ln.strip().startswith("facet normal")])
    verts = np.array([[float(v) for v in ln.split()[1:]] for ln in stl.splitlines()
                      if ln.strip().startswith("vertex")]).reshape(-1, 3, 3)
    return normals, verts


def _area(verts):
    return 0.5 * np.linalg.norm(np.cross(verts[:, 1] - verts[:, 0], verts[:, 2] - verts[:, 0]), axis=1).sum()


# ---------------------------------------------------------------------------------------------
def test_cylinder_stl_is_the_polygon_prism():
    R, L, n, k = 0.075, 0.2, 48, 3
    normals, verts = _facets(cylinder_stl(R, 0.0, L, n, k))
    assert len(normals) == 2 * n * k
    # every vertex on the cylinder, within 0 <= z <= L
    assert np.allclose(np.hypot(verts[..., 0], verts[..., 1]), R, rtol=1e-12)
    assert verts[..., 2].min() == 0.0 and verts[..., 2].max() == pytest.approx(L, rel=1e-12)
    # lateral area of a regular n-gon prism: n * (2 R sin(pi/n)) * L
    assert _area(verts) == pytest.approx(n * 2 * R * math.sin(math.pi / n) * L, rel=1e-9)
    # normals point to the axis (inward: the particles are inside)
    centroid = verts.mean(axis=1)
    assert np.all(np.einsum("ij,ij->i", normals[:, :2], centroid[:, :2]) < 0)


def test_disc_stl_is_the_regular_polygon():
    R, n = 0.075, 64
    normals, verts = _facets(disc_stl(R, 0.02, n, inward=-1))
    # area of a regular n-gon of circumradius R: n/2 R^2 sin(2 pi / n)
    assert _area(verts) == pytest.approx(0.5 * n * R * R * math.sin(2 * math.pi / n), rel=1e-9)
    assert np.allclose(verts[..., 2], 0.02) and np.allclose(normals, [0.0, 0.0, -1.0])


# ---------------------------------------------------------------------------------------------
def test_csv_export_round_trips(tmp_path):
    res = export("smoke", "csv", tmp_path)
    case = res.case
    mats = _read(tmp_path / "materials.csv").set_index("material")
    pairs = _read(tmp_path / "pairs.csv").set_index("pair")
    # the written values are the case's, exactly
    for m in case.table.materials:
        row = mats.loc[m.name]
        assert (row.density, row.shear_modulus, row.poisson_ratio) == (m.density, m.shear_modulus, m.poisson_ratio)
    for a, b, p in case.table.pairs():
        row = pairs.loc[f"{a}-{b}"]
        assert (row.static_friction, row.rolling_friction, row.restitution) == (
            p.static_friction, p.rolling_friction, p.restitution)
    # ... and those are the study's (data/materials.toml, Table 4; calibrated_parameters.toml) and
    # the smoke preset's scaled shear modulus (presets.toml: materials.seed.shear_modulus = 1e6)
    seed = data.load_properties("materials")["seed"]
    assert mats.loc["seed", "density"] == seed["density_kg_m3"] == 489.0
    assert mats.loc["seed", "poisson_ratio"] == seed["poisson_ratio"] == 0.35
    assert mats.loc["seed", "shear_modulus"] == 1.0e6
    assert mats.loc["seed", "youngs_modulus"] == pytest.approx(2 * 1.0e6 * (1 + 0.35), rel=1e-15)  # E = 2 G (1 + nu)
    cal = data.load_properties("calibrated_parameters")["pairs"]
    for pair in ("seed-304", "seed-seed", "seed-Q235", "seed-ABS"):
        for f in ("static_friction", "rolling_friction", "restitution"):
            assert pairs.loc[pair, f] == cal[pair][f]    # e.g. seed-304: 0.32, 0.012, 0.42
    assert mats.loc["seed", "role"] == "particle" and mats.loc["304", "role"] == "wall"
    # the clump template: spheres and mass properties as the case's template
    from dem_core.shapes import load_template_csv
    t = case.particles.templates[0]
    back = load_template_csv(tmp_path / "template_0.csv", density=489.0)
    assert np.array_equal(back.sphere_radius, t.sphere_radius)
    tpl = _read(tmp_path / "templates.csv").iloc[0]
    assert (tpl.n_spheres, tpl.mass_kg) == (4, t.mass)
    assert [tpl.inertia_xx_kg_m2, tpl.inertia_yy_kg_m2, tpl.inertia_zz_kg_m2] == t.inertia.tolist()
    drum = _read(tmp_path / "drum.csv").set_index("key")["value"]
    # the smoke preset's drum: the study's 150 mm at 10 r/min (data/), a periodic slice of the
    # preset's length (presets.toml)
    assert float(drum["diameter"]) == 0.15 and float(drum["rpm"]) == 10.0
    assert float(drum["length"]) == load_config("smoke")["drum.length_m"]
    assert drum["periodic"] == "True" and int(drum["n_particles"]) == case.n_particles
    assert float(drum["dt"]) == case.dt_s
    assert load_config(config_file=tmp_path / "config.toml").config_hash() == case.config.config_hash()


def test_calibration_is_applied(tmp_path):
    from analysis.calibration.files import chosen_settings
    from analysis.study import study_parameters
    cal = {"chosen": {"E": 0.0131, "F": 0.3016, "G": 0.01},
           "parameters": [p.to_dict() for p in study_parameters()], "constants": {}}
    over = chosen_settings(cal)
    # the study's E, F, G (data/single_factor_levels.toml): seed-304 rolling, seed-seed static, seed-seed rolling
    assert over == {"pairs.seed-304.rolling_friction": 0.0131, "pairs.seed-seed.static_friction": 0.3016,
                    "pairs.seed-seed.rolling_friction": 0.01}
    res = export("smoke", "csv", tmp_path, calibration=over)
    pairs = _read(tmp_path / "pairs.csv").set_index("pair")
    assert pairs.loc["seed-304", "rolling_friction"] == 0.0131
    assert pairs.loc["seed-seed", "static_friction"] == 0.3016
    assert res.to_dict()["calibration"] == over
    with pytest.raises(InputError, match="chosen"):
        chosen_settings({"parameters": []})


def test_too_short_periodic_slice_is_refused(tmp_path):
    # a 20 mm slice is shorter than the 4-sphere seed's bounding diameter (21 mm): LIGGGHTS cannot insert it
    with pytest.raises(InputError, match="drum.length_m"):
        export(load_config("smoke", sets=["drum.length_m=0.02"]), "liggghts", tmp_path)


def test_insertion_region_of_a_deep_bed_reaches_above_its_surface(tmp_path):
    """The deck's insertion region for the presets' solid fill (30 % of the drum in seeds, a
    settled bulk fill of 0.6 at the preset's packing): the bodies' centres in the circle of radius
    R - gap - r_bound (so that no clump is placed against the wall) above the axis, reaching up
    to the top of the drum, well above the settled surface (the flat segment of fill 0.6)."""
    import re

    from dem_core.drum import bed_surface_offset
    cfg = load_config("quick")
    assert (cfg["drum.fill_basis"], cfg["drum.fill_ratio"]) == ("solid", 0.3)
    export(cfg, "liggghts", tmp_path)
    deck = (tmp_path / "in.drum").read_text()
    num = r"(-?[0-9.e-]+)"
    cyl = re.search(rf"region ins_drum cylinder z 0\. 0\. {num} {num} {num} units box", deck)
    blk = re.search(rf"region ins_above block {num} {num} {num} {num} {num} {num} units box", deck)
    assert cyl and blk and "region ins intersect 2 ins_drum ins_above" in deck
    R, phi = 0.075, cfg["drum.packing_fraction"]
    rc, floor, top = float(cyl.group(1)), float(blk.group(3)), float(blk.group(4))
    surface = bed_surface_offset(0.3 / phi, R)
    assert surface > 0.01                       # a deep bed: its surface 12 mm above the axis
    # the bounding radius of an 8-sphere seed (21 mm long) is 10.1-10.8 mm
    assert 0.064 < rc < R - 0.0101 and floor == 0.0 and top == rc
    assert top - surface > 0.035                # room above the settled bed for the last waves


# ---------------------------------------------------------------------------------------------
def _run_liggghts(folder, timeout=240):
    out = subprocess.run([LIGGGHTS, "-in", "in.drum", "-log", "log.drum"], cwd=folder, capture_output=True,
                         text=True, errors="replace", timeout=timeout)
    text = out.stdout + out.stderr
    assert out.returncode == 0 and "ERROR" not in text, text[-2000:]
    return text


@needs_liggghts
def test_liggghts_runs_the_smoke_seeds(tmp_path):
    # smoke on quick's 40 mm slice (its own 20 mm is too short for LIGGGHTS, above), 60 seeds of
    # two sizes drawn from the measured spread (two templates)
    cfg = load_config("smoke", sets=["drum.length_m=0.04", "particles.count=60", "particles.size=measured",
                                     "particles.size_variants=2", *SHORT])
    res = write_liggghts(export_case(cfg), tmp_path, settle_s=0.0)
    deck = (tmp_path / "in.drum").read_text()
    assert "rolling_friction cdt" in deck and "NOTE: seedcal's rolling model here is edem_standard" in deck
    text = _run_liggghts(tmp_path)
    # LIGGGHTS inserted every seed as a 4-sphere clump: 60 bodies, 240 atoms
    assert "a total of 60 particle templates" in text
    assert "seedcal: inserted 60 of 60 particles" in text    # the deck's own check line, from f_ins[1]
    assert re.search(r"Loop time of \S+ on 1 procs for \d+ steps with 240 atoms", text)
    # the materials it read: E = 2 G (1 + nu) of the seed (G 1 MPa, nu 0.35) and of 304 (79 GPa, 0.3)
    log = (tmp_path / "log.drum").read_text()
    assert "youngsModulus peratomtype 2700000.0 205400000000.0" in log
    from dem_core.dumps import read_liggghts
    frames = read_liggghts(tmp_path / "dump.drum")
    assert len(frames) >= 2 and all(f.n == 240 for f in frames)
    radii = np.concatenate([t.sphere_radius for t in res.case.particles.templates])
    assert len(res.case.particles.templates) == 2
    assert np.allclose(np.sort(np.unique(frames[-1].radii)), np.sort(np.unique(radii)), rtol=1e-9)
    assert "particledistribution/discrete/numberbased" in deck   # equal numbers, as seedcal draws them
    r = np.hypot(frames[-1].positions[:, 0], frames[-1].positions[:, 1]) + frames[-1].radii
    assert r.max() < 0.075 * 1.01     # inside the drum (the STL polygon; overlaps of the stiff wall)


@needs_liggghts
def test_liggghts_runs_spheres_with_end_caps(tmp_path):
    cfg = load_config("smoke", sets=["particles.shape=sphere", "drum.periodic=false", "drum.length_m=0.03",
                                     "particles.count=100", "engine.rolling_model=cdt", "engine.clip_attractive=true",
                                     *SHORT])
    res = write_liggghts(export_case(cfg), tmp_path, settle_s=0.0)
    assert {"drum_back.stl", "drum_front.stl"} <= set(res.files)
    assert res.to_dict()["materials"] == {"seed": {"atom_type": 1, "role": "particle"},
                                          "304": {"atom_type": 2, "role": "wall"},
                                          "PMMA": {"atom_type": 3, "role": "front_cap"}}
    text = _run_liggghts(tmp_path)
    assert "a total of 100 particle templates" in text
    assert re.search(r"for \d+ steps with 100 atoms", text)
    deck = (tmp_path / "in.drum").read_text()
    assert "NOTE: seedcal's rolling model" not in deck
    # the clipped normal force is LIGGGHTS's limitForce, on the particles and the meshes
    assert "pair_style gran model hertz tangential history rolling_friction cdt limitForce on" in deck
    assert re.search(r"fix walls all wall/gran .* meshes wall back front limitForce on", deck)


@needs_liggghts
def test_liggghts_starts_from_seedcals_own_bed(tmp_path):
    # bed = "seedcal": LIGGGHTS creates the spheres simulate_drum starts from (same seed, same
    # draws), with their diameters and density, and settles them for seedcal's fill
    from dem_core.dumps import read_liggghts
    from dem_core.simulate import initial_bed
    cfg = load_config("smoke", sets=["particles.shape=sphere", "drum.length_m=0.03", "particles.count=120",
                                     "engine.rolling_model=cdt", "run.seed=7", *SHORT])
    case = export_case(cfg)
    res = write_liggghts(case, tmp_path, bed="seedcal")
    deck = (tmp_path / "in.drum").read_text()
    assert "include bed.in" in deck and "fix ins" not in deck
    state, _ = initial_bed(cfg)
    bed = np.array([[float(v) for v in ln.split()[3:6]] for ln in (tmp_path / "bed.in").read_text().splitlines()
                    if ln.startswith("create_atoms")])
    assert bed.shape == (120, 3) and np.array_equal(bed, state.sphere_pos)   # repr: every bit
    assert res.phases["turning_starts_at"] == case.steps["fill"]
    text = _run_liggghts(tmp_path)
    assert "seedcal: inserted 120 of 120 particles" in text
    first = read_liggghts(tmp_path / "dump.drum")[0]
    assert first.n == 120
    np.testing.assert_allclose(first.radii, state.sphere_radius, rtol=1e-9)
    # 3 ms after the start: each sphere has fallen at most g t^2 / 2 = 44 um (+ a little contact),
    # so every atom is the bed sphere of the same id
    assert np.abs(first.positions - state.sphere_pos).max() < 1e-4
    with pytest.raises(InputError, match="only for particles.shape = sphere"):
        write_liggghts(export_case(load_config("smoke", sets=["drum.length_m=0.04", *SHORT])), tmp_path / "c",
                       bed="seedcal")


# ---------------------------------------------------------------------------------------------
def _cli(argv, capsys):
    from analysis.cli import main
    rc = main(argv)
    return rc, capsys.readouterr()


def test_cli_json_and_errors(tmp_path, capsys):
    rc, cap = _cli(["export", "--to", "csv", "--out", str(tmp_path / "x"), "--json"], capsys)
    assert rc == 0
    d = json.loads(cap.out)
    assert d["to"] == "csv" and d["n_particles"] > 0 and "pairs.csv" in d["files"]
    for argv, what in ((["--to", "foo"], "--to 'foo'"), (["--to", "yade"], "drum.periodic"),
                       (["--to", "csv", "--calibration", str(tmp_path / "none")], "no such folder"),
                       (["--to", "csv", "--set", "drum.rpm=-1"], "drum.rpm")):
        rc, cap = _cli(["export", *argv, "--out", str(tmp_path / "y")], capsys)
        assert rc == 2 and what in cap.err and len(cap.err.strip().splitlines()) == 1, cap.err


@pytest.mark.skipif(YADE is None, reason="Yade not installed (apt-get install yade)")
def test_yade_script_runs(tmp_path):
    cfg = load_config("smoke", sets=["drum.periodic=false", "drum.length_m=0.04", "particles.count=40", *SHORT])
    res = export(cfg, "yade", tmp_path)
    out = subprocess.run([YADE, "-n", "-x", "drum_yade.py"], cwd=tmp_path, capture_output=True, text=True,
                         timeout=240)
    assert out.returncode == 0, (out.stdout + out.stderr)[-2000:]
    frames = int(re.search(r"seedcal export: 40 bodies, (\d+) frames", out.stdout).group(1))
    assert frames >= 2
    from dem_core.dumps import read_csv
    fr = read_csv(tmp_path / "dump_0001.csv")
    t = res.case.particles.templates[0]
    assert fr.n == 40 * t.n_spheres       # every clump's spheres
    assert np.array_equal(np.unique(fr.radii), np.unique(t.sphere_radius))
    assert "no rolling friction" in " ".join(res.notes)


def test_liggghts_deck_writes_commands_once_the_drum_turns_before_the_turning_run():
    # benchmarks time runs there (benchmarks/bench_liggghts_drum.py, tests/test_bench_liggghts.py)
    from dem_core.export import liggghts_deck
    case = export_case(load_config("smoke", sets=["particles.shape=sphere", "drum.length_m=0.03",
                                                  "particles.count=20", *SHORT]))
    plain, _, _, phases0 = liggghts_deck(case, dump=False)
    deck, _, _, phases = liggghts_deck(case, dump=False, before_turning=["# two", "run 7", "shell true"])
    lines = deck.splitlines()
    turn = max(k for k, ln in enumerate(lines) if ln.startswith("fix turn_"))
    assert lines[turn + 1:turn + 4] == ["# two", "run 7", "shell true"]
    assert lines[turn + 4] == f"run {phases['turning']}"          # then the turning itself
    assert [ln for ln in lines if ln not in ("# two", "run 7", "shell true")] == plain.splitlines()
    assert phases == phases0
    for bad in ("run 7", ["run 7", ""], ["a\nb"], [3]):
        with pytest.raises(InputError, match="before_turning"):
            liggghts_deck(case, dump=False, before_turning=bad)
