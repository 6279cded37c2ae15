"""Rigid-body kinematics and time integration of clumps (spheres are the one-sphere case).

Scheme: velocity Verlet (kick-drift-kick) for the centre of mass, and for the rotation the
NO_SQUISH symplectic splitting of the free rotor (Miller, Eleftheriou, Pattnaik, Ndirango,
Newns & Martyna, J. Chem. Phys. 116, 8649 (2002), Eq. 2.22 ff.; the scheme of LAMMPS
``fix rigid/nve``). One step of length dt is

1. ``kick(dt/2)``: v += dt/2 F/m; body-frame angular momentum pi = I R^T omega,
   pi += dt/2 R^T T (torque T in the world frame), omega = R pi / I;
2. ``drift(dt)``: x += dt v; the free rotor (Euler's equations in the body frame, torque
   free) over dt as the symmetric product of exact rotations about the principal axes
   R3(dt/2) R2(dt/2) R1(dt) R2(dt/2) R3(dt/2), where Rk(t) turns the body by
   t pi_k / I_k about its own axis k (q <- q * (cos(phi/2), sin(phi/2) e_k)) and counter-rotates
   pi, so the world angular momentum R pi is unchanged to round-off in every sub-step;
3. ``sphere_positions`` and the forces/torques at the new positions (engine, contact code);
4. ``kick(dt/2)``.

Properties (measured in tests/test_rigid_body.py): second order, time-reversible and
symplectic; with no torque the world angular momentum is conserved to round-off and the
kinetic energy oscillates with an amplitude O((|omega| dt)^2) without secular drift. The
quaternion is renormalised after each drift (round-off only). A spherical top (equal
moments: single spheres) takes the exact rotation about its constant angular velocity instead,
and its kick is taken in the world frame (I w + h T, frame-free for equal moments). In the
engine's step (`_move_body`) a single sphere at its body's centre is not turned at all: no
force depends on a sphere's orientation, so, as LIGGGHTS's ``nve/sphere``, its quaternion
keeps its initial value (that saves the drift's sine, cosine and two square roots and the
rotations of the drift and the placement: measured, over a quarter of a 4 mm-sphere drum's
step). Forces used in step 3 see the
half-step velocities v(t + dt/2), as in LIGGGHTS's velocity Verlet.

The stored angular velocity is in the WORLD frame (dem_core convention, see
`dem_core.state`); the body-frame momentum is a local of each kernel, so no extra state.

Kernels (njit, callable from other njit code; arrays as in `dem_core.state`):

- ``_sphere_positions(body_pos, body_quat, body_first, sphere_local, sphere_pos)``:
  sphere_pos[s] = body_pos[b] + R(q_b) sphere_local[s]; prange over bodies.
- ``_kick(h, body_vel, body_angvel, body_quat, body_mass, body_inertia, body_force,
  body_torque)``: step 1/4 with h = dt/2; force and torque (nb, 3) world frame [N], [N m].
- ``_drift(dt, body_pos, body_vel, body_quat, body_angvel, body_inertia)``: step 2.
- ``_wrap_bodies(period, z0, body_pos, body_first, sphere_pos) -> int``: periodic axial
  boundary: a body whose centre of mass left [z0, z0 + period) is shifted back by whole
  periods along z with its spheres (serial; returns the number moved).
- ``_kinetic_energy(body_vel, body_angvel, body_quat, body_mass, body_inertia) -> (trans, rot)``
  [J].
- ``_angular_momentum(body_pos, body_vel, body_angvel, body_quat, body_mass, body_inertia)
  -> (3,)`` world angular momentum about the origin [kg m^2/s].
- ``quat_rotate(w, x, y, z, vx, vy, vz) -> (3 floats)`` and ``quat_rotate_inv`` (inline
  helpers: R v and R^T v).
- ``_kick_body``, ``_drift_body``, ``_place_spheres``, ``_wrap_body``: the per-body parts of
  the four kernels above (inline), so that the engine runs kick, drift, sphere positions and
  wrap of a body in one parallel loop (`dem_core.step._kick_drift_place`) with the same
  arithmetic, bit for bit, as the separate kernels.
- ``_kick_serial``, ``_drift_serial``, ``_sphere_positions_serial``: the same kernels compiled
  without ``parallel`` (same arguments, same results bit for bit), for loops of many steps
  over few bodies: a parallel launch per step costs microseconds, and milliseconds when the
  machine is oversubscribed.

Public wrappers `sphere_positions`, `kick`, `drift`, `wrap_bodies`, `kinetic_energy`, `angular_momentum`
take a `dem_core.state.State`, validate, and call the kernels.
"""
from __future__ import annotations

