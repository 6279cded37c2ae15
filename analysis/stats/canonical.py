"""Canonical and ridge analysis of a second-order surface (coded units).

Writing the fitted surface as yhat = b0 + x'b + x'Bx (B symmetric, B_ii the pure quadratic
coefficients, B_ij half the interaction coefficients), the stationary point is
x_s = -B^-1 b / 2 with yhat_s = b0 + x_s'b / 2; with B = M diag(lambda) M', the canonical form
is yhat = yhat_s + sum lambda_i w_i^2 (Myers, Montgomery & Anderson-Cook, Response Surface
Methodology, section 6.3; Montgomery, Design and Analysis of Experiments, section 11.3.2).
The surface is a maximum when every eigenvalue is negative, a minimum when every one is
positive, a saddle otherwise; an eigenvalue small against the largest (|lambda| < threshold *
max |lambda|, R rsm's default threshold 0.1) marks a ridge along its eigenvector, and the
stationary point is then poorly determined.

Ridge analysis (Hoerl 1959; Myers et al. section 6.4): on each sphere |x| = r the maximum of
yhat is at x(mu) = -(B - mu I)^-1 b / 2 for the mu > lambda_max that puts x(mu) on the sphere
(mu < lambda_min for the minimum).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy import optimize

from analysis.stats.rsm import ResponseSurfaceFit
from seedcal.errors import InputError

__all__ = ["CanonicalAnalysis", "canonical_analysis", "ridge_analysis", "quadratic_form"]


def quadratic_form(fit: ResponseSurfaceFit):
    """(b0, b, B, names) of a fitted surface of order <= 2 in numeric factors (coded units)."""
    if not isinstance(fit, ResponseSurfaceFit):
        raise InputError("expected a fitted response surface")
    num = [f.name for f in fit.factors if f.is_numeric]
    if len(num) != len(fit.factors):
        cat = [f.name for f in fit.factors if not f.is_numeric]
        raise InputError(f"canonical analysis needs numeric factors only; {cat[0]!r} is categorical "
                         f"(fit the surface at each of its levels)")
    idx = {n: i for i, n in enumerate(num)}
    k = len(num)
    b0, b, B = 0.0, np.zeros(k), np.zeros((k, k))
    for term, coef in zip(fit._terms, fit.params_coded.to_numpy()):
        order = sum(p for _, p in term)
        if order == 0:
            b0 = float(coef)
        elif order == 1:
            b[idx[term[0][0]]] = coef
        elif order == 2 and len(term) == 1:
            i = idx[term[0][0]]
            B[i, i] = coef
        elif order == 2:
            i, j = idx[term[0][0]], idx[term[1][0]]
            B[i, j] = B[j, i] = coef / 2.0
        else:
            raise InputError(f"canonical analysis is for second-order models; term {fit.terms[fit._terms.index(term)]!r} "
                             f"is of order {order}")
    return b0, b, B, num


@dataclass(frozen=True)
class CanonicalAnalysis:
    """Stationary point (coded and natural), its predicted value, eigenvalues/vectors, nature."""

    factors: tuple
    stationary_coded: dict | None
    stationary_actual: dict | None
    predicted: float | None
    eigenvalues: list
    eigenvectors: pd.DataFrame
    nature: str
    ridge: bool
    distance: float | None
    inside_design: bool | None
    notes: tuple = field(default=())

    def to_dict(self) -> dict:
        return {"stationary_coded": self.stationary_coded, "stationary_actual": self.stationary_actual,
                "predicted": self.predicted, "eigenvalues": list(self.eigenvalues),
                "eigenvectors": {c: self.eigenvectors[c].tolist() for c in self.eigenvectors.columns},
                "nature": self.nature, "ridge": self.ridge, "distance": self.distance,
                "inside_design": self.inside_design, "notes": list(self.notes)}

    def to_frame(self) -> pd.DataFrame:
        return self.eigenvectors.copy()

    def summary(self) -> str:
        lines = [f"Canonical analysis: {self.nature}" + (" (ridge)" if self.ridge else "")]
        if self.stationary_coded is not None:
            lines.append("  stationary point, coded:  " + ", ".join(f"{k} = {v:.5g}" for k, v in self.stationary_coded.items()))
            lines.append("  stationary point, actual: " + ", ".join(f"{k} = {v:.6g}" for k, v in self.stationary_actual.items()))
            lines.append(f"  predicted there: {self.predicted:.6g}; distance from centre {self.distance:.4g} (coded)"
                         + ("" if self.inside_design else ", outside the design region"))
        lines.append("  eigenvalues: " + ", ".join(f"{v:.5g}" for v in self.eigenvalues))
        lines += [f"note: {n}" for n in self.notes]
        return "\n".join(lines)


def canonical_analysis(fit: ResponseSurfaceFit, threshold: float = 0.1) -> CanonicalAnalysis:
    """Canonical analysis of a second-order surface (module docstring)."""
    b0, b, B, names = quadratic_form(fit)
    if not np.any(B):
        raise InputError("canonical analysis needs square or interaction terms (the model is first order)")
    lam, M = np.linalg.eigh(B)
    order = np.argsort(lam)[::-1]  # largest first, as R rsm prints them
    lam, M = lam[order], M[:, order]
    scale = float(np.max(np.abs(lam)))
    small = np.abs(lam) < threshold * scale
    notes = []
    if np.all(lam < 0):
        nature = "maximum"
    elif np.all(lam > 0):
        nature = "minimum"
    else:
        nature = "saddle"
    ridge = bool(small.any())
    fmap = {f.name: f for f in fit.factors}
    xs = xs_nat = pred = dist = inside = None
    if np.min(np.abs(lam)) > 1e-12 * scale:
        x = -0.5 * np.linalg.solve(B, b)
        xs = {n: float(v) for n, v in zip(names, x)}
        xs_nat = {n: float(fmap[n].to_natural(v)) for n, v in zip(names, x)}
        pred = float(b0 + 0.5 * x @ b)
        dist = float(np.linalg.norm(x))
        extent = np.max(np.abs(fit.coded[names].to_numpy(dtype=float)), axis=0)
        inside = bool(np.all(np.abs(x) <= extent + 1e-12))
        if ridge:
            notes.append("an eigenvalue is small against the largest: the surface is a ridge, the stationary point "
                         "is poorly determined (see ridge_analysis)")
    else:
        notes.append("B is singular: no unique stationary point (a stationary or rising ridge)")
    if nature != "saddle" and not ridge and inside is False:
        notes.append(f"the {nature} lies outside the design region: an extrapolation")
    vec = pd.DataFrame(M, index=names, columns=[f"w{i + 1}" for i in range(len(names))])
    return CanonicalAnalysis(factors=fit.factors, stationary_coded=xs, stationary_actual=xs_nat, predicted=pred,
                             eigenvalues=[float(v) for v in lam], eigenvectors=vec, nature=nature, ridge=ridge,
                             distance=dist, inside_design=inside, notes=tuple(notes))


def _on_sphere(b, B, r, maximise: bool):
    """The point of the sphere |x| = r where b'x + x'Bx is largest (smallest)."""
    k = len(b)
    if r == 0:
        return np.zeros(k)
    lam = np.linalg.eigvalsh(B)
    sgn = 1.0 if maximise else -1.0
    edge = lam.max() if maximise else lam.min()

    def radius(mu):
        x = -0.5 * np.linalg.solve(B - mu * np.eye(k), b)
        return np.linalg.norm(x) - r

    # radius(mu) falls from +inf at the edge eigenvalue to 0 at |mu| -> inf
    span = max(1.0, np.abs(lam).max(), np.linalg.norm(b))
    lo = edge + sgn * 1e-10 * span
    hi = edge + sgn * span
    while radius(hi) > 0:
        hi = edge + sgn * 2 * abs(hi - edge)
    if radius(lo) < 0:
        # b has no component along the edge eigenvector: the optimum sits on that eigenvector
        w = np.linalg.eigh(B)[1][:, np.argmax(lam) if maximise else np.argmin(lam)]
        x0 = -0.5 * np.linalg.lstsq(B - edge * np.eye(k), b, rcond=None)[0]
        extra = max(r * r - x0 @ x0, 0.0)
        return x0 + np.sqrt(extra) * w
    mu = optimize.brentq(radius, lo, hi, xtol=1e-14, rtol=1e-12)
    return -0.5 * np.linalg.solve(B - mu * np.eye(k), b)


def ridge_analysis(fit: ResponseSurfaceFit, radii=None, direction: str = "max", alpha: float = 0.05) -> pd.DataFrame:
    """Path of the maximum (or minimum) predicted response on spheres of growing radius.

    Returns a DataFrame: radius [coded], one coded column per factor (``<name>__coded``), one
    natural column per factor, and the prediction columns of `ResponseSurfaceFit.predict`.
    """
    if direction not in ("max", "min"):
        raise InputError(f"direction must be 'max' or 'min', got {direction!r}")
    b0, b, B, names = quadratic_form(fit)
    if radii is None:
        rmax = float(np.max(np.linalg.norm(fit.coded[names].to_numpy(dtype=float), axis=1)))
        radii = np.linspace(0.0, rmax, 11)
    radii = np.asarray(radii, dtype=float)
    if np.any(radii < 0) or not np.all(np.isfinite(radii)):
        raise InputError("radii must be finite and non-negative")
    pts = np.array([_on_sphere(b, B, float(r), direction == "max") for r in radii])
    coded = pd.DataFrame(pts, columns=names)
    pred = fit.predict_coded(coded, alpha=alpha)
    fmap = {f.name: f for f in fit.factors}
    out = {"radius": radii}
    for n in names:
        out[f"{n}__coded"] = coded[n].to_numpy()
    for n in names:
        out[n] = fmap[n].to_natural(coded[n].to_numpy())
    return pd.concat([pd.DataFrame(out), pred.reset_index(drop=True)], axis=1)
