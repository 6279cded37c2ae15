"""`seedcal report DIR --out report.html`: the self-contained HTML report of a calibration folder
(or of a `seedcal reproduce --out` folder). Evaluates nothing (`analysis.report_folder.report_directory`)."""
from __future__ import annotations

import sys

HELP = "write the self-contained HTML report of a calibration (or reproduce --out) folder"


def register(sub):
    p = sub.add_parser("report", help=HELP, description=HELP + ". Figures are embedded; nothing is evaluated.")
    p.add_argument("dir", metavar="DIR", help="a seedcal calibrate --dir folder, or a seedcal reproduce --out folder")
    p.add_argument("--out", metavar="FILE.html", help="output file (default DIR/report.html), written atomically")
    p.add_argument("--json", action="store_true", help="print one strict JSON object ({\"report\": path})")
    p.set_defaults(handler=run)


def run(args) -> int:
    from analysis.report_folder import report_directory
    from seedcal.atomic import check_writable
    from seedcal.jsonio import dumps

    if args.out:
        check_writable(args.out)
    _check_saved_files(args.dir)
    path = report_directory(args.dir, args.out)
    if args.json:
        sys.stdout.write(dumps({"report": str(path), "bytes": path.stat().st_size}) + "\n")
    else:
        sys.stdout.write(f"wrote {path}\n")
    return 0


# what report_directory reads from each saved file (top-level keys)
_SAVED_KEYS = {"calibration.json": ("evaluator", "parameters", "target", "validation", "validation_summary"),
               "calibration.config.json": ("design", "window", "seed"),
               "reproduce.json": ()}


def _check_saved_files(directory) -> None:
    """A damaged saved file (not JSON, not UTF-8, not an object, a key missing) is bad input
    naming the file (exit 2), not an internal error half-way through the report."""
    import json
    from pathlib import Path

    from seedcal.errors import InputError
    for name, keys in _SAVED_KEYS.items():
        path = Path(directory) / name
        if not path.is_file():
            continue
        try:
            doc = json.loads(path.read_bytes().decode("utf-8"))
        except (OSError, UnicodeDecodeError, ValueError) as exc:
            raise InputError(f"{path}: not a readable JSON file ({' '.join(str(exc).split())[:120]}); "
                             f"rerun the command that wrote it") from None
        missing = [k for k in keys if not isinstance(doc, dict) or k not in doc]
        if missing:
            raise InputError(f"{path}: damaged (no {missing[0]!r} entry); rerun the command that wrote it")
