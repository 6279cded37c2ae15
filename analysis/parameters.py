"""The parameters a calibration frees, and how an evaluator takes them.

A free parameter (`FreeParameter`) has a symbol (``E``), which is its column in every plan, and
a configuration key (``pairs.seed-304.rolling_friction``, the `dem_core.presets` name); an
evaluator gets whichever of the two its ``parameters`` attribute names (`resolve_names`).
``--fix`` values split into free parameters fixed at the inversion and constants of every run
(`split_fixed`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

from doe.factors import Factor
from seedcal.errors import InputError

__all__ = ["FreeParameter", "evaluator_parameters", "evaluator_domain", "resolve_names", "split_fixed"]


@dataclass(frozen=True)
class FreeParameter:
    """One contact parameter to calibrate.

    Attributes
    ----------
    name : str
        Symbol, the plan column (``E``).
    key : str
        Configuration key of the DEM (``pairs.seed-304.rolling_friction``).
    description : str
    levels : tuple of float
        Screening levels, ascending [-].
    baseline : float
        Value held while another parameter is swept [-].
    units : str
    """

    name: str
    key: str
    description: str
    levels: tuple
    baseline: float
    units: str = ""

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name.strip() or "__" in self.name:
            raise InputError(f"free parameter name {self.name!r}: a non-empty name without '__' is needed")
        try:
            lv = tuple(sorted(float(v) for v in self.levels))
            base = float(self.baseline)
        except (TypeError, ValueError):
            raise InputError(f"free parameter {self.name!r}: levels and baseline must be numbers") from None
        if len(lv) < 2 or len(set(lv)) != len(lv) or not all(math.isfinite(v) for v in lv):
            raise InputError(f"free parameter {self.name!r}: needs at least two distinct finite levels, got {list(lv)}")
        if not math.isfinite(base) or not lv[0] <= base <= lv[-1]:
            raise InputError(f"free parameter {self.name!r}: baseline {base:g} outside its levels {lv[0]:g}..{lv[-1]:g}")
        object.__setattr__(self, "levels", lv)
        object.__setattr__(self, "baseline", base)

    def to_dict(self) -> dict:
        return {"name": self.name, "key": self.key, "description": self.description,
                "levels": list(self.levels), "baseline": self.baseline, "units": self.units}

    @classmethod
    def from_dict(cls, d: Mapping) -> "FreeParameter":
        return cls(name=d["name"], key=d.get("key", d["name"]), description=d.get("description", ""),
                   levels=tuple(d["levels"]), baseline=d["baseline"], units=d.get("units", ""))


def evaluator_parameters(evaluator) -> list[str] | None:
    p = getattr(evaluator, "parameters", None)
    return None if p is None else [str(x) for x in p]


def evaluator_domain(evaluator) -> dict:
    """{parameter: (low, high)} where the evaluator is defined (a fitted surface's design box)."""
    dom = getattr(evaluator, "domain", None)
    if isinstance(dom, Mapping):
        return {str(k): (float(a), float(b)) for k, (a, b) in dom.items()}
    facs = getattr(evaluator, "factors", None)
    out = {}
    if facs:
        for f in facs:
            if isinstance(f, Factor) and f.is_numeric:
                out[f.name] = (f.low, f.high)
    return out


def resolve_names(parameters, evaluator, fixed, constants, require_all: bool = True):
    """Which name the evaluator takes for each free parameter (anything with ``name`` and
    ``key``): its symbol if the evaluator takes that, else its key; checks nothing is left out
    (with `require_all` False, parameters the evaluator lists but is not given keep its own
    values: the DEM's preset). Also `seedcal run --design adaptive`'s mapping
    (`analysis.calibration.adaptive.evaluator_columns`)."""
    wanted = evaluator_parameters(evaluator)
    spec = getattr(evaluator, "spec", type(evaluator).__name__)
    column = {}
    if wanted is None:  # takes whatever the plan has: give it the symbols
        return {p.name: p.name for p in parameters}
    for p in parameters:
        if p.name in wanted:
            column[p.name] = p.name
        elif p.key in wanted:
            column[p.name] = p.key
        else:
            raise InputError(f"evaluator {spec}: takes parameters {', '.join(wanted)}, not the free parameter "
                             f"{p.name} ({p.key}); give an evaluator over the free parameters")
    given = set(column.values()) | set(constants)
    missing = [w for w in wanted if w not in given]
    if missing and require_all:
        raise InputError(f"evaluator {spec}: needs parameter {missing[0]!r}, which is neither a free parameter "
                         f"({', '.join(p.name for p in parameters)}) nor held constant (--fix {missing[0]}=VALUE)")
    extra = [c for c in constants if c not in wanted]
    if extra:
        raise InputError(f"--fix {extra[0]}: not a free parameter ({', '.join(p.name for p in parameters)}) and "
                         f"evaluator {spec} does not take it ({', '.join(wanted)})")
    return column


def split_fixed(fixed, parameters):
    """--fix values: free parameters fixed at the inversion vs constants of every run."""
    by_name = {p.name: p for p in parameters}
    by_key = {p.key: p for p in parameters}
    at_inversion, constants = {}, {}
    for k, v in (fixed or {}).items():
        try:
            fv = float(v)
        except (TypeError, ValueError):
            raise InputError(f"--fix {k}={v!r}: the value is not a number") from None
        if not math.isfinite(fv):
            raise InputError(f"--fix {k}={v!r}: the value must be finite")
        p = by_name.get(k) or by_key.get(k)
        if p is not None:
            if not p.levels[0] <= fv <= p.levels[-1]:
                raise InputError(f"--fix {k}={fv:g}: outside the screening levels of {p.name} "
                                 f"({p.levels[0]:g}..{p.levels[-1]:g})")
            at_inversion[p.name] = fv
        else:
            constants[str(k)] = fv
    if len(at_inversion) >= len(parameters):
        raise InputError("--fix: every free parameter is fixed; nothing is left to calibrate")
    return at_inversion, constants
