"""Reliability under faults (issue 30).

Two tiers. Unmarked, in the default run: one test per defect found by the outside fault test
(bad input ends in exit 2 with one line, read-only folders, a config without a ``preset =``
line, no partial outputs). Marked ``faults`` (run with ``-m faults``; each test a few seconds):
faults injected at random and counted, whose counts docs/reliability.md gives as the current
state: kill -9 at random moments, the ``-wal`` removed, bytes flipped anywhere in the store, a
full disk (a small tmpfs). Store damage that is not random: test_campaign_damage.py; orphaned
workers and SIGTERM: test_campaign_kill.py.
"""
import contextlib
import json
import os
import sqlite3
import subprocess
import time

import numpy as np
import pandas as pd
import pytest
from cli_util import equation2_fit_json, run_cli

from analysis.cli import main
from doe.campaign_store import LOCK_NAME, store_path
from seedcal import data


def _plan(tmp_path, n=17):
    p = tmp_path / "plan.csv"
    if n == 17:
        data.load_table("table9_bbd_angles").drop(columns=["angle_deg"]).to_csv(p, index=False)
    else:
        rng = np.random.default_rng(n)
        pd.DataFrame({"run": np.arange(1, n + 1), "E": rng.uniform(0.01, 0.03, n), "F": rng.uniform(0.3, 0.5, n),
                      "G": rng.uniform(0.01, 0.03, n)}).to_csv(p, index=False)
    return p


def _mount(*args):
    return subprocess.run(["mount", *args], capture_output=True).returncode == 0


@contextlib.contextmanager
def read_only(folder):
    """`folder` read-only within: by its mode for a normal user; for root (whom modes do not
    stop) by a read-only bind mount of the folder on itself; skipped where neither works."""
    folder = str(folder)
    if os.geteuid() != 0:
        os.chmod(folder, 0o555)
        try:
            yield
        finally:
            os.chmod(folder, 0o755)
        return
    if not (_mount("--bind", folder, folder) and _mount("-o", "remount,bind,ro", folder)):
        subprocess.run(["umount", folder], capture_output=True)
        pytest.skip("root, and no read-only bind mount here")
    try:
        yield
    finally:
        subprocess.run(["umount", folder], check=True)


def _one_line_exit_2(argv, capsys, *words):
    rc, out, err = run_cli(argv, capsys)
    assert rc == 2 and err.count("\n") == 1 and "internal error" not in err, (argv, rc, err)
    assert all(w in err for w in words), err
    return err


# ---------------------------------------------------------------------------------- exit 2, not 1 (item 4)

def test_run_and_calibrate_under_a_read_only_folder_are_exit_2(tmp_path, capsys):
    fit, plan = equation2_fit_json(tmp_path), _plan(tmp_path)
    ro = tmp_path / "ro"
    ro.mkdir()
    (ro / "c").mkdir()
    with read_only(ro):
        _one_line_exit_2(["run", plan, "--dir", ro / "new", "--evaluator", f"surface:{fit}"], capsys,
                         "cannot create the campaign folder")
        _one_line_exit_2(["run", plan, "--dir", ro / "c", "--evaluator", f"surface:{fit}"], capsys,
                         "campaign folder must be writable")
        _one_line_exit_2(["calibrate", "--dir", ro / "cal"], capsys, "cannot create the campaign folder")


def test_a_finished_campaign_in_a_read_only_folder_is_read(tmp_path, capsys):
    fit, plan = equation2_fit_json(tmp_path), _plan(tmp_path)
    d = tmp_path / "ro" / "c"
    d.parent.mkdir()
    assert main(["run", str(plan), "--dir", str(d), "--evaluator", f"surface:{fit}"]) == 0
    assert sorted(p.name for p in d.iterdir()) == ["campaign.lock", "campaign.sqlite"]   # closed cleanly
    capsys.readouterr()
    with read_only(d.parent):
        rc, out, err = run_cli(["status", d, "--json"], capsys)
        assert rc == 0, err
        assert json.loads(out)["done"] == 17
        rc, out, err = run_cli(["results", d, "--out", tmp_path / "r.csv"], capsys)
        assert rc == 0, err
    assert len(pd.read_csv(tmp_path / "r.csv")) == 17


