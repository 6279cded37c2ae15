"""The per-step force loop: contacts -> contact law -> per-body force and torque.

One call of `_forces` does, in this order:

1. The sphere-sphere pairs of the neighbour list (an ``(m,2)`` int32 array,
   i < j, spheres of different bodies, sorted lexicographically; history ``(m,3)`` aligned with
   it): geometry (n from j to i, delta = r_i + r_j - |x_i - x_j|, contact point c at the middle
   of the overlap, ``c = x_i - (r_i - delta/2) n``, which is also ``x_j + (r_j - delta/2) n``,
   the LIGGGHTS lever of each sphere; with an axial period L > 0 the pair is taken between
   sphere i and the NEAREST IMAGE of sphere j, ``x_j + s e_z`` with
   ``s = L floor((z_i - z_j) / L + 1/2)``, and body j's lever is measured from its image
   ``X_bj + s e_z``; s = 0 when not periodic), the relative surface velocity at c
   ``v_rel = (v_bi + w_bi x (c - X_bi)) - (v_bj + w_bj x (c - X_bj))``, the Hertz-Mindlin kernel
   (`dem_core.contact.hertz_mindlin`) with R* from the two spheres and m* from the two WHOLE
   bodies (both made once per neighbour-list build, `pair_constants`), the tangential history
   updated in place (each pair owns its row, so no race), the
   overlap ``pair_overlap[k]`` (delta [m], 0 when not touching), and what the pair gives each of
   its two bodies (F on i and -F on j; torques ``(c - X_b) x F`` about each body's centre of
   mass plus the rolling-friction torque of each side, `dem_core.contact.rolling`, EDEM
   standard by default, whose lever is the distance from the body's centre of mass to the
   contact point; the relative overlap), summed into each body in increasing pair order.
   The threads share that work as `dem_core.neighbours.pair_owners` splits it (built by the
   caller for its thread count at each neighbour-list rebuild): (a) ``prange`` over the
   crossing pairs, whose two bodies belong to different threads, each kept in its row of
   ``cross_out`` (columns in CROSS_COLUMNS' comment); (b) ``prange`` over the owners: each
   sums, for each of its bodies, the crossing pairs on the body's j side, then runs through
   its own pairs in order, computing each and adding it to both bodies, or adding a crossing
   pair's i side. Every body's sum has the one-thread order, so the forces are the same bits
   for any thread count, without a per-pair buffer for the pairs inside one owner.
2. In the loop of 1(b), each owner then finishes its own bodies, whose pairs it has all summed
   (no other owner reads them: their crossing pairs were computed in 1(a)), one parallel region
   less per step than a loop over the bodies of its own: each body adds its own sphere-wall
   contacts (spheres in body order, walls in wall order; dense wall history ``(ns, nw, 3)``,
   see `dem_core.walls`; m* = the body's mass, R* = the sphere's radius, the wall's velocity at the contact point subtracted;
   only the pairs of the wall list ``wall_near (ns, nw)``, `dem_core.walls.near_walls`, are
   tested: the others cannot touch and their history is 0), then gravity ``m g``; with
   ``kick_h > 0`` the body's velocities then take the step's second kick by kick_h
   (`dem_core.rigid_body`), in the same loop, which saves the engine a parallel region per step
   (0: no kick); with ``move_dt > 0`` too, the body then starts the next step there: its first
   kick, drift, sphere placement and skin check (`dem_core.rigid_body._move_body`), one more
   region saved. A body's motion touches only that body's rows, and all of its pairs were summed
   before, so moving body b while other owners are still summing changes none of their inputs.

On one thread (one owner) there are no crossing pairs: step 1 is the plain loop over the pairs,
in order, each added to its two bodies at once.

The kernel's ``period`` is a float, 0 when not periodic (`dem_core.neighbours.kernel_period`):
one compiled version serves both, the image arithmetic behind a branch on it.

No array is allocated per contact: every kernel below the two loops takes and returns scalars.
Forces and torques are in the world frame [N], [N m]; ``body_contacts (nb,)`` receives the number
of touching contacts of each body (pairs and walls), for observers (is the body in contact?),
and ``body_overlap (nb,)`` its deepest overlap relative to the sphere radius (the smaller one
for a pair), for the engine's blow-up check; ``body_approach (nb,)`` is raised to the largest
normal approach speed -v_rel . n [m/s] of any of the body's touching contacts (never lowered
here: the engine resets it at its checks, so it holds the largest since then), for the
engine's check of the steps per contact at the speeds that occur.
"""
from __future__ import annotations