import numpy as np
from numba import jit, prange

from dem_core.config import JIT, PARALLEL_JIT
from dem_core.state import State
from seedcal.errors import InputError

__all__ = ["sphere_positions", "kick", "drift", "step_free", "wrap_bodies", "kinetic_energy",
           "angular_momentum", "quat_rotate", "quat_rotate_inv"]


@jit(inline="always", **JIT)
def quat_rotate(w, x, y, z, vx, vy, vz):
    """R(q) v for a unit quaternion q = (w, x, y, z): v + 2w (u x v) + 2 u x (u x v)."""
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (vx + w * tx + (y * tz - z * ty),
            vy + w * ty + (z * tx - x * tz),
            vz + w * tz + (x * ty - y * tx))


@jit(inline="always", **JIT)
def quat_rotate_inv(w, x, y, z, vx, vy, vz):
    """R(q)^T v (world -> body)."""
    return quat_rotate(w, -x, -y, -z, vx, vy, vz)


@jit(inline="always", **JIT)
def _place_spheres(b, body_pos, body_quat, body_first, sphere_local, sphere_pos):
    """Body b's spheres at x_b + R(q_b) local (the per-body part of `_sphere_positions`)."""
    w, x, y, z = body_quat[b, 0], body_quat[b, 1], body_quat[b, 2], body_quat[b, 3]
    for s in range(body_first[b], body_first[b + 1]):
        rx, ry, rz = quat_rotate(w, x, y, z, sphere_local[s, 0], sphere_local[s, 1],
                                 sphere_local[s, 2])
        sphere_pos[s, 0] = body_pos[b, 0] + rx
        sphere_pos[s, 1] = body_pos[b, 1] + ry
        sphere_pos[s, 2] = body_pos[b, 2] + rz


@jit(inline="always", **JIT)
def _kick_body(b, h, body_vel, body_angvel, body_quat, body_mass, body_inertia, body_force,
               body_torque):
    """Kick of body b by h (the per-body part of `_kick`)."""
    inv_m = 1.0 / body_mass[b]
    body_vel[b, 0] += h * body_force[b, 0] * inv_m
    body_vel[b, 1] += h * body_force[b, 1] * inv_m
    body_vel[b, 2] += h * body_force[b, 2] * inv_m
    i1, i2, i3 = body_inertia[b, 0], body_inertia[b, 1], body_inertia[b, 2]
    if i1 == i2 and i2 == i3:
        # a spherical top (a single sphere): I w + h T is the same in every frame, so the
        # update is taken in the world frame, without the two rotations
        body_angvel[b, 0] = (i1 * body_angvel[b, 0] + h * body_torque[b, 0]) / i1
        body_angvel[b, 1] = (i1 * body_angvel[b, 1] + h * body_torque[b, 1]) / i1
        body_angvel[b, 2] = (i1 * body_angvel[b, 2] + h * body_torque[b, 2]) / i1
        return
    w, x, y, z = body_quat[b, 0], body_quat[b, 1], body_quat[b, 2], body_quat[b, 3]
    # body-frame angular momentum plus the body-frame torque impulse
    ox, oy, oz = quat_rotate_inv(w, x, y, z, body_angvel[b, 0], body_angvel[b, 1],
                                 body_angvel[b, 2])
    tx, ty, tz = quat_rotate_inv(w, x, y, z, body_torque[b, 0], body_torque[b, 1],
                                 body_torque[b, 2])
    ox = (i1 * ox + h * tx) / i1
    oy = (i2 * oy + h * ty) / i2
    oz = (i3 * oz + h * tz) / i3
    wx, wy, wz = quat_rotate(w, x, y, z, ox, oy, oz)
    body_angvel[b, 0] = wx
    body_angvel[b, 1] = wy
    body_angvel[b, 2] = wz


