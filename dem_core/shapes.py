"""Multi-sphere templates of the study's flat-wedge sunflower seed, and seed size sampling.

Target shape (`WedgeShape`). The study shows the seed (Figures 2-3, not reproduced in its
text) as a flattened teardrop: pointed at one end, broad and rounded at the other, thicker at
the broad end, of length L, width W and thickness T. seedcal's model of it, with s = x / L
running from the tip (s = 0) to the broad end (s = 1):

- half-width   h(s) = W/2 g(s; a_w) / max g,   g(s; a) = s^a (1 - s)^(1/2)
- half-thickness t(s) = T/2 g(s; a_t) / max g
- cross-section |y / h|^n + |z / t|^n <= 1 (n = 2: an ellipse)

with defaults a_w = 1 (straight-sided pointed tip, widest at s = 2/3), a_t = 1.5 (thickest
at s = 3/4, nearer the broad end), n = 2; the (1 - s)^(1/2) factor rounds the broad end. The
extents are exactly L, W, T, and the volume is closed form,
V = L h_max t_max A_n B(a_w + a_t + 1, 2) / (max g_w max g_t), A_n = 4 G(1 + 1/n)^2 / G(1 + 2/n)
(B the Beta function, G the Gamma function; A_2 = pi). This is a modelling choice (no
drawing of the seed survives in the text); its volume is 0.399 L W T (186.7 mm^3 for the
mean seed), below the ellipsoid's pi/6 = 0.524 L W T.

Sphere fit (`fit_template`). The shape is symmetric about its mid-plane z = 0, so every sphere
is centred in that plane and the union, like the target, is described by its half-height
c(x, y) over the mid-plane. On a column grid (edge `grid` [m]):

1. Candidate centres on a mid-plane grid; each gets its largest inscribed radius (the distance
   to the sampled surface points (x, y, +-tau(x, y))).
2. Greedy coverage (lazy, exact for this submodular objective): add the candidate, or mirrored
   pair of candidates (y, -y), that adds the most covered volume per sphere, with radius >=
   `min_radius`; pairs keep the template symmetric about the x-z plane. With 4 or more
   spheres, the first is a `min_radius` sphere touching the tip point, so the length is kept
   (the thin tip cannot hold an inscribed sphere of that size: it protrudes there).
3. Volume match: every radius is grown by the same margin delta (found by bisection) so that
   the union's volume equals the target's (inscribed spheres alone always fall short).

The fit error is reported, not hidden: ``fit_error`` gives the relative volume error, the
symmetric-difference volume over the target volume, and the template's extents against
L, W, T. A 2.1 mm radius (the upper end the study quotes) cannot be inscribed in a 3.34 mm
thickness (largest inscribed radius T/2 = 1.67 mm): here the largest radius is T/2 + delta,
i.e. the spheres protrude only by the volume-matching margin. Measured for the mean seed
with 32 spheres: margin 0.22 mm, radii 0.62-1.89 mm, extents +0.4 % / -2.0 % / +13.1 %
(L / W / T), symmetric difference 17 % of the target volume; without the volume match
(``match_volume=False``: radii 0.40-1.67 mm, all inscribed but the tip sphere) the union
falls 25 % short of the target volume.

Outputs: `SeedTemplate` (the fitted clump in the principal-axes body frame with the union's
mass properties from `dem_core.mass_properties`, plus the fit report and the check of its mass
at the given density against the measured 0.1155 g per seed); CSV save/load (x, y, z, r in
the body frame [m]) and a LIGGGHTS ``fix particletemplate/multisphere`` sphere file, so that
another code gets the identical clump.

Size variation: `sample_seed_sizes` draws (L, W, T) per seed from independent normal
distributions with the measured means and variances (data/seed_measurements.toml; variance
read as mm^2), truncated at +-3 SD. `seed_population` builds a few templates (`n_variants`)
from such draws and assigns each body one of them: regenerating a template per body would be
exact but costs ~0.2 s each.

Signatures:

- ``WedgeShape(length, width, thickness, width_exponent=1.0, thickness_exponent=1.5,
  cross_section=2.0)`` [m]; ``.volume``, ``.half_width(x)``, ``.half_thickness(x, y)``,
  ``WedgeShape.from_measurements()`` (the study's means).
- ``fit_template(shape, n_spheres=32, density=None, min_radius=4e-4, grid=None,
  match_volume=True) -> SeedTemplate``; ``density`` defaults to the measured 489 kg/m^3.
- ``SeedTemplate``: ``.template`` (`RigidTemplate`), ``.mass_properties``, ``.fit_error``
  (dict), ``.mass_check`` (dict), ``.summary()``, ``.to_dict()``, ``.to_frame()``,
  ``.to_csv(path)``, ``.to_liggghts(path)``; ``load_template_csv(path, density)``.
- ``sample_seed_sizes(n, rng) -> (n, 3)`` [m]; ``seed_population(n_bodies, n_spheres=32,
  n_variants=8, rng=None) -> (templates, body_template, sizes)``.
"""
from __future__ import annotations

