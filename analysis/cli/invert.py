"""`seedcal invert`: invert a fitted response surface to a measured target (analysis.stats.inversion)."""
from __future__ import annotations

import dataclasses
import sys

from analysis.cli._common import factor_arguments, model_argument, read_data
from seedcal.atomic import write_text
from seedcal.errors import InputError
from seedcal.jsonio import dumps

HELP = "invert a fitted response surface to a target value: solutions, the whole solution set, identifiability"


def _pair(spec: str, option: str) -> tuple[str, str]:
    name, eq, value = (spec or "").partition("=")
    if not eq or not name.strip() or not value.strip():
        raise InputError(f"{option} {spec!r}: expected NAME=VALUE")
    return name.strip(), value.strip()


def _number_or_label(v: str):
    try:
        return float(v)
    except ValueError:
        return v


def _float(v: str, option: str) -> float:
    try:
        return float(v)
    except ValueError:
        raise InputError(f"{option} {v!r}: not a number") from None


def register(sub):
    p = sub.add_parser("invert", help=HELP, description=HELP + ". Several responses: give --response and "
                       "--target in pairs (joint inversion).")
    p.add_argument("data", metavar="DATA.csv", help="results table (one row per run)")
    p.add_argument("--response", action="append", required=True, metavar="COL", help="response column (repeatable)")
    p.add_argument("--target", action="append", required=True, metavar="VALUE",
                   help="target of the matching --response [response units] (repeatable)")
    p.add_argument("--target-sd", action="append", metavar="SD",
                   help="standard uncertainty of the target [response units]: once for all, or once per response")
    p.add_argument("--fix", action="append", default=[], metavar="NAME=VALUE",
                   help="hold a factor at a value [natural units] or a categorical level")
    p.add_argument("--bound", action="append", default=[], metavar="NAME=LOW:HIGH",
                   help="search range of a free factor [natural units] (default: its design range)")
    p.add_argument("--factor", action="append", default=[], metavar="NAME[=LOW:HIGH]",
                   help="a factor (repeatable): NAME, NAME=LOW:HIGH (coded -1/+1) or NAME=a,b,c (categorical); "
                   "given, these are the factors and other columns are left out (with a note)")
    p.add_argument("--model", default="quadratic", help="linear, 2fi, quadratic (default), cubic, or terms E,F,E*F")
    p.add_argument("--surrogate", choices=("quadratic", "gp"), default="quadratic",
                   help="surface to invert: the --model response surface (default) or a Gaussian process "
                   "(analysis.stats.gp; its intervals are credible/predictive intervals)")
    p.add_argument("--kernel", default="matern52", help="GP kernel: matern52 (default), matern32, rbf")
    p.add_argument("--restarts", type=int, default=5, help="GP likelihood restarts (default 5)")
    p.add_argument("--alpha", type=float, default=0.05, help="1 - confidence level of intervals (default 0.05)")
    p.add_argument("--solutions", type=int, default=10, help="ranked solutions reported (default 10)")
    p.add_argument("--seed", type=int, default=0, help="seed of the search's starting points (default 0)")
    p.add_argument("--out", metavar="FILE.json", help="also write the JSON result to this file (atomically)")
    p.add_argument("--json", action="store_true", help="print one strict JSON object")
    p.set_defaults(handler=run)


def run(args) -> int:
    from analysis.stats.inversion import invert
    from analysis.stats.rsm import fit_response_surface

    responses, targets = list(args.response), list(args.target)
    if len(responses) != len(targets):
        raise InputError(f"--response given {len(responses)} times but --target {len(targets)} times (give them in pairs)")
    if len(set(responses)) != len(responses):
        raise InputError("--response: a response is given twice")
    tvals = [_float(t, "--target") for t in targets]
    sds = None
    if args.target_sd:
        if len(args.target_sd) not in (1, len(responses)):
            raise InputError(f"--target-sd given {len(args.target_sd)} times for {len(responses)} responses "
                             f"(give it once, or once per response)")
        vals = [_float(s, "--target-sd") for s in args.target_sd]
        sds = vals * len(responses) if len(vals) == 1 else vals
    frame, sidecar = read_data(args.data)
    for r in responses:
        if r not in frame.columns:
            raise InputError(f"{args.data}: no response column {r!r} (columns: {', '.join(map(str, frame.columns))})")
    factors, factor_notes = factor_arguments(frame, args.factor, sidecar, responses)
    model = model_argument(args.model)
    if args.surrogate == "gp":
        from analysis.stats.gp import fit_gaussian_process
        if args.restarts < 0:
            raise InputError(f"--restarts {args.restarts}: must be >= 0")
        fits = [fit_gaussian_process(frame, r, factors=factors, sidecar=sidecar, kernel=args.kernel,
                                     n_restarts=args.restarts, seed=max(args.seed, 0), where=args.data)
                for r in responses]
    else:
        fits = [fit_response_surface(frame, r, factors=factors, model=model, sidecar=sidecar, where=args.data)
                for r in responses]
    fixed = {}
    for s in args.fix:
        name, value = _pair(s, "--fix")
        if name in fixed:
            raise InputError(f"--fix {name!r} given twice")
        fixed[name] = _number_or_label(value)
    bounds = {}
    for s in args.bound:
        name, rng = _pair(s, "--bound")
        if name in bounds:
            raise InputError(f"--bound {name!r} given twice")
        lo, colon, hi = rng.partition(":")
        if not colon:
            raise InputError(f"--bound {s!r}: expected NAME=LOW:HIGH")
        bounds[name] = (_float(lo, "--bound"), _float(hi, "--bound"))
    res = invert(fits if len(fits) > 1 else fits[0], tvals if len(fits) > 1 else tvals[0], fixed=fixed,
                 bounds=bounds or None, target_sd=(sds if len(fits) > 1 else sds[0]) if sds else None,
                 alpha=args.alpha, max_solutions=args.solutions, seed=args.seed)
    if args.surrogate != "gp":  # the columns a named factor set leaves out
        factor_notes += [n for n in getattr(fits[0], "notes", []) if n.startswith("column(s) not used")]
    if factor_notes:
        res = dataclasses.replace(res, notes=tuple(factor_notes) + tuple(res.notes))
    out = res.to_dict()
    text = dumps(out)
    if args.out:
        write_text(args.out, dumps(out, indent=2) + "\n")
    if args.json:
        sys.stdout.write(text + "\n")
    else:
        sys.stdout.write(res.summary() + "\n")
    return 0
