"""`seedcal fit`: fit a response surface with Design-Expert's ANOVA and statistics (analysis.stats.rsm).

The command only parses and calls the API: `fit_response_surface`; ``--reduce`` / ``--select``
`analysis.stats.reduction`; ``--fit-summary``, ``--diagnostics``, ``--box-cox``, ``--canonical`` the
matching `analysis` screens (Design-Expert's), each in the text and as a key of ``--json``,
which prints `ResponseSurfaceFit.to_dict()` with them.
``--surrogate gp|auto`` goes to `analysis.cli._surrogate` (Gaussian process, cross-validation).
"""
from __future__ import annotations

import sys
from pathlib import Path

from analysis.cli._common import factor_arguments, model_argument, read_data
from seedcal.atomic import check_writable, write_text
from seedcal.errors import InputError
from seedcal.jsonio import dumps

HELP = "fit a response surface: ANOVA (Design-Expert's), fit statistics, coded and actual equations"


def register(sub):
    p = sub.add_parser("fit", help=HELP, description=HELP + ". Coding: <factor>__coded columns, else --factor "
                       "ranges, else the .factors.json sidecar, else the data's min/max (with a note).")
    p.add_argument("data", metavar="DATA.csv", help="results table (one row per run)")
    p.add_argument("--response", required=True, metavar="COL", help="response column")
    p.add_argument("--factor", action="append", default=[], metavar="NAME[=LOW:HIGH]",
                   help="a factor (repeatable): NAME, NAME=LOW:HIGH (coded -1/+1) or NAME=a,b,c (categorical); "
                   "given, these are the factors and other columns are left out (with a note)")
    p.add_argument("--model", default="quadratic", metavar="MODEL",
                   help="linear, 2fi, quadratic (default), cubic, or a comma-separated term list")
    p.add_argument("--terms", action="append", default=[], metavar="TERMS",
                   help="explicit model terms, e.g. 'E,F,E*G,F^2' (repeatable; overrides --model)")
    p.add_argument("--block", metavar="COL", help="block column (blocks enter first, with their own ANOVA row)")
    p.add_argument("--ss-type", type=int, choices=(1, 3), default=3,
                   help="3: partial sums of squares (default, Design-Expert); 1: sequential")
    p.add_argument("--reduce", action="store_true",
                   help="backward elimination by p-value keeping hierarchy (alpha out --alpha-out); "
                   "the same as --select backward")
    p.add_argument("--select", choices=("backward", "forward", "stepwise", "aicc", "bic"),
                   help="model selection over the terms of the model, hierarchy kept: by p-value (backward: "
                   "alpha out; forward: alpha in; stepwise: both), or the smallest AICc / BIC")
    p.add_argument("--alpha-in", type=float, default=0.1, help="alpha in for forward/stepwise (default 0.1)")
    p.add_argument("--alpha-out", type=float, default=0.1, help="alpha out for backward/stepwise (default 0.1)")
    p.add_argument("--fit-summary", action="store_true",
                   help="also the fit summary (sequential SS, lack of fit and R2s per order; 'fit_summary' in --json)")
    p.add_argument("--diagnostics", action="store_true",
                   help="also per-run diagnostics: leverage, studentized residuals, Cook's distance, DFFITS, by run "
                   "order ('diagnostics' in --json)")
    p.add_argument("--box-cox", action="store_true",
                   help="also the Box-Cox analysis: best lambda, its interval, the recommended transform "
                   "('box_cox' in --json)")
    p.add_argument("--transform", metavar="LAMBDA",
                   help="fit a power transform of the response: a lambda (0 = natural log, 0.5 = square root, "
                   "-1 = inverse), 'log', 'sqrt', 'inverse', or 'auto' (Box-Cox's recommendation)")
    p.add_argument("--transform-shift", type=float, default=0.0, metavar="K",
                   help="constant added to the response before the transform (default 0)")
    p.add_argument("--plots", metavar="DIR",
                   help="also write Design-Expert's interaction graph of every pair of numeric factors and the cube "
                   "graph of the first three, as PNG files in DIR ('plots' in --json)")
    p.add_argument("--canonical", action="store_true",
                   help="also canonical and ridge analysis of the second-order surface ('canonical', 'ridge' in --json)")
    p.add_argument("--surrogate", choices=("quadratic", "gp", "auto"), default="quadratic",
                   help="quadratic: the response surface (default); gp: a Gaussian process (analysis.stats.gp); auto: "
                   "the quadratic, the reduced quadratic or the GP, whichever has the smallest leave-one-out RMSE "
                   "(the comparison is in 'cross_validation')")
    p.add_argument("--kernel", default="matern52", help="GP kernel: matern52 (default), matern32, rbf")
    p.add_argument("--restarts", type=int, default=5, help="GP likelihood restarts (default 5)")
    p.add_argument("--seed", type=int, default=0, help="seed of the GP restarts (default 0)")
    p.add_argument("--out", metavar="FILE.json", help="also write the JSON object to this file (atomically)")
    p.add_argument("--json", action="store_true", help="print one strict JSON object")
    p.set_defaults(handler=run)


