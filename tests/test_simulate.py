"""dem_core.simulate: a capped tiny drum run end to end, checkpoint/resume, slip detection, bad input.

The default-run configuration is tiny (4 mm spheres in a 50 x 12 mm slice, 0.6 s turning at
30 r/min, the recommended step at safety 1): seconds, not a physical result. Full presets and the
trend checks are in benchmarks/bench_presets.py and the validate-marked test at the end.
"""
import json
import math
import time

import numpy as np
import pytest

from dem_core import dumps
from dem_core.angle import dynamic_angle
from dem_core.engine import SimulationError
from dem_core.presets import load_config
from dem_core.simulate import DrumResult, simulate_drum
from seedcal.errors import InputError
from seedcal.jsonio import dumps as strict_dumps

# (a shallow bulk fill: the mechanics below need a bed, not the presets' deep solid fill, which
# tests/test_fill_waves.py runs)
TINY = ["drum.fill_basis=bulk", "particles.shape=sphere", "particles.sphere_diameter_m=0.004", "drum.diameter_m=0.05",
        "drum.length_m=0.012", "drum.rpm=30", "time.fill_s=0.2", "time.spin_up_s=0.05",
        "time.duration_s=0.6", "time.safety=1.0", "angle.frame_every_s=0.01", "angle.slab=all",
        "output.checkpoint_every_s=0.1", "output.dump_times_s=[0.3]", "output.vtk=true"]

DESIGN_FIELDS = ("angle_deg", "angle_mean_deg", "angle_max_deg", "angle_std_deg", "angle_sem_deg",
                 "regime", "froude", "angle_series", "n_particles", "n_spheres", "dt_s", "steps",
                 "simulated_s", "wall_s", "sphere_steps_per_s", "overlap_mean", "overlap_max",
                 "params", "notes")


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("tiny")
    cfg = load_config("smoke", sets=TINY, seed=3)
    return cfg, out, simulate_drum(cfg, out_dir=out, progress=False)


