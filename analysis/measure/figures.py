"""Pictures of a measurement: the overlay of one frame and the angle series. Part of
`analysis.measure` (its docstring describes the pipeline)."""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from analysis.measure.media import _as_rgb
from seedcal.errors import InputError
from seedcal.atomic import atomic_path

if TYPE_CHECKING:
    from analysis.measure.frame import FrameAngle
    from analysis.measure.series import MeasureResult


# pictures for people: overlays and the time plot
def write_overlay(path, image, frame: FrameAngle):
    """Write a PNG of the picture with the drum circle, the bed outline, the surface points,
    the fitted line (dashed over the chord, thick over the fitted central part) and the angle,
    so that a person can check every number. `frame.bed.mask` must be present."""
    from matplotlib.figure import Figure  # no pyplot: no backend switched, nothing left open
    from matplotlib.patches import Circle, Rectangle
    from skimage.measure import find_contours

    img = _as_rgb(image, str(path))
    if frame.bed.mask is None:
        raise InputError("write_overlay: the frame carries no bed mask (measure it with keep_mask=True)")
    H, W = img.shape[:2]
    dx, dy = (0, 0) if frame.roi is None else frame.roi[:2]
    fig = Figure(figsize=(W / 100.0, H / 100.0), dpi=100)
    ax = fig.add_axes([0, 0, 1, 1])
    ax.imshow(img, interpolation="nearest")
    ax.set_xlim(-0.5, W - 0.5)
    ax.set_ylim(H - 0.5, -0.5)
    ax.axis("off")
    c = frame.circle
    lw = max(1.0, W / 400.0)
    ax.add_patch(Circle((c.cx, c.cy), c.radius, fill=False, color="cyan", lw=lw))
    if frame.roi is not None:
        ax.add_patch(Rectangle((dx - 0.5, dy - 0.5), frame.roi[2], frame.roi[3], fill=False, color="white", lw=lw, ls=":"))
    for cont in find_contours(frame.bed.mask.astype(float), 0.5):
        ax.plot(cont[:, 1] + dx, cont[:, 0] + dy, color="yellow", lw=0.8 * lw)
    prof, f = frame.profile, frame.fit
    ok = prof.valid
    ax.plot(c.cx + prof.h[ok & f.used], c.cy - prof.height[ok & f.used], ".", color="lime", ms=1.5 * lw)
    h1, u1, h2, u2 = f.chord
    ax.plot([c.cx + h1, c.cx + h2], [c.cy - u1, c.cy - u2], "--", color="red", lw=lw)
    lo, hi = f.fit_range
    ax.plot([c.cx + lo, c.cx + hi], [c.cy - (f.slope * lo + f.intercept), c.cy - (f.slope * hi + f.intercept)],
            "-", color="red", lw=2.5 * lw)
    ax.text(0.02 * W, 0.06 * H, f"{frame.angle_deg:.2f} deg (s.e. {frame.angle_stderr_deg:.2f})\n"
            f"{Path(frame.source).name} frame {frame.frame}", color="white", fontsize=max(6, W / 45),
            va="top", bbox=dict(facecolor="black", alpha=0.6, lw=0))
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=100)
    return Path(path)


def plot_angle_series(result: MeasureResult, path=None, ax=None):
    """Angle against time (the study's Figures 5-6): every measured frame, the steady part
    shaded, the steady mean, the maxima before collapse marked, the reported angle. Returns the
    Axes; with `path` also writes a PNG (atomically)."""
    t, a = result.times, result.angles_deg
    own = ax is None
    if own and path is not None:  # a file only: a bare Figure, no backend switched
        from matplotlib.figure import Figure
        ax = Figure(figsize=(7, 3.5)).subplots()
    elif own:  # on screen: the user's pyplot backend
        import matplotlib.pyplot as plt
        _, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(t, a, ".-", lw=0.8, ms=3, color="tab:blue", label="angle per frame")
    s = result.series
    if s is not None:
        t0 = t[s.steady_index]
        ax.axvspan(t0, t[-1], color="0.9", zorder=0, label="steady part")
        ax.axhline(s.angle_mean_deg, color="tab:green", lw=1, label=f"steady mean {s.angle_mean_deg:.2f} deg")
        if s.collapse_times_s:
            ax.plot(s.collapse_times_s, s.collapse_angles_deg, "v", color="tab:red",
                    label=f"max before collapse (mean {s.angle_max_deg:.2f} deg)")
    ax.set_xlabel("time [s]" if result.time_unit == "s" else "frame")
    ax.set_ylabel("dynamic angle [deg]")
    ax.set_title(f"dynamic angle {result.angle_deg:.2f} deg" + (f" ({result.regime})" if result.regime else ""))
    ax.legend(fontsize=7, loc="best")
    if path is not None:
        with atomic_path(path) as tmp:
            ax.figure.savefig(tmp, format="png", dpi=120, bbox_inches="tight")
    return ax