import heapq
import io
import math
from dataclasses import dataclass, field

import numpy as np
from numba import jit, prange

from dem_core.config import JIT, PARALLEL_JIT
from dem_core.mass_properties import MassProperties, rigid_template, union_mass_properties
from dem_core.state import RigidTemplate
from seedcal import atomic
from seedcal.checks import positive
from seedcal.errors import InputError
from seedcal.results import SummaryMixin

__all__ = ["WedgeShape", "SeedTemplate", "fit_template", "load_template_csv",
           "sample_seed_sizes", "seed_population", "measured_seed", "MAX_SPHERES"]

MAX_SPHERES = 64
# Truncation of the size distributions [standard deviations]: keeps every draw positive
# (thickness: 3.34 - 3 x 0.69 = 1.26 mm) and excludes implausible outliers.
SIZE_TRUNCATION_SD = 3.0


def measured_seed() -> dict:
    """The study's seed measurements (data/seed_measurements.toml) in SI units.

    Returns {"mean": (L, W, T) [m], "sd": (3,) [m], "density": [kg/m^3],
    "mass_per_seed": [kg]}. The printed "variance" is read as mm^2 (see the data note).
    """
    from seedcal.data import load_properties
    p = load_properties("seed_measurements")
    keys = ("length", "width", "thickness")
    mean = np.array([p[k]["mean_mm"] for k in keys]) * 1e-3
    sd = np.sqrt(np.array([p[k]["variance_printed"] for k in keys])) * 1e-3
    return {"mean": mean, "sd": sd, "density": float(p["density"]["value_kg_m3"]),
            "mass_per_seed": float(p["thousand_kernel_weight"]["value_g"]) * 1e-3 / 1000.0}


def _gmax(a):
    s = a / (a + 0.5)
    return s**a * math.sqrt(1.0 - s)


@dataclass(frozen=True)
class WedgeShape:
    """The flat-wedge (teardrop) seed solid; profiles in the module docstring.

    Parameters
    ----------
    length, width, thickness : float [m], the extents along x, y, z (tip at x = 0)
    width_exponent : float, a_w (1: straight-sided tip)
    thickness_exponent : float, a_t (> a_w: thickest nearer the broad end)
    cross_section : float, superellipse exponent n of the cross-section (2: ellipse)
    """

    length: float
    width: float
    thickness: float
    width_exponent: float = 1.0
    thickness_exponent: float = 1.5
    cross_section: float = 2.0

    def __post_init__(self):
        for name in ("length", "width", "thickness", "width_exponent", "thickness_exponent",
                     "cross_section"):
            object.__setattr__(self, name, positive(getattr(self, name), name))
        if not self.length >= self.width >= self.thickness:
            raise InputError(f"shape: expected length >= width >= thickness, got "
                             f"{self.length:g}, {self.width:g}, {self.thickness:g} m")
        if self.cross_section < 1:
            raise InputError(f"cross_section: must be >= 1 (convex), got {self.cross_section}")

    @classmethod
    def from_measurements(cls, **kw) -> "WedgeShape":
        """The study's mean seed: 20.19 x 6.94 x 3.34 mm (data/seed_measurements.toml)."""
        L, W, T = measured_seed()["mean"]
        return cls(L, W, T, **kw)

    def half_width(self, x):
        """h(x) [m] for x in [0, length] (0 outside)."""
        s = np.clip(np.asarray(x, dtype=np.float64) / self.length, 0.0, 1.0)
        a = self.width_exponent
        return 0.5 * self.width * s**a * np.sqrt(1.0 - s) / _gmax(a)

    def half_thickness(self, x, y=0.0):
        """tau(x, y) [m]: the solid spans |z| <= tau (0 outside the outline)."""
        x = np.asarray(x, dtype=np.float64)
        s = np.clip(x / self.length, 0.0, 1.0)
        a = self.thickness_exponent
        t = 0.5 * self.thickness * s**a * np.sqrt(1.0 - s) / _gmax(a)
        h = self.half_width(x)
        n = self.cross_section
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.where(h > 0, np.abs(np.asarray(y, dtype=np.float64)) / h, 2.0)
        return np.where(u < 1.0, t * np.clip(1.0 - u**n, 0.0, None) ** (1.0 / n), 0.0)

    @property
    def volume(self) -> float:
        """Closed-form volume [m^3] (module docstring)."""
        aw, at, n = self.width_exponent, self.thickness_exponent, self.cross_section
        area = 4.0 * math.gamma(1 + 1 / n) ** 2 / math.gamma(1 + 2 / n)
        beta = math.gamma(aw + at + 1) * math.gamma(2) / math.gamma(aw + at + 3)
        return (self.length * 0.25 * self.width * self.thickness * area * beta
                / (_gmax(aw) * _gmax(at)))

    def to_dict(self) -> dict:
        return {"length_m": self.length, "width_m": self.width, "thickness_m": self.thickness,
                "width_exponent": self.width_exponent,
                "thickness_exponent": self.thickness_exponent,
                "cross_section": self.cross_section, "volume_m3": self.volume}


