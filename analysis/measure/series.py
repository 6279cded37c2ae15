"""A series of frames (`measure`): the angles, their statistics and the regime. Part of
`analysis.measure` (its docstring describes the pipeline)."""
from __future__ import annotations

import contextlib
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from analysis.measure.figures import plot_angle_series, write_overlay
from analysis.measure.frame import FrameAngle, _given_circle, _measure
from analysis.measure.media import iter_frames
from analysis.measure.settings import _settings
from seedcal.checks import positive
from seedcal.errors import InputError
from seedcal.results import SummaryMixin
from seedcal.atomic import check_writable

if TYPE_CHECKING:
    from analysis.measure.settings import MeasureSettings


# the series
def regime_from_angles(series, profile_deviations, s_shape=0.03):
    """The flow regime from an angle series alone: ``(regime, reason)`` (module docstring, step 5).

    `series` is a `dem_core.angle_series.AngleSeriesResult` (judged without a regime);
    `profile_deviations` the per-frame S-shape of the surface (`SurfaceFit.profile_deviation`),
    of which the steady frames are used.
    """
    from dem_core.angle_series import SAWTOOTH_ASYMMETRY
    dev = np.asarray(profile_deviations, dtype=float)[series.steady_index:]
    n_col = len(series.collapse_times_s)
    asym = series.collapse_asymmetry
    if n_col >= 2 and asym is not None and asym < SAWTOOTH_ASYMMETRY:
        return "slumping", (f"{n_col} collapses forming a sawtooth (fall/rise duration {asym:.2f} < "
                            f"{SAWTOOTH_ASYMMETRY})")
    med = float(np.median(dev)) if dev.size else 0.0
    if med > s_shape:
        return "cascading", f"no slump sawtooth, S-shaped surface (median deviation {med:.3f} > {s_shape})"
    return "rolling", f"no slump sawtooth, straight surface (median deviation {med:.3f} <= {s_shape})"


