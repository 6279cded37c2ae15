"""Response-surface fits: `fit_response_surface` and its results object.

The model is fitted in coded units (DESIGN.md: the coded design is the master copy) with
statsmodels OLS; the ANOVA and fit statistics are Design-Expert's (`analysis.stats.anova`); the
actual-unit equation is the coded polynomial expanded exactly (x_coded = (x - centre) /
half_range), not a refit, so both equations give the same predictions to rounding.

>>> from seedcal.data import load_table
>>> from doe.factors import Factor
>>> factors = [Factor("E", 0.01, 0.03), Factor("F", 0.3, 0.5), Factor("G", 0.01, 0.03)]
>>> table9 = load_table("table9_bbd_angles")
>>> fit = fit_response_surface(table9, "angle_deg", factors)
>>> print(round(fit.params_coded["F"], 2))
3.83

The study's Equation (2) prints 3.74: its coefficients are this fit with run 5 at 40.86
rather than Table 9's 40.16 (data/equation2.md).

>>> run5 = table9.assign(angle_deg=table9.angle_deg.where(table9.run != 5, 40.86))
>>> print(round(fit_response_surface(run5, "angle_deg", factors).params_coded["F"], 2))
3.74
"""
from __future__ import annotations

import itertools
from math import comb
from typing import Mapping, Sequence

import numpy as np
import pandas as pd
import statsmodels.api as sm

from analysis.stats.anova import (AnovaResult, aliased_columns, anova_table,
                            fit_statistics, format_anova, model_adequacy)
from doe.coding import resolve_coding
from doe.factors import Factor, as_jsonable_factors
from doe.plan import coded_column, factor_candidates, plan_column_role
from doe.terms import MODELS, model_matrix, model_terms, parse_terms, term_name
from seedcal.errors import InputError
from seedcal.provenance import stamp
from doe.terms import is_hierarchical

__all__ = ["fit_response_surface", "ResponseSurfaceFit", "response_values"]

_FIT_LABELS = {"std_dev": "Std. Dev.", "mean": "Mean", "cv_percent": "C.V. %", "r2": "R2",
               "adj_r2": "Adjusted R2", "pred_r2": "Predicted R2", "press": "PRESS",
               "adeq_precision": "Adeq Precision"}


def response_values(frame: pd.DataFrame, response: str, where: str = "data") -> np.ndarray:
    """The response column as floats; every missing or non-numeric cell is named by row (1-based)."""
    if response not in frame.columns:
        raise InputError(f"{where}: no response column {response!r} (columns: {', '.join(map(str, frame.columns))})")
    raw = frame[response]
    vals = pd.to_numeric(raw, errors="coerce").to_numpy(dtype=float, na_value=np.nan)
    bad = np.flatnonzero(~np.isfinite(vals))
    if bad.size:
        rows = ", ".join(str(i + 1) for i in bad[:8]) + (" ..." if bad.size > 8 else "")
        cell = raw.iloc[int(bad[0])]
        shown = repr(cell) if isinstance(cell, str) else str(cell)  # 'inf', not np.float64(inf)
        what = "missing or NaN" if pd.isna(cell) or str(cell).strip().lower() in ("", "nan") else f"not a finite number ({shown})"
        raise InputError(f"{where}, column {response!r}: response {what} in row(s) {rows}")
    # Sums of squares of values this large overflow float64 (n values, deviations up to twice
    # the largest): refuse the cell rather than fit infinities.
    limit = float(np.sqrt(np.finfo(float).max / (64.0 * len(vals))))
    big = np.flatnonzero(np.abs(vals) > limit)
    if big.size:
        i = int(big[0])
        raise InputError(f"{where}, row {i + 1}, column {response!r}: response {raw.iloc[i]!s} is too large to fit "
                         f"(|value| above {limit:.3g} overflows the sums of squares)")
    return vals