def test_binary_config_and_dump_files_are_exit_2(tmp_path, capsys):
    junk = bytes(np.random.default_rng(3).integers(128, 256, 300, dtype=np.uint8))
    for name in ("c.toml", "d.csv", "d.dump"):
        (tmp_path / name).write_bytes(junk)
    _one_line_exit_2(["simulate", "--config", tmp_path / "c.toml"], capsys, "c.toml: not valid TOML (not UTF-8")
    for name in ("d.csv", "d.dump"):
        _one_line_exit_2(["angle", tmp_path / name, "--diameter", "0.1"], capsys, f"{name}: not a text dump")


def test_a_broken_calibration_json_is_exit_2_for_report(tmp_path, capsys):
    d = tmp_path / "cal"
    d.mkdir()
    (d / "calibration.config.json").write_text('{"design": "box_behnken", "window": 3, "seed": 0}')
    (d / "calibration.json").write_text('{"evaluator": {"spec": "study"}, "parameters": [')
    _one_line_exit_2(["report", d], capsys, "calibration.json: not a readable JSON file")
    (d / "calibration.json").write_text('{"evaluator": {"spec": "study"}}')
    _one_line_exit_2(["report", d], capsys, "calibration.json: damaged (no 'parameters' entry)")
    assert not (d / "report.html").exists()


# ---------------------------------------------------------------------------------- configs (item 5)

def test_a_config_without_a_preset_line_starts_from_smoke(tmp_path, capsys):
    from dem_core.presets import DEFAULT_PRESET, load_config
    f = tmp_path / "c.toml"
    f.write_text("[drum]\nrpm = 15\n")
    cfg = load_config(None, config_file=f)
    smoke = load_config(DEFAULT_PRESET, sets=["drum.rpm=15"])
    assert cfg.preset == "smoke" and cfg.values == smoke.values
    rc, out, err = run_cli(["export", "--to", "csv", "--config", f, "--out", tmp_path / "x", "--json"], capsys)
    assert rc == 0, err
    # a file that gives every key owes nothing to a preset, and says so
    full = tmp_path / "full.toml"
    full.write_text(load_config("quick").to_toml())
    assert load_config(None, config_file=full).preset is None


# ---------------------------------------------------------------------------------- no partial outputs (item 6)

def test_measure_leaves_no_overlay_when_a_later_frame_fails(tmp_path):
    pytest.importorskip("av")
    pytest.importorskip("skimage")
    from test_measure import _sawtooth_video

    from analysis import measure as M
    from seedcal.errors import InputError
    video = tmp_path / "gap.mp4"
    _sawtooth_video(video, blank=4, periods=1)   # frame 4 shows no drum
    with pytest.raises(InputError, match="frame 4"):
        M.measure(video, every=2, overlay_dir=tmp_path / "ov")
    assert not (tmp_path / "ov").exists()
    (tmp_path / "ov2").mkdir()
    (tmp_path / "ov2" / "gap_f000000.png").write_bytes(b"an overlay of an earlier measurement")
    with pytest.raises(InputError, match="frame 4"):
        M.measure(video, every=2, overlay_dir=tmp_path / "ov2")
    assert [p.name for p in (tmp_path / "ov2").iterdir()] == ["gap_f000000.png"]
    assert (tmp_path / "ov2" / "gap_f000000.png").read_bytes() == b"an overlay of an earlier measurement"
    res = M.measure(video, every=2, overlay_dir=tmp_path / "ov3", skip_failed=True)
    assert sorted(p.name for p in (tmp_path / "ov3").iterdir()) == sorted(os.path.basename(p) for p in res.overlays)


def test_export_segments_0_and_a_refused_calibrate_leave_no_folder(tmp_path, capsys, monkeypatch):
    _one_line_exit_2(["export", "--to", "liggghts", "--segments", "0", "--out", tmp_path / "x"], capsys,
                     "at least 3 facets")
    assert not (tmp_path / "x").exists()
    import analysis.calibration.workflow as C
    from seedcal.errors import InputError

    def refuse(directory, config):   # an input refused once the folder is made (as a resume's mismatch)
        raise InputError(f"{directory}: refused")

    monkeypatch.setattr(C, "_check_config", refuse)
    _one_line_exit_2(["calibrate", "--dir", tmp_path / "cal"], capsys, "refused")
    assert not (tmp_path / "cal").exists()
    (tmp_path / "mine").mkdir()   # a folder that was there before is left alone, empty or not
    _one_line_exit_2(["calibrate", "--dir", tmp_path / "mine"], capsys, "refused")
    assert (tmp_path / "mine").is_dir()


