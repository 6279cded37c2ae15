"""`seedcal.provenance.source_commit`: the commit of the running source, per part of a resumed
run. Exercised on throw-away git repositories holding a copy of the module, so that the answer
does not depend on the state of the checkout the tests run from."""
import importlib.util
import shutil
import subprocess
from pathlib import Path

import pytest

import seedcal.provenance as prov

GIT = ["git", "-c", "user.name=seedcal tests", "-c", "user.email=tests@seedcal.invalid",
       "-c", "init.defaultBranch=main"]

pytestmark = pytest.mark.skipif(shutil.which("git") is None, reason="git is not installed")


def _git(cwd, *args):
    return subprocess.run([*GIT, *args], cwd=cwd, check=True, capture_output=True, text=True).stdout.strip()


def _module_at(package_dir: Path):
    """A fresh copy of seedcal/provenance.py loaded from `package_dir` (its repository root is
    `package_dir`'s parent, as for the real one)."""
    package_dir.mkdir(parents=True)
    path = package_dir / "provenance.py"
    shutil.copy(prov.__file__, path)
    spec = importlib.util.spec_from_file_location(f"prov_copy_{abs(hash(path))}", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_source_commit_is_the_head_of_seedcals_checkout_and_says_dirty(tmp_path):
    repo = tmp_path / "repo"
    mod = _module_at(repo / "seedcal")
    _git(repo, "init", "-q")
    _git(repo, "add", ".")
    _git(repo, "commit", "-q", "-m", "one")
    head = _git(repo, "rev-parse", "HEAD")
    assert mod.source_commit() == head
    (repo / "seedcal" / "provenance.py").write_text("# changed\n")   # a tracked file changed
    mod.source_commit.cache_clear()
    assert mod.source_commit() == head + "+dirty"
    (repo / "seedcal" / "notes.txt").write_text("untracked\n")       # untracked files do not count
    _git(repo, "checkout", "-q", "--", ".")
    mod.source_commit.cache_clear()
    assert mod.source_commit() == head


def test_source_commit_is_none_outside_a_checkout_of_seedcal(tmp_path):
    # installed inside some other repository (a site-packages under a project's checkout): that
    # repository's commit is not seedcal's
    outer = tmp_path / "project"
    outer.mkdir()
    _git(outer, "init", "-q")
    mod = _module_at(outer / "site-packages" / "seedcal")
    _git(outer, "add", ".")
    _git(outer, "commit", "-q", "-m", "vendored")
    assert mod.source_commit() is None
    plain = _module_at(tmp_path / "no_repo" / "seedcal")                # no repository at all
    assert plain.source_commit() is None
