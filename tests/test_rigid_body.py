"""Rigid-body kernels against independent references.

- sphere world positions vs SciPy's `Rotation` (an independent quaternion implementation);
- the torque-free asymmetric top vs the closed-form Jacobi-elliptic solution of Euler's
  equations (Landau & Lifshitz, Mechanics, 3rd ed., section 37, Eq. 37.10), and the step-size
  order of the error (second order: halving dt divides the error by ~4);
- kinetic energy and world angular momentum over 1e5 steps at the production time step;
- constant force / constant torque: velocity Verlet is exact for constant acceleration.
"""
import numpy as np
import pytest
from numba import jit
from scipy.spatial.transform import Rotation
from scipy.special import ellipj

from dem_core import rigid_body as rb
from dem_core.state import RigidTemplate, build_state
from seedcal.errors import InputError

# A seed-like asymmetric clump: I1 < I2 < I3 [kg m^2], mass 1.155e-4 kg.
INERTIA = np.array([1.0e-9, 3.5e-9, 4.2e-9])
MASS = 1.155e-4
# Production time step: the study's 1.5 us (EDEM, section 4.3).
DT_PRODUCTION = 1.5e-6


def _clump():
    return RigidTemplate(np.array([[1e-3, 0, 0], [-1e-3, 0, 2e-4]]), np.array([1.2e-3, 1e-3]),
                         MASS, INERTIA, "test")


def _random_quats(rng, n):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1)[:, None]


def test_sphere_positions_match_scipy_rotation():
    rng = np.random.default_rng(1)
    tpl = RigidTemplate(rng.normal(size=(5, 3)) * 1e-3, rng.uniform(4e-4, 2e-3, 5), MASS,
                        INERTIA)
    nb = 7
    pos = rng.normal(size=(nb, 3)) * 0.01
    q = _random_quats(rng, nb)
    state = build_state(tpl, pos, q)
    state.sphere_pos[:] = 0.0
    rb.sphere_positions(state)
    # SciPy uses scalar-last quaternions (x, y, z, w)
    rot = Rotation.from_quat(q[:, [1, 2, 3, 0]])
    expect = pos[state.sphere_body] + np.stack(
        [rot[b].apply(tpl.sphere_local) for b in range(nb)]).reshape(-1, 3)
    np.testing.assert_allclose(state.sphere_pos, expect, rtol=0, atol=1e-17)
    # build_state computes the same positions with its own (NumPy) rotation matrices
    np.testing.assert_allclose(build_state(tpl, pos, q).sphere_pos, expect, rtol=0, atol=1e-17)


def _elliptic_omega(t, i1, i2, i3, energy, l2):
    """Landau & Lifshitz Eq. 37.10 (I1 < I2 < I3, L^2 > 2 E I2), omega_2(0) = 0."""
    a1 = np.sqrt((2 * energy * i3 - l2) / (i1 * (i3 - i1)))
    a2 = np.sqrt((2 * energy * i3 - l2) / (i2 * (i3 - i2)))
    a3 = np.sqrt((l2 - 2 * energy * i1) / (i3 * (i3 - i1)))
    tau = t * np.sqrt((i3 - i2) * (l2 - 2 * energy * i1) / (i1 * i2 * i3))
    k2 = (i2 - i1) * (2 * energy * i3 - l2) / ((i3 - i2) * (l2 - 2 * energy * i1))
    sn, cn, dn, _ = ellipj(tau, k2)
    return np.stack([a1 * cn, a2 * sn, a3 * dn], axis=-1)


def _free_top(dt, t_end, omega_body0, seed=3):
    rng = np.random.default_rng(seed)
    q = _random_quats(rng, 1)
    omega_world = Rotation.from_quat(q[:, [1, 2, 3, 0]]).apply(omega_body0)
    state = build_state(_clump(), np.zeros((1, 3)), q, angular_velocities=omega_world)
    n = int(round(t_end / dt))
    rb.step_free(state, dt, n)
    rot = Rotation.from_quat(state.body_quat[:, [1, 2, 3, 0]])
    return rot.inv().apply(state.body_angvel)[0], n * dt