def test_a_campaign_refused_after_its_lock_leaves_no_folder(tmp_path):
    from analysis.cli._common import no_empty_folder_left
    from doe.campaign_store import CampaignLock
    from seedcal.errors import InputError
    d = tmp_path / "new"
    with pytest.raises(InputError), no_empty_folder_left(d):
        d.mkdir()
        with CampaignLock(d):
            (d / "runs").mkdir()
            raise InputError("refused once locked")
    assert not d.exists()
    d.mkdir()
    (d / "notes.txt").write_text("the user's")
    with pytest.raises(InputError), no_empty_folder_left(d / "sub"):
        (d / "sub").mkdir()
        (d / "sub" / "kept.txt").write_text("a file is never removed")
        raise InputError("refused")
    assert (d / "sub" / "kept.txt").exists()


# ---------------------------------------------------------------------------------- checkpoints (item 2)

def test_the_stop_message_promises_a_checkpoint_only_where_one_is_written():
    from analysis.cli.simulate import _checkpoint_promise
    from dem_core.presets import load_config
    smoke = load_config("smoke")
    assert smoke["output.checkpoint_every_s"] == 0   # no periodic checkpoints, but a stop still writes one
    assert _checkpoint_promise(smoke, "out") == "with a checkpoint"
    assert "no --out" in _checkpoint_promise(load_config("quick"), None)
    assert _checkpoint_promise(load_config("quick"), "out") == "with a checkpoint"
    assert _checkpoint_promise(load_config("smoke", sets=["output.checkpoint_every_s=1"]), "out") == \
        "with a checkpoint"


def test_status_while_a_campaign_commits_is_never_refused(tmp_path):
    # the ledger is read before the store's counts, and the writer updates it after each
    # commit: a reader racing the writer sees a store at least as far as the ledger
    from doe.campaign import campaign_status
    n = 120
    fit, plan = equation2_fit_json(tmp_path), _plan(tmp_path, n)
    d = tmp_path / "c"
    pid = _forked_campaign(plan, d, f"surface:{fit}")
    seen, done = [], False
    while not done:
        done = os.waitpid(pid, os.WNOHANG)[0] != 0
        if store_path(d).exists() and _has_runs(d):
            seen.append(campaign_status(d).done)   # raises on a false alarm
    assert seen == sorted(seen) and seen[-1] == n and len(set(seen)) > 3, seen


# ---------------------------------------------------------------------------------- the fault tier (-m faults)
# Each test injects its faults at moments and places drawn from a seeded generator, checks every
# invariant after each, and asserts the count of each outcome (the numbers docs/reliability.md
# gives). Run: pytest -m faults tests/test_faults.py

faults = pytest.mark.faults


@pytest.fixture(autouse=True)
def _faults_tier_only_when_asked(request):
    if "faults" in request.keywords and "faults" not in (request.config.getoption("-m") or "") \
            and not os.environ.get("SEEDCAL_FAULTS"):
        pytest.skip("fault-injection tier: run with -m faults (or SEEDCAL_FAULTS=1)")


def _forked_campaign(plan, d, spec, workers=1, error_file=None):
    """A campaign in a forked child (no start-up imports: a kill can land within milliseconds).
    Exit status 0, 2 (InputError, its message in `error_file`, default DIR.error) or 3 (anything
    else, its traceback there)."""
    error_file = error_file or f"{d}.error"
    pid = os.fork()
    if pid == 0:   # pragma: no cover (the child)
        code = 0
        try:
            from analysis.evaluators.registry import make_evaluator
            from doe.campaign import run_campaign
            from seedcal.errors import InputError
            try:
                run_campaign(plan, d, make_evaluator(spec), workers=workers, seed=5)
            except InputError as exc:
                code = 2
                with open(error_file, "w") as fh:
                    fh.write(str(exc))
        except BaseException:
            code = 3
            import traceback
            with contextlib.suppress(OSError), open(error_file, "w") as fh:
                fh.write(traceback.format_exc())
        os._exit(code)
    return pid


def _store_invariants(d, n):
    """Every run once, none done twice; the store passes its integrity check. Returns done runs."""
    con = sqlite3.connect(f"{store_path(d).as_uri()}?mode=ro", uri=True)
    try:
        assert con.execute("PRAGMA integrity_check").fetchall() == [("ok",)]
        rows = con.execute("SELECT run, status, attempts FROM runs ORDER BY run").fetchall()
    finally:
        con.close()
    assert [r[0] for r in rows] == list(range(1, n + 1))
    assert all(a <= 1 for _, s, a in rows if s == "done")   # a committed run is never evaluated again
    return sum(s == "done" for _, s, _ in rows)


