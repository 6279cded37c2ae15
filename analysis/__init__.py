"""analysis: response-surface models, ANOVA, diagnostics, inversion, audits, plots, reports and
the command line. It wires `doe` (plans) and `dem_core` (the DEM) together.

The public surface (`__all__`) is importable from here; each name lives in its module and is
loaded on first use, so that ``import analysis`` (and the command line) stay fast::

    from analysis import fit_response_surface, invert
    fit = fit_response_surface(data, "angle_deg", factors=["E", "F", "G"])
    print(fit.summary())                        # ANOVA, fit statistics, equations
    res = invert(fit, 38.6, fixed={"G": 0.01})  # settings that give the target

Fit: `fit_response_surface` (`ResponseSurfaceFit`), `fit_summary`, `backward_elimination`,
`forward_selection`, `stepwise_selection`, `select_by_criterion`. Checks: `diagnostics`,
`box_cox`, `canonical_analysis`, `ridge_analysis`, `cross_validate`. Use:
`ResponseSurfaceFit.predict`, `invert`, `Goal` and `optimize` (desirability),
`fit_gaussian_process`. Workflow: `calibrate`, `reload`, `load_calibration`,
`study_parameters`, `study_target`, `study_evaluator`, `write_calibration_report`. docs/api-quickstart.md shows them in use.

The statistics are in `analysis.stats`, the evaluators in `analysis.evaluators`, the
calibration workflow and its stages in `analysis.calibration`, the reports in
`analysis.report`, the photo and video measurement in `analysis.measure`; everything the study
did in `analysis.study`, `audit` and `reproduce`. One function shares its module's name and is
imported from it, not from here (the package attribute is the module):
``from analysis.audit import audit``.
"""
from __future__ import annotations

from seedcal.lazy import lazy_exports

# public name -> module that defines it
_PUBLIC = {
    "fit_response_surface": "analysis.stats.rsm", "ResponseSurfaceFit": "analysis.stats.rsm",
    "FitSummary": "analysis.stats.fit_summary",
    "backward_elimination": "analysis.stats.reduction", "forward_selection": "analysis.stats.reduction",
    "stepwise_selection": "analysis.stats.reduction", "select_by_criterion": "analysis.stats.reduction",
    "ReductionResult": "analysis.stats.reduction",
    "Diagnostics": "analysis.stats.diagnostics",
    "box_cox": "analysis.stats.diagnostics", "BoxCox": "analysis.stats.diagnostics",
    "canonical_analysis": "analysis.stats.canonical", "ridge_analysis": "analysis.stats.canonical",
    "cross_validate": "analysis.stats.cross_validation", "choose_surrogate": "analysis.stats.cross_validation",
    "invert": "analysis.stats.inversion", "InversionResult": "analysis.stats.inversion",
    "Goal": "analysis.stats.desirability", "optimize": "analysis.stats.desirability",
    "OptimizationResult": "analysis.stats.desirability", "maximize_desirability": "analysis.stats.desirability",
    "fit_gaussian_process": "analysis.stats.gp",
    "load_calibration": "analysis.calibration.files",
    "CalibrationResult": "analysis.calibration.workflow", "FreeParameter": "analysis.parameters",
    "study_parameters": "analysis.study", "study_target": "analysis.study",
    "study_evaluator": "analysis.study",
    "write_calibration_report": "analysis.report.writer",
    "calibrate": "analysis.calibration.workflow", "reload": "analysis.calibration.workflow",
    "fit_summary": "analysis.stats.fit_summary", "diagnostics": "analysis.stats.diagnostics",
}

__all__ = sorted(_PUBLIC)


__getattr__, __dir__ = lazy_exports("analysis", _PUBLIC, globals())
