"""Joint calibration over several drum conditions: pin down what one angle cannot.

One measured angle at one drum condition fixes one combination of the contact parameters: the
settings that meet it form a curve (two free parameters) or a surface (three), which is why the
study had to fix the seed-seed rolling friction (Equation 3). Angles measured at several
conditions (speed, wall, fill: the study's Table 2) respond to the parameters with different
sensitivities, and together they can determine all of them. `calibrate_joint`:

1. **Conditions** (`load_conditions`): the study's Table 2 rows for the calibrated seed
   (confectionary, Xinhe No. 1: 11 rows of speed, wall, fill and the mean of five repeats), or a
   CSV with columns ``speed_rpm``, ``wall``, ``fill_percent``, ``angle_deg`` and optionally
   ``angle_sd_deg`` (the standard uncertainty of the angle [deg]), ``label``, and any further
   drum setting as a column named by its configuration key (``drum.periodic``). Each condition
   becomes drum settings the evaluator holds (``drum.rpm``, ``drum.wall``, ``drum.fill_ratio``);
   an evaluator that cannot set one is an `InputError`.
2. **Design** (one campaign per condition, ``condition-NN``, resumable): Box-Behnken over the
   free parameters' ranges (3..7 of them; a face-centred central composite for 2), the same
   design run at every condition.
3. **Fit**: one full quadratic per condition (`analysis.stats.rsm.fit_response_surface`).
4. **Joint inversion**: weighted least squares over the free parameters inside their ranges,
   sum_k ((yhat_k(x) - y_k) / s_k)^2, s_k the condition's measured SD where given (else 1, and
   the residual scatter estimates the common SD); multi-start bounded trust-region
   (`scipy.optimize.least_squares`). Where there are no more conditions than free parameters,
   the exact intersection of the level sets is also computed by `analysis.stats.inversion.invert`
   (its joint inversion), with its identifiability verdict.
5. **Identifiability**: the singular values of the weighted Jacobian of the residuals at the
   estimate in coded units (rank = the number of parameter combinations the conditions
   determine); the covariance s^2 (J^T W J)^-1 and confidence intervals when it has full rank;
   each condition inverted alone (`invert`) to show the curve or surface it leaves.

The surfaces are taken as exact in step 4 (their own prediction error is not propagated):
with a DEM evaluator, replicate or refine the design where that matters.
"""
from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import pandas as pd
from scipy.optimize import least_squares
from scipy.stats import norm, qmc
from scipy.stats import t as student_t

from analysis.calibration.defaults import calibrated_response
from analysis.calibration.files import CalibrationIncomplete
from analysis.stats.inversion import invert
from analysis.parameters import FreeParameter, split_fixed
from analysis.stats.rsm import fit_response_surface
from analysis.study import study_parameters
from analysis.stats.surface import CompiledSurface
from analysis.calibration.wall_rolling import check_wall_evaluator, condition_evaluator, rolling_key
from doe.box_behnken import box_behnken
from doe.campaign import campaign_folder, campaign_results, run_campaign, run_seed
from doe.central_composite import central_composite
from doe.factors import Factor
from seedcal import data as sdata
from seedcal.errors import InputError
from seedcal.jsonio import to_jsonable
from seedcal.provenance import stamp
from seedcal.results import ResultFile, read_result, records

__all__ = ["load_conditions", "calibrate_joint", "JointCalibrationResult", "joint_parameters", "load_joint", "JOINT_NAME", "JOINT_DIR"]

JOINT_NAME = "joint.json"
JOINT_DIR = "5_joint"   # the stage's folder inside a calibration folder (CLI, report)
_SEED_KEY = 5000            # stage key of the condition campaigns' seeds
_RANK_TOL = 1e-6            # singular value / largest below this: a direction the data do not see
_COLUMNS = {"speed_rpm": "drum.rpm", "wall": "drum.wall", "fill_percent": "drum.fill_ratio"}
_OPTIONAL = ("angle_sd_deg", "label", "run", "variety", "source")


