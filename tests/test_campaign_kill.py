"""Kill -9 at random moments and resume (issue 6): every run present exactly once, committed
once, and the results bitwise identical to an uninterrupted campaign with the same seed.
Also: a second concurrent `seedcal run` on the same folder is refused while the first runs."""
import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
import uuid

import numpy as np
import pandas as pd
import pytest
from cli_util import ROOT, cli_process, done_count, kill_at_random_moments, without_progress

from analysis.cli import main
from analysis.evaluators.registry import make_evaluator
from doe.campaign import campaign_results, run_campaign
from doe.campaign_store import store_path
from seedcal import data
from seedcal.jsonio import dumps


def _fit_and_plan(tmp_path, n_runs):
    eq = data.load_properties("equation2")
    fit = {"response": "angle_deg", "coefficients": {"coded": dict(eq["coefficients"])},
           "factors": {"E": {"kind": "numeric", "low": 0.01, "high": 0.03},
                       "F": {"kind": "numeric", "low": 0.3, "high": 0.5},
                       "G": {"kind": "numeric", "low": 0.01, "high": 0.03}}}
    (tmp_path / "fit.json").write_text(dumps(fit))
    rng = np.random.default_rng(2024)
    pd.DataFrame({"run": np.arange(1, n_runs + 1), "E": rng.uniform(0.01, 0.03, n_runs),
                  "F": rng.uniform(0.3, 0.5, n_runs), "G": rng.uniform(0.01, 0.03, n_runs)}).to_csv(
        tmp_path / "plan.csv", index=False)
    return tmp_path / "fit.json", tmp_path / "plan.csv"


def _cli(*args):
    return cli_process(*args, stdout=subprocess.DEVNULL)


def test_sigkill_at_random_moments_then_resume_is_bitwise_identical(tmp_path):
    n = 80
    fit, plan = _fit_and_plan(tmp_path, n)
    # uninterrupted reference, same seed (delay changes timing only, not the config hash)
    ref_dir = tmp_path / "ref"
    run_campaign(plan, ref_dir, make_evaluator(f"surface:{fit},noise=0.5"), seed=11)
    ref = campaign_results(ref_dir).frame

    d = tmp_path / "killed"
    spec = f"surface:{fit},noise=0.5,delay=0.02"
    mid_campaign_kills = kill_at_random_moments(
        ["run", str(plan), "--dir", str(d), "--evaluator", spec, "--seed", "11"], d, n, max_pause=0.4,
        stdout=subprocess.DEVNULL)
    assert mid_campaign_kills >= 2, "the kills never landed inside the campaign: the test proves nothing"

    final = _cli("run", str(plan), "--dir", str(d), "--evaluator", spec, "--seed", "11")
    assert final.wait(timeout=120) == 0, final.stderr.read().decode()

    con = sqlite3.connect(store_path(d))
    rows = con.execute("SELECT run, status, attempts FROM runs ORDER BY run").fetchall()
    con.close()
    assert [r[0] for r in rows] == list(range(1, n + 1))          # every run, exactly once
    assert {r[1] for r in rows} == {"done"}
    assert {r[2] for r in rows} == {1}                            # each committed once, never repeated
    got = campaign_results(d).frame
    assert [v.hex() for v in got["angle_deg"]] == [v.hex() for v in ref["angle_deg"]]   # bitwise
    pd.testing.assert_frame_equal(got, ref, check_exact=True)


def test_second_concurrent_run_is_refused(tmp_path, capsys):
    fit, plan = _fit_and_plan(tmp_path, 40)
    d = tmp_path / "c"
    # 0.5 s a run: the first holds the lock for 20 s after its first commit, however loaded the
    # machine (it is killed as soon as the second has been refused)
    first = _cli("run", str(plan), "--dir", str(d), "--evaluator", f"surface:{fit},delay=0.5")
    try:
        deadline = time.monotonic() + 600   # start-up: seconds, minutes under load (a hang guard only)
        while done_count(d) == 0 and first.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert done_count(d) > 0
        assert main(["run", str(plan), "--dir", str(d), "--evaluator", f"surface:{fit},delay=0.05"]) == 2
        err = capsys.readouterr().err
        assert "another `seedcal run` is running on this folder" in err and f"pid {first.pid}" in err
    finally:
        first.send_signal(signal.SIGKILL)
        first.wait()
    # the killed holder's lock is gone with it: the campaign resumes and completes
    assert main(["run", str(plan), "--dir", str(d), "--evaluator", f"surface:{fit}"]) == 0
    assert done_count(d) == 40


TINY_DRUM = """\
[particles]
shape = "sphere"
sphere_diameter_m = 0.004
[drum]
fill_basis = "bulk"
diameter_m = 0.05
length_m = 0.012
rpm = 30
[time]
fill_s = 0.2
spin_up_s = 0.05
duration_s = 0.6
safety = 1.0
[angle]
frame_every_s = 0.01
slab = "all"
[output]
checkpoint_every_s = 0.05
snapshots = false
"""


