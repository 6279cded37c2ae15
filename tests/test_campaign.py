"""Campaigns (doe.campaign, doe.campaign_store), the surface evaluator (analysis.evaluators.registry)
and the `seedcal run / status / results` commands. Kill -9 resumption: test_campaign_kill.py."""
import json
import math
import sqlite3

import numpy as np
import pandas as pd
import pytest

from cli_util import without_progress

from analysis.cli import main
from analysis.stats.surface import SurfaceEvaluator
from analysis.evaluators.registry import make_evaluator
from doe.campaign import campaign_results, campaign_status, run_campaign, run_seed
from doe.campaign_store import CampaignLock, CampaignStore, store_path
from seedcal import data
from seedcal.errors import InputError
from seedcal.jsonio import dumps


# ---------------------------------------------------------------------------------- fixtures

def equation2_fit() -> dict:
    """The study's Equation (2) and Table 8 as a `seedcal fit --json`-shaped object."""
    eq = data.load_properties("equation2")
    t8 = data.load_table("table8_bbd_factor_levels").set_index("factor")
    factors = {f: {"kind": "numeric", "low": float(t8.loc[f, "level_minus1"]),
                   "high": float(t8.loc[f, "level_plus1"]), "units": "", "levels": []} for f in "EFG"}
    return {"response": eq["response"], "factors": factors, "coefficients": {"coded": dict(eq["coefficients"])}}


@pytest.fixture
def fit_file(tmp_path):
    p = tmp_path / "fit.json"
    p.write_text(dumps(equation2_fit()))
    return p


@pytest.fixture
def plan_file(tmp_path):
    """Table 9's plan (runs 1..17, E, F, G in natural units), no sidecar."""
    p = tmp_path / "plan.csv"
    data.load_table("table9_bbd_angles").drop(columns=["angle_deg"]).to_csv(p, index=False)
    return p


class Counting:
    """An evaluator that counts its calls and can be told to fail on some runs (in-process)."""

    parameters = ("E", "F", "G")
    responses = ("y",)
    config = {"evaluator": "counting"}
    spec = "counting"

    def __init__(self, fail_when_f=None):
        self.calls = []
        self.fail_when_f = fail_when_f

    def __call__(self, params, seed):
        self.calls.append(params)
        if self.fail_when_f is not None and params["F"] == self.fail_when_f:
            raise RuntimeError(f"solver diverged at F={params['F']}")
        return {"y": 100 * params["E"] + params["F"] + params["G"] + (seed % 1000) / 1e6}


# ---------------------------------------------------------------------------------- seeds

def test_run_seed_is_the_seedsequence_child_and_reproducible():
    # numpy documents SeedSequence(s).spawn(n)[k] as SeedSequence(s, spawn_key=(k,)):
    # run r's seed is built from the r-th child, whatever the plan's length.
    child = np.random.SeedSequence(42).spawn(8)[7]
    hi, lo = child.generate_state(2, dtype=np.uint32)
    assert run_seed(42, 7) == ((int(hi) << 32) | int(lo)) >> 1
    seeds = [run_seed(42, r) for r in range(1, 200)]
    assert len(set(seeds)) == len(seeds) and all(0 <= s < 2**63 for s in seeds)
    assert run_seed(42, 5) == run_seed(42, 5) != run_seed(43, 5)
    with pytest.raises(InputError):
        run_seed(-1, 3)


# ---------------------------------------------------------------------------------- surface evaluator

def test_surface_evaluator_reproduces_equation2_by_hand():
    ev = SurfaceEvaluator(equation2_fit())
    # Eq. (2): Y = 46.69 + 0.64E + 3.74F - 0.74EG - 1.07FG - 1.52F^2 - 1.73G^2 (coded units)
    # centre -> 46.69; E=+1, F=+1, G=0 -> 46.69 + 0.64 + 3.74 - 1.52 = 49.55;
    # E=-1, F=-1, G=-1 -> 46.69 - 0.64 - 3.74 - 0.74 - 1.07 - 1.52 - 1.73 = 37.25;
    # the published optimum E 0.012, F 0.31, G 0.010 (coded -0.8, -0.9, -1) -> 38.2958
    pts = pd.DataFrame({"E": [0.02, 0.03, 0.01, 0.012], "F": [0.4, 0.5, 0.3, 0.31], "G": [0.02, 0.02, 0.01, 0.01]})
    assert ev.predict(pts) == pytest.approx([46.69, 49.55, 37.25, 38.2958], abs=1e-9)
    assert ev({"E": 0.03, "F": 0.5, "G": 0.02}, seed=1) == {"angle_deg": pytest.approx(49.55, abs=1e-9)}
    assert ev.parameters == ("E", "F", "G") and ev.responses == ("angle_deg",)


