"""Running `seedcal` from a test: in-process (exit code, stdout, stderr), or as a child
process for the kill -9 tests, with the campaign store's count of finished runs."""
import os
import re
import signal
import sqlite3
import subprocess
import sys
import time

import numpy as np

from analysis.cli import main
from doe.campaign_store import store_path

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run_cli(argv, capsys):
    """``seedcal ARGV`` through `analysis.cli.main`; returns (exit code, stdout, stderr)."""
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def cli_process(*args, stdout=subprocess.PIPE):
    """``seedcal ARGS`` as a child process of this checkout (stderr piped)."""
    env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.Popen([sys.executable, "-m", "analysis.cli", *args], cwd=ROOT, env=env,
                            stdout=stdout, stderr=subprocess.PIPE)


def done_count(d):
    """Runs committed as done in the campaign store of folder `d` (0 without a store), read-only."""
    p = store_path(d)
    if not p.exists():
        return 0
    try:
        con = sqlite3.connect(f"{p.as_uri()}?mode=ro", uri=True)
        try:
            return con.execute("SELECT COUNT(*) FROM runs WHERE status = 'done'").fetchone()[0]
        finally:
            con.close()
    except sqlite3.DatabaseError:  # killed before the tables were committed
        return 0


def kill_at_random_moments(args, d, n, max_pause, attempts=4, stdout=subprocess.PIPE) -> int:
    """Start ``seedcal ARGS`` on campaign folder `d` (`n` runs) `attempts` times and SIGKILL it:
    the first time during start-up, then at a random moment (up to `max_pause` [s]) after its
    first new commit. Returns how many kills landed inside the campaign (after some new runs,
    before all `n`); the draws come from ``default_rng(7)``."""
    rng = np.random.default_rng(7)
    mid = 0
    for attempt in range(attempts):
        before = done_count(d)
        proc = cli_process(*args, stdout=stdout)
        if attempt == 0:
            time.sleep(float(rng.uniform(0.05, 0.5)))       # during start-up (imports, store creation)
        else:
            # start-up takes seconds, or minutes on a loaded machine: wait for the first new
            # commit however long it takes (the 600 s only guard a hung child), then
            deadline = time.monotonic() + 600
            while done_count(d) == before and proc.poll() is None and time.monotonic() < deadline:
                time.sleep(0.01)
            time.sleep(float(rng.uniform(0.0, max_pause)))  # kill at a random moment of the runs
        proc.send_signal(signal.SIGKILL)
        proc.communicate()
        if proc.returncode == -signal.SIGKILL and before < done_count(d) < n:
            mid += 1
    return mid


def equation2_fit_json(tmp_path):
    """Equation 2 (data/equation2.toml) over Table 8's levels as a `seedcal fit --json` file, for
    ``--evaluator surface:FILE``: a fast evaluator with the study's own response."""
    from seedcal import data
    from seedcal.jsonio import dumps
    eq = data.load_properties("equation2")
    t8 = data.load_table("table8_bbd_factor_levels").set_index("factor")
    fit = {"response": eq["response"], "coefficients": {"coded": dict(eq["coefficients"])},
           "factors": {f: {"kind": "numeric", "low": float(t8.loc[f, "level_minus1"]),
                           "high": float(t8.loc[f, "level_plus1"])} for f in "EFG"}}
    p = tmp_path / "fit.json"
    p.write_text(dumps(fit))
    return p


# `seedcal run` and `seedcal calibrate` write progress lines when stderr is not a terminal
# (seedcal.progress), before any error line
PROGRESS_LINE = re.compile(r"seedcal (run|calibrate): (\S+ )?\d+/\d+ runs")


def without_progress(text: str) -> list[str]:
    """`text`'s lines, less the progress lines."""
    return [ln for ln in text.strip().splitlines() if not PROGRESS_LINE.match(ln)]
