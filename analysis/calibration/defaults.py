"""The defaults of `analysis.calibration.workflow.calibrate` and of ``seedcal calibrate`` (one set, read by
both; kept apart from analysis.calibration.workflow so that the command line reads them without loading
the statistics).

Why the DEM on smoke: the study's workflow on the built-in DEM in one command, within minutes on
2 cores, and smoke is the only preset that fits. At the study's baseline read as a bulk fill its
bed slipped on the wall; read as the seeds' own volume it flows (docs/drum-response.md). The
target may still be out of its reach: the calibration then validates the closest point and says
so (``if_unreachable``).
"""
from __future__ import annotations

import os

DEFAULT_EVALUATOR = "dem"
DEFAULT_EVALUATOR_REASON = (
    "the default: seedcal's DEM drum on preset smoke, a 25 mm periodic slice of 4-sphere seeds "
    "for demonstrations, filled with 30 % of the drum's volume in seeds (the study's fill read "
    "as solid volume, so that the bed flows: docs/drum-response.md); parameters calibrated on it "
    "belong to that model, not to the seed: "
    "--preset reference or paper for full fidelity, --evaluator study for the study's own surface")
IF_UNREACHABLE = ("closest", "error")
DEFAULT_IF_UNREACHABLE = "closest"
# the quadratic `calibrate` inverts: reduced by backward elimination (as the study inverted its
# Equation 2, Table 10's model with the insignificant terms struck out) or the full one
MODELS = ("reduced", "full")
DEFAULT_MODEL = "reduced"


def calibrated_response(evaluator, response=None, fallback="angle_deg") -> str:
    """The response a calibration fits: `response` if given (it must be one the evaluator
    returns), else the evaluator's ``default_response`` (the DEM drum's steady mean, as the
    study read its EDEM runs), else its first response, else `fallback`."""
    from seedcal.errors import InputError
    responses = [str(r) for r in (getattr(evaluator, "responses", None) or [])]
    if response is None:
        return getattr(evaluator, "default_response", None) or (responses[0] if responses else fallback)
    if responses and response not in responses:
        raise InputError(f"--response {response!r}: the evaluator returns {', '.join(responses)}")
    return response


def cpu_count() -> int:
    """CPUs this process may run on (the affinity mask where the OS has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)


def default_workers(evaluator) -> int:
    """Worker processes when none are given: one per CPU for the DEM (CPU-bound, one run per
    core at smoke's size), 1 for a surface evaluator (a worker's start costs more than a run)."""
    return cpu_count() if getattr(evaluator, "kind", None) == "dem" else 1
