"""Benchmark (not a test): the two-fidelity design against the plain single-fidelity Box-Behnken.

Issue 31's goal: the high-fidelity answer within its own uncertainty, with at most 5 high runs,
in at most a quarter of the plain design's CPU time.

Case: the synthetic drum law (analysis/evaluators/synthetic.py) as the high fidelity and its
biased sibling (``fidelity=low``: rho 1.25, 3.3 deg below at the reference values, a bias that
changes with E and F) as the low; factors E, F, G over the study's screening levels
(data/single_factor_levels.toml), G fixed at the study's 0.01 for the inversion
(data/calibrated_parameters.toml), target the study's 38.6 deg (data/target_angle.toml); noise
per run of the SD of Table 9's five centre replicates (the study evaluator's, computed there),
or none (``--noise 0``). Declared costs per run (``--low-cost-s``, ``--high-cost-s``): the issue's
smoke 47 s and the low end of reference's 25-51 min, 1500 s.

- plain: the study's 17-run Box-Behnken at the high fidelity over E, F, G, the full quadratic,
  inverted at G = 0.01 (`analysis.stats.inversion.invert`), 17 high runs;
- multifidelity: `doe.multifidelity_campaign` with G held at 0.01, a budget of a quarter of the
  plain design's CPU (`--share`), at most 5 high runs; the co-kriging inverted at the end.

The answer of each is its solution curve in (E, F) at G = 0.01. ``vs_plain_max_deg``: the
largest |f_plain(x) - 38.6| over the multi-fidelity curve, f_plain the plain design's quadratic
(the answer against the reference Box-Behnken, as a DEM study without a known truth compares).
Scores against the true law:
``curve_max_err_deg``, the largest |f_true - 38.6| on the curve [deg]; ``within_own_ci``, the
share of the curve's points where |f_true - 38.6| <= 1.96 se_fit (the answer inside its own 95 %
interval); ``misclassified``, the share of a 101 x 101 grid of the (E, F) box put on the wrong
side of the target. Several seeds (initial plan, noise).

``--case study``: the study's own surface (the full quadratic fitted to Table 9,
`analysis.study.study_evaluator`) over Table 8's ranges as the high fidelity, and the same
invented low law applied to it (`analysis.evaluators.synthetic.BiasedLowFidelity`) as the low.

    .venv/bin/python benchmarks/bench_multifidelity.py [--case synthetic|study] [--seeds 5] [--noise study|SD]
                                                       [--json OUT]
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.stats import norm

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(1, str(Path(__file__).resolve().parents[1]))

from machine_info import machine  # noqa: E402

from analysis.study import study_evaluator, study_fixed, study_parameters, study_target# noqa: E402
from analysis.calibration.adaptive import RenamedEvaluator  # noqa: E402
from analysis.stats.inversion import invert  # noqa: E402
from analysis.stats.cokriging import multifidelity_surrogate  # noqa: E402
from analysis.stats.rsm import fit_response_surface  # noqa: E402
from analysis.evaluators.synthetic import SyntheticDrumEvaluator  # noqa: E402
from doe.box_behnken import box_behnken  # noqa: E402
from doe.campaign import run_seed  # noqa: E402
from doe.factors import Factor  # noqa: E402
from doe.multifidelity_campaign import run_multifidelity_campaign  # noqa: E402
from seedcal import __version__  # noqa: E402
from seedcal.jsonio import dumps  # noqa: E402

Z95 = float(norm.ppf(0.975))   # two-sided 95 % normal quantile


class Case:
    """The two fidelities of a case, their factors and the noiseless truth of the high one."""

    def __init__(self, name, noise):
        from analysis.evaluators.synthetic import BiasedLowFidelity
        self.name = name
        params = study_parameters()
        self.fixed = {k: v for k, v in study_fixed().items() if k in {p.name for p in params}}
        self.target = float(study_target()["value"])
        if name == "synthetic":
            self.factors = [Factor(p.name, min(p.levels), max(p.levels)) for p in params]
            self.column = {p.name: p.key for p in params}
            self.high = SyntheticDrumEvaluator(noise)
            self.low = self.high.with_fidelity("low")
            law = SyntheticDrumEvaluator()
            self._truth = lambda row: law.angle({self.column[k]: v for k, v in row.items()})
        else:   # the study's surface (Table 9's quadratic) over its own design ranges, and a biased sibling
            from analysis.reproduce import study_factors
            self.factors = study_factors()
            self.column = {f.name: f.name for f in self.factors}
            self.high = study_evaluator(noise)
            self.low = BiasedLowFidelity(self.high)
            bare = study_evaluator(False)
            self._truth = lambda row: float(bare.predict(row)[0])

    def evaluators(self):
        return {"low": RenamedEvaluator(self.low, self.column, {}),
                "high": RenamedEvaluator(self.high, self.column, {})}

    def truth(self, frame, fixed):
        return np.array([self._truth({**fixed, **row}) for row in frame.to_dict(orient="records")])


def _score(fit, inv, case, target, free, fixed_in_fit=True):
    """Scores of an answer against the truth (G at its fixed value; in the fit's points when it has G)."""
    held = case.fixed if fixed_in_fit else {}
    curve = pd.DataFrame(inv.curve, columns=list(free))
    if len(curve) == 0:
        return {"curve_max_err_deg": None, "within_own_ci": 0.0, "misclassified": 1.0, "reachable": False}
    t = case.truth(curve, case.fixed)
    se = fit.predict(curve.assign(**held))["se_fit"].to_numpy()
    fmap = {f.name: f for f in fit.factors}
    g = [np.linspace(fmap[n].low, fmap[n].high, 101) for n in free]
    grid = pd.DataFrame(np.column_stack([m.ravel() for m in np.meshgrid(*g, indexing="ij")]), columns=list(free))
    pred = fit.predict(grid.assign(**held))["predicted"].to_numpy()
    tg = case.truth(grid, case.fixed)
    return {"curve_max_err_deg": float(np.max(np.abs(t - target))),
            "within_own_ci": float(np.mean(np.abs(t - target) <= Z95 * se + 1e-12)),
            "misclassified": float(np.mean((pred > target) != (tg > target))), "reachable": bool(inv.reachable),
            "curve_ci_half_width_deg": float(np.median(Z95 * se))}


def plain(seed, case, cost_high):
    factors, column = case.factors, case.column
    plan = box_behnken(factors).frame
    y = [case.high({column[f.name]: r[f.name] for f in factors}, run_seed(seed, int(r["run"])))["angle_deg"]
         for _, r in plan.iterrows()]
    data = plan.assign(angle_deg=y)
    fit = fit_response_surface(data, "angle_deg", factors, model="quadratic")
    inv = invert(fit, case.target, fixed=case.fixed)
    free = [f.name for f in factors if f.name not in case.fixed]
    return {"method": "plain Box-Behnken (high)", "seed": seed, "n_high": len(plan), "n_low": 0,
            "cpu_s": len(plan) * cost_high, "vs_plain_max_deg": 0.0, **_score(fit, inv, case, case.target, free)}, fit


def multifidelity(seed, case, noise, cost, budget_s, max_high, workdir, n_low, plain_fit):
    # the runs' scatter is known (replicated packings measure it): given, not fitted to 3-5 runs
    known = {"noise_variance": noise ** 2, "low_noise_variance": noise ** 2} if noise > 0 else {}
    t0 = time.perf_counter()
    res = run_multifidelity_campaign(
        Path(workdir) / f"mf-{case.name}-{seed}", case.factors, case.evaluators(), case.target,
        multifidelity_surrogate(seed=seed, **known), costs=cost, budget_s=budget_s, fixed=case.fixed,
        max_high=max_high, n_low_initial=n_low, seed=seed)
    free = [f.name for f in case.factors if f.name not in case.fixed]
    # the co-kriging over the free factors, in natural units, for the inversion
    from analysis.stats.cokriging import fit_multifidelity
    ffac = [f for f in case.factors if f.name in free]
    fit = fit_multifidelity(res.runs[free + ["fidelity", "angle_deg"]], "angle_deg", ffac, seed=seed, **known)
    inv = invert(fit, case.target)
    # the answer against the plain design's: how far from the target the plain quadratic puts
    # the multi-fidelity curve [deg] (the comparison a DEM study, without a known truth, makes)
    curve = pd.DataFrame(inv.curve, columns=free).assign(**case.fixed)
    vs_plain = float(np.max(np.abs(plain_fit.predict(curve)["predicted"] - case.target))) if len(curve) else None
    return {"method": "multifidelity (low + high)", "seed": seed, "n_high": res.n_high, "n_low": res.n_low,
            "cpu_s": res.spent_s, "stopped": res.stopped, "rho": fit.rho, "design_wall_s": time.perf_counter() - t0,
            "vs_plain_max_deg": vs_plain,
            **_score(fit, inv, case, case.target, free, fixed_in_fit=False)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--case", choices=("synthetic", "study"), default="synthetic")
    ap.add_argument("--noise", default="study", help="noise SD per run [deg], or 'study' (Table 9's centre SD)")
    ap.add_argument("--low-cost-s", type=float, default=47.0)
    ap.add_argument("--high-cost-s", type=float, default=1500.0)
    ap.add_argument("--share", type=float, default=0.25, help="budget as a share of the plain design's CPU")
    ap.add_argument("--max-high", type=int, default=5)
    ap.add_argument("--n-low-initial", type=int, default=None, help="low runs of the initial plan (default 2 d + 2)")
    ap.add_argument("--json", metavar="OUT")
    args = ap.parse_args(argv)
    noise = study_evaluator(True).noise_sd if args.noise == "study" else float(args.noise)
    case = Case(args.case, noise)
    fixed, target = case.fixed, case.target
    cost = {"low": args.low_cost_s, "high": args.high_cost_s}
    budget = args.share * 17 * args.high_cost_s
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for s in range(1, args.seeds + 1):
            row, plain_fit = plain(s, case, args.high_cost_s)
            rows.append(row)
            rows.append(multifidelity(s, case, noise, cost, budget, args.max_high, tmp, args.n_low_initial,
                                      plain_fit))
            print(f"seed {s}: " + "; ".join(f"{r['method']}: {r['n_high']} high, err {r['curve_max_err_deg']}"
                                            for r in rows[-2:]), file=sys.stderr)
    table = pd.DataFrame(rows)
    summary = table.groupby("method").agg(
        n_high=("n_high", "median"), n_low=("n_low", "median"), cpu_s=("cpu_s", "median"),
        curve_max_err_deg=("curve_max_err_deg", "median"), vs_plain_max_deg=("vs_plain_max_deg", "median"),
        within_own_ci=("within_own_ci", "median"),
        within_own_ci_min=("within_own_ci", "min"), misclassified=("misclassified", "median"),
        ci_half_width_deg=("curve_ci_half_width_deg", "median")).reset_index()
    plain_cpu = 17 * args.high_cost_s
    summary["cpu_share_of_plain"] = summary["cpu_s"] / plain_cpu
    print(f"case {case.name}; noise SD {noise:.4g} deg; target {target:g} deg; G = {fixed}; costs {cost} s; "
          f"budget {budget:g} s "
          f"({args.share:g} of the plain design's {plain_cpu:g} s); {args.seeds} seeds")
    print(summary.to_string(index=False, float_format=lambda v: f"{v:.3g}"))
    mf = table[table["method"].str.startswith("multi")]
    goal = bool((mf["n_high"] <= 5).all() and (mf["cpu_s"] <= args.share * plain_cpu + 1e-9).all()
                and (mf["within_own_ci"] >= 0.95).all())
    print(f"goal (every seed: <= 5 high runs, <= {args.share:g} of the plain CPU, the truth inside the answer's "
          f"95 % interval on >= 95 % of its curve): {'met' if goal else 'NOT met'}")
    if args.json:
        out = {"command": ["benchmarks/bench_multifidelity.py"] + list(argv if argv is not None else sys.argv[1:]),
               "machine": machine(), "seedcal_version": __version__, "case": case.name, "noise_sd": noise,
               "target": target,
               "fixed": fixed, "costs_s": cost, "budget_s": budget, "goal_met": goal,
               "summary": summary.to_dict(orient="records"), "runs": table.to_dict(orient="records")}
        Path(args.json).write_text(dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
