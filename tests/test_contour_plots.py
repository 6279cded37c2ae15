"""Contour plots (issue 29): the target contour or the reason for none, the design points, the
chosen point inside the frame, no legend entry for points off it, slices over a third factor."""
import numpy as np
import pytest

from analysis.report import plots
from analysis.stats.rsm import fit_response_surface
from seedcal.data import load_table


@pytest.fixture(scope="module")
def fit():
    return fit_response_surface(load_table("table9_bbd_angles"), "angle_deg", ["E", "F", "G"])


def _labels(fig):
    ax = fig.axes[0]
    return ax.get_legend_handles_labels()[1], [t.get_text() for t in ax.texts], ax


def test_target_contour_drawn_and_labelled(fit):
    labels, texts, ax = _labels(plots.contour_plot(fit, "E", "F", {"G": 0.01}, 38.6))
    assert "target contour 38.6" in labels and not any("no target contour" in t for t in texts)


def test_no_target_contour_says_why(fit):
    fig = plots.contour_plot(fit, "E", "F", {"G": 0.02}, 30.0)
    labels, texts, ax = _labels(fig)
    assert "target contour 30" not in labels
    assert any("no target contour" in t and "outside the predicted" in t for t in texts)
    assert "no target contour" in ax.get_title()


def test_design_points_overlaid_with_replicates_counted(fit):
    labels, texts, ax = _labels(plots.contour_plot(fit, "E", "F", {"G": 0.02}, 38.6))
    assert "design points (on this slice)" in labels and "design points (other slices)" in labels
    assert "5" in texts  # the five centre runs at (0.02, 0.4)
    labels, _, _ = _labels(plots.contour_plot(fit, "E", "F", {"G": 0.02}, 38.6, design=False))
    assert not any(lab.startswith("design points") for lab in labels)


def test_chosen_point_kept_inside_a_zoom(fit):
    mark = {"E": 0.012, "F": 0.31, "G": 0.01}
    fig = plots.contour_plot(fit, "E", "F", {"G": 0.01}, 38.6, mark=mark, box=((0.015, 0.03), (0.35, 0.5)))
    labels, _, ax = _labels(fig)
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    assert x0 <= mark["E"] <= x1 and y0 <= mark["F"] <= y1 and "chosen" in labels


def test_points_outside_the_frame_have_no_legend_entry(fit):
    far = {"E": 0.05, "F": 0.31}
    labels, _, _ = _labels(plots.contour_plot(fit, "E", "F", {"G": 0.01}, 38.6, reference=far))
    assert "study's optimum" not in labels
    labels, _, _ = _labels(plots.contour_plot(fit, "E", "F", {"G": 0.01}, 38.6, reference={"E": 0.012, "F": 0.31}))
    assert "study's optimum" in labels


def test_slices_over_the_third_factor(fit):
    fig = plots.contour_slices(fit, "E", "F", {"G": 0.01}, 38.6, "G")
    axes = [a for a in fig.axes if a.get_title().startswith("G = ")]
    assert [a.get_title().split(" (")[0] for a in axes] == ["G = 0.01", "G = 0.02", "G = 0.03"]
    # the target is reached only at the low level of G (the predicted range is above 38.6 elsewhere)
    grid_min = [fit.predict({"E": e, "F": 0.3, "G": g})["predicted"].iloc[0] for e, g in ((0.01, 0.02), (0.01, 0.03))]
    assert min(grid_min) > 38.6 and "no target contour" in axes[1].get_title()
    assert "no target contour" not in axes[0].get_title()
    with pytest.raises(ValueError):
        plots.contour_slices(fit, "E", "F", {}, 38.6, "E")
    assert plots.figure_png(fig)[:4] == b"\x89PNG"


def test_interaction_and_cube_plots(fit):
    fig = plots.interaction_plot(fit, "F", "G")
    ax = fig.axes[0]
    assert ax.get_legend_handles_labels()[1] == ["G = 0.01", "G = 0.03"]
    lo, hi = (line.get_ydata() for line in ax.get_lines()[:2])
    ref = fit.predict({"E": 0.02, "F": 0.3, "G": 0.01})["predicted"].iloc[0]
    assert lo[0] == pytest.approx(ref)
    cube = plots.cube_plot(fit)
    shown = sorted(float(t.get_text()) for t in cube.axes[0].texts if t.get_text().replace(".", "").isdigit())
    import itertools
    import pandas as pd
    corners = pd.DataFrame(list(itertools.product((0.01, 0.03), (0.3, 0.5), (0.01, 0.03))), columns=["E", "F", "G"])
    expect = sorted(float(f"{v:.4g}") for v in fit.predict(corners)["predicted"])
    assert shown == expect
    with pytest.raises(ValueError):
        plots.cube_plot(fit, ["E", "F"])


def test_fds_plot_and_power():
    """The FDS graph plots the evaluation's curve; power matches the noncentral t test."""
    from scipy import stats

    from doe import Factor, evaluate_design, full_factorial
    ev = evaluate_design(full_factorial([Factor(n, -1, 1) for n in "ABC"]), model="linear")
    fig = plots.fds_plot(ev)
    line = fig.axes[0].get_lines()[0]
    assert list(line.get_ydata()) == [v for _, v in ev.fds]
    pw = ev.power(signal_to_noise=2.0, alpha=0.05).set_index("term")["power"]
    df = ev.df["residual"]                                   # 8 runs, 4 columns: 4 df
    delta = (2.0 / 2) / np.sqrt(ev.coefficient_variance["A"])  # coefficient / its SE, sigma = 1
    t = stats.t.ppf(0.975, df)
    expect = stats.nct.sf(t, df, delta) + stats.nct.cdf(-t, df, delta)
    assert pw["A"] == pytest.approx(expect, rel=1e-9)
    assert "power at signal/noise 2" in ev.summary()