def test_free_asymmetric_top_matches_elliptic_solution_second_order():
    i1, i2, i3 = INERTIA
    w0 = np.array([60.0, 0.0, 80.0])  # [rad/s], omega_2(0) = 0 as in Eq. 37.10
    energy = 0.5 * np.sum(INERTIA * w0**2)
    l2 = np.sum((INERTIA * w0) ** 2)
    assert l2 > 2 * energy * i2  # the branch of Eq. 37.10
    errors = []
    for dt in (4e-5, 2e-5):
        w, t = _free_top(dt, 0.2, w0)
        ref = _elliptic_omega(t, i1, i2, i3, energy, l2)
        errors.append(np.max(np.abs(w - ref)) / np.linalg.norm(w0))
    # Second order: halving dt divides the error by 4 (measured 4.000: errors 1.01e-5
    # and 2.53e-6 of |omega|); bound [3.5, 4.5].
    assert 3.5 < errors[0] / errors[1] < 4.5, errors
    # At the production step the error after 0.2 s (~ 2.5 turns) is 1.4e-8 (measured).
    w, t = _free_top(DT_PRODUCTION, 0.2, w0)
    ref = _elliptic_omega(t, i1, i2, i3, energy, l2)
    assert np.max(np.abs(w - ref)) / np.linalg.norm(w0) < 1e-6


@jit(nopython=True, cache=True)
def _kdk_loop(dt, n, pos, vel, quat, angvel, mass, inertia, force, torque, energy, lnorm):
    """Full kick-drift-kick steps (zero force/torque), recording E and |L| every step."""
    for k in range(n):
        rb._kick_serial(0.5 * dt, vel, angvel, quat, mass, inertia, force, torque)
        rb._drift_serial(dt, pos, vel, quat, angvel, inertia)
        rb._kick_serial(0.5 * dt, vel, angvel, quat, mass, inertia, force, torque)
        tr, ro = rb._kinetic_energy(vel, angvel, quat, mass, inertia)
        energy[k] = tr + ro
        ang = rb._angular_momentum(pos, vel, angvel, quat, mass, inertia)
        lnorm[k, 0] = ang[0]
        lnorm[k, 1] = ang[1]
        lnorm[k, 2] = ang[2]


@pytest.mark.parametrize("omega", [100.0, 2000.0])
def test_torque_free_clump_conserves_energy_and_angular_momentum_1e5_steps(omega):
    """1e5 steps at dt = 1.5 us; |omega| = 100 rad/s (a tumbling seed) and 2000 rad/s.

    Bounds stated by the issue: relative drift below 1e-4. Measured (this machine):
    |dE|/E = 1.6e-10 and 1.5e-7 (bounded oscillation, O((omega dt)^2)); |dL|/|L| = 1.1e-11
    and 3.4e-11 (round-off in x += v dt, which enters L through the orbital part r x p).
    """
    rng = np.random.default_rng(5)
    q = _random_quats(rng, 1)
    w = rng.normal(size=(1, 3))
    w *= omega / np.linalg.norm(w)
    state = build_state(_clump(), np.array([[0.01, -0.02, 0.03]]), q,
                        velocities=[[0.1, 0.2, -0.3]], angular_velocities=w)
    e0 = sum(rb.kinetic_energy(state))
    l0 = rb.angular_momentum(state)
    n = 100_000
    energy = np.empty(n)
    ang = np.empty((n, 3))
    zero = np.zeros((1, 3))
    _kdk_loop(DT_PRODUCTION, n, state.body_pos, state.body_vel, state.body_quat,
              state.body_angvel, state.body_mass, state.body_inertia, zero, zero, energy, ang)
    e_drift = np.max(np.abs(energy - e0)) / e0
    l_drift = np.max(np.linalg.norm(ang - l0, axis=1)) / np.linalg.norm(l0)
    assert e_drift < 1e-4
    print(f"omega={omega}: dE/E={e_drift:.2g} dL/L={l_drift:.2g}")
    assert l_drift < 1e-10  # the splitting conserves world L exactly; round-off only
    assert abs(np.linalg.norm(state.body_quat) - 1.0) < 1e-14