@jit(**PARALLEL_JIT)
def _sphere_positions(body_pos, body_quat, body_first, sphere_local, sphere_pos):
    for b in prange(body_pos.shape[0]):
        _place_spheres(b, body_pos, body_quat, body_first, sphere_local, sphere_pos)


@jit(**PARALLEL_JIT)
def _kick(h, body_vel, body_angvel, body_quat, body_mass, body_inertia, body_force,
          body_torque):
    for b in prange(body_vel.shape[0]):
        _kick_body(b, h, body_vel, body_angvel, body_quat, body_mass, body_inertia, body_force,
                   body_torque)


@jit(inline="always", **JIT)
def _rotate_about_axis(k, phi, w, x, y, z, p1, p2, p3):
    """Exact flow of T_k = pi_k^2 / (2 I_k): turn the body by phi about its axis k.

    q <- q * (cos(phi/2), sin(phi/2) e_k); pi <- Rk(phi)^T pi (world momentum unchanged).
    """
    c = np.cos(0.5 * phi)
    s = np.sin(0.5 * phi)
    cp = c * c - s * s  # cos(phi), sin(phi) from the half angle: two trig calls, not four
    sp = 2.0 * s * c
    if k == 0:
        nw, nx, ny, nz = c * w - s * x, c * x + s * w, c * y + s * z, c * z - s * y
        q2 = cp * p2 + sp * p3
        q3 = -sp * p2 + cp * p3
        return nw, nx, ny, nz, p1, q2, q3
    elif k == 1:
        nw, nx, ny, nz = c * w - s * y, c * x - s * z, c * y + s * w, c * z + s * x
        q1 = cp * p1 - sp * p3
        q3 = sp * p1 + cp * p3
        return nw, nx, ny, nz, q1, p2, q3
    else:
        nw, nx, ny, nz = c * w - s * z, c * x + s * y, c * y - s * x, c * z + s * w
        q1 = cp * p1 + sp * p2
        q2 = -sp * p1 + cp * p2
        return nw, nx, ny, nz, q1, q2, p3


@jit(inline="always", **JIT)
def _free_rotor(dt, w, x, y, z, p1, p2, p3, i1, i2, i3):
    """NO_SQUISH free-rotor step: R3(dt/2) R2(dt/2) R1(dt) R2(dt/2) R3(dt/2).

    A spherical top (i1 = i2 = i3, e.g. a single sphere) turns exactly about its fixed
    angular velocity: one rotation by |omega| dt, the exact flow, taken directly.
    """
    if i1 == i2 and i2 == i3:
        ox, oy, oz = p1 / i1, p2 / i1, p3 / i1
        om = np.sqrt(ox * ox + oy * oy + oz * oz)
        if om > 0.0:
            c = np.cos(0.5 * om * dt)
            s = np.sin(0.5 * om * dt) / om
            ax, ay, az = s * ox, s * oy, s * oz
            nw = c * w - ax * x - ay * y - az * z
            nx = c * x + ax * w + (y * az - z * ay)
            ny = c * y + ay * w + (z * ax - x * az)
            nz = c * z + az * w + (x * ay - y * ax)
            inv = 1.0 / np.sqrt(nw * nw + nx * nx + ny * ny + nz * nz)
            return nw * inv, nx * inv, ny * inv, nz * inv, p1, p2, p3
        return w, x, y, z, p1, p2, p3
    h = 0.5 * dt
    w, x, y, z, p1, p2, p3 = _rotate_about_axis(2, h * p3 / i3, w, x, y, z, p1, p2, p3)
    w, x, y, z, p1, p2, p3 = _rotate_about_axis(1, h * p2 / i2, w, x, y, z, p1, p2, p3)
    w, x, y, z, p1, p2, p3 = _rotate_about_axis(0, dt * p1 / i1, w, x, y, z, p1, p2, p3)
    w, x, y, z, p1, p2, p3 = _rotate_about_axis(1, h * p2 / i2, w, x, y, z, p1, p2, p3)
    w, x, y, z, p1, p2, p3 = _rotate_about_axis(2, h * p3 / i3, w, x, y, z, p1, p2, p3)
    inv = 1.0 / np.sqrt(w * w + x * x + y * y + z * z)
    return w * inv, x * inv, y * inv, z * inv, p1, p2, p3


