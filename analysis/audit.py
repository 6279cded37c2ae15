"""Audit of published response-surface tables: against the data, against themselves, and the
single data cells that would reconcile them.

`audit(data, response, published, ...)` takes published figures in the shape of
`seedcal fit --json` (any subset of ``anova`` rows, ``fit`` statistics, ``coefficients``) and
reports

- ``mismatches``: published figures that the data, refitted, do not reproduce at the printed
  precision (a value printed with d decimals matches when the recomputed value lies within half
  a unit of its last digit; ``"<0.0001"`` matches any value below 0.0001);
- ``internal``: the published table checked against itself, with interval arithmetic on the
  printed (rounded) values, so rounding alone never fails a check: MS = SS/df, F = MS/MS_Residual
  for every row (Lack of Fit: MS/MS_Pure-Error), p from F and the df, Residual = Lack of Fit +
  Pure Error and Cor Total = Block + Model + Residual (SS and df), R2 and adjusted R2 from the SS,
  Std. Dev. from MS_Residual. Without a Residual row, each row's F implies a residual mean square
  (MS/F); those intervals must share a common value;
- ``corrections``: single data cells (run label, column, published, corrected) that bring more
  published figures into agreement, best first, with how many each brings in. A response cell's
  value is solved for: every sum of squares is a quadratic form in the response, so each one is
  an exact quadratic in the changed cell (three evaluations), and the least-squares fit to the
  published sums of squares (residuals in units of their printed half-unit) is a quartic whose
  minimum is found from the roots of its cubic derivative. The value is rounded to the data's
  printed precision, refitted, and its matches counted. A factor cell is tried at each other
  level its column takes (a misprinted level).

Published values may be JSON numbers or strings; strings keep trailing zeros (``"0.6900"``, four
decimals), numbers give the decimals of their shortest repr.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from decimal import Decimal, InvalidOperation
from typing import Any, Mapping

import numpy as np
import pandas as pd
from scipy import stats

from seedcal.errors import InputError
from seedcal.jsonio import to_jsonable
from seedcal.provenance import stamp
from seedcal.results import SummaryMixin
from analysis.stats.anova import anova_table
from analysis.stats.rsm import fit_response_surface

__all__ = ["audit", "AuditResult", "Printed", "parse_printed", "internal_checks"]

_EPS = 1e-9  # relative slack on interval ends (floating point only)


# --------------------------------------------------------------------------------------------
# printed numbers
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Printed:
    """A printed number: its value, the interval it stands for, and its text.

    ``"3.3"`` stands for [3.25, 3.35]; ``"<0.0001"`` for [0, 0.0001]; an integer for itself.
    """

    value: float
    lo: float
    hi: float
    text: str
    bound: str = "="  # "=", "<" or ">"

    def contains(self, x: float) -> bool:
        slack = _EPS * max(1.0, abs(self.value))
        return self.lo - slack <= x <= self.hi + slack

    def to_json(self):
        return self.text if self.bound != "=" else self.value


_BOUND = re.compile(r"^\s*([<>])\s*=?\s*(.+)$")


def parse_printed(v: Any, what: str = "value") -> Printed | None:
    """A published value (number or string) as a `Printed`; None for null, '' or '-'."""
    if v is None:
        return None
    if isinstance(v, bool):
        raise InputError(f"{what}: {v!r} is not a number")
    text = str(v).strip() if isinstance(v, str) else repr(float(v)) if isinstance(v, float) else str(v)
    if text in ("", "-", "--", "null", "None"):
        return None
    bound = "="
    m = _BOUND.match(text)
    if m:
        bound, text_num = m.group(1), m.group(2).strip()
    else:
        text_num = text
    try:
        dec = Decimal(text_num)
    except InvalidOperation:
        raise InputError(f"{what}: {v!r} is not a number") from None
    if not dec.is_finite():
        raise InputError(f"{what}: {v!r} is not finite")
    value = float(dec)
    exp = dec.as_tuple().exponent
    half = 0.5 * 10.0 ** exp if exp < 0 else 0.0  # integers (df, counts) are exact
    if isinstance(v, float) and exp >= 0:
        half = 0.0
    if bound == "<":
        return Printed(value, min(0.0, value) if value <= 0 else 0.0, value, text, "<")
    if bound == ">":
        return Printed(value, value, math.inf, text, ">")
    return Printed(value, value - half, value + half, text)


# interval helpers (a, b) with a <= b
def _div(x, y):
    if y[0] <= 0 <= y[1]:
        return (-math.inf, math.inf)
    c = [x[0] / y[0], x[0] / y[1], x[1] / y[0], x[1] / y[1]]
    return (min(c), max(c))


def _add(*xs):
    return (sum(x[0] for x in xs), sum(x[1] for x in xs))


def _sub(x, y):
    return (x[0] - y[1], x[1] - y[0])


def _overlap(x, y):
    slack = _EPS * max(1.0, abs(x[0]), abs(x[1]) if math.isfinite(x[1]) else 1.0)
    return x[0] <= y[1] + slack and y[0] <= x[1] + slack


def _iv(p: Printed):
    return (p.lo, p.hi)


def _fmt_iv(x):
    return [None if not math.isfinite(v) else float(v) for v in x]


# --------------------------------------------------------------------------------------------
# published figures
# --------------------------------------------------------------------------------------------
def _published(pub: Mapping) -> dict:
    """{'anova': {source: {col: Printed}}, 'fit': {stat: Printed}, 'coefficients': {kind: {term: Printed}}}."""
    if not isinstance(pub, Mapping):
        raise InputError("published: expected a JSON object in the shape of `seedcal fit --json`")
    # every key `seedcal fit --json` writes (a fit's own JSON is a valid "published" file: the
    # README's example audits one); only anova, fit and coefficients carry figures to compare
    known = {"anova", "fit", "coefficients", "response", "n_runs", "model", "terms", "factors", "notes",
             "provenance", "source", "adequacy", "transform", "selection", "fit_summary", "diagnostics",
             "box_cox", "canonical", "ridge"}
    unknown = sorted(set(pub) - known)
    if unknown:
        raise InputError(f"published: unknown key {unknown[0]!r} (expected anova, fit, coefficients)")
    out = {"anova": {}, "fit": {}, "coefficients": {}}
    rows = pub.get("anova") or []
    if not isinstance(rows, list):
        raise InputError("published: 'anova' must be a list of rows {source, ss, df, ms, f, p}")
    for i, row in enumerate(rows):
        if not isinstance(row, Mapping) or "source" not in row:
            raise InputError(f"published: anova row {i + 1} has no 'source'")
        src = str(row["source"])
        bad = sorted(set(row) - {"source", "ss", "df", "ms", "f", "p"})
        if bad:
            raise InputError(f"published: anova row {src!r}: unknown column {bad[0]!r}")
        out["anova"][src] = {k: parse_printed(row.get(k), f"published anova {src!r} {k}")
                             for k in ("ss", "df", "ms", "f", "p") if parse_printed(row.get(k), "x") is not None}
    fit = pub.get("fit") or {}
    if not isinstance(fit, Mapping):
        raise InputError("published: 'fit' must be an object of statistics")
    for k, v in fit.items():
        p = parse_printed(v, f"published fit {k}")
        if p is not None:
            out["fit"][str(k)] = p
    coefs = pub.get("coefficients") or {}
    if not isinstance(coefs, Mapping):
        raise InputError("published: 'coefficients' must be {coded: {...}, actual: {...}}")
    for kind, d in coefs.items():
        if kind not in ("coded", "actual") or not isinstance(d, Mapping):
            raise InputError(f"published: coefficients {kind!r}: expected 'coded' or 'actual' objects")
        out["coefficients"][kind] = {str(t): parse_printed(v, f"published coefficient {t}") for t, v in d.items()
                                     if parse_printed(v, "x") is not None}
    return out


# --------------------------------------------------------------------------------------------
# internal consistency
# --------------------------------------------------------------------------------------------
def _check(name, source, published, implied, ok, detail=""):
    return {"check": name, "source": source, "published": published, "implied": implied,
            "consistent": bool(ok), "detail": detail}


def internal_checks(published: Mapping, n_runs: int | None = None, df_resid: int | None = None) -> list[dict]:
    """Checks of a published table against itself (module docstring). `published` is the raw
    PUB.json mapping; `n_runs` and `df_resid` (from the data) fill in what the table omits."""
    pub = _published(published)
    A, fit = pub["anova"], pub["fit"]
    out: list[dict] = []
    res = A.get("Residual")
    lof, pe = A.get("Lack of Fit"), A.get("Pure Error")

    def ms_iv(row):
        if "ms" in row:
            return _iv(row["ms"])
        if "ss" in row and "df" in row and row["df"].value > 0:
            return _div(_iv(row["ss"]), _iv(row["df"]))
        return None

    # MS = SS / df
    for src, row in A.items():
        if {"ss", "df", "ms"} <= set(row) and row["df"].value > 0:
            imp = _div(_iv(row["ss"]), _iv(row["df"]))
            out.append(_check("MS = SS/df", src, row["ms"].to_json(), _fmt_iv(imp), _overlap(imp, _iv(row["ms"]))))
    df_res = res["df"].value if res is not None and "df" in res else df_resid
    ms_res = ms_iv(res) if res is not None else None
    skip = {"Residual", "Lack of Fit", "Pure Error", "Cor Total", "Block"}
    # F = MS / MS_residual, and p from F
    implied_mse = []
    for src, row in A.items():
        if src in skip or "f" not in row:
            continue
        ms = ms_iv(row)
        if ms is None:
            continue
        if ms_res is not None:
            imp = _div(ms, ms_res)
            out.append(_check("F = MS/MS_Residual", src, row["f"].to_json(), _fmt_iv(imp), _overlap(imp, _iv(row["f"]))))
        else:
            implied_mse.append((src, _div(ms, _iv(row["f"]))))
    if lof is not None and pe is not None and "f" in lof:
        ml, mp = ms_iv(lof), ms_iv(pe)
        if ml is not None and mp is not None:
            imp = _div(ml, mp)
            out.append(_check("F = MS_LackOfFit/MS_PureError", "Lack of Fit", lof["f"].to_json(), _fmt_iv(imp),
                              _overlap(imp, _iv(lof["f"]))))
    if implied_mse:
        lo = max(iv[0] for _, iv in implied_mse)
        hi = min(iv[1] for _, iv in implied_mse)
        detail = "; ".join(f"{s}: {a:.4g}..{b:.4g}" for s, (a, b) in implied_mse)
        out.append(_check("common MS_Residual implied by every row (MS/F)", "all rows", None,
                          _fmt_iv((lo, hi)) if lo <= hi else None, lo <= hi * (1 + _EPS), detail))
    for src, row in A.items():
        if "f" not in row or "p" not in row or "df" not in row or src in ("Residual", "Pure Error", "Cor Total"):
            continue
        d2 = pe["df"].value if src == "Lack of Fit" and pe is not None and "df" in pe else \
            (df_res if src != "Lack of Fit" else None)
        if d2 is None or d2 <= 0 or row["df"].value <= 0:
            continue
        F = _iv(row["f"])
        imp = (float(stats.f.sf(F[1], row["df"].value, d2)), float(stats.f.sf(max(F[0], 0.0), row["df"].value, d2)))
        out.append(_check("p = P(F > F | df)", src, row["p"].to_json(), _fmt_iv(imp), _overlap(imp, _iv(row["p"])),
                          f"df {row['df'].value:g}, {d2:g}" + ("" if res is not None else " (residual df from the data)")))
    # additivity
    if res is not None and lof is not None and pe is not None:
        for col in ("ss", "df"):
            if all(col in r for r in (res, lof, pe)):
                imp = _add(_iv(lof[col]), _iv(pe[col]))
                out.append(_check(f"Residual {col} = Lack of Fit + Pure Error", "Residual", res[col].to_json(),
                                  _fmt_iv(imp), _overlap(imp, _iv(res[col]))))
    tot, mod = A.get("Cor Total"), A.get("Model")
    if tot is not None and mod is not None and res is not None:
        blk = A.get("Block")
        for col in ("ss", "df"):
            parts = [r for r in (blk, mod, res) if r is not None]
            if all(col in r for r in parts) and col in tot:
                imp = _add(*[_iv(r[col]) for r in parts])
                out.append(_check(f"Cor Total {col} = {'Block + ' if blk is not None else ''}Model + Residual",
                                  "Cor Total", tot[col].to_json(), _fmt_iv(imp), _overlap(imp, _iv(tot[col]))))
    if mod is not None and "df" in mod:
        terms = [r["df"].value for s, r in A.items() if s not in skip | {"Model"} and "df" in r]
        if terms:
            ok = abs(sum(terms) - mod["df"].value) < 0.5
            out.append(_check("Model df = sum of term df", "Model", mod["df"].to_json(), float(sum(terms)), ok))
    if n_runs is not None and tot is not None and "df" in tot:
        out.append(_check("Cor Total df = runs - 1", "Cor Total", tot["df"].to_json(), float(n_runs - 1),
                          abs(tot["df"].value - (n_runs - 1)) < 0.5))
    # fit statistics from the table
    if mod is not None and res is not None and "ss" in mod and "ss" in res:
        ssm, ssr = _iv(mod["ss"]), _iv(res["ss"])
        if "r2" in fit:
            imp = (ssm[0] / (ssm[0] + ssr[1]), ssm[1] / (ssm[1] + ssr[0]))
            out.append(_check("R2 = SS_Model/(SS_Model + SS_Residual)", "fit", fit["r2"].to_json(), _fmt_iv(imp),
                              _overlap(imp, _iv(fit["r2"]))))
        if "adj_r2" in fit and "df" in mod and "df" in res and res["df"].value > 0:
            dfm, dfr = mod["df"].value, res["df"].value
            # 1 - (ssr/dfr) / ((ssm+ssr)/(dfm+dfr)): increasing in ssm, decreasing in ssr
            f = lambda a, b: 1.0 - (b / dfr) / ((a + b) / (dfm + dfr))  # noqa: E731
            imp = (f(ssm[0], ssr[1]), f(ssm[1], ssr[0]))
            out.append(_check("adjusted R2 from SS and df", "fit", fit["adj_r2"].to_json(), _fmt_iv(imp),
                              _overlap(imp, _iv(fit["adj_r2"]))))
        if "pred_r2" in fit and "press" in fit and tot is not None and "ss" in tot:
            st, pr = _iv(tot["ss"]), _iv(fit["press"])
            imp = (1 - pr[1] / st[0], 1 - pr[0] / st[1])
            out.append(_check("predicted R2 = 1 - PRESS/SS_Cor-Total", "fit", fit["pred_r2"].to_json(), _fmt_iv(imp),
                              _overlap(imp, _iv(fit["pred_r2"]))))
    if ms_res is not None and "std_dev" in fit:
        imp = (math.sqrt(max(ms_res[0], 0)), math.sqrt(max(ms_res[1], 0)))
        out.append(_check("Std. Dev. = sqrt(MS_Residual)", "fit", fit["std_dev"].to_json(), _fmt_iv(imp),
                          _overlap(imp, _iv(fit["std_dev"]))))
    if "std_dev" in fit and "mean" in fit and "cv_percent" in fit and fit["mean"].lo > 0:
        imp = _div((100 * fit["std_dev"].lo, 100 * fit["std_dev"].hi), _iv(fit["mean"]))
        out.append(_check("C.V. % = 100 Std. Dev./Mean", "fit", fit["cv_percent"].to_json(), _fmt_iv(imp),
                          _overlap(imp, _iv(fit["cv_percent"]))))
    if "p" in (lof or {}) and "lack_of_fit_p" in fit:
        ok = _overlap(_iv(lof["p"]), _iv(fit["lack_of_fit_p"]))
        out.append(_check("lack-of-fit p: table = text", "Lack of Fit", lof["p"].to_json(),
                          fit["lack_of_fit_p"].to_json(), ok))
    return out


# --------------------------------------------------------------------------------------------
# comparison with the data
# --------------------------------------------------------------------------------------------
def _recomputed(fit) -> dict:
    """{quantity: value} of a fit, named as the comparisons name them."""
    out = {}
    for r in fit.anova.to_dict(orient="records"):
        for k in ("ss", "df", "ms", "f", "p"):
            if r[k] is not None and not (isinstance(r[k], float) and math.isnan(r[k])):
                out[f"anova.{r['source']}.{k}"] = float(r[k])
    for k, v in fit.fit_statistics.items():
        if v is not None:
            out[f"fit.{k}"] = float(v)
    lof = fit.anova[fit.anova["source"] == "Lack of Fit"]
    if len(lof) and lof.iloc[0]["p"] is not None:
        out["fit.lack_of_fit_p"] = float(lof.iloc[0]["p"])
    for k, v in fit.params_coded.items():
        out[f"coefficients.coded.{k}"] = float(v)
    for k, v in fit.params_actual.items():
        out[f"coefficients.actual.{k}"] = float(v)
    return out


def _flat_published(pub: dict) -> dict:
    out = {}
    for src, row in pub["anova"].items():
        for k, p in row.items():
            out[f"anova.{src}.{k}"] = p
    for k, p in pub["fit"].items():
        out[f"fit.{k}"] = p
    for kind, d in pub["coefficients"].items():
        for t, p in d.items():
            out[f"coefficients.{kind}.{t}"] = p
    return out


def _compare(flat_pub: dict, rec: dict) -> list[dict]:
    rows = []
    for q, p in flat_pub.items():
        r = rec.get(q)
        rows.append({"quantity": q, "published": p.to_json(), "recomputed": r,
                     "match": (r is not None and p.contains(r))})
    return rows


def _decimals(frame: pd.DataFrame, column: str) -> int:
    """Printed decimals of a data column (the most any cell shows)."""
    best = 0
    for v in frame[column]:
        try:
            e = Decimal(repr(float(v)) if not isinstance(v, str) else v.strip()).as_tuple().exponent
        except (InvalidOperation, ValueError):
            continue
        best = max(best, -e if isinstance(e, int) and e < 0 else 0)
    return best


# --------------------------------------------------------------------------------------------
# result
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class AuditResult(SummaryMixin):
    """Result of `audit`.

    Attributes
    ----------
    response : str
    consistent : bool
        Every published figure is reproduced and every internal check passes.
    comparisons : DataFrame
        quantity, published, recomputed, match: every published figure against the refit.
    mismatches : list of dict
        The comparisons that fail (quantity, published, recomputed).
    internal : list of dict
        Checks of the published table against itself (check, source, published, implied
        interval, consistent, detail).
    corrections : list of dict
        Single data cells that reconcile data and published figures, best first: row (run
        label), column, published (the data's value), corrected, matches (published figures
        reproduced after the change), of (figures compared), gained (over the data as given),
        fixed (the quantities it brings into agreement).
    notes : tuple of str
    provenance : dict
    """

    response: str
    consistent: bool
    comparisons: pd.DataFrame
    mismatches: list
    internal: list
    corrections: list
    n_matched: int
    notes: tuple = ()
    provenance: dict = field(default_factory=dict)

    def to_frame(self, table: str = "comparisons") -> pd.DataFrame:
        """``comparisons``, ``internal`` or ``corrections`` as a DataFrame."""
        if table == "comparisons":
            return self.comparisons.copy()
        if table == "internal":
            return pd.DataFrame(self.internal, columns=["check", "source", "published", "implied", "consistent", "detail"])
        if table == "corrections":
            return pd.DataFrame(self.corrections, columns=["row", "column", "published", "corrected", "matches", "of",
                                                           "gained", "fixed"])
        raise InputError(f"to_frame: unknown table {table!r} (comparisons, internal, corrections)")

    def to_dict(self) -> dict:
        """The `seedcal audit --json` object."""
        return to_jsonable({
            "response": self.response,
            "consistent": self.consistent,
            "matched": self.n_matched,
            "compared": len(self.comparisons),
            "mismatches": self.mismatches,
            "internal": self.internal,
            "corrections": self.corrections,
            "comparisons": self.comparisons.to_dict(orient="records"),
            "notes": list(self.notes),
            "provenance": self.provenance,
        })

    def summary(self) -> str:
        lines = [f"Audit of published figures for {self.response}: "
                 f"{'consistent' if self.consistent else 'NOT consistent'}; "
                 f"{self.n_matched} of {len(self.comparisons)} published figures reproduced from the data"]
        if self.mismatches:
            lines.append("Mismatches (published vs recomputed):")
            for m in self.mismatches:
                r = m["recomputed"]
                lines.append(f"  {m['quantity']:<34} {str(m['published']):>12}  {'absent' if r is None else format(r, '.6g'):>12}")
        bad = [c for c in self.internal if not c["consistent"]]
        lines.append(f"Internal checks: {len(self.internal) - len(bad)} of {len(self.internal)} consistent")
        for c in bad:
            lines.append(f"  FAILS {c['check']} [{c['source']}]: published {c['published']}, implied {c['implied']}"
                         + (f" ({c['detail']})" if c["detail"] else ""))
        if self.corrections:
            lines.append("Single-cell corrections, best first:")
            for c in self.corrections:
                lines.append(f"  run {c['row']}, {c['column']}: {c['published']} -> {c['corrected']}: "
                             f"{c['matches']} of {c['of']} figures reproduced (+{c['gained']})")
        lines += [f"Note: {n}" for n in self.notes]
        return "\n".join(lines)

    def _repr_html_(self):
        import html
        return "<pre>" + html.escape(self.summary()) + "</pre>"


# --------------------------------------------------------------------------------------------
# the audit
# --------------------------------------------------------------------------------------------
def _ss_vector(fit, y, sources):
    """Published-SS sources' values for response vector y (design fixed): fast, no refit."""
    a = anova_table(fit.X, y, fit.column_term, fit.terms, ss_type=fit.ss_type, block_X=getattr(fit, "_block_X", None),
                    point_keys=fit.point_keys())
    t = a.table.set_index("source")["ss"]
    return np.array([float(t[s]) if s in t.index and t[s] is not None else np.nan for s in sources])


