"""Figures of a calibration and of the study reproduced (matplotlib, Agg: no display needed).

Each function returns a `matplotlib.figure.Figure`; `figure_png` turns one into PNG bytes
(`analysis.report.writer` embeds them as base64). Axes are labelled with the factor's symbol and
description, angles in [deg].
"""
from __future__ import annotations

import base64
import io
from typing import Mapping, Sequence

import numpy as np
import pandas as pd
# Figures are made with the object-oriented API (matplotlib.figure.Figure), not pyplot: no
# backend is selected, so this works headless (servers, CI) and leaves a notebook's own
# backend alone, and no figure is left open in pyplot's registry.
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator
from scipy import stats

from seedcal.atomic import atomic_path

__all__ = ["figure_png", "figure_base64", "show", "single_factor_plot", "diagnostics_plot", "perturbation_plot",
           "contour_plot", "contour_slices", "zoom_box", "surface3d_plot", "validation_plot", "curves_plot", "angle_series_plot",
           "band_fraction_plot", "gp_diagnostics_plot", "gp_profile_plot", "interaction_plot", "cube_plot",
           "fds_plot"]

_TARGET_STYLE = dict(color="#c0392b", lw=1.4, ls="--")


def subplots(figsize, *args, **kwargs):
    """``pyplot.subplots`` without pyplot: a Figure and its axes."""
    fig = Figure(figsize=figsize)
    return fig, fig.subplots(*args, **kwargs)


