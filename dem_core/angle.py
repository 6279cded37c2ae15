"""The dynamic angle of repose from particles in a drum's cross-section.

Works on any particle dump (centres and radii, e.g. CSV of x, y, z, r written by seedcal or by
another code): nothing here knows about the engine.

Geometry (the drum convention of `dem_core.drum`): the drum axis passes through `centre` along
`axis` (default z); `up` (default y) points against gravity. A point p is seen in the
cross-section as (h, u): u = (p - centre) . up, h = (p - centre) . (up x axis), so (h, u, axis)
is right-handed; for the defaults h = x, u = y. Looking along -axis (from the front cap at the
high-axis end), a drum turning counter-clockwise (angular velocity +axis) drags the bed up on
its +h side, so its free surface rises towards +h: the angle returned is
``direction * atan(du/dh)``, positive for that bed (pass ``direction=-1`` for the other sense).

Estimator, in three steps (each public, so that photographs (issue 8) reuse the last two):

1. Free-surface points per column of the cross-section, from either
   - ``method="highest"``: columns `bin_width` wide across the chord; each sphere's projected
     disk joins every column it spans (with its extent over that column); each column is
     walked upwards from the drum wall through its disks sorted by their lowest point; the
     walk stops at the first empty vertical gap wider than `gap`; the surface is the top of the
     highest sphere reached. Loose particles flying above the bed (separated by more than `gap`)
     and columns whose lowest sphere does not reach down to the wall are thus ignored.
   - ``method="occupancy"``: the projected disks are rasterised onto a grid (`cell` wide,
     sub-sampled 3 x 3 per cell); a cell is solid where the covered fraction is at least
     `threshold`; each column is walked upwards from the wall in the same way
     (`surface_from_mask`, usable on an image mask).
2. A straight line fitted to the surface points over the central part of the chord
   (`fit_surface_line`): a robust start (Theil-Sen), then repeatedly: intersect the line with the
   drum circle, keep the points whose h lies in the central `central_fraction` of the chord
   (the wall regions at both ends are excluded), least squares, drop outliers beyond
   `outlier_k` robust standard deviations; until the kept set no longer changes.
3. The angle from the slope, with the least-squares standard error of the slope (a lower bound:
   neighbouring surface points are correlated).

Restriction to an axial slab (`slab=(a_min, a_max)` in metres along the axis, relative to the
centre) keeps only the spheres whose centres lie in it: e.g. the layer behind the front cap,
which is what a camera sees through a transparent cover.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba
import numpy as np
import pandas as pd

from dem_core.config import JIT
from seedcal import checks
from seedcal.errors import InputError
from seedcal.results import SummaryMixin

__all__ = [
    "SurfaceProfile", "SurfaceFit", "AngleResult", "cross_section", "surface_highest",
    "occupancy_grid", "surface_from_mask", "surface_occupancy", "fit_surface_line",
    "dynamic_angle", "plot_cross_section", "slab_range",
]

_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}
_MIN_FIT_POINTS = 5  # a line through fewer columns is no surface (one sphere spans 3-4)


# ---------------------------------------------------------------------------------------------
# geometry
def _direction(value, name: str) -> np.ndarray:
    if isinstance(value, str):
        sign = -1.0 if value.startswith("-") else 1.0
        key = value.lstrip("+-").lower()
        if key not in _AXES:
            raise InputError(f"{name}: {value!r} is not an axis (x, y, z, -x, -y, -z or a 3-vector)")
        return sign * np.array(_AXES[key])
    v = np.asarray(value, dtype=float)
    if v.shape != (3,) or not np.all(np.isfinite(v)) or np.linalg.norm(v) == 0:
        raise InputError(f"{name}: expected an axis name or a non-zero 3-vector, got {value!r}")
    return v / np.linalg.norm(v)


def _basis(axis, up):
    a = _direction(axis, "axis")
    u = _direction(up, "up")
    if abs(float(a @ u)) > 1e-9:
        raise InputError(f"up {up!r} must be perpendicular to axis {axis!r}")
    return np.cross(u, a), u, a


def cross_section(positions, axis="z", up="y", centre=(0.0, 0.0, 0.0)):
    """Project points onto the drum's cross-section.

    Parameters
    ----------
    positions : (n, 3) array [m]
    axis, up : axis name ("x", "-y", ...) or 3-vector
        The drum axis and the direction against gravity (perpendicular to each other).
    centre : 3-vector [m]
        A point on the drum axis.

    Returns
    -------
    h, u, a : (n,) arrays [m]
        Horizontal cross-section coordinate (up x axis), height, and position along the axis.
    """
    p = checks.points(positions)
    c = np.asarray(centre, dtype=float)
    if c.shape != (3,) or not np.all(np.isfinite(c)):
        raise InputError(f"centre: expected a finite 3-vector, got {centre!r}")
    eh, eu, ea = _basis(axis, up)
    d = p - c
    return d @ eh, d @ eu, d @ ea


def _wall_height(h, radius):
    """Height of the drum wall's lowest point at horizontal position h [m] (NaN outside)."""
    h = np.asarray(h, dtype=float)
    inside = np.abs(h) < radius
    out = np.full(h.shape, np.nan)
    out[inside] = -np.sqrt(radius * radius - h[inside] ** 2)
    return out


