"""The periodic axial boundary (an axial slice of a long drum): two-body cases across the boundary
against closed form and against the same bodies without periodicity, the wrap kernel against a
plain modulo, momentum conservation, and bad input.

References: Hertz's normal force 4/3 E* sqrt(R*) delta^1.5 with 1/E* = 2 (1 - nu^2) / E,
E = 2 G (1 + nu) (Johnson, Contact Mechanics, 1985, eq. 4.23; DESIGN.md); a periodic boundary
is a relabelling of space, so every force, velocity and history of a pair across it must equal
those of the same pair at the same relative position in open space (Allen & Tildesley,
Computer Simulation of Liquids, 2nd ed., 2017, sec. 1.6.2, the minimum-image convention).
"""
import math

import numpy as np
import pytest

from dem_core import forces as FL
from dem_core import rigid_body as rb
from dem_core import walls as W
from dem_core.engine import Engine, EngineConfig
from dem_core.materials import InteractionTable
from dem_core.state import RigidTemplate, build_state
from seedcal.errors import InputError

TABLE = InteractionTable.default().scale_shear_modulus(value=1e6)  # study materials, G = 1 MPa
SEED = TABLE.index("seed")
L = 0.02  # period [m] (the smoke preset's slice)


def _spheres(pos, vel=None, r=0.0015):
    tpl = RigidTemplate.sphere(r, TABLE.material("seed").density)
    return build_state(tpl, pos, velocities=vel, materials=SEED)


def test_two_spheres_touching_across_the_boundary_feel_the_hertz_force():
    # one sphere at z = 0.001, the other at z = L - 0.001, radius 1.5 mm: 2 mm apart through the
    # boundary, overlap 1 mm; at rest, so the force is the elastic Hertz force alone
    r = 0.0015
    st = _spheres([[0, 0, 0.001], [0, 0, L - 0.001]], r=r)
    pairs = np.array([[0, 1]], dtype=np.int32)
    walls = W.wall_arrays([], {})
    args = (walls, np.zeros((2, 0, 3)), TABLE.arrays(), 1e-6, (0, 0, 0))
    F, T, contacts, out = FL.compute_forces(st, pairs, np.zeros((1, 3)), *args, period=L)
    m = TABLE.material("seed")
    E = 2 * m.shear_modulus * (1 + m.poisson_ratio)
    e_star = E / (2 * (1 - m.poisson_ratio ** 2))     # 1.5385e6 Pa at G = 1 MPa, nu = 0.35
    f_ref = 4 / 3 * e_star * math.sqrt(r / 2) * 0.001 ** 1.5   # 1.7762e-3 N
    assert out[0] == pytest.approx(0.001, rel=1e-12)
    # the force on the sphere at z = 0.001 points away from the other one's image at -0.001: +z
    np.testing.assert_allclose(F[0], [0, 0, f_ref], rtol=1e-12, atol=1e-12 * f_ref)
    np.testing.assert_allclose(F[1], -F[0], rtol=0, atol=0)
    np.testing.assert_allclose(T, 0, atol=1e-20)
    assert contacts.tolist() == [1, 1]
    # the same pair in open space at the same relative position (z = 0.001 and -0.001)
    st0 = _spheres([[0, 0, 0.001], [0, 0, -0.001]], r=r)
    F0, _, _, out0 = FL.compute_forces(st0, pairs, np.zeros((1, 3)), *args)
    np.testing.assert_allclose(F, F0, rtol=1e-12, atol=1e-12 * f_ref)
    # without the period the two are 18 mm apart: no force
    Fn, _, cn, _ = FL.compute_forces(st, pairs, np.zeros((1, 3)), *args)
    assert not Fn.any() and not cn.any()


def _pair_run(periodic, z0, steps_every=1):
    """Two spheres in a glancing, sliding contact: B at rest, A pressed onto it along -y while
    sliding along +z at 1 m/s; A starts 0.15 mm before the boundary z = L and crosses it
    mid-contact (the contact lasts about 0.4 ms). Returns the engine and the force on A per step."""
    r = 0.0015
    st = _spheres([[0, 2 * r - 1e-6, z0], [0, 0, z0]], vel=[[0, -0.2, 1.0], [0, 0, 0]], r=r)
    cfg = EngineConfig(gravity_m_s2=(0, 0, 0), period_z_m=L if periodic else 0.0)
    eng = Engine(st, TABLE, [], cfg)
    rec = []
    eng.run(int(round(6e-4 / eng.dt_s)), observers=[(steps_every, lambda e: rec.append(
        (e.force[0].copy(), e.state.body_pos[0, 2], e.pair_history.copy() if e.pairs.shape[0] else None,
         int(e.contacts[0]), e.state.body_pos[0] - e.state.body_pos[1])))])
    return eng, rec


