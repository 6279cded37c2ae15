"""Does the free-surface estimator decide how seedcal's drum answers Table 9's F?

Table 9 was read off EDEM's "seed accumulation profile in the stable stage" by a method the
study does not give. This re-measures the angles of one Table 9 campaign (`bench_table9.py`
run with a particle dump at every angle frame, ``--set output.dump_times_s=[...]``) from its
dumps with each estimator of `dem_core.angle` (`angle.method`: highest sphere per column or an
occupancy grid; `angle.central_fraction`: how much of the chord the line is fitted over), and
compares each against Table 9 as `bench_table9.py` does (RMSE, bias, the quadratic's F effect
over Equation 2's, reduced pred. R2), for the reported angle, the steady mean and the mean
maximum before collapse. The run's own estimator is re-measured too: its angles must equal
the run's result.json (the output says by how much; more than 1e-6 deg stops it), or the dumps
are not the run's frames.

    T=$(python benchmarks/bench_angle_estimator.py --dump-times \\
        benchmarks/results/table9/smoke_solid30_capped_safety1/run-00001/angle_series.csv)
    python benchmarks/bench_table9.py --preset smoke --reading solid30 --set "output.dump_times_s=$T" \\
        --dir runs/t9_smoke_dumps
    python benchmarks/bench_angle_estimator.py runs/t9_smoke_dumps [--json OUT]

Every run of Table 9 must be in the campaign (the fit needs all 17). ``--dump-times`` prints
the angle frames' times of a run's angle_series.csv as the ``output.dump_times_s`` value; every
run of a preset and reading has the same step, hence the same frame times (a dump at a round
0.05 s would fall between two frames' steps).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_table9 as t9  # noqa: E402
from machine_info import describe  # noqa: E402

METHODS = ("highest", "occupancy")
CENTRAL_FRACTIONS = (0.4, 0.6, 0.8)
COLUMNS = {"angle_deg": "reported angle", "angle_mean_deg": "steady mean",
           "angle_max_deg": "mean maximum before collapse"}


def _drum(result: dict):
    from dem_core.presets import SimulationConfig
    values = t9.dotted_config(result)
    return SimulationConfig(preset=None, values=values).drum(), values


def remeasure(run_dir: Path) -> tuple[dict, list[dict]]:
    """One run: its result.json and, per estimator, the three angles from its dumps."""
    from dem_core import dumps
    from dem_core.angle_series import analyse_frames
    with open(run_dir / "result.json") as fh:
        result = json.load(fh)
    drum, values = _drum(result)
    if values.get("angle.slab") not in (None, "all"):
        raise SystemExit(f"bench_angle_estimator: {run_dir} reads a slab ({values['angle.slab']}); only whole-drum runs")
    frames = sorted((dumps.read_csv(p) for p in run_dir.glob("dump_t*.csv")), key=lambda f: f.time_s)
    times = pd.read_csv(run_dir / "angle_series.csv", comment="#")["t_s"].to_numpy()
    frames = [f for f in frames if np.min(np.abs(times - f.time_s)) < 1e-6]   # the angle frames only (a step is ~40 us)
    if len(frames) != len(times):
        raise SystemExit(f"bench_angle_estimator: {run_dir} has dumps at {len(frames)} of its {len(times)} angle "
                         f"frames: run it with output.dump_times_s at every angle frame")
    rows = []
    for method in METHODS:
        for cf in CENTRAL_FRACTIONS:
            s = analyse_frames(frames, drum, method=method, central_fraction=cf).series
            rows.append({"method": method, "central_fraction": cf,
                         **{c: float(getattr(s, c)) for c in COLUMNS}, "rule": s.angle_rule})
    return result, rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("campaign", type=Path, nargs="?", help="a bench_table9.py campaign folder whose runs hold dumps")
    ap.add_argument("--dump-times", type=Path, metavar="SERIES.csv",
                    help="print the output.dump_times_s value for dumps at this angle series' frames, and stop")
    ap.add_argument("--json", type=Path, help="write every run's angles and the comparison here")
    args = ap.parse_args(argv)
    if args.dump_times:
        times = pd.read_csv(args.dump_times, comment="#")["t_s"]
        print("[" + ",".join(repr(float(t)) for t in times) + "]")
        return 0
    if args.campaign is None:
        ap.error("a campaign folder is needed (or --dump-times)")
    print("command: python " + " ".join(sys.argv))
    print("machine: " + describe())
    runs = t9.committed_runs(args.campaign)
    if runs["run"].nunique() < 17:
        raise SystemExit(f"bench_angle_estimator: {runs['run'].nunique()} of Table 9's 17 runs in {args.campaign}")
    per_run, worst = [], 0.0
    for run in sorted(runs["run"]):
        result, rows = remeasure(args.campaign / "runs" / f"run-{run:05d}")
        angle = result["params"]["config"]["angle"]
        own = [r for r in rows if (r["method"], r["central_fraction"]) == (angle["method"], angle["central_fraction"])]
        if not own:
            raise SystemExit(f"bench_angle_estimator: run {run}'s own estimator ({angle['method']}, "
                             f"{angle['central_fraction']}) is not among those compared")
        worst = max(worst, abs(own[0]["angle_deg"] - result["angle_deg"]),
                    abs(own[0]["angle_mean_deg"] - result["angle_mean_deg"]))
        per_run += [{"run": run, **r} for r in rows]
    print(f"the run's own estimator from the dumps against its result.json: largest difference {worst:.2g} deg")
    if worst > 1e-6:
        raise SystemExit("bench_angle_estimator: the dumps do not give back the runs' own angles")
    per_run = pd.DataFrame(per_run)
    base = runs.drop(columns=list(COLUMNS.keys() & set(runs.columns)))
    table = []
    for (method, cf), group in per_run.groupby(["method", "central_fraction"], sort=False):
        frame = base.merge(group.drop(columns=["method", "central_fraction"]), on="run")
        for col, name in COLUMNS.items():
            c = t9.compare(frame, column=col)["corrected"]
            fit = t9.fit_against_table10(frame, column=col)
            table.append({"method": method, "central fraction": cf, "angle": name, "RMSE": c["rmse_deg"],
                          "bias": c["bias_deg"], "RMSE less bias": c["rmse_less_bias_deg"],
                          "F effect / Eq. 2": fit["F_effect_ratio"], "F p": next(
                              a["p"] for a in fit["anova"] if a["source"] == "F"),
                          "pred. R2 reduced": fit["reduced"]["fit"].get("pred_r2"),
                          "avalanche maxima used": int((group["rule"] == "max_before_collapse").sum())
                          if col == "angle_deg" else None})
    table = pd.DataFrame(table)
    print(t9.markdown(table.astype(object).where(table.notna(), "-")))
    if args.json:
        from seedcal.jsonio import dumps     # strict: a missing value is null, never NaN
        args.json.write_text(dumps({"command": sys.argv, "machine": describe(), "own_estimator_max_diff_deg": worst,
                                    "runs": per_run.to_dict(orient="records"),
                                    "comparison": table.to_dict(orient="records")}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