def factor_names(frame: pd.DataFrame, response: str, factors, sidecar, block) -> tuple[list[str], dict, list[str]]:
    """Factor names, the explicit definitions, and notes about how the names were found.

    Named factors (`factors`) are the factors, and nothing else is: the other columns are
    listed in a note. Only without them are factors inferred (sidecar > coded columns > every
    column that is not the response, the block or a plan column in any spelling), with a note.
    """
    notes: list[str] = []
    options: dict[str, Factor] = {}
    if factors is not None:
        if isinstance(factors, (str, Factor)):
            factors = [factors]
        names = []
        for f in factors:
            if isinstance(f, Factor):
                options[f.name] = f
                names.append(f.name)
            elif isinstance(f, str):
                names.append(f)
            else:
                raise InputError(f"factors: expected Factor objects or names, got {type(f).__name__}")
        if not names:
            raise InputError("factors: none given")
        if len(set(names)) != len(names):
            twice = next(n for n in names if names.count(n) > 1)
            raise InputError(f"factors: factor {twice!r} is given twice")
        used = set(names) | {coded_column(n) for n in names} | {response, block}
        ignored = [str(c) for c in frame.columns if c not in used and plan_column_role(c) is None]
        if ignored:
            shown = ", ".join(ignored[:8]) + (" ..." if len(ignored) > 8 else "")
            notes.append(f"column(s) not used (not a named factor, the response or a plan column): {shown}")
        return names, options, notes
    if sidecar:
        return [f.name for f in sidecar], options, notes
    coded = [c[: -len("__coded")] for c in frame.columns if str(c).endswith("__coded")]
    if coded:
        return coded, options, notes
    names = factor_candidates(frame, exclude=(response, block))
    if not names:
        raise InputError("data: no factor columns besides the response")
    notes.append(f"factors not given: taken as every column other than the response and the plan columns "
                 f"({', '.join(map(str, names))}); name the factors (--factor NAME, factors=[...]) to leave "
                 f"other columns out")
    return [str(n) for n in names], options, notes


def block_columns(frame: pd.DataFrame, block: str | None, where: str):
    if block is None:
        return None, (), np.zeros(len(frame), dtype=object)
    if block not in frame.columns:
        raise InputError(f"{where}: no block column {block!r}")
    labels = frame[block]
    if labels.isna().any():
        i = int(np.flatnonzero(labels.isna().to_numpy())[0])
        raise InputError(f"{where}, row {i + 1}, column {block!r}: block label missing")
    labels = labels.astype(str).str.strip().to_numpy()
    levels = tuple(sorted(set(labels), key=lambda s: (len(s), s)))
    if len(levels) < 2:
        return None, levels, labels
    Xb = np.zeros((len(labels), len(levels) - 1))
    for j, lev in enumerate(levels[:-1]):
        Xb[labels == lev, j] = 1.0
    Xb[labels == levels[-1], :] = -1.0  # sum-to-zero: predictions are at the average block
    return Xb, levels, labels