def test_sliding_contact_keeps_its_tangential_history_across_the_wrap():
    per, rec_p = _pair_run(True, L - 0.00015)
    ref, rec_r = _pair_run(False, L - 0.00015)
    z_p = np.array([r[1] for r in rec_p])
    z_r = np.array([r[1] for r in rec_r])
    f_p = np.array([r[0] for r in rec_p])
    f_r = np.array([r[0] for r in rec_r])
    touching = np.array([r[3] for r in rec_p]) > 0
    # A crossed z = L and was wrapped to the start of the period, while touching B
    wrap = int(np.argmax(z_p < L / 2))
    assert 5 < wrap < len(z_p) - 5 and z_r[-1] > L and touching[wrap - 3:wrap + 3].all()
    np.testing.assert_allclose(z_p, np.where(z_r >= L, z_r - L, z_r), rtol=0, atol=1e-15)
    # the force on A equals the open-space force step by step, before, at and after the wrap
    scale = np.abs(f_r).max()
    np.testing.assert_allclose(f_p, f_r, rtol=0, atol=1e-9 * scale)
    # the contact slides (Coulomb limit, |F_t| = mu_s |F_n| with mu_s = 0.31 seed-seed) and its
    # tangential force (along -z, against A's sliding) is continuous through the wrap: a history
    # lost at the wrap would restart the spring from zero (F_t ~ k_t v dt, a hundred times smaller)
    mu = TABLE.pair("seed", "seed").static_friction
    for k in (wrap - 2, wrap - 1, wrap, wrap + 1):
        n = rec_r[k][4] / np.linalg.norm(rec_r[k][4])     # from B to A (open space)
        fn = f_p[k] @ n
        ft = f_p[k] - fn * n
        assert fn > 0 and ft[2] < 0 and np.linalg.norm(ft) == pytest.approx(mu * fn, rel=1e-9)
    jump = np.abs(np.diff(f_p[wrap - 3:wrap + 3, 2]))
    typical = np.abs(np.diff(f_r[wrap - 3:wrap + 3, 2]))
    np.testing.assert_allclose(jump, typical, rtol=1e-6, atol=1e-9 * scale)
    # the history row of the pair is the open-space one, and the list was rebuilt alike
    np.testing.assert_allclose(rec_p[wrap][2], rec_r[wrap][2], rtol=0, atol=1e-12 * np.abs(rec_r[wrap][2]).max())
    assert per.rebuilds == ref.rebuilds


def test_head_on_collision_across_the_boundary_conserves_momentum_and_restitution():
    # two spheres 0.1 mm apart through the boundary, closing at 0.2 m/s along z: the same
    # collision as in open space (same restitution, momentum conserved to round-off)
    r = 0.0015
    out = {}
    for periodic in (True, False):
        zb = L - 0.0005 if periodic else -0.0005
        st = _spheres([[0, 0, 2 * r + 1e-4 - 0.0005], [0, 0, zb]], vel=[[0, 0, -0.1], [0, 0, 0.1]], r=r)
        eng = Engine(st, TABLE, [], EngineConfig(gravity_m_s2=(0, 0, 0), period_z_m=L if periodic else 0.0))
        p0 = (st.body_mass[:, None] * st.body_vel).sum(0)
        touched = []
        eng.run(int(round(3e-3 / eng.dt_s)), observers=[(1, lambda e: touched.append(int(e.contacts[0])))])
        assert sum(touched) > 20 and touched[-1] == 0        # they met, and separated
        p1 = (st.body_mass[:, None] * st.body_vel).sum(0)
        np.testing.assert_allclose(p1, p0, rtol=0, atol=1e-15 * st.body_mass[0] * 0.1)
        out[periodic] = st.body_vel.copy()
    np.testing.assert_allclose(out[True], out[False], rtol=0, atol=1e-12)
    # equal masses, head-on: each sphere leaves at e times its closing speed, reversed
    e_in = TABLE.pair("seed", "seed").restitution
    e_run = (out[True][0, 2] - out[True][1, 2]) / 0.2
    assert e_run == pytest.approx(e_in, rel=0.01)  # the Verlet half-step damping error, ~0.5 %


