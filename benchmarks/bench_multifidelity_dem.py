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

    .venv/bin/python benchmarks/bench_multifidelity_dem.py [--low smoke_solid30_capped]
        [--high quick_solid30] [--json OUT]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))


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


def main(argv=None) -> int:
    import bench_table9 as B
    from machine_info import machine
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--low", default="smoke_solid30_capped")
    ap.add_argument("--high", default="quick_solid30")
    ap.add_argument("--json")
    a = ap.parse_args(argv)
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
    if a.json:
        from seedcal.atomic import write_text
        from seedcal.jsonio import dumps
        write_text(a.json, dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
