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
# # 01 Reproducing the study
#
# The study calibrated three contact parameters of a sunflower-seed DEM model with a 17-run
# Box-Behnken design (Table 9), a quadratic response surface (Table 10, Equation 2) and an
# inversion to the physical dynamic angle of repose (38.6 deg) with the seed-seed rolling
# friction fixed at 0.01 (Equation 3). This notebook redoes each step from the published
# tables in `seedcal.data` (no number is typed in here):
#
# 1. Table 9 -> the full quadratic fit;
# 2. its ANOVA beside Table 10;
# 3. the audit that finds the one Table 9 cell (run 5) that reconciles the two;
# 4. Equation 2 beside the full model's coefficients;
# 5. the inversion at G = 0.01: the whole solution curve, and a contour figure.
#
# The last cell runs the same thing in one call (`analysis.reproduce.reproduce`).

# %%
import math

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from analysis.audit import audit
from analysis import fit_response_surface, invert   # the public API (docs/api-quickstart.md)
from analysis.stats.surface import PolynomialSurface
from analysis.report.plots import show
from analysis.reproduce import published_table10, reproduce, study_factors
from seedcal import data

pd.set_option("display.width", 140)


# %% [markdown]
# ## 1. Table 9 and the factors of Table 8
#
# E = rolling friction seed-304 steel, F = static friction seed-seed, G = rolling friction
# seed-seed. Table 8 gives their levels coded -1, 0, +1.

# %%
table8 = data.load_table("table8_bbd_factor_levels")
table9 = data.load_table("table9_bbd_angles")
factors = study_factors()
print(table8[["factor", "name", "level_minus1", "level_0", "level_plus1"]].to_string(index=False))
table9

# %%
print(data.provenance("table9_bbd_angles")[:1200])

# %% [markdown]
# ## 2. The full quadratic, and its ANOVA beside Table 10

# %%
fit_printed = fit_response_surface(table9, "angle_deg", factors, model="quadratic")
print(fit_printed.summary())

# %%
table10 = data.load_table("table10_anova")


def beside_table10(fit):
    """Table 10 (published SS, F) beside the refit, with whether each published SS is matched at
    its printed precision (half a unit of the last printed digit)."""
    text = pd.read_csv(data.path("table10_anova").open(encoding="utf-8"), comment="#", dtype=str)
    ours = fit.anova.set_index("source")
    rows = []
    for (_, pub), ss_text in zip(table10.iterrows(), text["ss"]):
        decimals = len(ss_text.split(".")[1]) if "." in ss_text else 0
        ss = ours.loc[pub["source"], "ss"]
        rows.append({"source": pub["source"], "published_ss": ss_text, "ss": ss,
                     "published_f": pub["f"], "f": ours.loc[pub["source"], "f"],
                     "ss_matches": abs(ss - float(ss_text)) <= 0.5 * 10.0 ** -decimals + 1e-12})
    return pd.DataFrame(rows)


as_printed = beside_table10(fit_printed)
as_printed

# %%
print(f"Table 9 as printed reproduces {as_printed['ss_matches'].sum()} of {len(as_printed)} "
      "published sums of squares of Table 10")

# %% [markdown]
# ## 3. The audit: which single cell of Table 9 reconciles it with Table 10?
#
# `analysis.audit.audit` compares every published figure (Table 10's SS, F and p, the fit
# statistics of section 4.3.3 and Equation 2's coefficients) with the refit, checks Table 10
# against itself, and searches single data cells whose change reproduces the published
# figures.

# %%
aud = audit(table9, "angle_deg", published_table10(), factors=factors, model="quadratic")
print(aud.summary().splitlines()[0])
aud.to_frame("corrections")[["row", "column", "published", "corrected", "matches", "of", "gained"]]

# %%
best = aud.corrections[0]
recorded = data.load_properties("table10_fit_statistics")["table9_reconstruction"]
# the audit finds, on its own, the reconstruction recorded beside the data (data/table10_fit_statistics.md)
assert best["row"] == recorded["run"] and math.isclose(best["corrected"], recorded["angle_deg_reproducing_table10"])
assert best["matches"] == best["of"], "the reconciled table should reproduce every published figure"
print(f"run {best['row']}: printed {best['published']} deg, the value that reproduces Table 10: "
      f"{best['corrected']} deg ({best['matches']} of {best['of']} published figures)")

# %%
table9_reconciled = table9.copy()
table9_reconciled.loc[table9_reconciled["run"] == best["row"], "angle_deg"] = best["corrected"]
fit = fit_response_surface(table9_reconciled, "angle_deg", factors, model="quadratic")
reconciled = beside_table10(fit)
assert reconciled["ss_matches"].all()
reconciled

# %%
stats = data.load_properties("table10_fit_statistics")
pd.DataFrame({"published": {k: stats[k] for k in ("r2", "adj_r2", "pred_r2", "adeq_precision")},
              "Table 9 as printed": {k: fit_printed.fit_statistics[k] for k in ("r2", "adj_r2", "pred_r2",
                                                                                "adeq_precision")},
              "reconciled": {k: fit.fit_statistics[k] for k in ("r2", "adj_r2", "pred_r2", "adeq_precision")}})

# %% [markdown]
# ## 4. Equation 2
#
# The printed equation keeps the terms with p < 0.05. Its coefficients are the full model's
# with the others struck out (not a refit of the reduced model), and it keeps E*G and F*G
# without G, so it is not hierarchical.