def test_surface_evaluator_categorical_effect_columns_by_hand():
    # y = 10 + 2 C[1] - 1 C[2] + 3 E + 0.5 E*C[1] (sum-to-zero: level ABS -> C[1]=1, Q235 ->
    # C[2]=1, the last level 304 -> C[1]=C[2]=-1). At E = 0.5 (natural 0..1 -> coded 0):
    # ABS 12, Q235 9, 304 9; at E = 1 (coded +1): ABS 10+2+3+0.5 = 15.5, 304 10-2+1+3-0.5 = 11.5.
    fit = {"response": "y",
           "factors": {"C": {"kind": "categorical", "levels": ["ABS", "Q235", "304"]},
                       "E": {"kind": "numeric", "low": 0.0, "high": 1.0}},
           "coefficients": {"coded": {"Intercept": 10, "C[1]": 2, "C[2]": -1, "E": 3,
                                      "C[1]*E": 0.5, "C[2]*E": 0.0}}}
    ev = SurfaceEvaluator(fit)
    pts = pd.DataFrame({"C": ["ABS", "Q235", "304", "ABS", "304"], "E": [0.5, 0.5, 0.5, 1.0, 1.0]})
    assert ev.predict(pts) == pytest.approx([12, 9, 9, 15.5, 11.5], abs=1e-12)
    assert ev.parameter_kinds == {"C": "categorical", "E": "numeric"}
    with pytest.raises(InputError, match="not one of its levels"):
        ev.predict({"C": "PMMA", "E": 0.5})
    del fit["coefficients"]["coded"]["C[2]*E"]
    with pytest.raises(InputError, match="no coefficient for column 'C\\[2\\]\\*E'"):
        SurfaceEvaluator(fit)


def test_surface_evaluator_matches_a_seedcal_fit_of_table9():
    from analysis.stats.rsm import fit_response_surface
    from doe.factors import Factor
    t9 = data.load_table("table9_bbd_angles")
    fit = fit_response_surface(t9, "angle_deg", model="quadratic",
                               factors=[Factor("E", 0.01, 0.03), Factor("F", 0.3, 0.5), Factor("G", 0.01, 0.03)])
    ev = SurfaceEvaluator(json.loads(dumps(fit.to_dict())))
    assert np.max(np.abs(ev.predict(t9) - np.asarray(fit.fitted))) < 1e-9


def test_surface_noise_is_seeded_and_has_its_sd():
    ev = SurfaceEvaluator(equation2_fit(), noise_sd=0.5)
    x = {"E": 0.02, "F": 0.4, "G": 0.02}
    assert ev(x, 7) == ev(x, 7) and ev(x, 7) != ev(x, 8)
    # the noise is default_rng(seed).normal(0, 0.5) exactly
    assert ev(x, 7)["angle_deg"] - 46.69 == pytest.approx(np.random.default_rng(7).normal(0, 0.5), abs=1e-12)
    # across run seeds: mean 0, SD 0.5 (300 draws: 5-sigma bounds 0.144 and 20 %)
    draws = np.array([ev(x, run_seed(1, r))["angle_deg"] for r in range(1, 301)]) - 46.69
    assert abs(draws.mean()) < 5 * 0.5 / math.sqrt(300) and abs(draws.std(ddof=1) / 0.5 - 1) < 0.2


