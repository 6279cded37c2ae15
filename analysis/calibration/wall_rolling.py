"""The study's step 4.3.6: seed-wall rolling friction for the other walls, by single-factor sweeps.

Once the seed-seed parameters (and the seed-304 rolling friction) are fixed, the study swept
the rolling friction between seed and Q235 steel, and between seed and ABS, each in a drum with
that wall, and read off the value at which the simulated dynamic angle meets the physical one
for that wall (0.011 for Q235, 0.010 for ABS; the angles are only in its Figure 13).
`calibrate_wall_rolling` does this through any evaluator that can set the drum's wall
(``drum.wall``; the DEM, or the synthetic law of `analysis.evaluators.synthetic` for tests):

1. **Fixed parameters**: the calibrated set of a finished calibration folder
   (``calibration.json``: its chosen free parameters and constants), else the study's values
   (``data/calibrated_parameters.toml``: seed-seed static 0.31 and rolling 0.010, seed-304
   rolling 0.012), held in every run; `fixed` overrides single keys.
2. **Physical angle per wall** (`study_wall_targets`): the study's Table 2 row for the
   confectionary seed (Xinhe No. 1) with that wall at the baseline speed and fill of the
   calibration (10 r/min, 30 %, ``data/target_angle.toml``). Q235: run 11, 36.20 deg. Table 2
   has no ABS row at 10 r/min and 30 %; the row at the same speed with the nearest fill is taken
   (ABS: run 6, 10 r/min, 35 %, 35.92 deg: Table 3 finds the fill ratio not significant over
   30-35 %, p = 0.283), and the sweep then runs AT THAT ROW'S CONDITION (35 %), so simulation and
   measurement share the drum condition; a note says so. A user angle (`angles`) is taken at the
   baseline condition.
3. **Sweep** (one campaign per wall, folder ``wall-<WALL>``; resumable): `repeats` runs at each
   of `levels` (default: the study's screening levels of the seed-304 rolling friction, section
   4.3.2, 0.01..0.05: the same kind of parameter), each with its own seed (packing).
4. **Crossing**: ``linear`` (default) or ``quadratic`` least-squares fit of the angle over the
   rolling friction, the root inside the swept range where it meets the physical angle, and its
   confidence interval: the settings whose (1 - alpha) confidence band of the fitted mean
   contains the target (Fieller's interval for a line, inverse prediction, Draper & Smith,
   Applied Regression Analysis, 3rd ed., section 3.2), widened by the target's own standard
   uncertainty when given (band half-width t * sqrt(se_fit^2 + sd^2)); cut by the swept range,
   never extrapolated. ``interpolate``: the first crossing of the level means, no interval.

Results are a `WallRollingResult` (``walls.json`` in the folder), beside the study's published
values from data/.
"""
from __future__ import annotations

import math
import os
import time
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd
from scipy.optimize import brentq
from scipy.stats import t as student_t

from analysis.calibration.defaults import calibrated_response
from analysis.calibration.files import CalibrationIncomplete, load_calibration
from doe.campaign import campaign_folder, campaign_results, run_campaign, run_seed
from seedcal import data as sdata
from seedcal.errors import InputError
from seedcal.jsonio import to_jsonable
from seedcal.provenance import stamp
from seedcal.results import ResultFile, read_result, records

__all__ = ["calibrate_wall_rolling", "WallRollingResult", "WallFit", "study_wall_targets", "fixed_parameters",
           "crossing", "load_walls", "WALLS_NAME", "WALLS_DIR", "METHODS"]

WALLS_NAME = "walls.json"
WALLS_DIR = "4_walls"   # the stage's folder inside a calibration folder (CLI, report)
METHODS = ("linear", "quadratic", "interpolate")
DEFAULT_WALLS = ("Q235", "ABS")
_SEED_KEY = 4000  # stage key of the wall campaigns' seeds (analysis.calibration.workflow uses 1001..1003)


def rolling_key(wall: str) -> str:
    return f"pairs.seed-{wall}.rolling_friction"


def _baseline() -> dict:
    c = sdata.load_properties("target_angle")["conditions"]
    return {"variety": str(c["variety"]), "speed_rpm": float(c["speed_rpm"]), "wall": str(c["wall"]),
            "fill_percent": float(c["fill_percent"])}


