"""benchmarks/bench_angle_estimator.py on a tiny drum: dumps at the run's angle frames, re-measured
with each estimator, give back the run's own angles with its own estimator."""
import sys
from pathlib import Path

import numpy as np
import pytest

from dem_core.presets import load_config
from dem_core.simulate import simulate_drum

from test_simulate import TINY

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
import bench_angle_estimator as B  # noqa: E402
sys.path.pop(0)

SETS = [s for s in TINY if not s.startswith(("output.dump_times_s", "output.vtk", "output.checkpoint",
                                              "time.duration_s"))] + [
    "output.snapshots=false", "output.checkpoint_every_s=0", "time.duration_s=0.3"]


@pytest.fixture(scope="module")
def first(tmp_path_factory):
    """A tiny run without dumps (the last frame's only)."""
    out = tmp_path_factory.mktemp("first")
    simulate_drum(load_config("smoke", sets=SETS, seed=3), out_dir=out, progress=False)
    return out


def test_remeasured_with_its_own_estimator_a_run_gives_its_own_angles(first, tmp_path, capsys):
    # the frame times as the output.dump_times_s value, from the run's angle series
    assert B.main(["--dump-times", str(first / "angle_series.csv")]) == 0
    times = capsys.readouterr().out.strip()
    run = tmp_path / "campaign" / "runs" / "run-00001"
    simulate_drum(load_config("smoke", sets=SETS + [f"output.dump_times_s={times}"], seed=3), out_dir=run,
                  progress=False)
    result, rows = B.remeasure(run)
    assert [(r["method"], r["central_fraction"]) for r in rows] == [
        (m, f) for m in B.METHODS for f in B.CENTRAL_FRACTIONS]
    own = next(r for r in rows if r["method"] == "highest" and r["central_fraction"] == 0.6)
    assert own["angle_deg"] == pytest.approx(result["angle_deg"], abs=1e-9)
    assert own["angle_mean_deg"] == pytest.approx(result["angle_mean_deg"], abs=1e-9)
    assert all(np.isfinite([r[c] for r in rows for c in B.COLUMNS]))
    # another estimator reads another line through the same frames
    assert len({round(r["angle_mean_deg"], 9) for r in rows}) > 1
    # a campaign without Table 9's 17 runs is refused, naming how many it has
    with pytest.raises(SystemExit, match="1 of Table 9's 17 runs"):
        B.main([str(tmp_path / "campaign")])


def test_a_run_without_dumps_at_its_frames_is_refused(first):
    with pytest.raises(SystemExit, match=r"dumps at [01] of its \d+ angle frames"):   # the last frame only
        B.remeasure(first)
