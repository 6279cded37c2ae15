"""`seedcal calibrate` (analysis.calibration.workflow): the study's workflow end to end on the study's surface.

References (none computed by seedcal):
- the study's optimum E = 0.012, F = 0.31 at G = 0.010 for 38.6 deg (section 4.3.4, from
  data/calibrated_parameters.toml), its narrowed ranges (section 4.3.2, data/single_factor_levels.toml)
  and Equation 2's printed coefficients (data/equation2.toml);
- the target curve of the surface itself, solved here by brentq on the evaluator's polynomial
  (not through calibrate's fit or inversion);
- hand-computed linear interpolation for the narrowing rule.
"""
from __future__ import annotations

import html
import json
import math
import shutil

import numpy as np
import pandas as pd
import pytest
from scipy.optimize import brentq

from analysis.calibration.files import CalibrationIncomplete
from analysis.parameters import FreeParameter
from analysis.calibration.workflow import calibrate, narrow_range
from analysis.study import study_evaluator, study_parameters
from analysis.cli import main
from analysis.stats.surface import SurfaceEvaluator
from analysis.evaluators.registry import make_evaluator
from doe.campaign import campaign_status
from seedcal import data as sdata
from seedcal.errors import InputError


def _messages(err):
    """stderr without the progress lines (seedcal.progress) that calibrate logs when it is not a terminal."""
    import re
    return [ln for ln in err.splitlines() if not re.search(r" runs(, \d+ failed)?, overall \d+/\d+ runs", ln)]


def _strict(text):
    def bad(c):
        raise AssertionError(f"non-strict JSON constant {c}")
    return json.loads(text, parse_constant=bad)


@pytest.fixture(scope="module")
def study_fit_json(tmp_path_factory):
    """The study's fitted surface (full quadratic, Table 9 reconciled) as a `seedcal fit --json` file."""
    ev = study_evaluator(noise=False)
    fit = {"response": ev.response, "factors": {f.name: {k: v for k, v in f.to_dict().items() if k != "name"}
                                                for f in ev.factors},
           "coefficients": {"coded": dict(ev.coefficients)}}
    path = tmp_path_factory.mktemp("fit") / "study_fit.json"
    path.write_text(json.dumps(fit))
    return path


@pytest.fixture(scope="module")
def surface_run(study_fit_json, tmp_path_factory):
    ev = make_evaluator(f"surface:{study_fit_json}")
    d = tmp_path_factory.mktemp("cal") / "surface"
    return calibrate(d, ev, report=False), ev


# -- the narrowing rule ---------------------------------------------------------------------
def test_narrow_range_crossing_centred():
    # y = 30 + 20 x crosses 38.6 at x = 0.43 (hand: (38.6 - 30) / 20); windows of 3 levels that
    # contain it: 0.3..0.5 (centre 0.40, 0.03 away) and 0.4..0.6 (0.07 away) -> 0.3..0.5
    x = [0.2, 0.3, 0.4, 0.5, 0.6]
    r = narrow_range(x, [30 + 20 * v for v in x], 38.6)
    assert (r["low"], r["high"]) == (0.3, 0.5)
    assert r["bracketed"] and r["crossing"] == pytest.approx(0.43, abs=1e-12)


def test_narrow_range_not_reached_and_fixed_value():
    x = [0.01, 0.02, 0.03, 0.04, 0.05]
    y = [44.0, 45.0, 46.0, 47.0, 48.0]  # never 38.6: the window nearest it is the low end
    r = narrow_range(x, y, 38.6)
    assert (r["low"], r["high"]) == (0.01, 0.03) and not r["bracketed"] and r["crossing"] is None
    assert "not bracketed" in r["rule"]
    # nearest level in the middle of the sweep: the window centred on it (not the lowest that holds it)
    r = narrow_range([0.2, 0.3, 0.4, 0.5, 0.6], [33.1, 32.6, 37.2, 33.0, 33.2], 38.6)
    assert (r["low"], r["high"]) == (0.3, 0.5)
    # a factor fixed at 0.05 for the inversion keeps a window containing 0.05
    r = narrow_range(x, y, 38.6, must_contain=0.05)
    assert (r["low"], r["high"]) == (0.03, 0.05)
    with pytest.raises(InputError):
        narrow_range(x, y, 38.6, window=1)