# ---------------------------------------------------------------------------------------------
# step 1a: highest sphere per bin, walking up from the wall
@numba.jit(**JIT)
def _column_walk(bin_start, bottom, top, wall, gap, reach, out_height, out_count):
    """Per bin (spheres sorted by bottom within each bin, CSR offsets `bin_start`): walk up.

    A column starts at its lowest sphere if that sphere's bottom is within `reach` of the wall
    height `wall[b]` (NaN: no wall check); it then absorbs spheres while the next bottom lies
    no more than `gap` above the current top. Writes the top reached (NaN if none) and the
    number of spheres absorbed.
    """
    nb = bin_start.shape[0] - 1
    for b in range(nb):
        out_height[b] = np.nan
        out_count[b] = 0
        s, e = bin_start[b], bin_start[b + 1]
        if e <= s:
            continue
        w = wall[b]
        if not np.isnan(w) and bottom[s] > w + reach:
            continue  # nothing rests on the wall here: only loose particles in this column
        cur = top[s]
        count = 1
        for k in range(s + 1, e):
            if bottom[k] > cur + gap:
                break
            if top[k] > cur:
                cur = top[k]
            count += 1
        out_height[b] = cur
        out_count[b] = count


@dataclass(frozen=True, eq=False)
class SurfaceProfile:
    """Free-surface points of a bed, one per column of the cross-section.

    Attributes
    ----------
    h : (nb,) array
        Column centres across the chord [m].
    height : (nb,) array
        Surface height in the column [m]; NaN where the column holds no bed.
    count : (nb,) int array
        Spheres (method "highest") or solid cells (method "occupancy") in the column's bed.
    method : str
    """

    h: np.ndarray
    height: np.ndarray
    count: np.ndarray
    method: str

    @property
    def valid(self) -> np.ndarray:
        return np.isfinite(self.height)

    def to_frame(self) -> pd.DataFrame:
        return pd.DataFrame({"h_m": self.h, "height_m": self.height, "count": self.count})


def _bins(radius, width):
    n = max(int(math.ceil(2.0 * radius / width)), 1)
    edges = np.linspace(-radius, radius, n + 1)
    return edges, 0.5 * (edges[:-1] + edges[1:])


