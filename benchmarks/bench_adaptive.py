"""Benchmark (not a test): adaptive design versus a Box-Behnken plan plus inversion.

Goal (issue 7): on an analytic function whose target contour is known, the adaptive design
reaches a given contour accuracy with fewer evaluations than a Box-Behnken plan and the
quadratic's inversion. Both counts are reported over several random seeds.

Cases (three factors coded -1..+1, Gaussian noise of sd `--noise` per run, drawn from the run's
seed): ``ridge``, 44 + 4 tanh(1.2 (x2 + 0.4 x1 - 0.2 x3 + 0.3)) + 0.6 x1 x3, a smooth step a
quadratic can only approximate (a regime change); ``quadratic``, a true quadratic (the Box-Behnken
plan's best case). Target 42 in both, a contour surface through the box.

Contour accuracy: the share of the box (a 21^3 grid) that the surrogate puts on the wrong side
of the target, i.e. the volume between the estimated and the true contour surfaces, over the
box volume. Box-Behnken: 17 runs (12 edge + 5 centre, the study's plan), full quadratic fitted,
its level set is the inversion's solution set. Adaptive: a 9-run Latin hypercube, then one run
at a time by the contour expected improvement (doe.adaptive), GP Matern 5/2 with 1 restart;
accuracy recorded after every fit. Control: a Latin hypercube of as many runs as the adaptive
design needed, fitted by the same GP (no adaptation).

    .venv/bin/python benchmarks/bench_adaptive.py [--seeds 5] [--budget 40] [--tol 0.02] [--case ridge]

Measured here (defaults, 5 seeds; 2 shared cores, about 4 min per case):
- ridge: Box-Behnken + quadratic misclassifies 4.5-6.4 % of the box (median 5.0 %) and never
  reaches 2 %; the adaptive design reaches 2 % in 5/5 seeds with 12-25 runs (median 14), and
  matches the Box-Behnken's accuracy with its 9-10 initial runs; a Latin hypercube of as many
  runs with the same GP reaches 2 % in 1/5 seeds (median 2.2 %).
- quadratic: Box-Behnken + quadratic reaches 2 % in 5/5 seeds (median 1.1 %) with its 17 runs;
  the adaptive design reaches 2 % with 10-29 runs (median 12), but needs 10-30 (median 17) to
  match the Box-Behnken's own accuracy: on a true quadratic the plan the study used is as good.
"""
from __future__ import annotations

import argparse
import time

import numpy as np
import pandas as pd

TARGET = 42.0


def ridge(z):
    z = np.atleast_2d(z)
    return 44 + 4 * np.tanh(1.2 * (z[:, 1] + 0.4 * z[:, 0] - 0.2 * z[:, 2] + 0.3)) + 0.6 * z[:, 0] * z[:, 2]


def quadratic(z):
    z = np.atleast_2d(z)
    return 44 + 1.0 * z[:, 0] + 3.5 * z[:, 1] - 0.8 * z[:, 2] + 0.9 * z[:, 1] * z[:, 2] - 1.2 * z[:, 1] ** 2