def _reference(tmp_path, plan, spec):
    from analysis.evaluators.registry import make_evaluator
    from doe.campaign import campaign_results, run_campaign
    run_campaign(plan, tmp_path / "ref", make_evaluator(spec.split(",delay")[0]), seed=5)
    return campaign_results(tmp_path / "ref").frame


KILLS = 10


@faults
def test_kill_9_at_random_moments(tmp_path):
    from doe.campaign import campaign_results
    n = 100
    fit, plan = equation2_fit_json(tmp_path), _plan(tmp_path, n)
    spec = f"surface:{fit},noise=0.3,delay=0.004"
    ref = _reference(tmp_path, plan, spec)
    d = tmp_path / "c"
    rng = np.random.default_rng(30)
    outcomes = {"before the store": 0, "mid-campaign": 0, "after the end": 0}
    done = 0
    for k in range(KILLS):
        pid = _forked_campaign(plan, d, spec)
        if k:   # the first kill lands during start-up; the others at a random moment after a commit
            _wait_for_a_commit(d, pid)
        time.sleep(float(rng.uniform(0.0, 0.15)))
        os.kill(pid, 9)
        os.waitpid(pid, 0)
        if not store_path(d).exists() or not _has_runs(d):
            outcomes["before the store"] += 1
            continue
        now = _store_invariants(d, n)
        assert now >= done   # nothing committed is lost
        outcomes["mid-campaign" if now < n else "after the end"] += 1
        done = now
    assert outcomes["mid-campaign"] >= KILLS - 2, outcomes
    pid = _forked_campaign(plan, d, spec)
    assert os.waitpid(pid, 0)[1] == 0
    assert _store_invariants(d, n) == n
    pd.testing.assert_frame_equal(campaign_results(d).frame, ref, check_exact=True)


def _wait_for_a_commit(d, pid, timeout=30):
    from doe.campaign_store import read_ledger
    before = (read_ledger(d) or {}).get("recorded", 0)
    deadline = time.monotonic() + timeout
    while (read_ledger(d) or {}).get("recorded", 0) == before and time.monotonic() < deadline:
        if os.waitpid(pid, os.WNOHANG)[0]:
            raise AssertionError("the campaign ended before it was killed")
        time.sleep(0.002)


def _has_runs(d):
    try:
        con = sqlite3.connect(f"{store_path(d).as_uri()}?mode=ro", uri=True)
        try:
            return con.execute("SELECT COUNT(*) FROM runs").fetchone()[0] > 0
        finally:
            con.close()
    except sqlite3.DatabaseError:
        return False


WAL_REMOVALS = 8


@faults
def test_wal_removed_after_a_kill_at_random_moments(tmp_path, capsys):
    """kill -9, then the -wal (and -shm) deleted: refused every time, and going on as the message
    says never re-runs what the main file holds."""
    from doe.campaign_store import read_ledger
    n = 40
    fit, plan = equation2_fit_json(tmp_path), _plan(tmp_path, n)
    spec = f"surface:{fit},noise=0.3,delay=0.004"
    rng = np.random.default_rng(31)
    refused = silently = 0
    for k in range(WAL_REMOVALS):
        d = tmp_path / f"c{k}"
        pid = _forked_campaign(plan, d, spec)
        if k % 4:   # one in four during start-up (store creation), the others after a commit
            _wait_for_a_commit(d, pid)
        time.sleep(float(rng.uniform(0.0, 0.15)))
        os.kill(pid, 9)
        os.waitpid(pid, 0)
        if not (d / "campaign.sqlite-wal").exists():
            continue   # killed before the store (or after its clean close): nothing to remove
        os.unlink(d / "campaign.sqlite-wal")
        with contextlib.suppress(FileNotFoundError):
            os.unlink(d / "campaign.sqlite-shm")
        rc, _, err = run_cli(["status", d], capsys)
        if rc == 2 and "missing after an unclean stop" in err:
            refused += 1
        else:
            silently += 1
            continue
        committed = (read_ledger(d) or {}).get("recorded", 0)
        os.unlink(d / LOCK_NAME)   # the way on the message gives
        con = sqlite3.connect(f"{store_path(d).as_uri()}?immutable=1", uri=True)
        kept = con.execute("SELECT COUNT(*) FROM runs WHERE status = 'done'").fetchone()[0] \
            if _has_runs(d) else 0
        con.close()
        pid = _forked_campaign(plan, d, spec)
        assert os.waitpid(pid, 0)[1] == 0
        assert _store_invariants(d, n) == n
        assert kept <= committed
    assert silently == 0 and refused >= WAL_REMOVALS // 2, (refused, silently)


