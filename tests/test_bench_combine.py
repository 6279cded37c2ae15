"""benchmarks/bench_liggghts_drum.py --combine: the packing summary over saved outputs,
checked against the summary the benchmark printed itself when it ran those packings."""
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "benchmarks" / "bench_liggghts_drum.py"
PAIRED = ROOT / "benchmarks" / "results" / "liggghts_drum_angle_a_paired.txt"
OWN_FILLS = ROOT / "benchmarks" / "results" / "liggghts_drum_angle_a_packings.txt"


def _combine(*paths):
    return subprocess.run([sys.executable, str(BENCH), "--combine", *map(str, paths)],
                          capture_output=True, text=True, timeout=120)


def _means(text):
    return {m.group(1): (float(m.group(2)), float(m.group(3)))
            for m in re.finditer(r"(seedcal|liggghts)\s+over \d+ packings:\s+([\d.]+) deg \(s.e. ([\d.]+)", text)}


def test_combine_reproduces_the_summary_the_run_printed():
    printed = _means(PAIRED.read_text())
    out = _combine(PAIRED)
    assert out.returncode == 0, out.stderr
    assert "packing seeds 1 2 3 4" in out.stdout
    got = _means(out.stdout)
    assert set(got) == {"seedcal", "liggghts"}
    for code, (mean, se) in printed.items():   # from 0.01 deg values: within their rounding
        assert got[code][0] == pytest.approx(mean, abs=0.01)
        assert got[code][1] == pytest.approx(se, abs=0.01)
    assert "paired (same bed per seed)" in out.stdout


def test_combine_counts_a_seed_once_and_refuses_other_settings():
    twice = _combine(PAIRED, PAIRED)
    assert twice.returncode == 0 and "over 4 packings" in twice.stdout
    mixed = _combine(PAIRED, OWN_FILLS)   # LIGGGHTS from seedcal's beds against its own fills
    assert mixed.returncode != 0 and "angle_bed" in mixed.stderr


MESH_512 = ROOT / "benchmarks" / "results" / "liggghts_drum_angle_a_512gon_1_6.txt"
PAIRED_5_12 = ROOT / "benchmarks" / "results" / "liggghts_drum_angle_a_paired_5_12.txt"


def test_combine_takes_one_code_per_file_and_compares_liggghts_settings_only_where_used():
    # seedcal's rows from the 104-gon runs, LIGGGHTS's from the 512-gon run: allowed (seedcal
    # does not see the mesh), and the seeds without a LIGGGHTS row are left out and said
    out = _combine(f"{MESH_512}::liggghts", f"{PAIRED}::seedcal", f"{PAIRED_5_12}::seedcal")
    assert out.returncode == 0, out.stderr
    assert "segments=512" in out.stdout
    assert "packing seeds 1 2 3 4 5 6 (left out, one code only: 7 8 9 10 11 12)" in out.stdout
    got = _means(out.stdout)
    lig = [float(m.group(1)) for m in re.finditer(r"liggghts seed \d+\s+steady mean\s+([\d.]+)", MESH_512.read_text())]
    assert got["liggghts"][0] == pytest.approx(sum(lig) / len(lig), abs=0.005)
    # both files' LIGGGHTS rows: the meshes differ, so it is refused, naming the setting
    mixed = _combine(MESH_512, PAIRED)
    assert mixed.returncode != 0 and "segments" in mixed.stderr
    bad = _combine(f"{PAIRED}::yade")
    assert bad.returncode != 0 and "after '::'" in bad.stderr


FLOWING = ROOT / "benchmarks" / "results" / "liggghts_drum_angle_a_flowing_seedcal_1_6.txt"


def test_combine_refuses_runs_of_other_settings_given_by_set():
    # the flowing variant (--set of the seed-wall friction) is another comparison: its seedcal rows
    # must not be paired with LIGGGHTS's rows of the study's wall friction
    mixed = _combine(f"{FLOWING}::seedcal", f"{PAIRED}::liggghts")
    assert mixed.returncode != 0 and "sets" in mixed.stderr and "static_friction=0.8" in mixed.stderr
    alone = _combine(FLOWING)
    assert alone.returncode == 0, alone.stderr
    assert "sets=['pairs.seed-304.static_friction=0.8', 'pairs.seed-304.rolling_friction=0.2']" in alone.stdout
