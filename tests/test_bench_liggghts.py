"""benchmarks/bench_liggghts_drum.py's timings: several timed runs per code, the fastest kept,
on a case small enough to run in seconds (LIGGGHTS itself where it is installed)."""
import os
import shutil
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import bench_liggghts_drum as B  # noqa: E402

needs_liggghts = pytest.mark.skipif(shutil.which("liggghts") is None,
                                    reason="LIGGGHTS not installed (apt-get install liggghts)")


def _tiny_case():
    # case a (4 mm spheres, periodic 40 mm slice), 60 spheres, a few steps per phase
    return B.case_config("a", fill_s=0.002, spin_up_s=0.001, count=60)


@needs_liggghts
def test_liggghts_reports_each_timed_run_and_keeps_the_fastest():
    # enough steps for a run to take several of /proc's CPU clock ticks (10 ms)
    res = B.run_liggghts(_tiny_case(), 1, 3000, settle_s=0.0, repeats=3)
    shutil.rmtree(res["folder"], ignore_errors=True)
    assert res["atoms"] == 60 and len(res["rates"]) == 3
    assert res["sphere_steps_per_s"] == max(res["rates"])
    assert res["loop_s"] == pytest.approx(60 * 3000 / max(res["rates"]), rel=1e-12)
    # one rank: the CPU time of that same run, read from /proc around it
    assert res["cpu_s"] > 0 and res["sphere_steps_per_cpu_s"] == pytest.approx(60 * 3000 / res["cpu_s"])


def test_the_timed_runs_follow_the_spin_up_each_paused_after_when_asked():
    from dem_core.export import export_case, liggghts_deck
    case = export_case(_tiny_case())
    for pause, tail in ((False, ["run 7", "run 7", "run 7"]),
                        (True, ["run 7", "shell sh pause.sh 1", "run 7", "shell sh pause.sh 2", "run 7",
                                "shell sh pause.sh 3"])):
        deck, _, _, phases = liggghts_deck(case, dump=False, before_turning=B.timed_runs(7, 3, pause=pause))
        lines = deck.splitlines()
        turn = max(k for k, ln in enumerate(lines) if ln.startswith("fix turn_"))
        runs = [ln for ln in lines[turn:] if ln.startswith(("run ", "shell "))]
        assert runs == tail + [f"run {phases['turning']}"]
    for bad in (0, 1.5, True):
        with pytest.raises(ValueError, match="repeats"):
            B.timed_runs(7, bad)
        with pytest.raises(ValueError, match="steps"):
            B.timed_runs(bad, 2)


def test_seedcal_reports_each_timed_run_and_keeps_the_fastest():
    out = B.seedcal_timing(B.config_sets(_tiny_case()), 5, [1], repeats=3)
    (row,) = out["rows"]
    assert out["n_spheres"] == 60 and len(row["rates"]) == 3
    assert row["sphere_steps_per_s"] == pytest.approx(max(row["rates"]), rel=1e-12)


def _liggghts_states():
    """The scheduler state (R, S, T: stopped, ...) of every LIGGGHTS process this test started
    (a descendant of this process: other LIGGGHTS runs on the machine are not counted)."""
    parent, state, name = {}, {}, {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            head, rest = stat.read_text().split("(", 1)[1].rsplit(")", 1)
        except OSError:
            continue
        pid, fields = int(stat.parent.name), rest.split()
        name[pid], state[pid], parent[pid] = head, fields[0], int(fields[1])
    me, out = os.getpid(), {}
    for pid in (p for p, n in name.items() if n == "liggghts"):
        up = parent.get(pid)
        while up not in (None, 0, 1, me):
            up = parent.get(up)
        if up == me:
            out[pid] = state[pid]
    return out


@needs_liggghts
@pytest.mark.parametrize("ranks", [1, 2])
def test_paired_timing_runs_seedcal_between_liggghts_runs_with_liggghts_stopped(ranks, tmp_path):
    if ranks > 1 and shutil.which("mpirun") is None:
        pytest.skip("mpirun not installed")
    case = _tiny_case()
    worker = B.SeedcalWorker(case, 3000, "omp")
    seen = []

    def between(k):
        # LIGGGHTS has ended timed run k and waits in its pause; every one of its processes
        # (each MPI rank) is stopped while seedcal runs
        assert (tmp_path / f"paused_{k}").exists() and not (tmp_path / f"go_{k}").exists()
        states = _liggghts_states()
        out = worker.run(ranks)
        assert len(states) == ranks and set(states.values()) == {"T"}, states
        assert set(_liggghts_states().values()) == {"T"}
        seen.append(k)
        return out
    try:
        res = B.run_liggghts(case, ranks, 3000, settle_s=0.0, repeats=2, between=between, keep=str(tmp_path))
        row = worker.ask("row", ranks)
    finally:
        worker.close()
    assert seen == [1, 2] and len(res["rates"]) == 2 and len(res["between"]) == 2
    assert row["rates"] == [b["sphere_steps_per_s"] for b in res["between"]]
    ratios, median = B.paired_ratios(res["rates"], row["rates"])
    assert ratios == [s / g for s, g in zip(row["rates"], res["rates"])]
    assert median == pytest.approx(sum(ratios) / 2)
    assert not _liggghts_states()   # LIGGGHTS went on after each pause and ended
