"""Mass, centre of mass, inertia tensor and principal axes of a UNION of spheres.

Overlapping spheres of a clump must not be counted twice: the mass of a 32-sphere seed is that
of the solid they enclose, not the sum of 32 sphere masses.

Method: column quadrature, i.e. a voxel method with the third direction integrated exactly.
The bounding box is covered by an ``nx x ny`` grid of columns parallel to z (cell edge
``h = longest extent / resolution``). In a column through (x, y) each sphere is a chord
``[z_s - c, z_s + c]``, ``c = sqrt(r^2 - (x - x_s)^2 - (y - y_s)^2)``; the chords are merged
into their union (sorted by start), and the exact integrals of 1, z and z^2 over the union
give the column's contribution to the volume, first and second moments. The x-y integral is
the midpoint rule over the columns, so the error falls as h^1.5 (the integrand has a
square-root edge at each sphere's silhouette) rather than h for plain voxels. The
`convergence` field of the result is the largest relative change of volume and principal
moments between ``resolution`` and ``resolution / 2``: an a-posteriori error estimate that
the caller can hold to a tolerance (the default resolution gives 2.5e-4 for the 32-sphere
seed; the error against closed form is ~1e-5 for one sphere and for lens-shaped pairs).

The kernel runs ``prange`` over grid rows; each row writes its own partial sums and the rows
are added in order, so the result is the same bit for bit for any thread count.

Signatures:

- ``union_mass_properties(centres, radii, density, resolution=DEFAULT_RESOLUTION)
  -> MassProperties`` (centres (k, 3) [m], radii (k,) [m], density [kg/m^3]).
- ``MassProperties`` fields: ``volume`` [m^3], ``mass`` [kg], ``centre_of_mass`` (3,) [m],
  ``inertia_tensor`` (3, 3) about the centre of mass, input axes [kg m^2],
  ``principal_moments`` (3,) ascending [kg m^2], ``principal_axes`` (3, 3) [-] (columns are
  the axes in input coordinates, right-handed), ``sum_of_spheres_volume`` [m^3],
  ``resolution``, ``convergence`` [-]; ``.summary()``, ``.to_dict()``, ``.to_frame()``.
- ``rigid_template(centres, radii, density, name="", resolution=...) -> RigidTemplate``:
  the clump moved to its principal-axes frame (origin at the centre of mass), with the union's
  mass and principal moments; ``.mass_properties`` is not kept, call the function again.
- Kernel: ``_column_moments(centres, radii, x0, y0, h, nx, ny) -> (10,)`` sums
  [V, Sx, Sy, Sz, Sxx, Syy, Szz, Sxy, Sxz, Syz] (volume integrals of 1, x, y, z, x^2, ...).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import jit, prange

from dem_core.config import PARALLEL_JIT
from dem_core.state import RigidTemplate
from seedcal.errors import InputError
from seedcal.results import SummaryMixin

__all__ = ["MassProperties", "union_mass_properties", "rigid_template", "DEFAULT_RESOLUTION"]

# Columns along the longest extent. 600 gives volume and principal moments of the 32-sphere
# seed converged to 2.5e-4 (relative change from 300 columns) in a few ms.
DEFAULT_RESOLUTION = 600


@jit(**PARALLEL_JIT)
def _column_moments(centres, radii, x0, y0, h, nx, ny):
    k = radii.shape[0]
    rows = np.zeros((nx, 10))
    area = h * h
    for ix in prange(nx):
        lo = np.empty(k)
        hi = np.empty(k)
        x = x0 + (ix + 0.5) * h
        acc = rows[ix]
        for iy in range(ny):
            y = y0 + (iy + 0.5) * h
            n = 0
            for s in range(k):
                dx = x - centres[s, 0]
                dy = y - centres[s, 1]
                c2 = radii[s] * radii[s] - dx * dx - dy * dy
                if c2 > 0.0:
                    c = np.sqrt(c2)
                    a = centres[s, 2] - c
                    b = centres[s, 2] + c
                    # insertion into lo/hi sorted by start
                    p = n
                    while p > 0 and lo[p - 1] > a:
                        lo[p] = lo[p - 1]
                        hi[p] = hi[p - 1]
                        p -= 1
                    lo[p] = a
                    hi[p] = b
                    n += 1
            if n == 0:
                continue
            m0 = 0.0
            m1 = 0.0
            m2 = 0.0
            a = lo[0]
            b = hi[0]
            for p in range(1, n + 1):
                if p < n and lo[p] <= b:
                    if hi[p] > b:
                        b = hi[p]
                    continue
                m0 += b - a
                m1 += 0.5 * (b * b - a * a)
                m2 += (b * b * b - a * a * a) / 3.0
                if p < n:
                    a = lo[p]
                    b = hi[p]
            acc[0] += area * m0
            acc[1] += area * x * m0
            acc[2] += area * y * m0
            acc[3] += area * m1
            acc[4] += area * x * x * m0
            acc[5] += area * y * y * m0
            acc[6] += area * m2
            acc[7] += area * x * y * m0
            acc[8] += area * x * m1
            acc[9] += area * y * m1
    out = np.zeros(10)
    for ix in range(nx):  # fixed order: independent of the thread count
        for c in range(10):
            out[c] += rows[ix, c]
    return out


def _moments(centres, radii, resolution):
    """(volume, com, inertia tensor per unit density) at `resolution`; origin at bbox centre."""
    lo = (centres - radii[:, None]).min(axis=0)
    hi = (centres + radii[:, None]).max(axis=0)
    mid = 0.5 * (lo + hi)
    c = np.ascontiguousarray(centres - mid)  # centred coordinates: less cancellation
    h = float((hi - lo).max()) / resolution
    nx = int(np.ceil((hi[0] - lo[0]) / h))
    ny = int(np.ceil((hi[1] - lo[1]) / h))
    x0 = -0.5 * nx * h
    y0 = -0.5 * ny * h
    s = _column_moments(c, radii, x0, y0, h, nx, ny)
    vol = s[0]
    com = s[1:4] / vol
    second = np.array([[s[4], s[7], s[8]], [s[7], s[5], s[9]], [s[8], s[9], s[6]]])
    second -= vol * np.outer(com, com)  # about the centre of mass
    inertia = np.trace(second) * np.eye(3) - second
    return vol, com + mid, inertia


def _principal(inertia):
    moments, axes = np.linalg.eigh(inertia)
    for k in range(3):  # deterministic sign: largest component of each axis positive
        if axes[np.argmax(np.abs(axes[:, k])), k] < 0:
            axes[:, k] = -axes[:, k]
    if np.linalg.det(axes) < 0:
        axes[:, 2] = -axes[:, 2]
    return moments, axes


@dataclass(frozen=True)
class MassProperties(SummaryMixin):
    """Mass properties of a union of spheres (fields in the module docstring)."""

    volume: float
    mass: float
    density: float
    centre_of_mass: np.ndarray
    inertia_tensor: np.ndarray
    principal_moments: np.ndarray
    principal_axes: np.ndarray
    sum_of_spheres_volume: float
    resolution: int
    convergence: float

    def to_dict(self) -> dict:
        return {"volume_m3": self.volume, "mass_kg": self.mass, "density_kg_m3": self.density,
                "centre_of_mass_m": self.centre_of_mass.tolist(),
                "inertia_tensor_kg_m2": self.inertia_tensor.tolist(),
                "principal_moments_kg_m2": self.principal_moments.tolist(),
                "principal_axes": self.principal_axes.tolist(),
                "sum_of_spheres_volume_m3": self.sum_of_spheres_volume,
                "resolution": self.resolution, "convergence": self.convergence}

    def to_frame(self):
        import pandas as pd
        rows = [("volume", self.volume, "m^3"), ("mass", self.mass, "kg"),
                ("density", self.density, "kg/m^3"),
                ("sum_of_spheres_volume", self.sum_of_spheres_volume, "m^3")]
        rows += [(f"centre_of_mass_{a}", v, "m") for a, v in zip("xyz", self.centre_of_mass)]
        rows += [(f"principal_moment_{k + 1}", v, "kg m^2")
                 for k, v in enumerate(self.principal_moments)]
        rows += [("convergence", self.convergence, "-")]
        return pd.DataFrame(rows, columns=["quantity", "value", "units"])

    def summary(self) -> str:
        lines = ["Mass properties of a union of spheres",
                 f"  volume                {self.volume * 1e9:12.5g} mm^3"
                 f"  (sum of spheres {self.sum_of_spheres_volume * 1e9:.5g} mm^3)",
                 f"  mass                  {self.mass * 1e3:12.5g} g at {self.density:g} kg/m^3",
                 "  centre of mass        " + "  ".join(f"{v * 1e3:.5g}"
                                                       for v in self.centre_of_mass) + " mm",
                 "  principal moments     " + "  ".join(f"{v:.5g}"
                                                       for v in self.principal_moments)
                 + " kg m^2",
                 f"  quadrature            {self.resolution} columns along the longest extent,"
                 f" relative change from half that {self.convergence:.2g}"]
        return "\n".join(lines)


def _check_spheres(centres, radii):
    c = np.asarray(centres, dtype=np.float64)
    r = np.asarray(radii, dtype=np.float64)
    if c.ndim != 2 or c.shape[1] != 3 or c.shape[0] < 1:
        raise InputError(f"centres: shape {c.shape}, expected (k, 3) with k >= 1")
    if r.shape != (c.shape[0],):
        raise InputError(f"radii: shape {r.shape}, expected ({c.shape[0]},)")
    if not np.isfinite(c).all():
        raise InputError(f"centres: non-finite value at sphere "
                         f"{int(np.argmax(~np.isfinite(c).all(axis=1)))}")
    if not np.isfinite(r).all() or np.any(r <= 0):
        raise InputError(f"radii: must be finite and > 0 [m] (sphere "
                         f"{int(np.argmax(~(np.isfinite(r) & (r > 0))))})")
    return np.ascontiguousarray(c), np.ascontiguousarray(r)


def union_mass_properties(centres, radii, density, resolution=DEFAULT_RESOLUTION):
    """Mass properties of the union of spheres at uniform `density`.

    Parameters
    ----------
    centres : (k, 3) sphere centres [m]
    radii : (k,) radii [m]
    density : float [kg/m^3]
    resolution : int, columns along the longest extent of the bounding box (>= 16)
    """
    c, r = _check_spheres(centres, radii)
    density = float(density)
    if not np.isfinite(density) or density <= 0:
        raise InputError(f"density: must be > 0 [kg/m^3], got {density!r}")
    resolution = int(resolution)
    if resolution < 16:
        raise InputError(f"resolution: must be >= 16 columns, got {resolution}")
    vol, com, inertia = _moments(c, r, resolution)
    vol2, _, inertia2 = _moments(c, r, resolution // 2)
    moments, axes = _principal(inertia)
    moments2 = np.linalg.eigvalsh(inertia2)
    conv = max(abs(vol2 / vol - 1.0), float(np.max(np.abs(moments2 / moments - 1.0))))
    return MassProperties(vol, density * vol, density, com, density * inertia,
                          density * moments, axes, float(np.sum(4.0 / 3.0 * np.pi * r**3)),
                          resolution, conv)


def rigid_template(centres, radii, density, name="", resolution=DEFAULT_RESOLUTION):
    """A `RigidTemplate` of the clump in its principal frame, with the union's mass properties.

    Body frame: origin at the centre of mass, axes the principal axes (ascending moments: for
    a seed, x along the length). ``local = R^T (centre - com)`` with R = principal_axes.
    """
    mp = union_mass_properties(centres, radii, density, resolution)
    c, r = _check_spheres(centres, radii)
    local = (c - mp.centre_of_mass) @ mp.principal_axes
    return RigidTemplate(local, r, mp.mass, mp.principal_moments, name)
