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
