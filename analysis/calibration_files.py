"""A calibration folder's layout: its stage folders, its files, and reading its result.

``1_screening/``, ``2_design/``, ``3_validation/`` (each a campaign), ``calibration.config.json``
(the settings a rerun must match), ``calibration.json`` (the result) and ``report.html``.
"""
from __future__ import annotations

import os
from pathlib import Path

from seedcal.errors import InputError
from seedcal.results import read_result

__all__ = ["STAGE_DIRS", "CONFIG_NAME", "RESULT_NAME", "REPORT_NAME", "CalibrationIncomplete", "load_calibration"]

STAGE_DIRS = {"screening": "1_screening", "design": "2_design", "validation": "3_validation"}
CONFIG_NAME = "calibration.config.json"
RESULT_NAME = "calibration.json"
REPORT_NAME = "report.html"


class CalibrationIncomplete(RuntimeError):
    """A stage's campaign has failed runs: the calibration cannot go on (exit 1 on the CLI)."""


def load_calibration(directory: str | os.PathLike) -> dict:
    """The ``calibration.json`` of a finished calibration folder, as a dict."""
    path = Path(directory) / RESULT_NAME
    if not Path(directory).is_dir():
        raise InputError(f"{directory}: no such folder")
    if not path.is_file():
        raise InputError(f"{directory}: no {RESULT_NAME} (not a finished calibration; run seedcal calibrate --dir "
                         f"{directory} to finish it)")
    return read_result(path, "calibration result")