# ------------------------------------------------------------------------------------------
# conditions
# ------------------------------------------------------------------------------------------
def load_conditions(source: str | os.PathLike | pd.DataFrame = "table2") -> tuple[pd.DataFrame, list]:
    """Drum conditions and their measured angles (module docstring, step 1).

    Returns ``(frame, notes)``: one row per condition with ``label``, the drum settings by
    configuration key (``drum.rpm`` [r/min], ``drum.wall``, ``drum.fill_ratio`` [-], ...),
    ``angle_deg`` [deg], ``angle_sd_deg`` [deg] or absent, ``source``.
    """
    notes = []
    if isinstance(source, str) and source == "table2":
        t2 = sdata.load_table("table2_external_factor_angles")
        variety = str(sdata.load_properties("target_angle")["conditions"]["variety"])
        t2 = t2[t2["variety"] == variety]
        frame = t2.assign(source=[f"Table 2 run {int(r)}" for r in t2["run"]])
        where = "data/table2_external_factor_angles.csv"
        notes.append(f"conditions: the study's Table 2, the {len(frame)} rows of the {variety} seed (the oil seed, "
                     f"a comparison sample, left out); each angle the mean of five repeats, SD not published: equal "
                     f"weights")
    elif isinstance(source, pd.DataFrame):
        frame, where = source.copy(), "conditions"
    else:
        where = str(source)
        p = Path(source)
        if not p.is_file():
            raise InputError(f"--conditions {where}: no such file (give table2 or a CSV)")
        try:
            frame = pd.read_csv(p, comment="#")
        except pd.errors.EmptyDataError:
            raise InputError(f"--conditions {where}: the file is empty") from None
        except (OSError, UnicodeDecodeError, pd.errors.ParserError) as exc:
            raise InputError(f"--conditions {where}: not a CSV file ({' '.join(str(exc).split())[:120]})") from None
        frame = frame.assign(source=[f"{where} row {i + 1}" for i in range(len(frame))]) \
            if "source" not in frame.columns else frame
    frame.columns = [str(c).strip() for c in frame.columns]
    if len(frame) == 0:
        raise InputError(f"--conditions {where}: no conditions (the table has no rows)")
    if "angle_deg" not in frame.columns:
        raise InputError(f"--conditions {where}: no column 'angle_deg' (the measured angle [deg])")
    unknown = [c for c in frame.columns if c not in _COLUMNS and c != "angle_deg" and c not in _OPTIONAL
               and "." not in c]
    if unknown:
        raise InputError(f"--conditions {where}: column {unknown[0]!r} is not a condition column (speed_rpm, wall, "
                         f"fill_percent, a configuration key such as drum.periodic) nor angle_deg, angle_sd_deg, "
                         f"label")
    settings = [c for c in frame.columns if c in _COLUMNS or "." in c]
    if not settings:
        raise InputError(f"--conditions {where}: no condition column (speed_rpm, wall, fill_percent or drum.KEY)")
    rows = []
    for i, r in enumerate(frame.to_dict(orient="records")):
        out = {"label": None}
        for c in settings:
            v = r[c]
            if not isinstance(v, str) and pd.isna(v):
                raise InputError(f"--conditions {where}, row {i + 1}, column {c!r}: value missing")
            if c == "wall":
                out["drum.wall"] = str(v).strip()
            elif c in ("speed_rpm", "fill_percent"):
                f = _finite(v, where, i, c)
                if f <= 0 or (c == "fill_percent" and f >= 100):
                    raise InputError(f"--conditions {where}, row {i + 1}, column {c!r}: {v!r} out of range "
                                     f"({'> 0' if c == 'speed_rpm' else 'between 0 and 100 %'})")
                out[_COLUMNS[c]] = f if c == "speed_rpm" else f / 100.0
            else:
                out[c] = v
        out["angle_deg"] = _finite(r["angle_deg"], where, i, "angle_deg")
        if "angle_sd_deg" in frame.columns:
            sd = r["angle_sd_deg"]
            if not (isinstance(sd, str) or not pd.isna(sd)):
                raise InputError(f"--conditions {where}, row {i + 1}, column 'angle_sd_deg': value missing "
                                 f"(give every SD or none)")
            sd = _finite(sd, where, i, "angle_sd_deg")
            if sd <= 0:
                raise InputError(f"--conditions {where}, row {i + 1}, column 'angle_sd_deg': must be positive")
            out["angle_sd_deg"] = sd
        out["source"] = str(r.get("source") or f"{where} row {i + 1}")
        lab = r.get("label")
        out["label"] = str(lab) if lab is not None and not (not isinstance(lab, str) and pd.isna(lab)) else \
            ", ".join(f"{k.split('.')[-1]} {v:g}" if isinstance(v, float) else f"{k.split('.')[-1]} {v}"
                      for k, v in out.items() if k not in ("label", "angle_deg", "angle_sd_deg", "source"))
        rows.append(out)
    cond = pd.DataFrame(rows)
    keys = [c for c in cond.columns if c not in ("label", "angle_deg", "angle_sd_deg", "source")]
    dup = cond.duplicated(subset=keys)
    if dup.any():
        i = int(np.flatnonzero(dup.to_numpy())[0])
        raise InputError(f"--conditions {where}, row {i + 1}: the same condition as an earlier row (average "
                         f"repeated measurements into one row with its SD)")
    return cond, notes


