"""The measurement's settings (`MeasureSettings`) and the checks of its arguments. Part of
`analysis.measure` (its docstring describes the pipeline)."""
from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

from seedcal.checks import positive
from seedcal.errors import InputError

FEATURES = ("lightness", "a", "b", "saturation")


# validation helpers
def _int(value, name, lo) -> int:
    try:
        v = int(value)
    except (TypeError, ValueError):
        raise InputError(f"{name}: {value!r} is not an integer") from None
    if v != value or v < lo:
        raise InputError(f"{name}: {value!r} must be an integer >= {lo}")
    return v


def _fraction(value, name, lo=0.0, hi=1.0, lo_open=True) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name}: {value!r} is not a number") from None
    ok = (v > lo if lo_open else v >= lo) and v <= hi
    if not (math.isfinite(v) and ok):
        raise InputError(f"{name}: {value!r} must be in {'(' if lo_open else '['}{lo:g}, {hi:g}]")
    return v



# settings
@dataclass(frozen=True)
class MeasureSettings:
    """Every setting of the picture pipeline (module docstring); pixel sizes default to
    fractions of the drum radius r when None.

    direction : +1 or -1 (sign of the angle for a surface rising to the right);
    central_fraction [-], outlier_k [-], min_tolerance_px [px]: `dem_core.angle.fit_surface_line`;
    feature : "auto", "lightness", "a", "b" or "saturation";
    threshold : "otsu" or a number (in the feature's units: L*/100, a*, b*, saturation);
    bed : "auto" (the class at the bottom of the drum), "high" or "low" (above / below it);
    smooth_px [px, default 0.02 r], close_px [0.03 r], open_px [0.015 r], rim_px [0.02 r]:
    Gaussian sigma, closing and opening radii, margin inside the circle;
    gap_px [default close_px], reach_px [0.03 r]: `dem_core.angle.surface_from_mask`;
    min_separation [-], max_valley [-], min_contrast [-]: a bed needs Otsu's eta of at least
    min_separation, a histogram valley at the threshold (`_valley`) of at most max_valley and
    a difference of the class means of at least min_contrast (L*/100, a*/100, b*/100 or
    saturation); otherwise the drum counts as empty;
    min_fill, max_fill [-]: bed area over drum area accepted;
    min_circle_support [-], radius_range, max_size [px], canny_sigma [px]: `find_drum`;
    s_shape [-]: profile deviation above which a continuous flow is cascading;
    flatten : passes of lighting correction (a plane fitted to the background's log luminance
    divided out; 0: none);
    max_radius_px [px]: a drum larger than this is segmented on a copy reduced to this radius
    (area-averaged; the pixel settings above are scaled with it; None: full resolution).
    """

    direction: int = 1
    central_fraction: float = 0.6
    outlier_k: float = 3.0
    min_tolerance_px: float = 1.0
    feature: str = "auto"
    threshold: object = "otsu"
    bed: str = "auto"
    smooth_px: float | None = None
    close_px: float | None = None
    open_px: float | None = None
    rim_px: float | None = None
    gap_px: int | None = None
    reach_px: int | None = None
    min_separation: float = 0.5
    max_valley: float = 0.5
    min_contrast: float = 0.08
    min_fill: float = 0.02
    max_fill: float = 0.9
    min_circle_support: float = 0.3
    radius_range: tuple = (0.25, 0.55)
    max_size: int = 160
    canny_sigma: float = 2.0
    s_shape: float = 0.03
    flatten: int = 1
    max_radius_px: float | None = 240.0

    def __post_init__(self):
        if self.direction not in (1, -1):
            raise InputError(f"direction: {self.direction!r} must be +1 or -1")
        _fraction(self.central_fraction, "central_fraction")
        positive(self.outlier_k, "outlier_k")
        if not (math.isfinite(float(self.min_tolerance_px)) and float(self.min_tolerance_px) >= 0):
            raise InputError(f"min_tolerance_px: {self.min_tolerance_px!r} must be >= 0")
        if self.feature not in ("auto",) + FEATURES:
            raise InputError(f"feature: {self.feature!r} is not one of auto, {', '.join(FEATURES)}")
        if not (isinstance(self.threshold, str) and self.threshold == "otsu"):
            try:
                t = float(self.threshold)
            except (TypeError, ValueError):
                raise InputError(f"threshold: {self.threshold!r} is neither 'otsu' nor a number") from None
            if not math.isfinite(t):
                raise InputError(f"threshold: {self.threshold!r} is not finite")
            object.__setattr__(self, "threshold", t)
        if self.bed not in ("auto", "high", "low"):
            raise InputError(f"bed: {self.bed!r} is not one of auto, high, low")
        for name in ("smooth_px", "close_px", "open_px", "rim_px"):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(float(v)) and float(v) >= 0):
                raise InputError(f"{name}: {v!r} must be >= 0 [px]")
        for name in ("gap_px", "reach_px"):
            v = getattr(self, name)
            if v is not None:
                _int(v, name, 0)
        _fraction(self.min_separation, "min_separation", lo=0.0, lo_open=False)
        positive(self.max_valley, "max_valley")
        if not (math.isfinite(float(self.min_contrast)) and float(self.min_contrast) >= 0):
            raise InputError(f"min_contrast: {self.min_contrast!r} must be >= 0")
        _fraction(self.min_fill, "min_fill", lo=0.0, lo_open=False)
        _fraction(self.max_fill, "max_fill")
        if not self.min_fill < self.max_fill:
            raise InputError(f"min_fill {self.min_fill!r} must be below max_fill {self.max_fill!r}")
        _fraction(self.min_circle_support, "min_circle_support", lo=0.0, lo_open=False)
        positive(self.s_shape, "s_shape")
        _int(self.flatten, "flatten", 0)
        if self.max_radius_px is not None and not (math.isfinite(float(self.max_radius_px)) and self.max_radius_px >= 16):
            raise InputError(f"max_radius_px: {self.max_radius_px!r} must be >= 16 [px] (or None: full resolution)")

    def to_dict(self) -> dict:
        return {f.name: (list(v) if isinstance(v := getattr(self, f.name), tuple) else v) for f in fields(self)}


def _settings(settings, kw) -> MeasureSettings:
    if settings is None:
        settings = MeasureSettings()
    elif not isinstance(settings, MeasureSettings):
        raise InputError(f"settings: expected MeasureSettings, got {type(settings).__name__}")
    if kw:
        known = {f.name for f in fields(MeasureSettings)}
        bad = sorted(set(kw) - known)
        if bad:
            raise InputError(f"{bad[0]}: not a setting (known: {', '.join(sorted(known))})")
        settings = replace(settings, **kw)
    return settings