def figure_png(fig, dpi: int = 110) -> bytes:
    """PNG bytes of `fig` (then closed, so long reports do not pile up figures)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    return buf.getvalue()


def figure_base64(fig, dpi: int = 110) -> str:
    return base64.b64encode(figure_png(fig, dpi)).decode("ascii")


def _in_notebook() -> bool:
    """True inside a Jupyter kernel (IPython's display shows images there); False in a plain
    script, also where IPython is installed (display would print the Image's repr)."""
    try:
        from IPython import get_ipython
    except ImportError:   # the main install has no IPython: notebooks run as scripts
        return False
    shell = get_ipython()
    return shell is not None and getattr(shell, "kernel", None) is not None


_FIGURES_WRITTEN = [0]


def show(fig, dpi: int = 100) -> str | None:
    """Display `fig` in a notebook as a PNG, whatever the backend (a bare Figure from this module
    has no backend to show it; a pyplot figure is closed so that Jupyter does not show it twice).
    Outside a notebook (a notebook run as a script) the PNG is written to the folder
    ``$SEEDCAL_FIGURE_DIR`` (default ``figures/``) as ``figure-NN.png`` and its path printed and
    returned."""
    png = figure_png(fig, dpi)
    path = None
    if _in_notebook():
        from IPython.display import Image, display
        display(Image(png))
    else:
        import os
        from pathlib import Path
        _FIGURES_WRITTEN[0] += 1
        folder = Path(os.environ.get("SEEDCAL_FIGURE_DIR") or "figures")
        folder.mkdir(parents=True, exist_ok=True)
        path = str(folder / f"figure-{_FIGURES_WRITTEN[0]:02d}.png")
        with atomic_path(path) as tmp:
            tmp.write_bytes(png)
        print(f"figure written to {path}")
    if getattr(fig.canvas, "manager", None) is not None:  # made by pyplot: drop it from its registry
        import matplotlib.pyplot as plt
        plt.close(fig)
    return path


def single_factor_plot(narrowing: pd.DataFrame, screening: pd.DataFrame, response: str, target: float):
    """One panel per swept factor: response at each level (every run and the level means), the
    target line, the range kept for the design shaded."""
    n = len(narrowing)
    fig, axes = subplots((3.6 * n, 3.2), 1, n, squeeze=False)
    for ax, row in zip(axes[0], narrowing.itertuples()):
        sw = screening[screening["sweep"] == row.factor]
        ax.plot(sw[row.factor], sw[response], "o", ms=4, color="#7f8c8d", alpha=0.7, label="runs")
        ax.plot(row.levels, row.responses, "-s", color="#2c3e50", ms=5, label="level mean")
        ax.axhline(target, **_TARGET_STYLE, label=f"target {target:g}")
        ax.axvspan(row.low, row.high, color="#3498db", alpha=0.15, label="design range")
        ax.set_xlabel(row.factor)
        ax.set_title(f"sweep of {row.factor}", fontsize=10)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel(f"{response}")
    axes[0][0].legend(fontsize=7, loc="best")
    fig.tight_layout()
    return fig


def diagnostics_plot(fit, box_cox=None):
    """Normal plot of the studentised residuals, residuals vs predicted, predicted vs actual,
    Box-Cox (ln residual SS against lambda, with its interval)."""
    fig, axes = subplots((9, 7.2), 2, 2)
    e = np.asarray(fit.resid, dtype=float)
    h = np.asarray(fit.leverage, dtype=float)
    if fit.mse:
        with np.errstate(divide="ignore", invalid="ignore"):
            r = e / np.sqrt(fit.mse * np.clip(1 - h, 1e-12, None))
        rlab = "internally studentised residual"
    else:
        r, rlab = e, "residual"
    ax = axes[0, 0]
    # probit scale, as Design-Expert draws it: normal quantiles with % probability ticks
    (osm, osr), (slope, icpt, _) = stats.probplot(r, dist="norm")
    ax.plot(osr, osm, "o", ms=4, color="#2c3e50")
    if slope:
        xs = np.array([min(osr), max(osr)])
        ax.plot(xs, (xs - icpt) / slope, color="#c0392b", lw=1)
    probs = np.array([1, 5, 10, 20, 30, 50, 70, 80, 90, 95, 99])
    ax.set_yticks(stats.norm.ppf(probs / 100))
    ax.set_yticklabels([f"{p:g}" for p in probs])
    ax.set_xlabel(rlab)
    ax.set_ylabel("normal % probability")
    ax.set_title("Normal plot of residuals", fontsize=10)
    ax = axes[0, 1]
    ax.plot(fit.fitted, r, "o", ms=4, color="#2c3e50")
    ax.axhline(0, color="k", lw=0.8)
    if fit.mse:
        for v in (-3, 3):
            ax.axhline(v, color="#c0392b", lw=0.8, ls=":")
    ax.set_xlabel("predicted")
    ax.set_ylabel(rlab)
    ax.set_title("Residuals vs predicted", fontsize=10)
    ax = axes[1, 0]
    ax.plot(fit.y, fit.fitted, "o", ms=4, color="#2c3e50")
    lo, hi = float(min(fit.y.min(), fit.fitted.min())), float(max(fit.y.max(), fit.fitted.max()))
    ax.plot([lo, hi], [lo, hi], color="#c0392b", lw=1)
    ax.set_xlabel("actual")
    ax.set_ylabel("predicted")
    ax.set_title("Predicted vs actual", fontsize=10)
    ax = axes[1, 1]
    if box_cox is not None:
        c = box_cox.curve
        ax.plot(c.iloc[:, 0], c.iloc[:, 1], color="#2c3e50")
        ax.axhline(box_cox.ln_ss_threshold, color="#c0392b", lw=0.8, ls=":", label="interval threshold")
        ax.axvline(box_cox.lambda_best, color="#27ae60", lw=1, label=f"best {box_cox.lambda_best:.3g}")
        ax.axvline(box_cox.current, color="#7f8c8d", lw=1, ls="--", label=f"current {box_cox.current:g}")
        ax.set_xlabel("lambda")
        ax.set_ylabel("ln(residual SS)")
        ax.legend(fontsize=7)
        ax.set_title(f"Box-Cox (recommended: {box_cox.recommended_name})", fontsize=10)
    else:
        ax.text(0.5, 0.5, "Box-Cox not available", ha="center", va="center", transform=ax.transAxes)
        ax.set_axis_off()
    for a in axes.flat:
        a.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def _coded_frame(fit, coded: Mapping[str, np.ndarray]) -> pd.DataFrame:
    return pd.DataFrame({f.name: np.asarray(coded[f.name], dtype=float) for f in fit.factors})


def perturbation_plot(fit, reference: Mapping[str, float] | None = None, n: int = 41):
    """Design-Expert's perturbation plot: each factor moved from -1 to +1 (coded) through the
    reference point (default the design centre), the others held there."""
    ref = {f.name: 0.0 for f in fit.factors}
    if reference:
        ref.update({k: float(f.to_coded(reference[k])) for f in fit.factors for k in [f.name] if k in reference})
    t = np.linspace(-1, 1, n)
    fig, ax = subplots(figsize=(5.2, 3.8))
    for f in fit.factors:
        coded = {g.name: np.full(n, ref[g.name]) for g in fit.factors}
        coded[f.name] = t
        y = fit.predict_coded(_coded_frame(fit, coded))["predicted"].to_numpy()
        ax.plot(t, y, label=f.name, lw=1.6)
    ax.set_xlabel("deviation from the reference point (coded units)")
    ax.set_ylabel(fit.response)
    where = ", ".join(f"{f.name} = {f.to_natural(ref[f.name]):.4g}" for f in fit.factors)
    ax.set_title(f"Perturbation (reference: {where})", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def _grid(fit, x: str, y: str, others: Mapping[str, float], n: int = 61, box=None):
    fx = {f.name: f for f in fit.factors}
    (x0, x1), (y0, y1) = box if box is not None else ((fx[x].low, fx[x].high), (fx[y].low, fx[y].high))
    gx = np.linspace(x0, x1, n)
    gy = np.linspace(y0, y1, n)
    X, Y = np.meshgrid(gx, gy)
    pts = {x: X.ravel(), y: Y.ravel()}
    for f in fit.factors:
        if f.name not in pts:
            pts[f.name] = np.full(X.size, float(others[f.name]))
    Z = fit.predict(pd.DataFrame(pts))["predicted"].to_numpy().reshape(X.shape)
    return X, Y, Z


def _inside(px, py, X, Y) -> np.ndarray:
    """Which points lie inside the plotted frame (a hair of slack for points on its edge)."""
    px, py = np.asarray(px, dtype=float), np.asarray(py, dtype=float)
    tx, ty = 1e-9 * (X.max() - X.min()), 1e-9 * (Y.max() - Y.min())
    return (px >= X.min() - tx) & (px <= X.max() + tx) & (py >= Y.min() - ty) & (py <= Y.max() + ty)


def _keep_in_box(fit, x, y, box, points):
    """`box` widened so every point of `points` (mappings with x, y) is inside it, with a margin."""
    if box is None:
        return None
    (x0, x1), (y0, y1) = box
    for p in points:
        if p and x in p and y in p:
            mx, my = float(p[x]), float(p[y])
            padx, pady = 0.05 * (x1 - x0), 0.05 * (y1 - y0)
            x0, x1 = min(x0, mx - padx), max(x1, mx + padx)
            y0, y1 = min(y0, my - pady), max(y1, my + pady)
    return (x0, x1), (y0, y1)


def _design_points(fit, x, y, others):
    """The fit's runs projected on (x, y): distinct points, their run counts, and whether they
    lie on the plotted slice (the other factors at their held values)."""
    data = getattr(fit, "data", None)
    if not isinstance(data, pd.DataFrame) or x not in data.columns or y not in data.columns:
        return None
    pts = pd.DataFrame({x: pd.to_numeric(data[x], errors="coerce"), y: pd.to_numeric(data[y], errors="coerce")})
    on = np.ones(len(data), dtype=bool)
    for f in fit.factors:
        if f.name in (x, y) or f.name not in others or f.name not in data.columns:
            continue
        col = data[f.name]
        if f.is_numeric:
            span = f.high - f.low
            on &= np.abs(pd.to_numeric(col, errors="coerce").to_numpy(dtype=float) - float(others[f.name])) <= 1e-6 * span
        else:
            on &= col.astype(str).to_numpy() == str(others[f.name])
    pts["on_slice"] = on
    return pts.groupby([x, y, "on_slice"], as_index=False).size()


def _contour_axes(fig, ax, fit, x, y, others, target, curve=None, solutions=None, mark=None, mark_label="chosen",
                  reference=None, reference_label="study's optimum", box=None, band=None, runs=None,
                  design=True, colorbar=True, levels=None):
    X, Y, Z = _grid(fit, x, y, others, box=box)
    cs = ax.contourf(X, Y, Z, levels=14 if levels is None else levels, cmap="viridis", alpha=0.85)
    if colorbar:
        fig.colorbar(cs, ax=ax, label=fit.response)
    ax.contour(X, Y, Z, levels=cs.levels, colors="k", linewidths=0.3, alpha=0.5)
    if band is not None:   # the same interval as the band's, on this plot's grid
        pts = pd.DataFrame({x: X.ravel(), y: Y.ravel(), **{f.name: float(others[f.name]) for f in fit.factors
                                                           if f.name not in (x, y)}})
        p = fit.predict(pts, alpha=band.alpha)
        inside = ((p[f"{band.interval}_low"] <= target) & (target <= p[f"{band.interval}_high"])).to_numpy()
        if inside.any():
            ax.contourf(X, Y, inside.reshape(X.shape).astype(float), levels=[0.5, 1.5], colors="white", alpha=0.35)
            ax.contour(X, Y, inside.reshape(X.shape).astype(float), levels=[0.5], colors="white", linewidths=0.9,
                       linestyles=":")
        ax.plot([], [], color="white", lw=6, alpha=0.6,
                label=f"{100 * (1 - band.alpha):g} % {'predictive' if band.interval == 'pi' else 'credible'} band")
    has_target = bool(Z.min() <= target <= Z.max())
    if has_target:
        ax.contour(X, Y, Z, levels=[target], colors="#e74c3c", linewidths=2.2)
        ax.plot([], [], color="#e74c3c", lw=2.2, label=f"target contour {target:g}")
    else:  # say why there is none, on the plot
        ax.text(0.5, 0.5, f"no target contour:\n{target:g} is outside the predicted\nrange {Z.min():.4g} .. {Z.max():.4g}"
                          f" on this slice", transform=ax.transAxes, ha="center", va="center", fontsize=8,
                color="white", bbox=dict(facecolor="#c0392b", alpha=0.75, edgecolor="none"))
    if runs is not None and len(runs):
        first = runs["point_type"].astype(str) == "initial" if "point_type" in runs.columns else np.zeros(len(runs), bool)
        ax.plot(runs.loc[first, x], runs.loc[first, y], "s", mfc="#ecf0f1", mec="k", ms=5, label="initial runs")
        ax.plot(runs.loc[~first, x], runs.loc[~first, y], "o", mfc="#f39c12", mec="k", ms=5, label="adaptive runs")
        for row in runs.loc[~first].itertuples(index=False):
            d = row._asdict()
            ax.annotate(str(d["run"]), (d[x], d[y]), fontsize=6, xytext=(3, 3), textcoords="offset points",
                        color="white")
    elif design:
        dp = _design_points(fit, x, y, others)
        if dp is not None and len(dp):
            dp = dp[_inside(dp[x], dp[y], X, Y)]
            for on, style, label in ((True, dict(mfc="k"), "design points (on this slice)"),
                                     (False, dict(mfc="none"), "design points (other slices)")):
                sub = dp[dp["on_slice"] == on]
                if len(sub):
                    ax.plot(sub[x], sub[y], "o", mec="k", ms=4, clip_on=False, zorder=5, **style, label=label)
                    for _, row in sub[sub["size"] > 1].iterrows():  # replicated points: their count
                        ax.annotate(str(int(row["size"])), (row[x], row[y]), fontsize=6, xytext=(3, 3),
                                    textcoords="offset points", color="k")
    if curve is not None and len(curve):
        c = np.asarray(curve, dtype=float)
        if _inside(c[:, 0], c[:, 1], X, Y).any():
            ax.plot(c[:, 0], c[:, 1], color="white", lw=1, ls="--", label=f"solution set ({target:g})")
    if solutions is not None and len(solutions):
        sol = solutions[_inside(solutions[x], solutions[y], X, Y)]
        if len(sol):
            ax.plot(sol[x], sol[y], "o", mfc="none", mec="white", ms=6, label="ranked solutions")
    ax.set_xlim(X.min(), X.max())
    ax.set_ylim(Y.min(), Y.max())
    # a point outside the frame gets no marker and no legend entry
    if mark and _inside([mark[x]], [mark[y]], X, Y)[0]:
        ax.plot([mark[x]], [mark[y]], "*", color="#f1c40f", mec="k", ms=14, label=mark_label)
    if reference and _inside([reference[x]], [reference[y]], X, Y)[0]:
        ax.plot([reference[x]], [reference[y]], "D", color="#e67e22", mec="k", ms=7, label=reference_label)
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.xaxis.set_major_locator(MaxNLocator(5))
    return cs, has_target


def contour_plot(fit, x: str, y: str, others: Mapping[str, float], target: float, curve: np.ndarray | None = None,
                 solutions: pd.DataFrame | None = None, mark: Mapping[str, float] | None = None,
                 mark_label: str = "chosen", reference: Mapping[str, float] | None = None,
                 reference_label: str = "study's optimum", box=None, band=None, runs: pd.DataFrame | None = None,
                 design: bool = True):
    """Contours of the fitted surface over factors `x`, `y` (others held at `others`), the
    target contour drawn thick (or, when the target is outside the predicted range of the
    slice, a note on the plot saying so), the design points projected on the plane (filled on
    this slice, hollow on others, replicates counted; `design=False` leaves them out), the
    inversion's curve, solutions and a marked point. `box` ((x0, x1), (y0, y1)) zooms into part
    of the design range, widened to keep `mark` inside; the reference point, solutions and
    curve outside the frame are left out, legend entries with them. For a Gaussian process,
    `band` (an `analysis.stats.gp.ContourBand`) shades the settings whose interval holds the target
    and draws its edges; `runs` (a design's runs: `x`, `y`, ``run``, ``point_type``) marks the
    runs, initial ones as squares, the others numbered in run order."""
    box = _keep_in_box(fit, x, y, box, [mark])
    fig, ax = subplots(figsize=(5.6, 4.6))
    _, has_target = _contour_axes(fig, ax, fit, x, y, others, target, curve, solutions, mark, mark_label,
                                        reference, reference_label, box, band, runs, design)
    held = ", ".join(f"{k} = {v:.4g}" for k, v in others.items() if k not in (x, y))
    ax.set_title(f"{fit.response}: " + (f"target contour {target:g} in red" if has_target else
                                         f"no target contour ({target:g} out of range)")
                 + (f" ({held})" if held else "") + (" - zoomed" if box is not None else ""), fontsize=9)
    if ax.get_legend_handles_labels()[1]:
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, frameon=False)
    fig.tight_layout()
    return fig


def contour_slices(fit, x: str, y: str, others: Mapping[str, float], target: float, slice_factor: str,
                   levels: Sequence[float] | None = None, mark: Mapping[str, float] | None = None,
                   mark_label: str = "chosen"):
    """Contour plots over `x`, `y` at several levels of `slice_factor` (default its low, centre
    and high), side by side on one colour scale, each with its target contour (or the reason for
    none) and the design points of its slice; `mark` is drawn on the slice that holds it."""
    fmap = {f.name: f for f in fit.factors}
    if slice_factor not in fmap or slice_factor in (x, y):
        raise ValueError(f"slice factor {slice_factor!r} must be a factor other than {x!r} and {y!r}")
    f = fmap[slice_factor]
    levels = [f.low, f.centre, f.high] if levels is None else [float(v) for v in levels]
    grids = [_grid(fit, x, y, {**others, slice_factor: v})[2] for v in levels]
    lo, hi = min(float(g.min()) for g in grids), max(float(g.max()) for g in grids)
    shared = np.linspace(lo, hi, 15)
    fig, axes = subplots((4.2 * len(levels) + 1.2, 4.4), 1, len(levels), squeeze=False)
    for ax, v in zip(axes[0], levels):
        held = {**others, slice_factor: v}
        m = mark if mark and slice_factor in mark and abs(float(mark[slice_factor]) - v) <= 1e-9 * (f.high - f.low) \
            else None
        cs, has = _contour_axes(fig, ax, fit, x, y, held, target, mark=m, mark_label=mark_label,
                                colorbar=False, levels=shared)
        ax.set_title(f"{slice_factor} = {v:.4g}" + ("" if has else " (no target contour)"), fontsize=9)
    fig.subplots_adjust(bottom=0.22, top=0.86, left=0.06, right=0.9, wspace=0.3)
    fig.colorbar(cs, cax=fig.add_axes([0.92, 0.24, 0.012, 0.6]), label=fit.response)
    handles, labels = [], []
    for ax in axes[0]:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    fig.legend(handles, labels, fontsize=7, loc="lower center", ncol=4, frameon=False)
    fig.suptitle(f"{fit.response} at {len(levels)} levels of {slice_factor}: target {target:g} in red", fontsize=10)
    return fig


def zoom_box(fit, x: str, y: str, curve: np.ndarray, points=(), margin: float = 0.5):
    """A box around the solution curve (and `points`), `margin` of its size on each side, inside
    the design range; None when it would cover most of the range anyway."""
    fx = {f.name: f for f in fit.factors}
    pts = np.vstack([np.asarray(curve, dtype=float)] + [np.array([[p[x], p[y]]]) for p in points if p])
    out = []
    for k, name in enumerate((x, y)):
        lo, hi = float(pts[:, k].min()), float(pts[:, k].max())
        pad = max(margin * (hi - lo), 0.05 * (fx[name].high - fx[name].low))
        out.append((max(fx[name].low, lo - pad), min(fx[name].high, hi + pad)))
    area = np.prod([(b - a) / (fx[n].high - fx[n].low) for (a, b), n in zip(out, (x, y))])
    return None if area > 0.5 else tuple(out)


def surface3d_plot(fit, x: str, y: str, others: Mapping[str, float], target: float,
                   mark: Mapping[str, float] | None = None):
    """The fitted surface in 3-D over `x`, `y`, the target level as a plane, a marked point."""
    X, Y, Z = _grid(fit, x, y, others, n=41)
    fig = Figure(figsize=(6, 4.8))
    ax = fig.add_subplot(projection="3d")
    ax.plot_surface(X, Y, Z, cmap="viridis", alpha=0.85, linewidth=0)
    ax.plot_surface(X, Y, np.full_like(Z, target), color="#e74c3c", alpha=0.25)
    if Z.min() <= target <= Z.max():
        cs = Figure().add_subplot().contour(X, Y, Z, levels=[target])
        for seg in cs.allsegs[0]:
            ax.plot(seg[:, 0], seg[:, 1], np.full(len(seg), target), color="#c0392b", lw=2)
    if mark:
        zm = fit.predict(pd.DataFrame([{**others, **mark}]))["predicted"].iloc[0]
        ax.scatter([mark[x]], [mark[y]], [zm], color="#f1c40f", edgecolor="k", s=60, depthshade=False)
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.xaxis.set_major_locator(MaxNLocator(4))
    ax.yaxis.set_major_locator(MaxNLocator(4))
    ax.set_zlabel(fit.response)
    ax.set_title(f"surface, target plane {target:g}", fontsize=9)
    fig.tight_layout()
    return fig


def validation_plot(validation: pd.DataFrame, response: str, target: float, predicted: float | None = None,
                    pi: Sequence | None = None, study: float | None = None):
    """Validation runs (one point per packing), their mean, the target, the model's prediction."""
    fig, ax = subplots(figsize=(5.2, 3.4))
    y = validation[response].to_numpy(dtype=float)
    ax.plot(validation["run"], y, "o", color="#2c3e50", label="validation runs")
    ax.axhline(y.mean(), color="#2c3e50", lw=1, label=f"mean {y.mean():.4g}")
    ax.axhline(target, **_TARGET_STYLE, label=f"physical {target:g}")
    if predicted is not None:
        ax.axhline(predicted, color="#27ae60", lw=1, ls=":", label=f"predicted {predicted:.4g}")
        if pi is not None and None not in pi:
            ax.axhspan(pi[0], pi[1], color="#27ae60", alpha=0.1, label="95 % prediction interval")
    if study is not None:
        ax.axhline(study, color="#8e44ad", lw=1, ls="-.", label=f"study's simulation {study:g}")
    ax.set_xlabel("validation run (packing)")
    ax.set_ylabel(response)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.02, 0.5), frameon=False)
    fig.tight_layout()
    return fig