import numba
import numpy as np
from numba import jit, prange

from dem_core import neighbours
from dem_core.config import JIT, MIN_NORMAL_LENGTH, PARALLEL_JIT
from dem_core.contact.hertz_mindlin import LIMIT_COULOMB_CAPPED, hertz_mindlin
from dem_core.contact.rolling import (ROLLING_CDT, ROLLING_EDEM_RVD, cdt_torque,
                                      edem_rvd_torque, edem_standard_torque)
from dem_core.kernel_args import Bodies, BodySums, Owners, PairList, Spheres, Tables, WallState
from dem_core.rigid_body import _kick_body, _move_body
from dem_core.walls import _wall_contact
from seedcal.errors import InputError

__all__ = ["compute_forces", "pair_constants", "CROSS_COLUMNS", "PAIR_CONSTANT_COLUMNS", "WALL_ROLLING"]

# rolling friction at a wall: on the body's own angular velocity (EDEM's and LIGGGHTS's
# convention: a seed turning with the drum wall meets a rolling torque although it does not roll
# on it) or on its angular velocity relative to the wall's rotation (no torque then)
WALL_ROLLING = {"own": 0.0, "relative": 1.0}

# cross_out (c, CROSS_COLUMNS), one row per crossing pair of `neighbours.pair_owners`, written
# only while the pair touches (its pair_overlap > 0 says the row is current): F on body i (0:3;
# -F on j), delta / smaller radius (3), torque on body i (4:7), normal approach speed [m/s] (7),
# torque on body j (8:11); 11 pads
CROSS_COLUMNS = 12
# pair_constants' columns: R* [m], m* [kg], 1 / min(r_i, r_j) [1/m]
PAIR_CONSTANT_COLUMNS = 3


@jit(inline="always", **JIT)
def _rolling_torques(model, mu_r, fn, fn_el, nx, ny, nz, wix, wiy, wiz, wjx, wjy, wjz,
                     lever2_i, lever2_j, r_eff, cdt_lever):
    """Rolling-friction torques (on body i, on body j) [N m] of one contact, by model id.

    EDEM standard: each body's own w and lever (centre of mass -> contact point), |F_n| with
    damping; EDEM RVD: lever R* (= r against a wall), the same vector on both; LIGGGHTS CDT:
    elastic F_n, lever `cdt_lever`
    (R* for pairs, r - delta/2 against a wall), w_i - w_j, opposite on j.
    lever2_i, lever2_j are the squared EDEM-standard levers: their square roots are taken here,
    only for the model that uses them (two square roots per contact fewer for the others).
    (`dem_core.contact.rolling` has the formulas and sources.) A wall is side j with w_j = 0.
    """
    if model == ROLLING_CDT:
        tx, ty, tz = cdt_torque(mu_r, fn_el, cdt_lever, nx, ny, nz,
                                wix - wjx, wiy - wjy, wiz - wjz)
        return tx, ty, tz, -tx, -ty, -tz
    if model == ROLLING_EDEM_RVD:
        tx, ty, tz = edem_rvd_torque(mu_r, abs(fn), r_eff, nx, ny, nz,
                                     wix, wiy, wiz, wjx, wjy, wjz)
        return tx, ty, tz, tx, ty, tz
    tix, tiy, tiz = edem_standard_torque(mu_r, abs(fn), np.sqrt(lever2_i), wix, wiy, wiz)
    tjx, tjy, tjz = edem_standard_torque(mu_r, abs(fn), np.sqrt(lever2_j), wjx, wjy, wjz)
    return tix, tiy, tiz, tjx, tjy, tjz


