"""Sphinx configuration of seedcal's API reference (built from the docstrings).

Build (offline; packages from the ``docs`` extra):
    .venv/bin/python -m sphinx -b html -q docs docs/_build/html
Warnings (e.g. a docstring's odd indentation) are allowed; errors fail the build.
"""
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # the checkout, when seedcal is not installed
sys.path.insert(0, str(HERE / "_ext"))

import seedcal  # noqa: E402

project = "seedcal"
author = "the seedcal authors"
release = seedcal.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",      # NumPy-style "Parameters / Returns / Attributes" sections
    "myst_parser",              # the Markdown pages (docs/*.md, data/*.md provenance notes)
    "seedcal_docs",             # module, CLI, data-set and notebook listings found at build time
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "_ext"]

autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autoclass_content = "class"
napoleon_numpy_docstring = True    # most modules ("Parameters\n----------")
napoleon_google_docstring = True   # dem_core's engine layer ("Args:", "Attributes:")
napoleon_use_rtype = False
myst_heading_anchors = 3

html_theme = "alabaster"
html_title = f"seedcal {release}"
