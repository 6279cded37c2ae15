"""Joint calibration over drum conditions (analysis.calibration.joint).

Reference: the synthetic law of analysis/evaluators/synthetic.py, whose true parameters are
known by construction (the measured angles below are the law's own values at them). A single
condition's inversion leaves a curve; the conditions together recover the truth. Table 2's
rows: data/table2_external_factor_angles.csv as printed in the study.
"""
import json

import pandas as pd
import pytest

from analysis.parameters import FreeParameter
from analysis.study import study_evaluator
from analysis.cli import main
from analysis.calibration.joint import calibrate_joint, load_conditions
from analysis.evaluators.synthetic import SyntheticDrumEvaluator
from seedcal.errors import InputError

TRUTH = {"pairs.seed-304.rolling_friction": 0.012, "pairs.seed-seed.static_friction": 0.35,
         "pairs.seed-seed.rolling_friction": 0.015}


def _conditions(rows, sd=None):
    ev = SyntheticDrumEvaluator()
    frame = pd.DataFrame(rows, columns=["speed_rpm", "wall", "fill_percent"])
    frame["angle_deg"] = [ev.angle(TRUTH, {"drum.rpm": r, "drum.wall": w, "drum.fill_ratio": f / 100})
                          for r, w, f in rows]
    if sd is not None:
        frame["angle_sd_deg"] = sd
    return frame


def test_table2_conditions():
    cond, notes = load_conditions("table2")
    # Table 2: 11 of its 21 runs are the confectionary seed (runs 1 2 3 6 9 11 12 14 15 16 20)
    assert list(cond["source"]) == [f"Table 2 run {r}" for r in (1, 2, 3, 6, 9, 11, 12, 14, 15, 16, 20)]
    r11 = cond[cond["source"] == "Table 2 run 11"].iloc[0]   # 10 r/min, Q235, 30 %: 36.20
    assert (r11["drum.rpm"], r11["drum.wall"], r11["drum.fill_ratio"], r11["angle_deg"]) == (10.0, "Q235", 0.30, 36.20)
    assert "angle_sd_deg" not in cond.columns and "SD not published" in notes[0]


def test_two_conditions_pin_down_what_one_leaves_a_curve(tmp_path):
    cond = _conditions([(5, "304", 30), (15, "304", 30)])
    r = calibrate_joint(tmp_path / "j", SyntheticDrumEvaluator(), cond, fixed={"E": 0.012})
    assert r.free == ("F", "G") and r.design_name == "box_behnken" and len(r.design) == 17
    # the truth back (the law is quadratic in the parameters, so the fitted surfaces are exact)
    assert r.estimate["F"] == pytest.approx(0.35, abs=1e-8)
    assert r.estimate["G"] == pytest.approx(0.015, abs=1e-8)
    assert r.identifiable and r.rank == 2 and "identifiable" in r.identifiability
    # each condition alone: a curve of solutions, not a point
    assert [p["identifiable"] for p in r.per_condition] == [False, False]
    assert [p["set_dimension"] for p in r.per_condition] == [1, 1]
    assert all(p["ranges"]["G"][1] - p["ranges"]["G"][0] > 0.005 for p in r.per_condition)
    # invert()'s exact joint inversion (as many conditions as free parameters) agrees
    assert r.intersection.identifiable
    assert r.intersection.x == pytest.approx([0.35, 0.015], abs=1e-7)
    assert r.residuals["residual"].abs().max() < 1e-9
    d = json.loads((tmp_path / "j" / "joint.json").read_text())
    assert d["estimate"]["F"] == pytest.approx(0.35, abs=1e-8) and d["identifiable"] is True
    # resumed: every condition's campaign already complete
    again = calibrate_joint(tmp_path / "j", SyntheticDrumEvaluator(), cond, fixed={"E": 0.012})
    assert [s["evaluated"] for s in again.evaluator["stages"]] == [0, 0]
    assert again.estimate == r.estimate


def test_the_conditions_are_fitted_on_the_calibrated_response(tmp_path):
    """Each condition's quadratic is fitted to the response the main calibration fits (the
    evaluator's default_response): angles 2 deg lower on a response 2 deg lower give the truth."""
    from lower_angle import OFFSET_DEG, LowerAngle
    cond = _conditions([(5, "304", 30), (15, "304", 30)])
    cond["angle_deg"] = cond["angle_deg"] - OFFSET_DEG
    r = calibrate_joint(tmp_path / "j", LowerAngle(), cond, fixed={"E": 0.012})
    assert r.estimate["F"] == pytest.approx(0.35, abs=1e-8) and r.estimate["G"] == pytest.approx(0.015, abs=1e-8)
    assert "simulated angle: angle_lower_deg" in r.notes


