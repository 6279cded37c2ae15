"""The examples in docstrings run and print what they show (issue 29: one promised 3.74 and got 3.83)."""
import doctest
import importlib
import pkgutil

import pytest

import analysis
import dem_core
import doe
import seedcal


def _modules():
    names = []
    for pkg in (analysis, doe, dem_core, seedcal):
        names.append(pkg.__name__)
        names += [m.name for m in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + ".")]
    return names


def _with_examples():
    """Modules whose source holds a doctest prompt (imported only then: some are heavy)."""
    out = []
    for name in _modules():
        spec = importlib.util.find_spec(name)
        if spec and spec.origin and spec.origin.endswith(".py"):
            with open(spec.origin, encoding="utf-8") as fh:
                if ">>> " in fh.read():
                    out.append(name)
    return out


def test_some_module_has_examples():
    assert "analysis.stats.rsm" in _with_examples()


@pytest.mark.parametrize("name", _with_examples())
def test_doctests(name):
    res = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert res.attempted > 0 and res.failed == 0, f"{name}: {res.failed} of {res.attempted} examples failed"
