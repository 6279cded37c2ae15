"""Benchmark (not a test): the co-kriging of issue 31 on seedcal's own DEM runs, smoke as the
low fidelity and quick as the high, at Table 9's points (no simulation: the committed runs of
benchmarks/bench_table9.py, benchmarks/results/table9/<set-up>/run-N/).

For each high run i, leave it out and predict it from the rest; the held-out errors of:

- ``cokriging``: `analysis.stats.cokriging.fit_multifidelity` on every low run and the other
  high runs (high = rho * low + beta + delta);
- ``low_plus_offset``: the low runs' full quadratic at i plus the mean high - low difference of
  the other high runs' points (a preset's measured offset, as `dem_core/preset_offsets.json`
  would give it);
- ``high_mean``: the other high runs' mean (what a few high runs alone can say);

as an RMSE [deg], for seedcal's angle and the steady mean. Factors E, F, G over Table 8's
levels. The low runs (all 17) and the high runs share each point's packing seed.

With all 17 high runs, the calibration itself (issue 31's comparison, at the fidelities this
machine can afford): the plain design is the 17-run Box-Behnken at the high fidelity, its full
quadratic inverted at G = 0.01 to the target; the multi-fidelity one is the sequential design of
`doe.multifidelity_campaign` replayed over the pool of committed runs (each point has one low and
one high packing, so a run is taken from the pool instead of simulated): 2 d + 2 low runs at a
maximin subset of the 17 points, 3 high runs among them, then one run at a time by
`choose_next_run`'s information about the target contour (at G = 0.01) per unit cost, at most 5
high runs, within a quarter of the plain design's cost; its co-kriging inverted the same way. Two
targets: the study's 38.6 deg (`--target`), and ``mid-box``, the plain quadratic's own value at
the middle of the E-F box, a target both designs can reach whatever their offset from the study.
Cost is sphere-steps (spheres x steps, from each result.json), which the machine's load does not
change. Scores: ``vs_plain_max_deg``, the largest |f_plain - target| on the multi-fidelity
curve; ``plain_inside_band``, the share of the plain curve where the co-kriging's 95 % interval
holds the target (the plain answer inside the multi-fidelity answer's own uncertainty).

    .venv/bin/python benchmarks/bench_multifidelity_dem.py [--low smoke_solid30_capped]
        [--high quick_solid30] [--target DEG] [--json OUT]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.stats import norm

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))
Z95 = float(norm.ppf(0.975))   # two-sided 95 % normal quantile


def _factors():
    from doe.factors import Factor
    from seedcal import data
    lv = data.load_table("table8_bbd_factor_levels").set_index("factor")
    return [Factor(s, float(lv.loc[s, "level_minus1"]), float(lv.loc[s, "level_plus1"])) for s in "EFG"]


def held_out_errors(low: pd.DataFrame, high: pd.DataFrame, column: str, n_restarts: int = 2) -> pd.DataFrame:
    """One row per high run: observed, and each method's prediction with that run left out."""
    from analysis.stats.cokriging import fit_multifidelity
    from analysis.stats.rsm import fit_response_surface
    factors = _factors()
    cols = ["E", "F", "G"]
    quad = fit_response_surface(low[cols + [column]], column, factors=factors, model="quadratic")
    low_at = quad.predict(high[cols])["predicted"].to_numpy()
    rows = []
    for i in range(len(high)):
        rest = high.drop(high.index[i])
        point = high.iloc[[i]]
        data = pd.concat([low[cols + [column]].assign(fidelity="low"), rest[cols + [column]].assign(fidelity="high")],
                         ignore_index=True)
        row = {"run": int(point["run"].iloc[0]), "observed": float(point[column].iloc[0]),
               "low_plus_offset": float(low_at[i] + np.mean(rest[column].to_numpy() - np.delete(low_at, i))),
               "high_mean": float(rest[column].mean())}
        try:
            mf = fit_multifidelity(data, column, factors, n_restarts=n_restarts, seed=0)
            row["cokriging"] = float(mf.predict(point[cols])["predicted"].iloc[0])
            row["rho"] = float(mf.rho)
        except Exception as exc:  # noqa: BLE001  (too few high runs: said in the output)
            row["cokriging"], row["note"] = None, f"{type(exc).__name__}: {exc}"
        rows.append(row)
    return pd.DataFrame(rows)


def rmse(frame: pd.DataFrame, method: str) -> float | None:
    v = frame[method].dropna() if method in frame else pd.Series(dtype=float)
    if not len(v):
        return None
    d = v.to_numpy(dtype=float) - frame.loc[v.index, "observed"].to_numpy(dtype=float)
    return float(np.sqrt(np.mean(d * d)))



