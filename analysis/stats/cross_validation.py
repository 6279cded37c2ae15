"""Cross-validated comparison of surrogates: the quadratic, the reduced quadratic and the GP.

`cross_validate(data, response, factors, ...)` refits every model without each held-out group
of runs and predicts the held-out runs, so the error is that of a prediction at a setting the
model has not seen:

- leave-one-out (``method="loo"``): one run held out at a time;
- k-fold (``method="kfold"``): the runs split into k groups at random (seeded); replicated
  runs at one design point stay in the same group, so a point's replicates cannot predict it.

Every refit is honest: the reduced quadratic repeats the backward elimination (alpha out
`alpha_out`, hierarchy kept) inside each fold, and the GP re-optimises its hyperparameters;
the coding (factor ranges) is resolved once on the whole data and held. Per model:

- RMSE = sqrt(mean e_i^2) [response units], e_i = y_i - yhat_(-i);
- PRESS = sum e_i^2; predicted R2 = 1 - PRESS / SS(Cor Total), SS over all runs (Design-Expert's
  definition; for the quadratic's LOO this is the PRESS of its fit statistics, computed here
  by refitting rather than from the hat matrix);
- MAE = mean |e_i|.

A fold that cannot be fitted (a held-out group leaves terms aliased, or too few points for the
GP) makes that model's figures absent (None) with a note saying why; the others stand.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np
import pandas as pd

from analysis.stats.rsm import fit_response_surface, response_values
from doe.factors import Factor
from seedcal.errors import InputError
from seedcal.jsonio import to_jsonable
from seedcal.provenance import stamp
from seedcal.results import SummaryMixin
from analysis.stats.gp import fit_gaussian_process
from analysis.stats.reduction import backward_elimination

__all__ = ["cross_validate", "CrossValidationResult", "choose_surrogate", "SurrogateChoice", "MODELS"]

MODELS = ("quadratic", "reduced", "gp")
METHODS = ("loo", "kfold")
_METRICS = ("rmse", "mae", "press", "pred_r2")


@dataclass(frozen=True)
class CrossValidationResult(SummaryMixin):
    """Cross-validated errors of several surrogates on the same data.

    Attributes
    ----------
    response : str
    method : str
        ``loo`` or ``kfold``.
    k : int
        Number of folds (n for leave-one-out).
    n_runs : int
    models : tuple of str
    table : DataFrame
        One row per model: model, rmse, mae, press, pred_r2 (None where a fold failed),
        folds_failed.
    predictions : DataFrame
        One row per run: run (1-based row), fold, observed, then one column per model with
        its held-out prediction (None where the fold failed).
    best : str or None
        The model with the smallest RMSE.
    notes : tuple of str
    provenance : dict
    """

    response: str
    method: str
    k: int
    n_runs: int
    models: tuple
    table: pd.DataFrame
    predictions: pd.DataFrame
    best: str | None
    notes: tuple = ()
    provenance: dict = field(default_factory=dict)

    def metric(self, model: str, name: str):
        """One figure: `name` in rmse, mae, press, pred_r2 for `model`."""
        if model not in self.models or name not in _METRICS:
            raise InputError(f"metric: unknown model {model!r} or figure {name!r}")
        return self.table.set_index("model").loc[model, name]

    def to_frame(self, table: str = "models") -> pd.DataFrame:
        """``models`` (the comparison) or ``predictions`` (held-out predictions per run)."""
        if table == "models":
            return self.table.copy()
        if table == "predictions":
            return self.predictions.copy()
        raise InputError(f"to_frame: unknown table {table!r} (models, predictions)")

    def to_dict(self) -> dict:
        return to_jsonable({
            "response": self.response, "method": self.method, "k": self.k, "n_runs": self.n_runs,
            "models": {r["model"]: {m: r[m] for m in _METRICS + ("folds_failed",)}
                       for r in self.table.to_dict(orient="records")},
            "best": self.best, "notes": list(self.notes), "provenance": dict(self.provenance)})

    def summary(self) -> str:
        what = "leave-one-out" if self.method == "loo" else f"{self.k}-fold"
        lines = [f"Cross-validation ({what}) of {self.response}, {self.n_runs} runs",
                 f"{'Model':<12}{'RMSE':>10}{'MAE':>10}{'PRESS':>12}{'Pred R2':>10}{'failed':>8}"]

        def g(v, fmt):
            width = int(fmt.split(".")[0])
            return f"{'-':>{width}}" if v is None else format(v, fmt)
        for r in self.table.to_dict(orient="records"):
            lines.append(f"{r['model']:<12}{g(r['rmse'], '10.4g')}{g(r['mae'], '10.4g')}{g(r['press'], '12.5g')}"
                         f"{g(r['pred_r2'], '10.4f')}{r['folds_failed']:>8d}")
        lines.append(f"Smallest cross-validated RMSE (models with every fold fitted): {self.best or '(none)'}")
        lines += [f"note: {n}" for n in self.notes]
        return "\n".join(lines)


def _folds(keys: list, method: str, k: int, seed: int) -> np.ndarray:
    n = len(keys)
    if method == "loo":
        return np.arange(n)
    groups = list(dict.fromkeys(keys))  # distinct design points in first-seen order
    if k > len(groups):
        raise InputError(f"k: {k} folds for {len(groups)} distinct design points (at most one fold per point)")
    perm = np.random.default_rng(seed).permutation(len(groups))
    fold_of_group = {groups[g]: i % k for i, g in enumerate(perm)}
    return np.array([fold_of_group[key] for key in keys])


def _fit_predict(model: str, train: pd.DataFrame, test: pd.DataFrame, response: str, factors, options) -> np.ndarray:
    if model == "gp":
        gp = fit_gaussian_process(train, response, factors, **options["gp"])
        return gp.predict(test)["predicted"].to_numpy(dtype=float)
    fit = fit_response_surface(train, response, factors=factors, model="quadratic")
    if model == "reduced":
        fit = backward_elimination(fit, alpha_out=options["alpha_out"]).fit
    return fit.predict(test)["predicted"].to_numpy(dtype=float)


def cross_validate(data: pd.DataFrame, response: str, factors: Sequence[Factor], *,
                   models: Sequence[str] = MODELS, method: str = "loo", k: int = 5, seed: int = 0,
                   alpha_out: float = 0.1, gp_options: Mapping | None = None,
                   where: str = "data") -> CrossValidationResult:
    """Leave-one-out or k-fold cross-validated error of each surrogate on the same runs.

    Parameters
    ----------
    data : DataFrame
        One row per run, factor columns in natural units and the response.
    response : str
        Response column [response units].
    factors : sequence of Factor
        Numeric factors with their coding (held fixed in every fold).
    models : sequence of {"quadratic", "reduced", "gp"}
        The full quadratic, the quadratic reduced by backward elimination (redone per fold),
        the Gaussian process (hyperparameters re-fitted per fold).
    method : {"loo", "kfold"}
    k : int
        Folds for k-fold (2 .. distinct design points).
    seed : int
        Seed of the fold assignment and of the GP restarts.
    alpha_out : float
        Alpha out of the backward elimination.
    gp_options : mapping, optional
        Keyword arguments for `analysis.stats.gp.fit_gaussian_process` (kernel, n_restarts, ...);
        default 2 restarts.

    Returns
    -------
    CrossValidationResult
    """
    if not isinstance(data, pd.DataFrame) or len(data) == 0:
        raise InputError(f"{where}: data must be a non-empty DataFrame")
    models = tuple(models)
    if not models:
        raise InputError("models: give at least one of " + ", ".join(MODELS))
    bad = [m for m in models if m not in MODELS]
    if bad:
        raise InputError(f"models: {bad[0]!r} is not one of {', '.join(MODELS)}")
    if len(set(models)) != len(models):
        raise InputError(f"models: a model is given twice ({', '.join(models)})")
    if method not in METHODS:
        raise InputError(f"method: {method!r} is not one of {', '.join(METHODS)}")
    if not (isinstance(alpha_out, (int, float)) and 0 < alpha_out < 1):
        raise InputError(f"alpha_out: must be between 0 and 1, got {alpha_out!r}")
    if not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"seed: must be a non-negative integer, got {seed!r}")
    factors = list(factors or ())
    if not factors or not all(isinstance(f, Factor) for f in factors):
        raise InputError("factors: give the Factor definitions (the coding is held fixed in every fold)")
    frame = data.reset_index(drop=True)
    y = response_values(frame, response, where)
    if float(np.ptp(y)) == 0.0:
        raise InputError(f"{where}, column {response!r}: the response is constant ({y[0]:g}); nothing to compare")
    for f in factors:
        if f.name not in frame.columns:
            raise InputError(f"{where}: no column {f.name!r} for factor {f.name!r}")
    n = len(y)
    keys = [tuple(np.round([float(frame[f.name].iloc[i]) if f.is_numeric else 0.0 for f in factors], 12))
            for i in range(n)]
    if method == "kfold":
        if not isinstance(k, (int, np.integer)) or k < 2:
            raise InputError(f"k: need an integer >= 2 folds, got {k!r}")
    fold = _folds(keys, method, int(k), int(seed))
    n_folds = int(fold.max()) + 1
    gp_opts = {"n_restarts": 2, "seed": int(seed)}
    gp_opts.update(dict(gp_options or {}))
    options = {"gp": gp_opts, "alpha_out": float(alpha_out)}
    pred = {m: np.full(n, np.nan) for m in models}
    failed = {m: [] for m in models}
    notes: list[str] = []
    for j in range(n_folds):
        test = fold == j
        train_df, test_df = frame[~test], frame[test]
        for m in models:
            try:
                pred[m][test] = _fit_predict(m, train_df, test_df, response, factors, options)
            except InputError as exc:
                failed[m].append((j, str(exc)))
    sst = float(np.sum((y - y.mean()) ** 2))
    rows = []
    for m in models:
        e = y - pred[m]
        if failed[m]:
            j, why = failed[m][0]
            held = ", ".join(str(i + 1) for i in np.flatnonzero(fold == j))
            notes.append(f"{m}: {len(failed[m])} of {n_folds} folds could not be fitted (first: without row(s) "
                         f"{held}: {why}); its figures are absent")
            rows.append({"model": m, "rmse": None, "mae": None, "press": None, "pred_r2": None,
                         "folds_failed": len(failed[m])})
            continue
        press = float(np.sum(e ** 2))
        rows.append({"model": m, "rmse": math.sqrt(press / n), "mae": float(np.mean(np.abs(e))), "press": press,
                     "pred_r2": 1.0 - press / sst, "folds_failed": 0})
    # object columns keep None for absent figures (a float column would turn them into NaN)
    table = pd.DataFrame({c: pd.Series([r[c] for r in rows], dtype=object)
                          for c in ["model", *_METRICS, "folds_failed"]})
    ok = [r for r in rows if r["rmse"] is not None]
    best = min(ok, key=lambda r: r["rmse"])["model"] if ok else None
    predictions = pd.DataFrame({"run": np.arange(1, n + 1), "fold": fold + 1, "observed": y})
    for m in models:
        predictions[m] = [None if not np.isfinite(v) else float(v) for v in pred[m]]
    if method == "kfold":
        notes.append(f"{n_folds} folds drawn with seed {seed}; replicated runs share a fold")
    if "reduced" in models:
        notes.append(f"reduced: backward elimination (alpha out {alpha_out:g}, hierarchy kept) repeated in each fold")
    if "gp" in models:
        notes.append("gp: hyperparameters re-fitted by maximum likelihood in each fold")
    config = {"response": response, "method": method, "k": n_folds, "models": list(models),
              "alpha_out": alpha_out, "gp_options": gp_opts, "factors": [f.to_dict() for f in factors]}
    return CrossValidationResult(response=response, method=method, k=n_folds, n_runs=n, models=models, table=table,
                                 predictions=predictions, best=best, notes=tuple(notes),
                                 provenance=stamp(config, seed))


@dataclass(frozen=True)
class SurrogateChoice(SummaryMixin):
    """The surrogate with the smallest leave-one-out RMSE, fitted on all runs (`choose_surrogate`).

    Attributes
    ----------
    chosen : str
        ``quadratic``, ``reduced`` or ``gp``.
    fit : ResponseSurfaceFit or GaussianProcessFit
        The chosen model fitted on every run.
    cross_validation : CrossValidationResult
        The comparison it was chosen by.
    notes : tuple of str
    """

    chosen: str
    fit: object
    cross_validation: CrossValidationResult
    notes: tuple = ()

    def to_frame(self) -> pd.DataFrame:
        return self.cross_validation.to_frame()

    def to_dict(self) -> dict:
        """The chosen fit's dict, with ``surrogate``, ``cross_validation`` and the notes added."""
        out = self.fit.to_dict()
        if self.chosen != "gp":
            out["surrogate"] = self.chosen
        out["notes"] = list(out.get("notes", [])) + list(self.notes)
        out["cross_validation"] = self.cross_validation.to_dict()
        return out

    def summary(self) -> str:
        return self.cross_validation.summary() + "\n\n" + self.fit.summary()


