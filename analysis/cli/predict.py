"""`seedcal predict`: predictions of a fitted response surface at given points, with confidence
and prediction intervals (`ResponseSurfaceFit.predict`; Design-Expert's "Point prediction")."""
from __future__ import annotations

import sys
from typing import TYPE_CHECKING

from analysis.cli.fit import add_surface_arguments, surfaces_from_arguments
from seedcal.atomic import check_writable, write_text
from seedcal.errors import InputError
from seedcal.jsonio import dumps
from seedcal.provenance import stamp

if TYPE_CHECKING:   # pandas is imported where a command runs, not to build the parser
    import pandas as pd

HELP = "predict a fitted response surface at given points, with confidence and prediction intervals"


def register(sub):
    p = sub.add_parser("predict", help=HELP, description=HELP + ". The surface is fitted as by seedcal fit; "
                       "points are in natural units (--coded: coded units).")
    add_surface_arguments(p)
    p.add_argument("--at", action="append", default=[], metavar="E=0.02,F=0.4,...",
                   help="one point: a value for every factor (repeatable)")
    p.add_argument("--points", metavar="POINTS.csv", help="points, one per row, a column per factor")
    p.add_argument("--coded", action="store_true", help="the points are in coded units (-1..+1)")
    p.add_argument("--alpha", type=float, default=0.05, help="1 - confidence level of the intervals (default 0.05)")
    p.add_argument("--out", metavar="FILE.json", help="also write the JSON object to this file (atomically)")
    p.add_argument("--json", action="store_true", help="print one strict JSON object")
    p.set_defaults(handler=run)


def _value(text: str):
    try:
        return float(text)
    except ValueError:
        return text.strip()


def points_argument(specs, option: str = "--at") -> pd.DataFrame:
    """``["E=0.02,F=0.4", ...]`` -> one row per spec; a name given twice is refused."""
    rows = []
    for spec in specs:
        row = {}
        for item in str(spec).split(","):
            name, eq, value = item.partition("=")
            name = name.strip()
            if not eq or not name or not value.strip():
                raise InputError(f"{option} {spec!r}: expected NAME=VALUE,NAME=VALUE,...")
            if name in row:
                raise InputError(f"{option} {spec!r}: {name!r} given twice")
            row[name] = _value(value)
        rows.append(row)
    import pandas as pd
    return pd.DataFrame(rows)


def run(args) -> int:
    import pandas as pd

    from doe.plan import read_table

    if args.out:
        check_writable(args.out)
    if bool(args.at) == bool(args.points):
        raise InputError("give the points with --at (repeatable) or --points FILE.csv (one of them)")
    if not (0 < args.alpha < 1):
        raise InputError(f"--alpha {args.alpha!r}: must be between 0 and 1")
    points = points_argument(args.at) if args.at else read_table(args.points, what="points file")[0]
    (fit,), _, _ = surfaces_from_arguments(args, [args.response])
    where = args.points or "--at"
    names = [f.name for f in fit.factors]
    missing = [n for n in names if n not in points.columns]
    if missing:
        raise InputError(f"{where}: no value for factor {missing[0]!r} (factors: {', '.join(names)})")
    extra = [c for c in points.columns if c not in names]
    if args.at and extra:
        raise InputError(f"--at: {extra[0]!r} is not a factor (factors: {', '.join(names)})")
    pts = points[names].reset_index(drop=True)
    pred = fit.predict_coded(pts, alpha=args.alpha) if args.coded else fit.predict(pts, alpha=args.alpha)
    table = pd.concat([pts, pred.reset_index(drop=True)], axis=1)
    records = table.astype(object).where(table.notna(), None).to_dict(orient="records")
    out = {"response": fit.response, "model": fit.model, "terms": list(fit.terms), "alpha": args.alpha,
           "coded": bool(args.coded), "transform": fit.transform, "points": records,
           "adequacy": {"adequate": fit.adequacy["adequate"], "verdict": fit.adequacy["verdict"]},
           "notes": list(fit.notes),
           "provenance": stamp({"data": str(args.data), "response": fit.response, "terms": list(fit.terms),
                                "alpha": args.alpha, "points": records})}
    if args.out:
        write_text(args.out, dumps(out, indent=2) + "\n")
    if args.json:
        sys.stdout.write(dumps(out) + "\n")
        return 0
    conf = f"{100 * (1 - args.alpha):g} %"
    sys.stdout.write(f"Predictions of {fit.response} ~ {fit.model} ({fit.n_runs} runs), {conf} CI and PI"
                     + (" (coded points)" if args.coded else "") + "\n")
    sys.stdout.write("Model: " + fit.adequacy["verdict"] + "\n")
    sys.stdout.write(table.to_string(index=False, na_rep="", float_format=lambda v: f"{v:.6g}") + "\n")
    for n in fit.notes:
        sys.stdout.write(f"note: {n}\n")
    return 0
