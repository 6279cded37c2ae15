"""`seedcal status DIR`: progress of a campaign, or of each stage of a calibration folder (works
while it runs). API: `doe.campaign.campaign_status`, `calibration_status` here."""
from __future__ import annotations

from pathlib import Path


def register(subparsers) -> None:
    p = subparsers.add_parser("status", help="progress of a campaign or calibration folder",
                              description="Show how many runs of the campaign in DIR are done, failed or "
                                          "pending, with the errors of failed runs. For a calibration folder "
                                          "(seedcal calibrate --dir DIR), the same for each of its stages.")
    p.add_argument("dir", metavar="DIR", help="campaign or calibration folder")
    p.add_argument("--json", action="store_true", help="print one JSON object (with every run)")
    p.set_defaults(handler=_handle)


def stage_campaigns(directory) -> list[Path]:
    """The campaign folders of a calibration folder's stages (the walls' and drum conditions'
    own campaigns one level further down), in stage order: the stage folders are numbered."""
    from analysis.calibration.files import STAGE_DIRS
    from analysis.calibration.joint import JOINT_DIR
    from analysis.calibration.wall_rolling import WALLS_DIR
    from doe.campaign_store import STORE_NAME
    d = Path(directory)
    found = []
    for name in sorted([*STAGE_DIRS.values(), WALLS_DIR, JOINT_DIR]):
        found += sorted(p.parent for pattern in (STORE_NAME, f"*/{STORE_NAME}") for p in (d / name).glob(pattern))
    return found


def calibration_status(directory) -> dict:
    """Where a calibration folder stands: each stage campaign's status, and whether the
    calibration has finished (its calibration.json written)."""
    from analysis.calibration.files import CONFIG_NAME, RESULT_NAME
    from doe.campaign import campaign_status
    from seedcal.errors import InputError
    d = Path(directory)
    stages = stage_campaigns(d)
    if not stages and not (d / CONFIG_NAME).is_file():
        raise InputError(f"{d}: no campaign here (no campaign.sqlite) and not a calibration folder "
                         f"(no {CONFIG_NAME})")
    out = [campaign_status(s) for s in stages]
    return {"directory": str(d), "calibration": (d / CONFIG_NAME).is_file(), "finished": (d / RESULT_NAME).is_file(),
            "stages": [{"stage": str(s.relative_to(d)), **st.to_dict()} for s, st in zip(stages, out)],
            "n_runs": sum(st.n_runs for st in out), "done": sum(st.done for st in out),
            "failed": sum(st.failed for st in out), "pending": sum(st.pending for st in out),
            "_summaries": [st.summary() for st in out]}


def _calibration_summary(cs: dict) -> str:
    state = ("finished" if cs["finished"] else "not finished (rerun the same seedcal calibrate to go on)") \
        if cs["calibration"] else "stages only"
    lines = [f"Calibration {cs['directory']}: {state}; {cs['done']}/{cs['n_runs']} runs done, {cs['failed']} "
             f"failed, {cs['pending']} pending in {len(cs['stages'])} stage campaigns"]
    if not cs["stages"]:
        lines.append("  no stage has started yet")
    for st, text in zip(cs["stages"], cs["_summaries"]):
        lines.append(f"stage {st['stage']}:")
        lines.extend("  " + ln for ln in text.splitlines())
    return "\n".join(lines)


def _handle(args) -> int:
    from doe.campaign import campaign_status
    from doe.campaign_store import STORE_NAME
    from seedcal.jsonio import dumps

    if not (Path(args.dir) / STORE_NAME).is_file():   # not a campaign: a calibration folder, or an error
        cs = calibration_status(args.dir)
        print(_calibration_summary(cs) if not args.json
              else dumps({k: v for k, v in cs.items() if not k.startswith("_")}))
        return 0
    status = campaign_status(args.dir)
    print(dumps(status.to_dict()) if args.json else status.summary())
    return 0
