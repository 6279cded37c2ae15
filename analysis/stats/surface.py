"""Response surfaces given by their coefficients, and how the searches evaluate them.

- `PolynomialSurface`: a surface in coded units from its term coefficients (a published
  equation, or a fit's output); `predict` gives the value and null intervals (no residual
  variance).
- `CompiledSurface`: one fitted polynomial over the free factors at fixed values of the others,
  as a sum of monomials in natural units, with its gradient; the inversion's and the
  desirability's searches run on it, so they build no DataFrame per step.
- `SurfaceEvaluator`: a ``seedcal fit --json`` surface as a campaign evaluator
  (``--evaluator surface:FIT.json[,noise=SD][,delay=S]``, `analysis.evaluators.registry`).
"""
from __future__ import annotations

import json
import math
import re
import time
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd

from doe.factors import Factor
from doe.terms import model_matrix, parse_term, term_name
from seedcal.errors import InputError

__all__ = ["PolynomialSurface", "CompiledSurface", "SurfaceEvaluator"]


class PolynomialSurface:
    """A response surface given by its coefficients in coded units (e.g. a published equation).

    Parameters
    ----------
    factors : sequence of Factor
    coefficients : mapping
        ``{term name: coefficient}`` in coded units, names as in DESIGN.md (``Intercept``,
        ``E``, ``E*G``, ``F^2``) [response units].
    response : str
        Name of the response.

    It has no residual variance, so `predict` gives the predicted value and null intervals.
    """

    def __init__(self, factors: Sequence[Factor], coefficients: Mapping[str, float], response: str = "y", *,
                 complete: bool = False, where: str = "surface"):
        # complete: every model column of the terms must have a coefficient (a fit's output);
        # otherwise a column left out is 0 (a published equation printed without its zero terms)
        self.factors = tuple(factors)
        if not coefficients:
            raise InputError(f"{where}: no coefficients")
        values = {}
        for k, v in coefficients.items():
            try:
                fv = float(v)
            except (TypeError, ValueError):
                fv = math.nan
            if not math.isfinite(fv):
                raise InputError(f"{where}: coefficient {str(k)!r} is {v!r}, not a finite number")
            values[str(k)] = fv
        # keys are model-matrix columns: a term name, or `V[1]` for a categorical effect column
        terms = []
        for k in values:
            try:
                terms.append(parse_term(re.sub(r"\[\d+\]", "", k), self.factors))
            except InputError as exc:
                raise InputError(f"{where}: coefficient {k!r}: {exc}") from None
        self.terms = list(dict.fromkeys(terms))
        _, columns, _ = model_matrix(pd.DataFrame({f.name: [0.0] if f.is_numeric else [f.levels[0]]
                                                   for f in self.factors}), self.factors, self.terms)
        unknown = [c for c in values if c not in columns]
        missing = [c for c in columns if c not in values] if complete else []
        if unknown or missing:
            what = f"no coefficient for column {missing[0]!r}" if missing else f"unknown column {unknown[0]!r}"
            raise InputError(f"{where}: {what} (terms {', '.join(term_name(t) for t in self.terms)})")
        self.params_coded = pd.Series(values).reindex(columns).fillna(0.0)
        self.response = response
        self.notes = ("a surface given by its coefficients has no residual variance: no confidence or "
                      "prediction intervals",)

    def predict_coded(self, coded: pd.DataFrame) -> np.ndarray:
        X, columns, _ = model_matrix(coded, self.factors, self.terms)
        return X @ self.params_coded.reindex(columns).to_numpy()

    def predict(self, points: pd.DataFrame, alpha: float = 0.05) -> pd.DataFrame:
        coded = pd.DataFrame({f.name: (f.to_coded(points[f.name]) if f.is_numeric else points[f.name].astype(str))
                              for f in self.factors}, index=points.index)
        yhat = self.predict_coded(coded)
        nan = np.full(len(points), np.nan)
        return pd.DataFrame({"predicted": yhat, "se_fit": nan, "ci_low": nan, "ci_high": nan,
                             "pi_low": nan, "pi_high": nan}, index=points.index)


