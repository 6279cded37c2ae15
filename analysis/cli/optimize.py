"""`seedcal optimize`: numerical optimisation of fitted surfaces with desirability goals
(`analysis.stats.desirability.optimize`; Design-Expert's "Optimization: numerical").

Each ``--goal`` names a response and its goal: ``maximize``, ``minimize``, ``target:T`` or
``in_range``, then optional ``,low=L,high=U`` (default: the response's observed range, as
Design-Expert), ``,weight=W`` (both sides) or ``,weight_low=S,weight_high=T`` (0.1..10, 1 a linear
ramp) and ``,importance=R`` (1..5, default 3).
"""
from __future__ import annotations

import sys

from analysis.cli.fit import add_surface_arguments, surfaces_from_arguments
from seedcal.atomic import check_writable, write_text
from seedcal.errors import InputError
from seedcal.jsonio import dumps

HELP = "find the factor settings that best meet desirability goals (maximize, minimize, target, in range)"
_KINDS = {"maximize": "maximize", "max": "maximize", "minimize": "minimize", "min": "minimize",
          "target": "target", "in_range": "in_range", "range": "in_range", "in-range": "in_range"}
_KEYS = ("low", "high", "weight", "weight_low", "weight_high", "importance")


def register(sub):
    p = sub.add_parser("optimize", help=HELP, description=HELP + ". Example: --goal angle_deg=target:38.6 "
                       "--goal yield=maximize,importance=5. The surfaces are fitted as by seedcal fit.")
    add_surface_arguments(p, response=False)
    p.add_argument("--goal", action="append", required=True, metavar="RESP=GOAL[,KEY=VALUE]",
                   help="a response's goal: maximize, minimize, target:T or in_range, then optional low=, high=, "
                   "weight= (or weight_low=, weight_high=), importance= (1..5) (repeatable, one per response)")
    p.add_argument("--fix", action="append", default=[], metavar="NAME=VALUE",
                   help="hold a factor at a value [natural units] or a categorical level")
    p.add_argument("--bound", action="append", default=[], metavar="NAME=LOW:HIGH",
                   help="search range of a free factor [natural units] (default: its design range)")
    p.add_argument("--starts", type=int, default=32, help="starting points of the search (default 32)")
    p.add_argument("--solutions", type=int, default=10, help="distinct optima reported (default 10)")
    p.add_argument("--seed", type=int, default=0, help="seed of the starting points (default 0)")
    p.add_argument("--alpha", type=float, default=0.05, help="1 - confidence of the prediction intervals")
    p.add_argument("--out", metavar="FILE.json", help="also write the JSON object to this file (atomically)")
    p.add_argument("--json", action="store_true", help="print one strict JSON object")
    p.set_defaults(handler=run)