@jit(**JIT)
def pair_constants(pairs, sphere_body, sphere_radius, body_mass):
    """The step-invariant inputs of each listed pair's law, (m, PAIR_CONSTANT_COLUMNS): R* =
    r_i r_j / (r_i + r_j) [m], m* = m_bi m_bj / (m_bi + m_bj) of the two whole bodies [kg], and
    1 / min(r_i, r_j) [1/m] (for the relative overlap). Made once per neighbour-list build, so
    that the force loop does not repeat three divisions per touching pair each step; the same
    expressions as it computed before, so the same bits."""
    out = np.empty((pairs.shape[0], PAIR_CONSTANT_COLUMNS))
    for k in range(pairs.shape[0]):
        ri = sphere_radius[pairs[k, 0]]
        rj = sphere_radius[pairs[k, 1]]
        mi = body_mass[sphere_body[pairs[k, 0]]]
        mj = body_mass[sphere_body[pairs[k, 1]]]
        out[k, 0] = ri * rj / (ri + rj)
        out[k, 1] = mi * mj / (mi + mj)
        out[k, 2] = 1.0 / min(ri, rj)
    return out


@jit(inline="always", **JIT)
def _pair_contact(k, dt, period, body_pos, body_vel, body_angvel, body_mass, body_material,
                  sphere_body, sphere_pos, sphere_radius, pairs, pair_hist, pair_overlap, pair_const,
                  e_eff, g_eff, beta, mu_s, mu_r, clip_attractive, limit_mode, rolling_model):
    """Pair k of the list: its contact law, history (in place) and overlap delta [m] into
    pair_overlap[k] (0 when not touching), R* and m* from its row of `pair_constants`; returns
    (touching, F on body i (3), torque on body i (3), torque on body j (3), delta / smaller
    radius, normal approach speed -v_rel . n [m/s]), F on j being -F."""
    i = pairs[k, 0]
    j = pairs[k, 1]
    bi = sphere_body[i]
    bj = sphere_body[j]
    dx = sphere_pos[i, 0] - sphere_pos[j, 0]
    dy = sphere_pos[i, 1] - sphere_pos[j, 1]
    dz = sphere_pos[i, 2] - sphere_pos[j, 2]
    # periodic z: j's nearest image is at x_j + shift e_z (period 0: not periodic)
    if period > 0.0:
        shift = period * np.floor(dz / period + 0.5)
        dz -= shift
    d2 = dx * dx + dy * dy + dz * dz
    ri = sphere_radius[i]
    rj = sphere_radius[j]
    reach = ri + rj
    # a pair clearly apart skips the square root (the 1e-9 margin dwarfs the rounding of
    # d2 and reach^2, so the exact test below decides every pair near touching)
    far = d2 > 1.000000001 * reach * reach
    dist = 0.0 if far else np.sqrt(d2)
    delta = reach - dist
    if far or delta <= 0.0 or dist < MIN_NORMAL_LENGTH:
        # not touching: the contact is over, its spring is forgotten (as in LIGGGHTS)
        # (only its overlap is stored: the caller writes nothing else for a pair not touching)
        for c in range(3):
            pair_hist[k, c] = 0.0
        pair_overlap[k] = 0.0
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    nx = dx / dist
    ny = dy / dist
    nz = dz / dist
    arm = ri - 0.5 * delta
    cx = sphere_pos[i, 0] - arm * nx
    cy = sphere_pos[i, 1] - arm * ny
    cz = sphere_pos[i, 2] - arm * nz
    # levers from each body's centre of mass to the contact point
    aix = cx - body_pos[bi, 0]
    aiy = cy - body_pos[bi, 1]
    aiz = cz - body_pos[bi, 2]
    ajx = cx - body_pos[bj, 0]
    ajy = cy - body_pos[bj, 1]
    ajz = cz - body_pos[bj, 2]
    if period > 0.0:
        ajz -= shift  # from the image of j's body
    wix = body_angvel[bi, 0]
    wiy = body_angvel[bi, 1]
    wiz = body_angvel[bi, 2]
    wjx = body_angvel[bj, 0]
    wjy = body_angvel[bj, 1]
    wjz = body_angvel[bj, 2]
    vx = (body_vel[bi, 0] + wiy * aiz - wiz * aiy) - (body_vel[bj, 0] + wjy * ajz - wjz * ajy)
    vy = (body_vel[bi, 1] + wiz * aix - wix * aiz) - (body_vel[bj, 1] + wjz * ajx - wjx * ajz)
    vz = (body_vel[bi, 2] + wix * aiy - wiy * aix) - (body_vel[bj, 2] + wjx * ajy - wjy * ajx)
    mi = body_material[bi]
    mj = body_material[bj]
    r_eff = pair_const[k, 0]
    m_eff = pair_const[k, 1]
    fx, fy, fz, sx, sy, sz, fn, fn_el, sliding = hertz_mindlin(
        delta, nx, ny, nz, vx, vy, vz, pair_hist[k, 0], pair_hist[k, 1], pair_hist[k, 2],
        dt, e_eff[mi, mj], g_eff[mi, mj], r_eff, m_eff, beta[mi, mj], mu_s[mi, mj],
        clip_attractive, limit_mode)
    pair_hist[k, 0] = sx
    pair_hist[k, 1] = sy
    pair_hist[k, 2] = sz
    tix, tiy, tiz, tjx, tjy, tjz = _rolling_torques(
        rolling_model, mu_r[mi, mj], fn, fn_el, nx, ny, nz, wix, wiy, wiz, wjx, wjy, wjz,
        aix * aix + aiy * aiy + aiz * aiz, ajx * ajx + ajy * ajy + ajz * ajz, r_eff, r_eff)
    pair_overlap[k] = delta
    # force on j is -F
    return (True, fx, fy, fz,
            aiy * fz - aiz * fy + tix, aiz * fx - aix * fz + tiy, aix * fy - aiy * fx + tiz,
            -(ajy * fz - ajz * fy) + tjx, -(ajz * fx - ajx * fz) + tjy, -(ajx * fy - ajy * fx) + tjz,
            delta * pair_const[k, 2], -(vx * nx + vy * ny + vz * nz))


