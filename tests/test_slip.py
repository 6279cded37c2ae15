"""dem_core.slip: the rigid-bed slip criterion against an independent quadrature, its closed
forms, and the drum set-up's criterion as `simulate_drum` records it."""
import math

import numpy as np
import pytest

from dem_core import slip as S
from dem_core.presets import load_config
from dem_core.simulate import drum_slip_criterion
from seedcal.errors import InputError


def _segment_by_quadrature(fill, n=400_001):
    """(fill, r_s / R) of the circle segment below a horizontal chord, integrated over thin strips
    (independent of the closed forms in dem_core.slip): the chord's height d is found for `fill`."""
    y = np.linspace(-1.0, 1.0, n)
    w = 2.0 * np.sqrt(np.clip(1.0 - y * y, 0.0, None))      # strip width at height y (R = 1)
    dy = y[1] - y[0]
    area = np.cumsum(w) * dy
    k = int(np.searchsorted(area, fill * math.pi))
    centroid = abs(float(np.sum(y[:k] * w[:k]) * dy / (np.sum(w[:k]) * dy)))
    return area[k] / math.pi, centroid


@pytest.mark.parametrize("fill", [0.1, 0.3, 0.5, 0.74])
def test_centroid_radius_matches_a_quadrature_of_the_segment(fill):
    f, rs = _segment_by_quadrature(fill)
    assert f == pytest.approx(fill, abs=1e-4)
    assert S.centroid_radius_ratio(fill) == pytest.approx(rs, rel=1e-3)


def test_closed_forms_at_half_fill_and_the_inverse():
    # half full: eps = pi/2 and the semicircle's centroid at 4 R / (3 pi)
    assert S.segment_half_angle(0.5) == pytest.approx(math.pi / 2, abs=1e-12)
    assert S.centroid_radius_ratio(0.5) == pytest.approx(4 / (3 * math.pi), rel=1e-12)
    for fill in (0.2, 0.3, 0.5, 0.7):
        mu = S.critical_wall_friction(fill, 38.6)
        assert S.slip_angle_deg(fill, mu) == pytest.approx(38.6, abs=1e-9)
    # deeper beds need less wall friction for the same angle; a wall above r_s/R never lets it slip
    mus = [S.critical_wall_friction(f, 39.0) for f in (0.2, 0.3, 0.5, 0.7)]
    assert all(a > b for a, b in zip(mus, mus[1:]))
    assert S.slip_angle_deg(0.7, 0.32) is None


def test_the_studys_baseline_slips_below_the_target_and_a_deep_bed_does_not():
    low = S.slip_criterion(0.30, 0.32, 38.6)
    assert not low.flows and low.slip_angle_deg == pytest.approx(32.13, abs=0.01)
    deep = S.slip_criterion(0.72, 0.32, 38.6)
    assert deep.flows and deep.slip_angle_deg is None
    assert "SLIPPING" in low.note and "SLIPPING" not in deep.note
    assert set(low.to_dict()) >= {"critical_wall_friction", "slip_angle_deg", "flows", "note"}


@pytest.mark.parametrize("args", [(0.0, 0.3, 30), (1.0, 0.3, 30), (0.3, -0.1, 30), (0.3, 0.3, 95),
                                  (float("nan"), 0.3, 30)])
def test_bad_input_is_refused(args):
    with pytest.raises(InputError):
        S.slip_criterion(*args)


def test_a_solid_fill_is_judged_at_its_estimated_bulk_fill():
    bulk = drum_slip_criterion(load_config("smoke", sets=["drum.fill_basis=bulk"]))
    solid = drum_slip_criterion(load_config("smoke", sets=["drum.fill_basis=solid", "drum.fill_ratio=0.3",
                                                           "drum.packing_fraction=0.42"]))
    assert bulk.fill_ratio == pytest.approx(0.30) and not bulk.flows
    assert solid.fill_ratio == pytest.approx(0.3 / 0.42) and solid.flows
    assert bulk.wall_friction == pytest.approx(0.32)   # the study's seed-304 static friction
    default = drum_slip_criterion(load_config("smoke"))   # the presets read 30 % as solid volume
    assert default.fill_ratio == pytest.approx(0.30 / 0.50) and default.flows


def test_minimum_fill_is_where_the_criterion_binds():
    f = S.minimum_fill(0.32, 38.6)
    assert S.critical_wall_friction(f, 38.6) == pytest.approx(0.32, rel=1e-9)
    assert 0.3 < f < 0.45          # the study's 30 % bulk fill is below it: the bed slips
    assert S.slip_criterion(0.30, 0.32, 38.6).minimum_fill == pytest.approx(f)
    assert f"{f:.2f}" in S.slip_criterion(0.30, 0.32, 38.6).advice


def test_regime_map_reads_committed_dem_runs_and_draws_the_boundary():
    """analysis.report.plots.regime_point on committed DEM results (benchmarks/results/table9) and the
    map drawn from them: the boundary curve at each target plus one marker per run."""
    import json
    from pathlib import Path

    from analysis.report.plots import regime_map_plot, regime_point
    root = Path(__file__).resolve().parents[1] / "benchmarks" / "results" / "table9"
    runs = sorted(root.glob("*/run-*/result.json"))
    pts = [regime_point(json.loads(f.read_text())) for f in runs]
    assert runs and all(p is not None for p in pts)
    for f, (_preset, fill, mu, regime, angle) in zip(runs, pts):
        r = json.loads(f.read_text())
        assert fill == r["bed"]["fill_ratio"] and regime == r["regime"] and angle == r["angle_deg"]
        assert mu == 0.32          # the study's seed-304 friction, in every Table 9 run
    fig = regime_map_plot(pts, targets=(38.6, 49.0))
    ax = fig.axes[0]
    assert len(ax.lines) == 2 + 1 and len(ax.collections) == len(pts)   # two boundaries, the 30 % bulk line
    fills, mus = ax.lines[0].get_data()
    i = int(np.searchsorted(fills, 0.30))
    assert mus[i] == pytest.approx(S.critical_wall_friction(fills[i], 38.6))
