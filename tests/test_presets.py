"""Presets and configuration loading (dem_core.presets, dem_core/presets.toml).

References: the study's set-up as data (data/simulation_settings.toml: 150 x 200 mm drum,
1.5 us step, 10 s; data/target_angle.toml: 10 r/min, 304, 30 %), the study's text sections 3
and 4.3.1/4.3.3, and the documented key list docs/simulate-config.md.
"""
import re
from pathlib import Path

import pytest

from dem_core import presets as P
from seedcal.errors import InputError

DOCS = Path(__file__).resolve().parents[1] / "docs" / "simulate-config.md"


def test_every_preset_loads_and_the_study_values_come_from_data():
    assert set(P.PRESETS) <= set(P.preset_names())
    paper = P.load_config("paper")
    # the study: "inner diameter of 150 mm and an axial length of 200 mm" (section 3),
    # "10 r/min ... 304 Stainless Steel ... 30%" (4.3.1), "time step set to 1.5 us and the total
    # simulation duration to 10 s" (4.3.3)
    assert paper["drum.diameter_m"] == pytest.approx(0.150)
    assert paper["drum.length_m"] == pytest.approx(0.200)
    assert paper["drum.rpm"] == 10.0 and paper["drum.wall"] == "304"
    assert paper["drum.fill_ratio"] == pytest.approx(0.30)
    assert paper["time.dt_s"] == pytest.approx(1.5e-6) and paper["time.duration_s"] == 10.0
    assert paper["particles.spheres_per_seed"] == 32
    assert paper.sources["drum.rpm"].startswith("study: data/target_angle.toml")
    assert paper.material_overrides() == []  # the study's materials as loaded from data/
    for name in P.PRESETS:
        cfg = P.load_config(name)
        assert cfg["description"] and cfg["simplifies"], name
        cfg.drum(), cfg.filling()


def test_inheritance_chain():
    ref, quick, smoke = (P.load_config(n) for n in ("reference", "quick", "smoke"))
    assert ref.material_overrides() == [("seed.shear_modulus", 1.0e6)]
    assert ref["time.dt_s"] == "auto" and ref["drum.periodic"] is False
    assert quick["drum.periodic"] is True and quick["drum.length_m"] == 0.04
    assert quick.material_overrides() == ref.material_overrides()  # inherited from reference
    assert smoke["drum.length_m"] == 0.025 and smoke["drum.periodic"] is True  # from quick
    assert smoke.sources["drum.periodic"] == "preset quick"
    assert len(smoke.drum().walls()) == 1


def test_set_overrides_and_value_parsing():
    cfg = P.load_config("smoke", sets=["drum.rpm=15", "drum.wall=ABS", "output.dump_times_s=[1.0, 2.5]",
                                       "pairs.seed-304.rolling_friction=0.02", "drum.periodic=false"],
                        seed=7)
    assert cfg["drum.rpm"] == 15.0 and cfg["drum.wall"] == "ABS"
    assert cfg["output.dump_times_s"] == [1.0, 2.5]
    assert ("seed-304.rolling_friction", 0.02) in cfg.material_overrides()
    assert cfg["run.seed"] == 7 and cfg.sources["run.seed"] == "--seed"
    assert cfg.drum().back_cap == "ABS"  # back cap follows the wall
    assert P.parse_set("drum.wall=ABS") == ("drum.wall", "ABS")
    assert P.parse_set("x= 3") == ("x", 3)


@pytest.mark.parametrize("sets,match", [
    (["drum.rmp=10"], r"unknown key 'drum.rmp' \(did you mean 'drum.rpm'\?\)"),
    (["drum.rpm=0"], "--set: drum.rpm = 0 must be > 0"),
    (["drum.rpm=-5"], "drum.rpm"),
    (["drum.fill_ratio=1"], "drum.fill_ratio = 1 must be < 1"),
    (["drum.fill_ratio=0"], "drum.fill_ratio"),
    (["drum.rpm=fast"], "drum.rpm = 'fast' is not a number"),
    (["particles.spheres_per_seed=2.5"], "whole number"),
    (["particles.shape=cube"], "not one of seed, sphere"),
    (["materials.seed.colour=1"], "unknown field 'colour'"),
    (["pairs.seed-304.restitution=1.5"], "restitution = 1.5 must be <= 1"),
    (["time.dt_s=study", "time.safety=study"], "time.safety = 'study'"),
    (["engine.gravity_m_s2=[0, -9.81]"], "3 numbers"),
    (["noequals"], "NAME=VALUE"),
    (["angle.slab_thickness_m=0.5"], "slab thickness"),
    (["drum.periodic=true"], "needs a front cap"),
])
def test_bad_settings_name_the_key(sets, match):
    with pytest.raises(InputError, match=match):
        P.load_config("reference", sets=sets)


def test_unknown_preset():
    with pytest.raises(InputError, match="unknown preset 'fast'; known: paper"):
        P.load_config("fast")


def test_config_file_round_trip(tmp_path):
    cfg = P.load_config("quick", sets=["drum.rpm=5", "materials.seed.density=500"])
    path = tmp_path / "run.toml"
    path.write_text(cfg.to_toml())
    back = P.load_config(None, config_file=path)
    assert back.values == cfg.values
    assert back.config_hash() == cfg.config_hash()


def test_config_file_with_preset_and_errors(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text('preset = "smoke"\n[drum]\nrpm = 15\n[pairs."seed-seed"]\nstatic_friction = 0.6\n')
    cfg = P.load_config(None, config_file=f)
    assert cfg.preset == "smoke" and cfg["drum.rpm"] == 15.0
    assert cfg["pairs.seed-seed.static_friction"] == 0.6
    f.write_text("[drum]\nspeed = 15\n")
    with pytest.raises(InputError, match=r"c.toml: unknown key 'drum.speed'"):
        P.load_config(None, config_file=f)
    f.write_text("[drum\n")
    with pytest.raises(InputError, match="not valid TOML"):
        P.load_config(None, config_file=f)
    with pytest.raises(InputError, match="cannot read"):
        P.load_config(None, config_file=tmp_path / "missing.toml")


def test_defaults_hold_every_key_and_docs_list_every_key():
    import tomllib
    with P._presets_file().open("rb") as fh:
        defaults = P._flatten(tomllib.load(fh)["defaults"], "defaults")
    assert set(defaults) == set(P.SCHEMA)
    text = DOCS.read_text(encoding="utf-8")
    documented = set(re.findall(r"^\| `([^`]+)` \|", text, flags=re.M))
    assert documented - set(P.PRESETS) == set(P.SCHEMA) | set(P.DYNAMIC_SCHEMA)
    # the presets themselves are described in one place, docs/presets.md (simulate-config.md links it)
    presets_doc = (DOCS.parent / "presets.md").read_text(encoding="utf-8")
    assert "(presets.md)" in text
    for name in P.PRESETS:
        assert f"| `{name}` |" in presets_doc
