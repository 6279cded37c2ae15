"""The study's step 4.3.6, seed-wall rolling friction from single-factor sweeps (analysis.calibration.wall_rolling).

References: the study's Table 2 (physical angles, data/table2_external_factor_angles.csv as
printed), its 4.3.6 results 0.011 / 0.010 (data/calibrated_parameters.toml), the closed-form
crossing of the synthetic law (analysis/evaluators/synthetic.py's docstring, solved by hand
below), and Fieller's closed-form inverse-prediction interval for a straight line (Draper &
Smith, Applied Regression Analysis, 3rd ed., section 3.2: the roots in x of
(y0 - a - b x)^2 = t^2 s^2 (1/n + (x - xbar)^2 / Sxx)).
"""
import json
import math

import numpy as np
import pytest
from scipy.stats import t as student_t

from analysis.study import study_evaluator
from analysis.cli import main
from analysis.evaluators.synthetic import SyntheticDrumEvaluator
from lower_angle import LowerAngle
from analysis.calibration.wall_rolling import calibrate_wall_rolling, crossing, fixed_parameters, study_wall_targets
from seedcal.errors import InputError


def test_physical_angles_come_from_table2():
    t = study_wall_targets(["Q235", "ABS"])
    # Table 2, run 11: Confectionary Sunflower Seeds, 10 r/min, Q235, 30 %: 36.20
    assert t["Q235"]["angle_deg"] == 36.20 and t["Q235"]["source"] == "Table 2 run 11"
    assert (t["Q235"]["speed_rpm"], t["Q235"]["fill_percent"]) == (10.0, 30.0)
    # Table 2 has no ABS row at 10 r/min, 30 %; run 6 (10 r/min, ABS, 35 %): 35.92, at ITS fill
    assert t["ABS"]["angle_deg"] == 35.92 and t["ABS"]["source"] == "Table 2 run 6"
    assert (t["ABS"]["speed_rpm"], t["ABS"]["fill_percent"]) == (10.0, 35.0)
    assert "no confectionary row for ABS" in t["ABS"]["note"]
    with pytest.raises(InputError, match="PMMA.*--angle PMMA=DEG"):
        study_wall_targets(["PMMA"])


def test_fixed_parameters_default_to_the_study_and_read_a_calibration(tmp_path):
    held, src = fixed_parameters()
    # data/calibrated_parameters.toml: seed-304 0.012, seed-seed static 0.31, rolling 0.010 (section 4.3.4)
    assert held == {"pairs.seed-304.rolling_friction": 0.012, "pairs.seed-seed.static_friction": 0.31,
                    "pairs.seed-seed.rolling_friction": 0.010}
    assert "calibrated_parameters.toml" in src
    d = tmp_path / "cal"
    d.mkdir()
    (d / "calibration.json").write_text(json.dumps({
        "parameters": [{"name": "E", "key": "pairs.seed-304.rolling_friction"},
                       {"name": "F", "key": "pairs.seed-seed.static_friction"},
                       {"name": "G", "key": "pairs.seed-seed.rolling_friction"}],
        "chosen": {"E": 0.0131, "F": 0.322, "G": 0.01}, "constants": {"pairs.seed-seed.restitution": 0.43},
        "evaluator": {"spec": "study"}}))
    held, src = fixed_parameters(d)
    assert held == {"pairs.seed-304.rolling_friction": 0.0131, "pairs.seed-seed.static_friction": 0.322,
                    "pairs.seed-seed.rolling_friction": 0.01, "pairs.seed-seed.restitution": 0.43}
    with pytest.raises(InputError, match="no calibration.json"):
        fixed_parameters(tmp_path)
    # a key the evaluator does not take (the synthetic law has no restitution): named
    with pytest.raises(InputError, match="pairs.seed-seed.restitution"):
        calibrate_wall_rolling(tmp_path / "w", SyntheticDrumEvaluator(), calibration=d, walls=["Q235"])
    saved = json.loads((d / "calibration.json").read_text())
    saved["constants"] = {}
    (d / "calibration.json").write_text(json.dumps(saved))
    r = calibrate_wall_rolling(tmp_path / "w", SyntheticDrumEvaluator(), calibration=d, walls=["Q235"],
                               angles={"Q235": 35.5})
    assert r.fixed == {"pairs.seed-304.rolling_friction": 0.0131, "pairs.seed-seed.static_friction": 0.322,
                       "pairs.seed-seed.rolling_friction": 0.01}
    assert r["Q235"].rolling_friction == pytest.approx(_law_root(35.5, "Q235", 10.0, 0.30, ss=0.322, rs=0.01),
                                                       abs=1e-12)
    assert any("calibrated with evaluator study, the sweeps run on synthetic" in n for n in r.notes)


