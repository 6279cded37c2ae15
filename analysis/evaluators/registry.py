"""Evaluators for campaigns: ``evaluator(params, seed) -> {response: value}`` (see `doe.campaign`).

- ``surface:FIT.json[,noise=SD][,delay=S]``: the polynomial of a ``seedcal fit --json`` output
  (or any JSON with its ``response``, ``factors`` and ``coefficients.coded`` blocks), evaluated
  at a run's factor values. Natural values are coded with the JSON's own factor definitions
  (coded = (x - centre)/half-range; categorical factors by sum-to-zero effect columns ``C[1]``..
  ``C[k-1]``, as `doe.terms.model_matrix` builds them for the fit). ``noise=SD`` adds Gaussian
  noise of that standard deviation [response units], drawn from ``numpy.random.default_rng(seed)``
  with the run's own seed, so replicated points scatter and every run is reproducible;
  ``delay=S`` sleeps S seconds per run (to emulate a slow evaluator in tests and demos).
- ``dem[,preset=NAME][,config=FILE.toml][,drum.KEY=VALUE]``: the DEM drum (`analysis.evaluators.dem`).
- ``synthetic[,noise=SD][,drum.KEY=VALUE]``: an invented analytic drum law that knows walls,
  speeds and fills, for tests and demos of the wall and joint stages (`analysis.evaluators.synthetic`).

`make_evaluator(spec)` builds one from its text; `register_evaluator` adds kinds.
"""
from __future__ import annotations

import re
from typing import TYPE_CHECKING, Callable

from analysis.evaluators.synthetic import make_synthetic_evaluator
from seedcal.errors import InputError

if TYPE_CHECKING:
    from analysis.stats.surface import SurfaceEvaluator

__all__ = ["make_evaluator", "register_evaluator", "evaluator_kinds"]


# ---------------------------------------------------------------------------------- registry

def _make_surface(arg: str, options: dict) -> SurfaceEvaluator:
    if not arg:
        raise InputError("--evaluator surface:FIT.json: the fit file is missing")
    kw = {}
    for key, name in (("noise", "noise_sd"), ("delay", "delay_s")):
        if key in options:
            try:
                kw[name] = float(options.pop(key))
            except ValueError:
                raise InputError(f"--evaluator surface:{arg}: {key} must be a number") from None
    if options:
        raise InputError(f"--evaluator surface:{arg}: unknown option {next(iter(options))!r} (noise, delay)")
    from analysis.stats.surface import SurfaceEvaluator   # (pandas: imported when a spec names it)
    return SurfaceEvaluator.from_file(arg, **kw)


def _make_dem(arg: str, options: dict):
    # imported when a spec names the DEM: it loads Numba and the kernels, which nothing else here needs
    from analysis.evaluators.dem import make_dem_evaluator
    return make_dem_evaluator(arg, options)


def _make_study(arg: str, options: dict):
    # imported when a spec names it: it fits Table 9 with statsmodels, which `seedcal` does not
    # load for its other commands
    from analysis.study import make_study_evaluator
    return make_study_evaluator(arg, options)


_REGISTRY: dict[str, Callable[[str, dict], Callable]] = {"surface": _make_surface, "dem": _make_dem,
                                                         "synthetic": make_synthetic_evaluator,
                                                         "study": _make_study}


def register_evaluator(kind: str, factory: Callable[[str, dict], Callable]) -> None:
    """Add an evaluator kind: ``factory(argument, options) -> evaluator`` for ``KIND:ARG,k=v``."""
    if not re.fullmatch(r"[a-z][a-z0-9_]*", kind or ""):
        raise InputError(f"evaluator kind {kind!r}: lower-case letters, digits and _ only")
    _REGISTRY[kind] = factory


def evaluator_kinds() -> list[str]:
    return sorted(_REGISTRY)


def make_evaluator(spec: str):
    """Build an evaluator from ``KIND[:ARG][,key=value...]``, e.g. ``surface:fit.json,noise=0.5``."""
    if not isinstance(spec, str) or not spec.strip():
        raise InputError("--evaluator: empty specification (e.g. surface:FIT.json)")
    head, *opts = spec.strip().split(",")
    kind, _, arg = head.partition(":")
    kind = kind.strip()
    if kind not in _REGISTRY:
        raise InputError(f"--evaluator {spec!r}: unknown kind {kind!r} ({', '.join(evaluator_kinds())})")
    options = {}
    for o in opts:
        key, eq, value = o.partition("=")
        if not eq or not key.strip():
            raise InputError(f"--evaluator {spec!r}: option {o!r} is not key=value")
        options[key.strip()] = value.strip()
    return _REGISTRY[kind](arg.strip(), options)