@dataclass(frozen=True, eq=False)
class MeasureResult(SummaryMixin):
    """The dynamic angle of a filmed (or photographed) drum, frame by frame and over time.

    Attributes
    ----------
    frames : tuple of FrameAngle
        The measured frames, in order.
    series : dem_core.angle_series.AngleSeriesResult or None
        Steady state, mean, spread, batch-means standard error, maxima before collapse (None
        for one frame).
    regime : str or None; regime_reason : str or None
        From `regime_from_angles`, or as given (reason "given").
    time_unit : "s" or "frame"
        Unit of the series' times (frame numbers when no frame rate is known).
    skipped : tuple of str
        One-line reasons of frames left out (only with ``skip_failed``).
    overlays : tuple of str; plot : str or None
        Files written.
    settings : MeasureSettings
    notes : tuple of str
    froude : float or None
        omega^2 R / g of the drum when its speed and diameter are given (else None).
    """

    frames: tuple
    series: object
    regime: str | None
    regime_reason: str | None
    time_unit: str
    skipped: tuple
    overlays: tuple
    plot: str | None
    settings: MeasureSettings
    notes: tuple = field(default=())
    froude: float | None = None

    @property
    def times(self) -> np.ndarray:
        """Frame times [s], or frame numbers when no frame rate is known."""
        return np.array([f.time_s if self.time_unit == "s" else f.sequence for f in self.frames], dtype=float)

    @property
    def angles_deg(self) -> np.ndarray:
        return np.array([f.angle_deg for f in self.frames], dtype=float)

    @property
    def angle_deg(self) -> float:
        """The reported angle [deg]: the series' (see `AngleSeriesResult.angle_rule`), or the one frame's."""
        return self.frames[0].angle_deg if self.series is None else self.series.angle_deg

    def to_dict(self) -> dict:
        """The angle fields of `seedcal simulate --json` (DESIGN.md) plus the frames; strict-JSON-able."""
        s = self.series
        notes = list(self.notes) + ([] if s is None else list(s.notes))
        if s is None:
            one = self.frames[0]
            stats = {"angle_deg": one.angle_deg, "angle_mean_deg": one.angle_deg, "angle_max_deg": one.angle_deg,
                     "angle_std_deg": None, "angle_sem_deg": None, "angle_rule": "single_frame",
                     "steady_start": None, "steady_detected": None, "n_collapses": 0,
                     "collapse_times": [], "collapse_angles_deg": []}
            notes.append("one frame: no spread, standard error or steady state (null)")
        else:
            stats = {"angle_deg": s.angle_deg, "angle_mean_deg": s.angle_mean_deg, "angle_max_deg": s.angle_max_deg,
                     "angle_std_deg": s.angle_std_deg, "angle_sem_deg": s.angle_sem_deg, "angle_rule": s.angle_rule,
                     "steady_start": s.steady_start_s, "steady_detected": s.steady_detected,
                     "n_collapses": len(s.collapse_times_s), "collapse_times": list(s.collapse_times_s),
                     "collapse_angles_deg": list(s.collapse_angles_deg)}
            if s.angle_sem_deg is None:
                notes.append("angle_sem_deg is null: too few steady frames for two batches")
        if self.froude is None:
            notes.append("froude is null: give the drum's rpm and diameter")
        return {**stats, "regime": self.regime, "regime_reason": self.regime_reason, "froude": self.froude,
                "time_unit": self.time_unit,
                "n_frames": len(self.frames),
                "angle_series": [[float(t), float(a)] for t, a in zip(self.times, self.angles_deg)],
                "frames": [f.to_dict() for f in self.frames], "skipped": list(self.skipped),
                "overlays": list(self.overlays), "plot": self.plot, "settings": self.settings.to_dict(),
                "notes": notes}

    def to_frame(self) -> pd.DataFrame:
        """One row per measured frame."""
        steady = np.zeros(len(self.frames), dtype=bool) if self.series is None else \
            np.arange(len(self.frames)) >= self.series.steady_index
        rows = []
        for f, st in zip(self.frames, steady):
            rows.append({"source": f.source, "frame": f.frame, "sequence": f.sequence,
                         "time": f.time_s if self.time_unit == "s" else float(f.sequence),
                         "angle_deg": f.angle_deg, "angle_stderr_deg": f.angle_stderr_deg,
                         "cx_px": f.circle.cx, "cy_px": f.circle.cy, "radius_px": f.circle.radius,
                         "fill_fraction": f.bed.fill_fraction, "feature": f.bed.feature,
                         "separation": f.bed.separation, "n_fit_points": f.fit.n_fit,
                         "profile_deviation": f.fit.profile_deviation, "steady": bool(st)})
        return pd.DataFrame(rows)

    def summary(self) -> str:
        unit = "s" if self.time_unit == "s" else "frames"
        lines = [f"Dynamic angle from pictures: {len(self.frames)} frame(s) of "
                 f"{len({f.source for f in self.frames})} file(s)"]
        if self.series is None:
            lines.append(self.frames[0].summary())
        else:
            lines.append(self.series.summary())
            per = self.angles_deg
            lines.append(f"  per frame        {per.min():.2f} .. {per.max():.2f} deg")
            if unit != "s":
                lines.append("  times            frame numbers (no frame rate): read 's' above as frames")
        if self.regime:
            lines.append(f"  regime reason    {self.regime_reason}")
        if self.froude is not None:
            lines.append(f"  Froude number    {self.froude:8.5f}")
        if self.skipped:
            lines.append(f"  skipped          {len(self.skipped)} frame(s), first: {self.skipped[0]}")
        if self.overlays:
            lines.append(f"  overlays         {len(self.overlays)} PNG in {Path(self.overlays[0]).parent}")
        if self.plot:
            lines.append(f"  plot             {self.plot}")
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)

    def _repr_html_(self) -> str:
        import html
        return f"<pre>{html.escape(self.summary())}</pre>" + self.to_frame().to_html(index=False, max_rows=40)

    def plot_series(self, path=None, ax=None):
        """Angle against time (the study's Figures 5-6); see `plot_angle_series`."""
        return plot_angle_series(self, path=path, ax=ax)