def test_bad_fit_files_and_specs(tmp_path):
    with pytest.raises(InputError, match="no 'factors' block"):
        SurfaceEvaluator({"coefficients": {"coded": {"Intercept": 1}}})
    bad = equation2_fit()
    bad["coefficients"]["coded"]["E"] = None
    with pytest.raises(InputError, match="coefficient 'E'"):
        SurfaceEvaluator(bad)
    bad = equation2_fit()
    bad["coefficients"]["coded"]["H"] = 1.0
    with pytest.raises(InputError, match="'H' is not a factor"):
        SurfaceEvaluator(bad)
    (tmp_path / "x.json").write_text("{not json")
    with pytest.raises(InputError, match="not a JSON file"):
        make_evaluator(f"surface:{tmp_path / 'x.json'}")
    with pytest.raises(InputError, match="unknown kind"):
        make_evaluator("magic:x")
    with pytest.raises(InputError, match="unknown option"):
        make_evaluator(f"surface:{tmp_path / 'x.json'},colour=red")
    with pytest.raises(InputError, match="unknown preset"):
        make_evaluator("dem,preset=nope")


# ---------------------------------------------------------------------------------- campaigns (API)

def test_campaign_runs_once_resumes_and_exports(tmp_path, plan_file, fit_file):
    ev = make_evaluator(f"surface:{fit_file},noise=0.3")
    d = tmp_path / "camp"
    res = run_campaign(plan_file, d, ev, seed=5)
    assert res.complete and res.evaluated == 17 and not res.resumed
    again = run_campaign(plan_file, d, ev)      # resume: nothing left to do, seed taken from the store
    assert again.resumed and again.evaluated == 0 and again.skipped_done == 17
    out = campaign_results(d)
    plan = pd.read_csv(plan_file)
    assert list(out.frame.columns) == list(plan.columns) + ["angle_deg"]
    # each response is the surface plus default_rng(run_seed(5, run)).normal(0, 0.3)
    expect = [ev.predict(plan.iloc[[i]])[0] + np.random.default_rng(run_seed(5, int(r))).normal(0, 0.3)
              for i, r in enumerate(plan["run"])]
    assert out.frame["angle_deg"].tolist() == expect      # bitwise
    st = campaign_status(d)
    assert (st.n_runs, st.done, st.failed, st.pending, st.seed) == (17, 17, 0, 0, 5)
    assert all(r["attempts"] == 1 for r in st.runs)
    from seedcal.provenance import config_hash
    assert st.config_hash == config_hash(ev.config)


def test_store_row_holds_provenance(tmp_path, plan_file, fit_file):
    ev = make_evaluator(f"surface:{fit_file}")
    run_campaign(plan_file, tmp_path / "c", ev, seed=9)
    con = sqlite3.connect(store_path(tmp_path / "c"))
    row = con.execute("SELECT run, params, seed, config_hash, seedcal_version, status, responses, wall_s, "
                      "cpu_s, error FROM runs WHERE run = 4").fetchone()
    meta = dict(con.execute("SELECT key, value FROM meta").fetchall())
    con.close()
    assert row[0] == 4 and json.loads(row[1]) == {"E": 0.03, "F": 0.4, "G": 0.01}
    assert row[2] == run_seed(9, 4) and row[3] == meta["config_hash"] and row[4]
    assert row[5] == "done" and json.loads(row[6]) == {"angle_deg": ev.predict({"E": 0.03, "F": 0.4, "G": 0.01})[0]}
    assert row[7] >= 0 and row[8] >= 0 and row[9] is None
    assert meta["format"] == "seedcal-campaign" and meta["campaign_seed"] == "9"


def test_failed_runs_keep_their_error_and_are_retried_on_request(tmp_path, plan_file):
    d = tmp_path / "c"
    ev = Counting(fail_when_f=0.5)
    r = run_campaign(plan_file, d, ev)
    assert (r.status.done, r.status.failed) == (13, 4)        # Table 9 has 4 runs at F = 0.5
    errors = {x["error"] for x in r.status.runs if x["status"] == "failed"}
    assert errors == {"RuntimeError: solver diverged at F=0.5"}
    ev2 = Counting()
    r2 = run_campaign(plan_file, d, ev2)                      # not retried unless asked
    assert ev2.calls == [] and r2.skipped_failed == 4 and r2.status.failed == 4
    r3 = run_campaign(plan_file, d, ev2, retry_failed=True)
    assert len(ev2.calls) == 4 and r3.retried == 4 and r3.complete
    assert {x["attempts"] for x in r3.status.runs if x["run"] in (1, 2, 14, 15)} == {2}
    out = campaign_results(d)
    assert len(out.frame) == 17 and not out.omitted


