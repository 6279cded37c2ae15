"""`seedcal export`: a drum case (and a calibrated parameter set) for LIGGGHTS or as CSV tables
(dem_core.export)."""
from __future__ import annotations

import sys

from analysis.cli._common import no_empty_folder_left, output_folder
from seedcal.errors import InputError
from seedcal.jsonio import dumps

HELP = "export a drum case (materials, pairs, clump templates, drum) for LIGGGHTS, Yade or as CSV"

EPILOG = """\
--to liggghts writes a runnable LIGGGHTS-PUBLIC 3.8 deck (in.drum: materials as atom types,
Hertz-Mindlin with rolling_friction cdt, the drum as rotating STL meshes, multisphere clumps,
a dump of x y z radius for `seedcal angle`); run it with `liggghts -in in.drum` in DIR.
--to csv writes materials.csv, pairs.csv, templates.csv, template_<k>.csv, drum.csv.
Both write config.toml (the resolved configuration). Settings as `seedcal simulate`: the preset
(default smoke; with --calibration, the calibration's DEM preset, or paper for a calibration on
the study's surface), --config FILE.toml, --set NAME=VALUE, --seed N; --calibration DIR applies
the parameters a `seedcal calibrate` chose (its calibration.json). --to yade writes a Yade
script (drum_yade.py, `yade -n -x drum_yade.py`) with the same materials, clumps, drum and
initial bed, but without rolling friction (not mapped) and without periodic slices.
Differences between the codes' models are listed in the notes (docs/export.md).
"""

FORMATS = ("liggghts", "csv", "yade")


def register(sub):
    import argparse
    p = sub.add_parser("export", help=HELP, description=HELP + ".", epilog=EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--to", required=True, metavar="FORMAT", help="liggghts, csv or yade")
    p.add_argument("--preset", metavar="NAME", default=None, help="preset to start from (paper, reference, quick, smoke)")
    p.add_argument("--config", metavar="FILE.toml", help="TOML file of settings (docs/simulate-config.md)")
    p.add_argument("--set", metavar="NAME=VALUE", action="append", default=[], dest="sets",
                   help="override one setting (repeatable), e.g. --set drum.rpm=15")
    p.add_argument("--seed", type=int, metavar="N", help="random seed of the templates and insertion (run.seed)")
    p.add_argument("--calibration", metavar="DIR", help="a finished `seedcal calibrate` folder: use its chosen parameters")
    p.add_argument("--segments", type=int, metavar="N", help="facets around the drum's STL cylinder (default: "
                   "a gap to the cylinder of at most 2 %% of the smallest sphere radius)")
    p.add_argument("--out", metavar="DIR", required=True, help="folder to write into")
    p.add_argument("--json", action="store_true", help="print one strict JSON object")
    p.set_defaults(handler=run)


def _preset(args, calibration):
    if args.preset is not None:
        return args.preset, None
    if calibration is not None:
        fid = calibration.get("fidelity") or {}
        if fid.get("preset"):
            return fid["preset"], f"preset {fid['preset']}: the preset the calibration ran"
        if fid.get("kind") == "surface":
            return "paper", ("preset paper: the calibration ran on a response surface (the study's EDEM set-up), "
                             "whose seedcal counterpart is the paper preset")
    return (None if args.config else "smoke"), None


def run(args) -> int:
    from dem_core.export import export
    from dem_core.presets import load_config

    if args.to not in FORMATS:
        raise InputError(f"--to {args.to!r}: not one of {', '.join(FORMATS)}")
    if args.seed is not None and args.seed < 0:
        raise InputError(f"--seed: must be >= 0, got {args.seed}")
    output_folder(args.out)
    calibration, settings, warning = None, None, None
    if args.calibration:
        from analysis.calibration.files import chosen_settings, load_calibration, unreachable_warning
        calibration = load_calibration(args.calibration)
        settings, warning = chosen_settings(calibration), unreachable_warning(calibration)
    preset, why = _preset(args, calibration)
    cfg = load_config(preset, config_file=args.config, sets=args.sets, seed=args.seed)
    if cfg.preset is None and preset is None:
        cfg = load_config("smoke", config_file=args.config, sets=args.sets, seed=args.seed)
    options = {} if args.to == "csv" or args.segments is None else {"segments": args.segments}
    if args.to == "csv" and args.segments is not None:
        raise InputError("--segments: only for --to liggghts")
    if args.segments is not None and args.segments < 3:
        raise InputError(f"--segments: the drum's cylinder needs at least 3 facets, got {args.segments}")
    with no_empty_folder_left(args.out):
        res = export(cfg, args.to, args.out, calibration=settings, calibration_warning=warning, **options)
    if res.case.calibration_warning:   # also in the deck's header and the notes
        sys.stderr.write(f"seedcal export: {res.case.calibration_warning}\n")
    out = res.to_dict()
    if why:
        out["notes"].insert(0, why)
    if args.json:
        sys.stdout.write(dumps(out) + "\n")
    else:
        sys.stdout.write(res.summary() + "\n")
        if why:
            sys.stdout.write(f"  note: {why}\n")
    return 0