@jit(**PARALLEL_JIT)
def _forces(dt, kick_h, gx, gy, gz, period, bodies, spheres, pair_list, owners, walls, tables,
            clip_attractive, limit_mode, rolling_model, sums, move_dt, z0, lim):
    """Steps 1-2 of the module docstring over the array groups of `dem_core.kernel_args`
    (`sums` receives each body's force, torque, contacts, overlap, approach); with
    ``kick_h > 0`` and ``move_dt > 0`` each body then also starts the next step in the same
    loop (`rigid_body._move_body`: kick by kick_h, drift by move_dt, its spheres placed and
    wrapped into the period about z0), and the call returns how many spheres lie farther than
    sqrt(lim) from ``spheres.ref_pos`` (> 0: rebuild); else 0."""
    body_pos, body_vel, body_angvel, body_quat = bodies.pos, bodies.vel, bodies.angvel, bodies.quat
    body_mass, body_inertia, body_material, body_first = bodies.mass, bodies.inertia, bodies.material, bodies.first
    sphere_body, sphere_local, sphere_pos = spheres.body, spheres.local, spheres.pos
    sphere_radius, ref_pos = spheres.radius, spheres.ref_pos
    pairs, pair_hist, pair_overlap, pair_const = pair_list.pairs, pair_list.hist, pair_list.overlap, pair_list.const
    own_bodies, own_first, cross, cross_first = owners.bodies, owners.first, owners.cross, owners.cross_first
    cross_body_first, cross_body, cross_out = owners.cross_body_first, owners.cross_body, owners.cross_out
    wall_kind, wall_point, wall_normal, wall_radius = walls.kind, walls.point, walls.normal, walls.radius
    wall_velocity, wall_omega, wall_origin = walls.velocity, walls.omega, walls.origin
    wall_material, wall_hist, wall_near = walls.material, walls.hist, walls.near
    rolling_relative = walls.rolling_relative
    e_eff, g_eff, beta, mu_s, mu_r = tables.e_eff, tables.g_eff, tables.beta, tables.mu_s, tables.mu_r
    body_force, body_torque, body_contacts = sums.force, sums.torque, sums.contacts
    body_overlap, body_approach = sums.overlap, sums.approach
    far = 0
    nw = wall_kind.shape[0]
    # ---- 1a. crossing pairs (sphere j in a later owner's body): computed first, results kept
    # (none on one thread: no parallel region then)
    if cross.shape[0] > 0:
        for c in prange(cross.shape[0]):
            touch, fx, fy, fz, tix, tiy, tiz, tjx, tjy, tjz, rel, vn = _pair_contact(
                cross[c], dt, period, body_pos, body_vel, body_angvel, body_mass, body_material,
                sphere_body, sphere_pos, sphere_radius, pairs, pair_hist, pair_overlap, pair_const,
                e_eff, g_eff, beta, mu_s, mu_r, clip_attractive, limit_mode, rolling_model)
            if touch:   # else pair_overlap says so, and the row is not read
                cross_out[c, 0] = fx
                cross_out[c, 1] = fy
                cross_out[c, 2] = fz
                cross_out[c, 3] = rel
                cross_out[c, 4] = tix
                cross_out[c, 5] = tiy
                cross_out[c, 6] = tiz
                cross_out[c, 7] = vn
                cross_out[c, 8] = tjx
                cross_out[c, 9] = tjy
                cross_out[c, 10] = tjz
    # ---- 1b. each owner sums its bodies, every body in increasing pair order: first its
    # crossing pairs on the j side (all earlier than the owner's own pairs), then the owner's
    # run of pairs (a pair's two bodies are then both its own, or it is crossing and only its i
    # side is added here). One owner: the plain loop over all pairs, in order
    for t in prange(own_bodies.shape[0] - 1):
        for b in range(own_bodies[t], own_bodies[t + 1]):
            fbx = 0.0
            fby = 0.0
            fbz = 0.0
            tbx = 0.0
            tby = 0.0
            tbz = 0.0
            touching = 0
            deepest = 0.0
            fastest = body_approach[b]
            for e in range(cross_body_first[b], cross_body_first[b + 1]):
                c = cross_body[e]
                if pair_overlap[cross[c]] <= 0.0:
                    continue
                touching += 1
                deepest = max(deepest, cross_out[c, 3])
                fastest = max(fastest, cross_out[c, 7])
                fbx -= cross_out[c, 0]
                fby -= cross_out[c, 1]
                fbz -= cross_out[c, 2]
                tbx += cross_out[c, 8]
                tby += cross_out[c, 9]
                tbz += cross_out[c, 10]
            body_force[b, 0] = fbx
            body_force[b, 1] = fby
            body_force[b, 2] = fbz
            body_torque[b, 0] = tbx
            body_torque[b, 1] = tby
            body_torque[b, 2] = tbz
            body_contacts[b] = touching
            body_overlap[b] = deepest
            body_approach[b] = fastest
        last = own_bodies[t + 1]
        c = cross_first[t]
        for k in range(own_first[t], own_first[t + 1]):
            bi = sphere_body[pairs[k, 0]]
            bj = sphere_body[pairs[k, 1]]
            if bj >= last:   # crossing: computed in 1a, body j sums its side
                if pair_overlap[k] > 0.0:
                    body_force[bi, 0] += cross_out[c, 0]
                    body_force[bi, 1] += cross_out[c, 1]
                    body_force[bi, 2] += cross_out[c, 2]
                    body_torque[bi, 0] += cross_out[c, 4]
                    body_torque[bi, 1] += cross_out[c, 5]
                    body_torque[bi, 2] += cross_out[c, 6]
                    body_contacts[bi] += 1
                    body_overlap[bi] = max(body_overlap[bi], cross_out[c, 3])
                    body_approach[bi] = max(body_approach[bi], cross_out[c, 7])
                c += 1
                continue
            touch, fx, fy, fz, tix, tiy, tiz, tjx, tjy, tjz, rel, vn = _pair_contact(
                k, dt, period, body_pos, body_vel, body_angvel, body_mass, body_material,
                sphere_body, sphere_pos, sphere_radius, pairs, pair_hist, pair_overlap, pair_const,
                e_eff, g_eff, beta, mu_s, mu_r, clip_attractive, limit_mode, rolling_model)
            if not touch:
                continue
            body_force[bi, 0] += fx
            body_force[bi, 1] += fy
            body_force[bi, 2] += fz
            body_torque[bi, 0] += tix
            body_torque[bi, 1] += tiy
            body_torque[bi, 2] += tiz
            body_force[bj, 0] -= fx
            body_force[bj, 1] -= fy
            body_force[bj, 2] -= fz
            body_torque[bj, 0] += tjx
            body_torque[bj, 1] += tjy
            body_torque[bj, 2] += tjz
            body_contacts[bi] += 1
            body_contacts[bj] += 1
            body_overlap[bi] = max(body_overlap[bi], rel)
            body_overlap[bj] = max(body_overlap[bj], rel)
            body_approach[bi] = max(body_approach[bi], vn)
            body_approach[bj] = max(body_approach[bj], vn)
        # ---- 2. the owner's bodies, all their pairs summed: walls, gravity, kicks and move (no
        # other owner reads these bodies now: their crossing pairs were computed in 1a)
        for b in range(own_bodies[t], own_bodies[t + 1]):
            fbx = body_force[b, 0]
            fby = body_force[b, 1]
            fbz = body_force[b, 2]
            tbx = body_torque[b, 0]
            tby = body_torque[b, 1]
            tbz = body_torque[b, 2]
            touching = body_contacts[b]
            deepest = body_overlap[b]
            mb = body_mass[b]
            matb = body_material[b]
            wbx = body_angvel[b, 0]
            wby = body_angvel[b, 1]
            wbz = body_angvel[b, 2]
            for s in range(body_first[b], body_first[b + 1]):
                r = sphere_radius[s]
                for w in range(nw):
                    if not wall_near[s, w]:   # off the wall list: not touching, history already 0
                        continue
                    delta, nx, ny, nz, cx, cy, cz, uwx, uwy, uwz = _wall_contact(
                        wall_kind[w], wall_point[w, 0], wall_point[w, 1], wall_point[w, 2],
                        wall_normal[w, 0], wall_normal[w, 1], wall_normal[w, 2], wall_radius[w],
                        wall_velocity[w, 0], wall_velocity[w, 1], wall_velocity[w, 2],
                        wall_omega[w, 0], wall_omega[w, 1], wall_omega[w, 2],
                        wall_origin[w, 0], wall_origin[w, 1], wall_origin[w, 2],
                        sphere_pos[s, 0], sphere_pos[s, 1], sphere_pos[s, 2], r)
                    if delta <= 0.0:
                        wall_hist[s, w, 0] = 0.0
                        wall_hist[s, w, 1] = 0.0
                        wall_hist[s, w, 2] = 0.0
                        continue
                    touching += 1
                    deepest = max(deepest, delta / r)
                    ax = cx - body_pos[b, 0]
                    ay = cy - body_pos[b, 1]
                    az = cz - body_pos[b, 2]
                    vx = body_vel[b, 0] + wby * az - wbz * ay - uwx
                    vy = body_vel[b, 1] + wbz * ax - wbx * az - uwy
                    vz = body_vel[b, 2] + wbx * ay - wby * ax - uwz
                    body_approach[b] = max(body_approach[b], -(vx * nx + vy * ny + vz * nz))
                    mw = wall_material[w]
                    fx, fy, fz, sx, sy, sz, fn, fn_el, sliding = hertz_mindlin(
                        delta, nx, ny, nz, vx, vy, vz,
                        wall_hist[s, w, 0], wall_hist[s, w, 1], wall_hist[s, w, 2],
                        dt, e_eff[matb, mw], g_eff[matb, mw], r, mb, beta[matb, mw],
                        mu_s[matb, mw], clip_attractive, limit_mode)
                    wall_hist[s, w, 0] = sx
                    wall_hist[s, w, 1] = sy
                    wall_hist[s, w, 2] = sz
                    lever2 = ax * ax + ay * ay + az * az
                    # the wall is side j with zero angular velocity: EDEM and LIGGGHTS use the
                    # particle's own angular velocity against a wall ("own"); "relative" takes
                    # it relative to the wall's rotation; CDT lever r - delta/2
                    if rolling_relative != 0.0:
                        rwx = wbx - wall_omega[w, 0]
                        rwy = wby - wall_omega[w, 1]
                        rwz = wbz - wall_omega[w, 2]
                    else:
                        rwx = wbx
                        rwy = wby
                        rwz = wbz
                    tix, tiy, tiz, tjx, tjy, tjz = _rolling_torques(
                        rolling_model, mu_r[matb, mw], fn, fn_el, nx, ny, nz, rwx, rwy, rwz,
                        0.0, 0.0, 0.0, lever2, lever2, r, r - 0.5 * delta)
                    fbx += fx
                    fby += fy
                    fbz += fz
                    tbx += ay * fz - az * fy + tix
                    tby += az * fx - ax * fz + tiy
                    tbz += ax * fy - ay * fx + tiz
            body_force[b, 0] = fbx + mb * gx
            body_force[b, 1] = fby + mb * gy
            body_force[b, 2] = fbz + mb * gz
            body_torque[b, 0] = tbx
            body_torque[b, 1] = tby
            body_torque[b, 2] = tbz
            body_contacts[b] = touching
            body_overlap[b] = deepest
            if kick_h > 0.0:  # the step's second kick, in the same loop (one parallel region less)
                _kick_body(b, kick_h, body_vel, body_angvel, body_quat, body_mass, body_inertia,
                           body_force, body_torque)
                if move_dt > 0.0:  # and the next step's first kick and drift (one region less again)
                    far += _move_body(b, kick_h, move_dt, period, z0, lim, body_pos, body_vel,
                                      body_quat, body_angvel, body_mass, body_inertia, body_force,
                                      body_torque, body_first, sphere_local, sphere_pos, ref_pos)
    return far