# -- the study's surface recovers the study's optimum curve ---------------------------------
def test_surface_calibration_recovers_study_curve(surface_run):
    res, ev = surface_run
    sf = sdata.load_properties("single_factor_levels")["factors"]
    # section 4.3.2's narrowed ranges (E 0.01-0.03, F 0.30-0.50, G 0.01-0.03). With a fitted surface
    # the sweep is confined to the surface's own domain (Table 8), so this checks the plumbing of
    # the narrowing, not a choice the rule made freely.
    for name, d in sf.items():
        assert res.ranges[name] == pytest.approx((d["narrowed_low"], d["narrowed_high"]), abs=1e-12)
    # a quadratic refitted on a Box-Behnken over its own box is itself; its coefficients are
    # Equation 2's printed ones within half a unit of the printed last digit (data/equation2.toml:
    # 46.69, 0.64 E, 3.74 F, -0.74 EG, -1.07 FG, -1.52 F^2, -1.73 G^2; E*G is -0.7450, on the
    # rounding boundary)
    eq = sdata.load_properties("equation2")["coefficients"]
    for term, printed in eq.items():
        assert abs(float(res.fit.params_coded[term]) - printed) <= 0.005 + 1e-9, term
    # the inversion curve at G = 0.01 against the surface's own root in F (brentq on the evaluator)
    cal = sdata.load_properties("calibrated_parameters")
    E_s = cal["pairs"]["seed-304"]["rolling_friction"]   # 0.012
    F_s = cal["pairs"]["seed-seed"]["static_friction"]   # 0.31
    G = cal["optimization"]["G_fixed"]                   # 0.01
    T = cal["optimization"]["target_angle_deg"]          # 38.6
    assert res.fixed == {"G": G} and res.target["value"] == T
    curve = res.inversion.curve_frame().sort_values("E")
    for E in np.linspace(0.0101, 0.0200, 12):
        F_root = brentq(lambda F: ev.predict({"E": E, "F": F, "G": G})[0] - T, 0.3, 0.5, xtol=1e-14)
        assert np.interp(E, curve["E"], curve["F"]) == pytest.approx(F_root, abs=2e-5)
    F_at = float(np.interp(E_s, curve["E"], curve["F"]))
    # the study's E = 0.012 -> F = 0.316 on this surface (reproduce: nearest point 0.0121, 0.3161):
    # 0.006 above the published 0.31, i.e. it rounds to 0.32, not 0.31
    assert abs(F_at - F_s) < 0.01
    assert F_at == pytest.approx(0.3161, abs=6e-4)
    # the chosen point lies on the target and the noiseless validation repeats it
    assert res.validation_summary["predicted"] == pytest.approx(T, abs=1e-6)
    assert res.validation_summary["n"] == 5 and res.validation_summary["sd"] == pytest.approx(0.0, abs=1e-9)
    assert res.validation_summary["relative_error_percent"] == pytest.approx(0.0, abs=1e-5)
    # the study's own validation: 39.1 against 38.6 = +1.30 % (section 4.3.5: "less than 1.5 %")
    assert res.validation_summary["study_relative_error_percent"] == pytest.approx(100 * 0.5 / 38.6, rel=1e-12)
    assert not res.inversion.identifiable
    assert res.wall_s > 0   # measured, not bounded: the time depends on the machine's load
    _strict(json.dumps(res.to_dict(), allow_nan=False))


# -- resume after an interruption -----------------------------------------------------------
class _Interrupting:
    """The same evaluator (same identity), interrupted like Ctrl-C after `n` evaluations."""

    def __init__(self, inner, n):
        self.inner, self.n = inner, n
        for a in ("parameters", "parameter_kinds", "responses", "spec", "config", "factors"):
            setattr(self, a, getattr(inner, a))

    def __call__(self, params, seed):
        if self.n <= 0:
            raise KeyboardInterrupt
        self.n -= 1
        return self.inner(params, seed)


