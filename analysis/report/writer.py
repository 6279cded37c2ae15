"""The HTML report: ONE self-contained file (CSS inline, figures as base64 PNG, no scripts, no
network), for a calibration (`write_calibration_report`, ``seedcal report DIR``, the last
stage of ``seedcal calibrate``) and for the study reproduced (`report_from_reproduce`).

Every section is a ``<section id=...>`` listed in `CALIBRATION_SECTIONS` (a Box-Behnken or
central composite design and its quadratic), `ADAPTIVE_SECTIONS` (an adaptive design and its
Gaussian process: the design's batches and band fraction, the GP's kernel and cross-validated
error, its contour with the credible band; no ANOVA) or `REPRODUCE_SECTIONS` (the report test
checks that each is rendered; a calibration folder that also holds the 4.3.6 or joint stage
adds `STAGE_SECTIONS` before Provenance). A calibration report opens with the answer
(`calibration_answer`: the calibrated parameters with their uncertainty, reachable or not,
the runs' regime, the validation error, the model's adequacy in words), then the
fidelity banner: the evaluator (or preset), its measured offset against the reference
preset where known, and the reminder that parameters calibrated on a simplified model belong
to that model.
"""
from __future__ import annotations

import html
import json
import math
import os
from pathlib import Path
from typing import Iterable

import numpy as np
import pandas as pd

from analysis.report import plots
from analysis.calibration.files import STAGE_DIRS
from analysis.stats.cross_validation import cross_validate
from analysis.stats.diagnostics import box_cox
from analysis.stats.gp import contour_band
from analysis.calibration.joint import JOINT_DIR, load_joint
from analysis.reproduce import study_factors
from analysis.stats.rsm import fit_response_surface
from analysis.study import study_table9
from analysis.calibration.wall_rolling import WALLS_DIR, load_walls
from seedcal import __version__
from seedcal import data as sdata
from seedcal.atomic import write_text
from seedcal.errors import InputError
from seedcal.jsonio import dumps

__all__ = ["calibration_report_html", "write_calibration_report", "calibration_answer", "report_from_reproduce",
           "write_reproduce_report", "stage_sections", "CALIBRATION_SECTIONS", "ADAPTIVE_SECTIONS",
           "REPRODUCE_SECTIONS", "STAGE_SECTIONS"]

CALIBRATION_SECTIONS = {
    "summary": "Summary", "fidelity": "Fidelity", "inputs": "Inputs and provenance", "plans": "Plans", "screening": "Single-factor screening",
    "anova": "ANOVA and fit statistics", "equations": "Equations", "diagnostics": "Diagnostics",
    "perturbation": "Perturbation", "surface": "Contour and 3-D surface", "solutions": "Solution set",
    "validation": "Validation", "drum": "Drum: regime map, snapshots and angle series", "provenance": "Provenance",
}
# an adaptive design fitted by a Gaussian process: no ANOVA, equations or quadratic diagnostics
ADAPTIVE_SECTIONS = {
    "summary": "Summary", "fidelity": "Fidelity", "inputs": "Inputs and provenance", "plans": "Plans", "screening": "Single-factor screening",
    "adaptive": "Adaptive design", "surrogate": "Gaussian-process surrogate",
    "inversion": "Contour and credible band", "solutions": "Solution set",
    "validation": "Validation", "drum": "Drum: regime map, snapshots and angle series", "provenance": "Provenance",
}
REPRODUCE_SECTIONS = {
    "fidelity": "What this is", "inputs": "Inputs and provenance", "table10": "Table 10", "fit": "Fit statistics",
    "equation2": "Equation 2", "diagnostics": "Diagnostics", "surface": "Contour and 3-D surface",
    "optimum": "The optimum (Equation 3)", "table3": "Table 3", "provenance": "Provenance",
}
# data/ notes shown with a calibration on the study's set-up
_CAL_NOTES = ("target_angle", "single_factor_levels", "table7_single_factor_settings", "calibrated_parameters")
_REP_NOTES = ("table9_bbd_angles", "table10_anova", "table10_fit_statistics", "equation2", "calibrated_parameters",
              "target_angle", "table2_external_factor_angles", "table3_external_factor_anova")