# ------------------------------------------------------------------------------------------
# inputs
# ------------------------------------------------------------------------------------------
def study_wall_targets(walls: Sequence[str] = DEFAULT_WALLS) -> dict:
    """Physical angle per wall from the study's Table 2 (module docstring, step 2).

    Returns ``{wall: {"angle_deg", "speed_rpm", "fill_percent", "source", "note"}}``; a wall
    without a Table 2 row at the baseline speed is an `InputError` (give its angle).
    """
    base = _baseline()
    t2 = sdata.load_table("table2_external_factor_angles")
    t2 = t2[t2["variety"] == base["variety"]]
    out = {}
    for w in walls:
        rows = t2[(t2["wall"].astype(str) == str(w)) & np.isclose(t2["speed_rpm"].astype(float), base["speed_rpm"])]
        if rows.empty:
            raise InputError(f"wall {w}: the study's Table 2 has no {base['variety']} row with this wall at "
                             f"{base['speed_rpm']:g} r/min; give its physical angle (--angle {w}=DEG)")
        d = (rows["fill_percent"].astype(float) - base["fill_percent"]).abs()
        r = rows.loc[d.sort_values(kind="stable").index[0]]
        exact = math.isclose(float(r["fill_percent"]), base["fill_percent"])
        note = (f"Table 2 run {int(r['run'])}: {w} at the baseline {base['speed_rpm']:g} r/min, "
                f"{base['fill_percent']:g} %" if exact else
                f"Table 2 has no {base['variety']} row for {w} at {base['speed_rpm']:g} r/min and "
                f"{base['fill_percent']:g} %: run {int(r['run'])} at {base['speed_rpm']:g} r/min and "
                f"{float(r['fill_percent']):g} % is used (the same speed, the nearest fill; Table 3 finds the fill "
                f"ratio not significant over 30-35 %), and the sweep runs at that condition")
        out[str(w)] = {"angle_deg": float(r["angle_deg"]), "speed_rpm": float(r["speed_rpm"]),
                       "fill_percent": float(r["fill_percent"]), "source": f"Table 2 run {int(r['run'])}",
                       "note": note}
    return out


def fixed_parameters(calibration: str | os.PathLike | None = None) -> tuple[dict, str]:
    """The seed-seed (and seed-304) parameters held during the wall sweeps, and their source.

    From a finished calibration folder (its chosen parameters by configuration key, and its
    constants), else the study's calibrated set (data/calibrated_parameters.toml).
    """
    if calibration is not None:
        saved = load_calibration(calibration)
        keys = {p["name"]: p.get("key", p["name"]) for p in saved.get("parameters", [])}
        chosen = saved.get("chosen") or {}
        if not chosen:
            raise InputError(f"{calibration}: the calibration chose no parameters (its target was not reachable)")
        out = {keys.get(k, k): float(v) for k, v in chosen.items()}
        out.update({str(k): float(v) for k, v in (saved.get("constants") or {}).items()})
        return out, f"the calibration in {calibration} (calibration.json: chosen parameters and constants)"
    pairs = sdata.load_properties("calibrated_parameters")["pairs"]
    out = {"pairs.seed-304.rolling_friction": float(pairs["seed-304"]["rolling_friction"]),
           "pairs.seed-seed.static_friction": float(pairs["seed-seed"]["static_friction"]),
           "pairs.seed-seed.rolling_friction": float(pairs["seed-seed"]["rolling_friction"])}
    return out, "the study's calibrated set (data/calibrated_parameters.toml, section 4.3.4)"


def _study_rolling(wall: str):
    pairs = sdata.load_properties("calibrated_parameters").get("pairs", {})
    v = pairs.get(f"seed-{wall}", {}).get("rolling_friction")
    return None if v is None else float(v)


def check_wall_evaluator(evaluator) -> None:
    spec = getattr(evaluator, "spec", None) or type(evaluator).__name__
    if not callable(evaluator):
        raise InputError(f"evaluator must be callable, got {type(evaluator).__name__}")
    if not hasattr(evaluator, "with_settings"):
        raise InputError(f"evaluator {spec}: cannot set the drum's wall, speed or fill (a response surface over "
                         f"contact parameters knows no drum conditions); use --evaluator dem[,preset=NAME] or "
                         f"synthetic (a documented test law)")


