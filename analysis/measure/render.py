"""Simulated drums drawn as the study's camera saw the physical one (issue 8).

The study filmed its drum from the front, "the center of the camera's field of view aligned with
the center of the drum at a distance of 450 mm" (section 2.3), through the secured (transparent)
drum cover. `render_drum` draws particle frames (sphere centres and radii, e.g. a
`dem_core.dumps` CSV) in that view, so that a simulated run and a filmed one go through one
pipeline: `analysis.measure` finds the drum circle, segments the bed and fits the free surface
on both.

Camera (pinhole, on the drum axis, looking along -axis at the front cap): a point at
cross-section coordinates (h, u) (`dem_core.angle.cross_section`: h = x, u = y for the drum
convention of `dem_core.drum`) and axial position a is at depth d = a_camera - a, with
a_camera = a_front + `camera_distance`; it lands on pixel column cx + f h / d and row
cy - f u / d (rows grow downwards; pixel centres at integer coordinates), a sphere of radius r
as a disk of radius f r / d (the exact off-axis outline is an ellipse; at 450 mm and a
75 mm drum radius its axes differ by under 3 %, and the surface line is drawn by the disks'
tops, whose heights this keeps). ``perspective=False`` draws the orthographic view
(f / d fixed at the front cap's scale). The focal length f is chosen so that the front rim's
inner circle (radius R at a_front) has `radius_px` pixels.

What the camera sees through a transparent cap is the silhouette of the whole bed: a particle
deep in the drum shows wherever nothing nearer covers it, so the visible free surface is the
highest of all depths. The simulation estimator sees only the slab it is given
(`dem_core.angle.dynamic_angle(..., slab=...)`); render the same `slab` to compare the two.
Spheres are painted far to near (painter's algorithm), each shaded like a matt ball lit from
the camera, on the drum's back plate (``background_rgb``), inside the front rim
(``rim_rgb``), on ``outside_rgb``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from seedcal.atomic import atomic_path
from seedcal import checks
from seedcal.errors import InputError
from seedcal.results import SummaryMixin

__all__ = ["STUDY_CAMERA_DISTANCE_M", "RenderedDrum", "render_drum", "render_frames"]

# Section 2.3 of the study: camera 450 mm from the drum, aligned with its centre.
STUDY_CAMERA_DISTANCE_M = 0.450

_SEED_RGB = (0.30, 0.26, 0.22)       # dark seed hull
_BACKGROUND_RGB = (0.78, 0.80, 0.82)  # brushed 304 steel back plate
_RIM_RGB = (0.12, 0.12, 0.14)        # front flange
_OUTSIDE_RGB = (0.50, 0.46, 0.40)    # the bench behind


def _rgb(value, name):
    try:
        c = np.asarray(value, dtype=float).reshape(3)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected three numbers in [0, 1], got {value!r}") from None
    if not (np.all(np.isfinite(c)) and np.all(c >= 0) and np.all(c <= 1)):
        raise InputError(f"{name}: expected three numbers in [0, 1], got {value!r}")
    return c


@dataclass(frozen=True, eq=False)
class RenderedDrum(SummaryMixin):
    """A rendered front view of a drum.

    Attributes
    ----------
    image : (H, W, 3) uint8 array
        RGB picture.
    circle : (cx, cy, radius) [px]
        The front rim's inner circle (pixel centres at integer coordinates, rows downwards):
        pass it to `analysis.measure` as ``circle=`` or let it be detected.
    px_per_m : float
        Image scale at the front cap [px/m].
    camera_distance_m : float [m]; perspective : bool
    slab : (a_min, a_max) or None
        Axial slab drawn [m] (None: every sphere).
    n_drawn : int
        Spheres drawn.
    notes : tuple of str
    """

    image: np.ndarray
    circle: tuple
    px_per_m: float
    camera_distance_m: float
    perspective: bool
    slab: tuple | None
    n_drawn: int
    notes: tuple = field(default=())

    def to_dict(self) -> dict:
        return {"width_px": int(self.image.shape[1]), "height_px": int(self.image.shape[0]),
                "circle_px": [float(v) for v in self.circle], "px_per_m": self.px_per_m,
                "camera_distance_m": self.camera_distance_m, "perspective": self.perspective,
                "slab_m": None if self.slab is None else list(self.slab), "n_drawn": self.n_drawn,
                "notes": list(self.notes)}

    def summary(self) -> str:
        cx, cy, r = self.circle
        view = "perspective" if self.perspective else "orthographic"
        slab = "every sphere" if self.slab is None else f"slab {self.slab[0]:.4g}..{self.slab[1]:.4g} m"
        lines = [f"Rendered drum {self.image.shape[1]} x {self.image.shape[0]} px, {view}, camera "
                 f"{1e3 * self.camera_distance_m:.0f} mm, {self.n_drawn} spheres ({slab})",
                 f"  drum circle ({cx:.1f}, {cy:.1f}) r {r:.1f} px, {self.px_per_m / 1e3:.3f} px/mm at the front cap"]
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)

    def save(self, path) -> Path:
        """Write the picture as PNG, atomically."""
        import imageio.v3 as iio

        with atomic_path(path) as tmp:
            iio.imwrite(tmp, self.image, extension=".png")
        return Path(path)


def render_drum(positions, radii, drum_radius, *, slab=None, front=None, size=320, radius_px=None,
                camera_distance=STUDY_CAMERA_DISTANCE_M, perspective=True, axis="z", up="y",
                centre=(0.0, 0.0, 0.0), rim_width=0.08, seed_rgb=_SEED_RGB, background_rgb=_BACKGROUND_RGB,
                rim_rgb=_RIM_RGB, outside_rgb=_OUTSIDE_RGB, body=None) -> RenderedDrum:
    """Draw a particle frame in the study's front view.

    Parameters
    ----------
    positions : (n, 3) array
        Sphere centres [m].
    radii : (n,) array or float
        Sphere radii [m].
    drum_radius : float
        Inner drum radius [m].
    slab : (a_min, a_max), optional
        Draw only spheres whose centres lie in this axial range [m, relative to `centre`].
    front : float, optional
        Axial position of the front cap [m, relative to `centre`]; default the largest sphere
        extent (for `dem_core.drum` pass ``drum.length``).
    size : int or (width, height)
        Picture size [px].
    radius_px : float, optional
        Radius of the front rim's inner circle [px]; default 42 % of the smaller side.
    camera_distance : float
        Camera to front cap [m] (the study: 0.450).
    perspective : bool
        Pinhole view (True) or orthographic (False).
    axis, up, centre
        Drum axis, direction against gravity, a point on the axis (`dem_core.angle.cross_section`).
    rim_width : float
        Width of the drawn front rim, as a fraction of `radius_px`.
    seed_rgb, background_rgb, rim_rgb, outside_rgb : three floats in [0, 1]
        Colours of the spheres, the back plate, the rim and the surroundings.
    body : (n,) int array, optional
        Body (clump) of each sphere: each body gets its own shade (+-12 %), so seeds stand apart.
    """
    from dem_core.angle import cross_section, slab_range

    p = checks.points(positions)
    r = checks.radii(radii, p.shape[0])
    R = checks.positive(drum_radius, "drum_radius")
    D = checks.positive(camera_distance, "camera_distance")
    if isinstance(size, (int, np.integer)):
        width = height = int(size)
    else:
        try:
            width, height = (int(v) for v in size)
        except (TypeError, ValueError):
            raise InputError(f"size: expected an int or (width, height) [px], got {size!r}") from None
    if width < 16 or height < 16:
        raise InputError(f"size: {width} x {height} px is too small (need at least 16 x 16)")
    rpx = 0.42 * min(width, height) if radius_px is None else checks.positive(radius_px, "radius_px")
    rim = float(rim_width)
    if not (math.isfinite(rim) and rim >= 0):
        raise InputError(f"rim_width: {rim_width!r} must be >= 0")
    cols = {k: _rgb(v, k) for k, v in (("seed_rgb", seed_rgb), ("background_rgb", background_rgb),
                                        ("rim_rgb", rim_rgb), ("outside_rgb", outside_rgb))}
    h, u, a = cross_section(p, axis=axis, up=up, centre=centre)
    notes = []
    if slab is not None:
        a0, a1 = slab = slab_range(slab)
        keep = (a >= a0) & (a <= a1)
    else:
        keep = np.ones(h.size, dtype=bool)
    a_front = float(np.max(a + r)) if front is None else float(front)
    if not math.isfinite(a_front):
        raise InputError(f"front: {front!r} is not a finite axial position [m]")
    if np.any(a[keep] > a_front + 1e-12):  # (overlapping the cap, as DEM contacts do, is fine)
        raise InputError(f"front: sphere centres lie beyond the front cap at {a_front:g} m (in front of the camera's cover)")
    a_cam = a_front + D
    f = rpx * D / R  # focal length [px]: the front rim's inner circle has rpx pixels
    cx, cy = 0.5 * (width - 1), 0.5 * (height - 1)

    yy, xx = np.mgrid[0:height, 0:width].astype(float)
    dist = np.hypot(xx - cx, yy - cy)
    img = np.empty((height, width, 3))
    img[:] = cols["outside_rgb"]
    img[dist <= rpx * (1.0 + rim)] = cols["rim_rgb"]
    inside = dist <= rpx
    img[inside] = cols["background_rgb"]

    idx = np.flatnonzero(keep)
    idx = idx[np.argsort(a[idx], kind="stable")]  # far (low axial position) first, near last
    depth = a_cam - a[idx]
    scale = f / depth if perspective else np.full(idx.size, f / D)
    px, py, pr = cx + scale * h[idx], cy - scale * u[idx], scale * r[idx]
    if body is not None:
        b = np.asarray(body)
        if b.shape != (p.shape[0],):
            raise InputError(f"body: expected {p.shape[0]} values, got shape {b.shape}")
        shade = 1.0 + 0.12 * np.sin(2.399963 * b[idx].astype(float))  # golden-angle steps: neighbours differ
    else:
        shade = np.ones(idx.size)
    seed = cols["seed_rgb"]
    for k in range(idx.size):
        x0, x1 = max(int(math.floor(px[k] - pr[k])), 0), min(int(math.ceil(px[k] + pr[k])), width - 1)
        y0, y1 = max(int(math.floor(py[k] - pr[k])), 0), min(int(math.ceil(py[k] + pr[k])), height - 1)
        if x1 < x0 or y1 < y0:
            continue
        dx = xx[y0:y1 + 1, x0:x1 + 1] - px[k]
        dy = yy[y0:y1 + 1, x0:x1 + 1] - py[k]
        q = (dx * dx + dy * dy) / (pr[k] * pr[k])
        disk = (q <= 1.0) & inside[y0:y1 + 1, x0:x1 + 1]
        # matt ball lit from the camera: brightness grows with the cosine of the surface normal
        lum = (0.55 + 0.45 * np.sqrt(np.clip(1.0 - q, 0.0, 1.0))) * shade[k]
        img[y0:y1 + 1, x0:x1 + 1][disk] = np.clip(lum[disk, None] * seed, 0.0, 1.0)
    if idx.size == 0:
        notes.append("no spheres drawn (empty drum or slab)")
    image = np.ascontiguousarray(np.round(255.0 * img).astype(np.uint8))
    return RenderedDrum(image=image, circle=(cx, cy, rpx), px_per_m=f / D, camera_distance_m=D,
                        perspective=bool(perspective), slab=slab, n_drawn=int(idx.size), notes=tuple(notes))


def render_frames(frames, drum_radius, *, out_dir=None, stem="frame", **kw) -> list:
    """Render a sequence of `dem_core.dumps.ParticleFrame` (bodies shaded apart when known).

    With `out_dir`, each picture is written there as ``{stem}_{k:06d}.png`` (atomically).
    Returns the list of `RenderedDrum`. Keyword arguments go to `render_drum`.
    """
    out = []
    folder = None if out_dir is None else Path(out_dir)
    if folder is not None and not folder.is_dir():
        raise InputError(f"{folder}: output folder does not exist")
    body = kw.pop("body", None)
    for k, fr in enumerate(frames):
        res = render_drum(fr.positions, fr.radii, drum_radius, body=fr.body if body is None else body, **kw)
        if folder is not None:
            res.save(folder / f"{stem}_{k:06d}.png")
        out.append(res)
    return out