def _fixed() -> dict:
    """G at the inversion: the study's seed-seed rolling friction (data/calibrated_parameters.toml)."""
    from analysis.study import study_fixed
    return study_fixed()


def _coded(frame: pd.DataFrame, factors) -> np.ndarray:
    return np.column_stack([f.to_coded(frame[f.name].to_numpy(dtype=float)) for f in factors])


def _curve_scores(fit, inv, plain_fit, plain_inv, target, free) -> dict:
    """The multi-fidelity answer against the plain one (module docstring)."""
    fixed = _fixed()
    curve = pd.DataFrame(inv.curve, columns=free).assign(**fixed) if inv.reachable else pd.DataFrame()
    pcurve = pd.DataFrame(plain_inv.curve, columns=free).assign(**fixed) if plain_inv.reachable else pd.DataFrame()
    out = {"reachable": bool(inv.reachable), "vs_plain_max_deg": None, "plain_inside_band": None}
    if len(curve):
        out["vs_plain_max_deg"] = float(np.max(np.abs(plain_fit.predict(curve)["predicted"] - target)))
    if len(pcurve):
        p = fit.predict(pcurve)
        out["plain_inside_band"] = float(np.mean(np.abs(p["predicted"] - target) <= Z95 * p["se_fit"] + 1e-12))
        out["band_half_width_deg"] = float(np.median(Z95 * p["se_fit"]))
    return out


def pool_calibration(low: pd.DataFrame, high: pd.DataFrame, column: str, target: float, *, max_high: int = 5,
                     share: float = 0.25, seed: int = 0) -> dict:
    """The plain high-fidelity Box-Behnken against the multi-fidelity design replayed over the
    pool of committed runs (module docstring); `low` and `high` hold the same 17 points.
    `target` [deg], or ``"mid-box"``: the plain quadratic's value at the middle of the E-F box
    (G fixed), a contour that crosses the box whatever the fidelity's level."""
    from analysis.stats.cokriging import fit_multifidelity
    from analysis.stats.inversion import invert
    from analysis.stats.rsm import fit_response_surface
    from doe.multifidelity_campaign import choose_next_run, maximin_subset
    from scipy.stats import qmc
    factors = _factors()
    cols = ["E", "F", "G"]
    free = ["E", "F"]
    low, high = (f.sort_values("run").reset_index(drop=True) for f in (low, high))
    if list(low["run"]) != list(high["run"]):
        raise ValueError("pool_calibration: the low and high runs must be the same points")
    Z = _coded(high, factors)
    cost = {"low": float(low["sphere_steps"].mean()), "high": float(high["sphere_steps"].mean())}
    plain_cost = float(high["sphere_steps"].sum())
    budget = share * plain_cost
    plain_fit = fit_response_surface(high[cols + [column]], column, factors=factors, model="quadratic")
    fixed = _fixed()
    if target == "mid-box":   # the plain surface's contour through the middle of the E-F box
        mid = pd.DataFrame({f.name: [f.centre] for f in factors if f.name in free}).assign(**fixed)
        target = float(plain_fit.predict(mid)["predicted"].iloc[0])
    plain_inv = invert(plain_fit, target, fixed=fixed)
    # the contour's candidates: a Sobol set over E, F at G = 0.01 (coded -1), as the live design
    cand = np.column_stack([qmc.Sobol(2, scramble=True, seed=seed).random_base2(8) * 2 - 1,
                            np.full(256, factors[2].to_coded(fixed["G"]))])
    taken = {"low": list(maximin_subset(Z, 2 * len(cols) + 2))}
    taken["high"] = [taken["low"][i] for i in maximin_subset(Z[taken["low"]], 3)]

    def frame():
        return pd.concat([low.loc[taken["low"], cols + [column]].assign(fidelity="low"),
                          high.loc[taken["high"], cols + [column]].assign(fidelity="high")], ignore_index=True)

    def spent():
        return cost["low"] * len(taken["low"]) + cost["high"] * len(taken["high"])

    steps = []
    while True:
        fit = fit_multifidelity(frame(), column, factors, seed=seed)
        m, sd = fit.mean_and_sd(cand)
        choice, _ = choose_next_run(fit, cand, Z[taken["low"]], m, sd, target, cost, budget - spent(),
                                    len(taken["high"]) < max_high, 1e-3, runs=Z, high_pts=Z[taken["high"]])
        if choice is None:
            break
        zc, level, info, _, with_low = choice
        i = int(np.argmin(np.sum((Z - zc) ** 2, axis=1)))
        if with_low:
            taken["low"].append(i)
        taken[level].append(i)
        steps.append({"run": int(high.loc[i, "run"]), "fidelity": level, "information_nats": info})
    inv = invert(fit, target, fixed=fixed)
    return {"target": target, "cost_sphere_steps": cost, "plain_cost_sphere_steps": plain_cost,
            "plain": {"n_high": len(high), "reachable": bool(plain_inv.reachable),
                      "closest": plain_inv.closest},
            "multifidelity": {"n_low": len(taken["low"]), "n_high": len(taken["high"]),
                              "low_runs": [int(high.loc[i, "run"]) for i in taken["low"]],
                              "high_runs": [int(high.loc[i, "run"]) for i in taken["high"]],
                              "cost_share_of_plain": spent() / plain_cost, "rho": float(fit.rho),
                              "closest": inv.closest, "steps": steps,
                              **_curve_scores(fit, inv, plain_fit, plain_inv, target, free)}}