def test_free_flight_wraps_many_times_and_conserves_momentum():
    # a long 4-sphere clump (12.4 mm, more than half the 20 mm period: it straddles the boundary
    # for a long while) tumbling along z at 2 m/s for 50 ms: 5 periods, wrapped every time
    from dem_core.mass_properties import rigid_template
    local = np.array([[-5e-3, 0, 0], [-1.7e-3, 0, 0], [1.7e-3, 0, 0], [5e-3, 5e-4, 0]])
    tpl = rigid_template(local, np.full(4, 1.2e-3), TABLE.material("seed").density)
    v0, w0 = np.array([0.01, -0.02, 2.0]), np.array([3.0, -1.0, 7.0])
    st = build_state(tpl, [[0, 0, 0.5 * L]], velocities=[v0], angular_velocities=[w0], materials=SEED)
    eng = Engine(st, TABLE, [], EngineConfig(gravity_m_s2=(0, 0, 0), period_z_m=L, dt_s=1e-5))
    L_before = rb.angular_momentum(st) - np.cross(st.body_pos[0], st.body_mass[0] * st.body_vel[0])
    zs = []
    eng.run(5000, observers=[(10, lambda e: zs.append(e.state.body_pos[0, 2]))])
    t = eng.time_s
    assert t == pytest.approx(0.05, rel=1e-12)
    np.testing.assert_array_equal(st.body_vel[0], v0)      # no force: the momentum is untouched
    L_after = rb.angular_momentum(st) - np.cross(st.body_pos[0], st.body_mass[0] * st.body_vel[0])
    np.testing.assert_allclose(L_after, L_before, rtol=1e-12)
    zs = np.array(zs)
    assert zs.min() >= 0 and zs.max() < L and np.count_nonzero(np.diff(zs) < 0) == 5
    # the wrapped position is the unwrapped one modulo the period
    z_free = 0.5 * L + v0[2] * t
    assert st.body_pos[0, 2] == pytest.approx(z_free - L * math.floor(z_free / L), abs=1e-12)
    np.testing.assert_allclose(st.body_pos[0, :2], v0[:2] * t, rtol=1e-10)
    # the spheres moved with the body (rigid offsets, current orientation)
    want = st.sphere_pos.copy()
    rb.sphere_positions(st)
    np.testing.assert_allclose(want, st.sphere_pos, rtol=0, atol=1e-15)
    # the same flight in open space: the same rebuilds (a wrap adds none: the criterion sees the
    # unwrapped displacement, skin/2 = 0.24 mm, so 0.1 m of flight rebuilds about 417 times)
    st0 = build_state(tpl, [[0, 0, 0.5 * L]], velocities=[v0], angular_velocities=[w0], materials=SEED)
    eng0 = Engine(st0, TABLE, [], EngineConfig(gravity_m_s2=(0, 0, 0), dt_s=1e-5))
    eng0.run(5000)
    assert eng.rebuilds == eng0.rebuilds
    np.testing.assert_array_equal(st.body_quat, st0.body_quat)
    assert st.body_pos[0, 2] == pytest.approx(st0.body_pos[0, 2] - 5 * L, abs=1e-12)


def test_wrap_kernel_matches_a_plain_modulo():
    rng = np.random.default_rng(4)
    local = rng.normal(0, 2e-3, (3, 3))
    tpl = RigidTemplate(local - local.mean(0), np.full(3, 1e-3), 1e-5, np.array([1e-10, 2e-10, 2.5e-10]))
    z0 = -0.004
    pos = rng.uniform(-0.05, 0.05, (200, 3))
    pos[:3, 2] = [z0, z0 + L, z0 - 1e-18]   # the two ends of the period, and just below it
    q = rng.normal(size=(200, 4))
    st = build_state(tpl, pos, q / np.linalg.norm(q, axis=1)[:, None])
    offsets = st.sphere_pos - st.body_pos[st.sphere_body]
    z_ref = z0 + np.mod(pos[:, 2] - z0, L)   # numpy's modulo: in [0, L) for L > 0
    z_ref[z_ref >= z0 + L] -= L
    moved = rb.wrap_bodies(st, L, z0)
    assert moved == np.count_nonzero((pos[:, 2] < z0) | (pos[:, 2] >= z0 + L))
    np.testing.assert_allclose(st.body_pos[:, 2], z_ref, rtol=0, atol=1e-17)
    assert (st.body_pos[:, 2] >= z0).all() and (st.body_pos[:, 2] < z0 + L).all()
    np.testing.assert_array_equal(st.body_pos[:, :2], pos[:, :2])
    np.testing.assert_allclose(st.sphere_pos - st.body_pos[st.sphere_body], offsets, rtol=0, atol=1e-17)


def test_bad_period_is_refused_naming_the_setting():
    st = _spheres([[0, 0, 0.001], [0, 0, 0.01]])
    with pytest.raises(InputError, match="period_z_m: must be >= 0"):
        EngineConfig(period_z_m=-0.02)
    with pytest.raises(InputError, match="period_z_m: must be a finite length"):
        EngineConfig(period_z_m=float("inf"))
    # 1.5 mm spheres, skin 0.6 mm: the period must exceed 2 (2 x 1.5 + 0.6) = 7.2 mm
    with pytest.raises(InputError, match=r"period_z_m: a period of 0.007 m is too short .* 0.0072 m"):
        Engine(st, TABLE, [], EngineConfig(period_z_m=0.007))
    with pytest.raises(InputError, match="period"):
        rb.wrap_bodies(st, 0.0)