def condition_evaluator(evaluator, settings: Mapping, keys: Sequence[str]):
    """The evaluator with drum settings held and taking `keys` per run."""
    settable = getattr(evaluator, "settable", None)
    if settable is not None:
        bad = [k for k in settings if k not in settable]
        if bad:
            raise InputError(f"evaluator {evaluator.spec}: cannot set {bad[0]!r} (it sets {', '.join(settable)})")
    ev = evaluator.with_settings(dict(settings))
    wanted = [str(p) for p in (getattr(ev, "parameters", None) or [])]
    missing = [k for k in keys if k not in wanted]
    if missing:
        if not hasattr(ev, "with_parameters"):
            raise InputError(f"evaluator {ev.spec}: does not take parameter {missing[0]!r} ({', '.join(wanted)})")
        ev = ev.with_parameters(missing)
    return ev


# ------------------------------------------------------------------------------------------
# the crossing
# ------------------------------------------------------------------------------------------
def crossing(x: Sequence[float], y: Sequence[float], target: float, method: str = "linear",
             alpha: float = 0.05, target_sd: float | None = None) -> dict:
    """Where a single-factor sweep meets `target` (module docstring, step 4).

    Parameters
    ----------
    x : settings of the runs [factor units]; y : their responses [response units]
    target : the physical response [response units]
    method : ``linear``, ``quadratic`` or ``interpolate``
    alpha : 1 - confidence level of the interval
    target_sd : standard uncertainty of the target [response units], optional

    Returns a dict: ``value`` (the crossing, or None when the sweep does not reach the target
    inside the swept range), ``ci_low``, ``ci_high`` (None where not defined; ``ci_cut`` lists
    the ends cut by the swept range), ``coefficients`` (ascending powers), ``se`` (their
    standard errors), ``residual_sd``, ``df``, ``r2``, ``reachable``, ``closest`` (the swept
    setting with the prediction nearest the target when unreachable), ``notes``.
    """

    if method not in METHODS:
        raise InputError(f"method: {method!r} is not one of {', '.join(METHODS)}")
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.ndim != 1 or x.shape != y.shape or not (np.isfinite(x).all() and np.isfinite(y).all()):
        raise InputError("crossing: x and y must be finite and of the same length")
    levels = np.unique(x)
    deg = {"linear": 1, "quadratic": 2, "interpolate": 1}[method]
    if len(levels) < deg + 1 or len(levels) < 2:
        raise InputError(f"crossing: {method} needs at least {max(deg + 1, 2)} distinct settings, got {len(levels)}")
    if not (isinstance(alpha, (int, float)) and 0 < alpha < 1):
        raise InputError(f"alpha: must be in (0, 1), got {alpha!r}")
    lo, hi = float(levels[0]), float(levels[-1])
    notes: list[str] = []
    out: dict[str, Any] = {"method": method, "target": float(target), "range": [lo, hi], "value": None,
                           "ci_low": None, "ci_high": None, "ci_cut": [], "coefficients": None, "se": None,
                           "residual_sd": None, "df": None, "r2": None, "reachable": False, "closest": None}
    if method == "interpolate":
        means = np.array([y[x == v].mean() for v in levels])
        d = means - target
        for i in range(len(levels) - 1):
            if d[i] == 0 or d[i] * d[i + 1] < 0:
                out["value"] = float(levels[i] + (levels[i + 1] - levels[i]) * d[i] / (d[i] - d[i + 1]))
                break
        if out["value"] is None and d[-1] == 0:
            out["value"] = hi
        out["reachable"] = out["value"] is not None
        if not out["reachable"]:
            out["closest"] = float(levels[int(np.argmin(np.abs(d)))])
        notes.append("interpolated between the level means: no confidence interval")
        out["notes"] = notes
        return out
    # least squares in a centred, scaled variable (well conditioned), coefficients reported in x
    c, s = 0.5 * (lo + hi), 0.5 * (hi - lo)
    z = (x - c) / s
    Z = np.vander(z, deg + 1, increasing=True)
    beta_z, *_ = np.linalg.lstsq(Z, y, rcond=None)
    resid = y - Z @ beta_z
    n, p = len(y), deg + 1
    df = n - p
    ss_res = float(resid @ resid)
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    out["df"] = df
    out["r2"] = None if ss_tot == 0 else 1.0 - ss_res / ss_tot
    cov_z = None
    if df > 0:
        s2 = ss_res / df
        out["residual_sd"] = math.sqrt(s2)
        cov_z = s2 * np.linalg.inv(Z.T @ Z)
    else:
        notes.append(f"{n} runs for {p} coefficients: no residual degrees of freedom, no confidence interval "
                     f"(replicate the levels)")
    # z -> x: y = sum b_k z^k with z = (x - c)/s; T maps z-coefficients to x-coefficients
    T = np.zeros((p, p))
    for k in range(p):  # (x - c)^k / s^k expanded
        for j in range(k + 1):
            T[j, k] = math.comb(k, j) * (-c) ** (k - j) / s ** k
    beta_x = T @ beta_z
    out["coefficients"] = [float(b) for b in beta_x]
    if cov_z is not None:
        out["se"] = [float(math.sqrt(v)) for v in np.diag(T @ cov_z @ T.T)]

    def pred(xv):
        zv = (np.atleast_1d(np.asarray(xv, dtype=float)) - c) / s
        V = np.vander(zv, p, increasing=True)
        return V @ beta_z, V

    # roots of the fitted curve = target inside [lo, hi]
    grid = np.linspace(lo, hi, 2001)
    g = pred(grid)[0] - target
    roots = []
    for i in range(len(grid) - 1):
        if g[i] == 0:
            roots.append(float(grid[i]))
        elif g[i] * g[i + 1] < 0:
            roots.append(float(brentq(lambda v: pred(v)[0][0] - target, grid[i], grid[i + 1], xtol=1e-14)))
    if g[-1] == 0:
        roots.append(hi)
    if not roots:
        out["closest"] = float(grid[int(np.argmin(np.abs(g)))])
        notes.append(f"the fitted {method} does not reach {target:g} over the swept range {lo:g}..{hi:g} "
                     f"({float(np.min(g + target)):.4g}..{float(np.max(g + target)):.4g}); closest setting "
                     f"{out['closest']:.4g}; not extrapolated")
        out["notes"] = notes
        return out
    if len(roots) > 1:
        notes.append(f"the fitted {method} meets the target {len(roots)} times in the swept range "
                     f"({', '.join(f'{r:.4g}' for r in roots)}); the one nearest the middle of the range is reported")
    x0 = min(roots, key=lambda r: abs(r - c))
    out["value"], out["reachable"] = x0, True
    if cov_z is not None:
        tq = float(student_t.ppf(1 - alpha / 2, df))
        extra = 0.0 if target_sd is None else float(target_sd) ** 2

        def h(xv):  # < 0 where the band contains the target
            yv, V = pred(xv)
            se2 = np.einsum("ij,jk,ik->i", V, cov_z, V)
            return np.abs(yv - target) - tq * np.sqrt(se2 + extra)

        ends = []
        for direction, edge in ((-1, lo), (1, hi)):
            # walk out from the crossing (h < 0 there) to the first setting outside the band
            side = grid[grid < x0][::-1] if direction < 0 else grid[grid > x0]
            pts = np.concatenate([[x0], side])
            hv = h(pts)
            found = None
            for i in range(1, len(pts)):
                if hv[i] > 0:
                    a, b = sorted((pts[i - 1], pts[i]))
                    found = float(brentq(lambda v: h(v)[0], a, b, xtol=1e-14))
                    break
            if found is None:
                out["ci_cut"].append("low" if direction < 0 else "high")
                found = edge
            ends.append(found)
        out["ci_low"], out["ci_high"] = ends
        if out["ci_cut"]:
            notes.append(f"the {100 * (1 - alpha):g} % interval reaches the end of the swept range "
                         f"({' and '.join(out['ci_cut'])}): cut there, not extrapolated")
        if target_sd is not None:
            notes.append(f"interval widened by the target's standard uncertainty {target_sd:g}")
    out["notes"] = notes
    return out


