"""Walls against closed-form geometry (planes, discs with their rim, the inside of a cylinder)."""
import math

import numpy as np
import pytest

from dem_core import walls as W
from seedcal.errors import InputError

MATS = {"304": 1, "ABS": 3}


def _naive_contact(wall: W.Wall, x, r):
    """Slow, obviously correct twin of walls._wall_contact, written from the geometry directly.

    Finds the nearest point q of the wall surface to the centre x (for a cylinder: the point of
    the circle through x's axial section in the direction away from the axis, the distance
    signed so that a centre beyond the wall overlaps by more than r; for a disc:
    the clamped projection onto the disc), then delta = r - |x - q| (cylinder: r - (R - rho)),
    normal = direction from q to x (cylinder: towards the axis), contact point = middle of the
    overlap, wall velocity = v + omega x (c - origin).
    """
    x = np.asarray(x, float)
    p = np.asarray(wall.point)
    n = np.asarray(wall.normal)
    if wall.kind == W.PLANE:
        d = float(np.dot(x - p, n))
        if d <= -r:
            return None
        q, normal = x - d * n, n
        delta = r - d
    elif wall.kind == W.CYLINDER:
        axial = p + np.dot(x - p, n) * n
        radial = x - axial
        rho = np.linalg.norm(radial)
        q = axial + wall.radius * radial / rho
        normal = -radial / rho
        delta = r - float(np.dot(x - q, normal))  # signed: a centre beyond the wall overlaps more
    else:
        d = float(np.dot(x - p, n))
        inplane = x - d * n - p
        rho = np.linalg.norm(inplane)
        if rho <= wall.radius:
            if d <= -r:
                return None
            q, normal, delta = x - d * n, n, r - d
        else:
            q = p + inplane * wall.radius / rho
            normal = (x - q) / np.linalg.norm(x - q)
            delta = r - np.linalg.norm(x - q)
    if delta <= 0:
        return None
    c = x - (r - delta / 2) * normal
    v = np.asarray(wall.velocity) + np.cross(np.asarray(wall.omega), c - np.asarray(wall.origin))
    return delta, normal, c, v


def _one(wall, x, r):
    arr = W.wall_arrays([wall], MATS)
    res = W.contact(arr, np.array([x], float), np.array([r]))
    return (res["overlap"][0, 0], res["normal"][0, 0], res["point"][0, 0],
            res["wall_velocity"][0, 0])