def _number(text: str, what: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise InputError(f"{what}: {text!r} is not a number") from None


def parse_goal(spec: str) -> tuple[str, str, float | None, dict]:
    """``RESP=GOAL[:T][,KEY=VALUE...]`` -> (response, kind, target, options)."""
    name, eq, rest = str(spec).partition("=")
    name = name.strip()
    if not eq or not name or not rest.strip():
        raise InputError(f"--goal {spec!r}: expected RESPONSE=GOAL (maximize, minimize, target:T, in_range)")
    head, *opts = [x.strip() for x in rest.split(",")]
    kind_text, colon, target_text = head.partition(":")
    kind = _KINDS.get(kind_text.strip().lower())
    if kind is None:
        raise InputError(f"--goal {spec!r}: unknown goal {kind_text!r} (maximize, minimize, target:T, in_range)")
    target = None
    if kind == "target":
        if not colon:
            raise InputError(f"--goal {spec!r}: goal target needs its value (target:T)")
        target = _number(target_text, f"--goal {spec!r}")
    elif colon:
        raise InputError(f"--goal {spec!r}: only the goal target takes a value")
    options = {}
    for o in opts:
        k, eq2, v = o.partition("=")
        k = k.strip().lower()
        if not eq2 or k not in _KEYS:
            raise InputError(f"--goal {spec!r}: {o!r} is not KEY=VALUE with KEY one of {', '.join(_KEYS)}")
        if k in options:
            raise InputError(f"--goal {spec!r}: {k} given twice")
        options[k] = _number(v, f"--goal {spec!r}, {k}")
    return name, kind, target, options


def _pairs(items, option):
    out = {}
    for item in items:
        name, eq, value = item.partition("=")
        name = name.strip()
        if not eq or not name or not value.strip():
            raise InputError(f"{option} {item!r}: expected NAME=VALUE")
        if name in out:
            raise InputError(f"{option} {name!r} given twice")
        out[name] = value.strip()
    return out


def run(args) -> int:
    import numpy as np

    from analysis.stats.desirability import Goal, optimize

    if args.out:
        check_writable(args.out)
    parsed = [parse_goal(g) for g in args.goal]
    responses = [g[0] for g in parsed]
    if len(set(responses)) != len(responses):
        twice = next(r for r in responses if responses.count(r) > 1)
        raise InputError(f"--goal: response {twice!r} given two goals")
    for name, value in (("--starts", args.starts), ("--solutions", args.solutions)):
        if value < 1:
            raise InputError(f"{name} {value}: must be 1 or more")
    if not (0 < args.alpha < 1):
        raise InputError(f"--alpha {args.alpha!r}: must be between 0 and 1")
    fixed = {}
    for k, v in _pairs(args.fix, "--fix").items():
        try:
            fixed[k] = float(v)
        except ValueError:
            fixed[k] = v
    bounds = {}
    for k, v in _pairs(args.bound, "--bound").items():
        lo, colon, hi = v.partition(":")
        if not colon:
            raise InputError(f"--bound {k}={v}: expected NAME=LOW:HIGH")
        bounds[k] = (_number(lo, f"--bound {k}"), _number(hi, f"--bound {k}"))
    fits, frame, _ = surfaces_from_arguments(args, responses)
    goals, notes = [], []
    for (name, kind, target, o), _fit in zip(parsed, fits):
        y = np.asarray(frame[name], dtype=float)
        low, high = o.get("low", float(np.min(y))), o.get("high", float(np.max(y)))
        if "low" not in o or "high" not in o:
            notes.append(f"{name}: limits default to its observed range {float(np.min(y)):g}..{float(np.max(y)):g} "
                         f"(Design-Expert's default)")
        if target is not None and not low <= target <= high and ("low" not in o or "high" not in o):
            low, high = (min(low, target) if "low" not in o else low), (max(high, target) if "high" not in o else high)
            notes.append(f"{name}: limits widened to include the target {target:g}")
        w = o.get("weight")
        goals.append(Goal(name, kind, low, high, target=target,
                          weight_low=o.get("weight_low", w if w is not None else 1.0),
                          weight_high=o.get("weight_high", w if w is not None else 1.0),
                          importance=int(o.get("importance", 3)) if float(o.get("importance", 3)).is_integer()
                          else o["importance"]))
    res = optimize(fits, goals, fixed=fixed, bounds=bounds, n_starts=args.starts, seed=args.seed, alpha=args.alpha,
                   max_solutions=args.solutions)
    out = res.to_dict()
    out["notes"] = notes + out["notes"] + [n for f in fits for n in f.notes if n.startswith(("column(s) not used",
                                                                                              "factors not given"))][:2]
    out["adequacy"] = {f.response: f.adequacy["verdict"] for f in fits}
    if args.out:
        write_text(args.out, dumps(out, indent=2) + "\n")
    if args.json:
        sys.stdout.write(dumps(out) + "\n")
        return 0
    sys.stdout.write(res.summary() + "\n")
    for f in fits:
        sys.stdout.write(f"model of {f.response}: {f.adequacy['verdict']}\n")
    for n in notes:
        sys.stdout.write(f"note: {n}\n")
    return 0
