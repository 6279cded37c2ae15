"""ANOVA of a linear model as Design-Expert prints it, and the fit-statistics block.

Everything here works on a model matrix (coded units; one column per parameter, the intercept
first) and the response, so it is usable on its own; `analysis.stats.rsm` builds the matrix from a
results table and calls it.

Definitions (DESIGN.md, "Statistics as Design-Expert prints them"):

- Cor Total SS = sum (y - mean y)^2 [response units^2], df = n - 1.
- Block SS (when blocked) = the blocks' sequential SS after the intercept, before any term.
- Residual SS = sum e_i^2, df = n - rank(X).
- Model SS = Cor Total - Block - Residual (so with partial SS the term rows need not add up to
  it), df = number of model parameters other than the intercept and the blocks.
- Term SS, partial (Type III, default): the rise in the residual SS when the term's columns are
  dropped from the full model, b_J' [(X'X)^-1]_JJ^-1 b_J; sequential (Type I): the fall in the
  residual SS when the term is added in model order.
- Pure Error: residual SS of the model that gives every distinct design point (and every block)
  its own mean; Lack of Fit = Residual - Pure Error, df = distinct points - parameters.
- F = MS / MS_Residual for Model and terms, MS_Lack-of-Fit / MS_Pure-Error for Lack of Fit;
  p = upper tail of F.
- Std. Dev. = sqrt(MS_Residual); C.V. % = 100 Std. Dev. / Mean; R2 = SS_Model / (SS_Model +
  SS_Residual) (blocks excluded, as Design-Expert); adjusted R2 = 1 - MS_Residual /
  ((SS_Model + SS_Residual) / (df_Model + df_Residual)); PRESS = sum (e_i / (1 - h_ii))^2;
  predicted R2 = 1 - PRESS / (SS_Model + SS_Residual) = 1 - PRESS / (SS_Cor-Total - SS_Block),
  blocks excluded as in R2 (Stat-Ease's documented definition, "Anova: Predicted R-Squared",
  Design-Expert 11 help; unblocked it is 1 - PRESS / SS_Cor-Total);
  adequate precision = (max yhat - min yhat over the design points) / sqrt(p MS_Residual / n),
  p = number of parameters (intercept and block columns included), as Stat-Ease documents it.

A statistic that is undefined (no residual degrees of freedom, no replicates, a leverage of 1)
is None, its row is omitted where the whole row would be empty, and a note says why.

Where the numbers come from (issue 28): statsmodels computes what it defines the same way --
the fit and Residual SS/df (`OLSResults.ssr`, `df_resid`), Cor Total (`centered_tss`), the
Model SS (`ess`, less the Block SS), the Model and partial-term F tests (`f_test` on the
columns; the partial SS is `wald_test` of the columns with the unscaled covariance
(X'X)^-1), the sequential SS (residual SS of nested fits, `anova_lm(*models)`), the pure-error
fit (OLS on the cell-means model) and the lack-of-fit F (`compare_f_test` of that fit against
the model), PRESS (`OLSInfluence.ess_press`). seedcal's own code is left where Design-Expert's
definition differs or statsmodels has none, each with a test in
tests/test_stats_statsmodels.py naming the difference:

- sequential (Type I) p: against the full model's residual df; `anova_lm(*models)` takes each
  step's own residual df for Pr(>F) while its F uses the full model's mean square;
- Model SS/F, R2 and adjusted R2 of a blocked fit: blocks are not model terms (statsmodels'
  `ess`, `fvalue`, `rsquared`, `rsquared_adj` count them); unblocked these are statsmodels';
- predicted R2 and adequate precision: statsmodels has neither;
- pure error / lack of fit: statsmodels has no replicate-based split (only the nested test,
  used here once seedcal has built the cell-means model from the design points);
- aliased columns: statsmodels fits a rank-deficient matrix by pseudo-inverse without naming
  the aliased columns; Design-Expert names them in model order.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
import pandas as pd
import statsmodels.api as sm
from scipy import stats
from statsmodels.stats.anova import anova_lm
from statsmodels.tools.sm_exceptions import SingularMatrixWarning

from seedcal.errors import InputError

__all__ = ["AnovaResult", "anova_table", "fit_statistics", "pure_error", "lack_of_fit_test", "partial_ss",
           "sequential_ss", "aliased_columns", "model_adequacy", "ANOVA_COLUMNS", "FIT_STATISTICS"]

ANOVA_COLUMNS = ["source", "ss", "df", "ms", "f", "p"]
FIT_STATISTICS = ["std_dev", "mean", "cv_percent", "r2", "adj_r2", "pred_r2", "press", "adeq_precision"]

# A leverage this close to 1 makes e_i / (1 - h_ii) meaningless (0/0 in exact arithmetic).
_LEVERAGE_ONE = 1.0 - 1e-9
# Relative size below which a pivot of the QR factorisation counts as zero (aliased column).
_ALIAS_TOL = 1e-9


def aliased_columns(X: np.ndarray, tol: float = _ALIAS_TOL) -> list[int]:
    """Indices of columns of X that are (numerically) linear combinations of earlier columns.

    Columns are taken in order, so in a cubic model on a Box-Behnken design the first aliased
    cubic terms are reported, not the quadratic terms they alias.

    Own code, not statsmodels: `sm.OLS` fits a rank-deficient matrix by pseudo-inverse and
    reports only its rank (`OLSResults.model.rank`), never which columns are aliased.
    """
    X = np.asarray(X, dtype=float)
    kept: list[int] = []
    out: list[int] = []
    Q = np.zeros((X.shape[0], 0))
    for j in range(X.shape[1]):
        v = X[:, j].copy()
        norm = np.linalg.norm(v)
        if norm == 0:
            out.append(j)
            continue
        for _ in range(2):  # twice: Gram-Schmidt re-orthogonalisation for stability
            v -= Q @ (Q.T @ v)
        if np.linalg.norm(v) <= tol * max(norm, 1.0) * np.sqrt(X.shape[0]):
            out.append(j)
        else:
            Q = np.column_stack([Q, v / np.linalg.norm(v)])
            kept.append(j)
    return out


def partial_ss(beta: np.ndarray, cov_unscaled: np.ndarray, cols: Sequence[int]) -> float:
    """Partial (Type III) SS of the columns `cols`: b_J' [(X'X)^-1]_JJ^-1 b_J.

    For callers holding only coefficients and (X'X)^-1; `anova_table` takes the same quadratic
    form from statsmodels (`_partial_ss_f`).
    """
    cols = list(cols)
    b = beta[cols]
    V = cov_unscaled[np.ix_(cols, cols)]
    return float(b @ np.linalg.solve(V, b))


def sequential_ss(X: np.ndarray, y: np.ndarray, groups: Sequence[Sequence[int]]) -> list[float]:
    """Sequential (Type I) SS of column groups, in the order of the columns of X.

    X must have full column rank; the SS of column j added after columns < j is the fall in
    statsmodels' residual SS (`ss_diff` of `anova_lm` over the nested OLS fits on X[:, :j] and
    X[:, :j + 1]); a group's SS is the sum over its columns (one step for a contiguous group).
    """
    X = np.asarray(X, dtype=float)
    y = np.asarray(y, dtype=float)
    runs = [_runs(g) for g in groups]
    ends = sorted({e for r in runs for a, b in r for e in (a, b)})
    table = _nested_anova(X, y, ends)
    ss_at = dict(zip(ends, table["ssr"].to_numpy(dtype=float)))
    return [float(sum(ss_at[a] - ss_at[b] for a, b in r)) for r in runs]


def _runs(cols: Sequence[int]) -> list[tuple[int, int]]:
    """Maximal contiguous runs [a, b) of the sorted column indices."""
    out: list[tuple[int, int]] = []
    for j in sorted(int(c) for c in cols):
        if out and out[-1][1] == j:
            out[-1] = (out[-1][0], j + 1)
        else:
            out.append((j, j + 1))
    return out


def _nested_anova(X: np.ndarray, y: np.ndarray, ends: Sequence[int]) -> pd.DataFrame:
    """statsmodels' `anova_lm` over the OLS fits on the first k columns of X, k in `ends`
    (k = 0: no columns, residual SS = y'y)."""
    fits = []
    for k in ends:
        if k == 0:
            fits.append(_NoColumns(y))
        else:
            fits.append(sm.OLS(y, X[:, :k]).fit())
    with np.errstate(divide="ignore", invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a saturated last fit: scale 0/0
        return anova_lm(*fits)


@dataclass(frozen=True)
class _NoColumns:
    """The empty model (no columns) in the shape `anova_lm` reads: ssr, df_resid, scale."""

    y: np.ndarray

    @property
    def ssr(self) -> float:
        return float(self.y @ self.y)

    @property
    def df_resid(self) -> float:
        return float(len(self.y))

    @property
    def scale(self) -> float:
        return self.ssr / self.df_resid


def _cell_means_fit(y: np.ndarray, point_keys: Sequence, block_X: np.ndarray | None = None):
    """statsmodels OLS of the model with one mean per distinct design point (plus the block
    effects, when blocked): its residual is Design-Expert's pure error."""
    y = np.asarray(y, dtype=float)
    keys = list(point_keys)
    labels = {k: i for i, k in enumerate(dict.fromkeys(keys))}
    Z = np.zeros((len(y), len(labels)))
    Z[np.arange(len(y)), [labels[k] for k in keys]] = 1.0
    if block_X is not None and block_X.shape[1]:
        Z = np.column_stack([Z, block_X])
    with warnings.catch_warnings():  # block columns may lie in the cells' span: rank-deficient
        warnings.simplefilter("ignore", SingularMatrixWarning)  # by design; pinv fit, df = n - rank
        return sm.OLS(y, Z).fit()


def pure_error(y: np.ndarray, point_keys: Sequence, block_X: np.ndarray | None = None) -> tuple[float, int]:
    """(SS, df) of pure error: residual of a model with one mean per distinct design point
    (plus the block effects, when blocked).

    The cell-means model is seedcal's (statsmodels has no replicate-based pure error); its fit
    is statsmodels OLS (`ssr`, `df_resid` = n - rank).
    """
    cells = _cell_means_fit(y, point_keys, block_X)
    return float(cells.ssr), int(round(cells.df_resid))


def lack_of_fit_test(cells, model) -> tuple[float | None, float | None]:
    """(F, p) of lack of fit: statsmodels' `compare_f_test` of the cell-means fit against the
    (nested) model fit, F = MS_Lack-of-Fit / MS_Pure-Error; None when the pure-error mean
    square is 0 or undefined. A rounding-negative lack of fit counts as 0."""
    if cells.df_resid <= 0 or not cells.ssr > 0 or model.df_resid - cells.df_resid <= 0:
        return None, None
    f, p, _ = cells.compare_f_test(model)
    if f < 0:
        f, p = 0.0, 1.0
    return float(f), float(p)


def _partial_ss_f(ols, cols: Sequence[int]) -> tuple[float, float | None, float | None]:
    """Partial SS of the columns `cols` and its F test, from statsmodels: the SS is
    `wald_test` of b_J = 0 with the unscaled covariance (X'X)^-1 (= b_J' [(X'X)^-1]_JJ^-1 b_J,
    the rise in the residual SS when the columns are dropped), F and p are `f_test` of b_J = 0
    (F = MS / MS_Residual on (|J|, df_Residual)); F and p None without a positive residual
    mean square."""
    R = np.zeros((len(cols), len(ols.params)))
    R[np.arange(len(cols)), list(cols)] = 1.0
    ss = float(np.squeeze(ols.wald_test(R, cov_p=ols.normalized_cov_params, use_f=False, scalar=True).statistic))
    if ols.df_resid <= 0 or not ols.ssr > 0:
        return ss, None, None
    ft = ols.f_test(R)
    return ss, float(np.squeeze(ft.fvalue)), float(np.squeeze(ft.pvalue))


def _fp(ms, ms_den, df, df_den):
    """F and p, or (None, None) when undefined."""
    if ms is None or ms_den is None or df is None or df <= 0 or df_den is None or df_den <= 0 or ms_den <= 0:
        return None, None
    f = ms / ms_den
    return float(f), float(stats.f.sf(f, df, df_den))


@dataclass(frozen=True)
class AnovaResult:
    """ANOVA table (columns source, ss, df, ms, f, p; inapplicable cells None) and its notes."""

    table: pd.DataFrame
    ss_type: int
    mse: float | None
    df_resid: int
    notes: tuple = field(default=())

    def to_frame(self) -> pd.DataFrame:
        return self.table.copy()

    def to_dict(self) -> list:
        return [{k: _clean(r[k]) for k in ANOVA_COLUMNS} for r in self.table.to_dict(orient="records")]

    def row(self, source: str) -> dict | None:
        hit = self.table[self.table["source"] == source]
        return None if hit.empty else {k: _clean(v) for k, v in hit.iloc[0].to_dict().items()}

    def summary(self) -> str:
        return format_anova(self.table, self.ss_type) + "".join(f"\nnote: {n}" for n in self.notes)

    def _repr_html_(self) -> str:
        return self.table.to_html(index=False, na_rep="")


def _clean(v):
    if v is None:
        return None
    if isinstance(v, (float, np.floating)):
        return float(v) if np.isfinite(v) else None
    if isinstance(v, (np.integer,)):
        return int(v)
    return v


def format_anova(table: pd.DataFrame, ss_type: int = 3) -> str:
    """The ANOVA table as fixed-width text, Design-Expert's layout."""
    title = "ANOVA (partial, Type III sums of squares)" if ss_type == 3 else "ANOVA (sequential, Type I sums of squares)"
    lines = [title, f"{'Source':<16}{'Sum of Sq.':>14}{'df':>5}{'Mean Sq.':>14}{'F':>12}{'p':>10}"]
    for r in table.to_dict(orient="records"):
        def g(v, fmt):
            return "" if v is None or (isinstance(v, float) and not np.isfinite(v)) else format(v, fmt)
        p = r["p"]
        ptxt = "" if p is None else ("< 0.0001" if p < 1e-4 else f"{p:.4f}")
        lines.append(f"{str(r['source']):<16}{g(r['ss'], '14.6g')}{g(r['df'], '5d')}{g(r['ms'], '14.6g')}"
                     f"{g(r['f'], '12.4g')}{ptxt:>10}")
    return "\n".join(lines)


def anova_table(X: np.ndarray, y: np.ndarray, column_term: Sequence[int], term_names: Sequence[str],
                ss_type: int = 3, block_X: np.ndarray | None = None, point_keys: Sequence | None = None,
                where: str = "anova") -> AnovaResult:
    """ANOVA of the model y ~ [block_X] + X (module docstring for the definitions).

    Parameters
    ----------
    X : (n, p) array
        Model matrix in coded units, the intercept column first.
    y : (n,) array
        Response [response units].
    column_term : sequence of int
        For each column of X the index of its term in `term_names` (index 0 the intercept).
    term_names : sequence of str
        Term names, ``"Intercept"`` first.
    ss_type : {3, 1}
        Partial (Type III, default) or sequential (Type I) sums of squares for the terms.
    block_X : (n, b) array, optional
        Block effect columns (sum-to-zero coded); the Block row appears when given.
    point_keys : sequence, optional
        One hashable key per run identifying its design point (replicates share a key); without
        it the rows of X identify the points.
    """
    X = np.asarray(X, dtype=float)
    y = np.asarray(y, dtype=float)
    n = len(y)
    if X.ndim != 2 or X.shape[0] != n:
        raise InputError(f"{where}: model matrix has {X.shape[0] if X.ndim == 2 else '?'} rows for {n} responses")
    if ss_type not in (1, 3):
        raise InputError(f"{where}: ss_type must be 1 (sequential) or 3 (partial), got {ss_type!r}")
    column_term = np.asarray(column_term, dtype=int)
    nb = 0 if block_X is None else block_X.shape[1]
    # full matrix: intercept, blocks, model columns
    Xf = X if nb == 0 else np.column_stack([X[:, :1], block_X, X[:, 1:]])
    p = Xf.shape[1]
    notes: list[str] = []
    ali = aliased_columns(Xf)
    if ali:
        raise InputError(f"{where}: the model matrix is rank deficient (aliased columns {ali})")
    ols = sm.OLS(y, Xf).fit()
    ss_res = float(ols.ssr)
    df_res = n - p
    ss_tot = float(ols.centered_tss)
    model_idx = np.arange(1 + nb, p)  # model columns in Xf
    col_term_f = np.concatenate([[0], np.full(nb, -1), column_term[1:]])
    mse = ss_res / df_res if df_res > 0 else None
    if df_res <= 0:
        notes.append("saturated model (no residual degrees of freedom): F, p, Std. Dev. and the "
                     "statistics built on the residual mean square are undefined")
    rows: list[dict] = []
    ss_block = None
    if nb:
        ss_block = sequential_ss(Xf, y, [list(range(1, 1 + nb))])[0]
        rows.append({"source": "Block", "ss": ss_block, "df": nb, "ms": ss_block / nb, "f": None, "p": None})
    # statsmodels' ess (Cor Total - Residual) counts the block columns as model: Design-Expert's
    # Model is the terms after the blocks, tested by f_test of the model columns (unblocked the
    # same as OLSResults.fvalue / f_pvalue)
    ss_model = float(ols.ess) - (ss_block or 0.0)
    df_model = len(model_idx)
    ms_model = ss_model / df_model if df_model else None
    f = pv = None
    if df_model:
        _, f, pv = _partial_ss_f(ols, model_idx)
    rows.append({"source": "Model", "ss": ss_model, "df": df_model, "ms": ms_model, "f": f, "p": pv})
    term_ids = [t for t in dict.fromkeys(column_term[1:].tolist())]
    groups = [np.flatnonzero(col_term_f == t).tolist() for t in term_ids]
    if ss_type == 3:
        tests = [_partial_ss_f(ols, g) for g in groups]
    else:
        # Type I: SS from statsmodels (nested fits); F against the full model's MS_Residual and p
        # on its df, as Design-Expert (anova_lm's Pr(>F) takes each step's own residual df)
        tests = []
        for g, ss in zip(groups, sequential_ss(Xf, y, groups)):
            tests.append((ss, *_fp(ss / len(g), mse, len(g), df_res)))
    for t, g, (ss, f, pv) in zip(term_ids, groups, tests):
        d = len(g)
        if mse is None or not mse > 0:
            f = pv = None
        rows.append({"source": term_names[t], "ss": ss, "df": d, "ms": ss / d, "f": f, "p": pv})
    rows.append({"source": "Residual", "ss": ss_res, "df": df_res, "ms": mse, "f": None, "p": None})
    keys = point_keys if point_keys is not None else [tuple(np.round(r, 9)) for r in X]
    cells = _cell_means_fit(y, keys, block_X)
    ss_pe, df_pe = float(cells.ssr), int(round(cells.df_resid))
    if df_pe > 0 and df_res - df_pe > 0:
        ss_lof = max(ss_res - ss_pe, 0.0)
        df_lof = df_res - df_pe
        ms_lof, ms_pe = ss_lof / df_lof, ss_pe / df_pe
        f, pv = lack_of_fit_test(cells, ols)
        rows.append({"source": "Lack of Fit", "ss": ss_lof, "df": df_lof, "ms": ms_lof, "f": f, "p": pv})
        rows.append({"source": "Pure Error", "ss": ss_pe, "df": df_pe, "ms": ms_pe, "f": None, "p": None})
    elif df_pe <= 0:
        notes.append("no replicated design points: Pure Error and Lack of Fit rows omitted")
    else:
        notes.append("as many parameters as distinct design points: no degrees of freedom for "
                     "Lack of Fit; the Residual is all Pure Error")
    rows.append({"source": "Cor Total", "ss": ss_tot, "df": n - 1, "ms": None, "f": None, "p": None})
    table = pd.DataFrame(rows, columns=ANOVA_COLUMNS).astype(object)
    table = table.where(table.notna(), None)
    table["df"] = [int(v) for v in table["df"]]
    return AnovaResult(table=table, ss_type=ss_type, mse=mse, df_resid=df_res, notes=tuple(notes))


def fit_statistics(y: np.ndarray, fitted: np.ndarray, leverage: np.ndarray, anova: AnovaResult,
                   n_params: int, influence=None) -> tuple[dict, list[str]]:
    """The fit-statistics block and notes for undefined entries (module docstring).

    `influence` (statsmodels' `OLSInfluence` of the fit, optional): PRESS is its `ess_press`;
    without it, sum (e_i / (1 - h_ii))^2 from `fitted` and `leverage` (the same definition).
    Own code, as Design-Expert defines them and statsmodels does not: R2 and adjusted R2 leave
    the blocks out (`rsquared`, `rsquared_adj` count block columns as model; unblocked they
    agree), predicted R2 (none in statsmodels) and adequate precision (none in statsmodels).
    """
    y = np.asarray(y, dtype=float)
    n = len(y)
    notes: list[str] = []
    model = anova.row("Model")
    ss_model, df_model = model["ss"], model["df"]
    res = anova.row("Residual")
    ss_res, df_res, mse = res["ss"], res["df"], res["ms"]
    mean = float(y.mean())
    out: dict = dict.fromkeys(FIT_STATISTICS)
    out["mean"] = mean
    ss_tm = ss_model + ss_res  # Cor Total less blocks
    if ss_tm > 0:
        out["r2"] = ss_model / ss_tm
    if mse is not None:
        sd = float(np.sqrt(mse))
        out["std_dev"] = sd
        if mean != 0:
            out["cv_percent"] = 100.0 * sd / mean
        else:
            notes.append("C.V. % undefined: the response mean is 0")
        if ss_tm > 0 and df_model + df_res > 0:
            out["adj_r2"] = 1.0 - mse / (ss_tm / (df_model + df_res))
        spread = float(np.max(fitted) - np.min(fitted))
        if mse > 0:
            out["adeq_precision"] = spread / float(np.sqrt(n_params * mse / n))
        else:
            notes.append("Adeq Precision undefined: the residual mean square is 0 (exact fit)")
    else:
        notes.append("Std. Dev., C.V. %, adjusted R2 and Adeq Precision undefined: no residual degrees of freedom")
    h = np.asarray(leverage, dtype=float)
    if np.any(h >= _LEVERAGE_ONE):
        bad = (np.flatnonzero(h >= _LEVERAGE_ONE) + 1).tolist()
        notes.append(f"PRESS and predicted R2 undefined: leverage 1 at run(s) {bad[:10]}"
                     f"{' ...' if len(bad) > 10 else ''} (the model passes through those points)")
    else:
        if influence is not None:
            press = float(influence.ess_press)
        else:
            e = y - np.asarray(fitted, dtype=float)
            press = float(((e / (1.0 - h)) ** 2).sum())
        out["press"] = press
        if ss_tm > 0:  # Cor Total less blocks, as R2 (Stat-Ease's definition, module docstring)
            out["pred_r2"] = 1.0 - press / ss_tm
            if out["pred_r2"] < 0:
                notes.append("predicted R2 is negative: the overall mean predicts better than this model")
    return out, notes


# Design-Expert's rules of thumb for a model's adequacy (Stat-Ease's ANOVA annotations).
ADEQ_PRECISION_MIN = 4.0   # "a ratio greater than 4 is desirable"
R2_AGREEMENT = 0.2         # predicted R2 "in reasonable agreement" with adjusted R2: within 0.2
SIGNIFICANCE = 0.05        # "p-values less than 0.0500 indicate model terms are significant"


def model_adequacy(fit_stats: dict, anova: AnovaResult | pd.DataFrame) -> dict:
    """The model's adequacy in words, by Design-Expert's rules of thumb.

    Checks: the model is significant (p < 0.05); lack of fit is not significant (p >= 0.05,
    where pure error exists); adequate precision > 4; predicted R2 within 0.2 of adjusted R2;
    predicted R2 >= 0 (below it the overall mean predicts better than the model).

    Returns
    -------
    dict
        ``adequate`` (True when every check that can be made passes; None when none can),
        ``verdict`` (one sentence), ``checks``: a list of {check, value, passed (None:
        undefined), text}.
    """
    table = anova.table if isinstance(anova, AnovaResult) else anova
    rows = {r["source"]: r for r in table.to_dict(orient="records")}

    def p_of(source):
        r = rows.get(source)
        v = None if r is None else _clean(r.get("p"))
        return v

    checks = []
    pm = p_of("Model")
    checks.append({"check": "model_significant", "value": pm, "passed": None if pm is None else pm < SIGNIFICANCE,
                   "text": "model p undefined" if pm is None else
                   f"the model is {'significant' if pm < SIGNIFICANCE else 'NOT significant'} (p = {pm:.4g})"})
    plof = p_of("Lack of Fit")
    checks.append({"check": "lack_of_fit_not_significant", "value": plof,
                   "passed": None if plof is None else plof >= SIGNIFICANCE,
                   "text": "lack of fit not tested (no replicated points)" if plof is None else
                   f"lack of fit is {'not significant' if plof >= SIGNIFICANCE else 'SIGNIFICANT'} (p = {plof:.4g})"})
    ap = fit_stats.get("adeq_precision")
    checks.append({"check": "adeq_precision", "value": ap, "passed": None if ap is None else ap > ADEQ_PRECISION_MIN,
                   "text": "adequate precision undefined" if ap is None else
                   f"adequate precision {ap:.3g} {'>' if ap > ADEQ_PRECISION_MIN else '<='} {ADEQ_PRECISION_MIN:g}: "
                   + ("signal adequate to navigate the design space" if ap > ADEQ_PRECISION_MIN else
                      "signal TOO WEAK for the noise")})
    adj, pred = fit_stats.get("adj_r2"), fit_stats.get("pred_r2")
    if adj is None or pred is None:
        checks.append({"check": "r2_agreement", "value": None, "passed": None,
                       "text": "predicted R2 undefined: agreement with adjusted R2 not checked"})
    else:
        gap = adj - pred
        checks.append({"check": "r2_agreement", "value": gap, "passed": abs(gap) <= R2_AGREEMENT,
                       "text": f"predicted R2 {pred:.4g} and adjusted R2 {adj:.4g} "
                       + (f"agree (within {R2_AGREEMENT:g})" if abs(gap) <= R2_AGREEMENT else
                          f"DIFFER by {abs(gap):.3g} (> {R2_AGREEMENT:g}): a possible problem with the model or data")})
    if pred is not None:
        checks.append({"check": "pred_r2_non_negative", "value": pred, "passed": pred >= 0,
                       "text": f"predicted R2 {pred:.4g} >= 0" if pred >= 0 else
                       f"predicted R2 {pred:.4g} < 0: the model predicts new runs WORSE THAN THE MEAN of the data"})
    decided = [c for c in checks if c["passed"] is not None]
    failed = [c for c in decided if not c["passed"]]
    adequate = None if not decided else not failed
    if adequate is None:
        verdict = "adequacy not assessed: no statistic is defined"
    elif adequate:
        verdict = "adequate by Design-Expert's rules: " + "; ".join(c["text"] for c in decided)
    else:
        verdict = "NOT adequate by Design-Expert's rules: " + "; ".join(c["text"] for c in failed)
    return {"adequate": adequate, "verdict": verdict, "checks": checks}
