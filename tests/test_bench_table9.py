"""benchmarks/bench_table9.py without a DEM run: its comparison, fed Table 9 itself, must give
back Table 10 (data/table10_anova.csv) and a perfect match; every reading is a valid set-up."""
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
import bench_table9 as B  # noqa: E402
sys.path.pop(0)


def test_table9_through_the_comparison_gives_table10_back():
    t9 = B.table9()
    runs = t9.assign(table9_deg=t9["angle_deg"], table9_printed_deg=t9["angle_deg_printed"])
    c = B.compare(runs)
    assert c["corrected"]["rmse_deg"] == 0 and c["corrected"]["slope"] == pytest.approx(1.0)
    assert c["printed"]["rmse_deg"] == pytest.approx(0.70 / 17 ** 0.5)   # run 5: 40.86 against 40.16
    fit = B.fit_against_table10(runs)
    for row in fit["anova"]:   # Table 10 prints 2-4 significant digits
        assert row["ss"] == pytest.approx(row["ss_table10"], rel=0.01, abs=1e-3), row["source"]
    # (run 5 as Table 10 needs it: Equation 2's F = 3.74 exactly; 3.83 with the printed 40.16)
    assert fit["F_effect_ratio"] == pytest.approx(1.0, abs=0.002) and fit["F_effect_within_30_percent"]
    assert B.fit_against_table10(runs.iloc[:16]) is None          # the fit needs all 17 points


def test_every_reading_is_a_valid_configuration_and_the_plan_is_table9():
    from dem_core.presets import load_config, parse_set
    for r in B.readings().values():
        load_config("smoke", sets=[parse_set(x) for x in ["interactions.pairs=single_factor", *r["set"]]])
        assert r["description"]
    plan = B.plan()
    assert list(plan["run"]) == list(range(1, 18)) and set(B.parameter_keys().values()) <= set(plan.columns)
    assert list(B.plan([3, 16])["run"]) == [3, 16]


def _fake_committed_run(folder: Path, run: int, angle: float, regime: str = "cascading") -> None:
    import json
    keys = B.parameter_keys()
    t9 = B.table9().set_index("run")
    pairs = {}
    for s in B.SYMBOLS:
        _, pair, prop = keys[s].split(".")
        pairs.setdefault(pair, {})[prop] = float(t9.loc[run, s])
    d = folder / f"run-{run:05d}"
    d.mkdir(parents=True)
    (d / "result.json").write_text(json.dumps({
        "params": {"config": {"pairs": pairs, "engine": {"tangential_limit": "coulomb_capped"}}},
        "angle_deg": angle, "angle_mean_deg": angle - 1.0, "regime": regime, "wall_s": 1.0,
        "bed": {"fill_ratio": 0.7}}))
    (d / "angle_series.csv").write_text("# a series\nt_s,bed_rotation\n0,0.9\n1,0.95\n")


def test_beside_table10_of_table9_itself_is_table10(tmp_path):
    # Table 9 (run 5 as Table 10 needs it) gives Equation 2's coefficients and Table 10's
    # statistics in the seedcal column; the steady mean, 1 deg lower, only a lower intercept
    t9 = B.table9().set_index("run")
    for run in range(1, 18):
        _fake_committed_run(tmp_path / "exact", run, float(t9.loc[run, "angle_deg"]))
    (tmp_path / "few").mkdir()
    _fake_committed_run(tmp_path / "few", 1, 40.0)
    t = B.beside_table10(tmp_path, "exact").set_index("")
    for term in ("Intercept", "F", "E*G", "F^2"):
        row = t.loc[f"{term} (coded) [deg]"]
        assert row["seedcal's angle"] == pytest.approx(row["Table 10 / Equation 2"], abs=0.006)
    assert t.loc["Intercept (coded) [deg]", "steady mean"] == pytest.approx(46.69 - 1.0, abs=0.006)
    assert t.loc["G (coded) [deg]", "Table 10 / Equation 2"] == "-"       # struck out of Equation 2
    assert t.loc["pred_r2", "seedcal's angle"] == pytest.approx(t.loc["pred_r2", "Table 10 / Equation 2"], abs=0.001)
    assert t.loc["pure error SS", "seedcal's angle"] == pytest.approx(1.23, abs=0.01)
    with pytest.raises(SystemExit, match="1 of Table 9's 17 runs"):
        B.beside_table10(tmp_path, "few")


