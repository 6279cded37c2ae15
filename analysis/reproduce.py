"""The study reproduced from its published data (`seedcal.data`), table by table.

`reproduce()` recomputes, beside the published figures:

- Table 10 (the full quadratic's ANOVA and fit statistics) from Table 9, as printed and after
  the reconciliation that `analysis.audit` finds (a single misprinted Table 9 cell); both
  values are kept;
- Equation 2 as published, and how the study evidently obtained it: its coefficients are the
  full model's with the non-significant terms struck out (not a refit), and it keeps E*G and
  F*G without G, so it is not hierarchical; beside it a refitted reduced model and a
  hierarchical one (G added back);
- the optimum of Equation 3 (G fixed at 0.01, target 38.6 deg) beside the study's E = 0.012,
  F = 0.31, with the whole solution curve, for each of those models. The default model, here
  and in the study's surface evaluator, is the full quadratic that Table 10 analyses;
- Table 2's ANOVA (main effects; variety, wall and speed categorical, as Table 3's df imply:
  speed has 2 df) beside Table 3, with Table 3's internal checks.
"""
from __future__ import annotations

import math
import re
from decimal import Decimal
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from analysis.audit import audit, internal_checks, published_from_tables
from analysis.stats.inversion import PolynomialSurface, invert
from doe.factors import Factor
from doe.terms import is_hierarchical, parse_term
from seedcal import data as sdata
from seedcal.atomic import write_text
from seedcal.errors import InputError
from seedcal.jsonio import dumps, to_jsonable
from seedcal.provenance import stamp
from seedcal.results import SummaryMixin
from analysis.stats.rsm import fit_response_surface

__all__ = ["reproduce", "StudyReproduction", "study_factors", "published_table10", "published_table3"]

DEFAULT_MODEL = "full quadratic (Table 10)"
_TABLE3_SOURCES = {"A": "variety", "B": "speed_rpm", "C": "wall", "D": "fill_percent"}


def _text_table(name: str) -> pd.DataFrame:
    """A data CSV with every cell as its printed text (trailing zeros kept)."""
    with sdata.path(name).open("r", encoding="utf-8") as fh:
        return pd.read_csv(fh, comment="#", dtype=str, keep_default_na=False)