def surface_highest(h, u, r, drum_radius, bin_width=None, gap=None, wall_reach=None) -> SurfaceProfile:
    """Free surface from the highest sphere per column (method "highest").

    Parameters
    ----------
    h, u : (n,) arrays
        Cross-section coordinates of sphere centres relative to the drum axis [m].
    r : (n,) array or scalar
        Sphere radii [m].
    drum_radius : float
        Inner radius of the drum [m].
    bin_width : float, optional
        Column width [m]; default one median sphere radius.
    gap : float, optional
        Largest empty vertical gap still counted as inside the bed [m]; default 1.5 median
        diameters (a particle flying higher above the bed is not the surface).
    wall_reach : float, optional
        How far above the wall a column's lowest sphere may start [m]; default 1.5 median
        diameters (one sphere touching the wall, plus slack for a bin wider than a sphere).
    """
    h = np.ascontiguousarray(h, dtype=float)
    u = np.ascontiguousarray(u, dtype=float)
    if h.ndim != 1 or u.shape != h.shape:
        raise InputError(f"h, u: expected two (n,) arrays of equal length, got {h.shape} and {u.shape}")
    r = checks.radii(r, h.shape[0])
    R = checks.positive(drum_radius, "drum_radius")
    if h.size == 0:
        raise InputError("positions: no particles to find a surface in")
    d = 2.0 * float(np.median(r))
    width = 0.5 * d if bin_width is None else checks.positive(bin_width, "bin_width")
    gap = 1.5 * d if gap is None else float(gap)
    reach = 1.5 * d if wall_reach is None else float(wall_reach)
    if not (math.isfinite(gap) and gap >= 0):
        raise InputError(f"gap: {gap!r} must be >= 0 [m]")
    edges, centres = _bins(R, width)
    inside = np.abs(h) <= R
    h, u, r = h[inside], u[inside], r[inside]
    # each sphere joins every column its disk spans, with the disk's extent over that column
    # (so touching spheres make a contiguous column whatever the bin width)
    first = np.clip(np.floor((h - r + R) / width).astype(np.int64), 0, centres.size - 1)
    last = np.clip(np.floor((h + r + R) / width).astype(np.int64), 0, centres.size - 1)
    span = last - first + 1
    owner = np.repeat(np.arange(h.size), span)
    idx = np.repeat(first, span) + (np.arange(owner.size) - np.repeat(np.cumsum(span) - span, span))
    near = np.clip(h[owner], edges[idx], edges[idx + 1])  # the column's point nearest the centre
    half = np.sqrt(np.maximum(r[owner] ** 2 - (near - h[owner]) ** 2, 0.0))
    bottom, top, hh = u[owner] - half, u[owner] + half, near
    order = np.lexsort((bottom, idx))
    idx, bottom, top, hh = idx[order], bottom[order], top[order], hh[order]
    start = np.searchsorted(idx, np.arange(centres.size + 1)).astype(np.int64)
    # the wall under the column's lowest sphere (spheres touching the wall sit at its height)
    wall = np.full(centres.size, np.nan)
    has = start[1:] > start[:-1]
    wall[has] = _wall_height(hh[start[:-1][has]], R)
    wall[has & np.isnan(wall)] = -R  # a centre exactly on the rim: compare with the lowest point
    height = np.empty(centres.size)
    count = np.empty(centres.size, dtype=np.int64)
    _column_walk(start, np.ascontiguousarray(bottom), np.ascontiguousarray(top), wall, gap, reach, height, count)
    return SurfaceProfile(h=centres, height=height, count=count, method="highest")


# ---------------------------------------------------------------------------------------------
# step 1b: occupancy grid
_SUB = 3  # sub-samples per cell side: coverage resolved to 1/9 of a cell


@numba.jit(**JIT)
def _rasterise_disks(h, u, r, origin_h, origin_u, step, fine):
    """Mark fine-grid samples (centres at origin + (i + 1/2) step) covered by any disk."""
    nh, nu = fine.shape
    for k in range(h.shape[0]):
        i0 = max(int(math.floor((h[k] - r[k] - origin_h) / step)), 0)
        i1 = min(int(math.ceil((h[k] + r[k] - origin_h) / step)), nh - 1)
        j0 = max(int(math.floor((u[k] - r[k] - origin_u) / step)), 0)
        j1 = min(int(math.ceil((u[k] + r[k] - origin_u) / step)), nu - 1)
        r2 = r[k] * r[k]
        for i in range(i0, i1 + 1):
            dh = origin_h + (i + 0.5) * step - h[k]
            for j in range(j0, j1 + 1):
                du = origin_u + (j + 0.5) * step - u[k]
                if dh * dh + du * du <= r2:
                    fine[i, j] = 1