def test_tiny_run_has_every_design_field_and_consistent_numbers(tiny):
    cfg, out, res = tiny
    assert isinstance(res, DrumResult)
    d = json.loads(strict_dumps(res.to_dict()))  # strict JSON: no NaN / Infinity
    for k in DESIGN_FIELDS:
        assert k in d, k
    assert res.regime in ("slipping", "slumping", "rolling", "cascading")
    # count: fill ratio x drum volume x packing fraction / sphere volume (dem_core.drum's rule),
    # 35 % more inserted, the settled bed trimmed to the target fill ratio
    n = round(0.3 * math.pi * 0.025 ** 2 * 0.012 * 0.5 / (4 / 3 * math.pi * 0.002 ** 3))
    assert n == 105
    assert any(f"{math.ceil(1.35 * n)} particles inserted" in t for t in res.bed.notes)
    assert res.n_particles == res.n_spheres == res.bed.n_particles < math.ceil(1.35 * n)
    assert res.bed.fill_ratio == pytest.approx(0.3, rel=0.05)
    # Froude number omega^2 R / g at 30 r/min, R = 25 mm: (pi)^2 * 0.025 / 9.80665 = 0.025161
    assert res.froude == pytest.approx(math.pi ** 2 * 0.025 / 9.80665, rel=1e-12)
    # step counts: fill and turning are whole multiples of the ~1 ms observer interval
    assert res.simulated_s == pytest.approx(res.steps * res.dt_s, rel=1e-12)
    t = np.array([p[0] for p in res.angle_series])
    # frames from the end of the spin-up to the end, one per ~10 ms (whole observer intervals)
    assert t[0] == pytest.approx(0.05, abs=2e-3) and t[-1] == pytest.approx(0.6, abs=0.01)
    assert np.allclose(np.diff(t), np.diff(t)[0]) and np.diff(t)[0] == pytest.approx(0.01, abs=2e-4)
    assert res.simulated_s == pytest.approx(0.2 + 0.1 + t[-1], abs=1e-3)  # fill, re-settling, turning
    # the reported angle follows the regime's rule (DESIGN.md)
    if res.regime in ("rolling", "slipping"):
        assert res.angle_deg == res.angle_mean_deg
    assert 0 <= res.overlap_mean <= res.overlap_max < 0.5
    assert res.sphere_steps_per_s > 0 and res.wall_s > 0
    assert res.bed.bulk_density_kg_m3 == pytest.approx(res.bed.mass_kg / res.bed.bulk_volume_m3, rel=1e-12)
    assert "Rotating-drum simulation" in res.summary()
    # files
    for name in ("angle_series.csv", "result.json", "snapshot_start.png", "snapshot_end.png",
                 "dump_t0p3.csv", "dump_t0p3.vtk"):
        assert (out / name).is_file(), name
    assert json.loads((out / "result.json").read_text())["angle_deg"] == res.angle_deg
    # the end dump, measured again by the estimator, gives the last frame's angle
    end = sorted(out.glob("dump_t0p[56]*.csv"))
    assert len(end) == 1
    fr = dumps.read_csv(end[0])
    assert fr.time_s == pytest.approx(t[-1], abs=1e-12)
    assert fr.n == res.n_spheres and fr.velocities is not None
    a = dynamic_angle(fr.positions, fr.radii, 0.025, direction=1).angle_deg
    assert a == pytest.approx(res.angle_series[-1][1], abs=1e-9)
    # the smoke slice is periodic along z (period = drum length): the engine ran with that
    # period, the walls are the cylinder alone, and the dumps hold z wrapped into the period
    assert res.params["engine"]["period_z_m"] == 0.012
    assert any("periodic axial boundary" in n for n in res.notes)
    assert "mirror" not in json.dumps(res.params["interactions"])
    assert fr.positions[:, 2].min() >= 0 and fr.positions[:, 2].max() < 0.012
    fig = res.plot()
    assert fig.axes


def test_killed_run_resumes_from_its_checkpoint(tiny, tmp_path, monkeypatch):
    import seedcal.provenance as prov
    cfg, _, full = tiny

    class Killed(Exception):
        pass

    def kill(t_turn, done, total):
        if t_turn > 0.25:
            raise Killed

    monkeypatch.setattr(prov, "source_commit", lambda: "a" * 40)   # the code of the first part
    with pytest.raises(Killed):
        simulate_drum(cfg, out_dir=tmp_path, progress=kill)
    assert (tmp_path / "checkpoint.npz").is_file()
    step = int(np.load(tmp_path / "checkpoint.npz")["step"])
    monkeypatch.setattr(prov, "source_commit", lambda: "b" * 40)   # resumed on other code
    res = simulate_drum(cfg, out_dir=tmp_path, progress=False)
    assert any("resumed from" in n for n in res.notes)
    # each part is recorded with the code it ran, and a mix of code is said
    parts = res.params["parts"]
    assert [(p["from_step"], p["commit"]) for p in parts] == [(0, "a" * 40), (step, "b" * 40)]
    assert parts[1]["from_t_s"] == step * res.dt_s and parts[1]["started_utc"] >= parts[0]["started_utc"]
    assert any(n.startswith("run in 2 parts whose code may differ") and "aaaaaaaaaaaa" in n for n in res.notes)
    assert not any("whose code may differ" in n for n in full.notes)
    assert len(full.params["parts"]) == 1 and full.params["parts"][0]["from_step"] == 0
    # the resumed run continues the same trajectory: same frames, same angles, to the bit
    a = np.array(full.angle_series)
    b = np.array(res.angle_series)
    assert a.shape == b.shape
    # bit for bit: the resumed engine rebuilds its neighbour list at once, but each body still
    # sums its touching pairs in the same order (the list's order does not depend on when it was built)
    np.testing.assert_array_equal(b, a)
    assert res.steps == full.steps


