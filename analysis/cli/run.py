"""`seedcal run PLAN.csv --dir DIR --evaluator SPEC`: evaluate every run of a plan (a campaign).

`seedcal run --design adaptive --dir DIR --factor E=0.01:0.03 ... --target 38.6 --evaluator SPEC`:
a sequential design toward the target contour (`doe.adaptive`), run batch by batch as a
campaign through the same store and executor (`doe.adaptive_campaign.run_adaptive_campaign`),
with a Gaussian-process surrogate (`analysis.stats.gp.gp_surrogate`). Factors are named by the
evaluator's parameters (``pairs.seed-304.rolling_friction`` for the DEM) or by the study's
symbols E, F, G, which stand for their keys as in `seedcal calibrate`
(`analysis.calibration.adaptive.evaluator_columns`); the DEM keeps its preset's value for a key
no factor gives.

Resumable: run it again after an interruption (even kill -9) and only the runs not yet
committed are evaluated (SIGTERM stops it cleanly, exit 143: the runs in flight stay pending); an adaptive campaign replays its recorded batches and goes on. On a
resume, options left out take the campaign's own values (evaluator, and for an adaptive design
its factors, target and settings); an option given with another value is refused (exit 2).
The API is `doe.campaign.run_campaign`; evaluators come from `analysis.evaluators.registry.make_evaluator`.
"""
from __future__ import annotations

import signal
import sys


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "run", help="evaluate every run of a plan, or an adaptive design, through an evaluator (crash-safe, "
                    "resumable campaign)",
        description="Evaluate every run of PLAN.csv (or, with --design adaptive, the runs a sequential design "
                    "chooses toward --target) and store the results in DIR/campaign.sqlite. Rerun the same "
                    "command to resume after an interruption: finished runs are never repeated. Exit 0 when every "
                    "run is done, 1 when some failed, 2 on bad input.")
    p.add_argument("plan", metavar="PLAN.csv", nargs="?",
                   help="plan CSV (its .factors.json sidecar is used when present); not with --design adaptive")
    p.add_argument("--dir", required=True, metavar="DIR", help="campaign folder (created if missing)")
    p.add_argument("--evaluator", metavar="SPEC",
                   help="surface:FIT.json[,noise=SD][,delay=S] (a `seedcal fit --json` output), study[,noise=SD], "
                        "dem[,preset=NAME]; default on resume: the campaign's own")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=1, metavar="N",
                       help="local worker processes (default 1: in this process)")
    where.add_argument("--dask", metavar="ADDRESS",
                       help="evaluate on a Dask distributed scheduler, e.g. tcp://host:8786 (needs dask[distributed])")
    p.add_argument("--seed", type=int, default=None, metavar="N",
                   help="campaign seed (default 0; run r gets its own seed derived from it)")
    p.add_argument("--retry-failed", action="store_true", help="also re-run the runs that failed before")
    p.add_argument("--json", action="store_true", help="print one JSON object with the outcome")
    a = p.add_argument_group("adaptive design (--design adaptive; on resume, left-out options take the "
                             "campaign's values)")
    a.add_argument("--design", choices=("plan", "adaptive"), default="plan",
                   help="plan: the runs of PLAN.csv (default); adaptive: a sequential design toward --target")
    a.add_argument("--factor", action="append", default=None, metavar="NAME=LOW:HIGH",
                   help="a factor and its range [natural units]; repeat (as `seedcal plan`). NAME: a parameter "
                        "of the evaluator (pairs.seed-304.rolling_friction for the DEM) or one of the study's E, F, "
                        "G, which stand for their keys as in seedcal calibrate")
    a.add_argument("--fix", action="append", default=None, metavar="NAME=VALUE",
                   help="hold a factor (one given with --factor) at VALUE in every run; repeat")
    a.add_argument("--target", type=float, default=None, metavar="VALUE",
                   help="the response level whose contour is sought, e.g. 38.6 [deg]")
    a.add_argument("--response", default=None, metavar="NAME", help="response (default: the evaluator's first)")
    a.add_argument("--tolerance", type=float, default=None, metavar="FRACTION",
                   help="stop when the credible band covers at most this share of the box (default 0.02)")
    a.add_argument("--budget", type=int, default=None, metavar="N", help="most runs in all, initial ones included "
                                                                         "(default 30)")
    a.add_argument("--batch", type=int, default=None, metavar="K",
                   help="runs chosen per step, evaluated together (default 1; e.g. the number of workers)")
    a.add_argument("--initial", default=None, metavar="lhs|N|PLAN.csv",
                   help="initial plan: lhs (Latin hypercube of 2 d + 3 runs, default), N (of N runs) or a plan CSV "
                        "with the factor columns (e.g. the single-factor sweeps)")
    a.add_argument("--candidates", type=int, default=None, metavar="N",
                   help="Sobol candidate points for the criterion (default 1024)")
    a.add_argument("--kernel", default=None, choices=("matern52", "matern32", "rbf"),
                   help="GP kernel (default matern52)")
    a.add_argument("--restarts", type=int, default=None, metavar="N",
                   help="GP hyperparameter optimiser restarts (default 2)")
    p.set_defaults(handler=_handle)