def test_non_finite_or_missing_response_is_a_failed_run(tmp_path, plan_file):
    class Bad(Counting):
        def __call__(self, params, seed):
            return {"y": float("nan")} if params["F"] == 0.3 else {"z": 1.0}
    r = run_campaign(plan_file, tmp_path / "c", Bad())
    errs = sorted({x["error"] for x in r.status.runs})
    assert errs == ["ValueError: response 'y' is not finite (nan)",
                    "ValueError: the evaluator did not return response 'y'"]
    res = campaign_results(tmp_path / "c")
    assert len(res.frame) == 0 and len(res.omitted) == 17 and "not exported" in res.notes[0]


def test_resume_with_another_plan_seed_or_evaluator_is_refused_and_changes_nothing(tmp_path, plan_file, fit_file):
    d = tmp_path / "c"
    ev = make_evaluator(f"surface:{fit_file}")
    run_campaign(plan_file, d, ev, seed=1)
    before = campaign_results(d).frame
    other = pd.read_csv(plan_file)
    other.loc[3, "F"] = 0.45
    other.to_csv(tmp_path / "other.csv", index=False)
    with pytest.raises(InputError, match="run 4, column 'F'"):
        run_campaign(tmp_path / "other.csv", d, ev)
    with pytest.raises(InputError, match="seed 1; --seed 2"):
        run_campaign(plan_file, d, ev, seed=2)
    with pytest.raises(InputError, match="use another --dir"):
        run_campaign(plan_file, d, make_evaluator(f"surface:{fit_file},noise=0.1"))
    pd.testing.assert_frame_equal(campaign_results(d).frame, before)


def test_plan_without_the_evaluators_parameters_writes_nothing(tmp_path, plan_file, fit_file):
    pd.read_csv(plan_file).drop(columns=["G"]).to_csv(tmp_path / "noG.csv", index=False)
    with pytest.raises(InputError, match="no column for the evaluator's parameter 'G'"):
        run_campaign(tmp_path / "noG.csv", tmp_path / "c", make_evaluator(f"surface:{fit_file}"))
    assert not (tmp_path / "c").exists()
    bad = pd.read_csv(plan_file)
    bad["F"] = bad["F"].astype(object)
    bad.loc[2, "F"] = "abc"
    bad.to_csv(tmp_path / "bad.csv", index=False)
    with pytest.raises(InputError, match="row 3, column 'F': 'abc' is not a finite number"):
        run_campaign(tmp_path / "bad.csv", tmp_path / "c", make_evaluator(f"surface:{fit_file}"))
    with pytest.raises(InputError, match="column 'angle_deg' has the name of the evaluator's response"):
        run_campaign(data.path("table9_bbd_angles"), tmp_path / "c", make_evaluator(f"surface:{fit_file}"))
    assert not (tmp_path / "c").exists()


def test_second_campaign_on_a_locked_folder_is_refused(tmp_path, plan_file, fit_file):
    d = tmp_path / "c"
    d.mkdir()
    with CampaignLock(d):
        with pytest.raises(InputError, match="another campaign"):
            run_campaign(plan_file, d, make_evaluator(f"surface:{fit_file}"))
    assert not store_path(d).exists()
    run_campaign(plan_file, d, make_evaluator(f"surface:{fit_file}"))   # lock released