def test_constant_force_and_torque_are_integrated_exactly():
    # Velocity Verlet is exact for constant acceleration: x = x0 + v0 t + a t^2 / 2.
    tpl = RigidTemplate.sphere(1e-3, 489.0)
    state = build_state(tpl, np.zeros((1, 3)), velocities=[[0.5, 0.0, 1.0]],
                        angular_velocities=[[0.0, 3.0, 0.0]])
    force = np.array([[0.0, 0.0, -9.81 * tpl.mass]])
    torque = np.array([[1e-9, 0.0, 0.0]])
    dt, n = 1e-4, 1000
    for _ in range(n):
        rb.kick(state, 0.5 * dt, force, torque)
        rb.drift(state, dt)
        rb.kick(state, 0.5 * dt, force, torque)
    t = n * dt
    np.testing.assert_allclose(state.body_pos[0], [0.5 * t, 0.0, t - 0.5 * 9.81 * t * t],
                               rtol=1e-12, atol=1e-15)
    # A sphere's inertia is isotropic: omega = omega0 + T t / I, exactly.
    np.testing.assert_allclose(state.body_angvel[0], [1e-9 * t / tpl.inertia[0], 3.0, 0.0],
                               rtol=1e-11, atol=1e-9)


def test_bad_input_is_named():
    state = build_state(_clump(), np.zeros((1, 3)))
    with pytest.raises(InputError, match="dt"):
        rb.drift(state, -1.0)
    with pytest.raises(InputError, match="force: body 0"):
        rb.kick(state, 1e-6, [[np.nan, 0, 0]], np.zeros((1, 3)))
    state.body_pos[0, 1] = np.nan
    with pytest.raises(InputError, match="body 0: pos is not finite at step 12"):
        state.check_finite(step=12)
    with pytest.raises(InputError, match="positions: non-finite value .* at body 1"):
        build_state(_clump(), [[0.0, 0.0, 0.0], [0.0, np.nan, 0.0]])
    with pytest.raises(InputError, match="angular_velocities: non-finite value .* at body 0"):
        build_state(_clump(), np.zeros((1, 3)), angular_velocities=[[np.inf, 0, 0]])
    with pytest.raises(InputError, match="quaternions: body 1"):
        build_state(_clump(), np.zeros((2, 3)), [[1, 0, 0, 0], [1, 1, 0, 0]])
    with pytest.raises(InputError, match="radius"):
        RigidTemplate.sphere(0.0, 489.0)
    with pytest.raises(InputError, match="density"):
        RigidTemplate.sphere(1e-3, -1.0)


def test_integrator_bitwise_identical_across_thread_counts():
    # Each body is updated by itself (no reductions), so 1 and 2 threads agree bit for bit.
    import numba
    rng = np.random.default_rng(12)
    nb = 500
    base = build_state(_clump(), rng.normal(size=(nb, 3)), _random_quats(rng, nb),
                       velocities=rng.normal(size=(nb, 3)),
                       angular_velocities=rng.normal(size=(nb, 3)) * 50)
    force = rng.normal(size=(nb, 3)) * 1e-3
    torque = rng.normal(size=(nb, 3)) * 1e-7
    out = []
    old = numba.get_num_threads()
    try:
        for th in (1, min(2, numba.config.NUMBA_NUM_THREADS)):
            numba.set_num_threads(th)
            s = base.copy()
            for _ in range(50):
                rb.kick(s, 0.5e-6, force, torque)
                rb.drift(s, 1e-6)
                rb.kick(s, 0.5e-6, force, torque)
            out.append(s)
    finally:
        numba.set_num_threads(old)
    s = base.copy()  # the serial twins give the same bits
    for _ in range(50):
        rb._kick_serial(0.5e-6, s.body_vel, s.body_angvel, s.body_quat, s.body_mass,
                        s.body_inertia, force, torque)
        rb._drift_serial(1e-6, s.body_pos, s.body_vel, s.body_quat, s.body_angvel,
                         s.body_inertia)
        rb._sphere_positions_serial(s.body_pos, s.body_quat, s.body_first, s.sphere_local,
                                    s.sphere_pos)
        rb._kick_serial(0.5e-6, s.body_vel, s.body_angvel, s.body_quat, s.body_mass,
                        s.body_inertia, force, torque)
    out.append(s)
    for name in ("body_pos", "body_vel", "body_quat", "body_angvel", "sphere_pos"):
        assert getattr(out[0], name).tobytes() == getattr(out[1], name).tobytes(), name
        assert getattr(out[0], name).tobytes() == getattr(out[2], name).tobytes(), name