def _law_root(target, wall, rpm, fill, ss=0.31, rs=0.010):
    """The synthetic law solved by hand for the wall's rolling friction (its docstring)."""
    dn = rpm - 10
    offset = {"304": 0.0, "Q235": -1.0, "ABS": -3.0}[wall]
    rest = (37 + 0.5 * dn + 0.2 * (100 * fill - 30) + offset + 20 * (1 - 0.06 * dn) * (1 + 3 * (fill - 0.3)) * (ss - 0.4)
            + 120 * (1 + 0.08 * dn) * (rs - 0.02) - 1500 * (rs - 0.02) ** 2)
    return 0.02 + (target - rest) / (150 * (1 + 0.05 * dn))


def test_noiseless_sweep_meets_the_closed_form_root(tmp_path):
    # angles chosen inside the swept range of the law (the study's angles lie above it)
    r = calibrate_wall_rolling(tmp_path / "w", SyntheticDrumEvaluator(), angles={"Q235": 35.5, "ABS": 33.0})
    for wall, target in (("Q235", 35.5), ("ABS", 33.0)):
        w = r[wall]
        assert w.condition == {"drum.wall": wall, "drum.rpm": 10.0, "drum.fill_ratio": 0.30}
        assert w.rolling_friction == pytest.approx(_law_root(target, wall, 10.0, 0.30), abs=1e-12)
        assert w.crossing["coefficients"][1] == pytest.approx(150.0, rel=1e-10)   # S_w at 10 r/min
        assert len(w.runs) == 5 and sorted(w.runs["rolling_friction"]) == [0.01, 0.02, 0.03, 0.04, 0.05]
    # the study's published answers are kept beside seedcal's (data/calibrated_parameters.toml)
    assert r["Q235"].study_value == 0.011 and r["ABS"].study_value == 0.010
    d = json.loads((tmp_path / "w" / "walls.json").read_text())
    assert [w["wall"] for w in d["walls"]] == ["Q235", "ABS"] and d["walls"][0]["study_value"] == 0.011
    assert list(r.to_frame()["wall"]) == ["Q235", "ABS"] and len(r.to_frame("runs")) == 10
    assert "Q235" in r.summary() and "the study: 0.011" in r.summary()


def test_table2_angles_at_their_own_conditions(tmp_path):
    """Default angles: Q235 36.20 at 10 r/min 30 %; ABS 35.92 at 10 r/min 35 % (the sweep runs there)."""
    r = calibrate_wall_rolling(tmp_path / "w", SyntheticDrumEvaluator(), levels=[0.01, 0.03, 0.05, 0.07, 0.09])
    assert r["ABS"].condition["drum.fill_ratio"] == pytest.approx(0.35)
    for wall, (target, fill) in {"Q235": (36.20, 0.30), "ABS": (35.92, 0.35)}.items():
        assert r[wall].target["angle_deg"] == target
        assert r[wall].rolling_friction == pytest.approx(_law_root(target, wall, 10.0, fill), abs=1e-12)
    assert any("no confectionary row for ABS" in n for n in r["ABS"].notes)


def test_fieller_interval_of_a_noisy_sweep(tmp_path):
    ev = SyntheticDrumEvaluator(noise_sd=0.4)
    r = calibrate_wall_rolling(tmp_path / "w", ev, walls=["Q235"], angles={"Q235": 35.5}, repeats=3)
    runs = r["Q235"].runs
    x, y = runs["rolling_friction"].to_numpy(), runs["angle_deg"].to_numpy()
    n = len(x)
    b, a = np.polyfit(x, y, 1)
    s2 = float(np.sum((y - a - b * x) ** 2) / (n - 2))
    xb, sxx = x.mean(), float(np.sum((x - x.mean()) ** 2))
    tq = student_t.ppf(0.975, n - 2)
    y0 = 35.5
    roots = np.sort(np.roots([b * b - tq ** 2 * s2 / sxx, -2 * b * (y0 - a) + 2 * tq ** 2 * s2 * xb / sxx,
                              (y0 - a) ** 2 - tq ** 2 * s2 * (1 / n + xb ** 2 / sxx)]).real)
    c = r["Q235"].crossing
    assert c["value"] == pytest.approx((y0 - a) / b, rel=1e-9)
    assert (c["ci_low"], c["ci_high"]) == (pytest.approx(roots[0], rel=1e-8), pytest.approx(roots[1], rel=1e-8))
    assert c["df"] == n - 2 and c["residual_sd"] == pytest.approx(math.sqrt(s2))
    # resumed: nothing evaluated again, the same numbers
    again = calibrate_wall_rolling(tmp_path / "w", ev, walls=["Q235"], angles={"Q235": 35.5}, repeats=3)
    assert again["Q235"].campaign["evaluated"] == 0 and again["Q235"].crossing == c


