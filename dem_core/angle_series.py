"""From per-frame angles to the reported dynamic angle: steady state, spread, collapses, regime.

Steady state (detected, not assumed): MSER-5 truncation (White 1997; White, Cobb & Spratt 2000,
"A comparison of five steady-state truncation heuristics", Proc. Winter Simulation Conf.). The
series is cut into batches of 5 frames with means Z_1..Z_k; for each candidate truncation d
(in batches) MSER(d) = sum_{j>d} (Z_j - mean_{j>d} Z)^2 / (k - d)^2; the truncation is the d
minimising it over d <= k/2. A minimum in the second half (or fewer than `min_steady` frames
left) means no steady state was found in the run: the statistics are still computed on the
last half and `steady_detected` is false, with a note. A Geweke-style check (Geweke 1992)
compares the first 10 % of the steady part with its last 50 % (z-score with batch-means
standard errors; |z| > 3 adds a note about drift).

Standard error of the steady mean by non-overlapping batch means (Flegal & Jones 2010, Ann.
Statist. 38: batch size floor(sqrt(n))): the frame-to-frame SEM s/sqrt(n) ignores the
autocorrelation of successive frames and is far too small; it is reported beside it as
`naive_sem_deg` only for comparison.

Maximum before collapse (the study's definition of the dynamic angle of repose: "the maximum
inclination angle between the sloped surface of the seed pile before collapse and the
horizontal plane"): collapses are the peaks of the steady series with a prominence of at least
`min_drop_deg` (default: the larger of 1 deg and 4 noise standard deviations, the noise from
the median absolute first difference) and as large a fall after them; the angle just before
each collapse is the peak value. Without a known regime, the series counts as a slump sawtooth
when its collapses take under half the time to fall that they took to build up.

Flow regime (Mellmann 2001, Powder Technol. 118, "The transverse motion of solids in rotating
cylinders"), from velocity frames (`flow_metrics`) by documented rules (`classify_regime`):
- slipping: the bed does not turn with the drum (its rotation rate, averaged over the frames,
  below `slip_ratio` = 0.5 of the drum's): it is held by wall friction and slides on the wall
  as a block, so its angle is a wall-friction angle, not a dynamic angle of repose. The time
  MEAN, not the median, catches stick-slip too (the bed turns with the drum, then slides back
  as a whole: its mean rotation is near zero although most frames show it turning), while a
  slumping bed's passive part keeps turning with the drum through the avalanches (mean near 1).
  Frames must be close enough in time to see the slips (a slip shorter than the frame interval
  can be missed);
- slumping: the surface layer flows in fewer than `active_fraction` = 50 % of the frames
  (intermittent avalanches);
- cascading: the surface flows continuously and is S-shaped (median profile deviation, the
  largest cubic-minus-line gap over the chord length, above `s_shape` = 0.03);
- rolling: the surface flows continuously and is straight.
A frame's surface layer "flows" when its mean downhill speed exceeds `active_speed` = 0.5 of the
wall speed omega R (a bed turning rigidly moves its surface uphill, at omega times the line's
distance from the axis). The Froude number Fr = omega^2 R / g is reported with it (Mellmann's
ranges: slumping 1e-5..1e-3, rolling 1e-4..1e-2, cascading 1e-3..1e-1).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from seedcal import checks
from seedcal.errors import InputError
from seedcal.results import SummaryMixin

__all__ = [
    "STANDARD_GRAVITY", "froude_number", "mser_truncation", "batch_means", "find_collapses",
    "AngleSeriesResult", "analyse_angle_series", "FlowMetrics", "flow_metrics", "RegimeResult",
    "classify_regime", "REGIMES", "DrumAngles", "analyse_frames",
]

STANDARD_GRAVITY = 9.80665  # [m/s^2] (CGPM 1901, the conventional value)
REGIMES = ("slipping", "slumping", "rolling", "cascading")
# without a regime, a series counts as slumping when its collapses fall in under half the time
# they took to build up (see `find_collapses`)
SAWTOOTH_ASYMMETRY = 0.5


def froude_number(rpm, diameter, g=STANDARD_GRAVITY) -> float:
    """Froude number Fr = omega^2 R / g of a drum: `rpm` [r/min], inner `diameter` [m], `g` [m/s^2]."""
    for name, v in (("rpm", rpm), ("diameter", diameter), ("g", g)):
        if not (isinstance(v, (int, float, np.floating, np.integer)) and math.isfinite(v) and v > 0):
            raise InputError(f"{name}: {v!r} must be a positive number")
    omega = 2.0 * math.pi * rpm / 60.0
    return omega * omega * (0.5 * diameter) / g


def _series(x, name="angle") -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.ndim != 1:
        raise InputError(f"{name}: expected a 1-D series, got shape {a.shape}")
    bad = ~np.isfinite(a)
    if bad.any():
        raise InputError(f"{name}: frame {int(np.flatnonzero(bad)[0])} is not finite")
    return a


def mser_truncation(x, batch=5):
    """MSER-`batch` truncation point of series `x` (see the module docstring).

    Returns ``(index, detected)``: the first frame of the steady part, and whether the minimum
    lies in the first half of the series (otherwise the run is too short to show steady state).
    """
    x = _series(x)
    k = x.size // batch
    if k < 4:
        return 0, False
    z = x[: k * batch].reshape(k, batch).mean(axis=1)
    # suffix sums give every MSER(d) in one pass
    s1 = np.cumsum(z[::-1])[::-1]
    s2 = np.cumsum((z * z)[::-1])[::-1]
    m = k - np.arange(k)
    sse = s2 - s1 * s1 / m
    stat = sse / (m * m)
    half = k // 2
    d = int(np.argmin(stat[: half + 1]))
    return d * batch, bool(d < half)


@dataclass(frozen=True)
class BatchMeans:
    """Batch-means estimate: `mean`, `sem` [series units], `batch_size`, `n_batches`."""

    mean: float
    sem: float | None
    batch_size: int
    n_batches: int
    lag1: float | None  # lag-1 autocorrelation of the batch means (should be near 0)


def batch_means(x, batch_size=None) -> BatchMeans:
    """Mean and its standard error by non-overlapping batch means (default batch floor(sqrt(n))).

    The oldest frames that do not fill a batch are dropped (the later frames are the steadier).
    """
    x = _series(x)
    n = x.size
    if n == 0:
        raise InputError("angle: empty series")
    b = int(math.isqrt(n)) if batch_size is None else int(batch_size)
    if b < 1:
        raise InputError(f"batch_size: {batch_size!r} must be >= 1")
    k = n // b
    if k < 2:
        return BatchMeans(float(x.mean()), None, b, k, None)
    z = x[n - k * b:].reshape(k, b).mean(axis=1)
    sem = float(z.std(ddof=1) / math.sqrt(k))
    lag1 = None
    if k >= 3 and z.std() > 0:
        zc = z - z.mean()
        lag1 = float(np.sum(zc[1:] * zc[:-1]) / np.sum(zc * zc))
    return BatchMeans(float(z.mean()), sem, b, k, lag1)


def find_collapses(angle, min_drop_deg=None):
    """Peaks followed by a collapse in an angle series.

    Returns ``(peaks, min_drop, asymmetry)``: indices of the peaks with a prominence of at least
    `min_drop` [deg] and a fall of as much after them; and the mean fall duration over the mean
    rise duration (frames from the peak to its right base, from its left base to the peak).
    A slumping bed's sawtooth climbs slowly with the drum and collapses fast (asymmetry well
    below 1); the fluctuations of a continuous flow are symmetric in time (about 1).
    """
    from scipy.signal import find_peaks
    a = _series(angle)
    if min_drop_deg is None:
        diff = np.diff(a) if a.size > 1 else np.zeros(1)
        noise = 1.4826 * float(np.median(np.abs(diff - np.median(diff)))) / math.sqrt(2.0)
        min_drop_deg = max(1.0, 4.0 * noise)
    min_drop_deg = float(min_drop_deg)
    if a.size < 3:
        return np.zeros(0, dtype=int), min_drop_deg, None
    peaks, props = find_peaks(a, prominence=min_drop_deg)
    if peaks.size == 0:
        return peaks, min_drop_deg, None
    keep = (a[peaks] - a[props["right_bases"]]) >= min_drop_deg
    peaks, left, right = peaks[keep], props["left_bases"][keep], props["right_bases"][keep]
    if peaks.size == 0:
        return peaks, min_drop_deg, None
    rise = float(np.mean(peaks - left))
    fall = float(np.mean(right - peaks))
    return peaks, min_drop_deg, (fall / rise if rise > 0 else None)


@dataclass(frozen=True, eq=False)
class AngleSeriesResult(SummaryMixin):
    """Steady-state statistics of a dynamic-angle time series.

    Attributes
    ----------
    angle_deg : float
        The reported angle [deg]: the mean maximum before collapse where the bed slumps or
        cascades (at least two collapses; without a regime: a sawtooth of collapses, fall
        shorter than half the rise), else the steady mean (see `angle_rule`).
    angle_rule : str
        "max_before_collapse" or "steady_mean".
    angle_mean_deg, angle_std_deg : float
        Steady mean and standard deviation [deg].
    angle_sem_deg : float or None
        Batch-means standard error of the steady mean [deg] (None with a note if too short).
    naive_sem_deg : float
        std / sqrt(n) of the steady frames [deg], for comparison only (ignores autocorrelation).
    angle_max_deg : float
        Mean of the maxima before each collapse [deg]; without collapses the 95th percentile of
        the steady frames (with a note).
    angle_max_std_deg, angle_max_sem_deg : float or None
        Spread and standard error of the maxima (collapses treated as independent) [deg].
    steady_start_s : float
        Time at which the steady part starts [s]; `steady_index` its frame.
    steady_detected : bool
    geweke_z : float or None
    n_frames, n_steady : int
    collapse_times_s, collapse_angles_deg : tuple of float
    min_drop_deg : float; collapse_asymmetry : float or None (mean fall / rise duration)
    batch_size, n_batches : int
    regime : str or None
    notes : tuple of str
    """

    angle_deg: float
    angle_rule: str
    angle_mean_deg: float
    angle_std_deg: float
    angle_sem_deg: float | None
    naive_sem_deg: float
    angle_max_deg: float
    angle_max_std_deg: float | None
    angle_max_sem_deg: float | None
    steady_start_s: float
    steady_index: int
    steady_detected: bool
    geweke_z: float | None
    n_frames: int
    n_steady: int
    collapse_times_s: tuple
    collapse_angles_deg: tuple
    min_drop_deg: float
    collapse_asymmetry: float | None
    batch_size: int
    n_batches: int
    regime: str | None
    notes: tuple = field(default=())

    def to_dict(self) -> dict:
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        d["collapse_times_s"] = list(self.collapse_times_s)
        d["collapse_angles_deg"] = list(self.collapse_angles_deg)
        d["notes"] = list(self.notes)
        return d

    def to_frame(self) -> pd.DataFrame:
        """One row per collapse: time [s] and the angle just before it [deg]."""
        return pd.DataFrame({"time_s": list(self.collapse_times_s), "angle_deg": list(self.collapse_angles_deg)})

    def summary(self) -> str:
        def f(v, fmt="8.2f"):
            return "n/a" if v is None else format(v, fmt)
        lines = [
            "Dynamic angle of repose (time series)",
            f"  angle            {self.angle_deg:8.2f} deg  ({self.angle_rule.replace('_', ' ')})",
            f"  steady mean      {self.angle_mean_deg:8.2f} deg  s.d. {self.angle_std_deg:.2f}, "
            f"s.e. {f(self.angle_sem_deg, '.3f')} (batch means, {self.n_batches} x {self.batch_size}; "
            f"naive {self.naive_sem_deg:.3f})",
            f"  max before collapse {self.angle_max_deg:5.2f} deg  ({len(self.collapse_times_s)} collapses, "
            f"s.e. {f(self.angle_max_sem_deg, '.3f')})",
            f"  steady from      {self.steady_start_s:8.3f} s  ({'detected' if self.steady_detected else 'NOT detected'}, "
            f"MSER-5; {self.n_steady} of {self.n_frames} frames; Geweke z {f(self.geweke_z, '.2f')})",
        ]
        if self.regime:
            lines.append(f"  regime           {self.regime}")
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)


def analyse_angle_series(time_s, angle_deg, *, regime=None, min_drop_deg=None, batch_size=None,
                         min_steady=20) -> AngleSeriesResult:
    """Steady state, mean, spread, batch-means SEM and maxima before collapse of an angle series.

    Parameters
    ----------
    time_s : (n,) array
        Frame times [s], increasing.
    angle_deg : (n,) array
        Angle per frame [deg].
    regime : str, optional
        Flow regime (`classify_regime`); decides the reported angle: maximum before collapse
        for slumping and cascading, steady mean for rolling (and slipping, with a note). Without
        it, the maximum is reported when collapses are found.
    min_drop_deg : float, optional
        Smallest drop counted as a collapse [deg] (see the module docstring for the default).
    batch_size : int, optional
        Frames per batch for the batch-means SEM (default floor(sqrt(n_steady))).
    min_steady : int
        Fewest steady frames accepted as a steady state.
    """
    t = _series(time_s, "time_s")
    a = _series(angle_deg, "angle_deg")
    if t.shape != a.shape:
        raise InputError(f"time_s and angle_deg: lengths differ ({t.size} and {a.size})")
    if a.size < 2:
        raise InputError(f"angle_deg: {a.size} frames, need at least 2")
    if np.any(np.diff(t) <= 0):
        raise InputError(f"time_s: not increasing at frame {int(np.flatnonzero(np.diff(t) <= 0)[0]) + 1}")
    if regime is not None and regime not in REGIMES:
        raise InputError(f"regime: {regime!r} is not one of {', '.join(REGIMES)}")
    notes = []
    start, detected = mser_truncation(a)
    if a.size - start < min_steady:
        detected = False
    if not detected:
        start = a.size // 2
        notes.append("no steady state detected (MSER-5 minimum in the second half, or too few frames): "
                     "statistics of the last half only; run longer")
    s = a[start:]
    bm = batch_means(s, batch_size)
    if bm.sem is None:
        notes.append(f"angle_sem_deg: {s.size} steady frames are too few for two batches")
    elif bm.lag1 is not None and bm.n_batches >= 10 and bm.lag1 > 0.5:
        notes.append(f"batch means still correlated (lag-1 {bm.lag1:.2f}): the SEM is likely too small")
    geweke = None
    n1, n2 = int(0.1 * s.size), int(0.5 * s.size)
    if n1 >= 4 and n2 >= 4:
        b1, b2 = batch_means(s[:n1]), batch_means(s[-n2:])
        if b1.sem is not None and b2.sem is not None and (b1.sem > 0 or b2.sem > 0):
            geweke = (b1.mean - b2.mean) / math.hypot(b1.sem, b2.sem)
            if abs(geweke) > 3:
                notes.append(f"the steady part still drifts (Geweke z = {geweke:.1f})")
    peaks, drop, asym = find_collapses(s, min_drop_deg)
    if peaks.size >= 1:
        vals = s[peaks]
        amax = float(vals.mean())
        amax_sd = float(vals.std(ddof=1)) if peaks.size >= 2 else None
        amax_se = amax_sd / math.sqrt(peaks.size) if amax_sd is not None else None
    else:
        amax, amax_sd, amax_se = float(np.percentile(s, 95)), None, None
        notes.append("no collapses found: angle_max_deg is the 95th percentile of the steady frames")
    has_collapses = peaks.size >= 2
    sawtooth = has_collapses and asym is not None and asym < SAWTOOTH_ASYMMETRY
    if regime is None and has_collapses and not sawtooth:
        notes.append(f"the peaks are not a slump sawtooth (fall/rise duration {asym:.2f} >= {SAWTOOTH_ASYMMETRY}): "
                     "treated as a continuous flow")
    if regime in ("slumping", "cascading") or (regime is None and sawtooth):
        if has_collapses:
            rule, value = "max_before_collapse", amax
        else:
            rule, value = "steady_mean", float(s.mean())
            notes.append(f"{regime or 'the'} flow shows fewer than two collapses: the steady mean is reported")
    else:
        rule, value = "steady_mean", float(s.mean())
    if regime == "slipping":
        notes.append("slipping bed: the angle is a wall-friction angle, not a dynamic angle of repose")
    return AngleSeriesResult(
        angle_deg=value, angle_rule=rule, angle_mean_deg=float(s.mean()),
        angle_std_deg=float(s.std(ddof=1)) if s.size > 1 else 0.0, angle_sem_deg=bm.sem,
        naive_sem_deg=float(s.std(ddof=1) / math.sqrt(s.size)) if s.size > 1 else 0.0,
        angle_max_deg=amax, angle_max_std_deg=amax_sd, angle_max_sem_deg=amax_se,
        steady_start_s=float(t[start]), steady_index=int(start), steady_detected=bool(detected),
        geweke_z=geweke, n_frames=int(a.size), n_steady=int(s.size),
        collapse_times_s=tuple(float(v) for v in t[start:][peaks]),
        collapse_angles_deg=tuple(float(v) for v in s[peaks]), min_drop_deg=drop, collapse_asymmetry=asym,
        batch_size=bm.batch_size, n_batches=bm.n_batches, regime=regime, notes=tuple(notes))


# ---------------------------------------------------------------------------------------------
# flow regime
@dataclass(frozen=True)
class FlowMetrics:
    """Velocity measures of one frame (ratios are dimensionless).

    bed_rotation : least-squares rotation rate of the passive bed (spheres deeper than the
        surface layer) about the drum axis over the drum's (1 = turning with the drum,
        0 = standing still: the wall slides under it);
    surface_speed : mean downhill speed of the surface layer (central chord) over omega R;
    profile_deviation : S-shape of the surface (`SurfaceFit.profile_deviation`);
    n_passive, n_surface : spheres in each group.
    """

    bed_rotation: float
    surface_speed: float
    profile_deviation: float
    n_passive: int
    n_surface: int


def flow_metrics(positions, velocities, radii, drum_radius, omega, fit, *, axis="z", up="y",
                 centre=(0.0, 0.0, 0.0), direction=1, layer=None) -> FlowMetrics:
    """Velocity measures of one frame for `classify_regime`.

    Parameters
    ----------
    positions, velocities : (n, 3) arrays [m], [m/s]
    radii : (n,) array or float [m]
    drum_radius : float [m]
    omega : float
        Drum angular velocity about `axis` [rad/s] (positive: counter-clockwise seen from +axis).
    fit : SurfaceFit
        The frame's fitted surface (`dynamic_angle(...).fit`), with the same `direction`.
    layer : float, optional
        Thickness of the surface layer below the line [m] (default 3 median diameters).
    """
    from dem_core.angle import cross_section
    p = checks.points(positions)
    v = checks.points(velocities, "velocities")
    if v.shape != p.shape:
        raise InputError(f"velocities: shape {v.shape} differs from positions {p.shape}")
    r = checks.radii(radii, p.shape[0])
    if not (math.isfinite(omega) and omega != 0):
        raise InputError(f"omega: {omega!r} must be a non-zero angular velocity [rad/s]")
    R = float(drum_radius)
    h, u, _ = cross_section(p, axis=axis, up=up, centre=centre)
    vh, vu, _ = cross_section(v, axis=axis, up=up, centre=(0.0, 0.0, 0.0))
    layer = 3.0 * 2.0 * float(np.median(r)) if layer is None else float(layer)
    m, c = fit.slope, fit.intercept
    depth = (m * h + c - u) / math.sqrt(1 + m * m)  # below the line [m]
    passive = depth > layer
    surface = (depth > -layer) & (depth <= layer) & (h >= fit.fit_range[0]) & (h <= fit.fit_range[1])
    rho2 = h * h + u * u
    # v_theta * rho = h vu - u vh (counter-clockwise); least squares for a rigid rotation w:
    # minimise sum |v - w ez x r|^2 -> w = sum (h vu - u vh) / sum rho^2
    if np.count_nonzero(passive):
        w_bed = float(np.sum((h * vu - u * vh)[passive]) / np.sum(rho2[passive]))
        bed_rotation = w_bed / omega
    else:
        bed_rotation = float("nan")
    if np.count_nonzero(surface):
        t = np.array([1.0, m]) / math.sqrt(1 + m * m)  # along the line, towards +h (uphill for direction +1)
        v_down = -direction * (vh * t[0] + vu * t[1])
        surface_speed = float(np.mean(v_down[surface]) / (abs(omega) * R))
    else:
        surface_speed = float("nan")
    return FlowMetrics(bed_rotation=bed_rotation, surface_speed=surface_speed,
                       profile_deviation=float(fit.profile_deviation),
                       n_passive=int(np.count_nonzero(passive)), n_surface=int(np.count_nonzero(surface)))


@dataclass(frozen=True)
class RegimeResult(SummaryMixin):
    """The flow regime and the measures that decided it (see the module docstring): the
    frame-mean bed rotation over the drum's, the fraction of frames whose surface flows, the
    median S-shape of the surface, the Froude number."""

    regime: str
    bed_rotation: float
    active_fraction: float
    profile_deviation: float
    froude: float | None
    reason: str
    n_frames: int

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}

    def summary(self) -> str:
        fr = "n/a" if self.froude is None else f"{self.froude:.3g}"
        return (f"Flow regime: {self.regime} ({self.reason}); bed rotation {self.bed_rotation:.2f} of the drum's, "
                f"surface flowing in {100 * self.active_fraction:.0f} % of {self.n_frames} frames, "
                f"S-shape {self.profile_deviation:.3f}, Fr = {fr}")


def classify_regime(metrics, *, froude=None, slip_ratio=0.5, active_speed=0.5, active_fraction=0.5,
                    s_shape=0.03) -> RegimeResult:
    """Classify a run's flow regime from per-frame `FlowMetrics` (rules in the module docstring)."""
    ms = list(metrics)
    if not ms:
        raise InputError("metrics: no frames to classify")
    bed = np.array([m.bed_rotation for m in ms], dtype=float)
    surf = np.array([m.surface_speed for m in ms], dtype=float)
    dev = np.array([m.profile_deviation for m in ms], dtype=float)
    if np.all(np.isnan(bed)) or np.all(np.isnan(surf)):
        raise InputError("metrics: no frame has both a passive bed and a surface layer")
    bed_mean = float(np.nanmean(bed))
    ok = np.isfinite(surf)
    active = float(np.mean(surf[ok] > active_speed))
    dev_med = float(np.nanmedian(dev))
    if bed_mean < slip_ratio:
        regime, why = "slipping", f"the bed turns on average at {bed_mean:.2f} of the drum's rate (< {slip_ratio})"
    elif active < active_fraction:
        regime, why = "slumping", f"the surface flows in {100 * active:.0f} % of the frames (< {100 * active_fraction:.0f} %)"
    elif dev_med > s_shape:
        regime, why = "cascading", f"continuous surface flow, S-shaped surface ({dev_med:.3f} > {s_shape})"
    else:
        regime, why = "rolling", "continuous surface flow, straight surface"
    return RegimeResult(regime=regime, bed_rotation=bed_mean, active_fraction=active, profile_deviation=dev_med,
                        froude=froude, reason=why, n_frames=len(ms))