def test_weighted_with_intervals_and_three_parameters(tmp_path):
    # a second fill breaks the speed-only degeneracy (the law's docstring); SD 0.1 deg each
    cond = _conditions([(5, "304", 30), (10, "304", 30), (15, "304", 30), (10, "304", 35), (15, "304", 35)], sd=0.1)
    r = calibrate_joint(tmp_path / "j", SyntheticDrumEvaluator(), cond)
    assert r.free == ("E", "F", "G") and r.weighted and r.dof == 2 and r.rank == 3
    for name, key in (("E", "pairs.seed-304.rolling_friction"), ("F", "pairs.seed-seed.static_friction"),
                      ("G", "pairs.seed-seed.rolling_friction")):
        assert r.estimate[name] == pytest.approx(TRUTH[key], abs=1e-7)
        lo, hi = r.ci[name]
        assert lo < TRUTH[key] < hi
    assert r.chi2 < 1e-12 and r.intersection is None   # more conditions than parameters: least squares only
    est = r.to_frame()
    assert list(est["parameter"]) == ["E", "F", "G"] and est["se"].notna().all()


def test_speed_alone_does_not_identify_three_parameters(tmp_path):
    cond = _conditions([(5, "304", 30), (10, "304", 30), (15, "304", 30)])
    r = calibrate_joint(tmp_path / "j", SyntheticDrumEvaluator(), cond)
    # in the law every sensitivity is linear in the speed: three speeds span two directions
    assert r.rank == 2 and not r.identifiable and r.ci == {}
    assert r.identifiability.startswith("not identifiable: the 3 condition(s) determine only 2 of the 3")
    assert r.residuals["residual"].abs().max() < 1e-9      # a point of the solution line, not the truth


def test_bad_input(tmp_path):
    ev = SyntheticDrumEvaluator()
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    with pytest.raises(InputError, match="empty"):
        calibrate_joint(tmp_path / "a", ev, empty)
    header = tmp_path / "header.csv"
    header.write_text("speed_rpm,wall,fill_percent,angle_deg\n")
    with pytest.raises(InputError, match="no conditions"):
        calibrate_joint(tmp_path / "a", ev, header)
    with pytest.raises(InputError, match="cannot set 'drum.diameter_m'"):
        calibrate_joint(tmp_path / "b", ev, pd.DataFrame({"speed_rpm": [10], "drum.diameter_m": [0.2],
                                                          "angle_deg": [38.0]}))
    with pytest.raises(InputError, match="drum.wall='PMMA'"):
        calibrate_joint(tmp_path / "c", ev, pd.DataFrame({"wall": ["PMMA"], "angle_deg": [30.0]}))
    with pytest.raises(InputError, match="knows no drum conditions"):
        calibrate_joint(tmp_path / "d", study_evaluator(noise=False), "table2")
    bad = tmp_path / "bad.csv"
    bad.write_text("speed_rpm,wall,fill_percent,angle_deg\n10,304,30,38.6\n10,304,30,x\n")
    with pytest.raises(InputError, match=r"row 2, column 'angle_deg'"):
        load_conditions(bad)
    bad.write_text("speed_rpm,wall,colour,angle_deg\n10,304,red,38.6\n")
    with pytest.raises(InputError, match="column 'colour'"):
        load_conditions(bad)
    with pytest.raises(InputError, match="no such file"):
        load_conditions(tmp_path / "none.csv")
    with pytest.raises(InputError, match="at least two"):
        calibrate_joint(tmp_path / "e", ev, "table2",
                        parameters=[FreeParameter("E", "pairs.seed-304.rolling_friction", "", (0.01, 0.03), 0.02)])


def test_cli_conditions(tmp_path, capsys):
    f = tmp_path / "cond.csv"
    _conditions([(5, "304", 30), (15, "304", 30)]).to_csv(f, index=False)
    assert main(["calibrate", "--conditions", str(f), "--evaluator", "synthetic", "--fix", "E=0.012",
                 "--dir", str(tmp_path / "cal"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["estimate"]["G"] == pytest.approx(0.015, abs=1e-8) and out["identifiable"] is True
    assert (tmp_path / "cal" / "5_joint" / "joint.json").is_file()
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    assert main(["calibrate", "--conditions", str(empty), "--evaluator", "synthetic",
                 "--dir", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("seedcal calibrate: --conditions") and "\n" not in err
