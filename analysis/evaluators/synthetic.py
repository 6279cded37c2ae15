"""A synthetic drum evaluator with a known analytic law: ``synthetic[,noise=SD][,drum.KEY=VALUE...]``.

For tests and demos of the stages that need drum CONDITIONS (wall material, speed, fill), which
a fitted surface over the contact parameters cannot know: the wall rolling-friction sweeps of
the study's section 4.3.6 (`analysis.calibration.wall_rolling`) and the joint calibration over several
drum conditions (`analysis.calibration.joint`). It takes the DEM evaluator's parameter keys
and drum settings, so the same calls run on ``dem`` unchanged, and answers instantly.

The law is NOT a model of the seed (its numbers are invented, chosen only so that the effects
have the signs the study reports and the sensitivities change with the condition)::

    angle_deg = 37 + 0.5 (rpm - 10) + 0.2 (100 fill - 30) + offset[wall]
                + S_w (mu_r,wall - 0.02) + S_s (mu_s,ss - 0.4) + S_r (mu_r,ss - 0.02)
                - 1500 (mu_r,ss - 0.02)^2                                             [deg]
    S_w = 150 (1 + 0.05 (rpm - 10)),  S_s = 20 (1 - 0.06 (rpm - 10)) (1 + 3 (fill - 0.3)),
    S_r = 120 (1 + 0.08 (rpm - 10))
    offset = {304: 0, Q235: -1, ABS: -3}

with rpm = ``drum.rpm`` [r/min], fill = ``drum.fill_ratio`` [-], wall = ``drum.wall``,
mu_r,wall = ``pairs.seed-<wall>.rolling_friction`` (only the wall in the drum acts),
mu_s,ss / mu_r,ss = ``pairs.seed-seed.static_friction`` / ``rolling_friction`` [-]. The
ratio S_s / S_r changes with the speed (and the fill), so one condition leaves a curve of
(mu_s,ss, mu_r,ss) meeting an angle and two speeds pin the pair down: the situation joint
calibration is for. (Speed alone changes every sensitivity linearly, so conditions that differ
only in speed span two directions of (S_w, S_s, S_r): three parameters also need a second fill
or wall.)
The law is quadratic in the parameters, so a quadratic response surface over a Box-Behnken
design reproduces it exactly (up to rounding) and a test can demand the true parameters back.
``noise=SD`` adds Gaussian noise [deg] from ``numpy.random.default_rng(run seed)``.

A second, cheaper fidelity with a known bias (``fidelity=low``; the law above is
``fidelity=high``, the default), for the multi-fidelity design (`analysis.stats.cokriging`)::

    angle_low = 37 + 0.8 (angle_high - 37) - 3.3 + 5 (mu_s,ss - 0.4)
                + 250 (mu_r,wall - 0.02) (mu_s,ss - 0.4)                              [deg]

It responds less than the high law (rho = 1.25 in ``high = rho low + delta``), lies 3.3 deg
below it at the reference values, like a coarse DEM preset below a fine one, and its bias
changes across the factors, with an interaction (``bias_deg`` gives it). The numbers are
invented. ``cost_s=S`` declares a run's CPU cost [s] (``cpu_cost_s``: what a design weighs runs
by; nothing is spent); `BiasedLowFidelity` applies the same low law to any evaluator's
response (the study's surface); ``spin_s=S`` makes each run spend S seconds of CPU (a busy loop), a
cheap stand-in for a simulation when measuring parallel and cluster execution.

Parameters a run does not give (the evaluator's ``parameters`` lists those it needs) take the
reference values of the law (0.02, 0.4, 0.02); `with_parameters` adds keys, `with_settings`
fixes drum settings (an unknown setting is an `InputError`).
"""
from __future__ import annotations

import math
import time
from typing import Mapping

import numpy as np

from analysis.evaluators.spec import noise_option
from seedcal.errors import InputError

__all__ = ["SyntheticDrumEvaluator", "BiasedLowFidelity", "make_synthetic_evaluator", "SETTINGS", "PARAMETERS",
           "FIDELITIES"]

WALLS = {"304": 0.0, "Q235": -1.0, "ABS": -3.0}        # offset[wall] [deg]
SETTINGS = {"drum.wall": "304", "drum.rpm": 10.0, "drum.fill_ratio": 0.30}   # defaults
PARAMETERS = {**{f"pairs.seed-{w}.rolling_friction": 0.02 for w in WALLS},
              "pairs.seed-seed.static_friction": 0.4, "pairs.seed-seed.rolling_friction": 0.02}
