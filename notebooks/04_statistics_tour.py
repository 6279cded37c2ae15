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
# # 04 A tour of the statistics API
#
# Plans (`doe`), their evaluation, the fit summary, the full fit, model reduction,
# diagnostics and canonical analysis (`analysis`), first on a textbook data set with published
# results (Montgomery, *Design and Analysis of Experiments*, Example 11.2), then on the study's
# Table 9. Every function returns a results object with `.summary()`, `.to_frame()` and
# `.to_dict()` (strict JSON).

# %%
from pathlib import Path

import numpy as np
import pandas as pd

import seedcal
from analysis.stats.canonical import canonical_analysis, ridge_analysis
from analysis.stats.diagnostics import box_cox, diagnostics
from analysis.stats.fit_summary import fit_summary
from analysis.report.plots import diagnostics_plot, show
from analysis.stats.reduction import backward_elimination, select_by_criterion
from analysis.reproduce import study_factors
from analysis.stats.rsm import fit_response_surface
from doe import Factor, box_behnken, central_composite, evaluate_design, relative_efficiency
from seedcal import data

# the textbook data sets live beside the tests (tests/textbook/, each with its source in its header)
TEXTBOOK = Path(seedcal.__file__).resolve().parents[1] / "tests" / "textbook"


def printed(value, text):
    """`value` agrees with a published `text` at its printed precision (half a unit of the last digit)."""
    decimals = len(text.split(".")[1]) if "." in text else 0
    return abs(value - float(text)) <= 0.5 * 10.0 ** -decimals + 1e-12


# %% [markdown]
# ## 1. Plans
#
# A Box-Behnken design over the study's three factors (Table 8) has Design-Expert's 5 centre
# points, and its 17 points are those of the study's Table 9.

# %%
factors = study_factors()
bbd = box_behnken(factors)
bbd.frame.head()

# %%
table9 = data.load_table("table9_bbd_angles")
key = lambda df: sorted(map(tuple, df[["E", "F", "G"]].round(6).to_numpy()))  # noqa: E731
assert key(bbd.frame) == key(table9), "the generated design should be Table 9's"
print(f"{len(bbd.frame)} runs, the same points as Table 9")

# %% [markdown]
# A rotatable central composite design over two factors, as in Montgomery's Example 11.2
# (Time 80-90 min, Temperature 170-180 deg F; alpha = sqrt(2), 5 centre points):

# %%
time_temp = [Factor("Time", 80, 90, units="min"), Factor("Temperature", 170, 180, units="degF")]
ccd = central_composite(time_temp, alpha="rotatable", center=5)
ccd.frame

# %% [markdown]
# ## 2. Design evaluation
#
# Degrees of freedom, leverage, variance inflation, D/I optimality of the design for a
# quadratic model, without any response.

# %%
ev_bbd = evaluate_design(bbd, model="quadratic")
print(ev_bbd.summary())

# %%
# the same 3-factor quadratic on a face-centred CCD (alpha = 1) with 5 centre points: 19 runs
ccd3 = central_composite(factors, alpha="face", center=5)
ev_ccd3 = evaluate_design(ccd3, model="quadratic")
relative_efficiency(ev_ccd3, ev_bbd)

# %% [markdown]
# ## 3. A textbook data set: Montgomery, Example 11.2
#
# The coded design is the master copy: the book prints the axial points as 92.07 / 77.93
# (coded 1.414), but the design is sqrt(2); the `__coded` columns carry it (DESIGN.md).

# %%
raw = pd.read_csv(TEXTBOOK / "montgomery_ex11_2_ccd.csv", comment="#")
a = np.sqrt(2.0)
mont = pd.DataFrame({"Time__coded": np.where(np.abs(raw.x1) > 1.1, np.sign(raw.x1) * a, raw.x1),
                     "Temperature__coded": np.where(np.abs(raw.x2) > 1.1, np.sign(raw.x2) * a, raw.x2),
                     "yield": raw["yield"]})
