"""``seedcal report DIR``: the report of a saved folder, rendered without evaluating anything:
a calibration folder (`analysis.calibration.workflow.reload`) or a ``seedcal reproduce --out`` folder."""
from __future__ import annotations

import json
import os
from pathlib import Path

from analysis.calibration.workflow import reload
from analysis.calibration.files import CONFIG_NAME
from analysis.report.writer import write_calibration_report, write_reproduce_report
from analysis.reproduce import reproduce
from seedcal.errors import InputError

__all__ = ["report_directory"]


def report_directory(directory: str | os.PathLike, out: str | os.PathLike | None = None) -> Path:
    """The report of a calibration folder (or of a ``reproduce --out`` folder), written to `out`
    (default DIR/report.html) atomically. Evaluates nothing."""
    d = Path(directory)
    if not d.is_dir():
        raise InputError(f"{d}: no such folder")
    out = Path(out) if out is not None else d / "report.html"
    if (d / CONFIG_NAME).is_file():
        return write_calibration_report(reload(d), out)
    if (d / "reproduce.json").is_file():
        saved = json.loads((d / "reproduce.json").read_text(encoding="utf-8"))
        res = reproduce(target_sd=(saved.get("target") or {}).get("target_sd"))
        return write_reproduce_report(res, out)
    raise InputError(f"{d}: neither a calibration folder ({CONFIG_NAME}) nor a reproduce --out folder (reproduce.json)")
