"""Damaged campaign stores are caught, never used (issue 30, item 3): a -wal file lost after a
kill -9, an older copy put back, garbled pages, a changed digit, a broken JSON cell, a missing
meta entry; and read-only folders, a lock file that is a folder. Each ends in exit 2 with one
line saying how to recover, and changes nothing. The random fault tier is test_faults.py."""
import json
import os
import shutil
import sqlite3
import subprocess
import sys

import pytest
from cli_util import ROOT, equation2_fit_json, run_cli

from doe.campaign import campaign_results, campaign_status
from doe.campaign_store import LOCK_NAME, CampaignStore, store_path
from seedcal import data


@pytest.fixture
def campaign(tmp_path):
    """A finished 17-run campaign (Table 9's plan through Equation 2) and its command line."""
    plan = tmp_path / "plan.csv"
    data.load_table("table9_bbd_angles").drop(columns=["angle_deg"]).to_csv(plan, index=False)
    d = tmp_path / "c"
    args = ["run", plan, "--dir", d, "--evaluator", f"surface:{equation2_fit_json(tmp_path)}"]
    return d, args


# a campaign that kills itself (kill -9) inside the evaluator of run `k + 1`, after k commits
_KILLED_AT = """
import os, sys
from analysis.evaluators.registry import make_evaluator
from doe.campaign import run_campaign
ev = make_evaluator(sys.argv[3])
k = int(sys.argv[4])
class Dying:
    parameters, responses, config, spec = ev.parameters, ev.responses, ev.config, ev.spec
    n = 0
    def __call__(self, params, seed):
        Dying.n += 1
        if Dying.n > k:
            os.kill(os.getpid(), 9)
        return ev(params, seed)
run_campaign(sys.argv[1], sys.argv[2], Dying())
"""


def _killed_after(campaign, k):
    d, args = campaign
    env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run([sys.executable, "-c", _KILLED_AT, str(args[1]), str(d), args[5], str(k)], cwd=ROOT,
                          env=env, capture_output=True, timeout=120)
    assert proc.returncode == -9, proc.stderr.decode()
    assert (d / "campaign.sqlite-wal").exists()   # a killed writer leaves its WAL
    return d, args


def _done(d):
    con = sqlite3.connect(store_path(d))
    try:
        return con.execute("SELECT COUNT(*), MAX(attempts) FROM runs WHERE status = 'done'").fetchone()
    finally:
        con.close()


def _three_commands_refuse(d, args, capsys, *words):
    for argv in (args, ["status", d], ["results", d, "--out", d.parent / "r.csv"]):
        rc, out, err = run_cli(argv, capsys)
        assert rc == 2 and err.count("\n") == 1, (argv[0], rc, err)
        assert all(w in err for w in words), (argv[0], err)
    assert not (d.parent / "r.csv").exists()


def test_a_wal_lost_after_a_kill_is_refused_and_the_way_on_keeps_the_main_file(campaign, capsys):
    d, args = _killed_after(campaign, 6)
    os.unlink(d / "campaign.sqlite-wal")
    os.unlink(d / "campaign.sqlite-shm")
    before = (d / "campaign.sqlite").read_bytes()
    _three_commands_refuse(d, args, capsys, "campaign.sqlite-wal file is missing after an unclean stop",
                           f"delete {d / LOCK_NAME}")
    assert (d / "campaign.sqlite").read_bytes() == before and not (d / "campaign.sqlite-wal").exists()
    # the way on that it names: what the main file holds (checkpointed at most a second before the
    # kill) is kept, only the runs lost with the -wal are evaluated again, each run done once
    con = sqlite3.connect(f"{store_path(d).as_uri()}?immutable=1", uri=True)
    kept = con.execute("SELECT COUNT(*) FROM runs WHERE status = 'done'").fetchone()[0]
    con.close()
    os.unlink(d / LOCK_NAME)
    rc, out, err = run_cli(args + ["--json"], capsys)
    assert rc == 0, err
    assert json.loads(out)["skipped_done"] == kept <= 6 and _done(d) == (17, 1)


def test_an_older_copy_put_back_is_refused(campaign, capsys):
    d, args = _killed_after(campaign, 3)
    backup = d.parent / "backup"
    backup.mkdir()
    for f in ("campaign.sqlite", "campaign.sqlite-wal"):   # a consistent copy of the store at 3 runs
        shutil.copy(d / f, backup / f)
    assert run_cli(args, capsys)[0] == 0      # resumed, finished, closed cleanly
    for f in ("campaign.sqlite", "campaign.sqlite-wal"):
        shutil.copy(backup / f, d / f)
    _three_commands_refuse(d, args, capsys, "holds 17 runs and 3 recorded outcomes, but 17 runs and 17 outcomes "
                                            "were committed", "were lost")