def occupancy_grid(h, u, r, drum_radius, cell=None):
    """Covered fraction of each grid cell by the projected disks.

    Returns ``(occupancy, h_edges, u_edges)``: occupancy (nh, nu) in [0, 1], index [i, j] for
    column i (h) and row j (u, upwards); edges [m]. Default cell: half a median diameter.
    """
    h = np.ascontiguousarray(h, dtype=float)
    u = np.ascontiguousarray(u, dtype=float)
    r = checks.radii(r, h.shape[0])
    R = checks.positive(drum_radius, "drum_radius")
    cell = float(np.median(r)) if cell is None else checks.positive(cell, "cell")
    n = max(int(math.ceil(2.0 * R / cell)), 1)
    edges = -R + cell * np.arange(n + 1)
    fine = np.zeros((n * _SUB, n * _SUB), dtype=np.uint8)
    _rasterise_disks(h, u, r, -R, -R, cell / _SUB, fine)
    occ = fine.reshape(n, _SUB, n, _SUB).mean(axis=(1, 3))
    return occ, edges, edges.copy()


def surface_from_mask(mask, h_edges, u_edges, drum_radius=None, gap_cells=2, reach_cells=2) -> SurfaceProfile:
    """Free surface from a solid/empty mask, column by column (also for image masks).

    Parameters
    ----------
    mask : (nh, nu) bool array
        [i, j] true where column i, row j (u increasing upwards) is solid.
    h_edges, u_edges : arrays of nh+1 and nu+1 increasing edges [m or pixels].
    drum_radius : float, optional
        When given (same units, centre at h = u = 0), a column counts only if its lowest solid
        cell lies within `reach_cells` cells of the wall; without it, at its lowest solid cell.
    gap_cells : int
        Largest run of empty cells still inside the bed.
    """
    m = np.asarray(mask, dtype=bool)
    he, ue = np.asarray(h_edges, dtype=float), np.asarray(u_edges, dtype=float)
    if m.ndim != 2 or he.shape != (m.shape[0] + 1,) or ue.shape != (m.shape[1] + 1,):
        raise InputError(f"mask {m.shape}, h_edges {he.shape}, u_edges {ue.shape}: need (nh, nu), nh+1, nu+1")
    if int(gap_cells) < 0 or int(reach_cells) < 0:
        raise InputError("gap_cells, reach_cells: must be >= 0")
    centres = 0.5 * (he[:-1] + he[1:])
    height = np.full(m.shape[0], np.nan)
    count = np.zeros(m.shape[0], dtype=np.int64)
    cell_u = ue[1] - ue[0]
    for i in range(m.shape[0]):
        solid = np.flatnonzero(m[i])
        if solid.size == 0:
            continue
        j0 = solid[0]
        if drum_radius is not None:
            # the wall's lowest point across this column (its outer edge is the highest)
            x = max(abs(he[i]), abs(he[i + 1]))
            wall = -math.sqrt(max(drum_radius ** 2 - min(x, drum_radius) ** 2, 0.0))
            if ue[j0] > wall + reach_cells * cell_u + 1e-12 * abs(cell_u):
                continue
        jumps = np.flatnonzero(np.diff(solid) > int(gap_cells) + 1)
        last = solid[jumps[0]] if jumps.size else solid[-1]
        height[i] = ue[last + 1]
        count[i] = int(np.count_nonzero((solid >= j0) & (solid <= last)))
    return SurfaceProfile(h=centres, height=height, count=count, method="occupancy")


def surface_occupancy(h, u, r, drum_radius, cell=None, threshold=0.5, gap=None, wall_reach=None) -> SurfaceProfile:
    """Free surface from an occupancy threshold on a grid (method "occupancy").

    `threshold`: covered fraction at which a cell counts as solid (0 < threshold <= 1);
    `gap`, `wall_reach` [m] as in `surface_highest` (default 1.5 median diameters).
    """
    r_arr = checks.radii(r, np.asarray(h).shape[0])
    if not (0 < float(threshold) <= 1):
        raise InputError(f"threshold: {threshold!r} must be in (0, 1]")
    d = 2.0 * float(np.median(r_arr))
    occ, he, ue = occupancy_grid(h, u, r_arr, drum_radius, cell)
    c = he[1] - he[0]
    gap = 1.5 * d if gap is None else float(gap)
    reach = 1.5 * d if wall_reach is None else float(wall_reach)
    return surface_from_mask(occ >= float(threshold), he, ue, drum_radius,
                             gap_cells=int(round(gap / c)), reach_cells=int(math.ceil(reach / c)))