def test_each_turning_checkpoint_carries_the_wall_time_so_far(tiny, tmp_path, monkeypatch):
    # a run resumed from a checkpoint written while turning reports sphere-steps per second over
    # all its steps: the checkpoint must hold the turning's wall time up to there, not only the fill's
    import dem_core.simulate.run as R
    from dem_core.simulate.checkpoint import _save_checkpoint as save
    cfg, _, _ = tiny
    saved = []

    def record(path, engine, run, cfg_hash, engine_wall_s=None, phase="turning"):
        save(path, engine, run, cfg_hash, engine_wall_s, phase)
        saved.append((phase, float(np.load(path)["engine_wall_s"])))

    monkeypatch.setattr(R, "_save_checkpoint", record)   # the name simulate_drum calls
    slept = []

    def slow(t_turn, done, total):
        if t_turn > 0.12 and not slept:   # once, between the turning checkpoints at 0.1 and 0.2 s
            time.sleep(0.3)
            slept.append(t_turn)

    simulate_drum(cfg, out_dir=tmp_path, progress=slow)
    # one while filling (at 0.1 s of the 0.2 s fill), the settled bed's, one every 0.1 s of turning
    assert [p for p, _ in saved[:2]] == ["filling", "turning"]
    walls = [w for _, w in saved]
    assert len(walls) >= 5 and slept
    assert all(b > a for a, b in zip(walls, walls[1:]))
    assert walls[3] - walls[2] >= 0.3


def test_a_run_killed_in_its_spin_up_resumes_from_the_settled_bed(tiny, tmp_path):
    # killed before the first turning checkpoint (0.1 s): the checkpoint written when the fill
    # ended is there, so the resumed run does not fill again and continues the same trajectory
    cfg, _, full = tiny
    seen = []

    def kill(t_turn, done, total):
        seen.append(t_turn)
        if t_turn > 0.02:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        simulate_drum(cfg, out_dir=tmp_path, progress=kill)
    assert (tmp_path / "checkpoint.npz").is_file()
    filled = []
    res = simulate_drum(cfg, out_dir=tmp_path, progress=lambda t, d, n: filled.append(t))
    fill_end = round(full.params["turning_started_at_s"] / full.dt_s)
    assert any("resumed from" in n and n.endswith(f"(step {fill_end})") for n in res.notes)
    assert min(filled) >= 0.0       # no filling calls (their t_turn is negative)
    np.testing.assert_array_equal(np.array(res.angle_series), np.array(full.angle_series))
    assert res.steps == full.steps and res.n_particles == full.n_particles


def test_a_run_killed_while_filling_resumes_from_its_filling_checkpoint(tiny, tmp_path, monkeypatch):
    import seedcal.provenance as prov
    # the fill writes a checkpoint every output.checkpoint_every_s (0.1 s) too: killed at 0.15 s
    # of its 0.2 s fill, the resumed run does not insert again but settles on from 0.1 s, and
    # the trajectory is the uninterrupted run's
    cfg, _, full = tiny
    fill_s = full.params["turning_started_at_s"]

    def kill(t_turn, done, total):
        if done > 0.15:
            raise KeyboardInterrupt

    monkeypatch.setattr(prov, "source_commit", lambda: "c" * 40)   # both parts on the same code
    with pytest.raises(KeyboardInterrupt):
        simulate_drum(cfg, out_dir=tmp_path, progress=kill)
    z = np.load(tmp_path / "checkpoint.npz")
    meta, step = json.loads(bytes(z["meta"]).decode()), int(z["step"])
    assert meta["phase"] == "filling" and meta["bed"] is None
    assert [p["from_step"] for p in meta["parts"]] == [0]
    assert step * full.dt_s == pytest.approx(0.1, abs=2e-3)    # whole observer intervals
    seen = []
    res = simulate_drum(cfg, out_dir=tmp_path, progress=lambda t, d, n: seen.append(d))
    assert any("while filling" in n and n.endswith(f"(step {step})") for n in res.notes)
    assert [(p["from_step"], p["commit"]) for p in res.params["parts"]] == [(0, "c" * 40), (step, "c" * 40)]
    assert not any("whose code may differ" in n for n in res.notes)
    assert min(seen) > step * full.dt_s        # settled on from the checkpoint, not from 0
    assert res.steps == full.steps and res.n_particles == full.n_particles
    assert res.params["turning_started_at_s"] == fill_s
    np.testing.assert_array_equal(np.array(res.angle_series), np.array(full.angle_series))
    assert res.bed.fill_ratio == full.bed.fill_ratio