@jit(inline="always", **JIT)
def _drift_body(b, dt, body_pos, body_vel, body_quat, body_angvel, body_inertia):
    """Drift of body b over dt (the per-body part of `_drift`)."""
    body_pos[b, 0] += dt * body_vel[b, 0]
    body_pos[b, 1] += dt * body_vel[b, 1]
    body_pos[b, 2] += dt * body_vel[b, 2]
    w, x, y, z = body_quat[b, 0], body_quat[b, 1], body_quat[b, 2], body_quat[b, 3]
    i1, i2, i3 = body_inertia[b, 0], body_inertia[b, 1], body_inertia[b, 2]
    ox, oy, oz = quat_rotate_inv(w, x, y, z, body_angvel[b, 0], body_angvel[b, 1],
                                 body_angvel[b, 2])
    w, x, y, z, p1, p2, p3 = _free_rotor(dt, w, x, y, z, i1 * ox, i2 * oy, i3 * oz,
                                         i1, i2, i3)
    body_quat[b, 0] = w
    body_quat[b, 1] = x
    body_quat[b, 2] = y
    body_quat[b, 3] = z
    wx, wy, wz = quat_rotate(w, x, y, z, p1 / i1, p2 / i2, p3 / i3)
    body_angvel[b, 0] = wx
    body_angvel[b, 1] = wy
    body_angvel[b, 2] = wz


@jit(**PARALLEL_JIT)
def _drift(dt, body_pos, body_vel, body_quat, body_angvel, body_inertia):
    for b in prange(body_pos.shape[0]):
        _drift_body(b, dt, body_pos, body_vel, body_quat, body_angvel, body_inertia)


@jit(inline="always", **JIT)
def _wrap_body(b, period, z0, body_pos, body_first, sphere_pos):
    """Body b back into [z0, z0 + period) with its spheres; returns 1 if it moved, else 0."""
    z = body_pos[b, 2]
    if not (z < z0 or z >= z0 + period):
        return 0
    shift = period * np.floor((z - z0) / period)
    body_pos[b, 2] = z - shift
    if body_pos[b, 2] >= z0 + period:  # round-off at the upper end
        body_pos[b, 2] -= period
        shift += period
    elif body_pos[b, 2] < z0:
        body_pos[b, 2] += period
        shift -= period
    for s in range(body_first[b], body_first[b + 1]):
        sphere_pos[s, 2] -= shift
    return 1


@jit(**JIT)
def _min_image(dz, period):
    """The z separation to the nearest periodic image, dz - L floor(dz / L + 1/2); dz if 0."""
    if period <= 0.0:
        return dz
    return dz - period * np.floor(dz / period + 0.5)


@jit(inline="always", **JIT)
def _move_body(b, h, dt, period, z0, lim, body_pos, body_vel, body_quat, body_angvel, body_mass,
               body_inertia, body_force, body_torque, body_first, sphere_local, sphere_pos, ref_pos):
    """Steps 1-2 of a Verlet step for body b: kick(h), drift(dt), its spheres placed, the
    periodic wrap (period 0: none); returns how many of its spheres lie farther than
    sqrt(lim) from their place at the last neighbour-list build (nearest image)."""
    _kick_body(b, h, body_vel, body_angvel, body_quat, body_mass, body_inertia, body_force,
               body_torque)
    s0 = body_first[b]
    if (body_first[b + 1] == s0 + 1 and sphere_local[s0, 0] == 0.0
            and sphere_local[s0, 1] == 0.0 and sphere_local[s0, 2] == 0.0):
        # a single sphere at its body's centre: no force depends on its orientation, so (as
        # LIGGGHTS's nve/sphere) its quaternion is not integrated; its w is constant in free
        # flight (a spherical top), and the sphere sits at the centre of mass
        for c in range(3):
            body_pos[b, c] += dt * body_vel[b, c]
            sphere_pos[s0, c] = body_pos[b, c]
    else:
        _drift_body(b, dt, body_pos, body_vel, body_quat, body_angvel, body_inertia)
        _place_spheres(b, body_pos, body_quat, body_first, sphere_local, sphere_pos)
    if period > 0.0:
        _wrap_body(b, period, z0, body_pos, body_first, sphere_pos)
    far = 0
    for s in range(body_first[b], body_first[b + 1]):
        dx = sphere_pos[s, 0] - ref_pos[s, 0]
        dy = sphere_pos[s, 1] - ref_pos[s, 1]
        dz = _min_image(sphere_pos[s, 2] - ref_pos[s, 2], period)
        if dx * dx + dy * dy + dz * dz > lim:
            far += 1
    return far