def test_committed_summary_of_table9_itself_is_a_perfect_fit(tmp_path):
    t9 = B.table9().set_index("run")
    for run in range(1, 18):                       # a set-up that reproduces Table 9 exactly
        _fake_committed_run(tmp_path / "exact", run, float(t9.loc[run, "angle_deg"]))
    for run in (1, 16):                            # and one 2 deg high at two points, one slipping
        _fake_committed_run(tmp_path / "high", run, float(t9.loc[run, "angle_deg"]) + 2.0,
                            regime="slipping" if run == 16 else "cascading")
    s = B.committed_summary(tmp_path).set_index("set-up")
    assert s.loc["exact", "runs"] == 17 and s.loc["exact", "flowed"] == 17
    assert s.loc["exact", "RMSE"] == pytest.approx(0.0, abs=1e-12)
    assert s.loc["exact", "RMSE (steady mean)"] == pytest.approx(1.0)
    assert s.loc["exact", "RMSE less bias (steady mean)"] == pytest.approx(0.0, abs=1e-9)   # a constant 1 deg
    assert s.loc["exact", "F effect / Eq. 2"] == pytest.approx(1.0, abs=0.002)
    assert s.loc["exact", "F effect / Eq. 2 (steady mean)"] == pytest.approx(1.0, abs=0.002)   # 1 deg lower
    centre = [45.82, 47.16, 47.18, 46.60, 46.70]                   # Table 9's five centre runs
    assert s.loc["exact", "centre SD"] == pytest.approx(float(np.std(centre, ddof=1)))
    assert s.loc["high", "flowed"] == 1 and s.loc["high", "bias"] == pytest.approx(2.0)
    assert s.loc["high", "RMSE"] == pytest.approx(2.0) and s.loc["high", "RMSE less bias"] == pytest.approx(0.0, abs=1e-9)
    assert s.loc["high", "F effect / Eq. 2"] is None or pd.isna(s.loc["high", "F effect / Eq. 2"])
    # one pair, both runs 2 deg high: the pair's F effect is Table 9's own over that pair
    assert s.loc["high", "F pairs"] == 1
    assert s.loc["high", "F effect from pairs / Table 9's pairs"] == pytest.approx(1.0)
    assert s.loc["high", "F effect from pairs / Table 9's pairs (steady mean)"] == pytest.approx(1.0)
    assert s.loc["high", "F effect from pairs / Eq. 2"] == pytest.approx((48.18 - 38.06) / 2 / B._equation2()["F"])
    table = B.committed_table(tmp_path)
    assert table.count("\n") == 2 + 17 + 2 - 1 and "| high | 16 |" in table


def test_f_effect_from_the_four_matched_pairs_is_the_fits_f_coefficient():
    t9 = B.table9()
    runs = t9.assign(table9_deg=t9["angle_deg"], table9_printed_deg=t9["angle_deg_printed"])
    est, n = B.f_effect_from_pairs(runs)
    coef = {c["term"]: c["coded"] for c in B.fit_against_table10(runs)["coefficients"]}
    assert n == 4 and est == pytest.approx(coef["F"], abs=1e-9)
    assert est == pytest.approx(3.74, abs=0.005)                   # Equation 2's F
    one = runs[runs["run"].isin([1, 16, 3])]                        # one pair (G = 0.01) and the centre
    est1, n1 = B.f_effect_from_pairs(one)
    assert n1 == 1 and est1 == pytest.approx((48.18 - 38.06) / 2)
    assert B.f_effect_from_pairs(runs[runs["run"].isin([3, 7])]) == (None, 0)


def test_paired_differences_of_two_committed_set_ups(tmp_path):
    t9 = B.table9().set_index("run")
    shifts = {1: 1.0, 3: 2.0, 16: 3.0}
    for run, d in shifts.items():
        _fake_committed_run(tmp_path / "base", run, float(t9.loc[run, "angle_deg"]))
        _fake_committed_run(tmp_path / "changed", run, float(t9.loc[run, "angle_deg"]) + d)
    _fake_committed_run(tmp_path / "base", 5, 40.0)               # not in the other set-up: left out
    per, summary = B.paired_differences(tmp_path, "base", "changed")
    assert per["run"].tolist() == [1, 3, 16]
    assert per["difference (angle)"].tolist() == pytest.approx([1.0, 2.0, 3.0])
    s = summary.set_index("definition")
    assert s.loc["angle", "pairs"] == 3 and s.loc["angle", "mean difference [deg]"] == pytest.approx(2.0)
    assert s.loc["angle", "s.e. [deg]"] == pytest.approx(1.0 / np.sqrt(3))
    assert s.loc["angle", "paired t p"] == pytest.approx(0.0742, abs=1e-3)   # t = 2 sqrt(3), 2 df
    with pytest.raises(SystemExit, match="no committed runs"):
        B.paired_differences(tmp_path, "base", "absent")