class ResponseSurfaceFit:
    """A fitted response surface (coded units) with Design-Expert's ANOVA and statistics.

    Attributes
    ----------
    response : str
    factors : tuple of Factor
        The coding used (low/high are the natural values coded -1/+1).
    coding_source : dict
        Per factor, where its coding came from (coded-column, option, sidecar, data-range).
    model : str
        ``linear``, ``2fi``, ``quadratic``, ``cubic``, ``mean`` or ``custom`` (a term list).
    terms : list of str
        Term names, ``Intercept`` first.
    columns : list of str
        Model-matrix column names (equal to `terms` without categorical factors; a categorical
        term ``C`` has columns ``C[1]`` .. ``C[k-1]``).
    n_runs : int
    params_coded, bse : Series
        Coefficients in coded units and their standard errors, by column name [response units].
    params_actual : Series
        Coefficients of the same polynomial in natural units, by monomial name.
    vif : Series
        Variance inflation factors (None for the intercept).
    anova : DataFrame
        Columns source, ss, df, ms, f, p.
    fit_statistics : dict
        std_dev, mean, cv_percent, r2, adj_r2, pred_r2, press, adeq_precision (None where
        undefined, with a note).
    adequacy : dict
        The model's adequacy in words by Design-Expert's rules (`analysis.stats.anova.model_adequacy`):
        adequate (bool or None), verdict, checks.
    mse : float or None
        Residual mean square [response units^2]; None for a saturated model.
    df_resid : int
    fitted, resid, leverage : ndarray
        Per run, in the data's row order.
    transform : dict or None
        The response's power transform (lambda, shift, label, name), None without one.
    notes : list of str
    """

    def __init__(self, *, response, factors, coding_source, model, term_list, columns, col_term, X, y,
                 coded, data, block, block_X, block_levels, ols, anova: AnovaResult, ss_type, notes,
                 where):
        self.response = response
        self.factors = tuple(factors)
        self.coding_source = dict(coding_source)
        self.model = model
        self._terms = list(term_list)
        self.terms = [term_name(t) for t in term_list]
        self.columns = list(columns)
        self.column_term = np.asarray(col_term, dtype=int)
        self.n_runs = int(len(y))
        self.X = X
        self.y = y
        self.coded = coded
        self.data = data
        self.block = block
        self.block_levels = tuple(block_levels)
        self._block_X = block_X
        self._ols = ols
        self.ss_type = ss_type
        self.where = where
        nb = 0 if block_X is None else block_X.shape[1]
        self._nb = nb
        beta = np.asarray(ols.params, dtype=float)
        model_pos = [0] + list(range(1 + nb, len(beta)))
        self._model_pos = model_pos
        self.params_coded = pd.Series(beta[model_pos], index=self.columns, name="coded")
        self.block_effects = pd.Series(beta[1:1 + nb], index=[f"Block[{j + 1}]" for j in range(nb)], name="block")
        self.anova_result = anova
        self.anova = anova.table
        self.mse = anova.mse
        self.df_resid = int(anova.df_resid)
        self.fitted = np.asarray(ols.fittedvalues, dtype=float)
        self.resid = np.asarray(ols.resid, dtype=float)
        influence = ols.get_influence() if self.df_resid > 0 else None
        self.leverage = np.asarray(influence.hat_matrix_diag, dtype=float) if influence is not None else \
            np.ones(len(y))
        self.transform = None  # set by fit_response_surface(transform=...): lambda, shift, label, name
        self.notes = list(notes) + list(anova.notes)
        stats_, snotes = fit_statistics(y, self.fitted, self.leverage, anova, n_params=len(beta), influence=influence)
        self.fit_statistics = stats_
        self.notes += snotes
        self.adequacy = model_adequacy(stats_, anova)
        if self.mse is not None:
            self._cov_full = np.asarray(ols.cov_params(), dtype=float)
            self.bse = pd.Series(np.asarray(ols.bse, dtype=float)[model_pos], index=self.columns, name="se")
        else:
            self._cov_full = None
            self.bse = pd.Series([None] * len(self.columns), index=self.columns, name="se", dtype=object)
        self.vif = self._vif()
        self.params_actual = self._actual_params()
        if not _hierarchical(self._terms):
            self.notes.append("the model is not hierarchical: the actual-unit equation has terms the coded one lacks "
                              "(lower-order terms of expanded interactions and squares)")

    # -- coefficients ---------------------------------------------------------------------------
    def _vif(self) -> pd.Series:
        """VIF_j = 1 / (1 - R_j^2), R_j^2 of column j regressed on the other columns, intercept
        and blocks in (statsmodels' `variance_inflation_factor`, Design-Expert's definition)."""
        from statsmodels.stats.outliers_influence import variance_inflation_factor
        X = self._ols.model.exog
        full = [None] + [float(variance_inflation_factor(X, j)) for j in range(1, X.shape[1])]
        return pd.Series([full[i] for i in self._model_pos], index=self.columns, name="vif", dtype=object)

    def conf_int(self, alpha: float = 0.05) -> pd.DataFrame:
        """Confidence intervals of the coded coefficients (columns low, high) [response units]:
        statsmodels' `OLSResults.conf_int` (b +- t_{alpha/2, df_Residual} se)."""
        _check_alpha(alpha)
        if self.mse is None:
            return pd.DataFrame({"low": [None] * len(self.columns), "high": [None] * len(self.columns)},
                                index=self.columns, dtype=object)
        ci = np.asarray(self._ols.conf_int(alpha=alpha), dtype=float)[self._model_pos]
        return pd.DataFrame({"low": ci[:, 0], "high": ci[:, 1]}, index=self.columns)

    def _column_parts(self):
        """For each model column: (numeric part as {factor: power}, categorical labels tuple)."""
        fmap = {f.name: f for f in self.factors}
        parts = []
        for term in self._terms:
            num = {n: p for n, p in term if fmap[n].is_numeric}
            cats = [n for n, _ in term if not fmap[n].is_numeric]
            choices = [[f"{n}[{j + 1}]" for j in range(len(fmap[n].levels) - 1)] for n in cats]
            for combo in itertools.product(*choices):
                parts.append((num, tuple(combo)))
        return parts

    def _actual_params(self) -> pd.Series:
        """Expand sum_j b_j prod_i ((x_i - c_i)/h_i)^p_ij into natural-unit monomials (exact)."""
        fmap = {f.name: f for f in self.factors}
        order = {f.name: i for i, f in enumerate(self.factors)}
        acc: dict = {}
        for b, (num, cats) in zip(self.params_coded.to_numpy(), self._column_parts()):
            # polynomial as {tuple((name, power), ...): coef}
            poly = {(): float(b)}
            for name, p in num.items():
                f = fmap[name]
                c, h = f.centre, f.half_range
                new = {}
                for mono, coef in poly.items():
                    for k in range(p + 1):
                        # ((x - c)/h)^p = sum_k C(p,k) x^k (-c)^(p-k) / h^p
                        a = coef * comb(p, k) * (-c) ** (p - k) / h ** p
                        m = dict(mono)
                        if k:
                            m[name] = m.get(name, 0) + k
                        key = tuple(sorted(m.items(), key=lambda kv: order[kv[0]]))
                        new[key] = new.get(key, 0.0) + a
                poly = new
            for mono, coef in poly.items():
                key = (mono, cats)
                acc[key] = acc.get(key, 0.0) + coef

        def name(key):
            mono, cats = key
            parts = [term_name(mono)] if mono else []
            parts += list(cats)
            return "*".join(parts) if parts else "Intercept"

        def sort_key(key):
            mono, cats = key
            return (sum(p for _, p in mono) + len(cats), [order[n] for n, _ in mono])

        col_order = {c: i for i, c in enumerate(self.columns)}
        keys = sorted(acc, key=lambda k: (col_order.get(name(k), len(col_order)), sort_key(k)))
        return pd.Series([acc[k] for k in keys], index=[name(k) for k in keys], name="actual")

    @staticmethod
    def _equation(response: str, params: pd.Series) -> str:
        parts = []
        for i, (name, v) in enumerate(params.items()):
            sign = "-" if v < 0 else "+"
            mag = f"{abs(v):.6g}"
            piece = mag if name == "Intercept" else f"{mag} * {name}"
            parts.append((f"{'-' if v < 0 else ''}{piece}") if i == 0 else f" {sign} {piece}")
        return f"{response} = " + "".join(parts)

    @property
    def coded_equation(self) -> str:
        """The fitted equation in coded factors (factors at -1..+1)."""
        return self._equation(self.response, self.params_coded)

    @property
    def actual_equation(self) -> str:
        """The fitted equation in natural units (factor units as given)."""
        return self._equation(self.response, self.params_actual)

    # -- prediction -----------------------------------------------------------------------------
    def model_matrix(self, coded: pd.DataFrame) -> np.ndarray:
        """Model-matrix rows (the model columns, blocks excluded) at coded points."""
        X, _, _ = model_matrix(coded, self.factors, self._terms)
        return X

    def _coded_points(self, points: pd.DataFrame, coded: bool, where: str) -> pd.DataFrame:
        if not isinstance(points, pd.DataFrame):
            if isinstance(points, Mapping):
                points = pd.DataFrame([points]) if all(np.isscalar(v) for v in points.values()) else pd.DataFrame(points)
            else:
                raise InputError(f"{where}: points must be a DataFrame with one column per factor")
        out = {}
        for f in self.factors:
            if f.name not in points.columns:
                raise InputError(f"{where}: no column {f.name!r} for factor {f.name!r}")
            col = points[f.name]
            if f.is_numeric:
                v = pd.to_numeric(col, errors="coerce").to_numpy(dtype=float, na_value=np.nan)
                bad = np.flatnonzero(~np.isfinite(v))
                if bad.size:
                    raise InputError(f"{where}, row {bad[0] + 1}, column {f.name!r}: {col.iloc[bad[0]]!r} is not a finite number")
                out[f.name] = v if coded else f.to_coded(v)
            else:
                labels = col.astype(str).str.strip().to_numpy()
                bad = [i for i, s in enumerate(labels) if s not in f.levels]
                if bad:
                    raise InputError(f"{where}, row {bad[0] + 1}, column {f.name!r}: {labels[bad[0]]!r} is not a level "
                                     f"of {f.name!r} ({', '.join(f.levels)})")
                out[f.name] = labels
        return pd.DataFrame(out, index=points.index)

    def _predict(self, coded: pd.DataFrame, alpha: float) -> pd.DataFrame:
        _check_alpha(alpha)
        X = self.model_matrix(coded)
        # blocks at their average (sum-to-zero coding: block columns 0)
        b = self.params_coded.to_numpy()
        pred = X @ b
        out = {"predicted": pred}
        if self.mse is None:
            for k in ("se_fit", "ci_low", "ci_high", "pi_low", "pi_high"):
                out[k] = [None] * len(pred)
            return pd.DataFrame(out, index=coded.index)
        # statsmodels' intervals, with the block columns at 0 (the average block)
        Xf = np.zeros((len(X), len(self._ols.params)))
        Xf[:, self._model_pos] = X
        sf = self._ols.get_prediction(Xf).summary_frame(alpha=alpha)
        out.update(se_fit=sf["mean_se"].to_numpy(), ci_low=sf["mean_ci_lower"].to_numpy(),
                   ci_high=sf["mean_ci_upper"].to_numpy(), pi_low=sf["obs_ci_lower"].to_numpy(),
                   pi_high=sf["obs_ci_upper"].to_numpy())
        frame = pd.DataFrame(out, index=coded.index)
        tr = getattr(self, "transform", None)
        if tr is not None:  # back to the response's units: a monotone map, decreasing for lambda < 0
            frame["predicted_actual"] = back_transform(frame["predicted"], tr)
            for a, b in (("ci_low", "ci_high"), ("pi_low", "pi_high")):
                lo, hi = back_transform(frame[a], tr), back_transform(frame[b], tr)
                frame[f"{a}_actual"], frame[f"{b}_actual"] = np.fmin(lo, hi), np.fmax(lo, hi)
        return frame

    def predict(self, points: pd.DataFrame, alpha: float = 0.05) -> pd.DataFrame:
        """Predictions at natural-unit points with 100(1-alpha) % confidence and prediction intervals.

        Columns predicted, se_fit, ci_low, ci_high, pi_low, pi_high [response units]. Blocked
        fits predict at the average block. Interval columns are None for a saturated model.
        """
        return self._predict(self._coded_points(points, coded=False, where="predict"), alpha)

    def predict_coded(self, coded: pd.DataFrame, alpha: float = 0.05) -> pd.DataFrame:
        """As `predict`, at coded points (numeric factors at -1..+1)."""
        return self._predict(self._coded_points(coded, coded=True, where="predict_coded"), alpha)

    # -- derived fits -----------------------------------------------------------------------------
    def anova_table(self, ss_type: int = 3) -> AnovaResult:
        """The ANOVA with partial (3) or sequential (1) sums of squares."""
        return anova_table(self.X, self.y, self.column_term, self.terms, ss_type=ss_type,
                           block_X=self._block_X, point_keys=self.point_keys(), where=self.where)

    def point_keys(self):
        return point_keys(self.coded, self.factors)

    def refit(self, terms: Sequence[str] | str) -> "ResponseSurfaceFit":
        """The same data and coding with another model (a standard model name or a term list)."""
        tr = getattr(self, "transform", None)
        return fit_response_surface(self.data, self.response, factors=list(self.factors), model=terms,
                                    block=self.block, ss_type=self.ss_type, where=self.where,
                                    transform=None if tr is None else tr["lambda"],
                                    transform_shift=0.0 if tr is None else tr["shift"])

    # -- output -----------------------------------------------------------------------------------
    def coefficients(self, alpha: float = 0.05) -> pd.DataFrame:
        """Coefficient table: term, estimate (coded), se, ci_low, ci_high, vif."""
        ci = self.conf_int(alpha)
        return pd.DataFrame({"term": self.columns, "estimate": self.params_coded.to_numpy(),
                             "se": self.bse.to_numpy(), "ci_low": ci["low"].to_numpy(),
                             "ci_high": ci["high"].to_numpy(), "vif": self.vif.to_numpy()})

    def to_frame(self, table: str = "anova") -> pd.DataFrame:
        """One table as a DataFrame: ``anova``, ``coefficients``, ``actual``, ``fit``, ``runs``."""
        if table == "anova":
            return self.anova.copy()
        if table == "coefficients":
            return self.coefficients()
        if table == "actual":
            return pd.DataFrame({"term": self.params_actual.index, "estimate": self.params_actual.to_numpy()})
        if table == "fit":
            return pd.DataFrame({"statistic": list(self.fit_statistics),
                                 "value": list(self.fit_statistics.values())}).astype(object)
        if table == "runs":
            out = self.data.copy()
            out["fitted"] = self.fitted
            out["residual"] = self.resid
            out["leverage"] = self.leverage
            return out
        raise InputError(f"to_frame: unknown table {table!r} (anova, coefficients, actual, fit, runs)")

    def to_dict(self) -> dict:
        """The `seedcal fit --json` object of DESIGN.md, plus a provenance stamp."""
        anova_rows = self.anova_result.to_dict()
        d = {
            "response": self.response,
            "n_runs": self.n_runs,
            "model": self.model,
            "terms": list(self.terms),
            "factors": as_jsonable_factors(self.factors),
            "coefficients": {"coded": {k: float(v) for k, v in self.params_coded.items()},
                             "actual": {k: float(v) for k, v in self.params_actual.items()}},
            "anova": anova_rows,
            "fit": {k: (None if v is None else float(v)) for k, v in self.fit_statistics.items()},
            "transform": getattr(self, "transform", None),
            "adequacy": {"adequate": self.adequacy["adequate"], "verdict": self.adequacy["verdict"],
                         "checks": [{k: (float(v) if isinstance(v, (float, np.floating)) else v) for k, v in c.items()}
                                    for c in self.adequacy["checks"]]},
            "notes": list(self.notes),
        }
        d["provenance"] = stamp({"response": self.response, "model": self.model, "terms": self.terms,
                                 "factors": d["factors"], "block": self.block, "ss_type": self.ss_type,
                                 **({"transform": d["transform"]} if d["transform"] else {})})
        return d

    def adequacy_text(self) -> str:
        """The adequacy verdict and its checks, one per line ([ok], [FAIL], [--] undefined)."""
        marks = {True: "[ok]  ", False: "[FAIL]", None: "[--]  "}
        a = self.adequacy
        head = ("adequate" if a["adequate"] else "NOT ADEQUATE" if a["adequate"] is False else "not assessed") + \
            " (Design-Expert's rules)"
        return "\n".join([head] + [f"  {marks[c['passed']]} {c['text']}" for c in a["checks"]])

    def summary(self) -> str:
        tr = getattr(self, "transform", None)
        lines = [f"Response surface: {tr['label'] if tr else self.response} ~ {self.model} ({len(self.terms) - 1} terms), "
                 f"{self.n_runs} runs" + (f", blocked by {self.block!r}" if self.block else "")]
        lines += ["Adequacy: " + self.adequacy_text()]
        lines += ["  " + f.describe() + f"  [coding: {self.coding_source.get(f.name, '')}]" for f in self.factors]
        lines += ["", format_anova(self.anova, self.ss_type), ""]
        for k, lab in _FIT_LABELS.items():
            v = self.fit_statistics[k]
            lines.append(f"{lab:<16}{'(undefined)' if v is None else format(v, '.6g'):>14}")
        lines += ["", "Coefficients (coded units)",
                  f"{'Term':<16}{'Estimate':>12}{'Std. Err.':>12}{'95% CI low':>12}{'95% CI high':>12}{'VIF':>8}"]
        for r in self.coefficients().to_dict(orient="records"):
            def g(v, fmt):
                return "" if v is None else format(v, fmt)
            lines.append(f"{r['term']:<16}{r['estimate']:12.5g}{g(r['se'], '12.5g')}{g(r['ci_low'], '12.5g')}"
                         f"{g(r['ci_high'], '12.5g')}{g(r['vif'], '8.3g')}")
        lines += ["", "Coded:  " + self.coded_equation, "Actual: " + self.actual_equation]
        lines += [f"note: {n}" for n in self.notes]
        return "\n".join(lines)

    def __repr__(self) -> str:
        return f"<ResponseSurfaceFit {self.response} ~ {self.model}: {len(self.terms)} terms, {self.n_runs} runs>"

    def _repr_html_(self) -> str:
        fit = self.to_frame("fit")
        notes = "".join(f"<li>{n}</li>" for n in self.notes)
        return (f"<h4>{self.response} ~ {self.model} ({self.n_runs} runs)</h4>"
                + self.anova.to_html(index=False, na_rep="") + fit.to_html(index=False, na_rep="")
                + self.coefficients().to_html(index=False, na_rep="")
                + f"<p>Coded: {self.coded_equation}</p><p>Actual: {self.actual_equation}</p>"
                + (f"<ul>{notes}</ul>" if notes else ""))


