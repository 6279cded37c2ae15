"""tests/kernel_warmup.py, which tests/conftest.py runs beside the workers of a whole run."""
import subprocess
import sys
import time
from pathlib import Path

import pytest

import kernel_warmup

SCRIPT = Path(__file__).with_name("kernel_warmup.py")


def test_an_unknown_part_is_a_usage_error(capsys):
    assert kernel_warmup.main(["no_such_part"]) == 2
    assert "usage: python tests/kernel_warmup.py" in capsys.readouterr().err


def test_a_part_runs_its_kernels_in_a_process_of_its_own():
    # the non-periodic drum: after the periodic one the kernels are the same compiled versions
    out = subprocess.run([sys.executable, str(SCRIPT), "drum_open"], capture_output=True, text=True,
                         timeout=900)
    assert out.returncode == 0, out.stderr[-2000:]


def test_the_period_is_one_argument_type_for_closed_and_periodic_drums():
    # one compiled version of each kernel serves both kinds of drum (kernel_warmup's premise)
    from dem_core.neighbours import kernel_period
    assert type(kernel_period(0.0)) is type(kernel_period(0.04)) is float
    assert kernel_period(0.0) == 0.0 and kernel_period(0.04) == 0.04


def test_done_marker_on_success_and_failure_file_on_error(tmp_path, monkeypatch):
    done = tmp_path / "tests-warm-x"
    monkeypatch.setitem(kernel_warmup.PARTS, "nothing", lambda: None)
    assert kernel_warmup.main(["--done", str(done), "nothing"]) == 0
    assert done.read_text().endswith(" s\n")

    def boom():
        raise RuntimeError("no compiler here")
    monkeypatch.setitem(kernel_warmup.PARTS, "boom", boom)
    failed = tmp_path / "tests-warm-y.failed"
    with pytest.raises(RuntimeError):
        kernel_warmup.main(["--done", str(tmp_path / "tests-warm-y"), "boom"])
    assert "no compiler here" in failed.read_text() and not (tmp_path / "tests-warm-y").exists()
    assert kernel_warmup.main(["--done"]) == 2


def test_workers_wait_for_a_warmup_until_its_marker_or_its_end(tmp_path):
    """kernel_warmup.warmup_over: whether the warm-up the workers wait for is over."""
    import os

    from kernel_warmup import warmup_over
    done = tmp_path / "tests-warm-z"
    assert not warmup_over(os.getpid(), done)           # running (this process), no marker yet
    done.with_name(done.name + ".failed").write_text("x")
    assert warmup_over(os.getpid(), done)               # failed: the workers compile themselves
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    t0 = time.monotonic()
    while time.monotonic() - t0 < 60:     # ended, not reaped yet: a zombie, as the controller's child is
        with open(f"/proc/{child.pid}/stat") as fh:
            if fh.read().rsplit(")", 1)[1].split()[0] == "Z":
                break
        time.sleep(0.05)
    assert warmup_over(child.pid, tmp_path / "none")
    child.wait()
    assert warmup_over(child.pid, tmp_path / "none")     # reaped: no such process


def test_a_workers_first_kernel_compile_waits_for_the_warmup(tmp_path):
    """In a worker of a cold run (kernel_warmup.wait_before_compiling), the first call of a dem_core
    kernel waits until the warm-up's marker appears; a function of another module does not."""
    code = f"""
import os, sys, threading, time
sys.path.insert(0, {str(Path(__file__).parent)!r})
import numpy as np, numba
marker = {str(tmp_path / "tests-warm-w")!r}
os.environ["SEEDCAL_TESTS_WARMUP"] = f"{{os.getpid()}}:{{marker}}"
import kernel_warmup
kernel_warmup.wait_before_compiling("SEEDCAL_TESTS_WARMUP", 600)
numba.njit(lambda x: x + 1)(1)     # not a dem_core kernel: compiles with no marker ever written
from dem_core.angle import _rasterise_disks
threading.Timer(1.5, lambda: open(marker, "w").write("1 s")).start()
t0 = time.monotonic()
_rasterise_disks(np.zeros(1), np.zeros(1), np.ones(1), 0.0, 0.0, 0.5, np.zeros((2, 2), dtype=np.bool_))
print("kernel", time.monotonic() - t0)
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    t = dict(line.split() for line in out.stdout.splitlines())
    assert float(t["kernel"]) >= 1.4