# ---------------------------------------------------------------------------------------------
# a whole run: frames -> angles, regime, statistics
@dataclass(frozen=True, eq=False)
class DrumAngles(SummaryMixin):
    """The dynamic angle of a drum run, from its particle frames (`analyse_frames`).

    Attributes
    ----------
    times_s, angles_deg : tuple of float
        The frames that had a measurable surface, and their angles [s], [deg].
    series : AngleSeriesResult
        Steady state, mean, spread, SEM, maxima before collapse (with the regime's rule).
    regime : RegimeResult or None
        None when the frames carry no velocities (with a note).
    froude : float
        omega^2 R / g of the drum.
    notes : tuple of str
    """

    times_s: tuple
    angles_deg: tuple
    series: AngleSeriesResult
    regime: RegimeResult | None
    froude: float
    notes: tuple = field(default=())

    @property
    def angle_deg(self) -> float:
        return self.series.angle_deg

    def to_dict(self) -> dict:
        """The angle fields of `seedcal simulate --json` (DESIGN.md), strict-JSON-able."""
        s = self.series
        return {"angle_deg": s.angle_deg, "angle_mean_deg": s.angle_mean_deg, "angle_max_deg": s.angle_max_deg,
                "angle_std_deg": s.angle_std_deg, "angle_sem_deg": s.angle_sem_deg,
                "regime": None if self.regime is None else self.regime.regime, "froude": self.froude,
                "angle_series": [[t, a] for t, a in zip(self.times_s, self.angles_deg)],
                "steady_start_s": s.steady_start_s, "steady_detected": s.steady_detected,
                "angle_rule": s.angle_rule, "n_collapses": len(s.collapse_times_s),
                "regime_detail": None if self.regime is None else self.regime.to_dict(),
                "notes": list(self.notes) + list(s.notes)}

    def to_frame(self) -> pd.DataFrame:
        """The angle time series: time_s, angle_deg, steady (bool)."""
        t = np.asarray(self.times_s)
        return pd.DataFrame({"time_s": t, "angle_deg": np.asarray(self.angles_deg),
                             "steady": np.arange(t.size) >= self.series.steady_index})

    def summary(self) -> str:
        lines = [self.series.summary(), f"  Froude number    {self.froude:8.5f}"]
        if self.regime is not None:
            lines.append("  " + self.regime.summary())
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)