_STUDY_KEYS = ("pairs.seed-304.rolling_friction", "pairs.seed-seed.static_friction",
               "pairs.seed-seed.rolling_friction")   # the study's E, F, G (analysis.calibration.workflow)


def _check_setting(key, value):
    if key not in SETTINGS:
        raise InputError(f"synthetic evaluator: cannot set {key!r} (it sets {', '.join(SETTINGS)})")
    if key == "drum.wall":
        if str(value) not in WALLS:
            raise InputError(f"synthetic evaluator: drum.wall={value!r} is not one of {', '.join(WALLS)}")
        return str(value)
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"synthetic evaluator: {key}={value!r} is not a number") from None
    ok = v > 0 if key == "drum.rpm" else 0 < v < 1
    if not (math.isfinite(v) and ok):
        raise InputError(f"synthetic evaluator: {key}={value!r} out of range "
                         f"({'> 0 r/min' if key == 'drum.rpm' else 'between 0 and 1'})")
    return v


FIDELITIES = ("high", "low")


def _nonneg_seconds(value, what):
    if value is None:
        return None
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"synthetic evaluator: {what}={value!r} is not a number [s]") from None
    if not (math.isfinite(v) and v >= 0):
        raise InputError(f"synthetic evaluator: {what}={value!r} must be a non-negative number [s]")
    return v


def _spin(seconds: float) -> None:
    """Spend `seconds` of this process's CPU time in a busy loop."""
    end = time.process_time() + seconds
    x = 0.0
    while time.process_time() < end:
        for _ in range(1000):
            x = x * 0.5 + 1.0


def _low_law(high: float, rw: float, ss: float) -> float:
    """The low fidelity's angle from the high one's and the offsets of mu_r,wall and mu_s,ss (docstring) [deg]."""
    return 37.0 + 0.8 * (high - 37.0) - 3.3 + 5.0 * ss + 250.0 * rw * ss


class BiasedLowFidelity:
    """The low-fidelity law of the module docstring applied to another evaluator's response (e.g.
    the study's surface, `analysis.study.study_evaluator`): a cheap sibling with a known bias
    for any high fidelity that takes the wall rolling friction and the seed-seed static friction.

    Parameters
    ----------
    base : evaluator
        The high fidelity (`doe.campaign`'s contract).
    wall_rolling, static : str
        Names of those two parameters among the base's (default the study's symbols E and F).
    cost_s : float, optional
        Declared CPU cost of a run [s].
    """

    def __init__(self, base, wall_rolling: str = "E", static: str = "F", cost_s: float | None = None):
        self.base, self.wall_rolling, self.static = base, str(wall_rolling), str(static)
        self.parameters = getattr(base, "parameters", None)
        if self.parameters is not None:
            missing = [n for n in (self.wall_rolling, self.static) if n not in self.parameters]
            if missing:
                raise InputError(f"biased low fidelity: evaluator {getattr(base, 'spec', base)!r} takes no "
                                 f"{missing[0]!r} ({', '.join(self.parameters)})")
        self.parameter_kinds = getattr(base, "parameter_kinds", None)
        self.responses = getattr(base, "responses", None) or ("angle_deg",)
        # the response biased: the one a calibration fits (`calibrated_response`), the base's own
        self.default_response = getattr(base, "default_response", None)
        self.cpu_cost_s = _nonneg_seconds(cost_s, "cost_s")
        spec = str(getattr(base, "spec", None) or type(base).__name__)
        self.spec = f"biased-low({spec})"
        self.config = {"evaluator": "biased-low", "law": 1,
                       "base": getattr(base, "config", None) or {"evaluator": spec},
                       "wall_rolling": self.wall_rolling, "static": self.static}
        self.description = f"the low-fidelity law of analysis/evaluators/synthetic.py applied to {spec} (invented bias)"
        self.kind = "synthetic"

    def __call__(self, params, seed):
        out = dict(self.base(params, seed))
        r = self.default_response or self.responses[0]
        out[r] = _low_law(float(out[r]), float(params[self.wall_rolling]) - 0.02, float(params[self.static]) - 0.4)
        return out

    def __repr__(self) -> str:
        return f"<BiasedLowFidelity {self.spec}>"


