"""Checks of user input shared by every layer: each returns the value converted, or raises
`seedcal.errors.InputError` naming the input and the offending row (the CLI's exit 2)."""
from __future__ import annotations

import math

import numpy as np

from seedcal.errors import InputError

__all__ = ["positive", "points", "radii"]


def positive(value, name: str) -> float:
    """`value` as a float that is finite and > 0."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name}: {value!r} is not a number") from None
    if not (math.isfinite(v) and v > 0):
        raise InputError(f"{name}: {value!r} must be positive and finite")
    return v


def points(values, name: str = "positions") -> np.ndarray:
    """`values` as a C-contiguous float64 (n, 3) array of finite rows."""
    p = np.ascontiguousarray(values, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3:
        raise InputError(f"{name}: expected an (n, 3) array, got shape {p.shape}")
    bad = ~np.all(np.isfinite(p), axis=1)
    if bad.any():
        raise InputError(f"{name}: row {int(np.flatnonzero(bad)[0])} is not finite")
    return p


def radii(values, n: int, name: str = "radii") -> np.ndarray:
    """`values` (one radius, or n of them) as a C-contiguous float64 (n,) array of finite
    positive radii [m]."""
    r = np.asarray(values, dtype=float)
    if r.ndim == 0:
        r = np.full(n, float(r))
    r = np.ascontiguousarray(r)
    if r.shape != (n,):
        raise InputError(f"{name}: expected {n} values, got shape {r.shape}")
    bad = ~(np.isfinite(r) & (r > 0))
    if bad.any():
        raise InputError(f"{name}: row {int(np.flatnonzero(bad)[0])} is {r[bad][0]!r}, need a positive radius [m]")
    return r