def _check_alpha(alpha):
    if not (isinstance(alpha, (int, float)) and 0 < alpha < 1):
        raise InputError(f"alpha must be between 0 and 1, got {alpha!r}")


def _hierarchical(terms) -> bool:
    return is_hierarchical(terms)


def point_keys(coded: pd.DataFrame, factors) -> list:
    cols = []
    for f in factors:
        v = coded[f.name].to_numpy()
        cols.append(np.round(v.astype(float), 9) if f.is_numeric else v.astype(str))
    return list(zip(*cols)) if cols else [()] * len(coded)


def _check_stray_text(frame, names, options, sidecar, where):
    """A factor column that is numeric but for one or two cells is a typo, not a categorical
    factor (which the coding would otherwise infer): name the cell."""
    defined = set(options) | {f.name for f in (sidecar or [])}
    for name in names:
        if name in defined or name not in frame.columns or coded_column(name) in frame.columns:
            continue
        raw = frame[name]
        num = pd.to_numeric(raw, errors="coerce")
        bad = np.flatnonzero(num.isna().to_numpy() & raw.notna().to_numpy())
        if 0 < bad.size <= 2 and bad.size <= 0.2 * len(raw) and num.notna().sum() >= 2:
            i = int(bad[0])
            raise InputError(f"{where}, row {i + 1}, column {name!r}: {raw.iloc[i]!r} is not a number (the column is "
                             f"otherwise numeric; give --factor {name}=a,b,c if it is categorical)")