def _handle(args) -> int:
    from analysis.cli._common import Terminated, no_empty_folder_left, sigterm_raises
    from analysis.evaluators.registry import make_evaluator
    from doe.campaign import run_campaign
    from doe.campaign_store import CampaignStore
    from seedcal.errors import InputError
    from seedcal.jsonio import dumps
    from seedcal.progress import RunProgress

    adaptive = args.design == "adaptive"
    if adaptive and args.plan is not None:
        raise InputError(f"--design adaptive takes no PLAN.csv ({args.plan}); give the initial plan as --initial")
    if not adaptive:
        if args.plan is None:
            raise InputError("PLAN.csv is needed (or --design adaptive)")
        given = [o for o, v in (("--factor", args.factor), ("--fix", args.fix), ("--target", args.target),
                                ("--response", args.response), ("--tolerance", args.tolerance),
                                ("--budget", args.budget), ("--batch", args.batch), ("--initial", args.initial),
                                ("--candidates", args.candidates), ("--kernel", args.kernel),
                                ("--restarts", args.restarts)) if v is not None]
        if given:
            raise InputError(f"{given[0]}: applies to --design adaptive only")
    spec = args.evaluator
    if spec is None:
        if not CampaignStore.exists(args.dir):
            raise InputError("--evaluator is needed to start a campaign (e.g. surface:FIT.json)")
        with CampaignStore.open(args.dir, readonly=True) as store:
            spec = store.meta["evaluator_spec"]
    evaluator = make_evaluator(spec)
    # progress on stderr: a bar on a terminal, else a line every 10 s with the count and ETA (a log)
    progress = None if args.json else RunProgress(label="seedcal run", overall=False).stage("runs")
    try:
        with sigterm_raises(), no_empty_folder_left(args.dir):
            if adaptive:
                return _adaptive(args, evaluator, progress)
            result = run_campaign(args.plan, args.dir, evaluator, workers=args.workers, seed=args.seed,
                                  retry_failed=args.retry_failed, progress=progress, plan_source=args.plan,
                                  dask=args.dask)
    except Terminated:
        # every run committed so far is kept; the runs in flight stay pending
        print(f"seedcal run: SIGTERM: stopped; the runs already recorded are kept: rerun the same command "
              f"to resume (`seedcal status {args.dir}`)", file=sys.stderr)
        return 128 + signal.SIGTERM
    if args.json:
        print(dumps(result.to_dict()))
    else:
        print(result.summary())
    if result.status.failed:
        print(f"seedcal run: {result.status.failed} of {result.status.n_runs} runs failed; "
              f"see `seedcal status {args.dir}`, rerun with --retry-failed", file=sys.stderr)
        return 1
    return 0


def _adaptive(args, evaluator, progress) -> int:
    from analysis.calibration.adaptive import run_adaptive_design
    from doe.campaign import read_plan_table
    from doe.factors import parse_factor_spec
    from seedcal.jsonio import dumps

    initial, n_initial = None, None
    text = args.initial
    if text is not None and text.strip().lower() != "lhs":
        if text.strip().isdigit():
            n_initial = int(text)
        else:
            initial, _ = read_plan_table(text)
    result = run_adaptive_design(
        args.dir, evaluator, factors=[parse_factor_spec(s) for s in args.factor] if args.factor else None,
        target=args.target, fixed=_fixed(args.fix) if args.fix is not None else None, response=args.response,
        initial=initial, n_initial=n_initial, batch_size=args.batch, budget=args.budget, tolerance=args.tolerance,
        n_candidates=args.candidates, kernel=args.kernel, n_restarts=args.restarts, seed=args.seed,
        workers=args.workers, dask=args.dask, retry_failed=args.retry_failed, progress=progress)
    print(dumps(result.to_dict()) if args.json else result.summary())
    if result.stopped == "failed":
        print(f"seedcal run: runs of the adaptive design failed; see `seedcal status {args.dir}`, rerun with "
              f"--retry-failed", file=sys.stderr)
        return 1
    return 0


def _fixed(items) -> dict:
    from analysis.cli._common import number_assignments
    return number_assignments(items, "--fix")