FLIPS = 40


@faults
def test_bytes_flipped_anywhere_in_a_finished_store(tmp_path):
    """One byte changed at a random offset: either refused, or everything read is unchanged."""
    from doe.campaign import campaign_results, campaign_status
    from seedcal.errors import InputError
    fit, plan = equation2_fit_json(tmp_path), _plan(tmp_path, 30)
    spec = f"surface:{fit},noise=0.3"
    ref = _reference(tmp_path, plan, spec)
    ref_status = campaign_status(tmp_path / "ref").to_dict()
    src = store_path(tmp_path / "ref").read_bytes()
    rng = np.random.default_rng(32)
    outcome = {"refused": 0, "unchanged": 0}
    for k in range(FLIPS):
        d = tmp_path / f"f{k}"
        d.mkdir()
        raw = bytearray(src)
        at = int(rng.integers(0, len(raw)))
        raw[at] ^= int(rng.integers(1, 256))
        store_path(d).write_bytes(bytes(raw))
        try:
            got, status = campaign_results(d).frame, campaign_status(d).to_dict()
        except InputError:
            outcome["refused"] += 1
            continue
        pd.testing.assert_frame_equal(got, ref, check_exact=True)   # never silently different
        status["directory"] = ref_status["directory"]
        assert status == ref_status, at
        outcome["unchanged"] += 1
    assert sum(outcome.values()) == FLIPS and outcome["refused"] > 0, outcome


@faults
def test_a_full_disk_stops_with_one_line_and_resumes(tmp_path):
    """The disk (a 4 MiB tmpfs) filled up while a campaign runs: it stops with exit 2 and one
    line, keeps every run it committed, and once there is room completes with the results of
    an uninterrupted campaign."""
    if os.geteuid() != 0:
        pytest.skip("mounting a small tmpfs needs root")
    from doe.campaign import campaign_results
    from doe.campaign_store import read_ledger
    n = 300
    fit, plan = equation2_fit_json(tmp_path), _plan(tmp_path, n)
    spec = f"surface:{fit},noise=0.3,delay=0.002"
    ref = _reference(tmp_path, plan, spec)
    m = tmp_path / "small"
    m.mkdir()
    if not _mount("-t", "tmpfs", "-o", "size=4m", "tmpfs", str(m)):
        pytest.skip("cannot mount a tmpfs here")
    pid = None
    try:
        d = m / "c"
        pid = _forked_campaign(plan, d, spec, error_file=tmp_path / "c.error")
        deadline = time.monotonic() + 30
        while (read_ledger(d) or {}).get("recorded", 0) < 10 and time.monotonic() < deadline:
            time.sleep(0.01)
        with contextlib.suppress(OSError), open(m / "filler", "wb", buffering=0) as fh:
            while True:   # every free byte, now
                fh.write(b"\0" * 4096)
        code = os.waitpid(pid, 0)[1] >> 8
        err = (tmp_path / "c.error").read_text()
        assert code == 2, err
        assert "\n" not in err and "full" in err and "rerun to resume" in err, err
        os.unlink(m / "filler")
        first = _store_invariants(d, n)
        assert 10 <= first < n
        pid = _forked_campaign(plan, d, spec, error_file=tmp_path / "c.error")
        assert os.waitpid(pid, 0)[1] == 0, (tmp_path / "c.error").read_text()
        assert _store_invariants(d, n) == n
        pd.testing.assert_frame_equal(campaign_results(d).frame, ref, check_exact=True)
    finally:
        with contextlib.suppress(ChildProcessError, ProcessLookupError, TypeError):
            os.kill(pid, 9)
            os.waitpid(pid, 0)
        subprocess.run(["umount", str(m)], check=True)


def test_a_killed_dem_runs_folder_keeps_its_start_snapshot_with_its_checkpoint(tmp_path):
    # a DEM run resumed from a turning checkpoint does not draw snapshot_start.png again: the
    # campaign, which empties a pending run's folder but for the evaluator's resume files, lost it
    from analysis.evaluators.dem import DrumEvaluator
    from doe.campaign import _fresh_run_dir, run_dir_of
    d = run_dir_of(tmp_path, 3)
    d.mkdir(parents=True)
    for name in ("checkpoint.npz", "snapshot_start.png", "angle_series.csv", "result.json"):
        (d / name).write_bytes(b"x")
    _fresh_run_dir(tmp_path, 3, tuple(DrumEvaluator.resume_files))
    assert sorted(p.name for p in d.iterdir()) == ["checkpoint.npz", "snapshot_start.png"]