def fit_response_surface(data: pd.DataFrame, response: str, factors: Sequence[Factor] | None = None,
                         model: str | Sequence[str] = "quadratic", block: str | None = None,
                         sidecar: Sequence[Factor] | None = None, ss_type: int = 3,
                         where: str = "data", transform: float | None = None,
                         transform_shift: float = 0.0) -> ResponseSurfaceFit:
    """Fit a response surface in coded units with Design-Expert's ANOVA and fit statistics.

    Parameters
    ----------
    data : DataFrame
        One row per run: factor columns in natural units (or ``<factor>__coded`` columns, the
        master copy when present), the response column, optionally a block column.
    response : str
        Response column [response units]; any text (``angle (deg)``, ``yield``).
    factors : sequence of Factor (or names), optional
        Factors and their coding (``low``/``high`` coded -1/+1). Precedence: coded columns >
        these > `sidecar` > the data's min/max (with a note).
    model : str or sequence of str
        ``linear``, ``2fi``, ``quadratic`` (default), ``cubic``, or explicit term names
        (``["E", "F", "E*F", "F^2"]``; the intercept is added).
    block : str, optional
        Block column; blocks enter first, sum-to-zero coded, with their own ANOVA row.
    sidecar : sequence of Factor, optional
        Factor definitions from a ``.factors.json`` sidecar.
    ss_type : {3, 1}
        Partial (Type III, default) or sequential (Type I) sums of squares.
    where : str
        Name of the data's origin for error messages (a file name).
    transform : float, optional
        Power transform of the response (Design-Expert's, after Box-Cox): the model is fitted to
        (y + transform_shift)^lambda, or ln(y + transform_shift) for lambda = 0; the ANOVA and
        statistics are in transformed units, `predict` adds the intervals back-transformed.
    transform_shift : float
        Constant added to the response before the transform (it must make every value positive).

    Raises
    ------
    InputError
        Unknown response/factor, non-numeric cells, missing responses (rows named), constant
        response, fewer runs than parameters, aliased terms.
    """
    if not isinstance(data, pd.DataFrame):
        raise InputError(f"{where}: data must be a pandas DataFrame, got {type(data).__name__}")
    if len(data) == 0:
        raise InputError(f"{where}: no runs")
    if not isinstance(response, str):
        raise InputError(f"response must be a column name, got {response!r}")
    if ss_type not in (1, 3):
        raise InputError(f"ss_type must be 1 (sequential) or 3 (partial), got {ss_type!r}")
    frame = data.reset_index(drop=True)
    y = response_values(frame, response, where)
    tr = _transform_spec(transform, transform_shift, y, response, where)
    if tr is not None:
        y = _forward_transform(y, tr)
    names, options, notes = factor_names(frame, response, factors, sidecar, block)
    if response in names:
        raise InputError(f"{where}: column {response!r} is both the response and a factor")
    _check_stray_text(frame, names, options, sidecar, where)
    coding = resolve_coding(frame, names, options=options, sidecar=sidecar, where=where)
    notes += list(coding.notes)
    facs = coding.factors
    if isinstance(model, str):
        if model not in MODELS:
            raise InputError(f"unknown model {model!r}; choose one of {', '.join(MODELS)} or give a term list")
        term_list = model_terms(facs, model)
        model_name = model
    else:
        texts = list(model)
        if not texts or not all(isinstance(t, str) for t in texts):
            raise InputError("model: give a model name or a non-empty list of term names")
        term_list = parse_terms(texts, facs)
        std = {m: model_terms(facs, m) for m in MODELS}
        model_name = next((m for m, t in std.items() if t == term_list), "custom")
    X, columns, col_term = model_matrix(coding.coded, facs, term_list)
    in_terms = {n for t in term_list for n, _ in t}
    idle = [f.name for f in facs if f.name not in in_terms]
    if idle and model_name != "mean":
        notes.append(f"factor(s) {', '.join(idle)} in no model term: they still tell design points apart (pure error, "
                     f"lack of fit); name the factors (--factor, factors=) to leave them out")
    block_X, block_levels, _ = block_columns(frame, block, where)
    nb = 0 if block_X is None else block_X.shape[1]
    p = X.shape[1] + nb
    n = len(y)
    if n < p:
        raise InputError(f"{where}: {n} runs for {p} model parameters; drop terms or add runs")
    if float(np.ptp(y)) == 0.0:
        raise InputError(f"{where}, column {response!r}: the response is constant ({y[0]:g}); nothing to fit")
    Xf = X if nb == 0 else np.column_stack([X[:, :1], block_X, X[:, 1:]])
    ali = aliased_columns(Xf)
    if ali:
        full_names = ["Intercept"] + [f"Block[{j + 1}]" for j in range(nb)] + columns[1:]
        bad = [full_names[i] for i in ali]
        raise InputError(f"{where}: term(s) {', '.join(bad)} aliased with earlier terms in this design; "
                         f"drop them or choose a smaller model")
    ols = sm.OLS(y, Xf).fit()
    keys = point_keys(coding.coded, facs)
    term_names = [term_name(t) for t in term_list]
    anova = anova_table(X, y, col_term, term_names, ss_type=ss_type, block_X=block_X, point_keys=keys, where=where)
    if block is None:
        labelled = [str(c) for c in frame.columns if plan_column_role(c) == "block" and frame[c].nunique() > 1]
        if labelled:
            notes.append(f"column {labelled[0]!r} holds {frame[labelled[0]].nunique()} blocks but the fit is not "
                         f"blocked: give block={labelled[0]!r} (--block {labelled[0]}) to fit blocks")
    if block is not None and block_X is None:
        notes.append(f"block column {block!r} has a single level: no Block row")
    if tr is not None:
        notes.append(f"response transformed: {tr['label']} (lambda {tr['lambda']:g}); ANOVA and statistics are in "
                     f"transformed units, predictions also back-transformed (columns *_actual)")
    fit = ResponseSurfaceFit(response=response, factors=facs, coding_source=coding.source, model=model_name,
                              term_list=term_list, columns=columns, col_term=col_term, X=X, y=y,
                              coded=coding.coded, data=frame, block=block if block_X is not None else None,
                              block_X=block_X, block_levels=block_levels, ols=ols, anova=anova, ss_type=ss_type,
                              notes=notes, where=where)
    fit.transform = tr
    return fit


