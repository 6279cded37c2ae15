"""Rolling-friction torques as scalar Numba kernels: EDEM standard (default), EDEM RVD, LIGGGHTS CDT.

All three are "directional constant torque" models (Ai et al. 2011, Powder Technol. 206:269,
type A): a torque of fixed magnitude, proportional to a normal force, opposing a rotation
direction. Conventions as in `hertz_mindlin` (n from j to i, SI units); angular velocities are
in the WORLD frame [rad/s]; each function returns a torque [N m] as a tuple of 3 floats; a
rotation that is exactly zero gives zero torque (no division by zero).

EDEM standard (the default; the study used EDEM): Altair EDEM help, "Standard Rolling
Friction Model" (help.altair.com/edem/topics/creator_tree_physics/
the_standard_rolling_friction_model_r.htm): tau_i = -mu_r F_n R_i w_i/|w_i| "with mu_r the
coefficient of rolling friction, R_i the distance of the contact point from the center of
mass, and w_i the unit angular velocity vector of the object". Per body: the torque on i uses
i's own angular velocity and lever, the torque on j (computed by a second call) j's own; the
two are not equal and opposite, and a wall gets none (EDEM excludes it from geometry torque by
default). The full w_i is used, spin about the normal included. For a 20 mm seed the lever is
the distance from the seed's centre of mass to the contact point (up to ~10 mm), not the
contacting sphere's radius. Use |F_n| of the normal force including damping (`fn` of
`hertz_mindlin`), as EDEM's F_n.

EDEM RVD: Altair EDEM help, "RVD Rolling Friction Model" (the_rvd_rolling_friction_model_r.htm):
tau_i = -mu_r F_n R* w_rel, tau_j = tau_i (same sign: the page's MathType has a minus only in
the first equation), w_rel = n_ij x v_t/|v_t| with v_t = 1/2 (w_i + w_j) x r_ij for particle
pairs and v_t = R_i w_i x n_ij against geometry. Since n_ij x (a x n_ij) is the part of a
normal to n_ij, w_rel is the unit vector of the tangential part of (w_i + w_j) (of w_i against
a wall: pass w_j = 0). As documented it resists the rotational part of the sliding velocity at
the contact (w_i + w_j), not the relative rolling (w_i - w_j); we implement what the page says
and flag the reading here.

LIGGGHTS CDT: `rolling_friction cdt` (LIGGGHTS-PUBLIC 3.8 rolling_model_cdt.h, the code, which
the Debian package runs; Aspherix doc gran_rolling_friction_cdt): with w_r = w_i - w_j (w_i
against a wall: the wall's rotation is not subtracted), tau_i = -mu_r (k_n delta_n) R
(w_r - (w_r . n) n) / |w_r|: the torque along the unit vector of the FULL w_r, with its
normal (torsion) part removed afterwards, so its magnitude is mu_r k_n delta_n R |w_r,t|/|w_r|
and a contact whose relative rotation has a spin part resists rolling less (pure spin: no
torque). k_n delta_n is the ELASTIC normal force, the lever R* for particle pairs and
r_i - delta_n/2 against a wall; tau_j = -tau_i. (Up to this version seedcal divided by |w_r,t|
instead, a torque of the full mu_r k_n delta_n R whatever the spin: found by rereading the
source against the drum benchmark's sphere offset.)

Known property of every constant-torque model (EDEM's included): near w = 0 the torque flips
sign every step, so a body at rest jitters with |dw| ~ tau dt / I instead of staying still.
"""
from __future__ import annotations

import math

from numba import jit

from dem_core.config import JIT

__all__ = ["edem_standard_torque", "edem_rvd_torque", "cdt_torque",
           "ROLLING_EDEM_STANDARD", "ROLLING_EDEM_RVD", "ROLLING_CDT", "ROLLING_MODELS"]

ROLLING_EDEM_STANDARD = 0
ROLLING_EDEM_RVD = 1
ROLLING_CDT = 2
ROLLING_MODELS = {"edem_standard": ROLLING_EDEM_STANDARD, "edem_rvd": ROLLING_EDEM_RVD,
                  "cdt": ROLLING_CDT}


@jit(inline="always", **JIT)
def edem_standard_torque(mu_r, fn_abs, lever, wx, wy, wz):
    """EDEM standard: torque on ONE body, -mu_r |F_n| R_i w/|w|.

    mu_r [-]; fn_abs [N] normal force magnitude; lever [m] distance from the body's centre of
    mass to the contact point; (wx, wy, wz) [rad/s] the body's own angular velocity.
    Returns (tx, ty, tz) [N m].
    """
    w = math.sqrt(wx * wx + wy * wy + wz * wz)
    if w == 0.0:
        return 0.0, 0.0, 0.0
    c = -mu_r * fn_abs * lever / w
    return c * wx, c * wy, c * wz


@jit(inline="always", **JIT)
def edem_rvd_torque(mu_r, fn_abs, r_eff, nx, ny, nz, wix, wiy, wiz, wjx, wjy, wjz):
    """EDEM RVD: torque on i (and, the same vector, on j) [N m].

    mu_r [-]; fn_abs [N]; r_eff [m] R*; (nx, ny, nz) unit normal; w_i, w_j [rad/s] world
    angular velocities (w_j = 0 against a wall). Direction: tangential part of w_i + w_j.
    """
    sx = wix + wjx
    sy = wiy + wjy
    sz = wiz + wjz
    sn = sx * nx + sy * ny + sz * nz
    tx = sx - sn * nx
    ty = sy - sn * ny
    tz = sz - sn * nz
    t = math.sqrt(tx * tx + ty * ty + tz * tz)
    if t == 0.0:
        return 0.0, 0.0, 0.0
    c = -mu_r * fn_abs * r_eff / t
    return c * tx, c * ty, c * tz


@jit(inline="always", **JIT)
def cdt_torque(mu_r, fn_elastic, lever, nx, ny, nz, wrx, wry, wrz):
    """LIGGGHTS CDT: torque on i [N m] (on j it is the negative).

    mu_r [-]; fn_elastic [N] elastic normal force k_n delta_n (`fn_elastic` of
    `hertz_mindlin`); lever [m] R* (pairs) or r_i - delta_n/2 (walls); (nx, ny, nz) unit
    normal; (wrx, wry, wrz) [rad/s] w_i - w_j (w_i against a wall). The torque lies along
    w_r/|w_r|, and its part along n is then removed (as LIGGGHTS does, in that order).
    """
    w = math.sqrt(wrx * wrx + wry * wry + wrz * wrz)
    if w == 0.0:
        return 0.0, 0.0, 0.0
    c = mu_r * fn_elastic * lever / w
    tx = c * wrx
    ty = c * wry
    tz = c * wrz
    tn = tx * nx + ty * ny + tz * nz
    return -(tx - tn * nx), -(ty - tn * ny), -(tz - tn * nz)
