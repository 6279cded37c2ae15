"""Shared test set-up: two opt-in tiers beside the default run.

- ``--slow`` (with ``-m slow``: the slow tier alone, which .ci/run runs after the default
  tier): the Sphinx build, notebook execution, kill -9 campaigns, Dask clusters, LIGGGHTS and
  Yade runs, the README followed in a fresh venv. Each is exercised for real there; the default
  tier keeps a fast test of every module they touch.
- ``--validate``: long simulations (minutes to hours), as in HOOMD-blue.
"""
import os

import pytest

# Plots in tests never need a screen.
os.environ.setdefault("MPLBACKEND", "Agg")

SLOW_COMMAND = "python -m pytest -q --slow -m slow"

# The slow tier, by test file or test (a prefix of the node id), and why each is slow; a test
# may also carry @pytest.mark.slow itself. The default tier keeps a fast test of what each
# exercises: the docs' sources (test_data), the notebooks' form (test_notebooks), a campaign's
# resume and lock (test_campaign), an in-process Dask cluster (test_campaign), the exported
# decks' text (test_export).
SLOW_TESTS = {
    "tests/test_docs_build.py": "the Sphinx build of docs/",
    "tests/test_campaign_kill.py": "seedcal processes killed (SIGKILL) at random moments, then resumed",
    "tests/test_adaptive_campaign.py::test_sigkill_at_random_moments": "kill -9 of an adaptive campaign",
    "tests/test_adaptive_campaign.py::test_dask_cluster": "a Dask cluster",
    "tests/test_dask_processes.py": "a Dask cluster of worker processes",
    "tests/test_dask_worker_death.py": "a Dask cluster of worker processes, one killed with SIGKILL",
    "tests/test_calibrate.py::test_adaptive_calibration_recovers": "a whole adaptive calibration (GP fits with "
                                                                   "restarts; test_report's adaptive report is the "
                                                                   "default tier's)",
    "tests/test_bench_liggghts.py": "LIGGGHTS and seedcal benchmark runs",
    "tests/test_export.py::test_liggghts_runs": "LIGGGHTS runs of the exported decks",
    "tests/test_export.py::test_liggghts_starts_from": "a LIGGGHTS run of the exported deck",
    "tests/test_export.py::test_yade_script_runs": "a Yade run of the exported script",
    "tests/test_lab.py::test_seed_drop_agrees_with_liggghts": "a LIGGGHTS run",
    "tests/test_cli_simulate.py::test_sigterm_stops": "a drum simulation stopped by SIGTERM and resumed",
}


def pytest_configure(config):
    """A whole run (no test paths given) with pytest-xdist workers and a cold kernel cache
    compiles the kernels once first (tests/kernel_warmup.py says why); a warm cache costs
    nothing more than the check, and a run of chosen tests compiles only what they use."""
    if hasattr(config, "workerinput") or not getattr(config.option, "numprocesses", None):
        return
    if config.args_source == pytest.Config.ArgsSource.ARGS:
        return
    if os.environ.get("SEEDCAL_NO_WARMUP"):
        return
    import subprocess
    import sys
    import time
    from pathlib import Path

    import hashlib

    import dem_core
    from dem_core.config import KERNEL_CACHE_DIR
    if KERNEL_CACHE_DIR is None:       # NUMBA_CACHE_DIR set by the user, or no writable folder
        return
    # Numba files a kernel's cache under its source file's path: a marker per checkout
    where = hashlib.sha1(str(Path(dem_core.__file__).resolve().parent).encode()).hexdigest()[:12]
    done = Path(KERNEL_CACHE_DIR) / f"tests-warm-{where}"
    if done.exists():
        return
    script = Path(__file__).with_name("kernel_warmup.py")
    t0 = time.perf_counter()
    sys.stderr.write("seedcal tests: compiling the Numba kernels once before the workers start "
                     "(a cold cache: fresh clone or dem_core edited)...\n")
    code = subprocess.run([sys.executable, str(script)], capture_output=True, text=True)
    if code.returncode != 0:     # the tests that use the kernels fail and say why
        sys.stderr.write(f"seedcal tests: kernel warm-up failed:\n{code.stderr[-2000:]}\n")
        return
    done.write_text(f"{time.perf_counter() - t0:.0f} s\n")
    sys.stderr.write(f"seedcal tests: kernels compiled in {time.perf_counter() - t0:.0f} s\n")


def pytest_addoption(parser):
    parser.addoption("--validate", action="store_true", default=False,
                     help="also run long simulations marked @pytest.mark.validate")
    parser.addoption("--slow", action="store_true", default=False,
                     help="also run the slow tier marked @pytest.mark.slow (with -m slow: only it)")


@pytest.hookimpl(tryfirst=True)   # before -m selects by marker
def pytest_collection_modifyitems(config, items):
    validate, slow = config.getoption("--validate"), config.getoption("--slow")
    for item in items:
        if any(item.nodeid.startswith(k) for k in SLOW_TESTS):
            item.add_marker(pytest.mark.slow)
    skip_validate = pytest.mark.skip(reason="long simulation: run with --validate")
    skip_slow = pytest.mark.skip(reason=f"slow tier: {SLOW_COMMAND}")
    for item in items:
        if "validate" in item.keywords and not validate:
            item.add_marker(skip_validate)
        elif "slow" in item.keywords and not slow:
            item.add_marker(skip_slow)


@pytest.fixture
def table9_csv(tmp_path):
    """The study's Table 9 (data/table9_bbd_angles.csv, as published) as a CSV file to pass to the CLI."""
    from seedcal.data import load_table
    p = tmp_path / "table9.csv"
    load_table("table9_bbd_angles").to_csv(p, index=False)
    return p


@pytest.fixture(scope="module")
def table9():
    """The study's Table 9 as published (a frame)."""
    from seedcal.data import load_table
    return load_table("table9_bbd_angles")


@pytest.fixture(scope="module")
def table9_fit(table9):
    """The full quadratic fitted to Table 9 as published."""
    from analysis.stats.rsm import fit_response_surface
    return fit_response_surface(table9, "angle_deg", ["E", "F", "G"])