def test_corrupt_and_foreign_stores_are_refused_untouched(tmp_path, plan_file, fit_file, capsys):
    ev = f"surface:{fit_file}"
    corrupt = tmp_path / "corrupt"
    corrupt.mkdir()
    store_path(corrupt).write_bytes(b"this is not a database" * 50)
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    con = sqlite3.connect(store_path(foreign))
    con.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
    con.execute("CREATE TABLE runs (run INTEGER)")
    con.execute("INSERT INTO meta VALUES ('format', 'someone-else')")
    con.commit()
    con.close()
    # a real store whose pages were overwritten in the middle
    broken = tmp_path / "broken"
    run_campaign(plan_file, broken, make_evaluator(ev))
    with CampaignStore.open(broken) as s:    # checkpoint the WAL so the damage hits the data
        s._conn.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    raw = bytearray(store_path(broken).read_bytes())
    raw[100:4096] = b"\xff" * (4096 - 100)
    store_path(broken).write_bytes(bytes(raw))
    for d, msg in ((corrupt, "not an SQLite file"), (foreign, "format 'someone-else'"), (broken, "corrupt")):
        before = store_path(d).read_bytes()
        for argv in (["run", str(plan_file), "--dir", str(d), "--evaluator", ev], ["status", str(d)],
                     ["results", str(d), "--out", str(tmp_path / "r.csv")]):
            assert main(argv) == 2, (d, argv)
            err = capsys.readouterr().err
            assert msg in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
        assert store_path(d).read_bytes() == before
    assert not (tmp_path / "r.csv").exists()


def test_workers_give_the_same_results_as_one_process(tmp_path, plan_file, fit_file):
    ev = make_evaluator(f"surface:{fit_file},noise=0.4")
    run_campaign(plan_file, tmp_path / "one", ev, seed=3)
    r = run_campaign(plan_file, tmp_path / "two", ev, seed=3, workers=2)
    assert r.complete
    a, b = campaign_results(tmp_path / "one").frame, campaign_results(tmp_path / "two").frame
    pd.testing.assert_frame_equal(a, b, check_exact=True)


# ---------------------------------------------------------------------------------- command line