def test_a_store_deleted_after_commits_is_not_started_again(campaign, capsys):
    d, args = campaign
    assert run_cli(args, capsys)[0] == 0
    from doe.campaign_store import read_ledger
    assert read_ledger(d) == {"pid": read_ledger(d)["pid"], "store": "closed", "runs": 17, "recorded": 17}
    os.unlink(d / "campaign.sqlite")
    rc, _, err = run_cli(args, capsys)
    assert rc == 2 and "is missing or empty, but 17 runs" in err
    assert not (d / "campaign.sqlite").exists()


def _flip(path, offset, n=64):
    with open(path, "r+b") as fh:
        fh.seek(offset)
        raw = bytearray(fh.read(n))
        fh.seek(offset)
        fh.write(bytes(b ^ 0x5A for b in raw))


def test_garbled_pages_are_refused_by_every_command(campaign, capsys):
    d, args = campaign
    assert run_cli(args, capsys)[0] == 0
    size = (d / "campaign.sqlite").stat().st_size
    page = sqlite3.connect(store_path(d)).execute("PRAGMA page_size").fetchone()[0]
    assert size >= 3 * page
    _flip(d / "campaign.sqlite", 2 * page + 16, page // 2)   # inside the third page (a b-tree page)
    _three_commands_refuse(d, args, capsys, "corrupt campaign store")


def _sql(d, statement, *args):
    con = sqlite3.connect(store_path(d), isolation_level=None)
    con.execute(statement, args)
    con.close()


def test_one_changed_digit_in_a_result_is_refused_not_exported(campaign, capsys):
    d, args = campaign
    assert run_cli(args, capsys)[0] == 0
    con = sqlite3.connect(store_path(d))
    text = con.execute("SELECT responses FROM runs WHERE run = 9").fetchone()[0]
    con.close()
    i = next(i for i, c in enumerate(text) if c.isdigit() and c != "9" and i > text.index(":") + 3)
    _sql(d, "UPDATE runs SET responses = ? WHERE run = 9", text[:i] + "9" + text[i + 1:])
    _three_commands_refuse(d, args, capsys, "run 9: its stored record does not match its checksum")


def test_a_broken_json_cell_and_a_missing_meta_entry_are_exit_2(campaign, capsys):
    d, args = campaign
    assert run_cli(args, capsys)[0] == 0
    shutil.copytree(d, d.parent / "c2")
    _sql(d, "UPDATE runs SET plan_row = '{\"E\": 0.01' WHERE run = 4")
    _three_commands_refuse(d, args, capsys, "run 4")
    d2 = d.parent / "c2"
    _sql(d2, "DELETE FROM meta WHERE key = 'evaluator_spec'")
    _three_commands_refuse(d2, [args[0], args[1], "--dir", d2, *args[4:]], capsys,
                           "meta entry 'evaluator_spec' is missing")


def test_a_lock_file_that_is_a_folder_is_exit_2(campaign, capsys):
    d, args = campaign
    (d / LOCK_NAME).mkdir(parents=True)
    rc, _, err = run_cli(args, capsys)
    assert rc == 2 and "is a folder" in err and err.count("\n") == 1


def test_a_schema_1_store_is_read_and_upgraded_on_the_next_run(campaign, capsys):
    d, args = campaign
    assert run_cli(args, capsys)[0] == 0
    ref = campaign_results(d).frame
    os.unlink(d / LOCK_NAME)   # a store of an older seedcal: no checksums, no ledger
    _sql(d, "ALTER TABLE runs DROP COLUMN checksum")
    _sql(d, "UPDATE meta SET value = '1' WHERE key = 'schema_version'")
    assert campaign_status(d).done == 17
    assert run_cli(args, capsys)[0] == 0
    with CampaignStore.open(d, readonly=True) as store:
        assert store.meta["schema_version"] == "2"
    assert campaign_results(d).frame.equals(ref)


def test_a_changed_meta_entry_is_refused(campaign, capsys):
    d, args = campaign
    assert run_cli(args, capsys)[0] == 0
    _sql(d, "UPDATE meta SET value = '[\"E\", \"G\", \"F\"]' WHERE key = 'plan_columns'")   # columns swapped
    _three_commands_refuse(d, args, capsys, "its meta table does not match its checksum")