# ----------------------------------------------------------------------------- fit kernels

@jit(**PARALLEL_JIT)
def _inscribed_radii(cx, cy, gx, gy, tau, reach):
    """Distance from each mid-plane candidate (cx, cy, 0) to the surface samples (x, y, tau)."""
    n = cx.shape[0]
    out = np.empty(n)
    g = gx[1] - gx[0]
    w = int(reach / g) + 2
    for k in prange(n):
        ix0 = int((cx[k] - gx[0]) / g)
        iy0 = int((cy[k] - gy[0]) / g)
        best = np.inf
        for ix in range(max(ix0 - w, 0), min(ix0 + w + 1, gx.shape[0])):
            dx = gx[ix] - cx[k]
            for iy in range(max(iy0 - w, 0), min(iy0 + w + 1, gy.shape[0])):
                dy = gy[iy] - cy[k]
                d2 = dx * dx + dy * dy + tau[ix, iy] * tau[ix, iy]
                if d2 < best:
                    best = d2
        out[k] = np.sqrt(best)
    return out


@jit(**JIT)
def _gain(x, y, r, mirror, gx, gy, cover, tau):
    """Volume added to the union by a sphere (and its mirror image in y) of radius r at z=0."""
    g = gx[1] - gx[0]
    ix0 = max(int((x - r - gx[0]) / g), 0)
    ix1 = min(int((x + r - gx[0]) / g) + 2, gx.shape[0])
    ylo = -abs(y) - r if mirror else y - r
    yhi = abs(y) + r if mirror else y + r
    iy0 = max(int((ylo - gy[0]) / g), 0)
    iy1 = min(int((yhi - gy[0]) / g) + 2, gy.shape[0])
    total = 0.0
    for ix in range(ix0, ix1):
        dx = gx[ix] - x
        for iy in range(iy0, iy1):
            dy = gy[iy] - y
            c2 = r * r - dx * dx - dy * dy
            if mirror:
                dy2 = gy[iy] + y
                c2 = max(c2, r * r - dx * dx - dy2 * dy2)
            if c2 > 0.0:
                c = min(np.sqrt(c2), tau[ix, iy])
                if c > cover[ix, iy]:
                    total += c - cover[ix, iy]
    return 2.0 * g * g * total


@jit(**PARALLEL_JIT)
def _gains(cx, cy, cr, mirror, gx, gy, cover, tau):
    out = np.empty(cx.shape[0])
    for k in prange(cx.shape[0]):
        out[k] = _gain(cx[k], cy[k], cr[k], mirror[k], gx, gy, cover, tau)
    return out


@jit(**JIT)
def _add_cover(x, y, r, gx, gy, cover):
    g = gx[1] - gx[0]
    for ix in range(max(int((x - r - gx[0]) / g), 0),
                    min(int((x + r - gx[0]) / g) + 2, gx.shape[0])):
        dx = gx[ix] - x
        for iy in range(max(int((y - r - gy[0]) / g), 0),
                        min(int((y + r - gy[0]) / g) + 2, gy.shape[0])):
            dy = gy[iy] - y
            c2 = r * r - dx * dx - dy * dy
            if c2 > 0.0:
                c = np.sqrt(c2)
                if c > cover[ix, iy]:
                    cover[ix, iy] = c


