"""benchmarks/bench_engine.py's cases (closed and periodic) and benchmarks/ab_ratio.py's pairing."""
import json
import math
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
import ab_ratio  # noqa: E402
import bench_engine  # noqa: E402
sys.path.pop(0)


@pytest.mark.parametrize("periodic", [False, True])
def test_a_case_runs_closed_and_periodic_and_reports_cpu_time(periodic):
    r = bench_engine.run_case("seed8", 400, 1, 5, periodic=periodic)
    assert r["periodic"] is periodic and r["n_bodies"] == 50 and r["steps"] == 5
    assert r["cpu_s"] > 0 and r["sphere_steps_per_cpu_s"] == pytest.approx(r["n_spheres"] * 5 / r["cpu_s"])
    assert r["contacts_per_sphere"] > 0   # the lattice touches (across the period too, when periodic)


def test_the_periodic_lattice_has_more_contacts_than_the_closed_block():
    # with z periodic the block's top and bottom layers meet through the image
    closed = bench_engine.run_case("sphere", 1000, 1, 2, periodic=False)
    periodic = bench_engine.run_case("sphere", 1000, 1, 2, periodic=True)
    assert periodic["contacts_per_sphere"] > closed["contacts_per_sphere"]


def test_ab_ratios_pair_rounds_and_cases():
    def line(side, rnd, rate, periodic=False):
        return f"{side} {rnd} " + json.dumps({"shape": "seed8", "n_spheres": 8, "threads": 1,
                                               "periodic": periodic, "sphere_steps_per_cpu_s": rate})
    lines = ["old 1 command: ...", line("old", 1, 100.0), line("new", 1, 110.0),
             line("old", 2, 200.0), line("new", 2, 180.0), line("old", 3, 50.0),   # round 3 unpaired
             line("old", 1, 10.0, True), line("new", 1, 5.0, True)]
    by = ab_ratio.ratios(lines, "sphere_steps_per_cpu_s")
    assert by[("seed8", 8, 1, False)] == pytest.approx([1.1, 0.9])
    assert by[("seed8", 8, 1, True)] == pytest.approx([0.5])


def test_ab_ratio_prints_the_geometric_mean(tmp_path, capsys):
    f = tmp_path / "ab.txt"
    f.write_text("\n".join(f"{s} {i} " + json.dumps({"shape": "sphere", "n_spheres": 1, "threads": 1,
                                                      "periodic": False, "sphere_steps_per_cpu_s": v})
                           for i, (a, b) in enumerate([(1.0, 2.0), (1.0, 8.0)], 1)
                           for s, v in (("old", a), ("new", b))) + "\n")
    assert ab_ratio.main([str(f)]) == 0
    out = capsys.readouterr().out
    assert f"geometric mean {math.sqrt(2 * 8):.3f}" in out and "2 rounds" in out