@jit(**JIT)
def _wrap_bodies(period, z0, body_pos, body_first, sphere_pos):
    """Periodic z: a body whose centre of mass left [z0, z0 + period) is moved back by whole
    periods, its spheres with it (they keep their place in the body). Returns the number of
    bodies moved. Serial: a compare per body, cheaper than a parallel launch."""
    moved = 0
    for b in range(body_pos.shape[0]):
        moved += _wrap_body(b, period, z0, body_pos, body_first, sphere_pos)
    return moved


@jit(**JIT)
def _kinetic_energy(body_vel, body_angvel, body_quat, body_mass, body_inertia):
    trans = 0.0
    rot = 0.0
    for b in range(body_vel.shape[0]):
        trans += 0.5 * body_mass[b] * (body_vel[b, 0] ** 2 + body_vel[b, 1] ** 2
                                       + body_vel[b, 2] ** 2)
        ox, oy, oz = quat_rotate_inv(body_quat[b, 0], body_quat[b, 1], body_quat[b, 2],
                                     body_quat[b, 3], body_angvel[b, 0], body_angvel[b, 1],
                                     body_angvel[b, 2])
        rot += 0.5 * (body_inertia[b, 0] * ox * ox + body_inertia[b, 1] * oy * oy
                      + body_inertia[b, 2] * oz * oz)
    return trans, rot


@jit(**JIT)
def _angular_momentum(body_pos, body_vel, body_angvel, body_quat, body_mass, body_inertia):
    out = np.zeros(3)
    for b in range(body_pos.shape[0]):
        w, x, y, z = body_quat[b, 0], body_quat[b, 1], body_quat[b, 2], body_quat[b, 3]
        ox, oy, oz = quat_rotate_inv(w, x, y, z, body_angvel[b, 0], body_angvel[b, 1],
                                     body_angvel[b, 2])
        lx, ly, lz = quat_rotate(w, x, y, z, body_inertia[b, 0] * ox,
                                 body_inertia[b, 1] * oy, body_inertia[b, 2] * oz)
        m = body_mass[b]
        px, py, pz = m * body_vel[b, 0], m * body_vel[b, 1], m * body_vel[b, 2]
        rx, ry, rz = body_pos[b, 0], body_pos[b, 1], body_pos[b, 2]
        out[0] += lx + ry * pz - rz * py
        out[1] += ly + rz * px - rx * pz
        out[2] += lz + rx * py - ry * px
    return out


# Serial twins compiled from the same source (prange runs as range): for loops over many
# steps of a few bodies, where launching a parallel region per step costs more than the work
# (and, on an oversubscribed machine, can cost milliseconds per launch: measured 6.4 ms per
# step for one body at 2 threads under load, 4 us at 1 thread).
# Not cached: Numba's on-disk cache keys a function by its source location and signature, not
# by its flags, so a cached twin of a parallel kernel can load the parallel machine code (seen
# in a clean clone: the serial free-flight loop ran parallel regions and took minutes).
# (getattr: under NUMBA_DISABLE_JIT=1 the kernels are plain functions without .py_func)
_SERIAL_JIT = dict(JIT, cache=False)
_sphere_positions_serial = jit(**_SERIAL_JIT)(getattr(_sphere_positions, "py_func", _sphere_positions))
_kick_serial = jit(**_SERIAL_JIT)(getattr(_kick, "py_func", _kick))
_drift_serial = jit(**_SERIAL_JIT)(getattr(_drift, "py_func", _drift))