def test_a_dem_run_killed_mid_run_resumes_from_its_checkpoint_bitwise(tmp_path):
    # kill -9 of `seedcal run` during a DEM run once the run's checkpoint is on disk: the resumed
    # campaign keeps that checkpoint (the evaluator's resume_files), the drum goes on from it, and
    # the result is an uninterrupted campaign's, bitwise
    (tmp_path / "tiny.toml").write_text(TINY_DRUM)
    pd.DataFrame({"run": [1], "pairs.seed-304.rolling_friction": [0.02], "pairs.seed-seed.static_friction": [0.4],
                  "pairs.seed-seed.rolling_friction": [0.02]}).to_csv(tmp_path / "plan.csv", index=False)
    spec = f"dem,preset=smoke,config={tmp_path / 'tiny.toml'}"
    args = ["run", str(tmp_path / "plan.csv"), "--evaluator", spec, "--seed", "11"]
    ref_dir, d = tmp_path / "ref", tmp_path / "killed"
    run_campaign(tmp_path / "plan.csv", ref_dir, make_evaluator(spec), seed=11)
    ref = campaign_results(ref_dir).frame

    ckpt = d / "runs" / "run-00001" / "checkpoint.npz"
    proc = _cli(*args, "--dir", str(d))
    deadline = time.monotonic() + 300
    while not ckpt.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert proc.poll() is None, "the run ended before its first checkpoint: the test proves nothing"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert done_count(d) == 0 and ckpt.exists()
    step = int(np.load(ckpt)["step"])

    final = _cli(*args, "--dir", str(d))
    assert final.wait(timeout=300) == 0, final.stderr.read().decode()
    notes = json.loads((ckpt.parent / "result.json").read_text())["notes"]
    assert any("resumed from" in n and n.endswith(f"(step {step})") for n in notes)
    got = campaign_results(d).frame
    assert [v.hex() for v in got["angle_deg"]] == [v.hex() for v in ref["angle_deg"]]
    pd.testing.assert_frame_equal(got, ref, check_exact=True)


def _tagged_processes(tag: str) -> list[int]:
    """Live processes whose environment carries `tag` (a child and everything it started)."""
    found = []
    for name in os.listdir("/proc"):
        if not name.isdigit():
            continue
        try:
            with open(f"/proc/{name}/environ", "rb") as fh:
                env = fh.read()
            with open(f"/proc/{name}/stat") as fh:
                state = fh.read().rsplit(")", 1)[1].split()[0]
        except OSError:   # gone meanwhile, or not ours
            continue
        if tag.encode() in env and state != "Z":
            found.append(int(name))
    return found


def _children(pid: int) -> list[int]:
    out = []
    for name in os.listdir("/proc"):
        if name.isdigit():
            try:
                with open(f"/proc/{name}/stat") as fh:
                    if int(fh.read().rsplit(")", 1)[1].split()[1]) == pid:
                        out.append(int(name))
            except OSError:
                continue
    return out


def _tagged_cli(tag, *args):
    env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""), SEEDCAL_TEST_TAG=tag)
    return subprocess.Popen([sys.executable, "-m", "analysis.cli", *args], cwd=ROOT, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="finds the workers in /proc (Linux)")
def test_workers_die_with_a_client_killed_while_its_pool_starts(tmp_path):
    # kill -9 of the client as soon as its worker processes exist, before they have imported
    # anything (the moment when a worker reading its parent's pid got 1 and waited forever)
    fit, plan = _fit_and_plan(tmp_path, 40)
    tag = uuid.uuid4().hex
    proc = _tagged_cli(tag, "run", str(plan), "--dir", str(tmp_path / "c"), "--evaluator",
                       f"surface:{fit},delay=0.05", "--workers", "2")
    try:
        deadline = time.monotonic() + 60
        while len(_children(proc.pid)) < 3 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.005)   # two workers and multiprocessing's resource tracker
        assert len(_children(proc.pid)) >= 3, "the pool never started: the test proves nothing"
        assert done_count(tmp_path / "c") == 0   # still starting up
    finally:
        proc.kill()
        proc.wait()
    deadline = time.monotonic() + 60   # a worker still importing leaves once it runs its initializer
    while _tagged_processes(tag) and time.monotonic() < deadline:
        time.sleep(0.1)
    left = _tagged_processes(tag)
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    proc.communicate(timeout=30)   # (an orphan holds the client's stderr: reading it would hang)
    assert left == [], f"worker processes outlived their killed client: {left}"


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="finds the workers in /proc (Linux)")
def test_sigterm_stops_a_worker_campaign_cleanly_and_it_resumes(tmp_path):
    fit, plan = _fit_and_plan(tmp_path, 40)
    d = tmp_path / "c"
    tag = uuid.uuid4().hex
    proc = _tagged_cli(tag, "run", str(plan), "--dir", str(d), "--evaluator", f"surface:{fit},delay=0.05",
                       "--workers", "2")
    deadline = time.monotonic() + 60
    while done_count(d) < 2 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    assert proc.poll() is None and done_count(d) >= 2, "the campaign ended before the signal: proves nothing"
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    err = err.decode()
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert "leaked" not in err and "Traceback" not in err, err
    (line,) = without_progress(err)   # one line, after the progress lines of the runs recorded
    assert "SIGTERM: stopped" in line and "rerun the same command" in line
    assert _tagged_processes(tag) == []   # the workers went with it, at once
    stopped_at = done_count(d)
    assert stopped_at < 40
    assert main(["run", str(plan), "--dir", str(d), "--evaluator", f"surface:{fit}"]) == 0
    con = sqlite3.connect(store_path(d))
    assert con.execute("SELECT COUNT(*), MAX(attempts) FROM runs WHERE status = 'done'").fetchone() == (40, 1)
    con.close()