def _finite(v, where, i, col) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError):
        f = math.nan
    if not math.isfinite(f):
        raise InputError(f"--conditions {where}, row {i + 1}, column {col!r}: {v!r} is not a finite number")
    return f


def _settings_of(row: Mapping) -> dict:
    return {k: (v.item() if hasattr(v, "item") else v) for k, v in row.items()
            if k not in ("label", "angle_deg", "angle_sd_deg", "source") and not (
                not isinstance(v, str) and pd.isna(v))}


def joint_parameters():
    """The study's E, F, G over Table 8's ranges (its design box), all free."""
    t8 = sdata.load_table("table8_bbd_factor_levels").set_index("factor")
    out = []
    for p in study_parameters():
        lv = tuple(float(t8.loc[p.name, c]) for c in ("level_minus1", "level_0", "level_plus1"))
        out.append(FreeParameter(name=p.name, key=p.key, description=p.description, levels=lv, baseline=lv[1]))
    return tuple(out)


# ------------------------------------------------------------------------------------------
# result
# ------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class JointCalibrationResult(ResultFile):
    """Result of `calibrate_joint`.

    Attributes
    ----------
    directory : str
    evaluator : dict
        spec, description.
    parameters : tuple of FreeParameter
    free : tuple of str
        The parameters estimated (the others fixed).
    fixed : dict
        Free parameters held at a value [-]; constants : dict, other keys held in every run.
    conditions : DataFrame
        The conditions (`load_conditions`).
    design_name : str
    design : DataFrame
        The design (the same at every condition), natural units.
    fits : tuple
        One `ResponseSurfaceFit` per condition.
    estimate : dict
        {free parameter: value} [-], the weighted least-squares joint estimate.
    ci : dict
        {free parameter: (low, high)}, (1 - alpha) confidence interval; empty when not identifiable.
    covariance : ndarray or None
    residuals : DataFrame
        Per condition: label, measured, predicted at the estimate, residual [deg], weight SD,
        standardized residual, and that condition's own inversion (reachable, identifiable,
        ranges of its solution set).
    chi2 : float
        sum of squared weighted residuals; dof : int, conditions minus free parameters.
    weighted : bool
        True when every condition has its measured SD.
    singular_values : tuple
        Of the weighted Jacobian in coded units, largest first.
    rank : int
    identifiable : bool
    identifiability : str
    intersection : InversionResult or None
        `invert`'s joint inversion (conditions <= free parameters only).
    per_condition : tuple of dict
    wall_s : float [s]
    notes : tuple
    provenance : dict
    """

    directory: str
    evaluator: dict
    parameters: tuple
    free: tuple
    fixed: dict
    constants: dict
    conditions: pd.DataFrame
    design_name: str
    design: pd.DataFrame
    fits: tuple
    estimate: dict
    ci: dict
    covariance: Any
    residuals: pd.DataFrame
    chi2: float
    dof: int
    weighted: bool
    singular_values: tuple
    rank: int
    identifiable: bool
    identifiability: str
    intersection: Any
    per_condition: tuple
    alpha: float
    wall_s: float
    notes: tuple = ()
    provenance: dict = field(default_factory=dict)

    FILE_NAME = JOINT_NAME

    def to_frame(self, table: str = "estimate") -> pd.DataFrame:
        """``estimate`` (one row per free parameter), ``residuals``, ``conditions``, ``design``."""
        if table == "estimate":
            rows = []
            for i, n in enumerate(self.free):
                lo, hi = self.ci.get(n, (None, None))
                se = None if self.covariance is None else float(math.sqrt(self.covariance[i][i]))
                p = next(p for p in self.parameters if p.name == n)
                rows.append({"parameter": n, "key": p.key, "estimate": self.estimate[n], "se": se, "ci_low": lo,
                             "ci_high": hi, "range_low": p.levels[0], "range_high": p.levels[-1]})
            return pd.DataFrame(rows).astype(object)
        if table in ("residuals", "conditions", "design"):
            return getattr(self, table).copy()
        raise InputError(f"to_frame: unknown table {table!r} (estimate, residuals, conditions, design)")

    def to_dict(self) -> dict:
        return to_jsonable({
            "directory": self.directory, "evaluator": self.evaluator,
            "parameters": [p.to_dict() for p in self.parameters], "free": list(self.free), "fixed": self.fixed,
            "constants": self.constants, "conditions": records(self.conditions), "design_name": self.design_name,
            "design": records(self.design), "estimate": self.estimate,
            "ci": {k: list(v) for k, v in self.ci.items()},
            "covariance": None if self.covariance is None else np.asarray(self.covariance).tolist(),
            "residuals": records(self.residuals), "chi2": self.chi2, "dof": self.dof, "weighted": self.weighted,
            "singular_values": list(self.singular_values), "rank": self.rank, "identifiable": self.identifiable,
            "identifiability": self.identifiability,
            "intersection": None if self.intersection is None else self.intersection.to_dict(),
            "fits": [{"condition": lab, "coefficients": f.to_dict()["coefficients"],
                      "fit": f.to_dict()["fit"]} for lab, f in zip(self.conditions["label"], self.fits)],
            "alpha": self.alpha, "wall_s": self.wall_s, "notes": list(self.notes), "provenance": self.provenance})

    def summary(self) -> str:
        lines = [f"Joint calibration over {len(self.conditions)} drum conditions in {self.directory}",
                 f"  evaluator: {self.evaluator['spec']} ({self.evaluator.get('description') or 'no description'})",
                 f"  design: {self.design_name}, {len(self.design)} runs at each condition; free: "
                 f"{', '.join(self.free)}; fixed: {', '.join(f'{k} = {v:g}' for k, v in self.fixed.items()) or 'none'}"]
        lines.append(f"  weighted least squares ({'by the measured SDs' if self.weighted else 'equal weights'}): "
                     f"chi2 {self.chi2:.4g} on {self.dof} df")
        for row in self.to_frame().itertuples():
            ci = "" if row.ci_low is None else f" [{row.ci_low:.4g}, {row.ci_high:.4g}]"
            lines.append(f"  {row.parameter} ({row.key}) = {row.estimate:.5g}{ci}")
        lines.append(f"  identifiability: {self.identifiability}")
        lines.append("  per condition (measured, predicted at the estimate, residual; alone):")
        for r in self.residuals.itertuples():
            lines.append(f"    {r.label}: {r.measured:.4g} {r.predicted:.4g} {r.residual:+.3g} deg; alone: "
                         f"{r.alone}")
        lines += [f"note: {n}" for n in self.notes]
        lines.append(f"({self.wall_s:.3g} s)")
        return "\n".join(lines)

    def _repr_html_(self) -> str:
        import html
        return (f"<pre>{html.escape(self.summary())}</pre>{self.to_frame().to_html(index=False)}"
                f"{self.residuals.to_html(index=False)}")



