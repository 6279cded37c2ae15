"""Every notebook in notebooks/ executes without error (DESIGN.md: "notebooks/ executed in CI").

The py:percent scripts (jupytext) are the source of truth; no .ipynb is committed. Each one is
read with jupytext and executed cell by cell with nbclient in a Jupyter kernel running THIS
interpreter (a kernelspec written to a temporary folder: nothing is registered globally), so
a notebook sees the same seedcal as the tests. Any cell error fails the test (nbclient's
default `allow_errors=False`), with the cell and its traceback in the message.

`test_every_notebook_is_executed` fails when a notebook in notebooks/ is not in `NOTEBOOKS`
(as PySDM's `test_tests_completeness.py`): adding a notebook without running it is an error,
and so is an .ipynb without its py:percent source.

Set SEEDCAL_NOTEBOOK_OUT=DIR to keep the executed notebooks (DIR/<name>.ipynb, with outputs).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

NOTEBOOK_DIR = Path(__file__).resolve().parent.parent / "notebooks"

# notebook -> cell timeout [s] (generous: 2 shared cores, Numba compilation included)
NOTEBOOKS = {
    "01_reproduce_the_study.py": 240,
    "02_one_drum_simulation.py": 300,
    "03_end_to_end_calibration.py": 240,
    "04_statistics_tour.py": 180,
}

KERNEL_NAME = "seedcal-test-python"


def _notebook_files() -> set[str]:
    return {p.name for p in NOTEBOOK_DIR.iterdir() if p.suffix in (".py", ".ipynb") and not p.name.startswith("_")}


def test_every_notebook_is_executed():
    present = _notebook_files()
    not_run = sorted(n for n in present if n.endswith(".py") and n not in NOTEBOOKS)
    assert not not_run, f"notebooks not executed by tests/test_notebooks.py (add them to NOTEBOOKS): {not_run}"
    # an .ipynb must be generated from its py:percent source, which is the one executed
    orphans = sorted(n for n in present if n.endswith(".ipynb") and n[:-len(".ipynb")] + ".py" not in present)
    assert not orphans, f"notebooks without their py:percent source: {orphans}"
    missing = sorted(set(NOTEBOOKS) - present)
    assert not missing, f"NOTEBOOKS names files that are not in notebooks/: {missing}"


@pytest.mark.parametrize("name", sorted(NOTEBOOKS))
def test_notebook_is_py_percent(name):
    text = (NOTEBOOK_DIR / name).read_text(encoding="utf-8")
    assert "format_name: percent" in text.split("# ---", 2)[1], f"{name}: not a jupytext py:percent script"
    assert text.count("# %%") >= 2, f"{name}: no cells"


@pytest.fixture(scope="module")
def kernel_dirs(tmp_path_factory):
    """A kernelspec for the current interpreter in a temporary folder."""
    root = tmp_path_factory.mktemp("kernels")
    spec = root / KERNEL_NAME
    spec.mkdir()
    (spec / "kernel.json").write_text(json.dumps({
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "seedcal (test interpreter)",
        "language": "python",
        # figures as outputs (the tests' conftest sets MPLBACKEND=Agg for this process)
        "env": {"MPLBACKEND": "module://matplotlib_inline.backend_inline", "PYTHONHASHSEED": "0"},
    }), encoding="utf-8")
    return [str(root)]


def test_show_outside_a_notebook_writes_the_figure(tmp_path, monkeypatch, capsys):
    """A notebook run as a script: no IPython display (the main install has no IPython; with
    it, display() outside a kernel prints ``<IPython.core.display.Image object>``)."""
    from matplotlib.figure import Figure
    from analysis.report import plots
    monkeypatch.setitem(sys.modules, "IPython", None)   # the main install
    monkeypatch.setenv("SEEDCAL_FIGURE_DIR", str(tmp_path / "figs"))
    fig = Figure(figsize=(2, 2))
    fig.subplots().plot([0, 1], [0, 1])
    path = plots.show(fig)
    out = capsys.readouterr().out
    assert out == f"figure written to {path}\n" and "IPython" not in out
    assert Path(path).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    monkeypatch.delitem(sys.modules, "IPython")        # IPython installed, but no kernel
    pytest.importorskip("IPython")
    second = plots.show(fig)
    assert second != path and "Image object" not in capsys.readouterr().out


def _shown(name) -> int:
    """Figures the notebook shows (its ``show(...)`` calls)."""
    import re
    return len(re.findall(r"^show\(", (NOTEBOOK_DIR / name).read_text(encoding="utf-8"), flags=re.M))


# a plain script on the main install: IPython made unimportable before the notebook runs
_AS_SCRIPT = "import runpy, sys; sys.modules['IPython'] = None; runpy.run_path(sys.argv[1], run_name='__main__')"


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(NOTEBOOKS))
def test_notebook_runs_as_a_plain_script(name, tmp_path):
    root = NOTEBOOK_DIR.parent
    env = dict(os.environ, PYTHONPATH=str(root) + os.pathsep + os.environ.get("PYTHONPATH", ""),
               SEEDCAL_FIGURE_DIR=str(tmp_path / "figures"), MPLBACKEND="Agg")
    done = subprocess.run([sys.executable, "-c", _AS_SCRIPT, str(NOTEBOOK_DIR / name)], cwd=tmp_path, env=env,
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "IPython" not in done.stdout
    shown = _shown(name)
    assert shown and len(list((tmp_path / "figures").glob("figure-*.png"))) == shown


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(NOTEBOOKS))
def test_notebook_executes(name, kernel_dirs, tmp_path):
    # the packages are in the `test` extra; the completeness test above runs without them
    jupytext = pytest.importorskip("jupytext")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    from jupyter_client.kernelspec import KernelSpecManager
    from jupyter_client.manager import KernelManager

    nb = jupytext.read(NOTEBOOK_DIR / name)
    km = KernelManager(kernel_name=KERNEL_NAME, kernel_spec_manager=KernelSpecManager(kernel_dirs=kernel_dirs))
    client = nbclient.NotebookClient(nb, km=km, timeout=NOTEBOOKS[name], allow_errors=False,
                                     resources={"metadata": {"path": str(tmp_path)}})
    client.execute()  # raises CellExecutionError (cell source and traceback) on any error
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.output_type == "error"]
    assert not errors
    # figures are images, not the repr of an Image object alone (a display's text/plain beside
    # its image/png is only the fallback of a front end that shows no pictures)
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    texts = [str(o.get("text", "")) + str(o.get("data", {}).get("text/plain", "")) for o in outputs
             if "image/png" not in o.get("data", {})]
    assert not [t for t in texts if "IPython.core.display.Image object" in t]
    n_shown = _shown(name)
    assert sum("image/png" in o.get("data", {}) for o in outputs) >= n_shown
    n_code = sum(c.cell_type == "code" for c in nb.cells)
    assert n_code and all(c.get("execution_count") for c in nb.cells if c.cell_type == "code" and c.source.strip())
    out = os.environ.get("SEEDCAL_NOTEBOOK_OUT")
    if out:
        Path(out).mkdir(parents=True, exist_ok=True)
        jupytext.write(nb, Path(out) / (Path(name).stem + ".ipynb"), fmt="ipynb")
