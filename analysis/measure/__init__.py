"""The physical drum's dynamic angle from photographs and video, automatically (issue 8).

The study read its angles by hand on high-speed video in Premiere and Photoshop and names that
its main limitation; here every sampled frame goes through one documented pipeline, and the
series through the same statistics as the simulated runs (`dem_core.angle_series`):

1. Read the frames (`iter_frames`): PNG, JPEG, TIFF (multi-page stacks too) through imageio,
   video containers (MP4, AVI, MOV, MKV, ...) through PyAV. Frame k of a recording is at
   k / fps seconds; high-speed cameras often store a playback rate in the container (the
   study recorded at 13 600 fps), so give the recording rate as `fps`.
2. The drum circle (`find_drum`), unless given: Canny edges of the luminance (on a copy at most
   `max_size` pixels wide), a Hough transform for circles with radii in `radius_range` of the
   smaller picture side (scikit-image). The strongest circle and those concentric with it at
   least 0.4 as strong (the rim's inner and outer edges, the drum's outline) are candidates;
   the drum is the one with a varied inside (bed and back plate) and a uniform outside (the
   rim): the largest luminance spread on a ring just inside less that just outside. Where no
   candidate shows that (an empty drum), the innermost strong one. It is refined by a
   least-squares (Kasa) circle fit to the full-resolution edge pixels near it. The circle is
   found on the first sampled frame of each file and checked on every frame: a frame in which
   less than `min_circle_support` of the circle lies on image edges shows no drum (an error
   naming file and frame).
3. The seed bed (`segment_bed`; on a copy reduced to a drum radius of `max_radius_px` when the
   drum is larger, results given back in the picture's pixels) inside the circle shrunk by
   `rim_px`: Gaussian smoothing
   (`smooth_px`, to blur the seeds' stripes), one feature per pixel (CIE L*, a*, b* or HSV
   saturation; ``"auto"`` picks, among those that pass the three tests below, the one that
   Otsu's threshold separates best by Otsu's own measure eta = between-class / total
   variance), Otsu's threshold (or a given one), uneven lighting divided out (`flatten`
   passes: a plane fitted to the log luminance of the background class), the class that fills
   the bottom of the drum taken as the bed, then a morphological closing (`close_px`: fills the
   gaps between seeds), opening (`open_px`: removes specks), hole filling, and only the regions
   touching the bottom of the drum kept. A bed needs two classes: eta of at least
   `min_separation`, a histogram valley at the threshold (density there over the lower class
   peak, at most `max_valley`: one class split in two, noise or a ramp of lighting, has none)
   and a contrast of the class means of at least `min_contrast`; and a bed covering
   `min_fill`..`max_fill` of the drum. Otherwise the drum counts as empty: an error naming file
   and frame.
4. The free surface and its line exactly as the simulation estimator does it
   (`dem_core.angle.surface_from_mask` column by column from the wall, then
   `dem_core.angle.fit_surface_line` over the central `central_fraction` of the chord, with its
   outlier rejection), in pixels with the circle's centre as origin, h to the right and u up:
   the simulation's (h, u) seen from the front (`analysis.measure.render`), so ``direction=+1`` gives a
   positive angle for a surface rising to the right (a drum turning counter-clockwise in the
   picture).
5. The series (`measure`): `dem_core.angle_series.analyse_angle_series` (MSER-5 steady state,
   batch-means standard error, the maximum before each collapse). The flow regime from pictures
   alone (`regime_from_angles`): slumping when the collapses form a sawtooth (fall shorter than
   half the rise, `dem_core.angle_series.SAWTOOTH_ASYMMETRY`), else cascading when the surface
   is S-shaped (median profile deviation above `s_shape`, the default of
   `dem_core.angle_series.classify_regime`), else rolling. Slipping (the bed sliding on the
   wall as a block) needs the bed's motion, which one angle per frame does not show: pass
   `regime` when it is known.

Coordinates: pixel centres at integer (column, row), rows growing downwards; a region of
interest ``roi=(x, y, w, h)`` and a given ``circle=(cx, cy, r)`` are in the full picture's
pixels.

The package, by concern: `media` (frames), `settings` (`MeasureSettings`), `drum_circle`,
`segmentation`, `frame` (one frame's angle), `series` (`measure`), `figures` (overlay, plot).
"""
from __future__ import annotations

from analysis.measure.drum_circle import DrumCircle, circle_support, find_drum
from analysis.measure.figures import plot_angle_series, write_overlay
from analysis.measure.frame import FrameAngle, measure_image
from analysis.measure.media import IMAGE_EXTENSIONS, VIDEO_EXTENSIONS, MediaFrame, iter_frames
from analysis.measure.segmentation import BedMask, segment_bed
from analysis.measure.series import MeasureResult, measure, regime_from_angles
from analysis.measure.settings import MeasureSettings

__all__ = [
    "IMAGE_EXTENSIONS", "VIDEO_EXTENSIONS", "MediaFrame", "iter_frames", "DrumCircle", "find_drum",
    "circle_support", "MeasureSettings", "BedMask", "segment_bed", "FrameAngle", "measure_image",
    "regime_from_angles", "MeasureResult", "measure", "write_overlay", "plot_angle_series",
]