class CompiledSurface:
    """One surface over the free factors, in natural units, as a sum of monomials.

    With the fixed factors (categorical ones included) folded into the constants, the surface
    is y(x) = sum_c a_c prod_i z_i^p_ci, z the coded free factors; value and gradient are
    vectorised over points.
    """

    def __init__(self, fit, free: Sequence[str], fixed: Mapping[str, Any]):
        factors = tuple(fit.factors)
        fmap = {f.name: f for f in factors}
        terms = [t if isinstance(t, tuple) else parse_term(str(t), factors) for t in fit.terms]
        row = {}
        for f in factors:
            if f.name in free:
                row[f.name] = [1.0]
            elif f.is_numeric:
                row[f.name] = [float(f.to_coded(fixed[f.name]))]
            else:
                row[f.name] = [str(fixed[f.name])]
        X1, columns, col_term = model_matrix(pd.DataFrame(row), factors, terms)
        params = fit.params_coded
        params = params if isinstance(params, pd.Series) else pd.Series(dict(params))
        missing = [c for c in columns if c not in params.index]
        if missing:
            raise InputError(f"surface: no coefficient for model column {missing[0]!r}")
        a = X1[0] * params.reindex(columns).to_numpy(dtype=float)
        powers = np.zeros((len(columns), len(free)))
        for c, ti in enumerate(col_term):
            for name, p in terms[ti]:
                if name in free:
                    powers[c, list(free).index(name)] = p
        # merge columns with the same monomial
        keys, inv = np.unique(powers, axis=0, return_inverse=True)
        self.coef = np.bincount(inv.ravel(), weights=a, minlength=len(keys))
        self.powers = keys
        self._p = keys.astype(int)
        self._top = int(keys.max()) if keys.size else 0
        self.centre = np.array([fmap[n].centre for n in free])
        self.half = np.array([fmap[n].half_range for n in free])

    def coded(self, X):
        return (np.atleast_2d(np.asarray(X, dtype=float)) - self.centre) / self.half

    def _powers_of(self, Z):
        """z_i^k for k = 0..top as one array, shape (n, d, top + 1)."""
        return np.stack([Z ** k for k in range(self._top + 1)], axis=2)

    def value(self, X) -> np.ndarray:
        Z = self.coded(X)
        zp = self._powers_of(Z)
        p = self._p
        mono = np.ones((Z.shape[0], len(self.coef)))
        for i in range(Z.shape[1]):
            mono *= zp[:, i, p[:, i]]
        return mono @ self.coef

    def grad(self, X) -> np.ndarray:
        Z = self.coded(X)
        n, d = Z.shape
        zp = self._powers_of(Z)
        p = self._p
        out = np.empty((n, d))
        for j in range(d):
            mono = np.ones((n, len(self.coef)))
            for i in range(d):
                mono *= zp[:, i, np.maximum(p[:, i] - 1, 0) if i == j else p[:, i]]
            out[:, j] = (mono @ (self.coef * p[:, j])) / self.half[j]
        return out