# ---------------------------------------------------------------------------------------------
# step 2: the line over the central chord
@dataclass(frozen=True, eq=False)
class SurfaceFit:
    """A straight free-surface line u = slope * h + intercept fitted over the central chord.

    Attributes
    ----------
    slope [-], intercept [m]; angle_deg [deg] = direction * atan(slope);
    angle_stderr_deg [deg]: least-squares standard error (a lower bound, points correlate);
    chord : (h1, u1, h2, u2) where the line meets the drum circle [m];
    fit_range : (h_lo, h_hi) the central part of the chord used [m];
    used : bool mask over the input points (in the central chord and not an outlier);
    n_fit, n_rejected : points used, outliers dropped inside the central chord;
    residual_sd [m]: standard deviation of the used points about the line;
    profile_deviation [-]: the largest gap between a cubic and the line over the whole chord,
    relative to the chord length (an S-shaped, cascading surface gives a large value).
    """

    slope: float
    intercept: float
    angle_deg: float
    angle_stderr_deg: float
    chord: tuple
    fit_range: tuple
    used: np.ndarray
    n_fit: int
    n_rejected: int
    residual_sd: float
    profile_deviation: float
    central_fraction: float


def _chord(slope, intercept, R):
    a = 1.0 + slope * slope
    b = 2.0 * slope * intercept
    c = intercept * intercept - R * R
    disc = b * b - 4 * a * c
    if disc <= 0:
        return None
    s = math.sqrt(disc)
    h1, h2 = (-b - s) / (2 * a), (-b + s) / (2 * a)
    return h1, slope * h1 + intercept, h2, slope * h2 + intercept


def _theil_sen(x, y):
    from scipy.stats import theilslopes
    res = theilslopes(y, x)
    return float(res[0]), float(res[1])


