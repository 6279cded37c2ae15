"""A calibration folder's layout: its stage folders, its files, and reading its result.

``1_screening/``, ``2_design/``, ``3_validation/`` (each a campaign), ``calibration.config.json``
(the settings a rerun must match), ``calibration.json`` (the result) and ``report.html``.
"""
from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Mapping

from seedcal.errors import InputError
from seedcal.results import read_result

__all__ = ["STAGE_DIRS", "CONFIG_NAME", "RESULT_NAME", "REPORT_NAME", "CalibrationIncomplete", "load_calibration",
           "chosen_settings", "unreachable_warning"]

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


def chosen_settings(calibration: Mapping) -> dict:
    """The configuration keys a ``calibration.json`` chose: {key: value} (what `seedcal export
    --calibration` applies, `dem_core.export.export_case`).

    ``chosen`` holds the validated parameters by symbol (E, F, G); ``parameters`` maps each
    symbol to its configuration key (``pairs.seed-304.rolling_friction``); ``constants`` held
    in every run are taken where they are configuration keys (dotted names).
    """
    if not isinstance(calibration, Mapping):
        raise InputError("calibration: expected the dict of a calibration.json")
    chosen = calibration.get("chosen")
    params = calibration.get("parameters")
    if not isinstance(chosen, Mapping) or not chosen or not isinstance(params, list):
        raise InputError("calibration: no 'chosen' parameters and 'parameters' list (not a finished "
                         "seedcal calibrate result)")
    keys = {}
    for p in params:
        if not isinstance(p, Mapping) or "name" not in p:
            raise InputError(f"calibration: parameter entry {p!r} has no name")
        keys[p["name"]] = p.get("key") or p["name"]
    out = {}
    for name, value in chosen.items():
        key = keys.get(name, name)
        if "." not in str(key):
            raise InputError(f"calibration: chosen parameter {name!r} has no configuration key")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise InputError(f"calibration: chosen {name} = {value!r} is not a finite number")
        out[str(key)] = float(value)
    for name, value in (calibration.get("constants") or {}).items():
        if "." in str(name) and isinstance(value, (int, float)) and not isinstance(value, bool):
            out[str(name)] = float(value)
    return out


def unreachable_warning(calibration: Mapping) -> str | None:
    """The warning of a calibration whose target was out of reach (``inversion.reachable``
    false: `seedcal calibrate --if-unreachable closest` validated the closest achievable point),
    None for a calibration that reached its target."""
    inv = calibration.get("inversion") if isinstance(calibration, Mapping) else None
    if not isinstance(inv, Mapping) or inv.get("reachable") is not False:
        return None
    target = (calibration.get("target") or {}).get("value", inv.get("target"))
    span = ""
    rng = inv.get("response_range")
    if isinstance(rng, Mapping) and rng:
        lo, hi = next(iter(rng.values()))
        span = f" (its fitted surface spans {lo:.4g}..{hi:.4g})"
    return (f"WARNING: the calibration did not reach its target {target:g}{span}: these parameters are "
            f"the closest achievable point, not calibrated values")
