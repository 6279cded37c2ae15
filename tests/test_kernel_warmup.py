"""tests/kernel_warmup.py, which tests/conftest.py runs before the workers of a whole run start."""
import subprocess
import sys
from pathlib import Path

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