def analyse_frames(frames, drum, *, slab=None, start_s=None, method="highest", central_fraction=0.6,
                   axis="z", up="y", centre=(0.0, 0.0, 0.0), min_drop_deg=None, **angle_kw) -> DrumAngles:
    """Angles, flow regime and steady statistics of a drum run from its particle frames.

    Parameters
    ----------
    frames : iterable of `dem_core.dumps.ParticleFrame`
        In time order, each with `time_s`; with velocities for the regime.
    drum : `dem_core.drum.Drum`
        The drum (radius, angular velocity and its sense).
    slab : (z_min, z_max) or None
        Axial slab for the angle [m] (e.g. ``drum.front_slab(0.01)``); the regime is judged on
        the whole drum.
    start_s : float, optional
        Ignore frames before this time [s] (e.g. the filling); the steady state is still
        detected in what remains.
    method, central_fraction, axis, up, centre, **angle_kw
        Passed to `dem_core.angle.dynamic_angle` (axis, up, centre also to `flow_metrics`);
        the defaults are the drum convention of `dem_core.drum`.
    """
    from dem_core.angle import dynamic_angle
    angle_kw.update(axis=axis, up=up, centre=centre)
    times, angles, metrics, notes = [], [], [], []
    skipped, no_vel = 0, 0
    for k, fr in enumerate(frames):
        if fr.time_s is None:
            raise InputError(f"frames: frame {k} has no time_s")
        if start_s is not None and fr.time_s < start_s:
            continue
        try:
            res = dynamic_angle(fr.positions, fr.radii, drum.radius, slab=slab, method=method,
                                central_fraction=central_fraction, direction=drum.direction, **angle_kw)
        except InputError as exc:
            if "surface" not in str(exc) and "slab" not in str(exc):
                raise
            skipped += 1
            continue
        times.append(fr.time_s)
        angles.append(res.angle_deg)
        if fr.velocities is None:
            no_vel += 1
            metrics.append(None)
            continue
        fit = res.fit if slab is None else dynamic_angle(
            fr.positions, fr.radii, drum.radius, method=method, central_fraction=central_fraction,
            direction=drum.direction, **angle_kw).fit
        metrics.append(flow_metrics(fr.positions, fr.velocities, fr.radii, drum.radius, drum.omega, fit,
                                    axis=axis, up=up, centre=centre, direction=drum.direction))
    if skipped:
        notes.append(f"{skipped} frame(s) without a measurable bed surface were left out")
    if len(times) < 2:
        raise InputError(f"frames: {len(times)} frame(s) with a measurable surface, need at least 2")
    first = analyse_angle_series(times, angles, min_drop_deg=min_drop_deg)
    steady = [m for m in metrics[first.steady_index:] if m is not None]
    regime = None
    if steady:
        try:
            regime = classify_regime(steady, froude=drum.froude())
        except InputError as exc:
            notes.append(f"regime not classified: {exc}")
    if no_vel:
        notes.append(f"{no_vel} frame(s) carry no velocities" + ("" if steady else ": regime not classified"))
    series = analyse_angle_series(times, angles, regime=None if regime is None else regime.regime,
                                  min_drop_deg=min_drop_deg)
    return DrumAngles(times_s=tuple(float(t) for t in times), angles_deg=tuple(float(a) for a in angles),
                      series=series, regime=regime, froude=drum.froude(), notes=tuple(notes))