@jit(**PARALLEL_JIT)
def _union_half_height(xs, ys, rs, gx, gy):
    """c(x, y): half-height of the union of mid-plane spheres over each column."""
    out = np.zeros((gx.shape[0], gy.shape[0]))
    for ix in prange(gx.shape[0]):
        for iy in range(gy.shape[0]):
            best = 0.0
            for s in range(xs.shape[0]):
                dx = gx[ix] - xs[s]
                dy = gy[iy] - ys[s]
                c2 = rs[s] * rs[s] - dx * dx - dy * dy
                if c2 > best:
                    best = c2
            out[ix, iy] = np.sqrt(best)
    return out


# ----------------------------------------------------------------------------- results

@dataclass(frozen=True)
class SeedTemplate(SummaryMixin):
    """A fitted seed clump: body-frame template, mass properties, fit error and mass check."""

    shape: WedgeShape
    template: RigidTemplate
    mass_properties: MassProperties
    fit_error: dict
    mass_check: dict
    settings: dict = field(default_factory=dict)

    @property
    def n_spheres(self) -> int:
        return self.template.n_spheres

    def to_dict(self) -> dict:
        return {"shape": self.shape.to_dict(), "n_spheres": self.n_spheres,
                "settings": self.settings, "fit_error": self.fit_error,
                "mass_check": self.mass_check,
                "mass_properties": self.mass_properties.to_dict(),
                "template": self.template.to_dict()}

    def to_frame(self):
        """Spheres as a DataFrame: x, y, z, r in the body frame [m]."""
        import pandas as pd
        t = self.template
        return pd.DataFrame({"x": t.sphere_local[:, 0], "y": t.sphere_local[:, 1],
                             "z": t.sphere_local[:, 2], "r": t.sphere_radius})

    def summary(self) -> str:
        s, f, m = self.shape, self.fit_error, self.mass_check
        r = self.template.sphere_radius
        lines = [f"Seed template: {self.n_spheres} spheres, radii {r.min() * 1e3:.3f}"
                 f"-{r.max() * 1e3:.3f} mm",
                 f"  target      L x W x T = {s.length * 1e3:.2f} x {s.width * 1e3:.2f} x "
                 f"{s.thickness * 1e3:.2f} mm, volume {s.volume * 1e9:.1f} mm^3",
                 f"  template    {f['length_m'] * 1e3:.2f} x {f['width_m'] * 1e3:.2f} x "
                 f"{f['thickness_m'] * 1e3:.2f} mm, volume {f['volume_m3'] * 1e9:.1f} mm^3",
                 f"  fit error   volume {f['volume_rel_error']:+.2%}, symmetric difference "
                 f"{f['symmetric_difference_rel']:.1%} of the target volume, extents "
                 f"{f['length_rel_error']:+.1%} / {f['width_rel_error']:+.1%} / "
                 f"{f['thickness_rel_error']:+.1%}",
                 f"  mass        {m['template_mass_kg'] * 1e3:.4f} g at "
                 f"{m['density_kg_m3']:g} kg/m^3 vs measured {m['measured_mass_kg'] * 1e3:.4f}"
                 f" g ({m['ratio'] - 1:+.1%}); the measured mass needs "
                 f"{m['density_for_measured_mass_kg_m3']:.0f} kg/m^3 with this volume"]
        return "\n".join(lines)

    def _repr_html_(self):
        return "<pre>" + self.summary() + "</pre>"

    def to_csv(self, path) -> None:
        """Write x, y, z, r (body frame, principal axes, origin at the centre of mass) [m]."""
        write_template_csv(self.template, path, comment=self.summary())

    def to_liggghts(self, path, multisphere_type: int = 1) -> str:
        """Write a LIGGGHTS sphere file ("x y z r" per line, [m]); returns the matching
        ``fix particletemplate/multisphere`` arguments after the seed and density keywords
        (``nspheres ... ntry ... spheres file PATH scale 1.0 type MT mass M inertia_tensor
        Ixx Ixy Ixz Iyy Iyz Izz``, keyword order as in the LIGGGHTS-PUBLIC 3.8 documentation of
        that fix), with this template's union mass and principal inertia, so that LIGGGHTS
        does not re-estimate them by Monte Carlo."""
        t = self.template
        buf = io.StringIO()
        for (x, y, z), r in zip(t.sphere_local.tolist(), t.sphere_radius.tolist()):
            buf.write(f"{x!r} {y!r} {z!r} {r!r}\n")  # repr: shortest exact round trip
        atomic.write_text(path, buf.getvalue())
        i = t.inertia.tolist()
        return (f"nspheres {t.n_spheres} ntry 1000000 spheres file {path} scale 1.0 "
                f"type {int(multisphere_type)} mass {t.mass!r} "
                f"inertia_tensor {i[0]!r} 0 0 {i[1]!r} 0 {i[2]!r}")