class SurfaceEvaluator:
    """A fitted response surface as an evaluator.

    Parameters
    ----------
    fit : dict
        A ``seedcal fit --json`` object: ``response`` (name), ``factors`` ({name: {kind, low,
        high, levels, units}}), ``coefficients.coded`` ({column: value}, column names as the
        model matrix names them: ``Intercept``, ``E``, ``E*F``, ``E^2``, ``C[1]``, ``E*C[2]``).
    noise_sd : float
        Standard deviation of added Gaussian noise [response units]; 0 for none.
    delay_s : float
        Seconds to sleep per evaluation [s].
    source : str
        Where the fit came from (for messages).
    """

    kind = "surface"

    def __init__(self, fit: Mapping, noise_sd: float = 0.0, delay_s: float = 0.0, source: str = "fit"):
        self.source = str(source)
        if not isinstance(fit, Mapping):
            raise InputError(f"{source}: not a `seedcal fit --json` object (a JSON object is needed)")
        for key in ("factors", "coefficients"):
            if key not in fit:
                raise InputError(f"{source}: not a `seedcal fit --json` output (no {key!r} block)")
        coded = fit["coefficients"].get("coded") if isinstance(fit["coefficients"], Mapping) else None
        if not isinstance(coded, Mapping) or not coded:
            raise InputError(f"{source}: no 'coefficients.coded' block of term coefficients")
        self.response = str(fit.get("response") or "response")
        try:
            self.factors = tuple(Factor.from_dict({"name": n, **dict(d)}) for n, d in fit["factors"].items())
        except (AttributeError, TypeError, ValueError) as exc:
            raise InputError(f"{source}: bad 'factors' block ({exc})") from None
        if not self.factors:
            raise InputError(f"{source}: the 'factors' block is empty")
        self.surface = PolynomialSurface(self.factors, coded, self.response, complete=True, where=source)
        self.coefficients = self.surface.params_coded.to_dict()
        self.terms = tuple(self.surface.terms)
        self._columns = list(self.surface.params_coded.index)
        for name, v in (("noise", noise_sd), ("delay", delay_s)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise InputError(f"{source}: {name} must be a non-negative number, got {v!r}")
        self.noise_sd = float(noise_sd)
        self.delay_s = float(delay_s)
        self.parameters = tuple(f.name for f in self.factors)
        self.parameter_kinds = {f.name: f.kind for f in self.factors}
        self.responses = (self.response,)
        self.spec = f"surface:{self.source}" + (f",noise={self.noise_sd!r}" if self.noise_sd else "") + (
            f",delay={self.delay_s!r}" if self.delay_s else "")
        # identity for the campaign store: the surface itself and the noise, not the file name
        # (the delay changes no result, so it is left out)
        self.config = {"evaluator": "surface", "response": self.response,
                       "factors": {f.name: f.to_dict() for f in self.factors},
                       "coefficients": dict(self.coefficients), "noise_sd": self.noise_sd}

    @classmethod
    def from_file(cls, path: str | Path, noise_sd: float = 0.0, delay_s: float = 0.0) -> "SurfaceEvaluator":
        path = Path(path)
        try:
            fit = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise InputError(f"{path}: no such fit file") from None
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise InputError(f"{path}: not a JSON file ({str(exc).splitlines()[0]})") from None
        return cls(fit, noise_sd=noise_sd, delay_s=delay_s, source=str(path))

    # -- evaluation -----------------------------------------------------------------------
    def coded_points(self, points: pd.DataFrame) -> pd.DataFrame:
        """Natural-unit factor values -> the coded frame the model matrix takes."""
        out = {}
        for f in self.factors:
            if f.name not in points.columns:
                raise InputError(f"{self.source}: no value for factor {f.name!r}")
            col = points[f.name]
            if f.is_numeric:
                vals = pd.to_numeric(col, errors="coerce").to_numpy(dtype=float)
                if not np.isfinite(vals).all():
                    i = int(np.flatnonzero(~np.isfinite(vals))[0])
                    raise InputError(f"factor {f.name!r}: {col.iloc[i]!r} is not a finite number")
                out[f.name] = f.to_coded(vals)
            else:
                labels = col.astype(str).str.strip()
                bad = sorted(set(labels) - set(f.levels))
                if bad:
                    raise InputError(f"factor {f.name!r}: {bad[0]!r} is not one of its levels {list(f.levels)}")
                out[f.name] = labels.to_numpy()
        return pd.DataFrame(out)

    def predict(self, points: pd.DataFrame | Mapping) -> np.ndarray:
        """The surface (no noise) at natural-unit points [response units]."""
        if isinstance(points, Mapping):
            points = pd.DataFrame({k: [v] for k, v in points.items()})
        return self.surface.predict_coded(self.coded_points(points))

    def __call__(self, params: Mapping, seed: int) -> dict:
        y = float(self.predict(params)[0])
        if self.noise_sd:
            y += float(np.random.default_rng(int(seed)).normal(0.0, self.noise_sd))
        if self.delay_s:
            time.sleep(self.delay_s)
        return {self.response: y}

    def __repr__(self) -> str:
        return f"<SurfaceEvaluator {self.spec}: {self.response} ~ {len(self._columns)} columns>"