@jit(**JIT)
def _step_free(dt, n_steps, body_pos, body_vel, body_quat, body_angvel, body_inertia):
    """n_steps force-free steps (kicks vanish, so only drifts): for tests and benchmarks."""
    for _ in range(n_steps):
        _drift_serial(dt, body_pos, body_vel, body_quat, body_angvel, body_inertia)


def _check_state(state):
    if not isinstance(state, State):
        raise InputError("state: expected a dem_core.state.State")


def _check_dt(name, dt):
    dt = float(dt)
    if not np.isfinite(dt) or dt <= 0:
        raise InputError(f"{name}: must be a finite time > 0 [s], got {dt!r}")
    return dt


def sphere_positions(state: State) -> np.ndarray:
    """Recompute ``state.sphere_pos`` in place from the bodies; returns it [m]."""
    _check_state(state)
    _sphere_positions(state.body_pos, state.body_quat, state.body_first, state.sphere_local,
                      state.sphere_pos)
    return state.sphere_pos


def _vec_array(name, a, nb):
    a = np.ascontiguousarray(a, dtype=np.float64)
    if a.shape != (nb, 3):
        raise InputError(f"{name}: shape {a.shape}, expected ({nb}, 3)")
    bad = ~np.isfinite(a).all(axis=1)
    if bad.any():
        raise InputError(f"{name}: body {int(np.argmax(bad))} has a non-finite value")
    return a


def kick(state: State, h: float, force, torque) -> None:
    """Velocity half-step: v += h F/m, angular momentum += h T (world force [N], torque [N m])."""
    _check_state(state)
    h = _check_dt("h", h)
    nb = state.n_bodies
    _kick(h, state.body_vel, state.body_angvel, state.body_quat, state.body_mass,
          state.body_inertia, _vec_array("force", force, nb), _vec_array("torque", torque, nb))


def drift(state: State, dt: float) -> None:
    """Position/orientation step over dt [s] (free rotor, NO_SQUISH); updates sphere_pos too."""
    _check_state(state)
    dt = _check_dt("dt", dt)
    _drift(dt, state.body_pos, state.body_vel, state.body_quat, state.body_angvel,
           state.body_inertia)
    sphere_positions(state)


def step_free(state: State, dt: float, n_steps: int) -> None:
    """`n_steps` steps with no force or torque (a free flight), then sphere positions."""
    _check_state(state)
    dt = _check_dt("dt", dt)
    n_steps = int(n_steps)
    if n_steps < 0:
        raise InputError(f"n_steps: must be >= 0, got {n_steps}")
    _step_free(dt, n_steps, state.body_pos, state.body_vel, state.body_quat,
               state.body_angvel, state.body_inertia)
    sphere_positions(state)


def wrap_bodies(state: State, period: float, origin: float = 0.0) -> int:
    """Wrap the bodies into the axial period [origin, origin + period) along z [m], in place.

    A body whose centre of mass lies outside is shifted by whole periods, its spheres with it
    (``state.sphere_pos`` must be current). Returns the number of bodies moved.
    """
    _check_state(state)
    L = float(period)
    z0 = float(origin)
    if not (np.isfinite(L) and L > 0):
        raise InputError(f"period: must be a finite length > 0 [m], got {period!r}")
    if not np.isfinite(z0):
        raise InputError(f"origin: must be finite [m], got {origin!r}")
    return int(_wrap_bodies(L, z0, state.body_pos, state.body_first, state.sphere_pos))


def kinetic_energy(state: State) -> tuple[float, float]:
    """(translational, rotational) kinetic energy of all bodies [J]."""
    _check_state(state)
    return _kinetic_energy(state.body_vel, state.body_angvel, state.body_quat,
                           state.body_mass, state.body_inertia)


def angular_momentum(state: State) -> np.ndarray:
    """Total angular momentum about the world origin, (3,) [kg m^2/s]."""
    _check_state(state)
    return _angular_momentum(state.body_pos, state.body_vel, state.body_angvel,
                             state.body_quat, state.body_mass, state.body_inertia)
