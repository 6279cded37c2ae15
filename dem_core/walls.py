"""Analytic walls: planes, discs (end caps) and the inner surface of a cylinder, moving or rotating.

Layout (struct of arrays, float64 C-contiguous, int32 for indices; dem_core conventions):

- ``wall_kind (nw,) int32``: `PLANE`, `CYLINDER` (inner surface; the spheres are inside) or
  `DISC` (a plane bounded by a circle, e.g. a drum's end cap; its rim is a contact edge).
- ``wall_point (nw,3)`` [m]: a point of the plane / a point on the cylinder's axis / the disc's
  centre.
- ``wall_normal (nw,3)`` [-]: unit normal of a plane or disc, pointing into the domain (the side
  the spheres are on) / unit axis of a cylinder.
- ``wall_radius (nw,)`` [m]: 0 for a plane / cylinder radius / disc radius.
- ``wall_velocity (nw,3)`` [m/s]: translation velocity.
- ``wall_omega (nw,3)`` [rad/s]: angular velocity about an axis through ``wall_origin (nw,3)``
  [m]. A drum wall spinning about its own axis keeps its geometry; a tilting plate does not
  (`advance_walls` moves the geometry).
- ``wall_material (nw,) int32``: index into the material tables of `dem_core.materials`.

Contact geometry (`wall_contact`), in the pair-kernel convention with the wall as body j: the
unit normal n points from the wall to the sphere, the overlap delta > 0 when touching, the
contact point is the middle of the overlap, ``c = x - (r - delta/2) n`` (the same point a
sphere-sphere pair uses), and the wall's velocity is evaluated at that point,
``v_w(c) = v + omega x (c - origin)``. A plane is one-sided: a sphere whose centre is more than
one radius behind it is not in contact (it has tunnelled; the engine's blow-up check reports it).

Wall-contact tangential history is kept dense, ``(ns, nw, 3)``: it is the sorted (sphere, wall)
key list of the shared conventions with every key present, so it never needs merging at a
neighbour-list rebuild and each sphere owns its rows (race-free under prange). With the few walls
of a drum or a lab test (nw <= 4) this costs 3 nw doubles per sphere.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np

from dem_core.config import JIT, MIN_NORMAL_LENGTH
from seedcal.errors import InputError

__all__ = ["PLANE", "CYLINDER", "DISC", "Wall", "WallArrays", "plane", "disc", "cylinder",
           "wall_arrays", "contact", "near_walls", "keeps_geometry", "invariant_along", "advance_walls"]

PLANE = 0
CYLINDER = 1
DISC = 2
_KIND_NAMES = {PLANE: "plane", CYLINDER: "cylinder", DISC: "disc"}

# relative margins of `_wall_contact`'s early rejections: a sphere is rejected only when it is
# clearly out of contact, so every sphere the exact test would touch still reaches it
_REJECT_BELOW = 1.0 - 1e-9
_REJECT_ABOVE = 1.0 + 1e-9


@dataclass(frozen=True)
class Wall:
    """One analytic wall (see the module docstring for the geometry of each kind).

    Attributes:
        kind (int): `PLANE`, `CYLINDER` or `DISC`.
        point (tuple): plane point / axis point / disc centre [m].
        normal (tuple): unit normal into the domain (plane, disc) or unit axis (cylinder) [-].
        radius (float): cylinder or disc radius [m]; 0 for a plane.
        material (str): material name (``"304"``, ``"Q235"``, ``"ABS"``, ``"PMMA"``, ...).
        velocity (tuple): translation velocity [m/s].
        omega (tuple): angular velocity [rad/s] about an axis through `origin`.
        origin (tuple): centre of rotation [m].
    """

    kind: int
    point: tuple
    normal: tuple
    radius: float
    material: str
    velocity: tuple = (0.0, 0.0, 0.0)
    omega: tuple = (0.0, 0.0, 0.0)
    origin: tuple = (0.0, 0.0, 0.0)

    def __post_init__(self):
        if self.kind not in _KIND_NAMES:
            raise InputError(f"wall kind: {self.kind!r} is not one of {sorted(_KIND_NAMES)}")
        for name in ("point", "normal", "velocity", "omega", "origin"):
            v = np.asarray(getattr(self, name), dtype=float)
            if v.shape != (3,) or not np.all(np.isfinite(v)):
                raise InputError(f"wall {name}: expected 3 finite numbers, got {getattr(self, name)!r}")
            object.__setattr__(self, name, tuple(float(c) for c in v))
        length = float(np.linalg.norm(self.normal))
        if length < 1e-12:
            raise InputError("wall normal: must not be the zero vector")
        object.__setattr__(self, "normal", tuple(c / length for c in self.normal))
        if not np.isfinite(self.radius) or self.radius < 0:
            raise InputError(f"wall radius: {self.radius!r} must be finite and >= 0 [m]")
        if self.kind != PLANE and self.radius <= 0:
            raise InputError(f"wall radius: a {_KIND_NAMES[self.kind]} needs radius > 0 [m], got {self.radius!r}")
        if not isinstance(self.material, str) or not self.material:
            raise InputError(f"wall material: expected a material name, got {self.material!r}")

    @property
    def kind_name(self) -> str:
        return _KIND_NAMES[self.kind]

    def to_dict(self) -> dict:
        return {"kind": self.kind_name, "point": list(self.point), "normal": list(self.normal),
                "radius": self.radius, "material": self.material, "velocity": list(self.velocity),
                "omega": list(self.omega), "origin": list(self.origin)}


def plane(point, normal, material: str, velocity=(0.0, 0.0, 0.0), omega=(0.0, 0.0, 0.0),
          origin=None) -> Wall:
    """An infinite one-sided plane through `point` [m] with unit `normal` into the domain."""
    return Wall(PLANE, tuple(point), tuple(normal), 0.0, material, tuple(velocity), tuple(omega),
                tuple(point if origin is None else origin))


def disc(centre, normal, radius: float, material: str, velocity=(0.0, 0.0, 0.0),
         omega=(0.0, 0.0, 0.0), origin=None) -> Wall:
    """A flat disc of `radius` [m] (an end cap) centred at `centre` [m], `normal` into the domain."""
    return Wall(DISC, tuple(centre), tuple(normal), float(radius), material, tuple(velocity),
                tuple(omega), tuple(centre if origin is None else origin))


def cylinder(point, axis, radius: float, material: str, omega_about_axis: float = 0.0) -> Wall:
    """The inner surface of an infinite cylinder of `radius` [m] about `axis` through `point` [m].

    `omega_about_axis` [rad/s] spins it about its own axis (right-handed about `axis`).
    """
    a = np.asarray(axis, dtype=float)
    n = np.linalg.norm(a)
    if n < 1e-12:
        raise InputError("cylinder axis: must not be the zero vector")
    return Wall(CYLINDER, tuple(point), tuple(a / n), float(radius), material, (0.0, 0.0, 0.0),
                tuple(float(omega_about_axis) * a / n), tuple(point))


@dataclass(frozen=True)
class WallArrays:
    """The kernel-side arrays of a set of walls (see the module docstring)."""

    kind: np.ndarray
    point: np.ndarray
    normal: np.ndarray
    radius: np.ndarray
    velocity: np.ndarray
    omega: np.ndarray
    origin: np.ndarray
    material: np.ndarray
    names: tuple = field(default=())

    @property
    def n(self) -> int:
        return int(self.kind.shape[0])


def wall_arrays(walls, material_index) -> WallArrays:
    """Pack `walls` into arrays; `material_index` maps a material name to its int id.

    `material_index` is a dict (or a callable name -> id); an unknown name raises `InputError`.
    """
    walls = list(walls)
    nw = len(walls)
    kind = np.zeros(nw, dtype=np.int32)
    mat = np.zeros(nw, dtype=np.int32)
    arrs = {k: np.zeros((nw, 3)) for k in ("point", "normal", "velocity", "omega", "origin")}
    radius = np.zeros(nw)
    for k, w in enumerate(walls):
        if not isinstance(w, Wall):
            raise InputError(f"walls[{k}]: expected a Wall, got {type(w).__name__}")
        kind[k] = w.kind
        radius[k] = w.radius
        for name in arrs:
            arrs[name][k] = getattr(w, name)
        try:
            mat[k] = material_index(w.material) if callable(material_index) else material_index[w.material]
        except KeyError:
            known = ", ".join(material_index) if isinstance(material_index, dict) else "see dem_core.materials"
            raise InputError(f"wall {k} material: unknown material {w.material!r}; known: {known}") from None
    return WallArrays(kind, np.ascontiguousarray(arrs["point"]), np.ascontiguousarray(arrs["normal"]),
                      radius, np.ascontiguousarray(arrs["velocity"]), np.ascontiguousarray(arrs["omega"]),
                      np.ascontiguousarray(arrs["origin"]), mat, tuple(w.material for w in walls))


@numba.jit(inline="always", **JIT)
def _wall_contact(kind, px, py, pz, nx, ny, nz, radius, vx, vy, vz, ox, oy, oz, gx, gy, gz,
                  x, y, z, r):
    """Contact of a sphere (centre x,y,z, radius r) with one wall; scalars in, scalars out.

    Returns (delta, n_x, n_y, n_z, c_x, c_y, c_z, w_x, w_y, w_z): overlap [m] (<= 0: no
    contact, the other values are then 0), unit normal from wall to sphere, contact point [m] and
    wall velocity at the contact point [m/s]. (ox,oy,oz) is the wall's angular velocity, (gx,gy,gz)
    its rotation origin. No arrays are allocated (called per sphere-wall contact).
    """
    dx = x - px
    dy = y - py
    dz = z - pz
    d = dx * nx + dy * ny + dz * nz  # signed distance to the plane, or axial coordinate
    delta = 0.0
    ux = 0.0
    uy = 0.0
    uz = 0.0
    if kind == PLANE:
        if d > -r:
            delta = r - d
            ux = nx
            uy = ny
            uz = nz
    elif kind == CYLINDER:
        # radial vector from the axis to the centre; the wall normal points back to the axis
        qx = dx - d * nx
        qy = dy - d * ny
        qz = dz - d * nz
        q2 = qx * qx + qy * qy + qz * qz
        # most spheres are clearly inside (rho < radius - r): no square root, no division for
        # them (the margin dwarfs rounding, so the exact test below decides every sphere near it)
        inner = radius - r
        if inner > 0.0 and q2 < _REJECT_BELOW * inner * inner:
            return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        rho = np.sqrt(q2)
        if rho > MIN_NORMAL_LENGTH:
            delta = r + rho - radius
            ux = -qx / rho
            uy = -qy / rho
            uz = -qz / rho
    else:  # DISC: the face when the centre projects inside the circle, else the rim
        # both need |d| < r (the rim point lies in the disc's plane): a sphere clearly farther
        # from the plane is rejected before the square roots (margin as for the cylinder)
        if abs(d) > _REJECT_ABOVE * r:
            return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        qx = dx - d * nx
        qy = dy - d * ny
        qz = dz - d * nz
        rho = np.sqrt(qx * qx + qy * qy + qz * qz)
        if rho <= radius:
            if d > -r:
                delta = r - d
                ux = nx
                uy = ny
                uz = nz
        else:
            # nearest rim point: centre + radius * (q / rho); the normal is from it to the sphere
            s = radius / rho
            ex = dx - s * qx
            ey = dy - s * qy
            ez = dz - s * qz
            dist = np.sqrt(ex * ex + ey * ey + ez * ez)
            if dist > MIN_NORMAL_LENGTH:
                delta = r - dist
                ux = ex / dist
                uy = ey / dist
                uz = ez / dist
    if not delta > 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    arm = r - 0.5 * delta
    cx = x - arm * ux
    cy = y - arm * uy
    cz = z - arm * uz
    rx = cx - gx
    ry = cy - gy
    rz = cz - gz
    wx = vx + oy * rz - oz * ry
    wy = vy + oz * rx - ox * rz
    wz = vz + ox * ry - oy * rx
    return delta, ux, uy, uz, cx, cy, cz, wx, wy, wz


@numba.jit(**JIT)
def _contact_all(kind, point, normal, radius, velocity, omega, origin, pos, rad, out):
    for i in range(pos.shape[0]):
        for k in range(kind.shape[0]):
            res = _wall_contact(kind[k], point[k, 0], point[k, 1], point[k, 2],
                                normal[k, 0], normal[k, 1], normal[k, 2], radius[k],
                                velocity[k, 0], velocity[k, 1], velocity[k, 2],
                                omega[k, 0], omega[k, 1], omega[k, 2],
                                origin[k, 0], origin[k, 1], origin[k, 2],
                                pos[i, 0], pos[i, 1], pos[i, 2], rad[i])
            for c in range(10):
                out[i, k, c] = res[c]


def contact(walls: WallArrays, sphere_pos, sphere_radius) -> dict:
    """Contact geometry of every sphere against every wall (the kernel, for tests and tools).

    Args:
        walls: packed walls (`wall_arrays`).
        sphere_pos (ns,3): sphere centres [m].
        sphere_radius (ns,): radii [m].

    Returns a dict of arrays: ``overlap (ns,nw)`` [m] (0 where not touching), ``normal``,
    ``point`` [m] and ``wall_velocity`` [m/s], each ``(ns,nw,3)``.
    """
    pos = np.ascontiguousarray(sphere_pos, dtype=np.float64)
    rad = np.ascontiguousarray(sphere_radius, dtype=np.float64)
    if pos.ndim != 2 or pos.shape[1] != 3:
        raise InputError(f"sphere_pos: expected shape (ns, 3), got {pos.shape}")
    if rad.shape != (pos.shape[0],):
        raise InputError(f"sphere_radius: expected shape ({pos.shape[0]},), got {rad.shape}")
    if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(rad))):
        raise InputError("sphere_pos / sphere_radius: contain NaN or infinite values")
    if np.any(rad <= 0):
        raise InputError("sphere_radius: radii must be > 0 [m]")
    out = np.zeros((pos.shape[0], walls.n, 10))
    _contact_all(walls.kind, walls.point, walls.normal, walls.radius, walls.velocity, walls.omega,
                 walls.origin, pos, rad, out)
    return {"overlap": out[:, :, 0].copy(), "normal": out[:, :, 1:4].copy(),
            "point": out[:, :, 4:7].copy(), "wall_velocity": out[:, :, 7:10].copy()}


@numba.jit(**JIT)
def _near_all(kind, point, normal, radius, velocity, omega, origin, pos, rad, reach, out):
    for i in range(pos.shape[0]):
        for k in range(kind.shape[0]):
            out[i, k] = _wall_contact(kind[k], point[k, 0], point[k, 1], point[k, 2],
                                      normal[k, 0], normal[k, 1], normal[k, 2], radius[k],
                                      velocity[k, 0], velocity[k, 1], velocity[k, 2],
                                      omega[k, 0], omega[k, 1], omega[k, 2],
                                      origin[k, 0], origin[k, 1], origin[k, 2],
                                      pos[i, 0], pos[i, 1], pos[i, 2], rad[i] + reach)[0] > 0.0


def near_walls(walls: WallArrays, sphere_pos, sphere_radius, reach: float) -> np.ndarray:
    """Which sphere-wall pairs can touch while no sphere moves farther than `reach` [m] and the
    walls keep their geometry: ``(ns, nw)`` bool, the engine's wall list.

    A pair is listed when the sphere inflated by `reach` touches the wall. Each wall's contact
    test is "the distance from the centre to the wall's point set (plane, disc, cylinder surface;
    signed for a plane's side) is below r", and that distance changes by at most the centre's
    displacement, so every pair that touches after a move of up to `reach` is listed.
    """
    pos = np.ascontiguousarray(sphere_pos, dtype=np.float64)
    rad = np.ascontiguousarray(sphere_radius, dtype=np.float64)
    if pos.ndim != 2 or pos.shape[1] != 3 or rad.shape != (pos.shape[0],):
        raise InputError(f"sphere_pos (ns, 3) and sphere_radius (ns,): got {pos.shape} and {rad.shape}")
    if not (np.isfinite(reach) and reach >= 0):
        raise InputError(f"reach: must be a length >= 0 [m], got {reach!r}")
    out = np.zeros((pos.shape[0], walls.n), dtype=np.bool_)
    _near_all(walls.kind, walls.point, walls.normal, walls.radius, walls.velocity, walls.omega,
              walls.origin, pos, rad, float(reach), out)
    return out


def keeps_geometry(walls: WallArrays, tol: float = 1e-12) -> bool:
    """True when every wall's motion leaves its surface where it is (a drum turning about its
    own axis, end caps spinning about their normal): no translation, and any rotation about the
    wall's own normal or axis, through its axis point or centre for a cylinder or disc (a plane
    may spin about any line along its normal). Then a wall list (`near_walls`) stays valid
    while the walls turn. `tol`: relative tolerance of the parallel tests."""
    for k in range(walls.n):
        if np.any(walls.velocity[k] != 0.0):
            return False
        w = walls.omega[k]
        speed = float(np.linalg.norm(w))
        if speed == 0.0:
            continue
        a = w / speed
        if np.linalg.norm(np.cross(a, walls.normal[k])) > tol:
            return False
        arm = walls.point[k] - walls.origin[k]
        if walls.kind[k] != PLANE and np.linalg.norm(np.cross(a, arm)) > tol * max(1.0, float(np.linalg.norm(arm))):
            return False
    return True


def invariant_along(walls: WallArrays, axis, tol: float = 1e-12) -> bool:
    """True when every wall is unchanged by a shift along the unit `axis`: a plane parallel to it,
    a cylinder about it (a disc never is). A periodic boundary moves a sphere by a whole period
    along its axis without a rebuild, so a wall list needs walls that look the same from there."""
    a = np.asarray(axis, dtype=float)
    for k in range(walls.n):
        n = walls.normal[k]
        if walls.kind[k] == PLANE and abs(float(np.dot(a, n))) <= tol:
            continue
        if walls.kind[k] == CYLINDER and np.linalg.norm(np.cross(a, n)) <= tol:
            continue
        return False
    return True


@numba.jit(**JIT)
def _rotate(vx, vy, vz, ax, ay, az, angle):
    """Rodrigues rotation of vector v about unit axis a by `angle` [rad]."""
    c = np.cos(angle)
    s = np.sin(angle)
    dot = ax * vx + ay * vy + az * vz
    cx = ay * vz - az * vy
    cy = az * vx - ax * vz
    cz = ax * vy - ay * vx
    return (vx * c + cx * s + ax * dot * (1.0 - c),
            vy * c + cy * s + ay * dot * (1.0 - c),
            vz * c + cz * s + az * dot * (1.0 - c))


@numba.jit(**JIT)
def _advance_walls(point, normal, velocity, omega, origin, dt):
    for k in range(point.shape[0]):
        wx = omega[k, 0]
        wy = omega[k, 1]
        wz = omega[k, 2]
        w = np.sqrt(wx * wx + wy * wy + wz * wz)
        if w > 0.0:
            ax = wx / w
            ay = wy / w
            az = wz / w
            ang = w * dt
            rx, ry, rz = _rotate(point[k, 0] - origin[k, 0], point[k, 1] - origin[k, 1],
                                 point[k, 2] - origin[k, 2], ax, ay, az, ang)
            point[k, 0] = origin[k, 0] + rx
            point[k, 1] = origin[k, 1] + ry
            point[k, 2] = origin[k, 2] + rz
            nx, ny, nz = _rotate(normal[k, 0], normal[k, 1], normal[k, 2], ax, ay, az, ang)
            norm = np.sqrt(nx * nx + ny * ny + nz * nz)  # keep it unit despite round-off
            normal[k, 0] = nx / norm
            normal[k, 1] = ny / norm
            normal[k, 2] = nz / norm
        for c in range(3):
            point[k, c] += velocity[k, c] * dt
            origin[k, c] += velocity[k, c] * dt


def advance_walls(walls: WallArrays, dt: float) -> None:
    """Move the walls' geometry by one step `dt` [s] in place (rotation about origin, then translation).

    A cylinder spinning about its own axis is left unchanged (its axis point is on the rotation axis).
    """
    if not (np.isfinite(dt) and dt > 0):
        raise InputError(f"dt: must be a finite time step > 0 [s], got {dt!r}")
    _advance_walls(walls.point, walls.normal, walls.velocity, walls.omega, walls.origin, float(dt))