def curves_plot(curves: Mapping[str, pd.DataFrame], x: str, y: str, point: Mapping[str, float] | None = None,
                title: str = ""):
    """Solution curves of several models in one (x, y) plane, with a reference point."""
    fig, ax = subplots(figsize=(5.8, 4.2))
    for name, c in curves.items():
        if len(c):
            ax.plot(c[x], c[y], lw=1.5, label=name)
    if point:
        ax.plot([point[x]], [point[y]], "*", color="#f1c40f", mec="k", ms=14, label="study's optimum")
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def angle_series_plot(series: Mapping[str, pd.DataFrame]):
    """Angle time series of DEM runs (t [s], angle [deg]), one line per run."""
    fig, ax = subplots(figsize=(6, 3.2))
    for name, s in series.items():
        cols = list(s.columns)
        ax.plot(s[cols[0]], s[cols[1]], lw=1, label=name)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("angle [deg]")
    ax.grid(alpha=0.3)
    if 0 < len(series) <= 8:
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def band_fraction_plot(history: pd.DataFrame, tolerance: float | None = None):
    """An adaptive design's progress, one point per batch: the share of the box inside the
    target contour's band and the largest posterior sd inside it, against the runs so far."""
    fig, axes = subplots((8.4, 3.2), 1, 2)
    n = history["n_runs"].to_numpy(dtype=float)
    ax = axes[0]
    ax.plot(n, 100 * history["band_fraction"].to_numpy(dtype=float), "-o", color="#2c3e50", ms=4)
    if tolerance:
        ax.axhline(100 * tolerance, **_TARGET_STYLE, label=f"tolerance {100 * tolerance:g} %")
        ax.legend(fontsize=7)
    ax.set_xlabel("runs so far")
    ax.set_ylabel("band fraction [% of the box]")
    ax.set_title("Band of the target contour", fontsize=10)
    ax = axes[1]
    sd = pd.to_numeric(history["band_sd_max"], errors="coerce").to_numpy(dtype=float)
    ax.plot(n, sd, "-o", color="#8e44ad", ms=4)
    ax.set_xlabel("runs so far")
    ax.set_ylabel("largest posterior sd in the band")
    ax.set_title("Uncertainty left on the contour", fontsize=10)
    for a in axes:
        a.xaxis.set_major_locator(MaxNLocator(integer=True))
        a.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def gp_diagnostics_plot(fit, loo_predicted: Sequence | None = None):
    """A Gaussian process's checks: predicted against actual (at the runs, and left out: the
    cross-validated predictions `loo_predicted` when given, else the fit's closed-form ones),
    and the standardised leave-one-out residuals ``(y_i - mu_-i) / sigma_-i`` (R&W eq. 5.12,
    hyperparameters held) against run order and on a normal probability plot."""
    fig, axes = subplots((12, 3.8), 1, 3)
    y = np.asarray(fit.y, dtype=float)
    loo = np.asarray(fit.loo_predicted if loo_predicted is None else loo_predicted, dtype=float)
    ax = axes[0]
    ax.plot(y, fit.fitted, "o", ms=4, color="#2c3e50", label="fitted at the runs")
    ax.plot(y, loo, "^", ms=4, mfc="none", color="#c0392b", label="left out (LOO)")
    lo, hi = float(np.nanmin([y.min(), np.nanmin(loo)])), float(np.nanmax([y.max(), np.nanmax(loo)]))
    ax.plot([lo, hi], [lo, hi], color="k", lw=0.8)
    ax.set_xlabel("actual")
    ax.set_ylabel("predicted")
    ax.set_title("Predicted vs actual", fontsize=10)
    ax.legend(fontsize=7)
    r = np.asarray(fit.loo_resid, dtype=float) / np.asarray(fit.loo_sd, dtype=float)
    ax = axes[1]
    ax.plot(np.arange(1, len(r) + 1), r, "o", ms=4, color="#2c3e50")
    ax.axhline(0, color="k", lw=0.8)
    for v in (-2, 2):
        ax.axhline(v, color="#c0392b", lw=0.8, ls=":")
    ax.set_xlabel("run (design order)")
    ax.set_ylabel("standardised LOO residual")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_title("Standardised LOO residuals", fontsize=10)
    ax = axes[2]
    (osm, osr), (slope, icpt, _) = stats.probplot(r, dist="norm")
    ax.plot(osr, osm, "o", ms=4, color="#2c3e50")
    xs = np.array([min(osr), max(osr)])
    ax.plot(xs, xs, color="#c0392b", lw=1, label="N(0, 1)")
    probs = np.array([1, 5, 10, 20, 30, 50, 70, 80, 90, 95, 99])
    ax.set_yticks(stats.norm.ppf(probs / 100))
    ax.set_yticklabels([f"{p:g}" for p in probs])
    ax.set_xlabel("standardised LOO residual")
    ax.set_ylabel("normal % probability")
    ax.set_title("Normal plot (LOO)", fontsize=10)
    ax.legend(fontsize=7)
    for a in axes:
        a.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def gp_profile_plot(fit, target: float, runs: pd.DataFrame | None = None, mark: Mapping[str, float] | None = None,
                    alpha: float = 0.05, n: int = 201):
    """A Gaussian process over ONE factor: its mean with the credible (mean) and predictive (new
    run) intervals, the target line, the runs and a marked point."""
    (f,) = fit.factors
    x = np.linspace(f.low, f.high, n)
    p = fit.predict(pd.DataFrame({f.name: x}), alpha=alpha)
    fig, ax = subplots(figsize=(5.6, 3.8))
    ax.fill_between(x, p["pi_low"], p["pi_high"], color="#3498db", alpha=0.15, label=f"{100 * (1 - alpha):g} % predictive")
    ax.fill_between(x, p["ci_low"], p["ci_high"], color="#3498db", alpha=0.35, label=f"{100 * (1 - alpha):g} % credible")
    ax.plot(x, p["predicted"], color="#2c3e50", lw=1.5, label="posterior mean")
    ax.axhline(target, **_TARGET_STYLE, label=f"target {target:g}")
    if runs is not None and len(runs):
        ax.plot(runs[f.name], runs[fit.response], "o", ms=4, color="#f39c12", mec="k", label="runs")
    if mark and f.name in mark:
        ax.axvline(mark[f.name], color="#f1c40f", lw=1.2, label="chosen")
    ax.set_xlabel(f.name)
    ax.set_ylabel(fit.response)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def interaction_plot(fit, x: str, trace: str, others: Mapping[str, float] | None = None, n: int = 41,
                     alpha: float = 0.05):
    """Design-Expert's interaction graph: the response against `x` (coded -1..+1 as natural
    values) with `trace` at its low and high level, each line with its 100(1-alpha) %
    confidence band; the other factors at `others` (default the design centre)."""
    fmap = {f.name: f for f in fit.factors}
    for name in (x, trace):
        if name not in fmap or not fmap[name].is_numeric:
            raise ValueError(f"{name!r} is not a numeric factor of the fit")
    held = {f.name: (others or {}).get(f.name, f.centre if f.is_numeric else f.levels[0]) for f in fit.factors}
    xs = np.linspace(fmap[x].low, fmap[x].high, n)
    fig, ax = subplots(figsize=(5.2, 3.9))
    for level, colour in ((fmap[trace].low, "#2c3e50"), (fmap[trace].high, "#c0392b")):
        pts = pd.DataFrame({**{k: [v] * n for k, v in held.items()}, x: xs, trace: [level] * n})
        p = fit.predict(pts, alpha=alpha)
        ax.plot(xs, p["predicted"], color=colour, lw=1.6, label=f"{trace} = {level:g}")
        if p["ci_low"].notna().all():
            ax.fill_between(xs, p["ci_low"].astype(float), p["ci_high"].astype(float), color=colour, alpha=0.15)
    rest = ", ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}" for k, v in held.items()
                     if k not in (x, trace))
    ax.set_title(f"Interaction {x} x {trace}" + (f" ({rest})" if rest else "")
                 + f"; bands: {100 * (1 - alpha):g} % CI", fontsize=9)
    ax.set_xlabel(x)
    ax.set_ylabel(fit.response)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def cube_plot(fit, factors: Sequence[str] | None = None, others: Mapping[str, float] | None = None):
    """Design-Expert's cube graph: the predicted response at the eight corners (coded +/-1) of
    three numeric factors (default the first three), the others at `others` (default centre)."""
    names = list(factors) if factors is not None else [f.name for f in fit.factors if f.is_numeric][:3]
    fmap = {f.name: f for f in fit.factors}
    if len(names) != 3 or any(n not in fmap or not fmap[n].is_numeric for n in names):
        raise ValueError(f"a cube plot needs three numeric factors of the fit, got {names}")
    held = {f.name: (others or {}).get(f.name, f.centre if f.is_numeric else f.levels[0]) for f in fit.factors}
    corners = np.array([[a, b, c] for c in (-1, 1) for b in (-1, 1) for a in (-1, 1)], dtype=float)
    pts = pd.DataFrame({**{k: [v] * 8 for k, v in held.items()},
                        **{n: fmap[n].to_natural(corners[:, i]) for i, n in enumerate(names)}})
    pred = fit.predict(pts)["predicted"].to_numpy()
    # oblique projection: the third axis drawn up and to the right
    proj = np.column_stack([corners[:, 0] + 0.45 * corners[:, 2], corners[:, 1] + 0.35 * corners[:, 2]])
    fig, ax = subplots(figsize=(5.2, 4.4))
    for i in range(8):
        for j in range(i + 1, 8):
            if np.sum(corners[i] != corners[j]) == 1:  # an edge of the cube
                ax.plot(proj[[i, j], 0], proj[[i, j], 1], color="k", lw=0.8)
    for (px, py), v in zip(proj, pred):
        ax.annotate(f"{v:.4g}", (px, py), ha="center", va="center", fontsize=9,
                    bbox=dict(boxstyle="round,pad=0.25", facecolor="#ecf0f1", edgecolor="k", lw=0.6))
    f0, f1, f2 = (fmap[n] for n in names)
    ax.text(-0.45, -1.7, f"{names[0]}: {f0.low:g} .. {f0.high:g} (left to right)", ha="center", fontsize=8)
    ax.text(-1.8, -0.35, f"{names[1]}: {f1.low:g} .. {f1.high:g} (bottom to top)", ha="center", va="center",
            rotation=90, fontsize=8)
    ax.text(1.5, -1.0, f"{names[2]}: {f2.low:g} (front) .. {f2.high:g} (back)", ha="left", fontsize=8, rotation=38)
    ax.set_xlim(-2.0, 2.4)
    ax.set_ylim(-1.9, 1.7)
    ax.set_axis_off()
    ax.set_title(f"Cube: predicted {fit.response}", fontsize=9)
    fig.tight_layout()
    return fig