def audit(data: pd.DataFrame, response: str, published: Mapping, factors=None, model="quadratic",
          block: str | None = None, sidecar=None, ss_type: int = 3, where: str = "data",
          run_column: str = "run", max_corrections: int = 5, factor_cells: bool = True) -> AuditResult:
    """Audit published figures against `data` (module docstring).

    Parameters
    ----------
    data : DataFrame
        The published results table (one row per run).
    response : str
        Response column [response units].
    published : mapping
        Published figures in the shape of `seedcal fit --json` (any subset of ``anova`` rows,
        ``fit``, ``coefficients``); values as numbers or strings (strings keep trailing zeros).
    factors, model, block, sidecar, ss_type, where
        As `analysis.stats.rsm.fit_response_surface`.
    run_column : str
        Column holding the run labels named by corrections (row numbers from 1 without it).
    max_corrections : int
        Corrections reported.
    factor_cells : bool
        Also try each factor cell at the other levels of its column.
    """

    pub = _published(published)
    flat = _flat_published(pub)
    if not flat:
        raise InputError("published: no figures to compare (give anova rows, fit statistics or coefficients)")
    frame = data.reset_index(drop=True)

    def refit(df):
        return fit_response_surface(df, response, factors=factors, model=model, block=block, sidecar=sidecar,
                                    ss_type=ss_type, where=where)

    fit = refit(frame)
    facs = list(fit.factors)
    notes = []
    unknown = [q for q in flat if q.startswith("anova.") and q.split(".")[1] not in set(fit.anova["source"])]
    if unknown:
        notes.append(f"published ANOVA rows absent from the refit: {sorted({q.split('.')[1] for q in unknown})}")
    comps = _compare(flat, _recomputed(fit))
    base_matches = sum(c["match"] for c in comps)
    internal = internal_checks(published, n_runs=len(frame), df_resid=fit.df_resid)
    mismatches = [{"quantity": c["quantity"], "published": c["published"], "recomputed": c["recomputed"]}
                  for c in comps if not c["match"]]
    labels = frame[run_column].tolist() if run_column in frame.columns else list(range(1, len(frame) + 1))
    if run_column not in frame.columns:
        notes.append(f"no {run_column!r} column: corrections name rows by number (from 1)")

    corrections = []
    if mismatches:
        fac_cols = {f.name for f in facs}
        cand = []  # (value-error, row index, column, new value)
        # response cells: exact quadratic per published SS, least squares on them
        ss_pub = [(q.split(".")[1], p) for q, p in flat.items() if q.startswith("anova.") and q.endswith(".ss")
                  and p.bound == "="]
        y = np.asarray(fit.y, dtype=float)
        dec = _decimals(frame, response)
        if ss_pub and hasattr(fit, "X"):
            sources = [s for s, _ in ss_pub]
            pv = np.array([p.value for _, p in ss_pub])
            h = np.array([max(p.hi - p.value, 1e-12 * max(1, abs(p.value))) for _, p in ss_pub])
            s0 = _ss_vector(fit, y, sources)
            keep = np.isfinite(s0)
            scale = max(float(np.std(y)), 1e-12)
            for i in range(len(y)):
                e = np.zeros_like(y)
                e[i] = scale
                sp, sm = _ss_vector(fit, y + e, sources), _ss_vector(fit, y - e, sources)
                # q(u) = s0 + b u + c u^2, u = change / scale
                b, c = (sp - sm) / 2, (sp + sm) / 2 - s0
                r0, r1, r2 = ((s0 - pv) / h)[keep], (b / h)[keep], (c / h)[keep]
                # g(u) = sum (r0 + r1 u + r2 u^2)^2; g'(u) = 0 is a cubic
                poly = np.array([4 * np.sum(r2 * r2), 6 * np.sum(r1 * r2), 2 * np.sum(r1 * r1 + 2 * r0 * r2),
                                 2 * np.sum(r0 * r1)])
                roots = np.roots(poly) if np.any(poly[:3]) else np.array([0.0])
                roots = roots[np.abs(roots.imag) < 1e-9].real
                if not len(roots):
                    continue
                g = [np.sum((r0 + r1 * u + r2 * u * u) ** 2) for u in roots]
                u = roots[int(np.argmin(g))]
                new = round(float(y[i] + u * scale), dec)
                if new != round(float(y[i]), dec):
                    cand.append((float(min(g)), i, response, new))
            cand.sort()
            cand = cand[: max(3 * int(max_corrections), 10)]
        if factor_cells:
            for f in facs:
                if f.name not in frame.columns or not f.is_numeric:
                    continue
                levels = sorted(set(pd.to_numeric(frame[f.name], errors="coerce").dropna().tolist()))
                for i in range(len(frame)):
                    for lev in levels:
                        if lev != frame.at[i, f.name]:
                            cand.append((math.inf, i, f.name, lev))
            if any(c.startswith(f"{f.name}__") for f in facs for c in frame.columns):
                notes.append("coded columns present: factor cells tried in the natural column only where it drives the coding")
        seen = set()
        for _, i, col, new in cand:
            key = (i, col, new)
            if key in seen:
                continue
            seen.add(key)
            df = frame.copy()
            if col not in fac_cols:
                df[col] = df[col].astype(float)
            df.at[i, col] = new
            try:
                alt = refit(df)
            except InputError:
                continue
            cc = _compare(flat, _recomputed(alt))
            m = sum(c["match"] for c in cc)
            if m > base_matches:
                fixed = [c["quantity"] for c, c0 in zip(cc, comps) if c["match"] and not c0["match"]]
                corrections.append({"row": labels[i], "column": col, "published": frame.at[i, col], "corrected": new,
                                    "matches": int(m), "of": len(cc), "gained": int(m - base_matches), "fixed": fixed})
        corrections.sort(key=lambda c: (-c["matches"], str(c["column"]) != response))
        corrections = corrections[: int(max_corrections)]
        if not corrections:
            notes.append("no single data cell brings more published figures into agreement")
    consistent = not mismatches and all(c["consistent"] for c in internal)
    comp_frame = pd.DataFrame(comps, columns=["quantity", "published", "recomputed", "match"]).astype(object)
    config = {"response": response, "model": model if isinstance(model, str) else list(model), "block": block,
              "ss_type": ss_type, "factors": [f.to_dict() for f in facs]}
    return AuditResult(response=response, consistent=consistent, comparisons=comp_frame, mismatches=mismatches,
                       internal=internal, corrections=corrections, n_matched=int(base_matches),
                       notes=tuple(notes + list(fit.notes)), provenance=stamp(config))


def published_from_tables(anova: pd.DataFrame | None = None, fit: Mapping | None = None,
                          coefficients: Mapping | None = None) -> dict:
    """Build the PUB.json mapping from tables whose cells are the printed text (strings).

    `anova` has columns source and any of ss, df, ms, f, p (text as printed, e.g. "<0.0001").
    """
    out: dict = {}
    if anova is not None:
        rows = []
        for r in anova.to_dict(orient="records"):
            row = {"source": str(r["source"])}
            for k in ("ss", "df", "ms", "f", "p"):
                v = r.get(k)
                if v is not None and not (isinstance(v, float) and math.isnan(v)) and str(v).strip() not in ("", "-"):
                    row[k] = str(v).strip()
            rows.append(row)
        out["anova"] = rows
    if fit:
        out["fit"] = {k: (str(v) if not isinstance(v, str) else v) for k, v in fit.items()}
    if coefficients:
        out["coefficients"] = {k: dict(v) for k, v in coefficients.items()}
    return out
