"""Fit summary for choosing the model order, as Design-Expert's "Fit Summary" prints it.

Three tables over the standard orders mean < linear < 2FI < quadratic < cubic:

- sequential model sums of squares [Type I]: the SS each order adds to the one below
  ("Linear vs Mean", "2FI vs Linear", "Quadratic vs 2FI", "Cubic vs Quadratic"), F against the
  residual mean square of the larger model; with blocks, "Linear vs Block";
- lack-of-fit test of each order against pure error;
- model-summary statistics of each order: Std. Dev., R2, adjusted R2, predicted R2, PRESS.

An order that the design cannot estimate fully is "aliased": its estimable columns (taken in
Design-Expert's term order, the aliased ones dropped) are fitted and the row is flagged. The
suggested model is the highest non-aliased order whose added terms are significant (sequential
p < alpha), Design-Expert's rule; the lack-of-fit and predicted-R2 columns are there to check it.

Each order is a statsmodels OLS fit: residual SS (`ssr`), the sequential F test against the
order below (`compare_f_test`, F on the larger model's residual mean square and df), the
lack-of-fit test (`compare_f_test` of the cell-means fit, `analysis.stats.anova.lack_of_fit_test`),
leverage and PRESS (`OLSInfluence.hat_matrix_diag`, `ess_press`). R2 and adjusted R2 leave the
blocks out as the ANOVA does (statsmodels' `rsquared` counts them); predicted R2 (none in
statsmodels) is 1 - PRESS / (SS_Cor-Total - SS_Block), the ANOVA's (Stat-Ease's) definition.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import statsmodels.api as sm

from analysis.stats.anova import _cell_means_fit, aliased_columns, lack_of_fit_test
from analysis.stats.rsm import ResponseSurfaceFit, block_columns, factor_names, point_keys, response_values
from doe.coding import resolve_coding
from doe.terms import model_matrix, model_terms
from seedcal.errors import InputError

__all__ = ["FitSummary", "fit_summary", "ORDERS"]

ORDERS = ("linear", "2fi", "quadratic", "cubic")
_LABEL = {"mean": "Mean", "linear": "Linear", "2fi": "2FI", "quadratic": "Quadratic", "cubic": "Cubic"}
_LEVERAGE_ONE = 1.0 - 1e-9


@dataclass(frozen=True)
class FitSummary:
    """Sequential SS, lack-of-fit tests and model-summary statistics per order.

    Attributes
    ----------
    sequential : DataFrame
        source, ss, df, ms, f, p, aliased (bool)
    lack_of_fit : DataFrame
        source, ss, df, ms, f, p, aliased; plus a "Pure Error" row
    model_summary : DataFrame
        source, std_dev, r2, adj_r2, pred_r2, press, aliased
    suggested : str or None
        Order suggested by the rule in the module docstring (None if none qualifies).
    aliased_terms : dict
        Per order, the terms left out because the design aliases them.
    notes : tuple of str
    """

    response: str
    sequential: pd.DataFrame
    lack_of_fit: pd.DataFrame
    model_summary: pd.DataFrame
    suggested: str | None
    aliased_terms: dict
    alpha: float
    notes: tuple = field(default=())

    def to_frame(self, table: str = "sequential") -> pd.DataFrame:
        tables = {"sequential": self.sequential, "lack_of_fit": self.lack_of_fit, "model_summary": self.model_summary}
        if table not in tables:
            raise InputError(f"to_frame: unknown table {table!r} ({', '.join(tables)})")
        return tables[table].copy()

    def to_dict(self) -> dict:
        def rows(df):
            return [{k: _clean(v) for k, v in r.items()} for r in df.to_dict(orient="records")]
        return {"response": self.response, "sequential": rows(self.sequential), "lack_of_fit": rows(self.lack_of_fit),
                "model_summary": rows(self.model_summary), "suggested": self.suggested,
                "aliased_terms": {k: list(v) for k, v in self.aliased_terms.items()}, "alpha": self.alpha,
                "notes": list(self.notes)}

    def summary(self) -> str:
        def cell(v):
            if v is None:
                return ""
            if isinstance(v, (bool, np.bool_)):
                return "Aliased" if v else ""
            if isinstance(v, (float, np.floating)):
                return f"{v:.6g}"
            return str(v)

        def fmt(df):
            return df.rename(columns={"aliased": ""}).map(cell).to_string(index=False)
        lines = [f"Fit summary: {self.response}", "", "Sequential model sums of squares [Type I]", fmt(self.sequential),
                 "", "Lack-of-fit tests", fmt(self.lack_of_fit), "", "Model summary statistics", fmt(self.model_summary),
                 "", f"Suggested: {_LABEL.get(self.suggested, 'none') if self.suggested else 'none'} "
                 f"(highest non-aliased order whose added terms have p < {self.alpha:g})"]
        lines += [f"note: {n}" for n in self.notes]
        return "\n".join(lines)

    def _repr_html_(self) -> str:
        return "".join(df.to_html(index=False, na_rep="") for df in (self.sequential, self.lack_of_fit, self.model_summary))


def _clean(v):
    if v is None:
        return None
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (float, np.floating)):
        return float(v) if np.isfinite(v) else None
    if isinstance(v, np.integer):
        return int(v)
    return v


def _estimable(Xb: np.ndarray, X: np.ndarray, columns: list[str]) -> tuple[np.ndarray, list[int]]:
    """Columns of X (after the block columns) that the design can estimate, in order."""
    full = np.column_stack([Xb, X[:, 1:]]) if Xb.shape[1] else X
    ali = set(aliased_columns(full))
    off = Xb.shape[1]  # Xb already holds the intercept
    keep = [0] + [j for j in range(1, X.shape[1]) if (j - 1 + off) not in ali]
    return X[:, keep], [j for j in range(1, X.shape[1]) if (j - 1 + off) in ali]


def _ols(Z: np.ndarray, y: np.ndarray):
    return sm.OLS(y, Z).fit()


def fit_summary(data: pd.DataFrame | ResponseSurfaceFit, response: str | None = None, factors=None,
                block: str | None = None, sidecar=None, alpha: float = 0.05, where: str = "data") -> FitSummary:
    """Design-Expert's fit summary of `response` over the linear, 2FI, quadratic and cubic orders.

    `data` is a results table (coded as in `fit_response_surface`) or a fitted surface, whose data,
    factors and block are reused.
    """
    if isinstance(data, ResponseSurfaceFit):
        fit = data
        data, response, factors, block, where = fit.data, fit.response, list(fit.factors), fit.block, fit.where
    if not isinstance(data, pd.DataFrame):
        raise InputError(f"{where}: data must be a DataFrame or a fitted response surface")
    if not (0 < alpha < 1):
        raise InputError(f"alpha must be between 0 and 1, got {alpha!r}")
    frame = data.reset_index(drop=True)
    y = response_values(frame, response, where)
    names, options, notes = factor_names(frame, response, factors, sidecar, block)
    coding = resolve_coding(frame, names, options=options, sidecar=sidecar, where=where)
    facs = coding.factors
    notes = list(notes) + list(coding.notes)
    n = len(y)
    block_X, _, _ = block_columns(frame, block, where)
    nb = 0 if block_X is None else block_X.shape[1]
    Xb = np.ones((n, 1)) if nb == 0 else np.column_stack([np.ones(n), block_X])
    keys = point_keys(coding.coded, facs)
    cells = _cell_means_fit(y, keys, block_X)
    ss_pe, df_pe = float(cells.ssr), int(round(cells.df_resid))
    ms_pe = ss_pe / df_pe if df_pe > 0 else None
    ss_tot = float(((y - y.mean()) ** 2).sum())
    prev_fit = _ols(Xb, y)
    rss_block = rss_prev = float(prev_fit.ssr)
    prev_label = "Block" if nb else "Mean"
    seq, lof, summ, aliased_terms = [], [], [], {}
    if nb:
        seq.append({"source": "Block vs Mean", "ss": ss_tot - rss_prev, "df": nb, "ms": (ss_tot - rss_prev) / nb,
                    "f": None, "p": None, "aliased": False})
    prev_cols = 1
    for order in ORDERS:
        terms = model_terms(facs, order)
        X, columns, _ = model_matrix(coding.coded, facs, terms)
        Xe, dropped = _estimable(Xb, X, columns)
        aliased = bool(dropped)
        if dropped:
            aliased_terms[order] = [columns[j] for j in dropped]
        Z = np.column_stack([Xb, Xe[:, 1:]])
        p = Z.shape[1]
        if p > n:
            break
        ols = _ols(Z, y)
        rss = float(ols.ssr)
        df_res = n - p
        added = (p - nb - 1) - (prev_cols - 1)
        label = f"{_LABEL[order]} vs {prev_label}"
        mse = rss / df_res if df_res > 0 else None
        ss_add = rss_prev - rss
        if added <= 0:
            # nothing estimable beyond the previous order (e.g. a fully aliased cubic)
            seq.append({"source": label, "ss": 0.0, "df": 0, "ms": None, "f": None, "p": None, "aliased": aliased})
            notes.append(f"{_LABEL[order]}: no term beyond {prev_label} is estimable in this design")
            break
        ms = ss_add / added
        f = pv = None
        if mse:  # statsmodels' nested F test: MS added / MS_Residual of the larger model, its df
            f, pv, _ = ols.compare_f_test(prev_fit)
            f, pv = float(f), float(pv)
        seq.append({"source": label, "ss": ss_add, "df": added, "ms": ms, "f": f, "p": pv, "aliased": aliased})
        # lack of fit of this order
        df_lof = df_res - df_pe
        if df_pe > 0 and df_lof > 0:
            ss_lof = max(rss - ss_pe, 0.0)
            fl, pl = lack_of_fit_test(cells, ols)
            lof.append({"source": _LABEL[order], "ss": ss_lof, "df": df_lof, "ms": ss_lof / df_lof, "f": fl,
                        "p": pl, "aliased": aliased})
        # model-summary statistics (blocks out of R2, as in the ANOVA)
        ss_model = rss_block - rss
        df_model = p - nb - 1
        with np.errstate(divide="ignore", invalid="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # a saturated order: scale 0/0
            infl = ols.get_influence()
            h = np.asarray(infl.hat_matrix_diag, dtype=float)
        stat = {"source": _LABEL[order], "std_dev": None, "r2": None, "adj_r2": None, "pred_r2": None,
                "press": None, "aliased": aliased}
        if ss_model + rss > 0:
            stat["r2"] = ss_model / (ss_model + rss)
        if mse is not None:
            stat["std_dev"] = float(np.sqrt(mse))
            stat["adj_r2"] = 1.0 - mse / ((ss_model + rss) / (df_model + df_res))
        if np.all(h < _LEVERAGE_ONE):
            press = float(infl.ess_press)
            stat["press"] = press
            stat["pred_r2"] = 1.0 - press / (ss_model + rss)   # blocks out, as R2 and the ANOVA
        else:
            notes.append(f"{_LABEL[order]}: case(s) with leverage 1, PRESS and predicted R2 not defined")
        summ.append(stat)
        rss_prev, prev_fit, prev_cols, prev_label = rss, ols, p - nb, _LABEL[order]
    resid_row = {"source": "Residual", "ss": rss_prev, "df": n - (prev_cols + nb), "ms": None, "f": None, "p": None,
                 "aliased": False}
    if resid_row["df"] > 0:
        resid_row["ms"] = rss_prev / resid_row["df"]
    seq.append(resid_row)
    if df_pe > 0:
        lof.append({"source": "Pure Error", "ss": ss_pe, "df": df_pe, "ms": ms_pe, "f": None, "p": None, "aliased": False})
    else:
        notes.append("no replicated design points: no lack-of-fit tests")
    suggested = None
    for r in seq:
        src = r["source"].split(" vs ")[0]
        order = {v: k for k, v in _LABEL.items()}.get(src)
        if order in ORDERS and not r["aliased"] and r["p"] is not None and r["p"] < alpha:
            suggested = order
    cols = ["source", "ss", "df", "ms", "f", "p", "aliased"]
    seq_df = pd.DataFrame(seq, columns=cols).astype(object)
    lof_df = pd.DataFrame(lof, columns=cols).astype(object)
    sum_df = pd.DataFrame(summ, columns=["source", "std_dev", "r2", "adj_r2", "pred_r2", "press", "aliased"]).astype(object)
    for df in (seq_df, lof_df, sum_df):
        df.where(df.notna(), None, inplace=True)
    return FitSummary(response=response, sequential=seq_df, lack_of_fit=lof_df, model_summary=sum_df,
                      suggested=suggested, aliased_terms=aliased_terms, alpha=alpha, notes=tuple(dict.fromkeys(notes)))
