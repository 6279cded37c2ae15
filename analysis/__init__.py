"""analysis: response-surface models, ANOVA, diagnostics, inversion, audits, plots, reports and
the command line. It wires `doe` (plans) and `dem_core` (the DEM) together.

The public surface (`__all__`) is importable from here; each name lives in its module and is
loaded on first use, so that ``import analysis`` (and the command line) stay fast::

    from analysis import fit_response_surface, invert
    fit = fit_response_surface(data, "angle_deg", factors=["E", "F", "G"])
    print(fit.summary())                        # ANOVA, fit statistics, equations
    res = invert(fit, 38.6, fixed={"G": 0.01})  # settings that give the target

Fit: `fit_response_surface` (`ResponseSurfaceFit`), `backward_elimination`,
`forward_selection`, `stepwise_selection`, `select_by_criterion`. Checks: `box_cox`,
`canonical_analysis`, `ridge_analysis`, `cross_validate`. Use: `ResponseSurfaceFit.predict`,
`invert`, `Goal` and `optimize` (desirability), `fit_gaussian_process`. Workflow:
`load_calibration`, `study_parameters`, `study_target`, `study_evaluator`,
`write_calibration_report`. docs/api-quickstart.md shows them in use.

Four functions share their module's name and are imported from it, not from here (the
package attribute is the module): ``from analysis.fit_summary import fit_summary``,
``from analysis.diagnostics import diagnostics``, ``from analysis.audit import audit``,
``from analysis.calibrate import calibrate``.
"""
from __future__ import annotations

from seedcal.lazy import lazy_exports

# public name -> module that defines it
_PUBLIC = {
    "fit_response_surface": "analysis.rsm", "ResponseSurfaceFit": "analysis.rsm",
    "FitSummary": "analysis.fit_summary",
    "backward_elimination": "analysis.reduction", "forward_selection": "analysis.reduction",
    "stepwise_selection": "analysis.reduction", "select_by_criterion": "analysis.reduction",
    "ReductionResult": "analysis.reduction",
    "Diagnostics": "analysis.diagnostics",
    "box_cox": "analysis.diagnostics", "BoxCox": "analysis.diagnostics",
    "canonical_analysis": "analysis.canonical", "ridge_analysis": "analysis.canonical",
    "cross_validate": "analysis.cross_validation", "choose_surrogate": "analysis.cross_validation",
    "invert": "analysis.inversion", "InversionResult": "analysis.inversion",
    "Goal": "analysis.desirability", "optimize": "analysis.desirability",
    "OptimizationResult": "analysis.desirability", "maximize_desirability": "analysis.desirability",
    "fit_gaussian_process": "analysis.gp",
    "load_calibration": "analysis.calibration_files",
    "CalibrationResult": "analysis.calibrate", "FreeParameter": "analysis.parameters",
    "study_parameters": "analysis.study", "study_target": "analysis.study",
    "study_evaluator": "analysis.study",
    "write_calibration_report": "analysis.report",
}

__all__ = sorted(_PUBLIC)


__getattr__, __dir__ = lazy_exports("analysis", _PUBLIC, globals())
