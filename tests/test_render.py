"""analysis.measure.render: simulated drums in the study's front view, and one pipeline for both angles.

References: the pinhole projection in closed form (a point at depth d lands at f h / d from the
principal point, f = radius_px D / R), and the simulation estimator `dem_core.angle.dynamic_angle`
on the same spheres restricted to the same front slab (beds of prescribed slope from
tests/synthetic_beds.py, as the angle tests build them).
"""
import math

import numpy as np
import pytest

iio = pytest.importorskip("imageio.v3")
pytest.importorskip("skimage")

from analysis import measure as M  # noqa: E402
from analysis.measure.render import STUDY_CAMERA_DISTANCE_M, render_drum, render_frames  # noqa: E402
from dem_core.angle import dynamic_angle  # noqa: E402
from dem_core.dumps import ParticleFrame, read_csv, write_csv  # noqa: E402
from seedcal.errors import InputError  # noqa: E402
from synthetic_beds import make_bed  # noqa: E402

R = 0.075  # the study's drum: 150 mm inner diameter [m]


def test_study_camera_distance():
    # section 2.3: "at a distance of 450 mm"
    assert STUDY_CAMERA_DISTANCE_M == 0.450


@pytest.mark.parametrize("perspective", [True, False])
def test_one_sphere_lands_where_the_pinhole_puts_it(perspective):
    front, D, rpx = 0.04, 0.45, 100.0
    h, u, a, r = 0.030, -0.020, 0.010, 0.004
    img = render_drum([[h, u, a]], [r], R, front=front, size=240, radius_px=rpx, perspective=perspective).image
    seed = np.all(img == img[0, 0], axis=2)  # not the bench...
    drum = np.abs(img.astype(int) - np.array([199, 204, 209])).sum(axis=2) > 30  # ...nor the back plate
    yy, xx = np.nonzero(~seed & drum & (np.hypot(*np.mgrid[0:240, 0:240] - 119.5) < rpx))
    f = rpx * D / R
    d = (front + D - a) if perspective else D  # depth from the camera [m]
    # closed form: column cx + f h / d, row cy - f u / d, radius f r / d
    assert xx.mean() == pytest.approx(119.5 + f * h / d, abs=0.3)
    assert yy.mean() == pytest.approx(119.5 - f * u / d, abs=0.3)
    assert xx.size == pytest.approx(math.pi * (f * r / d) ** 2, rel=0.05)


def test_rim_circle_and_painter_order():
    res = render_drum([[0.0, 0.0, 0.005], [0.0, 0.0, 0.03]], [0.01, 0.004], R, front=0.04, size=200,
                      radius_px=80, body=[0, 1])
    cx, cy, rpx = res.circle
    assert (cx, cy, rpx) == (99.5, 99.5, 80.0)
    img = res.image.astype(float) / 255
    # the near, small sphere (body 1) covers the far, large one at the centre: its centre pixel
    # has the full camera-lit brightness (0.55 + 0.45) times body 1's shade
    shade1 = 1.0 + 0.12 * math.sin(2.399963)
    np.testing.assert_allclose(img[99, 99], np.clip(np.array([0.30, 0.26, 0.22]) * shade1, 0, 1), atol=3 / 255)
    # back plate just inside the rim's inner circle, rim just outside
    np.testing.assert_allclose(img[99, 99 + 79], [0.78, 0.80, 0.82], atol=1 / 255)
    np.testing.assert_allclose(img[99, 99 + 82], [0.12, 0.12, 0.14], atol=1 / 255)
    assert res.n_drawn == 2 and "perspective" in res.summary()


@pytest.mark.parametrize("angle_deg,fill", [(25.0, 0.3), (38.6, 0.3), (48.0, 0.3)])
def test_pictures_agree_with_the_simulation_estimator_on_the_front_slab(angle_deg, fill):
    length = 0.04
    pos, rad = make_bed(angle_deg, fill, rng=np.random.default_rng(11), length=length)
    slab = (length - 0.01, length)  # 2.5 sphere diameters behind the front cap
    ref = dynamic_angle(pos, rad, R, slab=slab)
    for perspective in (True, False):
        pic = render_drum(pos, rad, R, front=length, slab=slab, size=300, perspective=perspective)
        got = M.measure_image(pic.image)
        # the same estimator on the same slab, seen through the camera: within 0.5 deg
        assert abs(got.angle_deg - ref.angle_deg) < 0.5, (perspective, got.angle_deg, ref.angle_deg)
        assert abs(got.angle_deg - angle_deg) < 1.0
        # the detected circle is the drawn rim circle
        assert math.hypot(got.circle.cx - pic.circle[0], got.circle.cy - pic.circle[1]) < 1.0
        assert abs(got.circle.radius - pic.circle[2]) < 1.0


def test_whole_drum_silhouette_agrees_with_the_unrestricted_estimator():
    # through a transparent cap the camera sees the highest sphere of every column over all
    # depths: the estimator without a slab
    length = 0.03
    pos, rad = make_bed(35.0, 0.3, rng=np.random.default_rng(5), length=length)
    ref = dynamic_angle(pos, rad, R)
    got = M.measure_image(render_drum(pos, rad, R, front=length, size=300, perspective=False).image)
    assert abs(got.angle_deg - ref.angle_deg) < 0.5, (got.angle_deg, ref.angle_deg)


def test_dump_to_pictures_to_angle(tmp_path):
    # a dem_core CSV dump rendered to PNG files and measured like photographs
    length = 0.03
    pos, rad = make_bed(38.6, 0.3, rng=np.random.default_rng(2), length=length)
    write_csv(tmp_path / "f0.csv", ParticleFrame(positions=pos, radii=rad, time_s=0.0))
    frame = read_csv(tmp_path / "f0.csv")
    out = render_frames([frame, frame], R, out_dir=tmp_path, front=length, size=260, slab=(0.02, 0.03))
    assert (tmp_path / "frame_000001.png").exists() and len(out) == 2
    res = M.measure(sorted(tmp_path.glob("frame_*.png")))
    ref = dynamic_angle(pos, rad, R, slab=(0.02, 0.03))
    assert res.frames[0].angle_deg == pytest.approx(ref.angle_deg, abs=0.5)


def test_bad_input():
    with pytest.raises(InputError, match="front"):
        render_drum([[0.0, 0.0, 0.05]], [0.004], R, front=0.04)
    with pytest.raises(InputError, match="size"):
        render_drum([[0.0, 0.0, 0.0]], [0.004], R, size=8)
    with pytest.raises(InputError, match="seed_rgb"):
        render_drum([[0.0, 0.0, 0.0]], [0.004], R, seed_rgb=(2, 0, 0))
    with pytest.raises(InputError, match="slab"):
        render_drum([[0.0, 0.0, 0.0]], [0.004], R, slab=(0.02, 0.01))
    with pytest.raises(InputError, match="radii"):
        render_drum([[0.0, 0.0, 0.0]], [-1.0], R)
    res = render_drum([[0.0, 0.0, 0.0]], [0.004], R, slab=(0.01, 0.02), front=0.03)
    assert res.n_drawn == 0 and res.notes