def test_spherical_top_rotates_exactly_about_its_angular_velocity():
    # Equal principal moments: omega is constant and R(t) = exp([omega] t) R(0) (SciPy).
    tpl = RigidTemplate(np.array([[1e-3, 0, 0], [-1e-3, 0, 0]]), np.array([5e-4, 5e-4]),
                        1e-5, np.full(3, 2e-11))
    rng = np.random.default_rng(13)
    q0 = _random_quats(rng, 1)
    w = np.array([[30.0, -40.0, 120.0]])
    state = build_state(tpl, np.zeros((1, 3)), q0, angular_velocities=w)
    dt, n = 1e-4, 2000
    rb.step_free(state, dt, n)
    ref = Rotation.from_rotvec(w[0] * n * dt) * Rotation.from_quat(q0[0, [1, 2, 3, 0]])
    got = Rotation.from_quat(state.body_quat[0, [1, 2, 3, 0]])
    assert (got.inv() * ref).magnitude() < 1e-10  # 26 rad turned; round-off only
    np.testing.assert_allclose(state.body_angvel, w, rtol=1e-11)  # round-off, 2000 steps


def test_single_sphere_step_skips_its_orientation_and_keeps_the_motion():
    # A single sphere at its body's centre: the engine's step (`_move_body`) neither turns its
    # quaternion nor rotates w into a body frame (its kick is I w + h T in the world frame);
    # the general kernels (which still turn it) give the same motion to round-off.
    from dem_core.step import _kick_drift_place
    rng = np.random.default_rng(5)
    tpl = RigidTemplate.sphere(2e-3, 489.0)
    q = _random_quats(rng, 3)
    pos = rng.normal(size=(3, 3)) * 0.01
    force, torque = rng.normal(0, 1e-3, (3, 3)), rng.normal(0, 1e-7, (3, 3))
    h, dt = 5e-6, 1e-5
    runs = []
    for engine_step in (True, False):
        st = build_state(tpl, pos, quaternions=q, velocities=np.full((3, 3), 0.1),
                         angular_velocities=[[3.0, -2.0, 40.0], [0.0, 5.0, 0.0], [1.0, 1.0, 1.0]])
        q0 = st.body_quat.copy()
        if engine_step:
            _kick_drift_place(h, dt, 0.0, 0.0, 1.0, st.body_pos, st.body_vel, st.body_quat,
                              st.body_angvel, st.body_mass, st.body_inertia, force, torque,
                              st.body_first, st.sphere_local, st.sphere_pos, st.sphere_pos.copy())
        else:
            rb._kick(h, st.body_vel, st.body_angvel, st.body_quat, st.body_mass, st.body_inertia,
                     force, torque)
            rb._drift(dt, st.body_pos, st.body_vel, st.body_quat, st.body_angvel, st.body_inertia)
            rb._sphere_positions(st.body_pos, st.body_quat, st.body_first, st.sphere_local,
                                 st.sphere_pos)
        runs.append(st)
    fast, general = runs
    assert np.array_equal(fast.body_quat, q0)                 # not turned
    assert not np.allclose(general.body_quat, q0, atol=1e-6)  # the general drift turns it
    assert np.array_equal(fast.body_pos, general.body_pos)
    assert np.array_equal(fast.sphere_pos, fast.body_pos)
    np.testing.assert_allclose(fast.body_angvel, general.body_angvel, rtol=0, atol=1e-14 * 40.0)
    # the world-frame kick is the body-frame one: w' = w + h T / I for equal moments
    w0 = np.array([[3.0, -2.0, 40.0], [0.0, 5.0, 0.0], [1.0, 1.0, 1.0]])
    np.testing.assert_allclose(fast.body_angvel, w0 + h * torque / tpl.inertia[0], rtol=1e-14)