def fds_plot(evaluations: Mapping[str, object] | object):
    """Fraction-of-design-space graph (Zahran, Anderson-Cook & Myers 2003) of one design
    evaluation (`doe.evaluate_design`) or several by name: the scaled prediction variance below
    which each fraction of the region lies."""
    evs = evaluations if isinstance(evaluations, Mapping) else {getattr(evaluations, "design", "design"): evaluations}
    fig, ax = subplots(figsize=(5.2, 3.9))
    for name, ev in evs.items():
        if not ev.fds:
            continue
        frac, spv = zip(*ev.fds)
        ax.plot(frac, spv, lw=1.6, label=f"{name} ({ev.n_runs} runs, {ev.model})")
    ax.set_xlabel("fraction of design space")
    ax.set_ylabel("scaled prediction variance n x'(X'X)^-1 x")
    ax.set_title("Fraction of design space", fontsize=9)
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[1]:
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


REGIME_MARKERS = {"slipping": ("x", "tab:red"), "slumping": ("s", "tab:blue"), "rolling": ("o", "tab:green"),
                  "cascading": ("^", "tab:purple")}


def regime_point(result: Mapping) -> tuple | None:
    """(preset, settled bulk fill, seed-wall static friction, regime, angle [deg]) of one DEM run
    (``seedcal simulate --json`` / a run folder's result.json); None without a settled fill or
    a wall friction."""
    prm = result["params"]
    fill = (result.get("bed") or {}).get("fill_ratio")
    slip = (prm.get("slip_criterion") or {}).get("settled")
    mu = slip["wall_friction"] if slip else None
    if mu is None:
        wall = prm["drum"]["wall"]
        pairs = prm["interactions"].get("pairs", {})
        mu = next((pairs[k]["static_friction"] for k in (f"seed-{wall}", f"{wall}-seed") if k in pairs), None)
    if fill is None or mu is None:
        return None
    return prm.get("preset"), float(fill), float(mu), result["regime"], float(result["angle_deg"])


