"""Issue 29: analysis, doe and dem_core have a documented public surface, and the quickstart runs."""
import importlib
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize("package", ["analysis", "doe", "dem_core"])
def test_every_public_name_resolves(package):
    mod = importlib.import_module(package)
    assert mod.__all__, f"{package} exports nothing"
    missing = [n for n in mod.__all__ if getattr(mod, n, None) is None]
    assert not missing
    assert set(mod.__all__) <= set(dir(mod))


def test_names_in_the_quickstart_table_are_public():
    text = (ROOT / "docs" / "api-quickstart.md").read_text()
    for package in ("analysis", "doe", "dem_core"):
        row = next(line for line in text.splitlines() if line.startswith(f"| `{package}` |"))
        names = re.findall(r"`(\w+)`", row.split("|")[2])
        assert names and set(names) <= set(importlib.import_module(package).__all__), package


def test_import_is_light():
    """The surface loads on first use: importing the packages pulls in neither statsmodels nor numba."""
    code = ("import sys, analysis, doe, dem_core; "
            "print(sorted(m for m in ('statsmodels', 'numba') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_the_command_lines_parser_loads_no_numerical_library():
    """`seedcal --help` (and every command's parsing) builds the parser without the libraries the
    commands use: each subcommand imports its own when it runs."""
    code = ("import sys, analysis.cli as cli; cli.build_parser(); "
            "print(sorted(m for m in ('pandas', 'scipy', 'statsmodels', 'numba', 'pyDOE3', 'sklearn', "
            "'matplotlib', 'doe', 'dem_core') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
    # and the help itself is still complete: every subcommand is listed
    help_text = subprocess.run([sys.executable, "-m", "analysis.cli", "--help"], cwd=ROOT, capture_output=True,
                               text=True, check=True).stdout
    for command in ("calibrate", "simulate", "plan", "fit", "invert", "predict", "run", "report", "status"):
        assert command in help_text


def test_quickstart_example_runs(capsys):
    text = (ROOT / "docs" / "api-quickstart.md").read_text()
    code = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    assert len(code.strip().splitlines()) <= 10
    exec(compile(code, "api-quickstart.md", "exec"), {})
    out = capsys.readouterr().out
    assert "Lack of Fit" in out and "pi_low" in out and "curve" in out