# ------------------------------------------------------------------------------------------
# results
# ------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class WallFit:
    """One wall's sweep and crossing.

    Attributes
    ----------
    wall : str
    key : str
        The swept configuration key (``pairs.seed-Q235.rolling_friction``).
    condition : dict
        Drum settings of the sweep (``drum.wall``, ``drum.rpm`` [r/min], ``drum.fill_ratio`` [-]).
    target : dict
        angle_deg [deg], source (Table 2 run, or "given"), note, target_sd [deg] or None.
    runs : DataFrame
        run, seed, rolling_friction [-], angle_deg [deg] (and ``slipping`` from the DEM).
    crossing : dict
        `crossing`'s result.
    study_value : float or None
        The study's published result for this wall [-] (data/calibrated_parameters.toml).
    predicted_at_study : float or None
        The fitted curve at the study's value [deg] (inside the swept range only).
    campaign : dict
        folder, runs, evaluated now, resumed.
    notes : tuple of str
    """

    wall: str
    key: str
    condition: dict
    target: dict
    runs: pd.DataFrame
    crossing: dict
    study_value: float | None
    predicted_at_study: float | None
    campaign: dict
    notes: tuple = ()

    @property
    def rolling_friction(self) -> float | None:
        return self.crossing["value"]

    def to_dict(self) -> dict:
        return to_jsonable({"wall": self.wall, "key": self.key, "condition": self.condition, "target": self.target,
                            "rolling_friction": self.crossing["value"], "crossing": self.crossing,
                            "study_value": self.study_value, "predicted_at_study": self.predicted_at_study,
                            "campaign": self.campaign,
                            "runs": records(self.runs),
                            "notes": list(self.notes)})


