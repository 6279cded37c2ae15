"""What `seedcal calibrate` says while it runs (issue 25, item 2): its banner before the first
run, progress lines with the overall count and ETA when stderr is not a terminal (a log), and
`seedcal status` on a calibration folder. The reporter is `seedcal.progress.RunProgress` (its
terminal-or-log logic shared with `SimulationProgress`, tests/test_simulate.py)."""
from __future__ import annotations

import io
import json
import re


from analysis.cli import main
from seedcal.progress import RunProgress


class _Clock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def test_lines_carry_the_overall_count_and_eta():
    clock, buf = _Clock(), io.StringIO()   # StringIO is no terminal: lines, not a bar
    p = RunProgress({"screening": 4, "design": 6}, label="job", stream=buf, every_s=0, clock=clock)
    st = p("screening")
    st.total = 4
    for i in range(1, 5):
        clock.t += 10.0
        st(i, 0)
    lines = buf.getvalue().splitlines()
    assert len(lines) == 4 and all(ln.startswith("job: screening ") for ln in lines)
    # after 1 run in 10 s, 9 runs of the 10 expected are left: 90 s
    assert "screening 1/4 runs, overall 1/10 runs, 10 s elapsed, overall ETA 90 s" in lines[0]
    # after 4 runs in 40 s: 6 left at 10 s each
    assert "overall 4/10 runs, 40 s elapsed, overall ETA 60 s" in lines[3]
    d = p("design")
    d.total = 5        # the stage's own count replaces the estimate of 6
    clock.t += 10.0
    d(5, 1)
    assert buf.getvalue().splitlines()[-1] == "job: design 5/5 runs, 1 failed, overall 9/9 runs, 50 s elapsed"


def test_lines_are_throttled_but_each_stage_end_prints():
    clock, buf = _Clock(), io.StringIO()
    p = RunProgress({"a": 10}, stream=buf, every_s=30, clock=clock)
    st = p("a")
    st.total = 10
    for i in range(1, 11):
        clock.t += 5.0
        st(i, 0)
    # the first run prints; then one line per 30 s (runs 7 at 35 s); the stage's end always
    assert [int(re.search(r"a (\d+)/10", ln).group(1)) for ln in buf.getvalue().splitlines()] == [1, 7, 10]


def test_an_adaptive_stage_counts_across_its_batches():
    clock, buf = _Clock(), io.StringIO()
    p = RunProgress({"design": 17}, growing={"design"}, stream=buf, every_s=0, clock=clock)
    st = p("design")
    st.total = 10      # the initial design; the budget of 17 stays the estimate
    clock.t += 10.0
    st(10, 0)
    assert p.overall() == (10, 17)
    st.total = 1       # the next batch starts from 0 again
    clock.t += 1.0
    st(1, 0)
    assert p.overall() == (11, 17)
    assert "design 11/11 runs, overall 11/17 runs" in buf.getvalue().splitlines()[-1]


def test_a_terminal_gets_one_redrawn_bar():
    clock, buf = _Clock(), io.StringIO()
    p = RunProgress({"s": 2}, stream=buf, tty=True, clock=clock)
    st = p("s")
    st.total = 2
    clock.t += 1
    st(1, 0)
    clock.t += 1
    st(2, 0)
    text = buf.getvalue()
    assert text.count("\r") == 2 and text.endswith("\n") and text.count("\n") == 1
    # half done after 1 s: half the bar, the stage's count, the overall one and the ETA's clock time
    assert text.startswith("\r[" + "#" * 15 + "." * 15 + "] s 1/2 runs, overall 1/2 runs, 1 s elapsed, "
                           "overall ETA 1 s (")
    assert text.endswith("\r[" + "#" * 30 + "] s 2/2 runs, overall 2/2 runs, 2 s elapsed  \n")