@pytest.mark.parametrize("at_s, phase", [(0.15, "filling"), (0.55, "turning")])
def test_a_stop_request_checkpoints_the_step_it_stops_on(tiny, tmp_path, at_s, phase):
    # `stop` set (as seedcal simulate's SIGTERM handler does) between two periodic checkpoints:
    # the run writes one at the next observer call (1 ms) and raises Stopped; resumed, the
    # same trajectory. 0.15 s is inside the 0.2 s fill, 0.55 s (of 0.9) is turning.
    import threading
    from dem_core.simulate import Stopped
    cfg, _, full = tiny
    stop = threading.Event()

    def ask(t_turn, done, total):
        if done > at_s:
            stop.set()

    with pytest.raises(Stopped) as info:
        simulate_drum(cfg, out_dir=tmp_path, progress=ask, stop=stop)
    assert info.value.checkpoint == tmp_path / "checkpoint.npz" and "resumes from it" in str(info.value)
    z = np.load(info.value.checkpoint)
    meta, step = json.loads(bytes(z["meta"]).decode()), int(z["step"])
    assert meta["phase"] == phase
    assert at_s < step * full.dt_s < at_s + 2.5e-3    # the next 1 ms observer call, not a 0.1 s one
    assert info.value.time_s == pytest.approx(step * full.dt_s, rel=1e-12)
    res = simulate_drum(cfg, out_dir=tmp_path, progress=False)
    assert any("resumed from" in n and n.endswith(f"(step {step})") for n in res.notes)
    np.testing.assert_array_equal(np.array(res.angle_series), np.array(full.angle_series))
    # without an output folder there is nothing to write: it says so
    stop.set()
    with pytest.raises(Stopped, match="no checkpoint written"):
        simulate_drum(cfg, progress=False, stop=stop)


def test_a_stop_checkpoints_without_periodic_checkpoints(tiny, tmp_path):
    # output.checkpoint_every_s = 0 (smoke's setting): a stop with an output folder still leaves a
    # checkpoint, and the rerun resumes from it to the uninterrupted series (issue 30, item 2)
    import threading
    from dem_core.simulate import Stopped
    cfg0, _, full = tiny
    cfg = load_config("smoke", sets=[s for s in TINY if not s.startswith("output.checkpoint_every_s")]
                      + ["output.checkpoint_every_s=0"], seed=3)
    stop = threading.Event()
    stop.set()
    with pytest.raises(Stopped, match="written: the same command resumes") as info:
        simulate_drum(cfg, out_dir=tmp_path, progress=False, stop=stop)
    assert info.value.checkpoint is not None and info.value.checkpoint.exists()
    res = simulate_drum(cfg, out_dir=tmp_path, progress=False)
    assert any("resumed from" in n for n in res.notes)
    np.testing.assert_array_equal(np.array(res.angle_series), np.array(full.angle_series))