@dataclass(frozen=True, eq=False)
class WallRollingResult(ResultFile):
    """Result of `calibrate_wall_rolling`: one `WallFit` per wall.

    Attributes
    ----------
    directory : str
    evaluator : dict
        spec, description.
    fixed : dict
        Parameters held in every run {configuration key: value} [-].
    fixed_source : str
    method : str
    alpha : float
    walls : tuple of WallFit
    wall_s : float [s]
    notes : tuple of str
    provenance : dict
    """

    directory: str
    evaluator: dict
    fixed: dict
    fixed_source: str
    method: str
    alpha: float
    walls: tuple
    wall_s: float
    notes: tuple = ()
    provenance: dict = field(default_factory=dict)

    FILE_NAME = WALLS_NAME

    def __getitem__(self, wall: str) -> WallFit:
        for w in self.walls:
            if w.wall == wall:
                return w
        raise KeyError(wall)

    def to_frame(self, table: str = "walls") -> pd.DataFrame:
        """``walls``: one row per wall (rolling friction found, its interval, the study's value,
        the target and its source); ``runs``: every run of every sweep."""
        if table == "walls":
            rows = []
            for w in self.walls:
                c = w.crossing
                rows.append({"wall": w.wall, "rpm": w.condition.get("drum.rpm"),
                             "fill_ratio": w.condition.get("drum.fill_ratio"), "target_deg": w.target["angle_deg"],
                             "target_source": w.target["source"], "runs": len(w.runs),
                             "rolling_friction": c["value"], "ci_low": c["ci_low"], "ci_high": c["ci_high"],
                             "slope_deg": c["coefficients"][1] if c["coefficients"] else None,
                             "r2": c["r2"], "study_value": w.study_value,
                             "predicted_at_study_deg": w.predicted_at_study})
            return pd.DataFrame(rows).astype(object)
        if table == "runs":
            return pd.concat([w.runs.assign(wall=w.wall) for w in self.walls], ignore_index=True)
        raise InputError(f"to_frame: unknown table {table!r} (walls, runs)")

    def to_dict(self) -> dict:
        return to_jsonable({"directory": self.directory, "evaluator": self.evaluator, "fixed": self.fixed,
                            "fixed_source": self.fixed_source, "method": self.method, "alpha": self.alpha,
                            "walls": [w.to_dict() for w in self.walls], "wall_s": self.wall_s,
                            "notes": list(self.notes), "provenance": self.provenance})

    def summary(self) -> str:
        lines = [f"Wall rolling friction (the study's step 4.3.6) in {self.directory}",
                 f"  evaluator: {self.evaluator['spec']} ({self.evaluator.get('description') or 'no description'})",
                 f"  held in every run ({self.fixed_source}): "
                 + ", ".join(f"{k} = {v:g}" for k, v in self.fixed.items()),
                 f"  crossing: {self.method} fit of the angle over the rolling friction, "
                 f"{100 * (1 - self.alpha):g} % interval"]
        for w in self.walls:
            c = w.crossing
            found = ("not reached in the swept range" + (f" (closest {c['closest']:.4g})" if c.get("closest") else "")
                     if c["value"] is None else f"{c['value']:.4g}" + (
                         f" [{c['ci_low']:.4g}, {c['ci_high']:.4g}]" if c["ci_low"] is not None else ""))
            lines.append(f"  {w.wall}: target {w.target['angle_deg']:g} deg ({w.target['source']}) at "
                         f"{w.condition.get('drum.rpm')} r/min, fill {w.condition.get('drum.fill_ratio')}; "
                         f"{len(w.runs)} runs; rolling friction {found}; the study: "
                         + ("n/a" if w.study_value is None else f"{w.study_value:g}")
                         + ("" if w.predicted_at_study is None else
                            f" (the fit predicts {w.predicted_at_study:.4g} deg there)"))
            lines += [f"    note: {n}" for n in w.notes]
        lines += [f"note: {n}" for n in self.notes]
        lines.append(f"({self.wall_s:.3g} s)")
        return "\n".join(lines)

    def _repr_html_(self) -> str:
        import html
        return f"<pre>{html.escape(self.summary())}</pre>{self.to_frame().to_html(index=False)}"


