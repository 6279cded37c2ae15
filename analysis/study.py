"""Everything as the study did it, read from ``data/`` (`seedcal.data`): its free parameters
and their screening levels (`study_parameters`), its target angle (`study_target`), Equation 3's
fixed factor (`study_fixed`), Table 9 with the audit's reconciliation (`study_table9`), and its
fitted surface as an evaluator (`study_evaluator`, ``--evaluator study``).

``study_evaluator()`` is the full quadratic fitted to Table 9 (run 5 as reconciled by the
audit, `data/table10_fit_statistics.toml`), plus Gaussian noise of the standard deviation of
Table 9's five centre replicates (the study's own pure error), so that replicated points
scatter as the study's did. It is a response surface, not a DEM: a calibration on it recovers
the study's surface; it tests the workflow in seconds, not a drum model.
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

from analysis.evaluators.spec import noise_option
from analysis.parameters import FreeParameter
from analysis.reproduce import study_factors
from analysis.stats.rsm import fit_response_surface
from analysis.stats.surface import SurfaceEvaluator
from seedcal import data as sdata
from seedcal.errors import InputError

__all__ = ["study_parameters", "study_target", "study_fixed", "study_table9", "study_evaluator",
           "make_study_evaluator"]


def study_parameters() -> tuple[FreeParameter, ...]:
    """E, F, G of the study's screening (section 4.3.2) from ``data/single_factor_levels.toml``."""
    sf = sdata.load_properties("single_factor_levels")
    out = []
    for sym, d in sf["factors"].items():
        out.append(FreeParameter(name=sym, key=f"pairs.{d['pair']}.{d['parameter']}", description=d["name"],
                                 levels=tuple(d["levels"]), baseline=d["baseline"]))
    return tuple(out)


def study_target() -> dict:
    """The physical dynamic angle of repose and its conditions (``data/target_angle.toml``)."""
    t = sdata.load_properties("target_angle")
    return {"response": "angle_deg", "value": float(t["angle_deg"]), "repeats": int(t["repeats"]),
            "sd_published": bool(t.get("sd_published", False)), "conditions": dict(t["conditions"]),
            "source": t["source"], "definition": t.get("definition", "")}


def study_fixed() -> dict:
    """Equation 3's fixed factor: seed-seed rolling friction G (``data/calibrated_parameters.toml``)."""
    opt = sdata.load_properties("calibrated_parameters")["optimization"]
    return {k[: -len("_fixed")]: float(v) for k, v in opt.items() if k.endswith("_fixed")}


def study_table9() -> tuple[pd.DataFrame, dict]:
    """Table 9 with the audit's single-cell reconciliation (recorded in data/), and the record."""
    t9 = sdata.load_table("table9_bbd_angles")
    rec = sdata.load_properties("table10_fit_statistics").get("table9_reconstruction", {})
    t9 = t9.assign(angle_deg=t9["angle_deg"].astype(float))
    if rec:
        t9.loc[t9["run"] == int(rec["run"]), "angle_deg"] = float(rec["angle_deg_reproducing_table10"])
    return t9, rec


def study_evaluator(noise: bool | float = True):
    """The study's response surface as an evaluator (module docstring).

    Parameters
    ----------
    noise : bool or float
        True: Gaussian noise with the standard deviation of Table 9's centre replicates (the
        study's pure error) [deg]; False or 0: the bare surface; a number: that SD [deg].
    """
    t9, rec = study_table9()
    factors = study_factors()
    fit = fit_response_surface(t9, "angle_deg", factors, model="quadratic", where="table9_bbd_angles")
    if noise is True:
        centre = np.ones(len(t9), dtype=bool)
        for f in factors:
            centre &= np.isclose(t9[f.name].to_numpy(dtype=float), f.centre)
        sd = float(np.std(t9.loc[centre, "angle_deg"].to_numpy(), ddof=1))
    elif noise is False:
        sd = 0.0
    else:
        try:
            sd = float(noise)
        except (TypeError, ValueError):
            raise InputError(f"study evaluator: noise must be true, false or a number, got {noise!r}") from None
        if not (math.isfinite(sd) and sd >= 0):
            raise InputError(f"study evaluator: noise must be a non-negative number, got {noise!r}")
    ev = SurfaceEvaluator(fit.to_dict(), noise_sd=sd, source="study")
    ev.spec = "study" if noise is True else f"study,noise={sd!r}"
    ev.description = ("the study's full quadratic (Table 10's model) fitted to Table 9"
                      + (f" with run {rec['run']} reconciled to {rec['angle_deg_reproducing_table10']:g} deg "
                         f"(printed {rec['angle_deg_printed']:g})" if rec else "")
                      + (f", plus Gaussian noise of SD {sd:.4g} deg (" + (
                          "the SD of Table 9's centre replicates" if noise is True else "given") + ")" if sd else
                         ", without noise"))
    ev.fidelity = {"kind": "surface", "preset": None, "offset_vs_reference_deg": None,
                   "statement": "The evaluator is the study's own fitted response surface, not a DEM simulation: "
                                "this calibration recovers the study's surface and exercises the workflow; the "
                                "parameters it finds belong to the model that produced that surface (the study's "
                                "EDEM set-up), not to a seedcal drum."}
    return ev


def make_study_evaluator(arg: str, options: dict):
    """Factory for ``make_evaluator("study[,noise=SD]")`` (`analysis.evaluators.registry`)."""
    if arg:
        raise InputError(f"--evaluator study:{arg}: the study evaluator takes no argument (study[,noise=SD])")
    options = dict(options)
    sd = noise_option(options, "study")
    noise: bool | float = True if sd is None else sd   # True: the SD of Table 9's centre replicates
    if options:
        raise InputError(f"--evaluator study: unknown option {next(iter(options))!r} (noise)")
    return study_evaluator(noise)