def test_interrupted_calibration_resumes_bitwise(tmp_path):
    ev = study_evaluator()  # with noise: every run's value depends on its own seed
    ref = calibrate(tmp_path / "ref", ev, report=False)
    d = tmp_path / "cut"
    for n in (4, 12):  # cut after 4 of 9 screening runs, then after the other 5 and 7 of 17 design runs
        with pytest.raises(KeyboardInterrupt):
            calibrate(d, _Interrupting(ev, n), report=False)
    res = calibrate(d, ev, report=False)
    assert res.stages["screening"]["evaluated"] == 0 and res.stages["design"]["evaluated"] == 17 - (12 - 5)
    for table in ("screening", "design", "validation"):
        pd.testing.assert_frame_equal(res.to_frame(table), ref.to_frame(table))
    assert res.chosen == ref.chosen
    again = calibrate(d, ev, report=False)
    assert all(s["evaluated"] == 0 for s in again.stages.values())


def test_failed_runs_stop_the_calibration(tmp_path):
    ev = study_evaluator(noise=False)

    class Failing(_Interrupting):
        def __call__(self, params, seed):
            if params["F"] > 0.45:
                raise RuntimeError("drum blew up")
            return self.inner(params, seed)

    with pytest.raises(CalibrationIncomplete, match="stage screening: 1 of 9 runs failed"):
        calibrate(tmp_path / "c", Failing(ev, 0), report=False)
    res = calibrate(tmp_path / "c", ev, report=False)  # the failed run is retried
    assert res.stages["screening"]["evaluated"] == 1


