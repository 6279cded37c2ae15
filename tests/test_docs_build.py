"""The API reference (docs/, Sphinx autodoc + napoleon + MyST) builds from the docstrings.

The build is the one CI runs (`python -m sphinx -b html -q -E docs OUT`), in a fresh
interpreter. Warnings (an odd indentation in a docstring, an ambiguous cross-reference) are
allowed. The test fails on a failed build, on an ERROR / SEVERE / CRITICAL message (a
docstring that breaks the markup, a missing include), on a page that no toctree reaches, and
when the pages miss a module of doe, dem_core, analysis or seedcal (one that does not import
has no section), a `seedcal` subcommand or a data set, all found here independently of the
docs' own listing code.
"""
from __future__ import annotations

import importlib
import pkgutil
import re
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("sphinx")
pytest.importorskip("myst_parser")

ROOT = Path(__file__).resolve().parent.parent


def _modules(package: str) -> list[str]:
    pkg = importlib.import_module(package)
    out = []
    for m in pkgutil.walk_packages(pkg.__path__, package + "."):
        if not any(part.startswith("_") for part in m.name.split(".")[1:]):
            out.append(m.name)
    return out


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("docs")
    proc = subprocess.run([sys.executable, "-m", "sphinx", "-b", "html", "-q", "-E", "-d", str(out / ".doctrees"),
                           str(ROOT / "docs"), str(out / "html")], capture_output=True, text=True, cwd=ROOT,
                          timeout=600)
    return proc, out / "html"


def test_docs_build_without_errors(built):
    proc, html = built
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, log[-4000:]
    errors = [line for line in log.splitlines() if re.search(r"\b(ERROR|SEVERE|CRITICAL)\b", line)]
    assert not errors, "\n".join(errors[:20])
    # a page in docs/ that no toctree reaches is invisible: add it to docs/index.rst
    orphans = [line for line in log.splitlines() if "isn't included in any toctree" in line]
    assert not orphans, "\n".join(orphans)
    for page in ("index", "architecture", "api/doe", "api/dem_core", "api/analysis", "api/seedcal", "cli", "data",
                 "simulate-config", "notebooks"):
        assert (html / f"{page}.html").is_file(), page


@pytest.mark.parametrize("package", ["doe", "dem_core", "analysis", "seedcal"])
def test_every_module_is_documented(built, package):
    _, html = built
    page = (html / "api" / f"{package}.html").read_text(encoding="utf-8")
    missing = [m for m in _modules(package) if f'id="module-{m}"' not in page
               and not (package == "seedcal" and m == "seedcal.data")]
    assert not missing, f"modules without a section in api/{package}.html: {missing}"
    if package == "seedcal":  # seedcal.data (the top-level data/ folder) has its own page
        assert 'id="module-seedcal.data"' in (html / "data.html").read_text(encoding="utf-8")


def test_docstrings_reach_the_pages(built):
    _, html = built
    # a public function and a results class of each package, by their autodoc anchors
    for page, anchors in {"api/analysis": ["analysis.stats.rsm.fit_response_surface", "analysis.stats.inversion.invert",
                                           "analysis.stats.rsm.ResponseSurfaceFit"],
                          "api/doe": ["doe.box_behnken.box_behnken", "doe.plan.Plan"],
                          "api/dem_core": ["dem_core.angle.dynamic_angle"]}.items():
        text = (html / f"{page}.html").read_text(encoding="utf-8")
        for a in anchors:
            assert f'id="{a}"' in text, f"{a} not in {page}.html"


def test_cli_and_data_pages_are_complete(built):
    _, html = built
    from analysis.cli import build_parser
    from seedcal import data

    sub = next(a for a in build_parser()._actions if a.__class__.__name__ == "_SubParsersAction")
    cli = (html / "cli.html").read_text(encoding="utf-8")
    # one section per command, titled "seedcal NAME" (its anchor), holding its --help
    missing = [name for name in sub.choices if f'id="seedcal-{name}"' not in cli or f"usage: seedcal {name}" not in cli]
    assert not missing, f"subcommands not on cli.html: {missing}"
    page = (html / "data.html").read_text(encoding="utf-8")
    missing = [name for name in data.names() if name not in page]
    assert not missing, f"data sets not on data.html: {missing}"
