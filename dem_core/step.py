"""The fused Verlet step: up to n steps of velocity Verlet in as few parallel regions as the
physics allows (`_advance`, called by `dem_core.engine.Engine.run`).

A step is: the walls moved (they touch no body's kinematics, so moving them first gives the
same result), each body's first kick, drift, sphere placement, periodic wrap and skin check
(`_kick_drift_place`, one parallel loop, or the previous step's force loop), then the forces
at the new positions with the second kick and the next step's first kick and drift in the same
body loop (`dem_core.forces._forces`). Each body's arithmetic is the one of separate loops, so
the bits are the same (tests/test_engine.py). A step whose drift takes a sphere farther than
half the skin from its place at the last neighbour-list build stops after the drift: the
engine rebuilds the list and finishes that step.
"""
from __future__ import annotations

from numba import jit, prange

from dem_core import walls as W
from dem_core.config import JIT, PARALLEL_JIT
from dem_core.forces import _forces
from dem_core.rigid_body import _move_body

__all__: list[str] = []


@jit(**PARALLEL_JIT)
def _kick_drift_place(h, dt, period, z0, half_skin, body_pos, body_vel, body_quat, body_angvel,
                      body_mass, body_inertia, body_force, body_torque, body_first,
                      sphere_local, sphere_pos, ref_pos):
    """Steps 1-2 of a step for every body in one parallel loop (`rigid_body._move_body`): kick(h),
    drift(dt), sphere positions, the periodic wrap (period 0: none); returns how many
    spheres moved more than half_skin from their place at the last neighbour-list build (> 0:
    rebuild). The first step of each `_advance` call; later steps do this in the force kernel's
    body loop."""
    lim = half_skin * half_skin
    far = 0
    for b in prange(body_pos.shape[0]):
        far += _move_body(b, h, dt, period, z0, lim, body_pos, body_vel, body_quat, body_angvel,
                          body_mass, body_inertia, body_force, body_torque, body_first,
                          sphere_local, sphere_pos, ref_pos)
    return far


@jit(**JIT)
def _advance(n_steps, dt, gx, gy, gz, half_skin, moving_walls, period, z0, bodies, spheres, pair_list, owners,
             walls, tables, clip_attractive, limit_mode, rolling_model, sums):
    """Up to n_steps Verlet steps; returns (full steps done, midway).

    midway is True when the next step stopped after its drift because a sphere moved more than
    half the skin since the last build: the caller rebuilds the list, computes the forces and
    finishes that step with the second kick (`Engine._finish_step`), so no force is ever computed
    with a stale list. body_force/body_torque hold the forces of the current positions on entry
    and, unless midway, on exit.
    """
    h = 0.5 * dt
    if n_steps == 0:
        return 0, False
    # the walls do not touch the bodies' kinematics: moved first, same result as after
    if moving_walls:
        W._advance_walls(walls.point, walls.normal, walls.velocity, walls.omega, walls.origin, dt)
    far = _kick_drift_place(h, dt, period, z0, half_skin, bodies.pos, bodies.vel, bodies.quat,
                            bodies.angvel, bodies.mass, bodies.inertia, sums.force, sums.torque,
                            bodies.first, spheres.local, spheres.pos, spheres.ref_pos)
    if far > 0:
        return 0, True
    lim = half_skin * half_skin
    for step in range(n_steps):
        # forces at the new positions, then the second kick in the same body loop and, unless
        # this is the last step, the next step's first kick and drift there too (same bits as
        # a separate loop: each body's arithmetic is unchanged, and the walls, moved after,
        # touch no body's kinematics)
        last = step == n_steps - 1
        move_dt = 0.0 if last else dt
        far = _forces(dt, h, gx, gy, gz, period, bodies, spheres, pair_list, owners, walls, tables,
                      clip_attractive, limit_mode, rolling_model, sums, move_dt, z0, lim)
        if last:
            break
        if moving_walls:
            W._advance_walls(walls.point, walls.normal, walls.velocity, walls.omega, walls.origin, dt)
        if far > 0:
            return step + 1, True
    return n_steps, False