# ------------------------------------------------------------------------------------------
# the stage
# ------------------------------------------------------------------------------------------
def calibrate_joint(directory: str | os.PathLike, evaluator, conditions="table2", *,
                    parameters=None, fixed: Mapping[str, float] | None = None, design: str = "auto",
                    alpha: float = 0.05, n_starts: int = 16, workers: int = 1, seed: int = 0,
                    progress=None, write: bool = True, response: str | None = None) -> JointCalibrationResult:
    """Run (or resume) the joint calibration over drum conditions (module docstring).

    Parameters
    ----------
    directory : path
        Stage folder (created if missing; its parent must exist): one campaign per condition
        (``condition-NN``), the result in ``joint.json``.
    evaluator : callable
        An evaluator with ``with_settings`` (``dem``, ``synthetic``).
    conditions : "table2", path or DataFrame
        `load_conditions`.
    parameters : sequence of FreeParameter, optional
        Free parameters and their ranges (lowest to highest level) [-]; default the study's
        E, F, G over Table 8's ranges, G free (the point of a joint calibration).
    fixed : {name or key: value}, optional
        Free parameters held at a value (not estimated), and other keys held in every run;
        the wall rolling friction of walls other than 304 defaults to the study's 4.3.6 values.
    design : {"auto", "box_behnken", "central_composite"}
        auto: Box-Behnken for 3..7 free parameters, face-centred CCD otherwise.
    alpha : float
        1 - confidence level.
    n_starts : int
        Starting points of the least-squares search.
    workers, seed, progress :
        As `analysis.calibration.workflow.calibrate` (progress: ``progress(label) -> callable``).
    response : str, optional
        The simulated response fitted per condition; default as the main calibration
        (`analysis.calibration.defaults.calibrated_response`: the DEM's steady mean), held in the
        fits' ``angle_deg`` column.
    """


    t0 = time.perf_counter()
    check_wall_evaluator(evaluator)
    response = calibrated_response(evaluator, response)
    cond, notes = load_conditions(conditions)
    if response != "angle_deg":
        notes.append(f"simulated angle: {response}")
    parameters = tuple(parameters) if parameters is not None else joint_parameters()
    if not parameters or not all(isinstance(p, FreeParameter) for p in parameters):
        raise InputError("parameters: give FreeParameter objects (at least two)")
    if design not in ("auto", "box_behnken", "central_composite"):
        raise InputError(f"design: {design!r} is not auto, box_behnken or central_composite")
    if not (isinstance(alpha, (int, float)) and 0 < alpha < 1):
        raise InputError(f"alpha: must be in (0, 1), got {alpha!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"seed: must be a non-negative integer, got {seed!r}")
    at_inversion, constants = split_fixed(dict(fixed or {}), parameters)
    free = tuple(p.name for p in parameters if p.name not in at_inversion)
    if len(free) < 2 and len(parameters) < 2:
        raise InputError("parameters: a joint calibration needs at least two parameters in the design")
    # walls other than those of the free parameters: their rolling friction at the study's 4.3.6 values
    keys = {p.key for p in parameters}
    pairs = sdata.load_properties("calibrated_parameters").get("pairs", {})
    defaulted = []
    for w in sorted(set(cond["drum.wall"].astype(str)) if "drum.wall" in cond.columns else []):
        k = rolling_key(w)
        if k not in keys and k not in constants and "rolling_friction" in pairs.get(f"seed-{w}", {}):
            constants[k] = float(pairs[f"seed-{w}"]["rolling_friction"])
            defaulted.append(f"{k} = {constants[k]:g}")
    if defaulted:
        notes.append("held at the study's values (data/calibrated_parameters.toml, 4.3.6 for Q235/ABS): "
                     + ", ".join(defaulted))
    n_par = len(parameters)
    name = design if design != "auto" else ("box_behnken" if 3 <= n_par <= 7 else "central_composite")
    if name == "box_behnken" and not 3 <= n_par <= 7:
        raise InputError(f"design box_behnken needs 3 to 7 parameters, got {n_par}; use central_composite")
    dfactors = [Factor(p.name, p.levels[0], p.levels[-1], units=p.units) for p in parameters]
    plan = box_behnken(dfactors) if name == "box_behnken" else central_composite(dfactors, alpha="face")
    directory = campaign_folder(directory)   # created if missing; its parent must exist

    # build every condition's evaluator first: a condition it cannot set fails before any run
    evs = [condition_evaluator(evaluator, _settings_of(row), [p.key for p in parameters] + list(constants))
           for row in cond.to_dict(orient="records")]
    fits, stages = [], []
    for i, (row, ev) in enumerate(zip(cond.to_dict(orient="records"), evs), start=1):
        wanted = [str(w) for w in ev.parameters]
        extra = [w for w in wanted if w not in keys and w not in constants]
        if extra:
            raise InputError(f"evaluator {ev.spec}: needs parameter {extra[0]!r}, which is neither free nor held "
                             f"(--fix {extra[0]}=VALUE)")
        frame = plan.frame.copy()
        for p in parameters:
            frame[p.key] = frame[p.name]
        for k, v in constants.items():
            frame[k] = v
        cdir = directory / f"condition-{i:02d}"
        res = run_campaign(frame, cdir, ev, workers=workers, seed=run_seed(seed, _SEED_KEY + i), retry_failed=True,
                           progress=progress(row["label"]) if callable(progress) else None,
                           plan_factors=plan.factors, plan_source=f"joint:{row['label']}")
        if res.status.failed or not res.status.complete:
            raise CalibrationIncomplete(f"condition {i} ({row['label']}): {res.status.failed} of "
                                        f"{res.status.n_runs} runs failed; see `seedcal status {cdir}`; rerun to "
                                        f"retry them")
        out = campaign_results(cdir).frame
        if response not in out.columns:
            raise InputError(f"condition {i}: the evaluator returned no response {response!r}")
        data = out[[c for c in plan.frame.columns]].copy()
        data["angle_deg"] = out[response]
        if "slipping" in out.columns and (out["slipping"] > 0.5).any():
            notes.append(f"condition {i} ({row['label']}): {int((out['slipping'] > 0.5).sum())} of {len(out)} runs "
                         f"SLIPPED (a wall-friction angle, not a dynamic angle of repose)")
        fit = fit_response_surface(data, "angle_deg", dfactors, model="quadratic", where=str(cdir))
        fits.append(fit)
        stages.append({"folder": str(cdir), "runs": res.status.n_runs, "evaluated": res.evaluated,
                       "resumed": res.resumed})

    # weighted least squares over the free parameters
    y = cond["angle_deg"].to_numpy(dtype=float)
    weighted = "angle_sd_deg" in cond.columns
    s = cond["angle_sd_deg"].to_numpy(dtype=float) if weighted else np.ones(len(cond))
    if not weighted:
        notes.append("no measured SDs: equal weights; the residual scatter estimates the common SD")
    evals = [CompiledSurface(f, free, at_inversion) for f in fits]
    box = {p.name: (p.levels[0], p.levels[-1]) for p in parameters if p.name in free}
    lo = np.array([box[n][0] for n in free])
    hi = np.array([box[n][1] for n in free])
    half = 0.5 * (hi - lo)

    def fun(x):
        return np.array([e.value(x[None, :])[0] for e in evals]) / s - y / s

    def jac(x):
        return np.vstack([e.grad(x[None, :])[0] for e in evals]) / s[:, None]

    m_sobol = max(int(math.ceil(math.log2(max(int(n_starts), 1)))), 0)   # Sobol points come in powers of 2
    starts = lo + qmc.Sobol(len(free), scramble=True, seed=int(seed)).random_base2(m_sobol) * (hi - lo)
    starts = np.vstack([0.5 * (lo + hi), starts])
    best = None
    for x0 in starts:
        r = least_squares(fun, x0, jac=jac, bounds=(lo, hi), method="trf", x_scale=half, xtol=1e-14, ftol=1e-14,
                          gtol=1e-14)
        if best is None or r.cost < best.cost - 1e-15:
            best = r
    xhat = np.clip(best.x, lo, hi)
    res_w = fun(xhat)
    chi2 = float(res_w @ res_w)
    m, d = len(cond), len(free)
    dof = m - d
    J = jac(xhat)
    Jc = J * half[None, :]           # coded units: each parameter's half-range = 1
    sv = np.linalg.svd(Jc, compute_uv=False)
    _, _, Vt = np.linalg.svd(Jc)
    rank = int(np.sum(sv > _RANK_TOL * (sv[0] if len(sv) and sv[0] > 0 else 1.0)))
    on_bound = [n for n, v, a, b in zip(free, xhat, lo, hi) if min(v - a, b - v) <= 1e-9 * (b - a)]
    cov, ci = None, {}
    if rank == d:
        if weighted:
            scale, q = 1.0, float(norm.ppf(1 - alpha / 2))
            how = "the measured SDs"
        elif dof > 0:
            scale, q = chi2 / dof, float(student_t.ppf(1 - alpha / 2, dof))
            how = f"the residual variance ({dof} df)"
        else:
            scale, q, how = None, None, None
        if scale is not None:
            cov = scale * np.linalg.inv(J.T @ J)
            sd = np.sqrt(np.diag(cov))
            ci = {n: (float(v - q * e), float(v + q * e)) for n, v, e in zip(free, xhat, sd)}
            notes.append(f"confidence intervals: linearized at the estimate, scale from {how}; the surfaces taken as "
                         f"exact")
        else:
            notes.append("as many conditions as free parameters and no measured SDs: no residual to scale a "
                         "covariance, no confidence intervals")
    estimate = {n: float(v) for n, v in zip(free, xhat)}

    # each condition alone, and the exact intersection where it can exist
    per, alone_txt = [], []
    for f, t in zip(fits, y):
        a = invert(f, float(t), fixed=at_inversion, _detail=False)
        per.append({"reachable": a.reachable, "identifiable": a.identifiable, "set_dimension": a.set_dimension,
                    "ranges": {k: list(v) for k, v in a.ranges.items()}, "identifiability": a.identifiability})
        alone_txt.append("not reachable in the ranges" if not a.reachable else
                         ("a point" if a.identifiable else
                          f"a {'curve' if a.set_dimension == 1 else f'{a.set_dimension}-D set'} ("
                          + "; ".join(f"{k} {v[0]:.4g}..{v[1]:.4g}" for k, v in a.ranges.items()) + ")"))
    intersection = None
    if m <= d:
        try:
            intersection = invert(list(fits), list(map(float, y)), fixed=at_inversion, alpha=alpha,
                                  target_sd=list(s) if weighted else None)
        except InputError as exc:
            notes.append(f"exact joint inversion (analysis.stats.inversion.invert) not available: {exc}")
    # the verdict
    cond_no = float(sv[0] / sv[-1]) if len(sv) and sv[-1] > 0 else math.inf
    if rank < d:
        v = Vt[-1]
        v = v / np.max(np.abs(v))
        combo = " + ".join(f"{c:+.3g} {n}" for c, n in zip(v, free) if abs(c) > 1e-3)
        verdict = (f"not identifiable: the {m} condition(s) determine only {rank} of the {d} free parameters' "
                   f"combinations; moving along ({combo}) in coded units leaves every predicted angle unchanged to "
                   f"first order. Add a condition whose sensitivities differ in that direction (another wall or "
                   f"fill), or fix one parameter")
        ident = False
    else:
        narrow = [n for n in free if n in ci and ci[n][1] - ci[n][0] < box[n][1] - box[n][0]]
        ident = True
        verdict = (f"identifiable: the {m} conditions determine all {d} free parameters (singular values of the "
                   f"weighted coded Jacobian {', '.join(f'{x:.3g}' for x in sv)}, condition number {cond_no:.3g})"
                   + (f"; intervals narrower than the ranges for {', '.join(narrow)}" if ci and narrow else "")
                   + "; each condition alone leaves " + ("a curve" if d == 2 else f"a {d - 1}-D set") + " of solutions")
        if ci and len(narrow) < d:
            wide = [n for n in free if n not in narrow]
            verdict += (f"; but the interval of {', '.join(wide)} is wider than the range: determined in principle "
                        f"(structurally), not in practice by these data")
    if on_bound:
        notes.append(f"the estimate lies on the range bound for {', '.join(on_bound)}: the best fit may lie outside "
                     f"the design box (widen the ranges)")
    pred = y + res_w * s
    resid = pd.DataFrame({"condition": np.arange(1, m + 1), "label": cond["label"].to_numpy(), "measured": y,
                          "predicted": pred, "residual": pred - y,
                          "weight_sd": s if weighted else [None] * m,
                          "standardized": res_w if weighted else (
                              (pred - y) / math.sqrt(chi2 / dof) if dof > 0 and chi2 > 0 else [None] * m),
                          "alone": alone_txt,
                          "alone_identifiable": [p["identifiable"] for p in per]})
    spec = str(getattr(evaluator, "spec", None) or type(evaluator).__name__)
    config = {"evaluator": spec, "conditions": cond.to_dict(orient="records"),
              "parameters": [p.to_dict() for p in parameters], "fixed": at_inversion, "constants": constants,
              "design": name, "alpha": alpha}
    result = JointCalibrationResult(
        directory=str(directory), evaluator={"spec": spec, "description": getattr(evaluator, "description", None),
                                             "stages": stages},
        parameters=parameters, free=free, fixed=at_inversion, constants=constants, conditions=cond,
        design_name=name, design=plan.frame[[c for c in plan.frame.columns if not c.endswith("__coded")]],
        fits=tuple(fits), estimate=estimate, ci=ci, covariance=cov, residuals=resid, chi2=chi2, dof=dof,
        weighted=weighted, singular_values=tuple(float(x) for x in sv), rank=rank, identifiable=ident,
        identifiability=verdict, intersection=intersection, per_condition=tuple(per), alpha=float(alpha),
        wall_s=time.perf_counter() - t0, notes=tuple(notes), provenance=stamp(config, seed))
    if write:
        result.write()
    return result


def load_joint(directory: str | os.PathLike) -> dict | None:
    """The ``joint.json`` in `directory` as a dict, or None when there is none."""
    p = Path(directory) / JOINT_NAME
    return read_result(p, "joint calibration result") if p.is_file() else None
