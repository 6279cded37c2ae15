# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 03 An end-to-end calibration
#
# `analysis.calibration.workflow.calibrate` runs the study's section 4.3 unattended: single-factor
# screening around a baseline -> ranges narrowed to bracket the target -> Box-Behnken over
# them -> fit, ANOVA, reduction -> inversion to 38.6 deg with G fixed at 0.01 -> validation
# runs at the chosen point -> an HTML report. Every stage is a resumable campaign
# (`doe.campaign`, an SQLite store per stage).
#
# **Evaluator.** So that this notebook runs in seconds, every "simulation" here is the study's
# own response surface (`study_evaluator`: the full quadratic fitted to Table 9, run 5
# reconciled, plus Gaussian noise of the SD of Table 9's centre replicates). This exercises the
# workflow and recovers the study's surface; it calibrates no DEM model. With the DEM:
# `seedcal calibrate --evaluator dem --preset quick` (minutes to hours).

# %%
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from analysis.calibration.workflow import calibrate
from analysis.study import study_evaluator
from analysis.report.plots import show
from analysis.reproduce import reproduce

work = Path(tempfile.mkdtemp(prefix="seedcal-calibrate-"))


# %% [markdown]
# ## The calibration, with the study's scatter

# %%
res = calibrate(work / "noisy", study_evaluator(), seed=0, report=True)
print(res.summary())

# %% [markdown]
# ### Screening and the narrowed ranges

# %%
res.narrowing

# %%
res.screening.head(10)

# %% [markdown]
# ### The design, its fit and the solution set
#
# `res.full_fit` is the full quadratic (the model Table 10 analyses); `res.fit` the model inverted
# and validated against: the quadratic reduced by backward elimination, as the study inverted its
# Equation 2 (`model="full"` inverts the full one).

# %%
res.full_fit.anova

# %%
res.fit.anova

# %%
print(res.inversion.summary())

# %% [markdown]
# ### Validation at the chosen point (one packing seed per run)

# %%
res.validation

# %%
{k: res.validation_summary[k] for k in ("n", "mean", "sd", "relative_error_percent", "predicted", "pi_low",
                                         "pi_high", "study_relative_error_percent")}

# %% [markdown]
# ## Without noise the calibration must return the study's own surface
#
# With the bare surface as evaluator, the design's runs are the surface's values, so the refit
# quadratic is the study's full quadratic exactly, and the 38.6 deg curve at G = 0.01 is the
# one `reproduce()` traces from Table 9 (notebook 01). This checks the whole chain (campaign
# store, export, coding, fit, inversion) against an independent path.

# %%
exact = calibrate(work / "exact", study_evaluator(noise=False), seed=0, report=False)
study = reproduce()
print("design ranges:", exact.ranges)
coef = pd.DataFrame({"calibrate (bare surface)": exact.full_fit.params_coded,
                     "reproduce: full model, Table 9 reconciled": study.equation2.set_index("term")["full_reconciled"]})
coef["difference"] = coef.iloc[:, 0] - coef.iloc[:, 1].astype(float)
assert coef["difference"].abs().max() < 1e-9
coef

# %%
ref = study.to_frame("curves")
ref = ref[ref["model"] == "full quadratic (Table 10)"]
curve = exact.inversion.curve
# distance of every calibrated curve point to the reference curve (coded units: ranges 0.02, 0.2)
scale = np.array([0.01, 0.1])
d = np.min(np.linalg.norm((curve[:, None, :] - ref[["E", "F"]].to_numpy()[None, :, :]) / scale, axis=2), axis=1)
print(f"largest distance of the calibrated curve from reproduce()'s: {d.max():.2e} coded units")
assert d.max() < 1e-6, "the bare-surface calibration should retrace the study's curve"

# %%
fig, ax = plt.subplots(figsize=(6, 4.2))
ax.plot(ref["E"], ref["F"], lw=4, alpha=0.35, label="reproduce(): full quadratic, Table 9 reconciled")
ax.plot(exact.inversion.curve[:, 0], exact.inversion.curve[:, 1], "k--", lw=1, label="calibrate(), bare surface")
ax.plot(res.inversion.curve[:, 0], res.inversion.curve[:, 1], color="tab:red", lw=1.2,
        label="calibrate(), with the study's scatter")
ax.plot([res.chosen["E"]], [res.chosen["F"]], "o", color="tab:red", label="chosen (validated) point")
ax.set(xlabel="E: rolling friction seed-304 [-]", ylabel="F: static friction seed-seed [-]",
       title="38.6 deg solution curves at G = 0.01")
ax.grid(alpha=0.3)
ax.legend(fontsize=7)
fig.tight_layout()
show(fig)

# %% [markdown]
# The noisy calibration's curve differs from the study's by the scatter of its 17 design
# runs: that is the sampling error of a 17-run calibration with the study's pure error.

# %% [markdown]
# ## Resuming
#
# Calling `calibrate` again on the same folder evaluates nothing: every run is read back from
# the stores (after a crash it would evaluate only the missing runs).

# %%
again = calibrate(work / "noisy", study_evaluator(), seed=0, report=False)
print({name: (s["runs"], s["evaluated"]) for name, s in again.stages.items()})
assert all(s["evaluated"] == 0 for s in again.stages.values())
assert np.array_equal(again.inversion.curve, res.inversion.curve)

# %% [markdown]
# ## The report
#
# One self-contained HTML file (figures embedded): open it in a browser.

# %%
report = Path(res.report)
print(report, f"{report.stat().st_size / 1e6:.2f} MB")
