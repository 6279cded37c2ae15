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


# The test files that run the Numba kernels (by what they import and call). They go after the
# others, so that on a cold cache the workers run the rest while the kernels compile
# (pytest_configure); one that is missing here still waits for the kernels where it needs them.
KERNEL_TESTS = (
    "tests/test_adaptive_campaign.py", "tests/test_angle.py", "tests/test_angle_series.py",
    "tests/test_bench_angle_estimator.py",
    "tests/test_bench_engine.py", "tests/test_calibrate.py", "tests/test_campaign.py",
    "tests/test_chung_ooi.py", "tests/test_cli_angle.py", "tests/test_cli_lab.py",
    "tests/test_cli_measure.py", "tests/test_cli_simulate.py", "tests/test_contact_",
    "tests/test_drum.py", "tests/test_dumps.py", "tests/test_engine.py", "tests/test_export.py",
    "tests/test_faults.py", "tests/test_fill_waves.py", "tests/test_filling.py", "tests/test_gp.py",
    "tests/test_kernel_", "tests/test_lab.py", "tests/test_mass_properties.py", "tests/test_measure.py",
    "tests/test_multifidelity_campaign.py", "tests/test_neighbours.py", "tests/test_notebooks.py",
    "tests/test_optional_parts.py", "tests/test_periodic.py", "tests/test_preset_offsets.py",
    "tests/test_presets.py", "tests/test_render.py", "tests/test_rigid_body.py", "tests/test_shapes.py",
    "tests/test_simulate.py", "tests/test_slip.py", "tests/test_wall_rolling.py", "tests/test_walls.py",
)
_WARMUP_ENV = "SEEDCAL_TESTS_WARMUP"     # "PID:MARKER" of the warm-up the workers wait for
_WARMUP_WAIT_S = 1800                    # a warm-up gone quiet this long is given up on


def pytest_configure(config):
    """A whole run (no test paths given) with pytest-xdist workers and a cold kernel cache
    compiles the kernels once (tests/kernel_warmup.py says why), in a process of its own while
    the workers start on the tests that need no kernel; a worker's first compile of a dem_core
    kernel waits for it (`kernel_warmup.wait_before_compiling`). A warm cache costs nothing more
    than the check, and a run of chosen tests compiles only what they use."""
    if hasattr(config, "workerinput"):
        if os.environ.get(_WARMUP_ENV):
            from kernel_warmup import wait_before_compiling
            wait_before_compiling(_WARMUP_ENV, _WARMUP_WAIT_S)
        return
    if not getattr(config.option, "numprocesses", None):
        return
    if config.args_source == pytest.Config.ArgsSource.ARGS:
        return
    if os.environ.get("SEEDCAL_NO_WARMUP"):
        return
    import subprocess
    import sys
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
    done.with_name(done.name + ".failed").unlink(missing_ok=True)
    script = Path(__file__).with_name("kernel_warmup.py")
    sys.stderr.write("seedcal tests: compiling the Numba kernels once, beside the tests that need none "
                     "(a cold cache: fresh clone or dem_core edited)...\n")
    proc = subprocess.Popen([sys.executable, str(script), "--done", str(done)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    os.environ[_WARMUP_ENV] = f"{proc.pid}:{done}"     # the workers, started after this, inherit it
    config._seedcal_warmup = (proc, done)


def pytest_unconfigure(config):
    warm = getattr(config, "_seedcal_warmup", None)
    if warm is None:
        return
    proc, done = warm
    if proc.poll() is None:            # the run ended first (interrupted, or few tests): stop it
        proc.terminate()
        proc.wait()
    os.environ.pop(_WARMUP_ENV, None)


def pytest_terminal_summary(terminalreporter, config):
    warm = getattr(config, "_seedcal_warmup", None)
    if warm is None:
        return
    _, done = warm
    failed = done.with_name(done.name + ".failed")
    if done.exists():
        terminalreporter.write_line(f"seedcal tests: the kernel warm-up took {done.read_text().strip()}, "
                                    f"beside the tests that need no kernel")
    elif failed.exists():
        terminalreporter.write_line(f"seedcal tests: the kernel warm-up failed (each worker compiled what it "
                                    f"needed):\n{failed.read_text()[-2000:]}")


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
    # the kernels' tests last (a stable sort: each group keeps its order)
    items.sort(key=lambda item: item.nodeid.startswith(KERNEL_TESTS))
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