class SyntheticDrumEvaluator:
    """The analytic law of the module docstring as ``evaluator(params, seed) -> {"angle_deg": deg}``.

    Parameters
    ----------
    noise_sd : float
        Standard deviation of added Gaussian noise [deg]; 0 for none.
    fidelity : {"high", "low"}
        The law (high, the default) or its biased cheap sibling (low).
    cost_s : float, optional
        Declared CPU cost of a run [s] (``cpu_cost_s``); none spent.
    spin_s : float, optional
        CPU seconds each run spends in a busy loop.
    settings : {key: value}, optional
        Drum settings held in every run (``drum.wall``, ``drum.rpm`` [r/min],
        ``drum.fill_ratio`` [-]); default 304, 10 r/min, 0.30.
    parameters : sequence of str, optional
        Keys a plan provides per run; default the study's E, F, G keys.
    """

    kind = "synthetic"
    responses = ("angle_deg",)
    settable = tuple(SETTINGS)

    def __init__(self, noise_sd: float = 0.0, settings: Mapping | None = None, parameters=None, *,
                 fidelity: str = "high", cost_s: float | None = None, spin_s: float | None = None):
        if str(fidelity) not in FIDELITIES:
            raise InputError(f"synthetic evaluator: fidelity={fidelity!r} is not one of {', '.join(FIDELITIES)}")
        self.fidelity_level = str(fidelity)
        self.cpu_cost_s = _nonneg_seconds(cost_s, "cost_s")
        self.spin_s = _nonneg_seconds(spin_s, "spin_s")
        if isinstance(noise_sd, bool) or not isinstance(noise_sd, (int, float)) or not (
                math.isfinite(noise_sd) and noise_sd >= 0):
            raise InputError(f"synthetic evaluator: noise must be a non-negative number [deg], got {noise_sd!r}")
        self.noise_sd = float(noise_sd)
        self.settings = {k: _check_setting(k, v) for k, v in dict(settings or {}).items()}
        params = tuple(str(p) for p in (parameters if parameters is not None else _STUDY_KEYS))
        unknown = [p for p in params if p not in PARAMETERS]
        if unknown:
            raise InputError(f"synthetic evaluator: unknown parameter {unknown[0]!r} ({', '.join(PARAMETERS)})")
        self.parameters = params
        self.parameter_kinds = {k: "numeric" for k in params}
        opts = ([f"noise={self.noise_sd!r}"] if self.noise_sd else []) + [f"{k}={v}" for k, v in self.settings.items()]
        extra = {k: v for k, v in (("fidelity", None if self.fidelity_level == "high" else self.fidelity_level),
                                   ("cost_s", self.cpu_cost_s), ("spin_s", self.spin_s)) if v is not None}
        opts += [f"{k}={v if isinstance(v, str) else repr(v)}" for k, v in extra.items()]
        self.spec = ",".join(["synthetic"] + opts)
        self.config = {"evaluator": "synthetic", "law": 2, "noise_sd": self.noise_sd, "settings": dict(self.settings),
                       "parameters": list(params)}
        self.config.update(extra)   # only when given: campaigns of the plain law keep their hash
        self.description = ("a synthetic analytic drum law (analysis/evaluators/synthetic.py), NOT a model of the seed"
                            + (f", drum {', '.join(f'{k} = {v}' for k, v in self.settings.items())}"
                               if self.settings else ""))
        self.fidelity = {"kind": "synthetic", "preset": None, "offset_vs_reference_deg": None,
                         "statement": "The evaluator is an invented analytic law for tests and demos: the parameters it "
                                      "finds belong to that law, not to any seed."}

    def _options(self) -> dict:
        return {"fidelity": self.fidelity_level, "cost_s": self.cpu_cost_s, "spin_s": self.spin_s}

    def with_parameters(self, extra) -> "SyntheticDrumEvaluator":
        """The same law taking more parameter keys per run."""
        keys = list(self.parameters) + [str(k) for k in extra if str(k) not in self.parameters]
        return SyntheticDrumEvaluator(self.noise_sd, self.settings, keys, **self._options())

    def with_settings(self, settings: Mapping) -> "SyntheticDrumEvaluator":
        """The same law with drum settings held (merged over the present ones)."""
        return SyntheticDrumEvaluator(self.noise_sd, {**self.settings, **dict(settings)}, self.parameters,
                                      **self._options())

    def with_fidelity(self, fidelity: str, cost_s: float | None = None) -> "SyntheticDrumEvaluator":
        """The same drum and parameters at another fidelity (``high`` or ``low``), with its declared cost."""
        return SyntheticDrumEvaluator(self.noise_sd, self.settings, self.parameters, fidelity=fidelity,
                                      cost_s=cost_s, spin_s=self.spin_s)

    def angle(self, params: Mapping, settings: Mapping | None = None, fidelity: str | None = None) -> float:
        """The law of this evaluator's fidelity (or `fidelity`) without noise [deg] (settings: over the held ones)."""
        high = self._high_angle(params, settings)
        if (fidelity or self.fidelity_level) == "high":
            return high
        return high - self.bias_deg(params, settings)

    def bias_deg(self, params: Mapping, settings: Mapping | None = None) -> float:
        """The known bias high - low of the low fidelity's law at `params` [deg]."""
        p, s = self._resolved(params, settings)
        high = self._high_angle(params, settings)
        rw = p[f"pairs.seed-{s['drum.wall']}.rolling_friction"] - 0.02
        ss = p["pairs.seed-seed.static_friction"] - 0.4
        return high - _low_law(high, rw, ss)

    def _resolved(self, params, settings):
        s = {**SETTINGS, **self.settings, **{k: _check_setting(k, v) for k, v in dict(settings or {}).items()}}
        p = dict(PARAMETERS)
        for k, v in params.items():
            if k not in PARAMETERS:
                raise InputError(f"synthetic evaluator: unknown parameter {k!r} ({', '.join(PARAMETERS)})")
            v = float(v)
            if not (math.isfinite(v) and v >= 0):
                raise InputError(f"synthetic evaluator: {k}={v!r} must be a non-negative number")
            p[k] = v
        return p, s

    def _high_angle(self, params, settings=None) -> float:
        p, s = self._resolved(params, settings)
        dn = s["drum.rpm"] - 10.0
        rw = p[f"pairs.seed-{s['drum.wall']}.rolling_friction"] - 0.02
        ss = p["pairs.seed-seed.static_friction"] - 0.4
        rs = p["pairs.seed-seed.rolling_friction"] - 0.02
        return (37.0 + 0.5 * dn + 0.2 * (100.0 * s["drum.fill_ratio"] - 30.0) + WALLS[s["drum.wall"]]
                + 150.0 * (1 + 0.05 * dn) * rw + 20.0 * (1 - 0.06 * dn) * (1 + 3.0 * (s["drum.fill_ratio"] - 0.3)) * ss + 120.0 * (1 + 0.08 * dn) * rs
                - 1500.0 * rs ** 2)

    def __call__(self, params: Mapping, seed: int) -> dict:
        unknown = [k for k in params if k not in self.parameters]
        if unknown:
            raise InputError(f"synthetic evaluator: unknown parameter {unknown[0]!r} ({', '.join(self.parameters)})")
        y = self.angle(params)
        if self.spin_s:
            _spin(self.spin_s)
        if self.noise_sd:
            y += float(np.random.default_rng(int(seed)).normal(0.0, self.noise_sd))
        return {"angle_deg": y}

    def __repr__(self) -> str:
        return f"<SyntheticDrumEvaluator {self.spec}>"


def make_synthetic_evaluator(arg: str, options: dict) -> SyntheticDrumEvaluator:
    """Factory for ``make_evaluator("synthetic[,noise=SD][,drum.wall=ABS][,drum.rpm=15]")``."""
    if arg:
        raise InputError(f"--evaluator synthetic:{arg}: the synthetic evaluator takes options, not an argument")
    options = dict(options)
    noise = noise_option(options, "synthetic")
    noise = 0.0 if noise is None else noise
    extra = {k: options.pop(k) for k in ("fidelity", "cost_s", "spin_s") if k in options}
    settings = {k: v for k, v in options.items() if "." in k}
    other = [k for k in options if "." not in k]
    if other:
        raise InputError(f"--evaluator synthetic: unknown option {other[0]!r} (noise, fidelity, cost_s, spin_s, "
                         f"drum.wall, drum.rpm, drum.fill_ratio)")
    return SyntheticDrumEvaluator(noise, settings, **extra)