def choose_surrogate(data: pd.DataFrame, response: str, factors: Sequence[Factor], *, alpha_out: float = 0.1,
                     gp_options: Mapping | None = None, seed: int = 0, where: str = "data") -> SurrogateChoice:
    """Cross-validate (leave-one-out) the full quadratic, the reduced quadratic (backward
    elimination, `alpha_out`, hierarchy kept) and the GP (`gp_options`: kernel, n_restarts,
    seed), and fit the one with the smallest RMSE on all runs (``seedcal fit --surrogate auto``).

    Raises `InputError` when no model could be cross-validated."""
    gp_options = dict(gp_options or {})
    cv = cross_validate(data, response, factors, method="loo", seed=seed, alpha_out=alpha_out,
                        gp_options=gp_options, where=where)
    if cv.best is None:
        raise InputError(f"{where}: no surrogate could be cross-validated ({'; '.join(cv.notes)})")
    notes = []
    if cv.best == "gp":
        fit = fit_gaussian_process(data, response, factors, where=where, **gp_options)
    else:
        fit = fit_response_surface(data, response, factors=factors, model="quadratic", where=where)
        if cv.best == "reduced":
            red = backward_elimination(fit, alpha_out=alpha_out)
            fit = red.fit
            removed = ", ".join(f"{r['term']} (p = {r['p']:.4g})" for r in red.removed) or "none"
            notes.append(f"reduced by backward elimination (alpha out {alpha_out:g}, hierarchy kept): "
                         f"removed {removed}")
    notes.append(f"surrogate chosen by leave-one-out RMSE: {cv.best}")
    return SurrogateChoice(chosen=cv.best, fit=fit, cross_validation=cv, notes=tuple(notes))
