"""The drum and its filling (dem_core.drum): closed-form geometry and the study's set-up.

References: the study, section 3 ("inner diameter of 150 mm and an axial length of 200 mm"),
section 4.3.1 (10 r/min, 304 stainless, 30 %), issue 5 ("one revolution at 10 r/min is 6 s");
circle and circular-segment areas in closed form.
"""
import math

import numpy as np
import pytest

from dem_core.drum import Drum, Filling, bed_surface_offset, study_drum, study_filling
from seedcal.errors import InputError


def test_study_drum_from_data():
    d = study_drum()
    assert (d.diameter, d.length, d.rpm, d.wall_material) == (0.150, 0.200, 10.0, "304")
    assert d.front_cap_material == "PMMA" and d.back_cap == "304"
    assert d.revolution_s == pytest.approx(6.0)
    # pi (0.075 m)^2 (0.2 m) = 3.5343e-3 m^3
    assert d.volume == pytest.approx(3.5343e-3, rel=1e-4)
    assert d.omega == pytest.approx(math.pi / 3, rel=1e-15)  # 10 r/min = pi/3 rad/s
    # (pi/3)^2 * 0.075 / 9.80665 = 0.0083868
    assert d.froude() == pytest.approx(0.0083868, rel=1e-4)
    # the back cap follows the wall unless set
    assert study_drum(wall_material="ABS").back_cap == "ABS"
    assert study_drum(wall_material="ABS", back_cap_material="Q235").back_cap == "Q235"
    assert study_drum(wall_material="stainless steel").wall_material == "304"  # alias


def test_seed_count_of_the_study_fill():
    # 30 % of 3.5343e-3 m^3 at packing fraction 0.5, seeds of 0.11548 g / 489 kg/m^3 = 2.3616e-7 m^3:
    # 0.3 * 3.5343e-3 * 0.5 / 2.3616e-7 = 2244.7 -> 2245 seeds (259 g at the thousand-kernel weight)
    d, f = study_drum(), study_filling()
    v_seed = 0.11548e-3 / 489.0
    assert f.fill_ratio == 0.30
    assert f.seed_count(d, v_seed) == 2245
    assert f.fill_ratio_of(d, 2245, v_seed) == pytest.approx(0.30, rel=1e-3)
    assert f.bulk_density(489.0) == pytest.approx(244.5)


def test_bed_surface_offset_closed_form():
    R = 0.075
    assert bed_surface_offset(0.5, R) == pytest.approx(0.0, abs=1e-15)
    # a chord at d = R/2 above the axis leaves R^2 (pi/3 - sqrt(3)/4) above it
    fill = 1 - (math.pi / 3 - math.sqrt(3) / 4) / math.pi
    assert bed_surface_offset(fill, R) == pytest.approx(R / 2, rel=1e-12)
    assert bed_surface_offset(1 - fill, R) == pytest.approx(-R / 2, rel=1e-12)
    assert study_filling().surface_offset(study_drum()) < 0


def test_surface_offset_of_a_solid_fill_is_at_its_bulk_fill():
    # 30 % of the drum in seeds at a packing of 0.5 is a settled bulk fill of 0.6: above the axis
    drum = study_drum()
    solid = Filling(0.3, packing_fraction=0.5, basis="solid")
    assert solid.surface_offset(drum) == pytest.approx(bed_surface_offset(0.6, drum.radius), rel=1e-12)
    assert solid.surface_offset(drum) > 0
    assert Filling(0.6, packing_fraction=0.5).surface_offset(drum) == pytest.approx(solid.surface_offset(drum))


def test_walls():
    d = study_drum()
    w = d.walls()
    assert [x.kind_name for x in w] == ["cylinder", "disc", "disc"]
    cyl, back, front = w
    assert cyl.material == "304" and back.material == "304" and front.material == "PMMA"
    assert back.point[2] == 0.0 and back.normal == (0.0, 0.0, 1.0)          # into the drum
    assert front.point[2] == 0.2 and front.normal == (0.0, 0.0, -1.0)
    # wall velocity at the drum's lowest point, omega ez x (-R ey) = +omega R ex: the bed is
    # dragged towards +x (its surface rises towards +x, a positive angle)
    v = np.cross(cyl.omega, np.array([0.0, -d.radius, 0.0]))
    np.testing.assert_allclose(v, [d.omega * d.radius, 0.0, 0.0], atol=1e-15)
    assert back.omega == cyl.omega == front.omega
    assert len(Drum(0.15, 0.02, 10, periodic=True).walls()) == 1
    assert d.front_slab(0.01) == (0.19, 0.2)


@pytest.mark.parametrize("kwargs,match", [
    (dict(rpm=0), "drum.rpm"), (dict(rpm=-10), "drum.rpm"), (dict(diameter=0), "drum.diameter"),
    (dict(length="long"), "drum.length"), (dict(direction=2), "drum.direction"),
    (dict(periodic="yes"), "drum.periodic"), (dict(wall_material=""), "drum.wall"),
])
def test_drum_bad_input(kwargs, match):
    args = dict(diameter=0.15, length=0.2, rpm=10.0)
    args.update(kwargs)
    with pytest.raises(InputError, match=match):
        Drum(**args)


@pytest.mark.parametrize("fill", [0.0, 1.0, -0.3, 1.2, float("nan")])
def test_fill_ratio_bounds(fill):
    with pytest.raises(InputError, match="drum.fill_ratio"):
        Filling(fill)


def test_too_many_seeds():
    d, f = study_drum(), study_filling()
    v_seed = 0.11548e-3 / 489.0
    f.check_count(d, 2245, v_seed)
    # the drum holds 3.5343e-3 * 0.5 / 2.3616e-7 = 7482 seeds at this packing
    with pytest.raises(InputError, match="particles.count: 8000 seeds"):
        f.check_count(d, 8000, v_seed)
    with pytest.raises(InputError, match="particles.count"):
        f.check_count(d, 0, v_seed)
    with pytest.raises(InputError, match="packing_fraction"):
        Filling(0.3, packing_fraction=0.8)


def test_summary_and_dict():
    d = study_drum()
    assert "150 x 200 mm" in d.summary()
    assert d.to_dict()["front_cap"] == "PMMA"