_TRANSFORM_NAMES = {0.0: "ln", 0.5: "sqrt", -1.0: "inverse", -0.5: "inverse sqrt", 2.0: "square"}


def _transform_spec(lam, shift, y, response, where):
    if lam is None:
        return None
    if not isinstance(lam, (int, float)) or not np.isfinite(lam):
        raise InputError(f"transform: lambda must be a finite number, got {lam!r}")
    if not isinstance(shift, (int, float)) or not np.isfinite(shift):
        raise InputError(f"transform_shift must be a finite number, got {shift!r}")
    lam, shift = float(lam), float(shift)
    z = y + shift
    if np.any(z <= 0) and not (lam > 0 and float(lam).is_integer()):
        i = int(np.flatnonzero(z <= 0)[0])
        raise InputError(f"{where}, row {i + 1}, column {response!r}: {y[i]:g} + shift {shift:g} is not positive; "
                         f"a power transform with lambda {lam:g} needs positive values (give a shift)")
    inner = response if shift == 0 else f"{response} + {shift:g}"
    label = f"ln({inner})" if lam == 0 else f"({inner})^{lam:g}"
    return {"lambda": lam, "shift": shift, "label": label, "name": _TRANSFORM_NAMES.get(lam, f"power {lam:g}")}


def _forward_transform(y, tr):
    z = np.asarray(y, dtype=float) + tr["shift"]
    return np.log(z) if tr["lambda"] == 0 else z ** tr["lambda"]


def back_transform(v, tr):
    v = np.asarray(v, dtype=float)
    lam = tr["lambda"]
    with np.errstate(invalid="ignore", divide="ignore"):
        z = np.exp(v) if lam == 0 else np.where(v > 0, v, np.nan) ** (1.0 / lam)
    return z - tr["shift"]