def test_a_terminal_bar_is_drawn_at_every_run_and_a_log_is_throttled():
    # the one reporter (seedcal.progress._Reporter) decides: a terminal redraws at every run, a
    # log writes at most one line per every_s (and at the stage's end)
    for tty, expected in ((True, 4), (False, 2)):
        clock, buf = _Clock(), io.StringIO()
        st = RunProgress({"s": 4}, stream=buf, tty=tty, every_s=60, clock=clock)("s")
        st.total = 4
        for i in range(1, 5):
            clock.t += 1
            st(i, 0)
        text = buf.getvalue()
        assert (text.count("\r") if tty else len(text.splitlines())) == expected, tty


def test_calibrate_prints_its_banner_before_the_first_stage(tmp_path, monkeypatch, capsys):
    import analysis.calibration.workflow as cal
    from analysis.calibration.files import CalibrationIncomplete
    seen = {}

    def fake(directory, evaluator, **kw):
        seen["out_at_start"] = capsys.readouterr().out   # what a log holds when the first run starts
        raise CalibrationIncomplete("stopped by the test")

    monkeypatch.setattr(cal, "calibrate", fake)
    assert main(["calibrate", "--evaluator", "study", "--dir", str(tmp_path / "c")]) == 1
    assert seen["out_at_start"].startswith("evaluator: study")


def test_calibrate_logs_progress_when_stderr_is_not_a_terminal(tmp_path, capsys):
    d = tmp_path / "cal"
    assert main(["calibrate", "--evaluator", "study", "--dir", str(d), "--no-report"]) == 0
    err = capsys.readouterr().err.splitlines()
    logged = [ln for ln in err if ln.startswith("seedcal calibrate: ")]
    # every stage ends with a line, the last one with the whole count
    for stage in ("screening", "design", "validation"):
        assert any(ln.startswith(f"seedcal calibrate: {stage} ") for ln in logged), stage
    from doe.campaign import campaign_status
    n = sum(campaign_status(d / s).n_runs for s in ("1_screening", "2_design", "3_validation"))
    assert f"overall {n}/{n} runs" in logged[-1]
    assert any("overall ETA" in ln for ln in logged)

    # `seedcal status` on the calibration folder: each stage, and the totals
    assert main(["status", str(d)]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"Calibration {d}: finished; {n}/{n} runs done")
    for s in ("1_screening", "2_design", "3_validation"):
        assert f"stage {s}:" in out
    assert main(["status", str(d), "--json"]) == 0
    js = json.loads(capsys.readouterr().out)
    assert js["finished"] and js["done"] == n and [s["stage"] for s in js["stages"]] == [
        "1_screening", "2_design", "3_validation"]


def test_status_of_a_folder_that_is_neither(tmp_path, capsys):
    assert main(["status", str(tmp_path)]) == 2
    assert "not a calibration folder" in capsys.readouterr().err


def test_status_of_a_calibration_not_started_far(tmp_path, capsys):
    import shutil
    d = tmp_path / "cal"
    assert main(["calibrate", "--evaluator", "study", "--dir", str(d), "--no-report"]) == 0
    capsys.readouterr()
    for name in ("calibration.json", "3_validation"):
        p = d / name
        shutil.rmtree(p) if p.is_dir() else p.unlink()
    assert main(["status", str(d)]) == 0
    out = capsys.readouterr().out
    assert "not finished (rerun the same seedcal calibrate to go on)" in out and "3_validation" not in out


def test_the_wall_stage_counts_every_wall_from_its_start(tmp_path, capsys):
    assert main(["calibrate", "--dir", str(tmp_path / "w"), "--stage", "walls", "--evaluator", "synthetic",
                 "--levels", "0.01,0.03,0.05", "--repeats", "2", "--no-report"]) == 0
    logged = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("seedcal calibrate: ")]
    # two walls of 3 levels x 2 repeats: 12 runs, known before the first wall's first run
    assert "Q235 1/6 runs, overall 1/12 runs" in logged[0]
    assert "ABS 6/6 runs, overall 12/12 runs" in logged[-1]
