"""`seedcal fit --surrogate gp|auto`: the Gaussian process, or the surrogate chosen by
cross-validation (analysis.stats.gp, analysis.stats.cross_validation). Called from `analysis.cli.fit`; a
private module (leading underscore), so it is not a subcommand of its own.

- ``gp``: `fit_gaussian_process`; ``--json`` prints `GaussianProcessFit.to_dict()`.
- ``auto``: `cross_validate` (leave-one-out) of the full quadratic, the reduced quadratic
  (backward elimination, ``--alpha-out``) and the GP; the one with the smallest LOO RMSE is
  fitted on all runs and printed, with the comparison under ``cross_validation``.
"""
from __future__ import annotations

import sys

from seedcal.atomic import write_text
from seedcal.errors import InputError
from seedcal.jsonio import dumps


def _resolved_factors(frame, response, factors, sidecar, where):
    from analysis.stats.rsm import factor_names
    from doe.coding import resolve_coding
    names, options, _ = factor_names(frame, response, factors, sidecar, None)
    return list(resolve_coding(frame, names, options=options, sidecar=sidecar, where=where).factors)


def run_surrogate(args, frame, sidecar, factors, model) -> int:
    from analysis.stats.gp import KERNELS, fit_gaussian_process

    for flag, given in (("--block", args.block), ("--terms", args.terms), ("--fit-summary", args.fit_summary)):
        if given:
            raise InputError(f"{flag} applies to the quadratic surrogate only, not --surrogate {args.surrogate}")
    if args.surrogate == "gp" and args.reduce:
        raise InputError("--reduce applies to the quadratic surrogate only, not --surrogate gp")
    if model != "quadratic":
        raise InputError(f"--model {args.model}: --surrogate {args.surrogate} works with the quadratic (the default)")
    if args.kernel not in KERNELS:
        raise InputError(f"--kernel {args.kernel!r}: choose one of {', '.join(KERNELS)}")
    if args.restarts < 0:
        raise InputError(f"--restarts {args.restarts}: must be >= 0")
    if args.seed < 0:
        raise InputError(f"--seed {args.seed}: must be >= 0")
    if not (0 < args.alpha_out < 1):
        raise InputError(f"--alpha-out {args.alpha_out!r}: must be between 0 and 1")
    facs = _resolved_factors(frame, args.response, factors, sidecar, args.data)
    gp_options = {"kernel": args.kernel, "n_restarts": args.restarts, "seed": args.seed}
    if args.surrogate == "auto":
        from analysis.stats.cross_validation import choose_surrogate
        choice = choose_surrogate(frame, args.response, facs, alpha_out=args.alpha_out, gp_options=gp_options,
                                  seed=args.seed, where=args.data)
        out, text = choice.to_dict(), choice.summary()
    else:
        fit = fit_gaussian_process(frame, args.response, facs, where=args.data, **gp_options)
        out, text = fit.to_dict(), fit.summary()
    if args.out:
        write_text(args.out, dumps(out, indent=2) + "\n")
    if args.json:
        sys.stdout.write(dumps(out) + "\n")
        return 0
    sys.stdout.write(text + "\n")
    return 0
