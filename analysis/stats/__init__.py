"""Response-surface statistics: the quadratic fit and its ANOVA (`rsm`, `anova`, `fit_summary`),
model reduction, diagnostics, canonical and ridge analysis, the Gaussian-process surrogate and
its cross-validation, two-fidelity co-kriging (`cokriging`), surfaces given by coefficients
(`surface`), desirability and the inversion of a surface to a target (`inversion`). Nothing
here knows of the DEM, campaigns or calibration folders."""