def test_a_bed_on_a_frictionless_wall_is_reported_as_slipping():
    # no wall or cap friction at all: nothing drags the bed, it cannot turn with the drum
    # (with end caps, the angle read in the 6 mm slab behind the front cap)
    sets = [s for s in TINY if not s.startswith(("output.", "angle.slab"))] + [
        "drum.periodic=false", "angle.slab=front", "angle.slab_thickness_m=0.006",
        "pairs.seed-304.static_friction=0", "pairs.seed-304.rolling_friction=0",
        "pairs.seed-PMMA.static_friction=0", "pairs.seed-PMMA.rolling_friction=0", "output.snapshots=false"]
    res = simulate_drum(load_config("smoke", sets=sets, seed=3), progress=False)
    assert res.params["slab_m"] == [0.006, 0.012]
    assert not any("frictionless flat walls" in n for n in res.notes)
    assert res.regime == "slipping"
    assert res.regime_result.bed_rotation < 0.5
    assert any("NOT a dynamic angle of repose" in n for n in res.notes)


@pytest.mark.parametrize("sets, match", [
    (["drum.rpm=0"], "drum.rpm"),
    (["drum.rpm=-5"], "drum.rpm"),
    (["drum.fill_ratio=0"], "drum.fill_ratio"),
    (["drum.fill_ratio=1.0"], "drum.fill_ratio"),
    (["drum.colour=red"], "unknown key"),
])
def test_bad_settings_are_refused_before_running(sets, match):
    with pytest.raises(InputError, match=match):
        simulate_drum(load_config("smoke", sets=TINY + sets), progress=False)


@pytest.mark.parametrize("sets, match", [
    (["drum.wall=wood"], "drum.wall: unknown material 'wood'"),
    (["particles.material=cheese"], "particles.material: unknown material"),
    (["time.dt_s=0.001"], "time.dt_s: time step"),
    (["particles.count=100000"], "particles.count"),
    # (a count that the insertion waves cannot place: tests/test_fill_waves.py)
    (["output.dump_times_s=[5.0]"], "output.dump_times_s"),
])
def test_bad_runs_are_refused_naming_the_setting(sets, match):
    with pytest.raises(InputError, match=match):
        simulate_drum(load_config("smoke", sets=TINY + sets), progress=False)


def test_a_blow_up_names_the_time_and_the_body():
    sets = TINY + ["engine.gravity_m_s2=[0.0, -1.0e6, 0.0]", "output.snapshots=false"]
    with pytest.raises(SimulationError, match=r"t = .* s\): body \d+"):
        simulate_drum(load_config("smoke", sets=sets), progress=False)


# ---------------------------------------------------------------------------------------------
# the study's trends (opt-in: 18 smoke runs, about 20 CPU minutes; numbers in docs/presets.md)
TRENDS = [("pairs.seed-seed.static_friction", 0.2, 0.6),   # the study: the angle rises (section 4.3.2)
          ("drum.rpm", 5.0, 15.0),                         # the study: the angle rises with speed
          ("drum.wall", "ABS", "Q235")]                    # the study: lower with ABS than Q235


@pytest.mark.validate
@pytest.mark.parametrize("key, low, high", TRENDS)
def test_study_trend_exceeds_twice_its_standard_error(key, low, high):
    seeds = (1, 2, 3)
    means, ses = [], []
    for level in (low, high):
        a = np.array([simulate_drum(load_config("smoke", sets=[f"{key}={level}", "output.snapshots=false"],
                                                seed=s), progress=False).angle_deg for s in seeds])
        means.append(a.mean())
        ses.append(a.std(ddof=1) / math.sqrt(a.size))
    effect = means[1] - means[0]
    se = math.hypot(*ses)
    assert effect > 2 * se, f"{key} {low} -> {high}: effect {effect:+.2f} deg, SE {se:.2f}"