def fit_surface_line(h, height, drum_radius, central_fraction=0.6, direction=1,
                     outlier_k=3.0, min_tolerance=0.0, max_iter=20) -> SurfaceFit:
    """Fit the free-surface line over the central part of the chord.

    Parameters
    ----------
    h, height : (n,) arrays
        Surface points [m] relative to the drum axis (NaN heights are ignored).
    drum_radius : float [m]
    central_fraction : float in (0, 1]
        Fraction of the chord (measured along it, centred) used for the fit.
    direction : +1 or -1
        Sign of the angle for a surface rising towards +h.
    outlier_k : float
        Points further than `outlier_k` robust standard deviations (1.4826 MAD) from the line,
        and further than `min_tolerance` [m], are dropped.
    """
    h = np.asarray(h, dtype=float)
    y = np.asarray(height, dtype=float)
    if h.shape != y.shape or h.ndim != 1:
        raise InputError(f"h, height: expected (n,) arrays of equal length, got {h.shape}, {y.shape}")
    R = checks.positive(drum_radius, "drum_radius")
    f = float(central_fraction)
    if not (0 < f <= 1):
        raise InputError(f"central_fraction: {central_fraction!r} must be in (0, 1]")
    if direction not in (1, -1):
        raise InputError(f"direction: {direction!r} must be +1 or -1")
    ok = np.isfinite(h) & np.isfinite(y)
    if np.count_nonzero(ok) < _MIN_FIT_POINTS:
        raise InputError(f"surface: only {int(np.count_nonzero(ok))} surface points, need at least {_MIN_FIT_POINTS} (empty drum or slab?)")
    # robust start over the central fraction of the occupied width
    lo, hi = h[ok].min(), h[ok].max()
    mid, half = 0.5 * (lo + hi), 0.5 * f * (hi - lo)
    start = ok & (np.abs(h - mid) <= half + 1e-15)
    if np.count_nonzero(start) < _MIN_FIT_POINTS:
        start = ok
    slope, intercept = _theil_sen(h[start], y[start])
    used = start.copy()
    n_rej = 0
    for _ in range(max_iter):
        ch = _chord(slope, intercept, R)
        if ch is None:
            raise InputError("surface: the fitted line does not cross the drum (no bed surface?)")
        h1, _, h2, _ = ch
        cut = 0.5 * (1.0 - f) * (h2 - h1)
        central = ok & (h >= h1 + cut) & (h <= h2 - cut)
        if np.count_nonzero(central) < _MIN_FIT_POINTS:
            raise InputError(f"surface: fewer than {_MIN_FIT_POINTS} surface points in the central chord")
        res = y - (slope * h + intercept)
        sigma = 1.4826 * float(np.median(np.abs(res[central] - np.median(res[central]))))
        keep = central & (np.abs(res) <= max(outlier_k * sigma, float(min_tolerance)))
        if np.count_nonzero(keep) < _MIN_FIT_POINTS:
            keep = central
        new_slope, new_intercept = np.polyfit(h[keep], y[keep], 1)
        converged = np.array_equal(keep, used)
        used, n_rej = keep, int(np.count_nonzero(central & ~keep))
        slope, intercept = float(new_slope), float(new_intercept)
        if converged:
            break
    ch = _chord(slope, intercept, R)
    if ch is None:
        raise InputError("surface: the fitted line does not cross the drum (no bed surface?)")
    h1, _, h2, _ = ch
    cut = 0.5 * (1.0 - f) * (h2 - h1)
    n = int(np.count_nonzero(used))
    res = y[used] - (slope * h[used] + intercept)
    dof = n - 2
    residual_sd = float(np.sqrt(np.sum(res ** 2) / dof)) if dof > 0 else 0.0
    sxx = float(np.sum((h[used] - h[used].mean()) ** 2))
    se_slope = residual_sd / math.sqrt(sxx) if sxx > 0 else float("inf")
    angle = direction * math.degrees(math.atan(slope))
    se_angle = math.degrees(se_slope / (1.0 + slope * slope))
    return SurfaceFit(slope=slope, intercept=intercept, angle_deg=angle, angle_stderr_deg=se_angle,
                      chord=tuple(float(v) for v in ch), fit_range=(float(h1 + cut), float(h2 - cut)),
                      used=used, n_fit=n, n_rejected=n_rej, residual_sd=residual_sd,
                      profile_deviation=_profile_deviation(h, y, ok, slope, intercept, ch),
                      central_fraction=f)


def _profile_deviation(h, y, ok, slope, intercept, chord):
    """Largest |cubic - line| over the inner 90 % of the chord, over the chord length [-]."""
    h1, u1, h2, u2 = chord
    length = math.hypot(h2 - h1, u2 - u1)
    cut = 0.05 * (h2 - h1)
    sel = ok & (h >= h1 + cut) & (h <= h2 - cut)
    if np.count_nonzero(sel) < 6 or length <= 0:
        return 0.0
    coef = np.polyfit(h[sel], y[sel], 3)
    grid = np.linspace(h1 + cut, h2 - cut, 101)
    dev = np.polyval(coef, grid) - (slope * grid + intercept)
    return float(np.max(np.abs(dev)) * math.cos(math.atan(slope)) / length)