def compute_forces(state, pairs, pair_history, walls, wall_history, interactions, dt: float,
                   gravity=(0.0, 0.0, -9.81), clip_attractive: bool = False,
                   limit_mode: int = LIMIT_COULOMB_CAPPED, rolling_model: int = 0, pair_index=None,
                   period: float = 0.0, wall_rolling: str = "own"):
    """Force and torque on every body for the current positions and velocities (one step).

    Args:
        state: `dem_core.state.State` (sphere_pos must be current).
        pairs (m,2) int32: sorted sphere pairs of the neighbour list.
        pair_history (m,3): tangential displacement per pair [m], updated in place.
        walls: `dem_core.walls.WallArrays` (may hold zero walls).
        wall_history (ns,nw,3): tangential displacement per sphere-wall contact [m], in place.
        interactions: an object with (nmat,nmat) arrays ``E_eff`` [Pa], ``G_eff`` [Pa],
            ``beta`` [-], ``static_friction`` [-], ``rolling_friction`` [-]
            (`dem_core.materials`).
        dt: time step [s] (for the tangential spring increment).
        gravity: acceleration [m/s^2].
        pair_index: a `dem_core.neighbours.PairOwners` for these pairs (built here for the
            current Numba thread count when None).
        period: axial period along z [m] (0: not periodic): each pair is taken between sphere
            i and the nearest image of sphere j (`dem_core.neighbours`).
        wall_rolling: rolling friction at a wall acts on the body's ``own`` angular velocity
            (EDEM, LIGGGHTS) or on it ``relative`` to the wall's (`WALL_ROLLING`).

    Returns (force (nb,3) [N], torque (nb,3) [N m], contacts (nb,) int32, pair overlap (m,) [m],
    0 for a pair not touching).
    """
    nb, ns = state.n_bodies, state.n_spheres
    pairs = np.ascontiguousarray(pairs, dtype=np.int32)
    if pair_history.shape != (pairs.shape[0], 3) or pair_history.dtype != np.float64 \
            or not pair_history.flags.c_contiguous:
        raise InputError(f"pair_history: expected a C-contiguous float64 array of shape ({pairs.shape[0]}, 3)")
    if wall_history.shape != (ns, walls.n, 3) or not wall_history.flags.c_contiguous:
        raise InputError(f"wall_history: expected shape ({ns}, {walls.n}, 3)")
    if not (np.isfinite(dt) and dt > 0):
        raise InputError(f"dt: must be > 0 [s], got {dt!r}")
    period = neighbours.check_period(period, state, 0.0)
    if pairs.size and (pairs.min() < 0 or pairs.max() >= ns):
        raise InputError("pairs: sphere index out of range")
    if pair_index is None:
        pair_index = neighbours.pair_owners(pairs, state.sphere_body, nb, numba.get_num_threads())
    nmat = interactions.E_eff.shape[0]
    used = np.concatenate([state.body_material, walls.material])
    if used.size and used.max() >= nmat:
        raise InputError(f"material id {int(used.max())} has no interaction parameters (only {nmat} materials)")
    force = np.zeros((nb, 3))
    torque = np.zeros((nb, 3))
    contacts = np.zeros(nb, dtype=np.int32)
    overlap = np.zeros(nb)
    pair_overlap = np.zeros(pairs.shape[0])
    pair_const = pair_constants(pairs, state.sphere_body, state.sphere_radius, state.body_mass)
    cross_out = np.zeros((pair_index.cross.shape[0], CROSS_COLUMNS))
    g = np.asarray(gravity, dtype=float)
    _forces(float(dt), 0.0, g[0], g[1], g[2], neighbours.kernel_period(period),
            body_arrays(state), sphere_arrays(state, state.sphere_pos),
            PairList(pairs=pairs, hist=pair_history, overlap=pair_overlap, const=pair_const),
            owner_arrays(pair_index, cross_out),
            wall_state(walls, wall_history, np.ones((ns, walls.n), dtype=np.bool_), wall_rolling),
            tables_of(interactions),
            bool(clip_attractive), int(limit_mode), int(rolling_model),
            BodySums(force=force, torque=torque, contacts=contacts, overlap=overlap, approach=np.zeros(nb)),
            0.0, 0.0, 0.0)
    return force, torque, contacts, pair_overlap