def test_plane_overlap_normal_point_closed_form():
    # plane z = 0 facing +z, sphere r = 2 mm at height 1.5 mm: delta = 0.5 mm, n = +z,
    # contact point at the middle of the overlap z = 1.5 - (2 - 0.25) = -0.25 mm
    wall = W.plane((0, 0, 0), (0, 0, 1), "304")
    delta, n, c, v = _one(wall, (0.3e-3, -0.2e-3, 1.5e-3), 2e-3)
    assert delta == pytest.approx(0.5e-3, rel=1e-12)
    np.testing.assert_allclose(n, [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(c, [0.3e-3, -0.2e-3, -0.25e-3], atol=1e-15)
    np.testing.assert_allclose(v, [0, 0, 0], atol=0)
    # above the plane by more than r: no contact
    assert _one(wall, (0, 0, 2.001e-3), 2e-3)[0] == 0.0


def test_tilted_plane_distance():
    # plane through the origin with normal (1,1,0)/sqrt2: a centre at (1,1,0) mm is sqrt2 mm
    # away, so with r = 1.5 mm, delta = 1.5 - sqrt(2) mm
    wall = W.plane((0, 0, 0), (1, 1, 0), "304")
    delta, n, _, _ = _one(wall, (1e-3, 1e-3, 0), 1.5e-3)
    assert delta == pytest.approx((1.5 - math.sqrt(2)) * 1e-3, rel=1e-12)
    np.testing.assert_allclose(n, [2 ** -0.5, 2 ** -0.5, 0], rtol=1e-14)


def test_cylinder_inner_surface_closed_form():
    # drum of radius 75 mm about the y axis; sphere r = 2 mm whose centre is 74 mm from the axis
    # at polar angle 30 deg in the x-z plane: delta = 2 + 74 - 75 = 1 mm, normal towards the axis
    R, r, rho, phi = 75e-3, 2e-3, 74e-3, math.radians(30)
    omega = 10 * 2 * math.pi / 60  # 10 r/min [rad/s]
    wall = W.cylinder((0, 0, 0), (0, 1, 0), R, "304", omega_about_axis=omega)
    x = (rho * math.cos(phi), 0.05, rho * math.sin(phi))
    delta, n, c, v = _one(wall, x, r)
    assert delta == pytest.approx(1e-3, rel=1e-11)
    np.testing.assert_allclose(n, [-math.cos(phi), 0, -math.sin(phi)], rtol=1e-14)
    # contact point at distance rho + r - delta/2 = 75.5 mm from the axis
    np.testing.assert_allclose(np.hypot(c[0], c[2]), 75.5e-3, rtol=1e-13)
    # wall speed at the contact point: omega * 75.5 mm, tangential, right-handed about +y
    # (omega_y x r: for r along (cos, 0, sin): (sin, 0, -cos) * omega * |r|)
    speed = omega * 75.5e-3
    np.testing.assert_allclose(v, [speed * math.sin(phi), 0, -speed * math.cos(phi)], rtol=1e-12)


def test_disc_face_and_rim():
    # end cap: disc of radius 10 mm at y = 0 facing +y
    wall = W.disc((0, 0, 0), (0, 1, 0), 10e-3, "ABS")
    delta, n, _, _ = _one(wall, (3e-3, 1e-3, 4e-3), 2e-3)   # face: delta = 2 - 1 mm
    assert delta == pytest.approx(1e-3, rel=1e-12)
    np.testing.assert_allclose(n, [0, 1, 0], atol=1e-15)
    # beyond the rim: centre 11 mm out radially and 1 mm above: distance to the rim point
    # sqrt(1^2 + 1^2) mm, so with r = 2 mm delta = 2 - sqrt2 mm and n = (1,1,0)/sqrt2
    delta, n, _, _ = _one(wall, (11e-3, 1e-3, 0), 2e-3)
    assert delta == pytest.approx((2 - math.sqrt(2)) * 1e-3, rel=1e-12)
    np.testing.assert_allclose(n, [2 ** -0.5, 2 ** -0.5, 0], rtol=1e-13)


def test_kernel_matches_naive_twin_on_random_spheres():
    rng = np.random.default_rng(4)
    walls = [W.plane((0, 0.01, 0), (0.2, 1, -0.1), "304", velocity=(0.1, 0, 0), omega=(0, 0, 2.0),
                     origin=(0.01, 0, 0)),
             W.cylinder((0.001, 0, 0.002), (0.1, 0, 1), 0.02, "304", omega_about_axis=-1.3),
             W.disc((0, 0, -0.01), (0, 0.3, 1), 0.012, "ABS", velocity=(0, 0, 0.2))]
    arr = W.wall_arrays(walls, MATS)
    pos = rng.uniform(-0.025, 0.025, (400, 3))
    rad = rng.uniform(0.5e-3, 6e-3, 400)
    res = W.contact(arr, pos, rad)
    touching = 0
    for i in range(len(pos)):
        for k, wall in enumerate(walls):
            ref = _naive_contact(wall, pos[i], rad[i])
            if ref is None:
                assert res["overlap"][i, k] == 0.0
                continue
            touching += 1
            assert res["overlap"][i, k] == pytest.approx(ref[0], rel=1e-9, abs=1e-15)
            np.testing.assert_allclose(res["normal"][i, k], ref[1], atol=1e-10)
            np.testing.assert_allclose(res["point"][i, k], ref[2], atol=1e-12)
            np.testing.assert_allclose(res["wall_velocity"][i, k], ref[3], atol=1e-12)
    assert touching > 100  # the comparison covered contacts of every kind, not only misses


def test_early_rejection_keeps_every_touching_sphere():
    # _wall_contact rejects a sphere clearly inside a cylinder (rho < R - r) or clearly off a
    # disc's plane (|d| > r) before its square roots, with a relative margin of 1e-9: spheres
    # that touch by 1e-12 of a radius, just inside that margin, must still touch, with the
    # naive twin's overlap; spheres just out of reach must not
    r = 2e-3
    cyl = W.cylinder((0, 0, 0), (0, 1, 0), 75e-3, "304", omega_about_axis=1.0)
    cap = W.disc((0, 0, 0), (0, 1, 0), 10e-3, "ABS")
    phi = math.radians(40)
    for gap in (1e-12, 1e-10, 1e-6, -1e-12, -1e-10, -1e-6):   # overlap / r
        rho = 75e-3 - r + gap * r
        cases = [(cyl, (rho * math.cos(phi), 0.03, rho * math.sin(phi))),
                 (cap, (3e-3, r - gap * r, 4e-3)),                          # face, above
                 (W.disc((0, 0, 0), (0, -1, 0), 10e-3, "ABS"), (3e-3, -(r - gap * r), 4e-3)),
                 (cap, (10e-3 + 0.6 * (r - gap * r), 0.8 * (r - gap * r), 0.0))]   # rim
        for wall, x in cases:
            ref = _naive_contact(wall, x, r)
            delta = _one(wall, x, r)[0]
            if gap > 0:
                assert ref is not None and delta > 0, (wall.kind_name, gap)
                assert delta == pytest.approx(ref[0], rel=1e-6, abs=1e-16), (wall.kind_name, gap)
            else:
                assert delta == 0.0, (wall.kind_name, gap)


def test_tilting_plane_rotates_geometry():
    # plate z = 0 tilting about the x axis at 0.1 rad/s for 1 s in 1000 steps: the normal turns
    # to (0, -sin 0.1, cos 0.1) (right-handed rotation of +z about +x)
    arr = W.wall_arrays([W.plane((0, 0, 0), (0, 0, 1), "304", omega=(0.1, 0, 0))], MATS)
    for _ in range(1000):
        W.advance_walls(arr, 1e-3)
    np.testing.assert_allclose(arr.normal[0], [0, -math.sin(0.1), math.cos(0.1)], atol=1e-12)
    # a spinning cylinder keeps its axis and point
    cyl = W.wall_arrays([W.cylinder((0, 0, 0), (0, 1, 0), 0.075, "304", omega_about_axis=1.0)], MATS)
    W.advance_walls(cyl, 0.5)
    np.testing.assert_allclose(cyl.normal[0], [0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(cyl.point[0], [0, 0, 0], atol=1e-15)


def test_bad_input():
    with pytest.raises(InputError, match="unknown material 'steel'"):
        W.wall_arrays([W.plane((0, 0, 0), (0, 0, 1), "steel")], MATS)
    with pytest.raises(InputError, match="radius"):
        W.cylinder((0, 0, 0), (0, 0, 1), -1.0, "304")
    with pytest.raises(InputError, match="normal"):
        W.plane((0, 0, 0), (0, 0, 0), "304")
    with pytest.raises(InputError, match="sphere_pos"):
        W.contact(W.wall_arrays([W.plane((0, 0, 0), (0, 0, 1), "304")], MATS),
                  np.array([[0, 0, np.nan]]), np.array([1e-3]))


def test_wall_list_holds_every_pair_that_touches_after_a_move_up_to_reach():
    # near_walls(reach) must list every sphere-wall pair that touches once the sphere has moved
    # by up to `reach` in any direction (the engine lists at each rebuild with reach = half the
    # skin); checked against the naive twin, with moves of exactly `reach` (the worst case)
    rng = np.random.default_rng(11)
    walls = [W.plane((0, 0.01, 0), (0.2, 1, -0.1), "304"),
             W.cylinder((0.001, 0, 0.002), (0.1, 0, 1), 0.02, "304", omega_about_axis=-1.3),
             W.disc((0, 0, -0.01), (0, 0.3, 1), 0.012, "ABS")]
    arr = W.wall_arrays(walls, MATS)
    pos = rng.uniform(-0.025, 0.025, (600, 3))
    rad = rng.uniform(0.5e-3, 3e-3, 600)
    reach = 1.5e-3
    listed = W.near_walls(arr, pos, rad, reach)
    touched = np.zeros_like(listed)
    for i in range(len(pos)):
        for _ in range(12):
            u = rng.normal(size=3)
            moved = pos[i] + reach * u / np.linalg.norm(u)
            for k, wall in enumerate(walls):
                if _naive_contact(wall, moved, rad[i]) is not None:
                    touched[i, k] = True
    assert touched.sum() > 100            # the moves did bring spheres onto every kind of wall
    assert np.all(touched.sum(axis=0) > 0)
    assert not np.any(touched & ~listed)  # none of them was off the list
    # ... and the list is a list: it leaves out spheres far from a wall (reach 0 lists exactly
    # the spheres touching now, which the moves above add to)
    assert listed.sum() < 0.5 * listed.size
    now = W.near_walls(arr, pos, rad, 0.0)
    np.testing.assert_array_equal(now, W.contact(arr, pos, rad)["overlap"] > 0)
    assert np.any(touched & ~now)


def test_keeps_geometry_only_for_motions_that_leave_the_surface_in_place():
    def keeps(*walls):
        return W.keeps_geometry(W.wall_arrays(walls, MATS))
    drum = [W.cylinder((0, 0, 0.1), (0, 0, 1), 0.075, "304", omega_about_axis=1.05),
            W.disc((0, 0, 0), (0, 0, 1), 0.075, "304", omega=(0, 0, 1.05)),
            W.disc((0, 0, 0.2), (0, 0, -1), 0.075, "ABS", omega=(0, 0, 1.05), origin=(0, 0, 0.1))]
    assert keeps(*drum)
    assert keeps(W.plane((0.3, 0, 0), (0, 0, 1), "304", omega=(0, 0, 2.0), origin=(0, 0, 0)))
    assert keeps(W.plane((0, 0, 0), (0, 0, 1), "304"))
    assert not keeps(W.plane((0, 0, 0), (0, 0, 1), "304", velocity=(0, 0, 0.01)))   # lifts
    assert not keeps(W.plane((0, 0, 0), (0, 0, 1), "304", omega=(0.1, 0, 0)))       # tilts
    assert not keeps(W.disc((0.01, 0, 0), (0, 0, 1), 0.075, "304", omega=(0, 0, 1.0),
                            origin=(0, 0, 0)))                                       # off-centre
    assert not keeps(W.cylinder((0, 0, 0), (0, 0, 1), 0.075, "304"),
                     W.plane((0, 0, 0), (1, 0, 0), "304", omega=(0, 0, 1.0)))       # one of two
    with pytest.raises(InputError, match="reach"):
        W.near_walls(W.wall_arrays(drum, MATS), np.zeros((1, 3)), np.array([1e-3]), -1.0)
