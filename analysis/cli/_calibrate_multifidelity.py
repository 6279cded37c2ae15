"""``seedcal calibrate --design multifidelity``: its options, their checks, and the run
(`analysis.calibration.multifidelity.calibrate_multifidelity` does the work)."""
from __future__ import annotations

import math
import sys

from analysis.calibration.files import CalibrationIncomplete
from analysis.cli._common import number_assignments
from analysis.evaluators.registry import make_evaluator
from seedcal.errors import InputError
from seedcal.jsonio import dumps


def add_arguments(p) -> None:
    g = p.add_argument_group("--design multifidelity (co-kriging of a cheap and an expensive fidelity)")
    g.add_argument("--budget-cpu-h", type=float, default=None, metavar="H",
                   help="CPU hours the multi-fidelity design may spend (declared costs per run)")
    g.add_argument("--low-fidelity", metavar="SPEC", default=None,
                   help="evaluator of the cheap fidelity (default: dem -> preset smoke; synthetic -> fidelity=low; "
                        "other -> an invented biased sibling)")
    g.add_argument("--fidelity-cost", action="append", default=None, metavar="LEVEL=S",
                   help="CPU seconds per run of low or high (repeat; default the evaluators' cost_s)")
    g.add_argument("--max-high", type=int, default=None, metavar="N", help="at most N high-fidelity runs (default 5)")


def check_options(args) -> bool:
    """True for ``--design multifidelity``; its options with another design are an InputError."""
    if args.design == "multifidelity":
        if args.budget is not None or args.batch is not None:
            raise InputError(f"--{'budget' if args.budget is not None else 'batch'}: applies to --design adaptive "
                             f"only (--design multifidelity takes --budget-cpu-h)")
        return True
    given = [o for o, v in (("--budget-cpu-h", args.budget_cpu_h), ("--low-fidelity", args.low_fidelity),
                            ("--fidelity-cost", args.fidelity_cost), ("--max-high", args.max_high)) if v is not None]
    if given:
        raise InputError(f"{given[0]}: applies to --design multifidelity only")
    return False


def run_cli(args, evaluator, fixed) -> int:
    """``seedcal calibrate --design multifidelity``: exit 0 done, 1 runs failed (InputError: 2, by the CLI)."""
    if args.budget_cpu_h is None:
        raise InputError("--design multifidelity: give --budget-cpu-h H (CPU hours the design may spend)")
    if not (math.isfinite(args.budget_cpu_h) and args.budget_cpu_h > 0):
        raise InputError(f"--budget-cpu-h: must be a positive number of hours, got {args.budget_cpu_h!r}")
    costs = number_assignments(args.fidelity_cost, "--fidelity-cost") if args.fidelity_cost else {}
    bad = [k for k in costs if k not in ("low", "high")]
    if bad:
        raise InputError(f"--fidelity-cost {bad[0]}=...: the levels are low and high")
    from analysis.calibration.multifidelity import calibrate_multifidelity  # (statsmodels: not for --help)
    low = make_evaluator(args.low_fidelity) if args.low_fidelity else None
    try:
        res = calibrate_multifidelity(args.dir, evaluator, low, budget_cpu_s=3600.0 * args.budget_cpu_h, costs=costs,
                                      target=args.target, target_sd=args.target_sd, fixed=fixed,
                                      response=getattr(args, "response", None),
                                      tolerance=args.tolerance or 0.0,
                                      max_high=5 if args.max_high is None else args.max_high,
                                      workers=args.workers, seed=args.seed)
    except CalibrationIncomplete as exc:
        print(f"seedcal calibrate: {exc}", file=sys.stderr)
        return 1
    sys.stdout.write((dumps(res.to_dict()) if args.json else res.summary()) + "\n")
    return 0