def add_surface_arguments(p, response: bool = True):
    """The arguments that define a response surface, shared by predict and optimize (whose
    --goal options name the responses: `response` False)."""
    p.add_argument("data", metavar="DATA.csv", help="results table (one row per run)")
    if response:
        p.add_argument("--response", required=True, metavar="COL", help="response column")
    p.add_argument("--factor", action="append", default=[], metavar="NAME[=LOW:HIGH]",
                   help="a factor (repeatable): NAME, NAME=LOW:HIGH (coded -1/+1) or NAME=a,b,c (categorical); "
                   "given, these are the factors and other columns are left out (with a note)")
    p.add_argument("--model", default="quadratic", metavar="MODEL",
                   help="linear, 2fi, quadratic (default), cubic, or a comma-separated term list")
    p.add_argument("--block", metavar="COL", help="block column (predictions are at the average block)")
    p.add_argument("--transform", metavar="LAMBDA",
                   help="fit a power transform of the response: a lambda, log, sqrt, inverse or auto "
                   "(predictions are back-transformed)")
    p.add_argument("--transform-shift", type=float, default=0.0, metavar="K",
                   help="constant added to the response before the transform (default 0)")


def surfaces_from_arguments(args, responses):
    """(fits, frame, factor notes): one `fit_response_surface` per response, from the arguments of
    `add_surface_arguments`."""
    from analysis.stats.rsm import fit_response_surface

    frame, sidecar = read_data(args.data)
    for r in responses:
        if r not in frame.columns:
            raise InputError(f"{args.data}: no response column {r!r} (columns: {', '.join(map(str, frame.columns))})")
    factors, notes = factor_arguments(frame, args.factor, sidecar, responses,
                                      extra_skip=[args.block] if args.block else [])
    model = model_argument(args.model)
    fits = []
    for r in responses:
        fit = fit_response_surface(frame, r, factors=factors, model=model, block=args.block, sidecar=sidecar,
                                   where=args.data)
        lam = _transform_argument(args, fit)
        if lam is not None:
            fit = fit_response_surface(frame, r, factors=list(fit.factors), model=model, block=args.block,
                                       where=args.data, transform=lam, transform_shift=args.transform_shift)
        fit.notes[:0] = notes
        fits.append(fit)
    return fits, frame, notes


def run(args) -> int:
    from analysis.stats.rsm import fit_response_surface

    if args.out:
        check_writable(args.out)  # fail before the work, not after
    frame, sidecar = read_data(args.data)
    if args.response not in frame.columns:
        raise InputError(f"{args.data}: no response column {args.response!r} "
                         f"(columns: {', '.join(map(str, frame.columns))})")
    extra = [args.block] if args.block else []
    factors, factor_notes = factor_arguments(frame, args.factor, sidecar, [args.response], extra_skip=extra)
    if args.terms:
        model = [t.strip() for spec in args.terms for t in spec.split(",") if t.strip()]
        if not model:
            raise InputError("--terms: no terms given")
    else:
        model = model_argument(args.model)
    if args.surrogate != "quadratic":
        from analysis.cli._surrogate import run_surrogate
        return run_surrogate(args, frame, sidecar, factors, model)
    fit = fit_response_surface(frame, args.response, factors=factors, model=model, block=args.block,
                               sidecar=sidecar, ss_type=args.ss_type, where=args.data)
    transform = _transform_argument(args, fit)
    if transform is not None:
        fit = fit_response_surface(frame, args.response, factors=list(fit.factors), model=model, block=args.block,
                                   ss_type=args.ss_type, where=args.data, transform=transform,
                                   transform_shift=args.transform_shift)
    fit.notes[:0] = factor_notes
    method = args.select or ("backward" if args.reduce else None)
    if args.reduce and args.select not in (None, "backward"):
        raise InputError(f"--reduce is backward elimination: it cannot go with --select {args.select}")
    reduction = None
    if method is not None:
        reduction = _select(fit, method, args)
        fit = reduction.fit
    out = fit.to_dict()
    extra = {}
    if reduction is not None:
        out["selection"] = {k: v for k, v in reduction.to_dict().items() if k != "fit"}
        if method == "backward":
            removed = ", ".join(f"{r['term']} (p = {r['p']:.4g})" for r in reduction.removed) or "none"
            out["notes"].append(f"reduced by backward elimination (alpha out {args.alpha_out:g}, hierarchy kept): "
                                f"removed {removed}")
        else:
            out["notes"].append(f"terms selected by {method} (hierarchy kept): " + (" + ".join(reduction.final_terms[1:])
                                                                                     or "the mean"))
        if reduction.kept_for_hierarchy:
            out["notes"].append("kept only for hierarchy: " + ", ".join(reduction.kept_for_hierarchy))
    if args.fit_summary:
        from analysis.stats.fit_summary import fit_summary
        extra["fit_summary"] = fit_summary(frame, args.response, factors=list(fit.factors), block=args.block,
                                           where=args.data)
    if args.diagnostics:
        from analysis.stats.diagnostics import diagnostics
        extra["diagnostics"] = diagnostics(fit)
    if args.box_cox:
        from analysis.stats.diagnostics import box_cox
        extra["box_cox"] = box_cox(fit, shift=args.transform_shift) if transform is None else \
            box_cox(fit_response_surface(frame, args.response, factors=list(fit.factors), model=fit.terms[1:] or "mean",
                                         block=args.block, ss_type=args.ss_type, where=args.data),
                    shift=args.transform_shift)
    if args.canonical:
        from analysis.stats.canonical import canonical_analysis, ridge_analysis
        extra["canonical"] = canonical_analysis(fit)
        ridge = ridge_analysis(fit)
        out["ridge"] = [{k: (None if v is None or (isinstance(v, float) and v != v) else v) for k, v in r.items()}
                        for r in ridge.astype(object).to_dict(orient="records")]
    for k, v in extra.items():
        out[k] = v.to_dict()
    if args.plots:
        out["plots"] = _write_plots(fit, Path(args.plots))
    text = dumps(out)
    if args.out:
        write_text(args.out, dumps(out, indent=2) + "\n")
    if args.json:
        sys.stdout.write(text + "\n")
        return 0
    sys.stdout.write(fit.summary() + "\n")
    if reduction is not None:
        sys.stdout.write("\n" + reduction.summary() + "\n")
    titles = {"fit_summary": None, "diagnostics": "Diagnostics (per run, in the data's order)", "box_cox": None,
              "canonical": None}
    for k, v in extra.items():
        sys.stdout.write("\n" + (titles[k] + "\n" if titles[k] else "") + v.summary() + "\n")
    if args.canonical:
        sys.stdout.write("\nRidge analysis (maximum on spheres of growing coded radius)\n"
                         + ridge.to_string(index=False, float_format=lambda v: f"{v:.5g}") + "\n")
    return 0