def test_crossing_methods_and_unreachable():
    x = np.array([0.01, 0.02, 0.03, 0.04, 0.05])
    y = 30 + 400 * x - 2000 * x ** 2          # exact quadratic, increasing on the range
    # 30 + 400 x - 2000 x^2 = 38  ->  x = (400 - sqrt(400^2 - 4 * 2000 * 8)) / 4000 = 0.0276393...
    root = (400 - math.sqrt(400 ** 2 - 4 * 2000 * 8)) / 4000
    assert crossing(x, y, 38.0, method="quadratic")["value"] == pytest.approx(root, abs=1e-12)
    lin = crossing(x, y, 38.0, method="interpolate")
    assert x[1] < lin["value"] < x[2] and lin["ci_low"] is None
    out = crossing(x, y, 60.0)
    assert out["value"] is None and not out["reachable"] and out["closest"] == pytest.approx(0.05)
    assert "not extrapolated" in out["notes"][0]
    with pytest.raises(InputError, match="method"):
        crossing(x, y, 38.0, method="cubic")
    with pytest.raises(InputError, match="at least 3 distinct"):
        crossing([0.01, 0.02], [1.0, 2.0], 1.5, method="quadratic")


def test_bad_input(tmp_path):
    with pytest.raises(InputError, match="knows no drum conditions"):
        calibrate_wall_rolling(tmp_path / "a", study_evaluator(noise=False))
    ev = SyntheticDrumEvaluator()
    with pytest.raises(InputError, match="--angle PVC: not one of the walls"):
        calibrate_wall_rolling(tmp_path / "b", ev, angles={"PVC": 30.0})
    with pytest.raises(InputError, match="at least two distinct"):
        calibrate_wall_rolling(tmp_path / "c", ev, levels=[0.01, 0.01])
    with pytest.raises(InputError, match="not one of 304, Q235, ABS"):
        calibrate_wall_rolling(tmp_path / "d", ev, walls=["PMMA"], angles={"PMMA": 30.0})
    with pytest.raises(InputError, match="repeats"):
        calibrate_wall_rolling(tmp_path / "e", ev, repeats=0)


def test_cli_walls_stage(tmp_path, capsys):
    d = tmp_path / "cal"
    assert main(["calibrate", "--stage", "walls", "--evaluator", "synthetic", "--dir", str(d), "--angle", "Q235=35.5",
                 "--angle", "ABS=33", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    q = next(w for w in out["walls"] if w["wall"] == "Q235")
    assert q["rolling_friction"] == pytest.approx(_law_root(35.5, "Q235", 10.0, 0.30), abs=1e-12)
    assert (d / "4_walls" / "walls.json").is_file()
    # the study's surface knows no walls: one line, exit 2
    assert main(["calibrate", "--stage", "walls", "--evaluator", "study", "--dir", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("seedcal calibrate:") and "knows no drum conditions" in err and "\n" not in err
    assert main(["calibrate", "--stage", "walls", "--evaluator", "synthetic", "--dir", str(tmp_path / "y"),
                 "--angle", "Q235"]) == 2
    assert "--angle" in capsys.readouterr().err


@pytest.mark.validate
def test_dem_wall_stage_tiny_preset(tmp_path):
    """The stage on the DEM (smoke cut to 0.3 s filling and 1 s turning): each wall's runs are
    drums with that wall, the crossing (or its absence) is stated; nothing asserted about the
    angle (not tuned). Two levels per wall keep it to four simulations."""
    from analysis.evaluators.dem import DrumEvaluator
    from doe.campaign_store import CampaignStore
    tiny = tmp_path / "tiny.toml"
    tiny.write_text("[time]\nfill_s = 0.3\nspin_up_s = 0.2\nduration_s = 1.0\n")
    r = calibrate_wall_rolling(tmp_path / "w", DrumEvaluator("smoke", tiny), levels=[0.01, 0.05])
    for w in r.walls:
        assert w.campaign["runs"] == 2 and "slipping" in w.runs.columns
        with CampaignStore.open(w.campaign["folder"], readonly=True) as store:   # the drum had this wall
            assert f",drum.wall={w.wall}," in store.meta["evaluator_spec"]
        assert w.crossing["value"] is not None or w.crossing["closest"] is not None
    print(r.summary())


def test_the_sweep_matches_the_calibrated_response(tmp_path):
    """The wall stage matches the physical angle with the response the main calibration fits
    (the evaluator's default_response: the DEM's steady mean), or the one given."""
    r = calibrate_wall_rolling(tmp_path / "w", LowerAngle(), walls=["Q235"], angles={"Q235": 33.5})
    # 33.5 on a response 2 deg below the law is the law's own root for 35.5
    assert r["Q235"].rolling_friction == pytest.approx(_law_root(35.5, "Q235", 10.0, 0.30), abs=1e-12)
    assert "simulated angle: angle_lower_deg" in r["Q235"].notes
    plain = calibrate_wall_rolling(tmp_path / "p", LowerAngle(), walls=["Q235"], angles={"Q235": 35.5},
                                   response="angle_deg")
    assert plain["Q235"].rolling_friction == pytest.approx(r["Q235"].rolling_friction, abs=1e-12)
    with pytest.raises(InputError, match="--response 'nope'"):
        calibrate_wall_rolling(tmp_path / "x", LowerAngle(), walls=["Q235"], response="nope")