def write_template_csv(template: RigidTemplate, path, comment: str = "") -> None:
    """CSV with a '#' comment header, then columns x, y, z, r [m] (body frame)."""
    if not isinstance(template, RigidTemplate):
        raise InputError("template: expected a RigidTemplate")
    buf = io.StringIO()
    buf.write("# seedcal multi-sphere template; body frame = principal axes, origin at the "
              "centre of mass; units m\n")
    buf.write(f"# mass_kg={template.mass!r} "
              f"inertia_kg_m2={' '.join(map(repr, template.inertia.tolist()))}\n")
    for line in comment.splitlines():
        buf.write(f"# {line}\n")
    buf.write("x,y,z,r\n")
    for (x, y, z), r in zip(template.sphere_local.tolist(), template.sphere_radius.tolist()):
        buf.write(f"{x!r},{y!r},{z!r},{r!r}\n")  # repr: shortest exact round trip
    atomic.write_text(path, buf.getvalue())


def load_template_csv(path, density, name: str = "") -> RigidTemplate:
    """Read x, y, z, r [m] from a CSV; mass properties recomputed for the union at `density`.

    The spheres are moved to their own principal frame (a no-op, to quadrature accuracy, for
    a file written by `SeedTemplate.to_csv`).
    """
    import pandas as pd
    try:
        df = pd.read_csv(path, comment="#")
    except FileNotFoundError:
        raise InputError(f"{path}: file not found") from None
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as e:
        raise InputError(f"{path}: not a readable CSV ({str(e).splitlines()[0]})") from None
    missing = [c for c in "xyzr" if c not in df.columns]
    if missing:
        raise InputError(f"{path}: missing column(s) {', '.join(missing)}; expected x, y, z, r")
    vals = df[list("xyzr")].apply(pd.to_numeric, errors="coerce").to_numpy(dtype=np.float64)
    bad = np.argwhere(~np.isfinite(vals))
    if bad.size:
        row, col = bad[0]
        raise InputError(f"{path}, row {row + 1}, column '{'xyzr'[col]}': not a finite number")
    if np.any(vals[:, 3] <= 0):
        raise InputError(f"{path}, row {int(np.argmax(vals[:, 3] <= 0)) + 1}, column 'r': "
                         "radius must be > 0")
    if not 1 <= len(vals) <= MAX_SPHERES:
        raise InputError(f"{path}: {len(vals)} spheres; expected 1..{MAX_SPHERES}")
    return rigid_template(vals[:, :3], vals[:, 3], density, name or str(path))


# ----------------------------------------------------------------------------- the fit

