"""The force kernel's and the fused step's array arguments, in named groups.

`dem_core.forces._forces` and `dem_core.step._advance` read and write some fifty arrays. Passed
one by one, two swapped arrays of the same shape, say (nb,3) velocities and angular velocities,
would compile and run. Grouped in these named tuples (Numba types each as a tuple of its
arrays, so a field costs nothing to read inside a kernel), each array is given by its name where
the group is made, and the kernels take the groups. Layouts and units: ARCHITECTURE.md,
"Array layouts".

- `Bodies`: per body (nb): centre of mass, velocity, angular velocity (world frame),
  orientation quaternion (w,x,y,z), mass, principal moments, material id, and ``first`` (nb+1,),
  the CSR offsets of its spheres.
- `Spheres`: per sphere (ns): owning body, position in the body frame (``local``) and in the
  world, radius, and ``ref_pos``, the positions at the last neighbour-list build (skin check).
- `PairList`: the neighbour list's sorted (i, j) pairs (m,2), their tangential history (m,3),
  overlap (m,) and step-invariant constants (`dem_core.forces.pair_constants`).
- `Owners`: the threads' split of the pair stage (`dem_core.neighbours.PairOwners.arrays`) and
  the crossing pairs' buffer ``cross_out``.
- `WallState`: per wall (nw): kind, point, normal, radius, velocity, angular velocity, origin,
  material id; per sphere and wall: the tangential history (ns,nw,3) and the wall list
  ``near`` (ns,nw); and ``rolling_relative`` (a float, 0.0 or 1.0): whether rolling friction
  at a wall acts on the body's angular velocity relative to the wall's (1.0) or on its own.
- `Tables`: per material pair (nmat,nmat): effective Young's and shear moduli, the damping
  coefficient beta, static and rolling friction.
- `BodySums`: what a force call gives each body: force, torque, touching contacts, deepest
  relative overlap, fastest normal approach speed.
"""
from __future__ import annotations

from collections import namedtuple

__all__ = ["Bodies", "Spheres", "PairList", "Owners", "WallState", "Tables", "BodySums"]

Bodies = namedtuple("Bodies", ["pos", "vel", "angvel", "quat", "mass", "inertia", "material", "first"])
Spheres = namedtuple("Spheres", ["body", "local", "pos", "radius", "ref_pos"])
PairList = namedtuple("PairList", ["pairs", "hist", "overlap", "const"])
Owners = namedtuple("Owners", ["bodies", "first", "cross", "cross_first", "cross_body_first", "cross_body",
                               "cross_out"])
WallState = namedtuple("WallState", ["kind", "point", "normal", "radius", "velocity", "omega", "origin",
                                       "material", "hist", "near", "rolling_relative"])
Tables = namedtuple("Tables", ["e_eff", "g_eff", "beta", "mu_s", "mu_r"])
BodySums = namedtuple("BodySums", ["force", "torque", "contacts", "overlap", "approach"])