def test_streamed_analysis_equals_analyse_frames_on_the_dumps(tiny, tmp_path):
    # the same run with a dump at every angle frame: `analyse_frames` (what `seedcal angle` runs
    # on any code's dumps) must give this run's angles, regime and reported angle
    from dem_core.angle_series import analyse_frames
    cfg, _, res = tiny
    times = [t for t, _ in res.angle_series]
    sets = [s for s in TINY if not s.startswith(("output.dump_times_s", "output.vtk"))] + [
        "output.snapshots=false", "output.dump_times_s=[" + ", ".join(repr(t) for t in times) + "]"]
    again = simulate_drum(load_config("smoke", sets=sets, seed=3), out_dir=tmp_path, progress=False)
    np.testing.assert_array_equal(np.array(again.angle_series), np.array(res.angle_series))
    frames = [dumps.read_csv(p) for p in sorted(tmp_path.glob("dump_t*.csv"), key=lambda p: dumps.read_csv(p).time_s)]
    assert len(frames) == len(times)
    batch = analyse_frames(frames, cfg.drum())
    np.testing.assert_allclose(batch.angles_deg, [a for _, a in res.angle_series], rtol=0, atol=1e-9)
    assert batch.regime.regime == res.regime
    assert batch.angle_deg == pytest.approx(res.angle_deg, abs=1e-9)


def test_progress_bar_line(capsys):
    from seedcal.progress import SimulationProgress
    bar = SimulationProgress(4.0, tty=True)    # the bar, whatever stderr is (captured here)
    bar(1.0, 1.0, "filling", force=True)
    bar(3.0, 3.0, "turning", force=True)
    bar.close()
    err = capsys.readouterr().err
    # one carriage-returned line per update: simulated time of the total, elapsed, ETA
    assert err.count("\r") == 2 and err.endswith("\n") and err.count("\n") == 1
    assert "turning  t =   3.000 s of 4 s" in err and "ETA" in err
    assert "[" + "#" * 22 + "." * 8 + "] turning" in err          # 3 of 4 s: 22 of 30
    quiet = SimulationProgress(4.0, enabled=False, tty=True)
    quiet(1.0, 1.0, "filling", force=True)
    quiet.close()
    assert capsys.readouterr().err == ""


def test_progress_log_lines_and_an_eta_from_this_process_rate(capsys):
    # stderr not a terminal (a run in the background): plain lines, none before one interval;
    # a run resumed at 6 of 10 s that then does 1 simulated s in 10 wall s has 30 s left, not
    # the 4.3 s that the whole 7 simulated seconds over those 10 s would give
    from seedcal.progress import LOG_EVERY_S, SimulationProgress
    clock = [100.0]
    log = SimulationProgress(10.0, tty=False, clock=lambda: clock[0])
    log(6.0, 6.0, "turning")
    clock[0] = 110.0
    log(7.0, 7.0, "turning")
    assert capsys.readouterr().err == ""            # 10 s < the 300 s between lines
    log(7.0, 7.0, "turning", force=True)
    log.close()
    err = capsys.readouterr().err
    assert "\r" not in err and err.count("\n") == 1
    assert err.startswith("seedcal simulate: turning t = 7 s of 10 s (70.0 %), 10 s elapsed, ETA 30 s (")
    clock[0] = 110.0 + LOG_EVERY_S - 1
    log(7.5, 7.5, "turning")
    assert capsys.readouterr().err == ""            # within the interval since the forced line
    clock[0] = 110.0 + LOG_EVERY_S + 1
    log(8.0, 8.0, "turning")
    assert "t = 8 s of 10 s (80.0 %)" in capsys.readouterr().err


def test_simulate_drum_chooses_its_progress_reporter(capsys):
    # progress=None: a bar on a terminal, else log lines; True: the bar; False and a callable: none
    from dem_core.simulate.run import _progress
    seen = []
    for progress, tty, enabled in ((None, False, True), (True, True, True), (False, True, False)):
        bar, user = _progress(progress, 5.0)
        assert (bar.tty, bar.enabled, user) == (tty, enabled, None), progress
    bar, user = _progress(lambda *a: seen.append(a), 5.0)
    assert not bar.enabled and user is not None
    bar(1.0, 1.0, "filling", force=True)
    user(0.0, 1.0, 5.0)
    assert capsys.readouterr().err == "" and seen == [(0.0, 1.0, 5.0)]