coded = ["Time__coded", "Temperature__coded"]
# the generated rotatable CCD of section 1 is the book's design, point for point
assert sorted(map(tuple, ccd.frame[coded].round(9).to_numpy())) == sorted(map(tuple, mont[coded].round(9).to_numpy()))
mont

# %% [markdown]
# ### Fit summary: which order?

# %%
fs = fit_summary(mont, "yield", time_temp)
print(fs.summary())

# %% [markdown]
# ### The quadratic, against the book
#
# Montgomery (2013), Example 11.2 (Design-Expert ANOVA, partial SS; reliawiki.org's
# transcription "Central Composite Response Surface Method"): Model SS 28.25 on 5 df,
# F 79.85; Lack of Fit SS 0.28 on 3 df, F 1.78, p 0.2897; Pure Error 0.21 on 4 df.

# %%
fit = fit_response_surface(mont, "yield", time_temp, model="quadratic")
print(fit.summary())
an = fit.anova.set_index("source")
assert printed(an.loc["Model", "ss"], "28.25") and an.loc["Model", "df"] == 5 and printed(an.loc["Model", "f"], "79.85")
assert printed(an.loc["Lack of Fit", "ss"], "0.28") and printed(an.loc["Lack of Fit", "p"], "0.2897")
assert printed(an.loc["Pure Error", "ss"], "0.21") and an.loc["Pure Error", "df"] == 4

# %% [markdown]
# ### Canonical analysis
#
# Montgomery (2013), Example 11.2: stationary point x1 = 0.389, x2 = 0.306 (Time 86.95 min,
# Temperature 176.53 deg F), predicted yield 80.21, canonical form
# y = 80.21 - 0.9634 w1^2 - 1.4141 w2^2: a maximum.

# %%
can = canonical_analysis(fit)
print(can.summary())
assert printed(can.stationary_coded["Time"], "0.389") and printed(can.stationary_coded["Temperature"], "0.306")
assert printed(can.predicted, "80.21") and can.nature == "maximum"
assert printed(can.eigenvalues[0], "-0.9634") and printed(can.eigenvalues[1], "-1.4141")

# %%
# ridge analysis: the constrained maximum on spheres of growing radius about the centre
ridge_analysis(fit, radii=[0.0, 0.25, 0.5, 0.75, 1.0])

# %% [markdown]
# ## 4. The study's Table 9 (run 5 reconciled, see notebook 01)

# %%
rec = data.load_properties("table10_fit_statistics")["table9_reconstruction"]
t9 = table9.copy()
t9.loc[t9["run"] == rec["run"], "angle_deg"] = rec["angle_deg_reproducing_table10"]
study_fit = fit_response_surface(t9, "angle_deg", factors, model="quadratic")
print(fit_summary(study_fit).summary())

# %% [markdown]
# ### Model reduction
#
# Backward elimination (alpha out 0.10, hierarchy kept) and selection by AICc. Equation 2 of
# the study kept E, F, E*G, F*G, F^2, G^2 (struck out G, E*F, E^2 with p > 0.05 and broke
# hierarchy); a hierarchical reduction must keep G while E*G and F*G are in.

# %%
back = backward_elimination(study_fit, alpha_out=0.10)
print(back.summary())
assert "G" in back.final_terms  # protected by E*G, F*G

# %%
aicc = select_by_criterion(study_fit, criterion="aicc")
print(aicc.summary())

# %% [markdown]
# ### Diagnostics and Box-Cox

# %%
diag = diagnostics(study_fit)
diag.to_frame()

# %%
bc = box_cox(study_fit)
print(bc.summary())

# %%
# the report's diagnostics figure: normal plot, residuals vs predicted, predicted vs actual, Box-Cox
show(diagnostics_plot(study_fit, box_cox=bc))

# %% [markdown]
# ### Canonical analysis of the study's surface

# %%
print(canonical_analysis(study_fit).summary())