def _toml_text_values(name: str) -> dict:
    """Top-level ``key = number`` lines of a TOML data file as printed text ("0.9660")."""
    out = {}
    with sdata.path(name).open("r", encoding="utf-8") as fh:
        for line in fh:
            if line.startswith("["):
                break
            m = re.match(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*=\s*([-+0-9.eE]+)\s*(#.*)?$", line)
            if m:
                out[m.group(1)] = m.group(2)
    return out


def _half_unit(text: str) -> float:
    """Half a unit of the last printed digit of `text` ("0.012" -> 0.0005)."""
    exp = Decimal(text).as_tuple().exponent
    return 0.5 * 10.0 ** exp if exp < 0 else 0.5


def _printed_text(name: str, key: str, occurrence: int, value: float) -> str:
    """The printed text of a TOML value (`key` = number, its `occurrence`-th line), else repr."""
    hits = []
    with sdata.path(name).open("r", encoding="utf-8") as fh:
        for line in fh:
            m = re.match(rf"^\s*{re.escape(key)}\s*=\s*([-+0-9.eE]+)", line)
            if m:
                hits.append(m.group(1))
    for h in hits:
        if float(h) == value:
            return h
    return repr(value)


def _toml_section_text(name: str, section: str) -> dict:
    """``key = number`` lines of one TOML table as printed text (quoted keys unquoted)."""
    out, inside = {}, False
    with sdata.path(name).open("r", encoding="utf-8") as fh:
        for line in fh:
            if line.startswith("["):
                inside = line.strip() == f"[{section}]"
                continue
            m = re.match(r'^\s*("?)([^"=]+?)\1\s*=\s*([-+0-9.eE]+)\s*(#.*)?$', line)
            if inside and m:
                out[m.group(2).strip()] = m.group(3)
    return out


def study_factors() -> list[Factor]:
    """E, F, G with the ranges of Table 8 (coded -1 and +1)."""
    t8 = sdata.load_table("table8_bbd_factor_levels")
    return [Factor(r.factor, float(r.level_minus1), float(r.level_plus1), units="" if r.units == "-" else r.units)
            for r in t8.itertuples()]


def external_factors() -> list[Factor]:
    """Table 1's factors as Table 3 treats them: A, B (speed, 2 df), C categorical; D numeric."""
    t1 = sdata.load_table("table1_external_factor_levels").set_index("factor")
    levels = lambda f: tuple(str(v) for v in t1.loc[f, ["level_minus1", "level_0", "level_plus1"]]  # noqa: E731
                             if isinstance(v, str) or not (isinstance(v, float) and math.isnan(v)))
    speed = tuple(str(int(float(v))) for v in levels("B"))
    return [Factor("variety", kind="categorical", levels=levels("A")),
            Factor("speed_rpm", kind="categorical", levels=speed, units="r/min"),
            Factor("wall", kind="categorical", levels=levels("C")),
            Factor("fill_percent", float(t1.loc["D", "level_minus1"]), float(t1.loc["D", "level_plus1"]), units="%")]


def published_table10() -> dict:
    """Table 10, the fit statistics of section 4.3.3 and Equation 2's coefficients as PUB.json
    (printed text)."""
    t = _text_table("table10_anova")
    t = t.assign(p=t["p_printed"])[["source", "ss", "df", "f", "p"]]
    fit = {k: v for k, v in _toml_text_values("table10_fit_statistics").items()}
    # Equation 2's printed coefficients are the full model's (terms struck out), so they are
    # published figures of the same fit
    eq = _toml_section_text("equation2", "coefficients")
    return published_from_tables(t, fit=fit, coefficients={"coded": eq})


def published_table3() -> dict:
    t = _text_table("table3_external_factor_anova")
    t = t.assign(source=t["source"].map(_TABLE3_SOURCES), p=t["p_printed"])[["source", "ss", "df", "f", "p"]]
    return published_from_tables(t)


def _equation2() -> tuple[dict, list[str]]:
    eq = sdata.load_properties("equation2")
    return dict(eq["coefficients"]), list(eq.get("omitted_terms", []))


@dataclass(frozen=True)
class StudyReproduction(SummaryMixin):
    """The study's tables recomputed beside the published ones (module docstring).

    Attributes
    ----------
    table10 : DataFrame
        source, published ss/df/f/p, recomputed from Table 9 as printed and as reconciled.
    fit_statistics : DataFrame
        statistic, published, printed data, reconciled data.
    reconciliation : dict
        The audit's best single-cell correction of Table 9 (row, column, published,
        corrected, matches, of) and the audit's verdict on Table 9 as printed.
    equation2 : DataFrame
        term, published, full model (reconciled data), refitted reduced, hierarchical.
    optimum : DataFrame
        Per model: the solution curve's ranges at G = 0.01 for 38.6 deg, the ranked best
        solution, the prediction at the study's point, the point of the curve nearest it.
    curves : dict
        {model: DataFrame E, F} the whole solution curve per model [natural units].
    inversions : dict
        {model: InversionResult}.
    table3 : DataFrame
        Table 3 beside Table 2's recomputed ANOVA.
    table3_internal : list of dict
        Table 3 checked against itself.
    notes : tuple of str
    """

    table10: pd.DataFrame
    fit_statistics: pd.DataFrame
    reconciliation: dict
    equation2: pd.DataFrame
    equation2_facts: dict
    optimum: pd.DataFrame
    curves: dict
    inversions: dict
    table3: pd.DataFrame
    table3_internal: list
    default_model: str
    target: dict
    notes: tuple = ()
    provenance: dict = field(default_factory=dict)

    def to_frame(self, table: str = "table10") -> pd.DataFrame:
        """``table10``, ``fit_statistics``, ``equation2``, ``optimum``, ``table3``, ``curves``."""
        if table == "curves":
            return pd.concat([c.assign(model=m) for m, c in self.curves.items()], ignore_index=True)
        if table in ("table10", "fit_statistics", "equation2", "optimum", "table3"):
            return getattr(self, table).copy()
        raise InputError(f"to_frame: unknown table {table!r} (table10, fit_statistics, equation2, optimum, "
                         f"table3, curves)")

    def to_dict(self) -> dict:
        return to_jsonable({
            "default_model": self.default_model,
            "target": self.target,
            "table10": self.table10.to_dict(orient="records"),
            "fit_statistics": self.fit_statistics.to_dict(orient="records"),
            "reconciliation": self.reconciliation,
            "equation2": {"coefficients": self.equation2.to_dict(orient="records"), **self.equation2_facts},
            "optimum": self.optimum.to_dict(orient="records"),
            "curves": {m: c.to_numpy().tolist() for m, c in self.curves.items()},
            "inversions": {m: r.to_dict() for m, r in self.inversions.items()},
            "table3": self.table3.to_dict(orient="records"),
            "table3_internal": self.table3_internal,
            "notes": list(self.notes),
            "provenance": self.provenance,
        })

    def summary(self) -> str:
        fmt = lambda v: f"{v:.6g}" if isinstance(v, float) else ("" if v is None else str(v))  # noqa: E731
        lines = ["The study reproduced (seedcal.data)", "", "Table 10 (published | Table 9 as printed | reconciled)"]
        lines.append(self.table10.to_string(index=False, float_format=lambda v: f"{v:.5g}", na_rep=""))
        lines += ["", "Fit statistics", self.fit_statistics.to_string(index=False, float_format=lambda v: f"{v:.5g}",
                                                                        na_rep="")]
        r = self.reconciliation
        if r.get("row") is not None:
            lines += ["", f"Reconciliation: Table 9 run {r['row']}, {r['column']}: printed {r['published']}, "
                          f"the value that reproduces Table 10 {r['corrected']} ({r['matches']} of {r['of']} "
                          f"published figures, against {r['matched_as_printed']} as printed)"]
        lines += ["", "Equation 2 (coded coefficients)",
                  self.equation2.to_string(index=False, float_format=lambda v: f"{v:.4f}", na_rep="")]
        lines += [f"  {k}: {fmt(v)}" for k, v in self.equation2_facts.items()]
        lines += ["", f"Optimum at G = 0.01 for {self.target['angle_deg']} deg (default model: {self.default_model})",
                  self.optimum.to_string(index=False, float_format=lambda v: f"{v:.4g}", na_rep="")]
        lines += ["", "Table 3 beside Table 2's recomputed ANOVA",
                  self.table3.to_string(index=False, float_format=lambda v: f"{v:.4g}", na_rep="")]
        bad = [c for c in self.table3_internal if not c["consistent"]]
        lines.append(f"Table 3 internal checks: {len(self.table3_internal) - len(bad)} of {len(self.table3_internal)} "
                     f"consistent")
        for c in bad:
            lines.append(f"  FAILS {c['check']} [{c['source']}]" + (f": {c['detail']}" if c["detail"] else ""))
        lines += [""] + [f"Note: {n}" for n in self.notes]
        return "\n".join(lines)

    def _repr_html_(self):
        import html
        parts = [f"<h4>The study reproduced (default model: {html.escape(self.default_model)})</h4>"]
        for name in ("table10", "fit_statistics", "equation2", "optimum", "table3"):
            parts.append(f"<h5>{name}</h5>" + self.to_frame(name).to_html(index=False, na_rep=""))
        parts.append("<ul>" + "".join(f"<li>{html.escape(n)}</li>" for n in self.notes) + "</ul>")
        return "".join(parts)

    def write(self, out: str | Path) -> list[Path]:
        """Write reproduce.json and one CSV per table into folder `out` (atomically, per file)."""
        out = Path(out)
        if out.exists() and not out.is_dir():
            raise InputError(f"--out {out}: exists and is not a folder")
        out.mkdir(parents=True, exist_ok=True)
        written = [write_text(out / "reproduce.json", dumps(self.to_dict(), indent=2) + "\n")]
        for name in ("table10", "fit_statistics", "equation2", "optimum", "table3", "curves"):
            written.append(write_text(out / f"{name}.csv", self.to_frame(name).to_csv(index=False)))
        return written


def _anova_columns(fit, prefix):
    t = fit.anova.set_index("source")
    return {f"{prefix}_{k}": t[k] for k in ("ss", "df", "f", "p")}


def reproduce(target_sd: float | None = None, alpha: float = 0.05) -> StudyReproduction:
    """Recompute the study's Tables 10 and 3, Equation 2 and the optimum from `seedcal.data`.

    Parameters
    ----------
    target_sd : float, optional
        Standard uncertainty of the physical angle [deg]; the study gives the mean of five
        repeats (38.6) without their standard deviation, so there is no default. Passed to
        the inversions (`uncertainty_target`).
    alpha : float
        1 - confidence level of the intervals.
    """

    notes: list[str] = []
    factors = study_factors()
    t9 = sdata.load_table("table9_bbd_angles")
    response = "angle_deg"
    pub10 = published_table10()

    # Table 10 against Table 9 as printed; the audit's reconciliation
    aud = audit(t9, response, pub10, factors=factors, model="quadratic")
    best = aud.corrections[0] if aud.corrections else None
    fit_printed = fit_response_surface(t9, response, factors)
    if best is not None and best["column"] == response:
        t9r = t9.copy()
        t9r[response] = t9r[response].astype(float)
        t9r.loc[t9r["run"] == best["row"], response] = best["corrected"]
        fit = fit_response_surface(t9r, response, factors)
        recon = {k: best[k] for k in ("row", "column", "published", "corrected", "matches", "of")}
        recon.update(matched_as_printed=aud.n_matched, consistent_as_printed=aud.consistent,
                     other_candidates=[{k: c[k] for k in ("row", "column", "published", "corrected", "matches")}
                                       for c in aud.corrections[1:]])
        rec = sdata.load_properties("table10_fit_statistics").get("table9_reconstruction", {})
        if rec:
            agree = rec.get("run") == best["row"] and abs(rec.get("angle_deg_reproducing_table10", math.nan)
                                                         - best["corrected"]) < 1e-9
            notes.append(f"the audit's reconciliation {'agrees' if agree else 'DISAGREES'} with the one recorded in "
                         f"data/table10_fit_statistics.toml [table9_reconstruction]")
    else:
        t9r, fit = t9, fit_printed
        recon = {"row": None, "matched_as_printed": aud.n_matched, "consistent_as_printed": aud.consistent}
        notes.append("the audit found no single Table 9 cell that reconciles Table 10; models use Table 9 as printed")

    t10p = pub10["anova"]
    rows = []
    a_pr = fit_printed.anova.set_index("source")
    a_re = fit.anova.set_index("source")
    for r in t10p:
        s = r["source"]
        row = {"source": s, "published_ss": float(r["ss"]), "published_df": int(r["df"]),
               "published_f": float(r["f"]) if "f" in r else None, "published_p": r.get("p")}
        for lab, a in (("printed", a_pr), ("reconciled", a_re)):
            for k in ("ss", "f", "p"):
                row[f"{lab}_{k}"] = a.loc[s, k] if s in a.index else None
        rows.append(row)
    table10 = pd.DataFrame(rows).astype(object)
    table10 = table10.where(table10.notna(), None)

    fs_rows = []
    for k, v in pub10.get("fit", {}).items():
        get = lambda f: (f.fit_statistics.get(k) if k in f.fit_statistics else  # noqa: E731
                         f.anova.set_index("source").loc["Lack of Fit", "p"] if k == "lack_of_fit_p" else None)
        fs_rows.append({"statistic": k, "published": float(v), "printed_data": get(fit_printed),
                        "reconciled_data": get(fit)})
    fit_stats = pd.DataFrame(fs_rows)

    # Equation 2
    eq, omitted = _equation2()
    eq_terms = [t for t in eq if t != "Intercept"]
    reduced = fit_response_surface(t9r, response, factors, model=eq_terms)
    hier_terms = list(eq_terms)
    for t in eq_terms:
        for name, _ in parse_term(t, factors):
            if name not in hier_terms:
                hier_terms.append(name)
    order = [t for t in fit.terms if t in hier_terms]
    hierarchical = fit_response_surface(t9r, response, factors, model=order)
    e_rows = []
    for t in fit.terms:
        e_rows.append({"term": t, "published": eq.get(t), "full_reconciled": float(fit.params_coded[t]),
                       "full_printed_data": float(fit_printed.params_coded[t]),
                       "reduced_refit": float(reduced.params_coded[t]) if t in reduced.params_coded else None,
                       "hierarchical_refit": float(hierarchical.params_coded[t]) if t in hierarchical.params_coded
                       else None})
    equation2 = pd.DataFrame(e_rows).astype(object)
    equation2 = equation2.where(equation2.notna(), None)
    struck = all(round(float(fit.params_coded[t]), 2) == round(v, 2) or abs(float(fit.params_coded[t]) - v) <= 0.005 + 1e-9
                 for t, v in eq.items())
    refit_same = all(abs(float(reduced.params_coded[t]) - v) <= 0.005 + 1e-9 for t, v in eq.items())
    p_omitted = {t: float(a_re.loc[t, "p"]) for t in omitted if t in a_re.index}
    p_kept = {t: float(a_re.loc[t, "p"]) for t in eq_terms if t in a_re.index}
    eq_facts = {
        "printed": sdata.load_properties("equation2").get("printed"),
        "full_model_coefficients_rounded_equal_published": bool(struck),
        "reduced_refit_equal_published": bool(refit_same),
        "hierarchical": bool(is_hierarchical([parse_term(t, factors) for t in eq])),
        "omitted_terms": omitted,
        "omitted_terms_p": p_omitted,
        "max_p_kept": max(p_kept.values()) if p_kept else None,
        "how_obtained": ("the full quadratic's coefficients (Table 9 reconciled) with the terms of p > 0.05 struck "
                         "out, not a refit" if struck and not refit_same else
                         "not explained by striking terms from the full model"),
    }
    if not eq_facts["hierarchical"]:
        missing = sorted({n for t in eq_terms for n, _ in parse_term(t, factors)} - set(eq_terms))
        eq_facts["hierarchy_missing"] = missing

    # the optimum (Equation 3) for each model
    target = sdata.load_properties("target_angle")
    cal = sdata.load_properties("calibrated_parameters")
    opt = cal["optimization"]
    T = float(opt.get("target_angle_deg", target["angle_deg"]))
    fixed = {"G": float(opt["G_fixed"])}
    bounds = {"E": tuple(opt["E_range"]), "F": tuple(opt["F_range"])}
    study_pt = {"E": float(cal["pairs"]["seed-304"]["rolling_friction"]),
                "F": float(cal["pairs"]["seed-seed"]["static_friction"]), "G": float(cal["pairs"]["seed-seed"]["rolling_friction"])}
    study_txt = {"E": _printed_text("calibrated_parameters", "rolling_friction", 0, study_pt["E"]),
                 "F": _printed_text("calibrated_parameters", "static_friction", 3, study_pt["F"])}
    models = {
        DEFAULT_MODEL: fit,
        "full quadratic, Table 9 as printed": fit_printed,
        "Equation 2 as published": PolynomialSurface(factors, eq, response=response),
        "Equation 2 terms refitted": reduced,
        "hierarchical (Equation 2 + G) refitted": hierarchical,
    }
    inversions, curves, o_rows = {}, {}, []
    fmap = {f.name: f for f in factors}
    for name, m in models.items():
        res = invert(m, T, fixed=fixed, bounds=bounds, target_sd=target_sd, alpha=alpha)
        inversions[name] = res
        curve = res.curve_frame()
        curves[name] = curve
        at = m.predict(pd.DataFrame([study_pt]), alpha=alpha).iloc[0]
        row = {"model": name, "reachable": res.reachable}
        if len(curve):
            cz = np.column_stack([fmap[c].to_coded(curve[c]) for c in ("E", "F")])
            sz = np.array([fmap["E"].to_coded(study_pt["E"]), fmap["F"].to_coded(study_pt["F"])])
            k = int(np.argmin(np.linalg.norm(cz - sz, axis=1)))
            row.update(E_min=res.ranges["E"][0], E_max=res.ranges["E"][1], F_min=res.ranges["F"][0],
                       F_max=res.ranges["F"][1], curve_length_coded=res.curve_length,
                       best_E=float(res.x[0]), best_F=float(res.x[1]),
                       nearest_to_study_E=float(curve["E"].iloc[k]), nearest_to_study_F=float(curve["F"].iloc[k]),
                       distance_to_study_coded=float(np.linalg.norm(cz[k] - sz)))
            # does the curve pass through the settings that print as the study's optimum?
            inside = np.ones(len(curve), dtype=bool)
            for c in ("E", "F"):
                h = _half_unit(study_txt[c])
                inside &= (curve[c] >= study_pt[c] - h) & (curve[c] < study_pt[c] + h)
            row["curve_rounds_to_study"] = bool(inside.any())
        for c in ("E", "F"):
            band = res.uncertainty.get(c)
            row[f"pi_band_{c}_min"] = band[0] if band else None
            row[f"pi_band_{c}_max"] = band[1] if band else None
        row.update(predicted_at_study=float(at["predicted"]),
                   pi_low_at_study=None if pd.isna(at["pi_low"]) else float(at["pi_low"]),
                   pi_high_at_study=None if pd.isna(at["pi_high"]) else float(at["pi_high"]),
                   identifiable=res.identifiable)
        o_rows.append(row)
    optimum = pd.DataFrame(o_rows).astype(object)
    optimum = optimum.where(optimum.notna(), None)
    notes.append("default model of reproduce and of the study's surface evaluator: the full quadratic that Table 10 "
                 "analyses, fitted to Table 9 as reconciled")
    meets = [r["model"] for r in o_rows if r.get("curve_rounds_to_study")]
    notes.append("models whose 38.6 deg curve passes through settings that print as the study's E, F: "
                 + (", ".join(meets) if meets else "none"))
    notes.append(f"study's optimum: E = {study_pt['E']:g}, F = {study_pt['F']:g}, G = {study_pt['G']:g} (printed to "
                 f"2 significant digits); every model here meets {T:g} deg along a curve, not at a point")
    if target_sd is None:
        notes.append("the physical angle's standard deviation is not published (mean of 5 repeats): give target_sd "
                     "for the band consistent with its spread")

    # Table 2 / Table 3
    t2 = sdata.load_table("table2_external_factor_angles")
    t2 = t2.assign(speed_rpm=t2["speed_rpm"].astype(int).astype(str))
    efac = external_factors()
    fit2 = fit_response_surface(t2, "angle_deg", efac, model="linear")
    pub3 = published_table3()
    a2 = fit2.anova.set_index("source")
    t3_rows = []
    inv = {v: k for k, v in _TABLE3_SOURCES.items()}
    for r in pub3["anova"]:
        s = r["source"]
        t3_rows.append({"source": inv.get(s, s), "factor": s, "published_df": int(r["df"]),
                        "published_ss": float(r["ss"]), "published_f": float(r["f"]), "published_p": r["p"],
                        "recomputed_df": int(a2.loc[s, "df"]), "recomputed_ss": float(a2.loc[s, "ss"]),
                        "recomputed_f": float(a2.loc[s, "f"]), "recomputed_p": float(a2.loc[s, "p"])})
    for s in ("Residual", "Cor Total"):
        t3_rows.append({"source": s, "factor": None, "published_df": None, "published_ss": None, "published_f": None,
                        "published_p": None, "recomputed_df": int(a2.loc[s, "df"]),
                        "recomputed_ss": float(a2.loc[s, "ss"]), "recomputed_f": None, "recomputed_p": None})
    table3 = pd.DataFrame(t3_rows).astype(object)
    table3 = table3.where(table3.notna(), None)
    t3_internal = internal_checks(pub3, n_runs=len(t2), df_resid=fit2.df_resid)
    notes.append(f"Table 3 vs Table 2: Table 2's main-effects ANOVA (variety, speed and wall categorical, fill "
                 f"numeric; Type III) has {fit2.df_resid} residual df; Table 3 prints no residual row")
    notes.append("Table 3 includes variety (A, 1 df) although the text says oil sunflower seeds were not included in "
                 "the analysis; both are kept")

    config = {"target_sd": target_sd, "alpha": alpha}
    return StudyReproduction(table10=table10, fit_statistics=fit_stats, reconciliation=recon, equation2=equation2,
                             equation2_facts=eq_facts, optimum=optimum, curves=curves, inversions=inversions,
                             table3=table3, table3_internal=t3_internal, default_model=DEFAULT_MODEL,
                             target={"angle_deg": T, "target_sd": target_sd, "fixed": fixed, "bounds": bounds,
                                     "study_optimum": study_pt},
                             notes=tuple(notes), provenance=stamp(config))
