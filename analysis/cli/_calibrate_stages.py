"""`seedcal calibrate --stage walls | --conditions table2|FILE.csv`: the stages after the main one.

Kept out of analysis/cli/calibrate.py (which only adds these options and hands over): the wall
rolling friction of the study's step 4.3.6 (`analysis.calibration.wall_rolling`, folder DIR/4_walls) and
the joint calibration over drum conditions (`analysis.calibration.joint`, folder DIR/5_joint).
When DIR holds a finished calibration, the wall stage holds its calibrated parameters.
"""
from __future__ import annotations

import sys


def add_arguments(p) -> None:
    g = p.add_argument_group("further stages (the study's 4.3.6; joint calibration over drum conditions)")
    g.add_argument("--stage", choices=("main", "walls", "joint"), default="main",
                   help="main: screening .. validation (default); walls: the seed-wall rolling friction of Q235 and "
                        "ABS by single-factor sweeps against their physical angles (4.3.6; needs an evaluator that "
                        "sets the wall: dem or synthetic), in DIR/4_walls, holding DIR's calibrated parameters when "
                        "DIR is a finished calibration, else the study's; joint: see --conditions")
    g.add_argument("--walls", default="Q235,ABS", metavar="LIST", help="walls of --stage walls (default Q235,ABS)")
    g.add_argument("--angle", action="append", default=None, metavar="WALL=DEG",
                   help="physical angle of a wall at the baseline 10 r/min, 30 %% (default: the study's Table 2; "
                        "repeat)")
    g.add_argument("--levels", metavar="LIST", help="rolling-friction levels swept (default 0.01,0.02,0.03,0.04,0.05)")
    g.add_argument("--repeats", type=int, default=1, metavar="N", help="runs (packings) per level (default 1)")
    g.add_argument("--crossing", choices=("linear", "quadratic", "interpolate"), default="linear",
                   help="how the sweep meets the angle: fitted line (default) or quadratic with a confidence "
                        "interval, or interpolation of the level means")
    g.add_argument("--conditions", metavar="table2|FILE.csv",
                   help="joint calibration (implies --stage joint) over drum conditions with measured angles: the "
                        "study's Table 2 rows of the confectionary seed, or a CSV with speed_rpm, wall, fill_percent, "
                        "angle_deg[, angle_sd_deg]; in DIR/5_joint")


def wanted(args) -> bool:
    return args.stage != "main" or args.conditions is not None


def expected_runs(args) -> dict | None:
    """Runs per wall of --stage walls (levels x repeats), for the overall count and ETA of
    `seedcal.progress.RunProgress`; None for the joint stage (its conditions count as they start)."""
    if args.conditions is not None or args.stage != "walls":
        return None
    if args.levels:
        n_levels = len({v.strip() for v in args.levels.split(",") if v.strip()})
    else:
        from seedcal import data as sdata
        n_levels = len(set(sdata.load_properties("single_factor_levels")["factors"]["E"]["levels"]))
    return {w.strip(): n_levels * max(args.repeats, 1) for w in args.walls.split(",") if w.strip()}


def _angles(items):
    from analysis.cli._common import number_assignments
    return number_assignments(items, "--angle", "WALL=DEG (e.g. Q235=36.2)")


def run_stage(args, evaluator, fixed, progress) -> int:
    """Run the stage asked for; print its summary or one JSON object."""
    from analysis.calibration.files import CalibrationIncomplete, RESULT_NAME
    from doe.campaign import campaign_folder
    from seedcal.errors import InputError
    from seedcal.jsonio import dumps

    stage = "joint" if args.conditions is not None else args.stage
    if stage == "walls" and args.conditions is not None:
        raise InputError("--conditions belongs to the joint stage, not --stage walls")
    d = campaign_folder(args.dir)   # created if missing; its parent must exist
    try:
        if stage == "walls":
            from analysis.calibration.wall_rolling import WALLS_DIR, calibrate_wall_rolling
            levels = None
            if args.levels:
                try:
                    levels = [float(v) for v in args.levels.split(",")]
                except ValueError:
                    raise InputError(f"--levels {args.levels!r}: not comma-separated numbers") from None
            res = calibrate_wall_rolling(d / WALLS_DIR, evaluator, walls=[w for w in args.walls.split(",") if w.strip()],
                                         angles=_angles(args.angle), target_sd=args.target_sd, levels=levels,
                                         repeats=args.repeats,
                                         calibration=d if (d / RESULT_NAME).is_file() else None,
                                         fixed=fixed or None, method=args.crossing, workers=args.workers,
                                         seed=args.seed, progress=progress, response=args.response)
        else:
            from analysis.calibration.joint import JOINT_DIR, calibrate_joint
            res = calibrate_joint(d / JOINT_DIR, evaluator, args.conditions or "table2", fixed=fixed or None,
                                  workers=args.workers, seed=args.seed, progress=progress,
                                  response=args.response)
    except CalibrationIncomplete as exc:
        print(f"seedcal calibrate: {exc}", file=sys.stderr)
        return 1
    report = None
    if (d / RESULT_NAME).is_file() and not args.no_report:  # the calibration's report gains the stage's section
        from analysis.report_folder import report_directory
        report = str(report_directory(d))
    if args.json:
        out = res.to_dict()
        out["report"] = report
        sys.stdout.write(dumps(out) + "\n")
    else:
        sys.stdout.write(res.summary() + "\n" + (f"Report: {report}\n" if report else ""))
    return 0
