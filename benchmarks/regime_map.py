"""The drum's regime map: the analytic slip boundary over fill and wall friction, with DEM runs.

The curve is `dem_core.slip`'s rigid-segment criterion: the wall friction a bed at bulk fill f
needs to stand at the target angle (38.6 deg, and the ends of Table 9's range, 38 and 49 deg);
below a curve a rigid bed slips before it reaches that angle. The points are DEM runs read from
result files (``seedcal simulate --json`` output, a run folder's result.json, or a
benchmarks/results baseline file), placed at their settled bulk fill and wall friction and marked
by the regime the run measured. Nothing is simulated here.

    python benchmarks/regime_map.py --out docs/figures/regime_map.png \
        benchmarks/results/*_baseline*.json benchmarks/results/table9_*/run-*/result.json
"""
from __future__ import annotations

import argparse
import glob
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

def points(paths):
    """(preset, settled bulk fill, wall friction, regime, angle) of every run in `paths`
    (`analysis.report.plots.regime_point`; a bench_presets baseline row takes its preset's friction)."""
    from analysis.report.plots import regime_point
    out = []
    for path in paths:
        with open(path) as fh:
            d = json.load(fh)
        rows = d["runs"] if "runs" in d else [d]
        for r in rows:
            if "params" in r:   # a simulate result
                out.append(regime_point(r))
            elif "fill_ratio" in r:   # a bench_presets baseline row (the presets' own pairs)
                out.append((r["preset"], r["fill_ratio"], _preset_wall_friction(r["preset"]), r["regime"],
                            r["angle_deg"]))
    return [p for p in out if p is not None and p[1] is not None and p[2] is not None]


def _preset_wall_friction(preset):
    from dem_core.presets import load_config
    from dem_core.simulate import drum_slip_criterion
    return drum_slip_criterion(load_config(preset)).wall_friction


def draw(pts, out, targets=(38.0, 38.6, 49.0)):
    from analysis.report.plots import figure_png, regime_map_plot
    from seedcal.atomic import atomic_path
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    png = figure_png(regime_map_plot(pts, targets), dpi=120)
    with atomic_path(out) as tmp:
        tmp.write_bytes(png)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("files", nargs="+", help="result files (globs allowed)")
    ap.add_argument("--out", default="docs/figures/regime_map.png")
    a = ap.parse_args(argv)
    paths = sorted({p for f in a.files for p in (glob.glob(f) or [f])})
    pts = points(paths)
    draw(pts, a.out)
    for p in pts:
        print(f"{p[0]!s:10} fill {p[1]:.3f}  wall mu {p[2]:.3f}  {p[3]:9}  {p[4]:.1f} deg")
    print(f"{len(pts)} runs drawn in {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