# -- bad input ------------------------------------------------------------------------------
def test_evaluator_without_the_free_parameters(tmp_path, capsys):
    other = {"response": "y", "factors": {n: {"kind": "numeric", "low": 0, "high": 1} for n in "ABC"},
             "coefficients": {"coded": {"Intercept": 1.0, "A": 1.0, "B": 0.5, "C": 0.1}}}
    path = tmp_path / "other.json"
    path.write_text(json.dumps(other))
    with pytest.raises(InputError, match="not the free parameter E"):
        calibrate(tmp_path / "c", SurfaceEvaluator(other), report=False)
    assert main(["calibrate", "--evaluator", f"surface:{path}", "--dir", str(tmp_path / "c2")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "takes parameters A, B, C" in err
    assert not (tmp_path / "c2").exists()


def test_unknown_preset_and_bad_options(tmp_path, capsys):
    s = ["--evaluator", "study,noise=0"]
    for argv in (["--evaluator", "study", "--preset", "quick"], ["--evaluator", "dem", "--preset", "nope"],
                 [*s, "--fix", "G"], [*s, "--fix", "G=0.2"], [*s, "--fix", "H=1"], [*s, "--target-sd", "-1"],
                 [*s, "--validation-repeats", "2"], ["--evaluator", "study,noise=x"], ["--evaluator", "nope:x"]):
        assert main(["calibrate", "--dir", str(tmp_path / "c"), *argv]) == 2, argv
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("seedcal calibrate: "), (argv, err)
    assert not (tmp_path / "c").exists()


def test_unreachable_target_keeps_the_runs(tmp_path, capsys):
    d = tmp_path / "c"
    assert main(["calibrate", "--dir", str(d), "--target", "70", "--evaluator", "study,noise=0",
                 "--if-unreachable", "error"]) == 2
    err = capsys.readouterr().err
    assert len(_messages(err)) == 1 and "not reachable" in err and "kept" in err
    for stage in ("1_screening", "2_design"):
        assert campaign_status(d / stage).complete
    assert "Not run: target 70: not reachable" in html.unescape((d / "report.html").read_text(encoding="utf-8"))
    # by default (--if-unreachable closest) it validates the closest achievable point and says so
    assert main(["calibrate", "--dir", str(d), "--target", "70", "--evaluator", "study,noise=0", "--no-report",
                 "--json"]) == 0
    out = _strict(capsys.readouterr().out)
    assert not out["inversion"]["reachable"] and out["validation_summary"]["n"] == 5
    # the closest point is the surface's maximum at G = 0.01 (brute force on the bare surface, 41 x 41 grid)
    ev = study_evaluator(noise=False)
    E, F = np.meshgrid(np.linspace(0.01, 0.03, 41), np.linspace(0.3, 0.5, 41))
    y = ev.predict(pd.DataFrame({"E": E.ravel(), "F": F.ravel(), "G": 0.01}))
    assert out["validation_summary"]["mean"] == pytest.approx(y.max(), abs=1e-9)
    assert out["chosen"] == pytest.approx({"E": E.ravel()[y.argmax()], "F": F.ravel()[y.argmax()], "G": 0.01})
    assert any("closest achievable point" in n for n in out["notes"])
    shutil.rmtree(d / "3_validation")  # validation at another point: a new validation stage
    # the same folder, the right target: the screening and design runs are reused
    assert main(["calibrate", "--dir", str(d), "--evaluator", "study,noise=0", "--no-report", "--json"]) == 0
    out = _strict(capsys.readouterr().out)
    assert out["stages"]["screening"]["evaluated"] == 0 and out["stages"]["design"]["evaluated"] == 0
    assert out["stages"]["validation"]["evaluated"] == 5
    # other stage-1/2 settings on the same folder are refused, nothing changed
    assert main(["calibrate", "--dir", str(d), "--evaluator", "study,noise=0", "--design", "central_composite"]) == 2
    assert "started with other settings (design" in capsys.readouterr().err


# -- the command line -------------------------------------------------------------------------
def test_default_calibrate_is_the_dem_on_smoke(tmp_path, monkeypatch, capsys):
    """A bare `seedcal calibrate` runs the DEM drum on its default preset, one worker per CPU,
    validating the closest point when the target is out of reach, and its banner says what the
    preset is. The calibration itself is replaced here (it takes minutes: see the validate test)."""
    import analysis.calibration.workflow as cal
    from analysis.calibration.defaults import cpu_count as _cpu_count
    from analysis.evaluators.dem import DEFAULT_PRESET, DrumEvaluator
    seen = {}

    class Done:
        def __init__(self, evaluator):
            self.evaluator = {"spec": evaluator.spec}

        def summary(self):
            return "(calibration replaced by the test)"

    def fake(directory, evaluator, **kw):
        seen.update(kw, evaluator=evaluator, directory=directory)
        return Done(evaluator)

    monkeypatch.setattr(cal, "calibrate", fake)
    monkeypatch.chdir(tmp_path)
    assert main(["calibrate"]) == 0
    out = capsys.readouterr().out
    assert isinstance(seen["evaluator"], DrumEvaluator) and seen["evaluator"].preset == DEFAULT_PRESET == "smoke"
    assert seen["workers"] == _cpu_count() and seen["if_unreachable"] == "closest"
    assert seen["directory"] == "calibration" and seen["target"] is None  # the study's 38.6 from data/
    assert "evaluator: dem,preset=smoke (the default: seedcal's DEM drum on preset smoke" in out
    assert "belong to that model, not to the seed" in out
    # a surface evaluator keeps one worker (no process start for a millisecond evaluation)
    assert main(["calibrate", "--evaluator", "study"]) == 0 and seen["workers"] == 1


def test_dem_evaluator_uses_the_default_preset(capsys):
    from analysis.evaluators.dem import DEFAULT_PRESET, DrumEvaluator
    ev = make_evaluator("dem")
    assert isinstance(ev, DrumEvaluator) and ev.preset == DEFAULT_PRESET
    # the study's free parameters by their configuration keys (data/single_factor_levels.toml)
    assert ev.parameters == tuple(p.key for p in study_parameters())
    # a constant held by --fix (another configuration key) is taken per run too
    assert ev.with_parameters(["pairs.seed-304.static_friction"]).parameters[-1] == "pairs.seed-304.static_friction"
    for spec, msg in (("dem,preset=nope", "unknown preset 'nope'"), ("dem,colour=red", "unknown option 'colour'"),
                      ("dem:x", "takes options")):
        with pytest.raises(InputError, match=msg):
            make_evaluator(spec)
    assert main(["calibrate", "--preset", "nope"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown preset 'nope'" in err


def test_help():
    with pytest.raises(SystemExit) as exc:
        main(["calibrate", "--help"])
    assert exc.value.code == 0


def test_free_parameter_validation():
    with pytest.raises(InputError, match="baseline"):
        FreeParameter("E", "pairs.seed-304.rolling_friction", "", (0.01, 0.02), 0.5)
    assert [p.name for p in study_parameters()] == ["E", "F", "G"]
    with pytest.raises(InputError, match="box_behnken needs 3"):
        calibrate("unused", study_evaluator(False), parameters=study_parameters()[:2], fixed={})


# -- the DEM (long: --validate) ---------------------------------------------------------------
@pytest.mark.validate
def test_dem_calibration_tiny_preset_states_its_validation_error(tmp_path):
    """The whole workflow on the DEM: the smoke preset cut to 0.3 s filling and 1 s turning.
    Nothing is asserted about the angle itself (the validation error is stated, not tuned)."""
    from analysis.evaluators.dem import DrumEvaluator
    tiny = tmp_path / "tiny.toml"
    tiny.write_text("[time]\nfill_s = 0.3\nspin_up_s = 0.2\nduration_s = 1.0\n")
    # on smoke the beds slip and 38.6 deg lies above the fitted surface (measured here 2026-12-12:
    # 29.8..33.4 deg at G = 0.01), so the closest achievable point is validated
    res = calibrate(tmp_path / "cal", DrumEvaluator("smoke", tiny), validation_repeats=3, if_unreachable="closest")
    v = res.validation_summary
    assert v["n"] == 3 and math.isfinite(v["relative_error_percent"])
    assert res.fidelity["kind"] == "dem" and res.fidelity["preset"] == "smoke"
    text = (tmp_path / "cal" / "report.html").read_text(encoding="utf-8")
    assert "relative error" in text and "snapshot_end.png" in text
    print(res.summary())


def test_two_free_parameters_ccd_with_a_constant(tmp_path):
    """E, F free on a face-centred CCD, G held at the study's 0.01 in every run (not designed):
    on the bare surface the curve is the same one (brentq on the surface, as above)."""
    ev = study_evaluator(noise=False)
    res = calibrate(tmp_path / "c", ev, parameters=study_parameters()[:2], fixed={"G": 0.01},
                    design="central_composite", report=False)
    assert res.constants == {"G": 0.01} and res.fixed == {} and len(res.design) == 13  # 4 + 4 + 5 centre
    curve = res.inversion.curve_frame().sort_values("E")
    F_root = brentq(lambda F: ev.predict({"E": 0.012, "F": F, "G": 0.01})[0] - 38.6, 0.3, 0.5, xtol=1e-14)
    assert np.interp(0.012, curve["E"], curve["F"]) == pytest.approx(F_root, abs=2e-5)
    assert "held in every run: G = 0.01" in res.summary()


def test_cli_exit_1_when_runs_fail(tmp_path, capsys, monkeypatch):
    import analysis.evaluators.registry as evs
    ev = study_evaluator(noise=False)

    class Failing(_Interrupting):
        def __call__(self, params, seed):
            raise RuntimeError("drum blew up")

    monkeypatch.setitem(evs._REGISTRY, "failing", lambda arg, options: Failing(ev, 0))
    assert main(["calibrate", "--evaluator", "failing", "--dir", str(tmp_path / "c")]) == 1
    err = capsys.readouterr().err
    assert len(_messages(err)) == 1 and "stage screening: 9 of 9 runs failed" in err and "drum blew up" in err


# -- the adaptive design stage (issue 7) ----------------------------------------------------
def test_adaptive_calibration_recovers_the_box_behnken_curve(surface_run, tmp_path, capsys):
    """`seedcal calibrate --design adaptive --evaluator study`: an adaptive campaign of the
    Box-Behnken's 17 runs (G = 0.01 in each), a Gaussian process and its inversion find the curve
    the Box-Behnken calibration finds (which is the surface's own root curve within 2e-5, above)."""
    d = tmp_path / "adaptive"
    assert main(["calibrate", "--design", "adaptive", "--evaluator", "study", "--dir", str(d), "--json"]) == 0
    out = _strict(capsys.readouterr().out)
    assert out["design_name"] == "adaptive" and out["inversion"]["reachable"] is True
    st = out["stages"]["design"]
    assert st["runs"] == 17 and st["adaptive"]["stopped"] == "budget"
    assert {r["G"] for r in out["design"]} == {0.01}          # the inversion's fixed value in every run
    assert out["report"] == str(d / "report.html")   # the GP's sections (tests/test_report.py)
    # the calibration's GP, refitted from its design runs with its settings (the same fit: it predicts
    # the validated point exactly as the calibration did)
    from analysis.stats.gp import fit_gaussian_process
    from doe.factors import Factor
    fit = fit_gaussian_process(pd.DataFrame(out["design"]), "angle_deg", [Factor("E", 0.01, 0.03), Factor("F", 0.3, 0.5)],
                               kernel="matern52", n_restarts=2)
    chosen = out["chosen"]
    assert fit.predict(pd.DataFrame([chosen]))["predicted"].iloc[0] == pytest.approx(
        out["validation_summary"]["predicted"], rel=1e-9)
    # every point of the Box-Behnken calibration's curve lies inside the GP's 95 % credible band
    # of the target contour (|mean - 38.6| <= 1.96 se; measured: at most 1.89 se)
    bbd, _ = surface_run
    curve = bbd.inversion.curve_frame()
    p = fit.predict(curve[["E", "F"]], alpha=0.05)
    assert ((p["ci_low"] <= 38.6) & (38.6 <= p["ci_high"])).all()
    # and the two curves agree in F within 0.005 (2.5 % of F's range) where both exist
    # (measured 0.0037; the GP's curve ends at E = 0.0183, the Box-Behnken's at 0.0204)
    g = pd.DataFrame(out["inversion"]["curve"], columns=out["inversion"]["free"]).sort_values("E")
    c = curve.sort_values("E")
    E = c["E"][(c["E"] >= g["E"].min()) & (c["E"] <= g["E"].max())]
    assert len(E) > 50
    assert np.max(np.abs(np.interp(E, g["E"], g["F"]) - np.interp(E, c["E"], c["F"]))) < 0.005
    # the validated point is on the study's surface within 0.5 deg and the noisy validation meets the
    # study's own criterion (relative error below 1.5 %, section 4.3.5)
    truth = study_evaluator(noise=False).predict(pd.DataFrame([chosen]))[0]
    assert abs(truth - 38.6) < 0.5 and chosen["G"] == 0.01
    assert out["validation_summary"]["abs_relative_error_percent"] < 1.5
    # the adaptive settings are part of the calibration's settings: another budget is refused
    assert main(["calibrate", "--design", "adaptive", "--evaluator", "study", "--dir", str(d), "--budget", "20"]) == 2
    assert "other settings (adaptive" in capsys.readouterr().err
    assert main(["calibrate", "--evaluator", "study", "--dir", str(tmp_path / "b"), "--budget", "20"]) == 2
    assert "applies to --design adaptive only" in capsys.readouterr().err


def test_calibrate_and_the_command_line_share_one_set_of_defaults():
    """calibrate()'s keyword defaults are `seedcal calibrate`'s argument defaults (issue 28)."""
    import argparse
    import inspect

    import analysis.calibration.workflow as cal
    from analysis.cli import calibrate as cli
    from analysis.evaluators.dem import DrumEvaluator
    sig = inspect.signature(cal.calibrate).parameters
    parser = argparse.ArgumentParser()
    cli.register(parser.add_subparsers())
    args = parser.parse_args(["calibrate"])
    for name in ("design", "seed", "workers", "if_unreachable", "validation_repeats", "target", "allow_slipping",
                 "model", "response"):
        assert getattr(args, name) == sig[name].default, name
    assert sig["evaluator"].default is None and cli.default_evaluator_spec() == cal.DEFAULT_EVALUATOR
    ev = cal.default_evaluator()                      # what evaluator=None runs: the DEM on smoke
    assert isinstance(ev, DrumEvaluator) and ev.preset == "smoke"
    assert cal.default_workers(ev) >= 1 and cal.default_workers(study_evaluator()) == 1


# -- the model inverted, and the response --------------------------------------------------
@pytest.fixture(scope="module")
def noisy_runs(tmp_path_factory):
    """The study's surface with the SD of its centre replicates as noise (its pure error), by
    the reduced and by the full quadratic, on the same runs (the same seed and settings; seed 2
    is one whose noise leaves the study's own significant terms significant, as 3 and 4 do)."""
    d = tmp_path_factory.mktemp("model")
    ev = study_evaluator()
    reduced = calibrate(d / "reduced", ev, report=False, seed=2)
    full = calibrate(d / "full", ev, report=False, model="full", seed=2)
    return reduced, full


def test_the_reduced_quadratic_is_inverted_and_validated_against(noisy_runs):
    from analysis.stats.reduction import backward_elimination
    reduced, full = noisy_runs
    assert reduced.model == "reduced" and full.model == "full" and full.fit is full.full_fit
    # the same runs and full quadratic; the reduced one is its backward elimination
    pd.testing.assert_frame_equal(reduced.design, full.design)
    assert reduced.full_fit.terms == full.fit.terms and len(full.fit.terms) == 10
    want = backward_elimination(full.fit, alpha_out=0.1, hierarchy=True).final_terms
    assert reduced.fit.terms == want
    # Equation 2's terms (data/equation2.toml: G, E*F and E^2 struck out), with G kept for
    # hierarchy (Equation 2 keeps E*G, F*G and G^2 without it)
    eq2 = sdata.load_properties("equation2")
    assert set(want) == set(eq2["coefficients"]) | {"G"} and set(eq2["omitted_terms"]) - set(want) == {"E*F", "E^2"}
    # the solution curve lies on the target of the reduced model, not the full one's
    for res in (reduced, full):
        sol = res.inversion.to_frame().iloc[0]
        at = pd.DataFrame([{**res.fixed, **{n: float(sol[n]) for n in res.inversion.free}}])
        assert float(res.fit.predict(at)["predicted"].iloc[0]) == pytest.approx(38.6, abs=1e-6)
        assert res.validation_summary["predicted"] == pytest.approx(
            float(res.fit.predict(pd.DataFrame([res.chosen]))["predicted"].iloc[0]), rel=1e-12)
    # the summary gives both fits and says which is inverted; the dict carries both
    text = reduced.summary()
    assert "full quadratic): R2" in text and "reduced quadratic (inverted)): R2" in text
    d = reduced.to_dict()
    assert d["model"] == "reduced" and d["full_fit"]["terms"] == reduced.full_fit.terms
    assert list(reduced.to_frame("full_anova")["source"]) != list(reduced.to_frame("anova")["source"])
    assert "reduced quadratic" not in full.summary() and "the full quadratic is inverted" in full.summary()


def test_a_folder_keeps_its_model_and_bad_models_are_refused(noisy_runs, tmp_path):
    reduced, _ = noisy_runs
    with pytest.raises(InputError, match="model"):
        calibrate(reduced.directory, study_evaluator(), report=False, model="full")
    with pytest.raises(InputError, match="model: 'cubic' is not one of reduced, full"):
        calibrate(tmp_path / "x", study_evaluator(), report=False, model="cubic")


def test_the_evaluators_default_response_is_calibrated(tmp_path):
    """An evaluator's `default_response` is what calibrate fits unless told (the DEM's: the
    steady mean, as the study read its EDEM runs); --response picks another."""
    from analysis.evaluators.dem import DrumEvaluator
    assert DrumEvaluator.default_response == "angle_mean_deg" and "angle_deg" in DrumEvaluator.responses
    inner = study_evaluator()

    class TwoResponses:
        parameters, parameter_kinds, factors = inner.parameters, inner.parameter_kinds, inner.factors
        spec, config = "two-responses", {"evaluator": "two-responses"}
        responses = ("angle_deg", "angle_lower_deg")
        default_response = "angle_lower_deg"
        response_descriptions = {"angle_lower_deg": "the angle less 5 deg"}

        def __call__(self, params, seed):
            y = inner(params, seed)["angle_deg"]
            return {"angle_deg": y, "angle_lower_deg": y - 5.0}
    ev = TwoResponses()
    lower = calibrate(tmp_path / "default", ev, report=False)
    upper = calibrate(tmp_path / "chosen", ev, report=False, response="angle_deg")
    assert lower.response == "angle_lower_deg" and upper.response == "angle_deg"
    # the calibration says what its response is, where the evaluator says it
    assert "response angle_lower_deg: the angle less 5 deg" in lower.notes
    assert not any(n.startswith("response ") for n in upper.notes)
    assert lower.design["angle_lower_deg"].to_numpy() == pytest.approx(upper.design["angle_deg"].to_numpy() - 5.0)
    with pytest.raises(InputError, match="--response 'nope': the evaluator returns angle_deg, angle_lower_deg"):
        calibrate(tmp_path / "bad", ev, report=False, response="nope")