def regime_map_plot(points: Sequence[tuple], targets: Sequence[float] = (38.0, 38.6, 49.0),
                    title: str = "Rotating drum: rigid-bed slip boundary and DEM regimes"):
    """The drum's regime map: `dem_core.slip`'s rigid-segment boundary (the wall friction a bed
    at bulk fill f needs to stand at each target angle; below a curve a rigid bed slips first)
    over fill and seed-wall friction, with DEM runs (`regime_point` tuples) marked by regime."""
    from dem_core.slip import critical_wall_friction
    fills = np.linspace(0.05, 0.95, 181)
    fig, ax = subplots(figsize=(6.4, 4.4))
    for t, ls in zip(targets, (":", "-", "--")):
        ax.plot(fills, [critical_wall_friction(f, t) for f in fills], ls, color="k", lw=1.2,
                label=f"slip boundary at {t:g} deg")
    seen = set()
    for _preset, fill, mu, regime, _angle in points:
        m, c = REGIME_MARKERS.get(regime, ("o", "grey"))
        ax.scatter([fill], [mu], marker=m, color=c, s=36, label=None if regime in seen else f"DEM: {regime}",
                   zorder=3)
        seen.add(regime)
    ax.axvline(0.30, color="grey", lw=0.8, alpha=0.6)
    ax.text(0.305, 0.02, "30 % bulk", color="grey", fontsize=8)
    ax.set_xlabel("settled bulk fill ratio [-]")
    ax.set_ylabel("seed-wall static friction [-]")
    ax.set_xlim(0.05, 0.95)
    ax.set_ylim(0, 0.7)
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    return fig