# %%
eq2 = data.load_properties("equation2")
print(eq2["printed"])
coef = pd.DataFrame({"Equation 2": pd.Series(eq2["coefficients"]),
                     "full model (reconciled)": fit.params_coded,
                     "full model (as printed)": fit_printed.params_coded})
# printed with 2 decimals: a match is within half a unit of the last digit
coef["printed digits match"] = (coef["Equation 2"] - coef["full model (reconciled)"]).abs() <= 0.005 + 1e-12
printed_terms = coef["Equation 2"].notna()
assert coef.loc[printed_terms, "printed digits match"].all()
coef

# %% [markdown]
# (E*G = -0.745 in the full model prints as -0.74: rounded half to even.) The omitted terms'
# p-values:

# %%
fit.anova.set_index("source").loc[eq2["omitted_terms"], ["ss", "f", "p"]]

# %% [markdown]
# ## 5. Inversion at G = 0.01 to 38.6 deg (Equation 3)
#
# Two free factors and one target: the solution set is a curve, not a point. `invert` traces
# it and ranks points on it by desirability; the study reported one point, E = 0.012,
# F = 0.31.

# %%
target = data.load_properties("target_angle")["angle_deg"]
study = data.load_properties("calibrated_parameters")
G_fixed = study["optimization"]["G_fixed"]
study_point = {"E": study["pairs"]["seed-304"]["rolling_friction"],
               "F": study["pairs"]["seed-seed"]["static_friction"]}
inv = invert(fit, target, fixed={"G": G_fixed})
print(inv.message)
print(inv.identifiability)
print("ranges on the curve:", {k: tuple(round(v, 4) for v in r) for k, r in inv.ranges.items()})
inv.solutions.head()

# %%
equation2 = PolynomialSurface(factors, eq2["coefficients"], response="angle_deg")
inv_eq2 = invert(equation2, target, fixed={"G": G_fixed})
at_study = pd.DataFrame([{**study_point, "G": G_fixed}])
print(f"predicted at the study's point: full model {fit.predict(at_study)['predicted'].iloc[0]:.3f} deg, "
      f"Equation 2 {equation2.predict(at_study)['predicted'].iloc[0]:.3f} deg (target {target})")

# %%
E = np.linspace(factors[0].low, factors[0].high, 121)
F = np.linspace(factors[1].low, factors[1].high, 121)
EE, FF = np.meshgrid(E, F)
grid = pd.DataFrame({"E": EE.ravel(), "F": FF.ravel(), "G": G_fixed})
Z = fit.predict(grid)["predicted"].to_numpy().reshape(EE.shape)

fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.4))
cs = ax1.contourf(EE, FF, Z, levels=14, cmap="viridis")
fig.colorbar(cs, ax=ax1, label="dynamic angle of repose [deg]")
ax1.contour(EE, FF, Z, levels=[target], colors="#e74c3c", linewidths=2.2)
ax1.plot(inv.curve[:, 0], inv.curve[:, 1], "w--", lw=1, label=f"solution curve ({target} deg)")
ax1.plot([study_point["E"]], [study_point["F"]], "*", color="#f1c40f", mec="k", ms=14, label="study's optimum")
ax1.set(xlabel="E: rolling friction seed-304 [-]", ylabel="F: static friction seed-seed [-]",
        title=f"full quadratic (reconciled), G = {G_fixed}")
ax1.xaxis.set_major_locator(plt.MaxNLocator(5))
ax1.legend(fontsize=7)
ax2.plot(inv.curve[:, 0], inv.curve[:, 1], label="full quadratic (reconciled)")
ax2.plot(inv_eq2.curve[:, 0], inv_eq2.curve[:, 1], label="Equation 2 as printed")
ax2.plot([study_point["E"]], [study_point["F"]], "*", color="#f1c40f", mec="k", ms=14, label="study's optimum")
ax2.set(xlabel="E [-]", ylabel="F [-]", title=f"{target} deg solution curves at G = {G_fixed}")
ax2.grid(alpha=0.3)
ax2.legend(fontsize=7)
fig.tight_layout()
show(fig)

# %% [markdown]
# Where does each curve cross the study's E? The study printed E and F to two significant
# digits, so a curve "passes through" its optimum when F there rounds to the printed F.

# %%
for label, r in (("full quadratic (reconciled)", inv), ("Equation 2 as printed", inv_eq2)):
    order = np.argsort(r.curve[:, 0])
    F_at = float(np.interp(study_point["E"], r.curve[order, 0], r.curve[order, 1]))
    print(f"{label:>28}: F = {F_at:.4f} at E = {study_point['E']} "
          f"({'rounds' if round(F_at, 2) == study_point['F'] else 'does not round'} to the printed F = {study_point['F']})")

# %% [markdown]
# Any point of a curve gives 38.6 deg on its surface, so the angle alone does not pin E and F
# down (`inv.identifiable` is False). A second response with its own measured angle (another
# drum condition, Table 2) or an independent measurement of E would.

# %% [markdown]
# ## The same in one call

# %%
rep = reproduce()
print(rep.summary()[:3000])

# %%
assert rep.reconciliation["row"] == best["row"]
rep.optimum[["model", "reachable", "E_min", "E_max", "F_min", "F_max", "identifiable"]]