# ---------------------------------------------------------------------------------------------
# the whole estimator
@dataclass(frozen=True, eq=False)
class AngleResult(SummaryMixin):
    """The dynamic angle of repose of one frame.

    Attributes
    ----------
    angle_deg : float
        Inclination of the fitted free surface [deg] (positive for a bed dragged up on the +h
        side, see the module docstring).
    angle_stderr_deg : float
        Least-squares standard error of the angle [deg] (a lower bound).
    method : str
        "highest" or "occupancy".
    slab : (a_min, a_max) or None
        Axial slab used [m], relative to the centre along the axis.
    n_particles : int
        Spheres inside the slab.
    fit : SurfaceFit
    profile : SurfaceProfile
    notes : tuple of str
    """

    angle_deg: float
    angle_stderr_deg: float
    method: str
    slab: tuple | None
    n_particles: int
    fit: SurfaceFit
    profile: SurfaceProfile
    notes: tuple = field(default=())

    def to_dict(self) -> dict:
        f = self.fit
        return {"angle_deg": self.angle_deg, "angle_stderr_deg": self.angle_stderr_deg,
                "method": self.method, "slab_m": None if self.slab is None else list(self.slab),
                "n_particles": self.n_particles, "n_surface_points": int(np.count_nonzero(self.profile.valid)),
                "n_fit_points": f.n_fit, "n_rejected": f.n_rejected, "slope": f.slope,
                "intercept_m": f.intercept, "chord_m": list(f.chord), "fit_range_m": list(f.fit_range),
                "central_fraction": f.central_fraction, "residual_sd_m": f.residual_sd,
                "profile_deviation": f.profile_deviation, "notes": list(self.notes)}

    def to_frame(self) -> pd.DataFrame:
        """The surface points, with whether each was used in the fit."""
        df = self.profile.to_frame()
        df["used"] = self.fit.used
        return df

    def summary(self) -> str:
        d = self.to_dict()
        slab = "whole drum" if self.slab is None else f"slab {self.slab[0]:.4g}..{self.slab[1]:.4g} m"
        lines = [
            "Dynamic angle of repose (one frame)",
            f"  angle            {self.angle_deg:8.2f} deg  (fit s.e. {self.angle_stderr_deg:.2f} deg)",
            f"  method           {self.method}, {slab}, {self.n_particles} spheres",
            f"  surface points   {d['n_surface_points']} ({d['n_fit_points']} fitted over the central "
            f"{100 * self.fit.central_fraction:.0f} % of the chord, {d['n_rejected']} outliers)",
            f"  residual s.d.    {1e3 * self.fit.residual_sd:8.3f} mm",
            f"  S-shape          {self.fit.profile_deviation:8.4f} of the chord length",
        ]
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)



def slab_range(slab) -> tuple[float, float]:
    """Validate an axial slab ``(a_min, a_max)`` [m] (axial coordinate along the drum axis)."""
    try:
        a0, a1 = (float(v) for v in slab)
    except (TypeError, ValueError):
        raise InputError(f"slab: expected (a_min, a_max) [m], got {slab!r}") from None
    if not a0 < a1:
        raise InputError(f"slab: empty range {a0:g}..{a1:g} m (need a_min < a_max)")
    return a0, a1

def dynamic_angle(positions, radii, drum_radius, *, axis="z", up="y", centre=(0.0, 0.0, 0.0),
                  slab=None, method="highest", central_fraction=0.6, direction=1,
                  bin_width=None, cell=None, threshold=0.5, gap=None, wall_reach=None,
                  outlier_k=3.0) -> AngleResult:
    """The dynamic angle of repose of one particle frame.

    Parameters
    ----------
    positions : (n, 3) array
        Sphere centres [m] (any code's dump; the spheres of clumps individually).
    radii : (n,) array or float
        Sphere radii [m].
    drum_radius : float
        Inner radius of the drum [m].
    axis, up, centre
        Drum axis, direction against gravity, a point on the axis [m] (see `cross_section`).
    slab : (a_min, a_max), optional
        Keep spheres whose centre lies in this range along the axis [m, relative to centre].
    method : "highest" or "occupancy"
    central_fraction : float in (0, 1]
        Fraction of the chord used for the line fit (wall regions excluded).
    direction : +1 or -1
        Sign convention of the angle (see the module docstring).
    bin_width, cell [m], threshold [-], gap, wall_reach [m], outlier_k [-]
        Estimator settings (see `surface_highest`, `surface_occupancy`, `fit_surface_line`).
    """
    p = checks.points(positions)
    r = checks.radii(radii, p.shape[0])
    R = checks.positive(drum_radius, "drum_radius")
    h, u, a = cross_section(p, axis=axis, up=up, centre=centre)
    notes = []
    if slab is not None:
        a0, a1 = slab = slab_range(slab)
        keep = (a >= a0) & (a <= a1)
        h, u, r = h[keep], u[keep], r[keep]
        if h.size == 0:
            raise InputError(f"slab {a0:g}..{a1:g} m: no particles in it")
    if method == "highest":
        prof = surface_highest(h, u, r, R, bin_width=bin_width, gap=gap, wall_reach=wall_reach)
    elif method == "occupancy":
        prof = surface_occupancy(h, u, r, R, cell=cell, threshold=threshold, gap=gap, wall_reach=wall_reach)
    else:
        raise InputError(f"method: {method!r} is not one of highest, occupancy")
    fit = fit_surface_line(prof.h, prof.height, R, central_fraction=central_fraction, direction=direction,
                           outlier_k=outlier_k, min_tolerance=float(np.median(r)))
    if fit.angle_deg < 0:
        notes.append("negative angle: the surface rises towards -h; check `direction` (the drum's sense of rotation)")
    return AngleResult(angle_deg=fit.angle_deg, angle_stderr_deg=fit.angle_stderr_deg, method=method,
                       slab=slab, n_particles=int(h.size), fit=fit, profile=prof, notes=tuple(notes))