# ---- the array groups of `dem_core.kernel_args`, each array named where it is put in
def body_arrays(state) -> Bodies:
    return Bodies(pos=state.body_pos, vel=state.body_vel, angvel=state.body_angvel, quat=state.body_quat,
                  mass=state.body_mass, inertia=state.body_inertia, material=state.body_material,
                  first=state.body_first)


def sphere_arrays(state, ref_pos) -> Spheres:
    return Spheres(body=state.sphere_body, local=state.sphere_local, pos=state.sphere_pos,
                   radius=state.sphere_radius, ref_pos=ref_pos)


def owner_arrays(pair_index, cross_out) -> Owners:
    return Owners(bodies=pair_index.bodies, first=pair_index.first, cross=pair_index.cross,
                  cross_first=pair_index.cross_first, cross_body_first=pair_index.cross_body_first,
                  cross_body=pair_index.cross_body, cross_out=cross_out)


def wall_state(walls, history, near, wall_rolling="own") -> WallState:
    if wall_rolling not in WALL_ROLLING:
        raise InputError(f"wall_rolling: {wall_rolling!r} is not one of {', '.join(WALL_ROLLING)}")
    return WallState(kind=walls.kind, point=walls.point, normal=walls.normal, radius=walls.radius,
                     velocity=walls.velocity, omega=walls.omega, origin=walls.origin, material=walls.material,
                     hist=history, near=near, rolling_relative=WALL_ROLLING[wall_rolling])


def tables_of(interactions) -> Tables:
    return Tables(e_eff=interactions.E_eff, g_eff=interactions.G_eff, beta=interactions.beta,
                  mu_s=interactions.static_friction, mu_r=interactions.rolling_friction)