def measure(paths, *, circle=None, roi=None, every=1, fps=None, regime=None, rpm=None, diameter=None,
            overlay_dir=None, plot=None, skip_failed=False, detect_every_frame=False, settings=None,
            **kw) -> MeasureResult:
    """The dynamic angle of a drum from picture files and videos.

    Parameters
    ----------
    paths : path or list of paths
        Pictures and videos in time order (see `iter_frames`).
    circle : (cx, cy, r) [px], optional
        The drum circle in full-picture pixels; else found on the first sampled frame of each
        file (every frame with `detect_every_frame`) and checked on each frame.
    roi : (x, y, w, h) [px], optional
        Region of interest of every frame.
    every : int
        Measure every `every`-th frame.
    fps : float, optional
        Recording frame rate [1/s] (default: the container's; pictures alone: frame numbers).
    regime : str, optional
        The flow regime when known (slipping, slumping, rolling, cascading); else inferred.
    rpm, diameter : float, optional
        Drum speed [r/min] and inner diameter [m], for the Froude number (both or neither).
    overlay_dir : path, optional
        Write one overlay PNG per measured frame there (created if missing).
    plot : path, optional
        Write the angle-against-time plot there (PNG).
    skip_failed : bool
        Leave out frames that cannot be measured (listed in `skipped`) instead of failing.
    settings : MeasureSettings, optional; **kw override its fields.
    """
    from dem_core.angle_series import REGIMES, froude_number
    s = _settings(settings, kw)
    if (rpm is None) != (diameter is None):
        raise InputError("rpm, diameter: give both (for the Froude number) or neither")
    froude = None if rpm is None else froude_number(positive(rpm, "rpm"), positive(diameter, "diameter"))
    given = _given_circle(circle)
    if regime is not None and regime not in REGIMES:
        raise InputError(f"regime: {regime!r} is not one of {', '.join(REGIMES)}")
    out_dir = None
    if overlay_dir is not None:
        out_dir = Path(overlay_dir)
        if out_dir.exists() and not out_dir.is_dir():
            raise InputError(f"{out_dir}: overlay folder is a file")
        if not out_dir.parent.is_dir():
            raise InputError(f"{out_dir}: cannot create the overlay folder, {out_dir.parent} does not exist")
        made_dir = not out_dir.exists()
        out_dir.mkdir(exist_ok=True)
    if plot is not None:
        check_writable(plot)
    # overlays are written under a pending name and renamed only once every frame is measured,
    # so a frame that fails later leaves no overlay behind (and replaces none already there)
    pending: list[tuple[Path, Path]] = []
    try:
        result = _measure_frames(paths, every, fps, given, s, roi, out_dir, detect_every_frame, skip_failed,
                                 regime, froude, plot, pending)
        for tmp, final in pending:
            os.replace(tmp, final)
    except BaseException:
        for tmp, _ in pending:
            with contextlib.suppress(OSError):
                tmp.unlink()
        if out_dir is not None and made_dir:
            with contextlib.suppress(OSError):
                out_dir.rmdir()   # only if left empty
        raise
    return result


def _measure_frames(paths, every, fps, given, s, roi, out_dir, detect_every_frame, skip_failed, regime, froude,
                    plot, pending):
    from dem_core.angle_series import analyse_angle_series
    frames, skipped, overlays = [], [], []
    circles = {}  # per file: the drum and camera stay put during a recording
    for mf in iter_frames(paths, every=every, fps=fps):
        where = f"{mf.source}, frame {mf.frame}"
        known = given if given is not None else circles.get(mf.source)
        try:
            c, bed, fit, prof, box, notes, crop = _measure(
                mf.image, known, s, where=where, roi=roi,
                detect=known is None or (given is None and detect_every_frame), keep_mask=out_dir is not None)
        except InputError as exc:
            if not skip_failed:
                raise
            skipped.append(str(exc))
            continue
        if given is None and mf.source not in circles:
            circles[mf.source] = replace(c, source="detected")
        fa = FrameAngle(angle_deg=fit.angle_deg, angle_stderr_deg=fit.angle_stderr_deg, source=mf.source,
                        frame=mf.frame, sequence=mf.sequence, time_s=mf.time_s, circle=c, bed=bed, fit=fit,
                        profile=prof, roi=box, notes=tuple(notes))
        if out_dir is not None:
            path = out_dir / f"{Path(mf.source).stem}_f{mf.frame:06d}.png"
            tmp = out_dir / f".{path.name}.pending"
            pending.append((tmp, path))
            write_overlay(tmp, mf.image, fa)
            overlays.append(str(path))
            fa = replace(fa, bed=replace(bed, mask=None))
        frames.append(fa)
    if not frames:
        raise InputError(f"{skipped[0] if skipped else 'paths'}: no frame could be measured")
    notes = []
    if skipped:
        notes.append(f"{len(skipped)} frame(s) could not be measured and were left out")
    time_unit = "s" if all(f.time_s is not None for f in frames) else "frame"
    if time_unit == "frame" and len(frames) > 1:
        notes.append("no frame rate (pictures without --fps): times are frame numbers, not seconds")
    series, reason = None, None
    if len(frames) >= 2:
        t = np.array([f.time_s if time_unit == "s" else f.sequence for f in frames], dtype=float)
        a = np.array([f.angle_deg for f in frames])
        first = analyse_angle_series(t, a, regime=None)
        if regime is None:
            regime, reason = regime_from_angles(first, [f.fit.profile_deviation for f in frames], s.s_shape)
            notes.append("regime judged from the angle series alone (slipping cannot be seen there: pass the "
                         "regime when the bed is known to slide on the wall)")
        else:
            reason = "given"
        series = analyse_angle_series(t, a, regime=regime)
    elif regime is not None:
        reason = "given"
    plot_path = None
    result = MeasureResult(frames=tuple(frames), series=series, regime=regime, regime_reason=reason,
                           time_unit=time_unit, skipped=tuple(skipped), overlays=tuple(overlays), plot=None,
                           settings=s, notes=tuple(notes), froude=froude)
    if plot is not None:
        plot_angle_series(result, path=plot)
        plot_path = str(plot)
        result = replace(result, plot=plot_path)
    return result