def test_cli_run_status_results_json_and_fit_roundtrip(tmp_path, fit_file, capsys):
    plan = tmp_path / "bbd.csv"
    assert main(["plan", "bbd", "--factor", "E=0.01:0.03", "--factor", "F=0.3:0.5", "--factor",
                 "G=0.01:0.03", "--center", "5", "--out", str(plan)]) == 0
    capsys.readouterr()
    d = tmp_path / "camp"
    assert main(["run", str(plan), "--dir", str(d), "--evaluator", f"surface:{fit_file},noise=0.3",
                 "--seed", "4", "--json"]) == 0
    out = capsys.readouterr().out
    obj = json.loads(out, parse_constant=lambda c: pytest.fail(f"non-strict JSON {c}"))
    assert out.count("\n") == 1 and obj["done"] == 17 and obj["evaluated"] == 17 and obj["seed"] == 4
    assert main(["run", str(plan), "--dir", str(d), "--json"]) == 0      # resume with the stored evaluator
    assert json.loads(capsys.readouterr().out)["evaluated"] == 0
    assert main(["status", str(d), "--json"]) == 0
    st = json.loads(capsys.readouterr().out)
    assert st["complete"] and len(st["runs"]) == 17
    res = tmp_path / "results.csv"
    assert main(["results", str(d), "--out", str(res), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["n_exported"] == 17
    side = json.loads((tmp_path / "results.factors.json").read_text())
    assert [f["name"] for f in side["factors"]] == ["E", "F", "G"] and side["seed"] == 4
    assert side["config_hash"] == st["config_hash"]
    # loadable by the fit: the noiseless part of every run is Eq. 2, so the refit with the
    # sidecar's coding recovers Eq. 2's coefficients to within the noise
    from analysis.stats.rsm import fit_response_surface
    from doe.plan import read_sidecar
    fit = fit_response_surface(pd.read_csv(res), "angle_deg", model="quadratic", sidecar=read_sidecar(res)["factors"])
    b = fit.params_coded
    assert b["F"] == pytest.approx(3.74, abs=0.5) and b["Intercept"] == pytest.approx(46.69, abs=0.5)


def test_cli_errors_are_one_line_exit_2(tmp_path, plan_file, fit_file, capsys):
    cases = [
        (["run", str(plan_file), "--dir", str(tmp_path / "a")], "--evaluator is needed"),
        (["run", str(tmp_path / "none.csv"), "--dir", str(tmp_path / "a"), "--evaluator", f"surface:{fit_file}"],
         "no such plan file"),
        (["run", str(plan_file), "--dir", str(tmp_path / "no" / "such"), "--evaluator", f"surface:{fit_file}"],
         "parent folder does not exist"),
        (["run", str(plan_file), "--dir", str(tmp_path / "a"), "--evaluator", f"surface:{fit_file}",
          "--workers", "0"], "workers must be a positive integer"),
        (["status", str(tmp_path / "nothing")], "no campaign here"),
    ]
    for argv, msg in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert msg in err and len(err.strip().splitlines()) == 1, (argv, err)


def test_cli_failed_runs_exit_1_keep_their_error_and_the_others(tmp_path, capsys):
    # run 2's wall level is not a level of the surface: that run fails, the others are kept
    fit = {"response": "y", "factors": {"C": {"kind": "categorical", "levels": ["ABS", "Q235", "304"]},
                                        "E": {"kind": "numeric", "low": 0.0, "high": 1.0}},
           "coefficients": {"coded": {"Intercept": 10, "C[1]": 2, "C[2]": -1, "E": 3}}}
    (tmp_path / "fit.json").write_text(dumps(fit))
    pd.DataFrame({"run": [1, 2, 3], "C": ["ABS", "PMMA", "304"], "E": [0.5, 0.5, 1.0]}).to_csv(
        tmp_path / "p.csv", index=False)
    argv = ["run", str(tmp_path / "p.csv"), "--dir", str(tmp_path / "c"), "--evaluator",
            f"surface:{tmp_path / 'fit.json'}"]
    assert main(argv) == 1
    assert "1 of 3 runs failed" in capsys.readouterr().err
    st = campaign_status(tmp_path / "c")
    assert [r["status"] for r in st.runs] == ["done", "failed", "done"]
    assert st.runs[1]["error"] == "InputError: factor 'C': 'PMMA' is not one of its levels ['ABS', 'Q235', '304']"
    assert main(["results", str(tmp_path / "c"), "--out", str(tmp_path / "r.csv")]) == 0
    # ABS at coded E 0: 10 + 2 = 12; 304 at coded E +1: 10 - 2 + 1 + 3 = 12
    assert pd.read_csv(tmp_path / "r.csv")["y"].tolist() == [12.0, 12.0]
    pd.DataFrame({"run": [1], "C": ["ABS"], "E": ["n/a"]}).to_csv(tmp_path / "q.csv", index=False)
    assert main(["run", str(tmp_path / "q.csv"), "--dir", str(tmp_path / "d"), "--evaluator",
                 f"surface:{tmp_path / 'fit.json'}"]) == 2   # caught before any run: input error
    assert "row 1, column 'E': value missing (empty or NA)" in capsys.readouterr().err


def test_plan_floats_reach_the_evaluator_and_the_store_exactly(tmp_path):
    # awkward float64 values survive CSV -> evaluator -> SQLite JSON -> results bit for bit
    vals = [0.1 + 0.2, 1 / 3, 3 * 2.0**-1074, 1e300 / 7, float(np.nextafter(0.3, 1.0)), -2.5e-17]

    class Echo:
        parameters = ("E",)
        config = {"evaluator": "echo"}

        def __call__(self, params, seed):
            return {"y": params["E"]}

    pd.DataFrame({"run": range(1, 7), "E": vals}).to_csv(tmp_path / "p.csv", index=False)
    run_campaign(tmp_path / "p.csv", tmp_path / "c", Echo())
    got = campaign_results(tmp_path / "c").frame
    assert [v.hex() for v in got["y"]] == [v.hex() for v in vals]
    assert [v.hex() for v in got["E"]] == [v.hex() for v in vals]


def test_full_disk_while_recording_stops_with_one_line_and_keeps_what_was_recorded(tmp_path, plan_file,
                                                                                  fit_file, monkeypatch, capsys):
    # A real SQLITE_FULL: a campaign is interrupted, then resumed with the store capped at its
    # current size (PRAGMA max_page_count), so the first result that needs a new page fails.
    import doe.campaign_store as cs
    d = tmp_path / "c"
    big = pd.concat([pd.read_csv(plan_file)] * 10, ignore_index=True)
    big["run"] = range(1, len(big) + 1)
    big.to_csv(tmp_path / "big.csv", index=False)
    spec = f"surface:{fit_file},noise=0.2"
    ev = make_evaluator(spec)

    class StopAfter5:
        parameters, parameter_kinds, responses, config = ev.parameters, ev.parameter_kinds, ev.responses, ev.config

        def __init__(self):
            self.n = 0

        def __call__(self, params, seed):
            self.n += 1
            if self.n > 5:
                raise KeyboardInterrupt
            return ev(params, seed)

    with pytest.raises(KeyboardInterrupt):
        run_campaign(tmp_path / "big.csv", d, StopAfter5())
    assert campaign_status(d).done == 5
    original = cs._set_pragmas

    def capped(conn):
        original(conn)
        conn.execute(f"PRAGMA max_page_count = {conn.execute('PRAGMA page_count').fetchone()[0]}")

    monkeypatch.setattr(cs, "_set_pragmas", capped)
    argv = ["run", str(tmp_path / "big.csv"), "--dir", str(d), "--evaluator", spec]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "database or disk is full" in err and "runs already recorded are kept" in err
    # the error in one line, after the progress lines of the runs recorded (stderr is no terminal)
    assert len(without_progress(err)) == 1
    monkeypatch.setattr(cs, "_set_pragmas", original)
    part = campaign_status(d)
    assert 5 < part.done < len(big) and part.failed == 0
    kept = campaign_results(d).frame
    assert main(argv) == 0                                  # space again: resumes and completes
    full = campaign_results(d).frame
    assert len(full) == len(big) and {r["attempts"] for r in campaign_status(d).runs} == {1}
    pd.testing.assert_frame_equal(full.iloc[: len(kept)], kept, check_exact=True)
    # and the results are those of an uninterrupted campaign
    run_campaign(tmp_path / "big.csv", tmp_path / "ref", ev)
    pd.testing.assert_frame_equal(full, campaign_results(tmp_path / "ref").frame, check_exact=True)


def test_a_campaign_reports_its_runs_as_one_stage(tmp_path, plan_file, fit_file, capsys):
    # `seedcal run`'s progress: one stage of seedcal.progress.RunProgress, counted alone
    import io
    from seedcal.progress import RunProgress
    t, buf = [100.0], io.StringIO()
    st = RunProgress(stream=buf, tty=True, overall=False, clock=lambda: t[0]).stage("runs")
    st.total = 4
    t[0] = 110.0
    st(1, 0)
    t[0] = 140.0
    st(4, 1)
    text = buf.getvalue()
    # on a terminal a redrawn bar; after 1 run in 10 s, 3 left: 30 s; the end ends the line
    assert text.startswith("\r[" + "#" * 7 + "." * 23 + "] 1/4 runs, 10 s elapsed, ETA 30 s (")
    assert text.endswith("\r[" + "#" * 30 + "] 4/4 runs, 1 failed, 40 s elapsed  \n") and text.count("\n") == 1
    # stderr not a terminal (captured here): lines, the first run's and the last's at least
    assert main(["run", str(plan_file), "--dir", str(tmp_path / "c"), "--evaluator", f"surface:{fit_file}"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("seedcal run: 1/17 runs, ") and "ETA" in err[0]
    assert err[-1].startswith("seedcal run: 17/17 runs, ") and "ETA" not in err[-1]
    # --json: quiet
    assert main(["run", str(plan_file), "--dir", str(tmp_path / "j"), "--evaluator", f"surface:{fit_file}",
                 "--json"]) == 0
    assert capsys.readouterr().err == ""


def test_dask_local_cluster_gives_the_local_results(tmp_path, plan_file, fit_file, capsys, monkeypatch):
    distributed = pytest.importorskip("distributed")
    import doe.campaign
    monkeypatch.setattr(doe.campaign, "DASK_CONNECT_TIMEOUT_S", 2)   # for the unreachable case
    ev = make_evaluator(f"surface:{fit_file},noise=0.4")
    run_campaign(plan_file, tmp_path / "local", ev, seed=8)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        r = run_campaign(plan_file, tmp_path / "dask", ev, seed=8, dask=cluster.scheduler_address)
        assert r.complete and r.evaluated == 17
        assert main(["run", str(plan_file), "--dir", str(tmp_path / "cli"), "--evaluator",
                     f"surface:{fit_file},noise=0.4", "--seed", "8", "--dask", cluster.scheduler_address]) == 0
    capsys.readouterr()
    local = campaign_results(tmp_path / "local").frame
    pd.testing.assert_frame_equal(campaign_results(tmp_path / "dask").frame, local, check_exact=True)
    pd.testing.assert_frame_equal(campaign_results(tmp_path / "cli").frame, local, check_exact=True)
    assert main(["run", str(plan_file), "--dir", str(tmp_path / "x"), "--evaluator", f"surface:{fit_file}",
                 "--dask", "tcp://127.0.0.1:9"]) == 2
    assert "cannot reach the scheduler" in capsys.readouterr().err


def test_run_files_go_to_a_fresh_folder_per_run(tmp_path, plan_file):
    from doe.campaign import run_dir_of

    class WithFiles(Counting):
        uses_run_dir = True

        def __call__(self, params, seed, run_dir):
            from pathlib import Path
            assert list(Path(run_dir).iterdir()) == []           # empty, even after a failed try
            (Path(run_dir) / "series.csv").write_text(f"{seed}\n")
            if self.fail_when_f is not None and params["F"] == self.fail_when_f:
                raise RuntimeError("diverged")
            return {"y": params["F"]}

    d = tmp_path / "c"
    r = run_campaign(plan_file, d, WithFiles(fail_when_f=0.3))
    assert r.status.failed == 4
    r = run_campaign(plan_file, d, WithFiles(), retry_failed=True)
    assert r.complete
    seeds = {x["run"]: x["seed"] for x in r.status.runs}
    for run in range(1, 18):
        assert (run_dir_of(d, run) / "series.csv").read_text() == f"{seeds[run]}\n"


def test_a_killed_runs_resume_files_are_kept_and_nothing_else(tmp_path, plan_file):
    # an evaluator that resumes from its own checkpoint (`resume_files`, as the DEM drum does):
    # after a kill (KeyboardInterrupt here) the pending run's folder keeps that file only; a
    # failed run's retry starts in an empty folder (its checkpoint could only fail again)
    from doe.campaign import run_dir_of

    class Resuming(Counting):
        uses_run_dir = True
        resume_files = ("ckpt",)

        def __init__(self, kill_at=None, fail_run_f=None):
            super().__init__()
            self.kill_at, self.fail_run_f, self.found = kill_at, fail_run_f, {}

        def __call__(self, params, seed, run_dir):
            from pathlib import Path
            d = Path(run_dir)
            self.found[d.name] = sorted(f.name for f in d.iterdir())
            (d / "ckpt").write_text("half way\n")
            (d / "partial.csv").write_text("not a result\n")
            (d / "sub").mkdir(exist_ok=True)
            if d.name == self.kill_at:
                raise KeyboardInterrupt
            if self.fail_run_f is not None and params["F"] == self.fail_run_f:
                raise RuntimeError("diverged")
            return {"y": params["F"]}

    d = tmp_path / "c"
    with pytest.raises(KeyboardInterrupt):
        run_campaign(plan_file, d, Resuming(kill_at="run-00003"))
    assert sorted(f.name for f in run_dir_of(d, 3).iterdir()) == ["ckpt", "partial.csv", "sub"]
    again = Resuming(fail_run_f=0.3)
    r = run_campaign(plan_file, d, again)
    key = "run-00003"
    assert again.found[key] == ["ckpt"]                     # the killed run's checkpoint, alone
    assert all(v == [] for k, v in again.found.items() if k != key)
    assert r.status.failed == 4
    retry = Resuming()
    r = run_campaign(plan_file, d, retry, retry_failed=True)
    assert r.complete and len(retry.found) == 4 and all(v == [] for v in retry.found.values())