# ---------------------------------------------------------------------------------------------
# picture (for snapshots and overlays: a person can check every number)
def plot_cross_section(positions, radii, result: AngleResult, drum_radius, *, velocities=None,
                       axis="z", up="y", centre=(0.0, 0.0, 0.0), ax=None, title=None):
    """Draw the cross-section: the spheres of the result's slab (coloured by speed when
    `velocities` [m/s] are given), the drum circle, the surface points, the fitted line over the
    chord (the central part used for the fit drawn thick) and the angle. Returns the Axes."""
    import matplotlib.pyplot as plt
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle

    p = checks.points(positions)
    r = checks.radii(radii, p.shape[0])
    R = checks.positive(drum_radius, "drum_radius")
    h, u, a = cross_section(p, axis=axis, up=up, centre=centre)
    keep = np.ones(h.size, dtype=bool) if result.slab is None else (a >= result.slab[0]) & (a <= result.slab[1])
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 5))
    order = np.argsort(a[keep])  # spheres nearer the viewer (higher axial position) on top
    patches = [Circle((hh, uu), rr) for hh, uu, rr in zip(h[keep][order], u[keep][order], r[keep][order])]
    coll = PatchCollection(patches, linewidths=0.2, edgecolors="0.3")
    if velocities is not None:
        v = checks.points(velocities, "velocities")
        if v.shape != p.shape:
            raise InputError(f"velocities: shape {v.shape} differs from positions {p.shape}")
        coll.set_array(np.linalg.norm(v, axis=1)[keep][order])
        coll.set_cmap("viridis")
        ax.figure.colorbar(coll, ax=ax, label="speed [m/s]", shrink=0.8)
    else:
        coll.set_facecolor("0.75")
    ax.add_collection(coll)
    ax.add_patch(Circle((0.0, 0.0), R, fill=False, lw=1.5, color="k"))
    prof = result.profile
    ax.plot(prof.h, prof.height, ".", ms=3, color="tab:orange", label="surface points")
    f = result.fit
    h1, u1, h2, u2 = f.chord
    ax.plot([h1, h2], [u1, u2], "--", color="tab:red", lw=1)
    lo, hi = f.fit_range
    ax.plot([lo, hi], [f.slope * lo + f.intercept, f.slope * hi + f.intercept], "-", color="tab:red", lw=2.5,
            label=f"fit: {result.angle_deg:.2f} deg")
    ax.set_xlim(-1.05 * R, 1.05 * R)
    ax.set_ylim(-1.05 * R, 1.05 * R)
    ax.set_aspect("equal")
    ax.set_xlabel("h [m]")
    ax.set_ylabel("height [m]")
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(title or f"dynamic angle {result.angle_deg:.2f} deg ({result.method})")
    return ax