CASES = {"ridge": ridge, "quadratic": quadratic}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--budget", type=int, default=40)
    ap.add_argument("--tol", type=float, default=0.02, help="contour accuracy to reach (misclassified share)")
    ap.add_argument("--noise", type=float, default=0.3, help="noise sd per run [response units]")
    ap.add_argument("--case", choices=sorted(CASES), default="ridge")
    args = ap.parse_args(argv)

    from analysis.stats.gp import gp_surrogate
    from analysis.stats.rsm import fit_response_surface
    from doe.adaptive import adaptive_design
    from doe.box_behnken import box_behnken
    from doe.factors import Factor
    from doe.latin_hypercube import latin_hypercube

    f = CASES[args.case]
    names = ["x1", "x2", "x3"]
    factors = [Factor(n, -1.0, 1.0) for n in names]
    axis = np.linspace(-1, 1, 21)
    grid = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), -1).reshape(-1, 3)
    truth = f(grid) > TARGET

    def accuracy(pred):
        return float(np.mean((pred > TARGET) != truth))

    bbd = box_behnken(factors, center=5)
    Zb = bbd.frame[names].to_numpy(dtype=float)
    rows = []
    t0 = time.perf_counter()
    for seed in range(args.seeds):
        rng = np.random.default_rng(1000 + seed)
        yb = f(Zb) + rng.normal(0, args.noise, len(Zb))
        quad = fit_response_surface(bbd.frame[names].assign(y=yb), "y", factors)
        a_bbd = accuracy(quad.predict(pd.DataFrame(grid, columns=names))["predicted"].to_numpy())
        lof = float(quad.anova.set_index("source").loc["Lack of Fit", "p"])

        def ev(params, s):
            z = np.array([[params[n] for n in names]])
            return {"y": float(f(z)[0] + np.random.default_rng(s).normal(0, args.noise))}

        trace = []
        adaptive_design(factors, ev, TARGET, gp_surrogate(n_restarts=1, seed=seed), budget=args.budget,
                        tolerance=0.0, seed=seed, n_initial=9, n_candidates=1024,
                        callback=lambda b, runs, model: trace.append((len(runs), accuracy(model.predict(grid)[0]))))
        n_match = next((n for n, a in trace if a <= a_bbd), None)
        n_tol = next((n for n, a in trace if a <= args.tol), None)
        # the same number of runs placed at once (space-filling, no adaptation), same GP: separates
        # the gain of placing runs on the contour from the gain of the surrogate itself
        n_lhs = n_tol or args.budget
        lhs = latin_hypercube(factors, n_lhs, seed=500 + seed, optimization="random-cd").frame[names]
        Zl = lhs.to_numpy(dtype=float)
        yl = f(Zl) + rng.normal(0, args.noise, len(Zl))
        a_lhs = accuracy(gp_surrogate(n_restarts=1, seed=seed)(Zl, yl).predict(grid)[0])
        rows.append({"seed": seed, "bbd_runs": len(Zb), "bbd_accuracy": a_bbd, "bbd_lack_of_fit_p": lof,
                     "bbd_reaches_tol": a_bbd <= args.tol, "adaptive_runs_to_match_bbd": n_match,
                     "adaptive_runs_to_tol": n_tol, "adaptive_accuracy_at_budget": trace[-1][1],
                     "lhs_runs": n_lhs, "lhs_gp_accuracy": a_lhs})
    wall = time.perf_counter() - t0
    out = pd.DataFrame(rows)
    print(f"case {args.case}, target {TARGET:g}, noise sd {args.noise:g}, tolerance {args.tol:g} (misclassified "
          f"share of the box), adaptive budget {args.budget}, {args.seeds} seeds, {wall:.1f} s")
    print(out.to_string(index=False, float_format=lambda v: f"{v:.4f}"))
    reached = out["adaptive_runs_to_tol"].dropna()
    print(f"Box-Behnken + quadratic: 17 runs, accuracy median {out['bbd_accuracy'].median():.4f}, reaches the "
          f"tolerance in {int(out['bbd_reaches_tol'].sum())}/{len(out)} seeds")
    print(f"adaptive: reaches the tolerance in {len(reached)}/{len(out)} seeds, runs median "
          f"{reached.median() if len(reached) else float('nan'):.0f}; matches the Box-Behnken accuracy with median "
          f"{out['adaptive_runs_to_match_bbd'].dropna().median():.0f} runs")
    print(f"a Latin hypercube of as many runs (adaptive runs to the tolerance, else the budget) with the same GP: "
          f"accuracy median {out['lhs_gp_accuracy'].median():.4f}, reaches the tolerance in "
          f"{int((out['lhs_gp_accuracy'] <= args.tol).sum())}/{len(out)} seeds")


if __name__ == "__main__":
    main()