# ------------------------------------------------------------------------------------------
# the stage
# ------------------------------------------------------------------------------------------
def _numbers(values, what: str, positive: bool = False) -> list[float]:
    out = []
    for v in values:
        try:
            f = float(v)
        except (TypeError, ValueError):
            raise InputError(f"{what}: {v!r} is not a number") from None
        if not math.isfinite(f) or f < 0 or (positive and f == 0):
            raise InputError(f"{what}: {v!r} must be a finite {'positive' if positive else 'non-negative'} number")
        out.append(f)
    return out


def calibrate_wall_rolling(directory: str | os.PathLike, evaluator, *, walls: Sequence[str] = DEFAULT_WALLS,
                           angles: Mapping[str, float] | None = None,
                           target_sd: float | Mapping[str, float] | None = None,
                           levels: Sequence[float] | None = None, repeats: int = 1,
                           calibration: str | os.PathLike | None = None, fixed: Mapping[str, float] | None = None,
                           method: str = "linear", alpha: float = 0.05, workers: int = 1, seed: int = 0,
                           progress=None, write: bool = True, response: str | None = None) -> WallRollingResult:
    """Run (or resume) the wall rolling-friction sweeps of section 4.3.6 (module docstring).

    Parameters
    ----------
    directory : path
        Stage folder (created if missing; its parent must exist); one campaign per wall in
        ``wall-<WALL>``, the result in ``walls.json``.
    evaluator : callable
        An evaluator with ``with_settings`` (``dem``, ``synthetic``); a response surface is an
        `InputError`.
    walls : sequence of str
        Wall materials (default Q235 and ABS, the study's).
    angles : {wall: deg}, optional
        Physical angles [deg] measured at the baseline condition; default Table 2 (step 2).
    target_sd : float or {wall: float}, optional
        Standard uncertainty of each physical angle [deg] (Table 2 gives none).
    levels : sequence of float, optional
        Rolling-friction levels swept [-]; default the study's screening levels 0.01..0.05.
    repeats : int
        Runs (packings) per level (>= 1).
    calibration : path, optional
        A finished calibration folder whose chosen parameters are held (step 1).
    fixed : {key: value}, optional
        Further parameters held in every run, over those of step 1 [-].
    method : {"linear", "quadratic", "interpolate"}
    alpha : float
        1 - confidence level.
    workers : int
        Local worker processes per campaign.
    seed : int
        Stage seed; each wall's campaign derives its own from it and the wall's name.
    progress : callable, optional
        ``progress(wall) -> progress(finished, failed)``.
    write : bool
        Write ``walls.json``.
    response : str, optional
        The simulated response matched to the physical angles; default as the main calibration
        (`analysis.calibration.defaults.calibrated_response`: the DEM's steady mean). The runs'
        ``angle_deg`` column holds it.
    """
    t0 = time.perf_counter()
    check_wall_evaluator(evaluator)
    response = calibrated_response(evaluator, response)
    if isinstance(walls, str):
        walls = [walls]
    walls = [str(w).strip() for w in walls]
    if not walls or any(not w for w in walls) or len(set(walls)) != len(walls):
        raise InputError(f"walls: give distinct wall materials, got {walls!r}")
    if method not in METHODS:
        raise InputError(f"method: {method!r} is not one of {', '.join(METHODS)}")
    if isinstance(repeats, bool) or not isinstance(repeats, (int, np.integer)) or repeats < 1:
        raise InputError(f"repeats: must be a positive integer, got {repeats!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"seed: must be a non-negative integer, got {seed!r}")
    if levels is None:
        levels = sdata.load_properties("single_factor_levels")["factors"]["E"]["levels"]
        levels_source = "the study's screening levels of the seed-304 rolling friction (section 4.3.2)"
    else:
        levels_source = "given"
    levels = sorted(set(_numbers(levels, "levels")))
    if len(levels) < 2:
        raise InputError(f"levels: at least two distinct rolling-friction levels are needed, got {levels}")
    angles = dict(angles or {})
    unknown = [w for w in angles if w not in walls]
    if unknown:
        raise InputError(f"--angle {unknown[0]}: not one of the walls swept ({', '.join(walls)})")
    for w, a in angles.items():
        angles[w] = _numbers([a], f"--angle {w}", positive=True)[0]
    if isinstance(target_sd, Mapping):
        sds = {w: _numbers([v], f"target_sd {w}", positive=True)[0] for w, v in target_sd.items()}
        bad = [w for w in sds if w not in walls]
        if bad:
            raise InputError(f"target_sd {bad[0]}: not one of the walls swept ({', '.join(walls)})")
    elif target_sd is not None:
        sds = {w: _numbers([target_sd], "target_sd", positive=True)[0] for w in walls}
    else:
        sds = {}
    base = _baseline()
    study_targets = study_wall_targets([w for w in walls if w not in angles]) if len(angles) < len(walls) else {}
    held, held_source = fixed_parameters(calibration)
    if fixed:
        held.update({str(k): _numbers([v], f"--fix {k}")[0] for k, v in fixed.items()})
        held_source += "; with given values"
    swept_keys = {rolling_key(w) for w in walls}
    clash = sorted(swept_keys & set(held))
    for k in clash:  # a wall's own rolling friction is what is swept, not held
        held.pop(k)
    notes = [f"levels: {levels_source}"]
    if calibration is not None:  # parameters calibrated on one model, swept on another: say so
        cal_spec = (load_calibration(calibration).get("evaluator") or {}).get("spec")
        spec_here = str(getattr(evaluator, "spec", None) or type(evaluator).__name__)
        if cal_spec and cal_spec != spec_here:
            notes.append(f"the held parameters were calibrated with evaluator {cal_spec}, the sweeps run on "
                         f"{spec_here}: parameters belong to the model that produced them")
    if clash:
        notes.append(f"not held, swept: {', '.join(clash)}")

    directory = campaign_folder(directory)   # created if missing; its parent must exist

    fits = []
    for w in walls:
        if w in angles:
            tgt = {"angle_deg": angles[w], "source": "given", "speed_rpm": base["speed_rpm"],
                   "fill_percent": base["fill_percent"],
                   "note": f"given, at the baseline {base['speed_rpm']:g} r/min, {base['fill_percent']:g} %"}
        else:
            tgt = dict(study_targets[w])
        tgt["target_sd"] = sds.get(w)
        condition = {"drum.wall": w, "drum.rpm": tgt["speed_rpm"], "drum.fill_ratio": tgt["fill_percent"] / 100.0}
        key = rolling_key(w)
        ev = condition_evaluator(evaluator, condition, [key] + list(held))
        params = [str(p) for p in ev.parameters]
        missing = [p for p in params if p != key and p not in held]
        if missing:
            raise InputError(f"evaluator {ev.spec}: needs parameter {missing[0]!r}, which is neither swept nor held "
                             f"(--fix {missing[0]}=VALUE)")
        x = np.repeat(levels, repeats)
        plan = pd.DataFrame({"run": np.arange(1, len(x) + 1), key: x,
                             **{k: [v] * len(x) for k, v in held.items() if k in params}})
        wdir = directory / f"wall-{w}"
        res = run_campaign(plan, wdir, ev, workers=workers,
                           seed=run_seed(seed, _SEED_KEY + zlib.crc32(w.encode("utf-8")) % 100000),
                           retry_failed=True, progress=progress(w) if callable(progress) else None,
                           plan_source=f"walls:{w}")
        if res.status.failed or not res.status.complete:
            bad = [r for r in res.status.runs if r["status"] == "failed"]
            raise CalibrationIncomplete(f"wall {w}: {res.status.failed} of {res.status.n_runs} runs failed"
                                        + (f" (run {bad[0]['run']}: {bad[0]['error']})" if bad else "")
                                        + f"; see `seedcal status {wdir}`; rerun to retry them")
        frame = campaign_results(wdir).frame
        seeds = {r["run"]: r["seed"] for r in res.status.runs}
        if response not in frame.columns:
            raise InputError(f"wall {w}: the evaluator returned no response {response!r}")
        runs = pd.DataFrame({"run": frame["run"].astype(int), "seed": [seeds[int(r)] for r in frame["run"]],
                             "rolling_friction": frame[key].astype(float), "angle_deg": frame[response].astype(float)})
        wnotes = [tgt["note"]] + ([f"simulated angle: {response}"] if response != "angle_deg" else [])
        if "slipping" in frame.columns:
            runs["slipping"] = frame["slipping"].astype(float)
            n = int((runs["slipping"] > 0.5).sum())
            if n:
                wnotes.append(f"{n} of {len(runs)} runs SLIPPED (the bed slid on the wall as a block; their angle is "
                              f"a wall-friction angle, not a dynamic angle of repose)")
        c = crossing(runs["rolling_friction"], runs["angle_deg"], tgt["angle_deg"], method=method, alpha=alpha,
                     target_sd=sds.get(w))
        wnotes += c["notes"]
        sv = _study_rolling(w)
        pred = None
        if sv is not None and c["coefficients"] is not None and levels[0] <= sv <= levels[-1]:
            pred = float(np.polyval(c["coefficients"][::-1], sv))
        fits.append(WallFit(wall=w, key=key, condition=condition, target=tgt, runs=runs, crossing=c,
                            study_value=sv, predicted_at_study=pred,
                            campaign={"folder": str(wdir), "runs": res.status.n_runs, "evaluated": res.evaluated,
                                      "resumed": res.resumed, "wall_s": res.wall_s},
                            notes=tuple(wnotes)))
    spec = str(getattr(evaluator, "spec", None) or type(evaluator).__name__)
    config = {"evaluator": spec, "walls": walls, "levels": levels, "repeats": int(repeats), "fixed": held,
              "method": method, "alpha": alpha, "angles": {f.wall: f.target["angle_deg"] for f in fits}}
    result = WallRollingResult(directory=str(directory),
                               evaluator={"spec": spec, "description": getattr(evaluator, "description", None)},
                               fixed=held, fixed_source=held_source, method=method, alpha=float(alpha),
                               walls=tuple(fits), wall_s=time.perf_counter() - t0, notes=tuple(notes),
                               provenance=stamp(config, seed))
    if write:
        result.write()
    return result


def load_walls(directory: str | os.PathLike) -> dict | None:
    """The ``walls.json`` in `directory` as a dict, or None when there is none."""
    p = Path(directory) / WALLS_NAME
    return read_result(p, "wall rolling-friction result") if p.is_file() else None