_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Helvetica,Arial,sans-serif;margin:0;color:#222;background:#fafafa}
header{background:#2c3e50;color:#fff;padding:14px 28px}
header h1{margin:0;font-size:22px} header p{margin:4px 0 0;font-size:13px;opacity:.85}
nav{padding:8px 28px;background:#ecf0f1;font-size:13px;position:sticky;top:0;border-bottom:1px solid #ccc}
nav a{margin-right:12px;color:#2c3e50;text-decoration:none} nav a:hover{text-decoration:underline}
main{padding:0 28px 40px;max-width:1200px}
section{background:#fff;border:1px solid #ddd;border-radius:6px;margin:18px 0;padding:6px 18px 14px}
h2{font-size:18px;border-bottom:1px solid #eee;padding-bottom:4px}
table{border-collapse:collapse;font-size:12px;margin:8px 0}
th,td{border:1px solid #ccc;padding:3px 7px;text-align:right}
th{background:#f0f3f5} td.t,th{text-align:left}
.banner{border-left:6px solid #e67e22;background:#fdf2e9;padding:8px 14px;margin:10px 0}
.ok{color:#1e8449;font-weight:600} .bad{color:#c0392b;font-weight:600}
pre{background:#f6f8fa;padding:8px;overflow-x:auto;font-size:12px;white-space:pre-wrap}
img{max-width:100%;height:auto;margin:6px 0} .fig{display:inline-block;vertical-align:top;margin-right:10px}
code{background:#f0f3f5;padding:1px 4px}
.tw{overflow-x:auto;max-width:100%} details{margin:4px 0} summary{cursor:pointer;color:#2c3e50}
"""


def _e(v) -> str:
    return html.escape(str(v))


def _num(v, fmt: str = ".5g") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return ""
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return format(float(v), fmt)
    return _e(v)


def _table(df: pd.DataFrame, fmt: str = ".5g", max_rows: int = 200) -> str:
    """A DataFrame as an HTML table; None/NaN cells blank (the notes say why)."""
    if df is None or len(df) == 0:
        return "<p><em>(empty)</em></p>"
    cols = list(df.columns)
    head = "".join(f"<th>{_e(c)}</th>" for c in cols)
    body = []
    # column by column: iterrows would upcast a row of ints to floats (63-bit seeds, run numbers)
    for row in zip(*[df[c].head(max_rows).tolist() for c in cols]):
        cells = []
        for v in row:
            if isinstance(v, (list, tuple, np.ndarray)):
                cells.append(f"<td class='t'>{_e(', '.join(_num(x, fmt) for x in v))}</td>")
            elif v is None or (not isinstance(v, str) and pd.isna(v)):
                cells.append("<td></td>")
            elif isinstance(v, str):
                cells.append(f"<td class='t'>{_e(v)}</td>")
            else:
                cells.append(f"<td>{_num(v, fmt)}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    more = f"<p><em>{len(df) - max_rows} more rows not shown</em></p>" if len(df) > max_rows else ""
    return (f"<div class='tw'><table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table></div>"
            f"{more}")


def _kv(d: dict, fmt: str = ".5g") -> str:
    return _table(pd.DataFrame({"item": list(d), "value": [v if not isinstance(v, dict) else dumps(v)
                                                           for v in d.values()]}).astype(object), fmt)


def _img(fig, alt: str) -> str:
    from analysis.report.plots import figure_base64
    return f'<div class="fig"><img alt="{_e(alt)}" src="data:image/png;base64,{figure_base64(fig)}"></div>'


def _safe_fig(make, alt: str) -> str:
    """A figure, or one line saying why it could not be drawn (a report is never lost to a plot)."""
    try:
        return _img(make(), alt)
    except Exception as exc:  # noqa: BLE001  (the reason goes into the report)
        return f"<p class='bad'>{_e(alt)}: not drawn ({_e(type(exc).__name__)}: {_e(exc)})</p>"


def _notes(notes: Iterable[str]) -> str:
    items = "".join(f"<li>{_e(n)}</li>" for n in notes)
    return f"<ul>{items}</ul>" if items else ""


def _data_notes(names) -> str:
    out = []
    for n in names:
        try:
            text = sdata.provenance(n)
        except InputError:
            continue
        if text:
            out.append(f"<details><summary>data/{_e(n)} (provenance note)</summary><pre>{_e(text)}</pre></details>")
    return "".join(out)


def _page(title: str, subtitle: str, sections: dict, bodies: dict) -> str:
    nav = "".join(f'<a href="#{k}">{_e(v)}</a>' for k, v in sections.items())
    secs = "".join(f'<section id="{k}"><h2>{_e(v)}</h2>{bodies.get(k, "<p><em>(nothing to show)</em></p>")}</section>'
                   for k, v in sections.items())
    return (f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>{_e(title)}</title>"
            f"<meta name='generator' content='seedcal {_e(__version__)}'><style>{_CSS}</style></head><body>"
            f"<header><h1>{_e(title)}</h1><p>{_e(subtitle)}</p></header><nav>{nav}</nav><main>{secs}</main>"
            f"</body></html>\n")


# ------------------------------------------------------------------------------------------
# calibration
# ------------------------------------------------------------------------------------------
def _surface_axes(result):
    """The two factors of the contour plots (the free ones first) and the others' values."""
    inv = result.inversion
    free = list(inv.free)
    names = [p.name for p in result.parameters]
    axes = (free + [n for n in names if n not in free])[:2]
    # the validated point; without one (target unreachable) the fixed values, else the design centre
    centre = {f.name: f.centre for f in result.fit.factors}
    others = {n: result.chosen.get(n, result.fixed.get(n, centre.get(n))) for n in names}
    return axes, others


def study_values(parameters) -> dict:
    """The study's final value of each parameter whose key is ``pairs.<pair>.<field>``, from
    data/calibrated_parameters.toml (empty where the study gives none)."""
    pairs = sdata.load_properties("calibrated_parameters").get("pairs", {})
    out = {}
    for p in parameters:
        parts = p.key.split(".")
        if len(parts) == 3 and parts[0] == "pairs" and parts[2] in pairs.get(parts[1], {}):
            out[p.name] = float(pairs[parts[1]][parts[2]])
    return out


def _drum_files(directory: Path, stage_dirs) -> tuple[list[Path], list[Path]]:
    pngs, series = [], []
    for d in stage_dirs:
        d = directory / d
        if d.is_dir():
            pngs += sorted(d.rglob("snapshot_*.png"))
            series += sorted(d.rglob("angle_series.csv"))
    return pngs, series


def calibration_report_html(result) -> str:
    """The calibration report (module docstring) as one HTML string: the quadratic's sections
    (`CALIBRATION_SECTIONS`), or for an adaptive design fitted by a Gaussian process
    (``design_name == "adaptive"``) `ADAPTIVE_SECTIONS`."""

    r = result
    b = _shared_bodies(r, plots)
    if _is_gp(r):
        sections = dict(ADAPTIVE_SECTIONS)
        b.update(_gp_bodies(r, plots))
    else:
        sections = dict(CALIBRATION_SECTIONS)
        b.update(_quadratic_bodies(r, plots))
    b["solutions"] = _solutions_html(r)
    b["validation"] = _validation_body(r, plots)
    b["drum"] = _drum_html(r, STAGE_DIRS)
    b["provenance"] = _provenance_html(r)
    b["summary"] = _summary_html(r)
    extra = stage_sections(Path(r.directory))  # 4.3.6 and the joint calibration, when they were run
    if extra:
        prov = sections.pop("provenance")
        for k, (title, body) in extra.items():
            sections[k], b[k] = title, body
        sections["provenance"] = prov
    t = r.target
    return _page("seedcal calibration report", f"{r.directory} - evaluator {r.evaluator['spec']} - target "
                 f"{t['response']} = {t['value']:g}", sections, b)


def _interval(v) -> str:
    return "" if not v else f"{v[0]:.4g} .. {v[1]:.4g}"


def _regime(r) -> dict:
    """How the runs behaved, from the evaluator's run-quality columns (the DEM's `slipping`)."""
    frames = {"screening": r.screening, "design": r.design, "validation": r.validation}
    counts = {}
    for stage, f in frames.items():
        if isinstance(f, pd.DataFrame) and len(f) and "slipping" in f.columns:
            counts[stage] = (int((pd.to_numeric(f["slipping"], errors="coerce") > 0.5).sum()), len(f))
    if not counts:
        return {"reported": False, "slipped": None,
                "text": f"not reported: evaluator {r.evaluator['spec']} gives no regime (a response surface has no "
                        f"drum)"}
    slipped = sum(n for n, _ in counts.values())
    per = ", ".join(f"{stage} {n} of {m}" for stage, (n, m) in counts.items())
    text = ("no run slipped: every angle is a dynamic angle of repose" if slipped == 0 else
            f"{slipped} runs SLIPPED (the bed slid on the wall as a block; their angle is a wall-friction angle, "
            f"not a dynamic angle of repose): {per}")
    return {"reported": True, "slipped": slipped, "by_stage": {k: list(v) for k, v in counts.items()}, "text": text}


def calibration_answer(result) -> dict:
    """The answer of a calibration, first: what the report and ``seedcal calibrate`` open with.

    Returns
    -------
    dict
        ``parameters``: per parameter, value [-], fixed (bool), solution_set (low, high: the
        range over the settings that meet the target), pi_band (settings whose prediction
        interval holds the target), target_band (within the target's spread; needs its SD);
        ``reachable``, ``identifiability``; ``regime`` (`_regime`); ``validation``: n, mean,
        target, relative_error_percent, within_pi (the mean inside the prediction interval at
        the chosen point), text; ``adequacy``: adequate (bool or None) and verdict in words.
    """
    r = result
    inv = r.inversion
    params = []
    for p in r.parameters:
        name = p.name
        params.append({"name": name, "value": r.chosen.get(name), "fixed": name in r.fixed,
                       "solution_set": inv.ranges.get(name), "pi_band": inv.uncertainty.get(name),
                       "target_band": inv.uncertainty_target.get(name)})
    v, t = r.validation_summary, r.target
    if v.get("n"):
        lo, hi = v.get("pi_low"), v.get("pi_high")
        within = None if lo is None or hi is None else bool(lo <= v["mean"] <= hi)
        val = {"n": v["n"], "mean": v["mean"], "target": t["value"], "relative_error_percent": v["relative_error_percent"],
               "within_pi": within,
               "text": f"{v['n']} runs at the {'chosen' if inv.reachable else 'closest achievable'} point: mean "
                       f"{v['mean']:.4g} against the target {t['value']:g}, relative error "
                       f"{v['relative_error_percent']:+.3g} %"
                       + ("" if within is None else
                          f"; the mean is {'inside' if within else 'OUTSIDE'} the model's 95 % prediction interval "
                          f"({lo:.4g} .. {hi:.4g})")}
    else:
        val = {"n": 0, "text": f"not run ({v.get('reason', 'no validation runs')})"}
    fit = r.fit
    if hasattr(fit, "adequacy"):
        adequacy = {"adequate": fit.adequacy["adequate"], "verdict": fit.adequacy["verdict"]}
    else:  # a Gaussian process: Design-Expert's rules are for polynomials; say what it has
        fs = fit.fit_statistics
        pred = fs.get("pred_r2")
        adequacy = {"adequate": None if pred is None else pred >= 0,
                    "verdict": "Gaussian process (Design-Expert's rules are for polynomials): leave-one-out pred. R2 "
                               + ("n/a" if pred is None else f"{pred:.4g}")
                               + (", WORSE THAN THE MEAN of the data" if pred is not None and pred < 0 else "")
                               + (f", LOO RMSE {fs['loo_rmse']:.4g}" if fs.get("loo_rmse") is not None else "")}
    return {"parameters": params, "reachable": bool(inv.reachable), "identifiable": bool(inv.identifiable),
            "identifiability": inv.identifiability, "message": inv.message, "regime": _regime(r),
            "validation": val, "adequacy": adequacy}


def answer_lines(result) -> list[str]:
    """`calibration_answer` as text lines (the opening of ``seedcal calibrate``'s summary)."""
    a = calibration_answer(result)
    lines = ["Answer:"]
    for p in a["parameters"]:
        if p["value"] is None:
            continue
        extra = "fixed" if p["fixed"] else "; ".join(x for x in (
            f"solution set {_interval(p['solution_set'])}" if p["solution_set"] else "",
            f"PI band {_interval(p['pi_band'])}" if p["pi_band"] else "",
            f"target band {_interval(p['target_band'])}" if p["target_band"] else "") if x)
        lines.append(f"  {p['name']} = {p['value']:.4g}" + (f"  ({extra})" if extra else ""))
    lines.append(f"  target {'REACHABLE' if a['reachable'] else 'NOT REACHABLE'}; "
                 + ("identifiable" if a["identifiable"] else "not identifiable (see the solution set)"))
    lines.append(f"  regime: {a['regime']['text']}")
    lines.append(f"  validation: {a['validation']['text']}")
    lines.append(f"  model: {a['adequacy']['verdict']}")
    return lines


def _summary_html(r) -> str:
    a = calibration_answer(r)
    rows = []
    for p in a["parameters"]:
        rows.append({"parameter": p["name"], "value": p["value"], "how": "fixed" if p["fixed"] else "calibrated",
                     "solution set": _interval(p["solution_set"]), "prediction-interval band": _interval(p["pi_band"]),
                     "target-spread band": _interval(p["target_band"]) or ("" if p["fixed"] else "target SD not given")})
    ok = lambda flag: "ok" if flag else "bad"  # noqa: E731
    adequate = a["adequacy"]["adequate"]
    val = a["validation"]
    err = val.get("relative_error_percent")
    return ("<h3>Calibrated parameters</h3>" + _table(pd.DataFrame(rows).astype(object), ".4g")
            + "<p>Uncertainty: the solution set holds every setting whose prediction meets the target; the "
              "prediction-interval band those whose 95 % prediction interval contains it.</p>"
            + f"<p class='{ok(a['reachable'])}'>{_e(a['message'][:1].upper() + a['message'][1:])}</p>"
            + f"<p class='{ok(a['identifiable'])}'>{_e(a['identifiability'])}</p>"
            + f"<p class='{ok(a['regime']['slipped'] in (0, None))}'>Regime of the runs: {_e(a['regime']['text'])}</p>"
            + f"<p class='{ok(val.get('n') and (val.get('within_pi') is not False))}'>Validation: {_e(val['text'])}"
              f"</p>" + (f"<p>Validation error against the target: <b>{err:+.3g} %</b>.</p>" if err is not None else "")
            + f"<p class='{ok(adequate is not False)}'>Model: {_e(a['adequacy']['verdict'])}</p>")


def _is_gp(r) -> bool:
    return getattr(r.fit, "surrogate", None) == "gp"


def _shared_bodies(r, plots) -> dict:
    """Fidelity banner, inputs, plans and screening: the same for every design."""
    t = r.target
    b = {}
    fid = r.fidelity
    off = fid.get("offset_vs_reference_deg")
    b["fidelity"] = (
        f"<div class='banner'><p><b>Evaluator:</b> <code>{_e(r.evaluator['spec'])}</code>"
        + (f" &mdash; {_e(r.evaluator['description'])}" if r.evaluator.get("description") else "") + "</p>"
        f"<p><b>Kind:</b> {_e(fid.get('kind'))}; <b>preset:</b> {_e(fid.get('preset') or 'none')}; "
        f"<b>measured offset against the reference preset:</b> "
        + (f"{off:+.3g} deg" if isinstance(off, (int, float)) else "not known (not measured)") + "</p>"
        + (f"<p>{_e(fid['offset_detail'])}</p>" if fid.get("offset_detail") else "")
        + f"<p>{_e(fid.get('statement', ''))}</p>"
        "<p>Parameters calibrated on a simplified model belong to that model.</p>"
        + "".join(f"<p class='bad'>{_e(n)}</p>" for n in r.notes if "SLIPPED" in n) + "</div>")
    ptab = pd.DataFrame([{**p.to_dict(), "levels": p.levels} for p in r.parameters])
    tgt = {"response": t["response"], "target": t["value"],
           "target standard uncertainty": t.get("target_sd") if t.get("target_sd") else "not given (not published)",
           "conditions": t.get("conditions") or "as given", "source": t.get("source"),
           "definition": t.get("definition") or ""}
    b["inputs"] = ("<h3>Target</h3>" + _kv(tgt) + "<h3>Free parameters</h3>" + _table(ptab)
                   + "<h3>Fixed</h3>" + (_kv({k: v_ for k, v_ in r.fixed.items()}) if r.fixed else "<p>none</p>")
                   + (("<h3>Held constant in every run</h3>" + _kv(r.constants)) if r.constants else "")
                   + "<h3>Data notes</h3>" + _data_notes(_CAL_NOTES))
    what = "adaptive design (Latin hypercube, then batches toward the target contour)" if _is_gp(r) else \
        _e(r.design_name)
    b["plans"] = (f"<h3>Screening: single-factor sweeps ({len(r.screening)} runs)</h3>" + _table(r.screening)
                  + f"<h3>Design: {what} over the narrowed ranges ({len(r.design)} runs)</h3>"
                  + _table(r.design.drop(columns=[c for c in r.design.columns if c.endswith("__coded")])))
    nar = r.narrowing.drop(columns=["levels", "responses"])
    b["screening"] = (_safe_fig(lambda: plots.single_factor_plot(r.narrowing, r.screening, r.response, t["value"]),
                                "single-factor sweeps") + "<h3>Ranges narrowed for the design</h3>" + _table(nar))
    return b


def _quadratic_bodies(r, plots) -> dict:
    """ANOVA of the full quadratic (and of the reduced one where it is inverted), then the
    equations, diagnostics, perturbation, contour and 3-D surface of the model inverted."""
    t, fit = r.target, r.fit
    full = fit if getattr(r, "full_fit", None) is None else r.full_fit
    b = {}

    def stats(f):
        return pd.DataFrame({"statistic": list(f.fit_statistics), "value": list(f.fit_statistics.values())}).astype(object)
    parts = ["<h3>ANOVA of the full quadratic (partial sums of squares, coded units)</h3>", _table(full.anova, ".4g"),
             "<h3>Fit statistics of the full quadratic</h3>", _table(stats(full), ".4g")]
    if full is not fit:
        parts += [f"<h3>ANOVA of the reduced quadratic, the model inverted ({_e(' + '.join(fit.terms[1:]))})</h3>",
                  _table(fit.anova, ".4g"), "<h3>Fit statistics of the reduced quadratic</h3>", _table(stats(fit), ".4g")]
    if r.fit_summary is not None:
        for name in ("sequential", "lack_of_fit", "statistics"):
            try:
                parts += [f"<h3>Fit summary: {name.replace('_', ' ')}</h3>", _table(r.fit_summary.to_frame(name), ".4g")]
            except Exception:  # noqa: BLE001  (a table name this version lacks)
                pass
    if r.reduction is not None:
        parts += ["<h3>Model reduction</h3>", f"<pre>{_e(r.reduction.summary())}</pre>"]
    parts.append(_notes(fit.notes))
    b["anova"] = "".join(parts)
    b["equations"] = (f"<p>The {'reduced' if full is not fit else 'full'} quadratic, the model inverted and "
                      f"validated against:</p><p><b>Coded:</b> <code>{_e(fit.coded_equation)}</code></p>"
                      f"<p><b>Actual:</b> <code>{_e(fit.actual_equation)}</code></p>"
                      + "<h3>Coefficients (coded)</h3>" + _table(fit.coefficients(), ".4g")
                      + ("<h3>Canonical analysis</h3><pre>" + _e(r.canonical.summary()) + "</pre>"
                         if r.canonical is not None else ""))
    b["diagnostics"] = (_safe_fig(lambda: plots.diagnostics_plot(fit, r.box_cox), "diagnostics")
                        + (f"<pre>{_e(r.box_cox.summary())}</pre>" if r.box_cox is not None else "")
                        + (f"<details><summary>per-run diagnostics</summary>{_table(r.diagnostics.to_frame(), '.4g')}"
                           f"</details>" if r.diagnostics is not None else ""))
    b["perturbation"] = _safe_fig(lambda: plots.perturbation_plot(fit), "perturbation plot")
    (ax_x, ax_y), others = _surface_axes(r)
    b["surface"] = (_contour_figures(r, plots)
                    + _safe_fig(lambda: plots.surface3d_plot(fit, ax_x, ax_y, others, t["value"], mark=r.chosen),
                                "3-D surface") + _study_point_line(r))
    return b


def _contour_figures(r, plots, band=None) -> str:
    """The contour plot over the first two free factors, and a zoom onto the solution curve."""
    t, inv, fit = r.target, r.inversion, r.fit
    (ax_x, ax_y), others = _surface_axes(r)
    curve = inv.curve if (list(inv.free)[:2] == [ax_x, ax_y] and len(inv.free) == 2) else None
    sv = study_values(r.parameters)
    ref = {k: sv[k] for k in (ax_x, ax_y)} if ax_x in sv and ax_y in sv else None
    box = plots.zoom_box(fit, ax_x, ax_y, curve, [r.chosen, ref]) if curve is not None and len(curve) else None
    kw = dict(mark=r.chosen, reference=ref, band=band)
    third = [f.name for f in fit.factors if f.name not in (ax_x, ax_y) and f.is_numeric]
    slices = ""
    if third and band is None:  # the target contour at the third factor's low, centre and high
        slices = _safe_fig(lambda: plots.contour_slices(fit, ax_x, ax_y, others, t["value"], third[0],
                                                        mark=r.chosen), f"contour slices over {third[0]}")
    return (_safe_fig(lambda: plots.contour_plot(fit, ax_x, ax_y, others, t["value"], curve, inv.solutions, **kw),
                      "contour")
            + (_safe_fig(lambda: plots.contour_plot(fit, ax_x, ax_y, others, t["value"], curve, inv.solutions,
                                                    box=box, **kw), "contour, zoomed") if box is not None else "")
            + slices)


def _study_point_line(r) -> str:
    sv = study_values(r.parameters)
    (ax_x, ax_y), _ = _surface_axes(r)
    if ax_x in sv and ax_y in sv:
        return (f"<p>Diamond: the study's own result ({_e(', '.join(f'{k} = {v_:g}' for k, v_ in sv.items()))}, "
                f"data/calibrated_parameters.toml).</p>")
    return ""


def _gp_bodies(r, plots) -> dict:
    """The adaptive design, its Gaussian process and the GP's contour with its band."""

    t, fit = r.target, r.fit
    rec = (r.stages.get("design") or {}).get("adaptive") or {}
    settings = rec.get("settings") or {}
    hist = pd.DataFrame(rec.get("history") or [])
    b = {}
    free = [f.name for f in fit.factors]
    held = {k: v for k, v in r.fixed.items() if k not in free}
    # -- the design
    intro = (f"<p>{len(r.design)} runs in {int(hist['batch'].max()) + 1 if len(hist) else '?'} batches (batch 0: the "
             f"initial Latin hypercube), stopped on <b>{_e(rec.get('stopped'))}</b>"
             + (" (converged: the band fraction reached the tolerance)" if rec.get("converged") else "")
             + "; each next batch was placed where the target contour is least certain (expected improvement of "
             "|y - target| under the GP). Free: " + _e(", ".join(free))
             + ("; held in every run: " + _e(", ".join(f"{k} = {v:g}" for k, v in held.items())) if held else "")
             + ".</p>")
    order = r.design[[c for c in ("run", "batch", "point_type") if c in r.design.columns] + free + [r.response]]
    (ax_x, ax_y), others = _surface_axes(r)
    runs_fig = (_safe_fig(lambda: plots.contour_plot(fit, ax_x, ax_y, others, t["value"], runs=r.design),
                          "runs in the factor plane") if len(free) >= 2 else
                _safe_fig(lambda: plots.gp_profile_plot(fit, t["value"], runs=r.design), "runs along the factor"))
    b["adaptive"] = (intro + "<h3>Settings</h3>" + _kv({k: "default" if v_ is None else v_ for k, v_ in settings.items()})
                     + (_safe_fig(lambda: plots.band_fraction_plot(hist, settings.get("tolerance")),
                                  "band fraction per batch") if len(hist) else "<p>No batch history recorded.</p>")
                     + runs_fig + "<h3>Band fraction per step</h3>" + _table(hist.astype(object), ".4g")
                     + "<h3>Runs in order</h3>" + _table(order, ".5g"))
    # -- the surrogate
    kern = fit.to_frame("kernel")
    kern.loc[len(kern)] = ["log_marginal_likelihood", "", fit.log_marginal_likelihood]
    kern.loc[len(kern)] = ["noise_sd", "", fit.noise_sd]
    if fit.pure_error_variance is not None:
        kern.loc[len(kern)] = ["pure_error_sd", f"{fit.pure_error_df} df", math.sqrt(fit.pure_error_variance)]
    cv_notes, loo = [], None
    try:
        cv = cross_validate(r.design, r.response, list(fit.factors), method="loo",
                            gp_options={"kernel": fit.kernel, "n_restarts": fit.n_restarts})
        cv_html = (_table(cv.to_frame("models").astype(object), ".4g")
                   + f"<p>Smallest cross-validated RMSE: <b>{_e(cv.best or 'none')}</b>.</p>")
        preds = cv.to_frame("predictions")["gp"]
        loo = None if preds.isna().any() else preds.to_numpy(dtype=float)
        cv_notes = list(cv.notes)
    except InputError as exc:
        cv_html = f"<p class='bad'>Cross-validation not available: {_e(exc)}</p>"
    b["surrogate"] = (
        f"<p>{_e(r.response)} ~ GP({_e(fit.kernel)}) + white noise over the coded free factors "
        f"({fit.n_runs} runs, {fit.n_distinct} distinct points), hyperparameters by maximum likelihood "
        f"({fit.n_restarts} restarts).</p>"
        "<p><b>No ANOVA:</b> a Gaussian process has no model terms to test; its fit is judged by the "
        "cross-validated error below.</p>"
        "<h3>Kernel</h3>" + _table(kern.astype(object), ".5g")
        + "<h3>Fit statistics (closed-form LOO, hyperparameters held)</h3>"
        + _kv({k: v_ for k, v_ in fit.fit_statistics.items()})
        + "<h3>Leave-one-out cross-validation (every model refitted without each run)</h3>" + cv_html
        + _safe_fig(lambda: plots.gp_diagnostics_plot(fit, loo), "GP diagnostics")
        + _notes(list(fit.notes) + cv_notes))
    # -- its inversion: the contour and its credible band
    if len(free) >= 2:
        extra = {k: float(r.chosen[k]) for k in free if k not in (ax_x, ax_y)}
        try:   # the credible band (the mean's interval: the design's own band) and a new run's
            band = contour_band(fit, t["value"], fixed=extra, interval="ci")
            new_run = contour_band(fit, t["value"], fixed=extra, interval="pi")
        except InputError as exc:
            band = None
            band_html = f"<p class='bad'>No band: {_e(exc)}</p>"
        else:
            hw = band.half_width
            band_html = (f"<p>Shaded: the credible band, the settings whose {100 * (1 - band.alpha):g} % credible "
                         f"interval of the mean response holds the target (the band the adaptive design narrows), "
                         f"{100 * band.band_fraction:.3g} % of the box"
                         + (f" ({', '.join(f'{k} = {v_:g}' for k, v_ in extra.items())})" if extra else "")
                         + "; half-width normal to the contour "
                         + (f"{hw.min():.3g} .. {hw.max():.3g} coded units" if hw.size else "not defined (no contour)")
                         + f". The wider band of a new run's {100 * (1 - new_run.alpha):g} % predictive interval "
                         f"(noise included) covers {100 * new_run.band_fraction:.3g} % of the box.</p>"
                         + _notes(band.notes))
        b["inversion"] = (band_html + _contour_figures(r, plots, band=band) + _study_point_line(r))
    else:
        b["inversion"] = (_safe_fig(lambda: plots.gp_profile_plot(fit, t["value"], runs=r.design, mark=r.chosen),
                                    "the GP along its factor with its intervals")
                          + "<p>One free factor: the solution set is the roots of the mean, with the band where the "
                            "intervals hold the target.</p>")
    return b


def _solutions_html(r) -> str:
    inv = r.inversion
    return (f"<p><b>{_e(inv.message)}</b></p>"
            f"<p class='{'ok' if inv.identifiable else 'bad'}'>Identifiability: {_e(inv.identifiability)}</p>"
            + "<h3>Ranges on the solution set</h3>"
            + _kv({k: f"{a:.5g} .. {b_:.5g}" for k, (a, b_) in inv.ranges.items()})
            + ("<h3>Prediction-interval band</h3>" + _kv({k: f"{a:.5g} .. {b_:.5g}"
                                                          for k, (a, b_) in inv.uncertainty.items()})
               if inv.uncertainty else "")
            + ("<h3>Target-spread band</h3>" + _kv({k: f"{a:.5g} .. {b_:.5g}"
                                                    for k, (a, b_) in inv.uncertainty_target.items()})
               if inv.uncertainty_target else "<p>No target-spread band: the target's SD was not given.</p>")
            + "<h3>Ranked solutions</h3>" + _table(inv.solutions)
            + f"<details><summary>the solution curve ({len(inv.curve)} points)</summary>"
            + _table(inv.curve_frame()) + "</details>"
            + ("<p>Chosen for validation (best ranked): " if inv.reachable else
               "<p>Validated instead (closest achievable; the target is not reachable): ")
            + _e(", ".join(f"{k} = {x:.5g}" for k, x in r.chosen.items())) + "</p>" + _notes(inv.notes))


def _validation_body(r, plots) -> str:
    t, v = r.target, r.validation_summary
    if not v.get("n"):
        return (f"<p class='bad'>Not run: {_e(v.get('reason', ''))}. The closest achievable point is in the "
                f"solution-set section; rerun with another target, or with --if-unreachable closest to "
                f"validate it.</p>")
    return _validation_html(r, t, v, v.get("relative_error_percent"), v.get("study_claim_percent"), plots)


def _provenance_html(r) -> str:
    # an adaptive stage's settings and history are shown in their own section
    stages = pd.DataFrame([{"stage": k, **{c: x for c, x in d.items() if c != "adaptive"}} for k, d in r.stages.items()])
    return (_kv(r.provenance) + "<h3>Stages (campaigns)</h3>" + _table(stages, ".3g")
            + f"<p>Wall time of this call: {r.wall_s:.3g} s.</p><h3>Notes</h3>" + _notes(r.notes))


# ------------------------------------------------------------------------------------------
# the further stages (shown when present): 4.3.6 wall rolling friction, joint calibration
# ------------------------------------------------------------------------------------------
STAGE_SECTIONS = {"walls": "Wall rolling friction (4.3.6)", "joint": "Joint calibration over drum conditions"}


def stage_sections(directory: Path) -> dict:
    """``{section id: (title, html)}`` for the stage results saved under a calibration folder
    (``4_walls/walls.json``, ``5_joint/joint.json``); empty when none was run."""
    out = {}
    walls = load_walls(Path(directory) / WALLS_DIR)
    if walls is not None:
        out["walls"] = (STAGE_SECTIONS["walls"], _walls_html(walls))
    joint = load_joint(Path(directory) / JOINT_DIR)
    if joint is not None:
        out["joint"] = (STAGE_SECTIONS["joint"], _joint_html(joint))
    return out


def _walls_figure(walls: dict):
    from matplotlib.figure import Figure
    ws = walls["walls"]
    fig = Figure(figsize=(3.8 * len(ws), 3.3))
    axes = fig.subplots(1, len(ws), squeeze=False)[0]
    for ax, w in zip(axes, ws):
        x = np.array([r["rolling_friction"] for r in w["runs"]], dtype=float)
        y = np.array([r["angle_deg"] for r in w["runs"]], dtype=float)
        ax.plot(x, y, "o", color="#2c3e50", ms=4, label="runs")
        c = w["crossing"]
        if c.get("coefficients"):
            xs = np.linspace(x.min(), x.max(), 100)
            ax.plot(xs, np.polyval(c["coefficients"][::-1], xs), color="#2980b9", lw=1.2, label=f"{c['method']} fit")
        ax.axhline(w["target"]["angle_deg"], color="#c0392b", lw=1.4, ls="--",
                   label=f"physical {w['target']['angle_deg']:g} deg")
        if c.get("value") is not None:
            ax.axvline(c["value"], color="#27ae60", lw=1.2, label=f"seedcal {c['value']:.4g}")
            if c.get("ci_low") is not None:
                ax.axvspan(c["ci_low"], c["ci_high"], color="#27ae60", alpha=0.15)
        if w.get("study_value") is not None:
            ax.axvline(w["study_value"], color="#8e44ad", lw=1.0, ls=":", label=f"the study {w['study_value']:g}")
        ax.set_xlabel(f"rolling friction seed-{w['wall']} [-]")
        ax.set_ylabel("dynamic angle of repose [deg]")
        ax.set_title(f"{w['wall']} wall", fontsize=10)
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def _walls_html(walls: dict) -> str:
    rows = []
    for w in walls["walls"]:
        c = w["crossing"]
        rows.append({"wall": w["wall"], "r/min": w["condition"].get("drum.rpm"),
                     "fill ratio": w["condition"].get("drum.fill_ratio"), "physical angle [deg]": w["target"]["angle_deg"],
                     "source": w["target"]["source"], "runs": len(w["runs"]), "seedcal": c.get("value"),
                     "CI low": c.get("ci_low"), "CI high": c.get("ci_high"), "the study": w.get("study_value"),
                     "fit at the study's value [deg]": w.get("predicted_at_study")})
    notes = [f"{w['wall']}: {n}" for w in walls["walls"] for n in w.get("notes", [])] + list(walls.get("notes", []))
    return (f"<p>Evaluator <code>{_e(walls['evaluator']['spec'])}</code>; held in every run "
            f"({_e(walls.get('fixed_source', ''))}): "
            + _e(", ".join(f"{k} = {v:g}" for k, v in walls.get("fixed", {}).items())) + ". "
            f"Crossing: {_e(walls.get('method'))} fit, {100 * (1 - float(walls.get('alpha', 0.05))):g} % interval. "
            "The study's results (0.011 Q235, 0.010 ABS; data/calibrated_parameters.toml) are shown beside seedcal's."
            "</p>" + _table(pd.DataFrame(rows).astype(object))
            + _safe_fig(lambda: _walls_figure(walls), "wall rolling-friction sweeps") + _notes(notes))


def _joint_figure(joint: dict):
    from matplotlib.figure import Figure
    res = joint["residuals"]
    fig = Figure(figsize=(4.6, 4.0))
    ax = fig.subplots()
    m = np.array([r["measured"] for r in res], dtype=float)
    p = np.array([r["predicted"] for r in res], dtype=float)
    ax.plot(m, p, "o", color="#2c3e50")
    for r in res:
        ax.annotate(str(r["condition"]), (r["measured"], r["predicted"]), fontsize=7, xytext=(3, 3),
                    textcoords="offset points")
    lo, hi = float(min(m.min(), p.min())) - 0.5, float(max(m.max(), p.max())) + 0.5
    ax.plot([lo, hi], [lo, hi], color="#c0392b", lw=1.0, ls="--", label="measured = predicted")
    ax.set_xlabel("measured angle [deg]")
    ax.set_ylabel("predicted at the joint estimate [deg]")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def _joint_html(joint: dict) -> str:
    est = pd.DataFrame([{"parameter": k, "estimate": v, "CI low": (joint["ci"].get(k) or [None, None])[0],
                         "CI high": (joint["ci"].get(k) or [None, None])[1]} for k, v in joint["estimate"].items()])
    res = pd.DataFrame(joint["residuals"]).drop(columns=["alone_identifiable"], errors="ignore")
    # green only when the data pin every parameter inside its range (not merely in principle)
    rng = {p["name"]: p["levels"][-1] - p["levels"][0] for p in joint.get("parameters", [])}
    ok = bool(joint.get("identifiable")) and all(
        k in joint["ci"] and joint["ci"][k][1] - joint["ci"][k][0] < rng.get(k, math.inf) for k in joint["estimate"])
    return (f"<p>Evaluator <code>{_e(joint['evaluator']['spec'])}</code>; {len(joint['conditions'])} conditions, "
            f"{_e(joint['design_name'])} of {len(joint['design'])} runs at each; fixed: "
            + _e(", ".join(f"{k} = {v:g}" for k, v in joint.get("fixed", {}).items()) or "none")
            + f"; weighted least squares ({'by the measured SDs' if joint.get('weighted') else 'equal weights'}), "
            f"chi2 {float(joint['chi2']):.4g} on {int(joint['dof'])} df.</p>"
            + f"<p class='{'ok' if ok else 'bad'}'>Identifiability: {_e(joint['identifiability'])}</p>"
            + "<h3>Joint estimate</h3>" + _table(est.astype(object))
            + "<h3>Per condition (residuals at the estimate; each condition inverted alone)</h3>"
            + _table(res.astype(object), ".4g")
            + _safe_fig(lambda: _joint_figure(joint), "measured against predicted angles") + _notes(joint.get("notes", [])))


def _validation_html(r, t, v, rel, claim, plots) -> str:
    return (
        f"<p>{v['n']} runs at the {'chosen parameters' if r.inversion.reachable else 'CLOSEST ACHIEVABLE point (the target is not reachable)'}, each with its own seed (packing): mean "
        f"<b>{v['mean']:.4g}</b> deg, SD {_num(v.get('sd'), '.3g')} deg, against the physical {t['value']:g} deg: "
        f"relative error <b class='{'ok' if claim is not None and abs(rel) < float(claim) else 'bad'}'>"
        f"{rel:+.3g} %</b>.</p>"
        + (f"<p>The study: simulated {v['study_simulated_deg']:g} deg against physical {v['study_physical_deg']:g} deg, "
           f"{v['study_relative_error_percent']:+.3g} % (it reports &lt; {claim} %).</p>" if claim is not None else "")
        + f"<p>Model prediction at the chosen point: {v['predicted']:.4g} deg (95 % PI "
        f"{_num(v.get('pi_low'), '.4g')} .. {_num(v.get('pi_high'), '.4g')}).</p>"
        + (f"<p class='bad'>{int((r.validation['slipping'] > 0.5).sum())} of {len(r.validation)} validation runs "
           f"SLIPPED: the bed slid on the wall as a block, so their angle is a wall-friction angle, not a dynamic "
           f"angle of repose.</p>" if "slipping" in r.validation.columns and (r.validation["slipping"] > 0.5).any()
           else "")
        + _safe_fig(lambda: plots.validation_plot(r.validation, r.response, t["value"], v["predicted"],
                                                  (v.get("pi_low"), v.get("pi_high")), v.get("study_simulated_deg")),
                    "validation") + _table(r.validation))


def _regime_map_html(r, STAGE_DIRS) -> str:
    """The regime map (`analysis.report.plots.regime_map_plot`) at the calibration's target with every
    DEM run of its stages at its settled fill and wall friction; empty without DEM runs."""
    pts = []
    for d in STAGE_DIRS.values():
        for f in sorted((Path(r.directory) / d).glob("runs/run-*/result.json")):
            try:
                with open(f) as fh:
                    p = plots.regime_point(json.load(fh))
            except (OSError, ValueError, KeyError, TypeError):   # a run's file is not this report's to fail on
                continue
            if p is not None:
                pts.append(p)
    if not pts:
        return ""
    target = float(r.target["value"])
    slipped = sum(p[3] == "slipping" for p in pts)
    return (f"<h3>Regime map</h3><p>{len(pts)} DEM runs at their settled bulk fill and seed-wall friction, "
            f"{slipped} slipping; the curve is the wall friction a rigid bed needs to stand at "
            f"{target:g} deg (`dem_core.slip`): below it, the bed slips before it gets there.</p>"
            + _safe_fig(lambda: plots.regime_map_plot(pts, targets=(target,),
                                                      title="This calibration's runs and the slip boundary"),
                        "regime map"))


def _drum_html(r, STAGE_DIRS) -> str:
    regime = _regime_map_html(r, STAGE_DIRS)
    # the validation runs' drums: the first run's start, every run's end, their angle series
    pngs, series = _drum_files(Path(r.directory), [STAGE_DIRS["validation"]])
    starts = [p for p in pngs if p.name == "snapshot_start.png"]
    pngs = starts[:1] + [p for p in pngs if p.name != "snapshot_start.png"]
    if pngs or series:
        import base64
        parts = []
        for p in pngs[:6]:
            data = base64.b64encode(p.read_bytes()).decode("ascii")
            parts.append(f'<div class="fig"><img style="max-width:380px" alt="{_e(p.name)}" '
                         f'src="data:image/png;base64,{data}">'
                         f'<br><small>{_e(p.relative_to(r.directory))}</small></div>')
        frames = {}
        for s in series[:8]:
            try:
                f = pd.read_csv(s, comment="#")  # dem_core writes its provenance as '#' lines
                if {"t_s", "angle_deg"} <= set(f.columns):
                    frames[f"{s.parent.parent.parent.name}/{s.parent.name}"] = f[["t_s", "angle_deg"]]
            except Exception:  # noqa: BLE001
                continue
        if frames:
            parts.append(_safe_fig(lambda: plots.angle_series_plot(frames), "angle time series"))
        return regime + "".join(parts)
    else:
        return regime + (f"<p>None: evaluator <code>{_e(r.evaluator['spec'])}</code> writes no drum snapshots or "
                         f"angle series (a response surface has no drum).</p>")


def write_calibration_report(result, path: str | os.PathLike) -> Path:
    """Write the calibration report to `path` atomically."""
    return write_text(path, calibration_report_html(result))


# ------------------------------------------------------------------------------------------
# the study reproduced
# ------------------------------------------------------------------------------------------
def report_from_reproduce(result) -> str:
    """The study reproduced (`analysis.reproduce.reproduce()`'s result) as one HTML string."""

    r = result
    b = {"fidelity": "<div class='banner'><p>The study's published tables recomputed from <code>seedcal.data</code>: "
                     "no simulation. The surfaces are the study's (its EDEM model as fitted in Table 9/10); numbers "
                     "are compared at the printed precision.</p></div>",
         "inputs": _data_notes(_REP_NOTES)}
    b["table10"] = _table(r.table10, ".4g")
    rec = r.reconciliation
    if rec.get("row") is not None:
        b["table10"] += (f"<p>Reconciliation: Table 9 run {_e(rec['row'])}, {_e(rec['column'])}: printed "
                         f"{_num(rec['published'])}, the value that reproduces Table 10 {_num(rec['corrected'])} "
                         f"({_e(rec['matches'])} of {_e(rec['of'])} published figures, against "
                         f"{_e(rec['matched_as_printed'])} as printed). Both values are kept.</p>")
    b["fit"] = _table(r.fit_statistics, ".4g")
    b["equation2"] = _table(r.equation2, ".4f") + _kv(r.equation2_facts)
    t9, _ = study_table9()
    fit = fit_response_surface(t9, "angle_deg", study_factors(), model="quadratic", where="table9_bbd_angles")
    try:
        bc = box_cox(fit)
    except InputError:
        bc = None
    b["diagnostics"] = ("<p>The default model (" + _e(r.default_model) + "), Table 9 reconciled.</p>"
                        + _safe_fig(lambda: plots.diagnostics_plot(fit, bc), "diagnostics")
                        + _safe_fig(lambda: plots.perturbation_plot(fit), "perturbation plot"))
    tgt = r.target
    study = tgt["study_optimum"]
    fixed = dict(tgt["fixed"])
    others = {**study, **fixed}
    inv = r.inversions[r.default_model]
    b["surface"] = (_safe_fig(lambda: plots.contour_plot(fit, "E", "F", others, tgt["angle_deg"], inv.curve,
                                                         inv.solutions, mark=study, mark_label="study's optimum"),
                              "contour")
                    + _safe_fig(lambda: plots.surface3d_plot(fit, "E", "F", others, tgt["angle_deg"], mark=study),
                                "3-D surface"))
    b["optimum"] = (_safe_fig(lambda: plots.curves_plot(r.curves, "E", "F", study,
                                                        f"{tgt['angle_deg']:g} deg at G = {fixed.get('G')}"),
                              "solution curves") + _table(r.optimum, ".4g")
                    + f"<p class='bad'>Identifiability ({_e(r.default_model)}): {_e(inv.identifiability)}</p>")
    b["table3"] = _table(r.table3, ".4g") + _table(pd.DataFrame(r.table3_internal).astype(object))
    b["provenance"] = _kv(r.provenance) + "<h3>Notes</h3>" + _notes(r.notes)
    return _page("seedcal: the study reproduced", "Tables 9/10, Equations 2 and 3, Table 3 from the published data",
                 REPRODUCE_SECTIONS, b)


def write_reproduce_report(result, path: str | os.PathLike) -> Path:
    return write_text(path, report_from_reproduce(result))