def _write_plots(fit, folder: Path) -> list:
    """Interaction graphs (each pair of numeric factors, the others at the centre) and the cube
    graph (the first three) of `fit` as PNG files in `folder`; their paths."""
    import itertools

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from analysis.report.plots import cube_plot, interaction_plot
    from seedcal.atomic import atomic_path
    names = [f.name for f in fit.factors if f.kind == "numeric"]
    if len(names) < 2:
        raise InputError("--plots: interaction graphs need at least two numeric factors")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"--plots {folder}: cannot create the folder ({exc.strerror or exc})") from None
    figures = [(f"interaction_{x}_{t}.png", lambda x=x, t=t: interaction_plot(fit, x, t))
               for x, t in itertools.combinations(names, 2)]
    if len(names) >= 3:
        figures.append((f"cube_{'_'.join(names[:3])}.png", lambda: cube_plot(fit, names[:3])))
    written = []
    for name, draw in figures:
        fig = draw()
        with atomic_path(folder / name) as tmp:
            with open(tmp, "wb") as fh:
                fig.savefig(fh, format="png")
        plt.close(fig)
        written.append(str(folder / name))
    return written


_NAMED_LAMBDAS = {"log": 0.0, "ln": 0.0, "sqrt": 0.5, "inverse": -1.0, "none": 1.0}


def _transform_argument(args, fit):
    """--transform as a lambda (None: no transform); 'auto' takes Box-Cox's recommendation."""
    text = args.transform
    if text is None:
        return None
    text = text.strip().lower()
    if text == "auto":
        from analysis.stats.diagnostics import box_cox
        lam = box_cox(fit, shift=args.transform_shift).recommended
    elif text in _NAMED_LAMBDAS:
        lam = _NAMED_LAMBDAS[text]
    else:
        try:
            lam = float(text)
        except ValueError:
            raise InputError(f"--transform {args.transform!r}: give a lambda, log, sqrt, inverse, none or auto") from None
    return None if lam == 1.0 else lam


def _select(fit, method, args):
    from analysis.stats import reduction as red
    for name in ("alpha_in", "alpha_out"):
        if not (0 < getattr(args, name) < 1):
            raise InputError(f"--{name.replace('_', '-')} {getattr(args, name)!r}: must be between 0 and 1")
    if method == "backward":
        return red.backward_elimination(fit, alpha_out=args.alpha_out)
    if method == "forward":
        return red.forward_selection(fit, alpha_in=args.alpha_in)
    if method == "stepwise":
        return red.stepwise_selection(fit, alpha_in=args.alpha_in, alpha_out=args.alpha_out)
    return red.select_by_criterion(fit, criterion=method)
