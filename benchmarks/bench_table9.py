"""The study's Table 9 on seedcal's DEM drum: does a set-up reading make the drum respond as EDEM's did?

Runs the study's 17 Box-Behnken points (Table 9's E, F, G as printed; every other contact
parameter as in Table 7, `interactions.pairs = single_factor`) on a preset under one reading of
the set-up (benchmarks/table9_readings.toml: `--set` overrides such as the fill basis) through a
resumable campaign (`doe.campaign`: kill it and rerun the same command, it goes on; a DEM run
killed midway resumes from its checkpoint where the preset checkpoints). Then it compares:

- each run's angle, regime and bed rotation (the steady frames' median of the bed's rotation
  rate over the drum's; 1 = turning with the drum as a block);
- RMSE, bias and slope (simulated on published) against Table 9, run 5 as the study's own
  Table 10 needs it (40.86, data/table10_fit_statistics.toml; 40.16 as printed);
- the quadratic's coded coefficients and ANOVA beside Table 10's and Equation 2's, and the F
  main effect's ratio to Equation 2's;
- with ``--offset``, the angles shifted by the preset's measured offset from `reference`
  (dem_core/preset_offsets.json) before the RMSE.

    python benchmarks/bench_table9.py --preset smoke --reading solid30 --dir runs/t9_smoke_solid30 \
        --json benchmarks/results/table9_smoke_solid30.json [--runs 3,5,16] [--workers 1]

``python benchmarks/bench_table9.py --committed`` prints the table of every committed run
(benchmarks/results/table9/<preset>_<reading>/run-N/result.json) without running anything.
``python benchmarks/bench_table9.py --committed --paired BASE OTHER`` compares two committed
set-ups run by run (the same run number: the same packing seed), e.g. one change of a contact
parameter, with the mean difference, its standard error and a paired t-test.

``--runs`` evaluates a subset (e.g. the centre point and the four points at F = 0.3 and 0.5 at
`reference` fidelity: ``--runs 1,2,3,5,8,10,14,15,16``... any run numbers of Table 9); the fit
needs all 17. The JSON holds the machine, the command, every run and the comparison; the
markdown table of docs/drum-response.md is printed with ``--markdown``.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
READINGS = Path(__file__).with_name("table9_readings.toml")
SYMBOLS = ("E", "F", "G")


def readings() -> dict:
    with open(READINGS, "rb") as fh:
        return tomllib.load(fh)


def table9(corrected: bool = True) -> pd.DataFrame:
    """Table 9 (data/), run 5 as Table 10 needs it when `corrected`."""
    from seedcal import data
    t = data.load_table("table9_bbd_angles").copy()
    t["angle_deg_printed"] = t["angle_deg"]
    if corrected:
        rec = data.load_properties("table10_fit_statistics")["table9_reconstruction"]
        t.loc[t["run"] == rec["run"], "angle_deg"] = rec["angle_deg_reproducing_table10"]
    return t


def parameter_keys() -> dict:
    """E, F, G -> their configuration keys (`analysis.study.study_parameters`)."""
    from analysis.study import study_parameters
    return {p.name: p.key for p in study_parameters()}


def plan(runs=None) -> pd.DataFrame:
    keys = parameter_keys()
    t = table9()
    if runs:
        missing = sorted(set(runs) - set(t["run"]))
        if missing:
            from seedcal.errors import InputError
            raise InputError(f"--runs: Table 9 has no run {missing[0]} (1..17)")
        t = t[t["run"].isin(runs)]
    return pd.DataFrame({"run": t["run"].to_numpy(), **{keys[s]: t[s].to_numpy() for s in SYMBOLS}})


def evaluator(preset: str, sets):
    from analysis.evaluators.dem import DrumEvaluator
    from dem_core.presets import parse_set
    settings = dict(parse_set(s) for s in ["interactions.pairs=single_factor", *sets])
    return DrumEvaluator(preset, parameters=list(parameter_keys().values()), settings=settings)


def _run_details(run_dir: Path) -> dict:
    """Regime, bed rotation, settled bed and wall time of one run from its result.json."""
    with open(run_dir / "result.json") as fh:
        r = json.load(fh)
    frames = pd.read_csv(run_dir / "angle_series.csv", comment="#")
    steady_from = r.get("series", {}).get("steady_start_s") if isinstance(r.get("series"), dict) else None
    f = frames if steady_from is None else frames[frames["t_s"] >= steady_from]
    bed = r.get("bed") or {}
    return {"regime": r["regime"], "bed_rotation": float(np.median(f["bed_rotation"])),
            "angle_sem_deg": r.get("angle_sem_deg"), "n_particles": r["n_particles"],
            "settled_fill_ratio": bed.get("fill_ratio"), "settled_packing_fraction": bed.get("packing_fraction"),
            "solid_fraction": bed.get("solid_fraction"), "wall_s": r["wall_s"]}


def compare(runs: pd.DataFrame, offset_deg: float = 0.0, column: str = "angle_deg") -> dict:
    """RMSE, bias and slope of the simulated angles against Table 9 (run 5 corrected and printed).
    `column`: ``angle_deg`` (seedcal's reported angle: the mean maximum before collapse where the
    bed avalanches, the study's definition of its physical angle) or ``angle_mean_deg`` (the
    steady mean: Table 9 was read off EDEM's steady accumulation profile)."""
    out = {}
    sim = runs[column].to_numpy() + offset_deg
    for name, col in (("corrected", "table9_deg"), ("printed", "table9_printed_deg")):
        ref = runs[col].to_numpy()
        d = sim - ref
        slope = float(np.polyfit(ref, sim, 1)[0]) if len(ref) > 2 and np.ptp(ref) > 0 else None
        # less the bias: the RMSE that a constant offset, were it known exactly, would leave
        out[name] = {"rmse_deg": float(np.sqrt(np.mean(d * d))), "bias_deg": float(np.mean(d)),
                     "rmse_less_bias_deg": float(np.sqrt(np.mean((d - d.mean()) ** 2))),
                     "slope": slope, "n": int(len(d))}
    return out


def f_effect_from_pairs(runs: pd.DataFrame, column: str = "angle_deg") -> tuple[float | None, int]:
    """The F main effect [deg per coded unit] from the Box-Behnken's matched F-edge pairs run so far:
    points that differ only in F (0.3 against 0.5, E and G the same). Each pair's half
    difference is b_F plus the E*F and F*G interactions at its E and G; over all four pairs
    those cancel and the mean is the quadratic's own F coefficient (exactly: in this design the
    linear coefficients are orthogonal to every other term). Returns (estimate, pairs used);
    (None, 0) without a pair."""
    lo, hi = runs[runs["F"] == runs["F"].min()], runs[runs["F"] == runs["F"].max()]
    if not len(lo) or float(lo["F"].iloc[0]) == float(hi["F"].iloc[0]):
        return None, 0
    halves = []
    for _, a in hi.iterrows():
        b = lo[(lo["E"] == a["E"]) & (lo["G"] == a["G"])]
        if len(b):
            halves.append((float(a[column]) - float(b[column].iloc[0])) / 2.0)
    return (float(np.mean(halves)) if halves else None), len(halves)


def fit_against_table10(runs: pd.DataFrame, offset_deg: float = 0.0, column: str = "angle_deg") -> dict | None:
    """The quadratic on the 17 runs' `column` beside Table 10 and Equation 2 (None with fewer runs)."""
    if len(runs) < 17 or runs["run"].nunique() < 17:
        return None
    from analysis.stats.rsm import fit_response_surface
    from doe.factors import Factor
    from seedcal import data
    lv = data.load_table("table8_bbd_factor_levels")
    frame = runs[["E", "F", "G"]].copy()
    frame["angle_deg"] = runs[column] + offset_deg
    lv = lv.set_index("factor")
    factors = [Factor(s, float(lv.loc[s, "level_minus1"]), float(lv.loc[s, "level_plus1"])) for s in SYMBOLS]
    fit = fit_response_surface(frame, "angle_deg", factors=factors, model="quadratic")
    eq2 = data.load_properties("equation2")["coefficients"]
    t10 = data.load_table("table10_anova").set_index("source")
    coef = fit.coefficients().set_index("term")["estimate"]
    anova = fit.anova.set_index("source")
    rows = []
    for src in t10.index:
        key = src   # data/table10_anova.csv names its sources as seedcal's ANOVA does
        a = anova.loc[key] if key in anova.index else None
        rows.append({"source": key, "ss_table10": float(t10.loc[src, "ss"]),
                     "ss": None if a is None else float(a["ss"]),
                     "p_table10": float(t10.loc[src, "p"]) if not pd.isna(t10.loc[src, "p"]) else None,
                     "p": None if a is None or pd.isna(a["p"]) else float(a["p"])})
    coefs = [{"term": t, "coded": float(coef[t]), "equation2": float(eq2[t]) if t in eq2 else None}
             for t in coef.index]
    f_ratio = float(coef["F"]) / float(eq2["F"])
    # the model reduced as `seedcal calibrate` reduces it (and as Equation 2 reduces Table 10's)
    from analysis.stats.reduction import backward_elimination
    red = backward_elimination(fit, alpha_out=0.1, hierarchy=True)
    return {"coefficients": coefs, "anova": rows, "fit": _finite(fit.fit_statistics),
            "reduced": {"terms": [t for t in red.final_terms if t != "Intercept"], "fit": _finite(red.fit.fit_statistics)},
            "F_effect_ratio": f_ratio, "F_effect_within_30_percent": abs(f_ratio - 1) <= 0.30}


def _finite(stats: dict) -> dict:
    return {k: (None if v is None or (isinstance(v, float) and not math.isfinite(v)) else v) for k, v in stats.items()}


def markdown(frame: pd.DataFrame) -> str:
    """A pipe table of `frame` (floats to 4 significant digits)."""
    def cell(v):
        return f"{v:.4g}" if isinstance(v, float) else str(v)
    lines = ["| " + " | ".join(map(str, frame.columns)) + " |", "|" + " --- |" * len(frame.columns)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in frame.itertuples(index=False)]
    return "\n".join(lines)


def dotted_config(result: dict) -> dict:
    """A run's result.json configuration as `seedcal simulate`'s dotted keys (drum.rpm, ...)."""
    cfg = result["params"]["config"]
    return {f"{sec}.{k}": v for sec, body in cfg.items() if isinstance(body, dict) for k, v in body.items()}


def committed_runs(root: Path) -> pd.DataFrame:
    """Every committed run under `root`/<set-up>/run-N/ (result.json, angle_series.csv), one row
    each, with Table 9's angle beside it (run 5 as Table 10 needs it, and as printed)."""
    t9 = table9().set_index("run")
    keys = parameter_keys()
    rows = []
    for f in sorted(root.glob("*/run-*/result.json")):
        with open(f) as fh:
            r = json.load(fh)
        cfg = r["params"]["config"]
        run = int(f.parent.name.split("-")[1])
        flat = dotted_config(r)
        pairs = cfg.get("pairs", {})
        e, ff, g = (pairs.get(keys[s].split(".")[1], {}).get(keys[s].split(".")[2]) for s in SYMBOLS)
        frames = pd.read_csv(f.parent / "angle_series.csv", comment="#")
        rows.append({"set-up": f.parent.parent.name, "run": run, "E": e, "F": ff, "G": g,
                     "table9_deg": float(t9.loc[run, "angle_deg"]),
                     "table9_printed_deg": float(t9.loc[run, "angle_deg_printed"]),
                     "angle_deg": r["angle_deg"], "angle_mean_deg": r["angle_mean_deg"], "regime": r["regime"],
                     "bed_rotation": float(np.median(frames["bed_rotation"].iloc[len(frames) // 2:])),
                     "bulk_fill": (r.get("bed") or {}).get("fill_ratio"),
                     "law": flat.get("engine.tangential_limit"), "wall_s": r["wall_s"],
                     "sphere_steps": float(r.get("n_spheres", np.nan)) * float(r.get("steps", np.nan))})
    return pd.DataFrame(rows)


def committed_table(root: Path) -> str:
    """docs/drum-response.md's table of every committed run under `root` beside Table 9."""
    runs = committed_runs(root)
    names = {"table9_deg": "Table 9", "angle_deg": "angle", "angle_mean_deg": "steady mean",
             "bed_rotation": "bed rotation", "bulk_fill": "bulk fill", "wall_s": "wall [s]"}
    runs = runs.drop(columns=["table9_printed_deg", "sphere_steps"]).assign(wall_s=runs["wall_s"].round().astype(int))
    return markdown(runs.rename(columns=names))


def _equation2() -> dict:
    from seedcal import data
    return {k: float(v) for k, v in data.load_properties("equation2")["coefficients"].items()}


def committed_summary(root: Path) -> pd.DataFrame:
    """Per committed set-up: runs, beds that flowed, RMSE/bias/slope against Table 9 (seedcal's
    angle and the steady mean), and with all 17 points the fit's F effect against Equation 2's
    and its predicted R2 (`fit_against_table10`); before that, the F effect from the matched
    F-edge pairs run so far (`f_effect_from_pairs`, all four pairs: the fit's own), against
    Equation 2's and against Table 9's estimate from the same pairs, for both definitions."""
    rows = []
    for name, runs in committed_runs(root).groupby("set-up", sort=True):
        runs = runs.sort_values("run")
        c, cm = compare(runs)["corrected"], compare(runs, column="angle_mean_deg")["corrected"]
        fit, fit_m = fit_against_table10(runs), fit_against_table10(runs, column="angle_mean_deg")
        f_pairs, n_pairs = f_effect_from_pairs(runs)
        f_pairs_m, _ = f_effect_from_pairs(runs, "angle_mean_deg")
        # Table 9's own estimate from the same pairs: with fewer than four pairs the E*F and F*G
        # terms do not cancel, and this is the like-for-like yardstick
        f_pairs_t9, _ = f_effect_from_pairs(runs, "table9_deg")
        centre = runs[(runs["E"] == 0.02) & (runs["F"] == 0.4) & (runs["G"] == 0.02)]
        eq2_f = _equation2()["F"]
        rows.append({"set-up": name, "runs": len(runs), "flowed": int((runs["regime"] != "slipping").sum()),
                     "RMSE": c["rmse_deg"], "bias": c["bias_deg"], "slope": c["slope"],
                     "RMSE less bias": c["rmse_less_bias_deg"],
                     "RMSE (steady mean)": cm["rmse_deg"], "bias (steady mean)": cm["bias_deg"],
                     "RMSE less bias (steady mean)": cm["rmse_less_bias_deg"],
                     "F effect / Eq. 2": None if fit is None else fit["F_effect_ratio"],
                     "F pairs": n_pairs, "F effect from pairs / Eq. 2": None if f_pairs is None else f_pairs / eq2_f,
                     "F effect from pairs / Table 9's pairs": None if f_pairs is None else f_pairs / f_pairs_t9,
                     "F effect from pairs / Table 9's pairs (steady mean)":
                         None if f_pairs_m is None else f_pairs_m / f_pairs_t9,
                     "pred. R2": None if fit is None else fit["fit"].get("pred_r2"),
                     "pred. R2 reduced": None if fit is None else fit["reduced"]["fit"].get("pred_r2"),
                     "F effect / Eq. 2 (steady mean)": None if fit_m is None else fit_m["F_effect_ratio"],
                     "pred. R2 (steady mean)": None if fit_m is None else fit_m["fit"].get("pred_r2"),
                     "pred. R2 reduced (steady mean)": None if fit_m is None else fit_m["reduced"]["fit"].get("pred_r2"),
                     "centre SD": float(centre["angle_deg"].std()) if len(centre) > 1 else None,
                     "centre SD (steady mean)": float(centre["angle_mean_deg"].std()) if len(centre) > 1 else None})
    return pd.DataFrame(rows)


def beside_table10(root: Path, setup: str) -> pd.DataFrame:
    """The quadratic of one committed set-up's 17 runs beside Table 10 and Equation 2, for both
    angle definitions: coded coefficients, then each ANOVA source's p, then the fit statistics
    (Table 10's from data/table10_fit_statistics.toml)."""
    from seedcal import data
    runs = committed_runs(root)
    runs = runs[runs["set-up"] == setup].sort_values("run")
    fits = {what: fit_against_table10(runs, column=col)
            for what, col in (("seedcal's angle", "angle_deg"), ("steady mean", "angle_mean_deg"))}
    if any(f is None for f in fits.values()):
        raise SystemExit(f"bench_table9: {setup!r} has {runs['run'].nunique()} of Table 9's 17 runs committed")
    stats10 = data.load_properties("table10_fit_statistics")
    first = next(iter(fits.values()))
    rows = [{"": f"{c['term']} (coded) [deg]", "Table 10 / Equation 2": c["equation2"],
             **{w: f["coefficients"][i]["coded"] for w, f in fits.items()}}
            for i, c in enumerate(first["coefficients"])]
    rows += [{"": f"{a['source']} p" if a["source"] != "Pure Error" else "pure error SS",
              "Table 10 / Equation 2": a["p_table10"] if a["source"] != "Pure Error" else a["ss_table10"],
              **{w: (f["anova"][i]["p"] if a["source"] != "Pure Error" else f["anova"][i]["ss"]) for w, f in fits.items()}}
             for i, a in enumerate(first["anova"]) if a["source"] not in ("Residual", "Cor Total")]
    for key in ("r2", "adj_r2", "pred_r2", "adeq_precision"):
        rows.append({"": key, "Table 10 / Equation 2": stats10.get(key), **{w: f["fit"].get(key) for w, f in fits.items()}})
    # reduced by backward elimination (alpha out 0.1, hierarchical), as `seedcal calibrate` does
    rows.append({"": "reduced model's terms", "Table 10 / Equation 2": " ".join(t for t in _equation2() if t != "Intercept"),
                 **{w: " ".join(f["reduced"]["terms"]) or "(mean)" for w, f in fits.items()}})
    for key in ("r2", "adj_r2", "pred_r2"):
        rows.append({"": f"{key} (reduced)", "Table 10 / Equation 2": None,
                     **{w: f["reduced"]["fit"].get(key) for w, f in fits.items()}})
    # Equation 2 is the reduced model: its struck-out terms have no coefficient
    return pd.DataFrame(rows).astype(object).where(lambda f: f.notna(), "-")


def paired_differences(root: Path, base: str, other: str) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The committed runs of set-up `other` against those of `base` with the same run numbers
    (the same packing seed: a paired comparison of one change), per run and summarised: mean
    difference, its standard error and a paired t-test's p, for seedcal's angle and the steady
    mean. A difference within the packings' own spread is no effect measured."""
    from scipy import stats
    runs = committed_runs(root)
    a = runs[runs["set-up"] == base].set_index("run")
    b = runs[runs["set-up"] == other].set_index("run")
    if a.empty or b.empty:
        raise SystemExit(f"bench_table9: no committed runs of {base if a.empty else other!r} under {root}")
    common = sorted(set(a.index) & set(b.index))
    if not common:
        raise SystemExit(f"bench_table9: {base!r} and {other!r} have no run in common")
    per = pd.DataFrame({"run": common, "F": a.loc[common, "F"].to_numpy(),
                        "Table 9": a.loc[common, "table9_deg"].to_numpy(),
                        f"angle, {base}": a.loc[common, "angle_deg"].to_numpy(),
                        f"angle, {other}": b.loc[common, "angle_deg"].to_numpy(),
                        f"steady mean, {base}": a.loc[common, "angle_mean_deg"].to_numpy(),
                        f"steady mean, {other}": b.loc[common, "angle_mean_deg"].to_numpy(),
                        "regimes": [f"{a.loc[r, 'regime']} / {b.loc[r, 'regime']}" for r in common]})
    rows = []
    for what, col in (("angle", "angle_deg"), ("steady mean", "angle_mean_deg")):
        d = b.loc[common, col].to_numpy() - a.loc[common, col].to_numpy()
        per[f"difference ({what})"] = d
        n = len(d)
        sem = float(np.std(d, ddof=1) / np.sqrt(n)) if n > 1 else float("nan")
        p = float(stats.ttest_rel(b.loc[common, col], a.loc[common, col]).pvalue) if n > 1 else float("nan")
        rows.append({"definition": what, "pairs": n, "mean difference [deg]": float(d.mean()),
                     "s.e. [deg]": sem, "paired t p": p})
    return per, pd.DataFrame(rows)


def main(argv=None) -> int:
    if argv is None and sys.argv[1:2] == ["--committed"]:
        root = ROOT / "benchmarks" / "results" / "table9"
        if sys.argv[2:3] == ["--paired"]:
            if len(sys.argv) != 5:
                raise SystemExit("usage: bench_table9.py --committed --paired BASE OTHER (set-up folders)")
            per, summary = paired_differences(root, sys.argv[3], sys.argv[4])
            print(markdown(per) + "\n\n" + markdown(summary))
            return 0
        if sys.argv[2:3] == ["--fit"]:
            if len(sys.argv) != 4:
                raise SystemExit("usage: bench_table9.py --committed --fit SET-UP (a set-up with all 17 runs)")
            print(markdown(beside_table10(root, sys.argv[3])))
            return 0
        print(committed_table(root) + "\n\n" + markdown(committed_summary(root)))
        return 0
    from doe.campaign import campaign_results, run_campaign, run_dir_of
    from dem_core.presets import measured_offset
    from seedcal.jsonio import dumps
    from seedcal.atomic import write_text
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from machine_info import machine

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--preset", default="smoke")
    ap.add_argument("--reading", default="bulk30", help=f"one of {', '.join(readings())} ({READINGS.name})")
    ap.add_argument("--set", action="append", default=[], help="more NAME=VALUE overrides")
    ap.add_argument("--dir", required=True, help="campaign folder (resumable)")
    ap.add_argument("--runs", default="", help="comma-separated Table 9 run numbers (default all 17)")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0, help="campaign seed (run r gets its own packing)")
    ap.add_argument("--retry-failed", action="store_true", help="run the campaign's failed runs again")
    ap.add_argument("--offset", action="store_true", help="shift by the preset's measured offset from reference")
    ap.add_argument("--json", help="write the result here")
    ap.add_argument("--markdown", action="store_true", help="print the runs as a markdown table")
    a = ap.parse_args(argv)
    rd = readings()
    if a.reading not in rd:
        print(f"bench_table9: --reading {a.reading!r} is not one of {', '.join(rd)}", file=sys.stderr)
        return 2
    sets = list(rd[a.reading]["set"]) + list(a.set)
    runs_wanted = [int(x) for x in a.runs.split(",") if x.strip()]
    ev = evaluator(a.preset, sets)
    from dem_core.simulate import drum_slip_criterion
    from dem_core.presets import load_config, parse_set
    cfg = load_config(a.preset, sets=[parse_set(s) for s in ["interactions.pairs=single_factor", *sets]])
    slip = drum_slip_criterion(cfg)
    print(f"bench_table9: {a.preset}, reading {a.reading} ({rd[a.reading]['description']}); {slip.note}",
          file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    Path(a.dir).parent.mkdir(parents=True, exist_ok=True)

    def progress(done, failed):
        print(f"bench_table9: {done} runs done, {failed} failed, {time.perf_counter() - t0:.0f} s",
              file=sys.stderr, flush=True)
    camp = run_campaign(plan(runs_wanted), a.dir, ev, workers=a.workers, seed=a.seed, progress=progress,
                        retry_failed=a.retry_failed)
    res = campaign_results(a.dir).frame   # the finished runs
    t9 = table9().set_index("run")
    keys = parameter_keys()
    rows = []
    for _, r in res.iterrows():
        run = int(r["run"])
        d = {"run": run, **{s: float(t9.loc[run, s]) for s in SYMBOLS}, "angle_deg": float(r["angle_deg"]),
             "angle_mean_deg": float(r["angle_mean_deg"]),
             "table9_deg": float(t9.loc[run, "angle_deg"]), "table9_printed_deg": float(t9.loc[run, "angle_deg_printed"])}
        d.update(_run_details(run_dir_of(a.dir, run)))
        rows.append(d)
    frame = pd.DataFrame(rows).sort_values("run")
    offset, off_note = (0.0, None)
    if a.offset:
        # (the offset was measured at the study's baseline under the presets' own reading; under
        # another reading it is an assumption, and the JSON records which record it was)
        o = measured_offset(a.preset)
        offset = 0.0 if o is None else -float(o["minus_reference_deg"])
        off_note = o
    out = {"command": ["benchmarks/bench_table9.py", *(argv if argv is not None else sys.argv[1:])],
           "machine": machine(), "preset": a.preset, "reading": a.reading,
           "description": rd[a.reading]["description"], "sets": sets, "slip_criterion": slip.to_dict(),
           "campaign": camp.to_dict(), "runs": frame.to_dict(orient="records"),
           "all_flow": bool(len(frame) and (frame["regime"] != "slipping").all()),
           "n_slipping": int((frame["regime"] == "slipping").sum()) if len(frame) else 0,
           "comparison": compare(frame) if len(frame) else None,
           "comparison_steady_mean": compare(frame, column="angle_mean_deg") if len(frame) else None,
           "offset": {"applied_deg": offset, "record": off_note} if a.offset else None,
           "comparison_after_offset": compare(frame, offset) if a.offset and len(frame) else None,
           "fit": fit_against_table10(frame, offset) if len(frame) == 17 else None,
           "keys": keys}
    if a.json:
        write_text(a.json, dumps(out) + "\n")
    if a.markdown:
        print(markdown(frame[["run", "E", "F", "G", "table9_deg", "angle_deg", "angle_mean_deg", "regime",
                              "bed_rotation"]]))
    c = out["comparison"]
    if c:
        print(f"{a.preset}/{a.reading}: {len(frame)} runs, {out['n_slipping']} slipping; RMSE "
              f"{c['corrected']['rmse_deg']:.2f} deg, bias {c['corrected']['bias_deg']:+.2f}, slope "
              f"{c['corrected']['slope'] if c['corrected']['slope'] is None else round(c['corrected']['slope'], 3)}"
              + (f"; F effect {out['fit']['F_effect_ratio']:.2f} x Equation 2's, pred. R2 "
                 f"{out['fit']['fit'].get('pred_r2')}" if out["fit"] else ""))
    return 0 if camp.complete else 1


if __name__ == "__main__":
    sys.exit(main())