def fit_template(shape: WedgeShape, n_spheres: int = 32, density: float | None = None,
                 min_radius: float = 4e-4, grid: float | None = None,
                 match_volume: bool = True) -> SeedTemplate:
    """Fit `n_spheres` spheres to `shape` (algorithm in the module docstring).

    Parameters
    ----------
    shape : WedgeShape
    n_spheres : int, 1..64 (the study: 32)
    density : float [kg/m^3], default the measured 489 kg/m^3
    min_radius : float [m], smallest sphere (the study: 0.4 mm); capped at T/2
    grid : float [m], column grid edge; default thickness / 60
    match_volume : bool, grow all radii by one margin so the union's volume equals the target's
    """
    if not isinstance(shape, WedgeShape):
        raise InputError("shape: expected a WedgeShape")
    if isinstance(n_spheres, bool) or not isinstance(n_spheres, (int, np.integer)):
        raise InputError(f"n_spheres: expected an integer 1..{MAX_SPHERES}, got {n_spheres!r}")
    n_spheres = int(n_spheres)
    if not 1 <= n_spheres <= MAX_SPHERES:
        raise InputError(f"n_spheres: must be 1..{MAX_SPHERES}, got {n_spheres}")
    meas = measured_seed()
    density = meas["density"] if density is None else positive(density, "density")
    min_radius = min(positive(min_radius, "min_radius"), 0.5 * shape.thickness)
    g = shape.thickness / 60.0 if grid is None else positive(grid, "grid")
    L, W, T = shape.length, shape.width, shape.thickness
    if g > T / 10:
        raise InputError(f"grid: {g:g} m is too coarse for a {T:g} m thickness (max T/10)")

    # column grid over the outline plus a margin for the volume-matching growth
    # (the pad is at least the radius of n equal spheres of the target volume: the growth
    # needed by a few large spheres can be that large)
    pad = max(0.25 * T, (3.0 * shape.volume / (4.0 * math.pi * n_spheres)) ** (1.0 / 3.0))
    gx = np.arange(-pad + 0.5 * g, L + pad, g)
    ny = int(math.ceil((0.5 * W + pad) / g))
    gy = (np.arange(-ny, ny) + 0.5) * g
    tau = np.ascontiguousarray(shape.half_thickness(gx[:, None], gy[None, :]))

    # candidates on a mid-plane grid (2 columns), y >= 0 (y > 0 are mirrored pairs)
    cg = 2.0 * g
    cx_all = np.arange(0.5 * cg, L, cg)
    cy_all = np.arange(0.0, 0.5 * W, cg)
    cx, cy = (a.ravel() for a in np.meshgrid(cx_all, cy_all, indexing="ij"))
    inside = shape.half_thickness(cx, cy) > 0
    cx, cy = np.ascontiguousarray(cx[inside]), np.ascontiguousarray(cy[inside])
    cr = _inscribed_radii(cx, cy, gx, gy, tau, 0.5 * T + 2 * g)
    ok = cr >= min_radius
    cx, cy, cr = cx[ok], cy[ok], cr[ok]
    mirror = cy > 0.5 * g
    cy = np.where(mirror, cy, 0.0)
    if cx.size == 0:
        raise InputError(f"min_radius: {min_radius:g} m fits nowhere in the shape")

    cover = np.zeros_like(tau)
    xs, ys, rs = [], [], []

    def place(x, y, r):
        xs.append(x)
        ys.append(y)
        rs.append(r)
        _add_cover(x, y, r, gx, gy, cover)

    if n_spheres >= 4:  # a tip sphere keeps the length (module docstring, step 2)
        place(min_radius, 0.0, min_radius)
    # lazy greedy: gains only fall as the cover grows (submodular), so a popped candidate
    # whose recomputed gain still tops the heap is the true best
    count = np.where(mirror, 2, 1)
    gains = _gains(cx, cy, cr, mirror, gx, gy, cover, tau) / count
    heap = [(-gains[k], k) for k in range(cx.size)]
    heapq.heapify(heap)
    while len(xs) < n_spheres and heap:
        _, k = heapq.heappop(heap)
        if mirror[k] and len(xs) + 2 > n_spheres:
            continue  # one sphere left: only on-axis candidates
        gk = _gain(cx[k], cy[k], cr[k], mirror[k], gx, gy, cover, tau) / count[k]
        if heap and gk < -heap[0][0]:
            heapq.heappush(heap, (-gk, k))
            continue
        place(cx[k], cy[k], cr[k])
        if mirror[k]:
            place(cx[k], -cy[k], cr[k])
    if len(xs) < n_spheres:
        raise InputError(f"n_spheres: only {len(xs)} spheres of radius >= {min_radius:g} m "
                         "fit this shape")
    xs, ys, rs = np.array(xs), np.array(ys), np.array(rs)

    target_v = shape.volume
    cell = g * g

    def union_volume(delta):
        c = _union_half_height(xs, ys, rs + delta, gx, gy)
        return 2.0 * cell * c.sum(), c

    delta = 0.0
    if match_volume:
        lo, hi = 0.0, pad
        if union_volume(hi)[0] < target_v:
            raise InputError("n_spheres: too few spheres to reach the target volume")
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            if union_volume(mid)[0] < target_v:
                lo = mid
            else:
                hi = mid
        delta = 0.5 * (lo + hi)
    radii = rs + delta
    vol_grid, c = union_volume(delta)
    sym_diff = 2.0 * cell * np.abs(c - tau).sum()
    centres = np.column_stack([xs, ys, np.zeros_like(xs)])
    mp = union_mass_properties(centres, radii, density)
    tpl = rigid_template(centres, radii, density, f"seed-{n_spheres}")
    ext_lo = (centres - radii[:, None]).min(0)
    ext_hi = (centres + radii[:, None]).max(0)
    ext = ext_hi - ext_lo
    fit = {"volume_m3": mp.volume, "target_volume_m3": target_v,
           "volume_rel_error": mp.volume / target_v - 1.0,
           "symmetric_difference_rel": sym_diff / target_v,
           "length_m": ext[0], "width_m": ext[1], "thickness_m": ext[2],
           "length_rel_error": ext[0] / L - 1.0, "width_rel_error": ext[1] / W - 1.0,
           "thickness_rel_error": ext[2] / T - 1.0,
           "radius_min_m": float(radii.min()), "radius_max_m": float(radii.max()),
           "volume_margin_m": delta, "quadrature_convergence": mp.convergence}
    mcheck = {"density_kg_m3": density, "template_mass_kg": mp.mass,
              "measured_mass_kg": meas["mass_per_seed"],
              "ratio": mp.mass / meas["mass_per_seed"],
              "density_for_measured_mass_kg_m3": meas["mass_per_seed"] / mp.volume,
              "source": f"data/seed_measurements.toml: thousand-kernel weight "
                        f"{meas['mass_per_seed'] * 1e6:g} g"}
    fit = {k: float(v) for k, v in fit.items()}
    mcheck = {k: (v if isinstance(v, str) else float(v)) for k, v in mcheck.items()}
    settings = {"n_spheres": n_spheres, "min_radius_m": min_radius, "grid_m": g,
                "match_volume": bool(match_volume)}
    return SeedTemplate(shape, tpl, mp, fit, mcheck, settings)


