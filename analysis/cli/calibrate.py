"""`seedcal calibrate`: the study's calibration from screening to report (`analysis.calibration.workflow`).

With no arguments: the built-in default, seedcal's DEM drum on its default preset (smoke), with
as many worker processes as CPUs; the output's banner says what that preset is (DEFAULT_REASON).
"""
from __future__ import annotations

import sys

from analysis.calibration.defaults import (  # one set of defaults: the API's
    DEFAULT_EVALUATOR,
    DEFAULT_IF_UNREACHABLE,
    DEFAULT_MODEL,
    IF_UNREACHABLE,
    MODELS,
    default_workers,
)
from analysis.calibration.defaults import DEFAULT_EVALUATOR_REASON as DEFAULT_REASON

HELP = "calibrate contact parameters: screening, narrowing, Box-Behnken, fit, inversion, validation, report"


def register(sub):
    p = sub.add_parser(
        "calibrate", help=HELP,
        description=HELP + ". Every stage is a campaign in its own sub-folder of --dir: rerun the same command "
        "to resume after an interruption. Exit 0 when done (also at the closest achievable point when the target is out "
        "of reach, said plainly), 2 on bad input (and on an unreachable target with --if-unreachable error: the runs "
        "already recorded are kept), 1 when runs failed.")
    p.add_argument("--evaluator", metavar="SPEC",
                   help="dem[,preset=NAME][,config=FILE.toml] (the default: dem, preset smoke) | surface:FIT.json[,noise=SD] | "
                        "study[,noise=SD] (the study's full quadratic fitted to Table 9, with the SD of its centre "
                        "replicates as noise: seconds instead of minutes)")
    p.add_argument("--preset", metavar="NAME", help="DEM preset (implies --evaluator dem), e.g. smoke, quick, reference, paper")
    p.add_argument("--target", type=float, metavar="DEG",
                   help="physical dynamic angle of repose to match [deg] (default: the study's 38.6 at 10 r/min, 304, 30 %%)")
    p.add_argument("--target-sd", type=float, metavar="SD",
                   help="standard uncertainty of the target [deg] (for the mean of n repeats with SD s: s/sqrt(n)); "
                        "not published by the study")
    p.add_argument("--fix", action="append", default=None, metavar="NAME=VALUE",
                   help="hold a free parameter at VALUE for the inversion (default: G=0.01 as the study), or another "
                        "evaluator parameter in every run; repeat; --fix none fixes nothing")
    p.add_argument("--design", choices=("box_behnken", "central_composite", "adaptive", "multifidelity"),
                   default="box_behnken",
                   help="design over the narrowed ranges (default box_behnken; CCD face-centred; adaptive: a "
                        "sequential design toward the target, fitted by a Gaussian process; multifidelity: cheap "
                        "and expensive runs in one co-kriging, --budget-cpu-h)")
    p.add_argument("--budget", type=int, default=None, metavar="N",
                   help="--design adaptive: runs of the design stage (default 17, the Box-Behnken's)")
    p.add_argument("--batch", type=int, default=None, metavar="K",
                   help="--design adaptive: runs chosen per step (default 1)")
    p.add_argument("--tolerance", type=float, default=None, metavar="FRACTION",
                   help="--design adaptive: stop when the credible band covers at most this share of the box "
                        "(default 0: spend the budget)")
    p.add_argument("--response", default=None, metavar="NAME",
                   help="response to calibrate (default: the evaluator's; the DEM's is angle_mean_deg, the steady "
                        "mean, as the study read its EDEM runs off the stable stage's profile; angle_deg is the "
                        "maximum before collapse where the bed avalanches, the definition of the physical target)")
    p.add_argument("--model", choices=MODELS, default=DEFAULT_MODEL,
                   help="the quadratic inverted and validated against: reduced (default: backward elimination, "
                        "alpha out 0.1, hierarchical, as the study inverted Equation 2) or full")
    p.add_argument("--validation-repeats", type=int, default=None, metavar="N",
                   help="validation runs (packings) at the chosen parameters, >= 3 (default: the study's 5)")
    p.add_argument("--if-unreachable", choices=IF_UNREACHABLE, default=DEFAULT_IF_UNREACHABLE,
                   help="when the fitted surface cannot reach the target: closest (default: validate the closest "
                        "achievable point and say so in the output, the JSON's reachable: false and the report, as "
                        "seedcal invert reports it) or error (exit 2 with one line; the report of the stages run is "
                        "written)")
    p.add_argument("--allow-slipping", action="store_true",
                   help="go on when most screening beds slip on the wall (default: stop with exit 2 and advice)")
    p.add_argument("--dir", default="calibration", metavar="DIR", help="calibration folder (default ./calibration)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="local worker processes (default: one per CPU for the DEM, 1 for surface evaluators)")
    p.add_argument("--seed", type=int, default=0, metavar="N", help="calibration seed (default 0)")
    p.add_argument("--no-report", action="store_true", help="do not write report.html")
    p.add_argument("--json", action="store_true", help="print one strict JSON object")
    from analysis.cli._calibrate_stages import add_arguments  # --stage walls, --conditions (4.3.6, joint)
    add_arguments(p)
    from analysis.cli._calibrate_multifidelity import add_arguments as add_multifidelity  # --budget-cpu-h, ...
    add_multifidelity(p)
    p.set_defaults(handler=run)


def _adaptive(args):
    from seedcal.errors import InputError
    given = {k: v for k, v in (("budget", args.budget), ("batch_size", args.batch), ("tolerance", args.tolerance))
             if v is not None}
    if given and args.design != "adaptive":
        raise InputError(f"--{next(iter(given)).replace('_size', '')}: applies to --design adaptive only")
    return given or None


def _fixed(items):
    from analysis.cli._common import number_assignments
    if items is None:
        return None
    if [i.strip().lower() for i in items] == ["none"]:
        return {}
    return number_assignments(items, "--fix")


def _stating_slip(progress, note):
    """`progress` that first writes the drum's slip criterion (`dem_core.slip`) on stderr, when
    the first stage starts: before the first run, after every input check (a refused input
    keeps its one-line error)."""
    said = []

    def stage(name):
        if not said:
            sys.stderr.write(f"seedcal calibrate: {note}\n")
            said.append(True)
        return progress(name)
    return stage


def default_evaluator_spec() -> str:
    """The evaluator of a bare ``seedcal calibrate`` (see DEFAULT_REASON)."""
    return DEFAULT_EVALUATOR


def expected_runs(args) -> dict:
    """Runs each stage of the main calibration will evaluate, for the overall count and ETA: the
    study's screening plan, the design's size (it does not depend on the narrowed ranges) and the
    validation repeats. An estimate where the evaluator's domain drops screening levels; each
    stage's campaign gives its own count when it starts."""
    from analysis.study import study_parameters, study_target
    from doe.box_behnken import box_behnken
    from doe.central_composite import central_composite
    from doe.factors import Factor
    from doe.single_factor import single_factor

    params = study_parameters()
    sf = single_factor([Factor(p.name, p.levels[0], p.levels[-1], levels=p.levels) for p in params],
                       baseline={p.name: p.baseline for p in params}, shared_baseline="per_factor")
    box = [Factor(p.name, p.levels[0], p.levels[-1]) for p in params]
    if args.design == "adaptive":
        from analysis.calibration.adaptive import ADAPTIVE_DEFAULTS
        n_design = args.budget or ADAPTIVE_DEFAULTS["budget"]
    elif args.design == "central_composite":
        n_design = len(central_composite(box, alpha="face").frame)
    else:
        n_design = len(box_behnken(box).frame)
    return {"screening": len(sf.frame), "design": n_design,
            "validation": args.validation_repeats or study_target()["repeats"]}


def run(args) -> int:
    from analysis.calibration.files import CalibrationIncomplete
    from analysis.calibration.workflow import calibrate
    from analysis.evaluators.registry import make_evaluator
    from seedcal.errors import InputError
    from seedcal.jsonio import dumps
    from seedcal.progress import RunProgress

    # --preset alone asks for the DEM (only it has presets)
    spec = args.evaluator or ("dem" if args.preset is not None else default_evaluator_spec())
    if args.preset is not None:
        if not spec.startswith("dem"):
            raise InputError(f"--preset {args.preset}: only the dem evaluator has presets (evaluator {spec})")
        if "preset=" in spec:
            raise InputError("--preset: the evaluator spec already names a preset")
        spec = f"{spec},preset={args.preset}"
    evaluator = make_evaluator(spec)
    defaulted = args.evaluator is None and args.preset is None
    if args.workers is None:
        args.workers = default_workers(evaluator)
    if args.workers < 1:
        raise InputError(f"--workers: must be >= 1, got {args.workers}")

    from analysis.cli import _calibrate_stages
    banner = f"evaluator: {getattr(evaluator, 'spec', None) or spec}" + (f" ({DEFAULT_REASON})" if defaulted else "")
    if not args.json:  # at the start, so that a log shows what runs before the first stage ends
        sys.stdout.write(banner + "\n")
        sys.stdout.flush()
    # progress on stderr: a bar on a terminal, else lines with the overall count and ETA (a log)
    progress = None if args.json else RunProgress(
        _calibrate_stages.expected_runs(args) if _calibrate_stages.wanted(args) else expected_runs(args),
        growing={"design"} if args.design == "adaptive" else (), label="seedcal calibrate")
    from analysis.cli._common import no_empty_folder_left
    if progress is not None and hasattr(evaluator, "slip_criterion"):
        progress = _stating_slip(progress, evaluator.slip_criterion(args.target).note)
    if _calibrate_stages.wanted(args):  # --stage walls / --conditions: analysis/cli/_calibrate_stages.py
        with no_empty_folder_left(args.dir):
            return _calibrate_stages.run_stage(args, evaluator, _fixed(args.fix), progress)
    from analysis.cli._calibrate_multifidelity import check_options, run_cli
    if check_options(args):
        with no_empty_folder_left(args.dir):
            return run_cli(args, evaluator, _fixed(args.fix))
    try:
        with no_empty_folder_left(args.dir):   # a refused input leaves no empty --dir behind
            res = calibrate(args.dir, evaluator, target=args.target, target_sd=args.target_sd, fixed=_fixed(args.fix),
                            design=args.design, model=args.model, response=args.response,
                            validation_repeats=args.validation_repeats, workers=args.workers,
                            seed=args.seed, report=not args.no_report, progress=progress,
                            if_unreachable=args.if_unreachable, adaptive=_adaptive(args),
                            allow_slipping=args.allow_slipping)
    except CalibrationIncomplete as exc:
        print(f"seedcal calibrate: {exc}", file=sys.stderr)
        return 1
    if args.json:
        d = res.to_dict()
        d["evaluator"]["defaulted"] = defaulted
        d["evaluator"]["banner"] = banner
        sys.stdout.write(dumps(d) + "\n")
    else:
        sys.stdout.write(res.summary() + "\n")
    return 0