def main(argv=None) -> int:
    import bench_table9 as B
    from machine_info import machine
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--low", default="smoke_solid30_capped")
    ap.add_argument("--high", default="quick_solid30")
    ap.add_argument("--target", type=float, default=None,
                    help="angle the calibration inverts to [deg] (default the study's, data/target_angle.toml)")
    ap.add_argument("--json")
    a = ap.parse_args(argv)
    from analysis.study import study_target
    target = study_target()["value"] if a.target is None else float(a.target)
    runs = B.committed_runs(ROOT / "benchmarks" / "results" / "table9")
    low, high = (runs[runs["set-up"] == s].sort_values("run").reset_index(drop=True) for s in (a.low, a.high))
    if len(low) < 10 or len(high) < 3:
        print(f"bench_multifidelity_dem: {len(low)} low runs ({a.low}) and {len(high)} high ({a.high}): need at "
              f"least 10 and 3", file=sys.stderr)
        return 2
    out = {"command": ["benchmarks/bench_multifidelity_dem.py", *(argv if argv is not None else sys.argv[1:])],
           "machine": machine(), "low": a.low, "high": a.high, "n_low": len(low), "n_high": len(high),
           "high_runs": [int(r) for r in high["run"]], "responses": {}}
    print(f"low {a.low}: {len(low)} runs; high {a.high}: runs {', '.join(map(str, high['run']))}")
    for column in ("angle_deg", "angle_mean_deg"):
        f = held_out_errors(low, high, column)
        scores = {m: rmse(f, m) for m in ("cokriging", "low_plus_offset", "high_mean")}
        out["responses"][column] = {"held_out": f.to_dict(orient="records"), "rmse_deg": scores}
        print(f"\n{column}: held-out RMSE [deg] " + ", ".join(f"{m} {'-' if v is None else f'{v:.2f}'}"
                                                           for m, v in scores.items()))
        print(f.to_string(index=False, float_format=lambda v: f"{v:.2f}"))
        if len(high) == 17 and len(low) == 17:
            out["responses"][column]["calibration"] = []
            for tgt in (target, "mid-box"):
                cal = pool_calibration(low, high, column, tgt)
                out["responses"][column]["calibration"].append(cal)
                mf, pl = cal["multifidelity"], cal["plain"]

                def said(res):
                    if res["reachable"]:
                        return "reaches it"
                    c = res["closest"] or {}
                    return (f"does not reach it (closest E {c.get('E', float('nan')):.3g}, F {c.get('F', float('nan')):.3g}: "
                            f"{c.get('predicted', float('nan')):.2f} deg)")
                print(f"calibration to {cal['target']:.2f} deg ({'the study' if tgt == target else 'mid-box'}) at "
                      f"G = 0.01: plain ({pl['n_high']} high runs) {said(pl)}; multi-fidelity "
                      f"{mf['n_low']} low + {mf['n_high']} high runs (high: {mf['high_runs']}), "
                      f"{mf['cost_share_of_plain']:.3f} of the plain cost, rho {mf['rho']:.2f}, {said(mf)}; its "
                      f"curve against the plain quadratic: max |f_plain - target| {mf['vs_plain_max_deg']}; plain "
                      f"curve inside its 95 % band: {mf['plain_inside_band']}")
    if a.json:
        from seedcal.atomic import write_text
        from seedcal.jsonio import dumps
        write_text(a.json, dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