# ----------------------------------------------------------------------------- sizes

def sample_seed_sizes(n: int, rng) -> np.ndarray:
    """(n, 3) seed (length, width, thickness) [m], independent truncated normals.

    Means and variances from data/seed_measurements.toml (variance read as mm^2), truncated
    at +-3 SD; the thickness is capped at the width and the width at the length (a draw that
    breaks length >= width >= thickness is clipped, which at 3 SD never binds for L > W but
    can for W vs T only beyond 4 SD).
    """
    from scipy.stats import truncnorm
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise InputError(f"n: expected a non-negative integer, got {n!r}")
    rng = np.random.default_rng(rng)
    m = measured_seed()
    k = SIZE_TRUNCATION_SD
    out = np.empty((int(n), 3))
    for d in range(3):
        out[:, d] = truncnorm.rvs(-k, k, loc=m["mean"][d], scale=m["sd"][d], size=int(n),
                                  random_state=rng)
    out[:, 2] = np.minimum(out[:, 2], out[:, 1])
    out[:, 1] = np.minimum(out[:, 1], out[:, 0])
    return out


def seed_population(n_bodies: int, n_spheres: int = 32, n_variants: int = 8, rng=None,
                    **fit_kw):
    """Templates for a polydisperse seed population.

    Draws `n_variants` sizes with `sample_seed_sizes`, fits one template each, and assigns
    every body one of them at random. Returns (templates: list[SeedTemplate],
    body_template: (n_bodies,) int32, sizes: (n_variants, 3) [m]); pass
    ``[t.template for t in templates]`` and ``body_template`` to `dem_core.state.build_state`.
    """
    if isinstance(n_bodies, bool) or not isinstance(n_bodies, (int, np.integer)) \
            or n_bodies < 0:
        raise InputError(f"n_bodies: expected a non-negative integer, got {n_bodies!r}")
    if isinstance(n_variants, bool) or not isinstance(n_variants, (int, np.integer)) \
            or n_variants < 1:
        raise InputError(f"n_variants: expected a positive integer, got {n_variants!r}")
    rng = np.random.default_rng(rng)
    sizes = sample_seed_sizes(int(n_variants), rng)
    templates = [fit_template(WedgeShape(*s), n_spheres, **fit_kw) for s in sizes]
    body_template = rng.integers(0, int(n_variants), size=int(n_bodies)).astype(np.int32)
    return templates, body_template, sizes
