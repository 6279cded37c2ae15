"""The rotating-drum simulation: fill, settle, spin up, turn, measure the dynamic angle of repose.

``simulate_drum(config) -> DrumResult``, with `config` a `dem_core.presets.SimulationConfig`
(``load_config(preset, config_file, sets, seed)``; keys in docs/simulate-config.md) or a preset
name. Phases, all in one `dem_core.engine.Engine` (drum convention of `dem_core.drum`: axis z,
gravity along -y, the drum turning about +z):

1. Fill (`dem_core.filling`): particles inserted at random without overlap, settling for
   ``time.fill_s`` with the drum at rest, its bodies then numbered in space (for speed: the
   physics is unchanged, the sums' round-off not); the settled bed is measured (count, fill ratio, bulk density, packing
   fraction: `BedReport`).
2. Spin-up: the walls' angular velocity ramps linearly from 0 to the drum's over
   ``time.spin_up_s`` (updated every millisecond of simulated time).
3. Turning: ``time.duration_s`` in all, spin-up included (every phase is a whole number of
   ~1 ms observer intervals, and the turning ends on an angle frame, so the durations run are
   rounded to those; `steps` and `simulated_s` say what ran). Time t of the angle series and of the
   particle dumps is measured from the moment the drum starts turning (the study's clock:
   "rising 0-2 s, settling 2-5 s"). Every ``angle.frame_every_s`` after the spin-up, one frame:
   the angle of the free surface (`dem_core.angle.dynamic_angle`, restricted to the front slab
   when ``angle.slab = "front"``) and the frame's flow measures over the whole drum
   (`dem_core.angle_series.flow_metrics`: the passive bed's rotation against the drum's, the
   surface layer's speed), as `dem_core.angle_series.analyse_frames` does for dumps.

Reported angle (DESIGN.md): `dem_core.angle_series.analyse_angle_series` finds the steady part
(MSER-5), the regime is classified on the steady frames (`classify_regime`), and the series is
analysed again with that regime: the maximum before collapse for slumping and cascading beds,
the steady mean for rolling ones. A SLIPPING bed (it turns at less than half the drum's rate:
held by wall friction, sliding on the wall) has no dynamic angle of repose: its angle is still
given (steady mean) but `regime` says "slipping" and a note says plainly that it is a
wall-friction angle. `angle_sem_deg` is the batch-means standard error (autocorrelation
accounted for).

Periodic slices. A ``drum.periodic`` slice has a PERIODIC AXIAL BOUNDARY: the engine runs
with ``EngineConfig.period_z_m = drum.length_m`` on 0 <= z < length (`dem_core.engine`: bodies
wrapped into the period, sphere pairs across the boundary through the nearest image, contact
histories kept through a wrap), the walls are the drum's cylinder alone (no end caps), the bed
is inserted within the period (`dem_core.filling.insert_bodies`, ``periodic=True``), and the
angle is measured on the whole slice (``angle.slab = "all"``; a front slab needs a front cap).
It models an axial slice of a long drum: no end-cap friction, and no wall orders the packing
at the slice's ends. The particle dumps hold each sphere's z wrapped into [0, length)
(a body across the boundary has spheres at both ends; the body column joins them).

Outputs (``out_dir``, all written atomically, `seedcal.atomic`): ``angle_series.csv`` (t, angle,
flow measures per frame), ``dump_t<time>.csv`` (and ``.vtk`` with ``output.vtk``) at
``output.dump_times_s`` and at the end, ``snapshot_start.png`` / ``snapshot_end.png`` (the
cross-section, spheres coloured by speed, the fitted surface line and angle drawn),
``result.json`` and ``checkpoint.npz`` (every ``output.checkpoint_every_s`` of simulated time
during the fill, when the fill ends, and every ``output.checkpoint_every_s`` of turning; a run
started again with the same configuration and ``out_dir`` resumes from it, and continues the
uninterrupted run's trajectory bit for bit).

Overlaps: ``overlap_mean`` and ``overlap_max`` are sphere-sphere overlaps over the smaller
radius of the pair, over the touching pairs of every frame (mean) and their largest value.
``sphere_steps_per_s`` = spheres x steps / wall time spent in the engine (fill and turning).

Modules: `run` (`simulate_drum`, phase by phase), `result` (`DrumResult`, `Stopped`),
`configure` (`resolve_config`, `interaction_table`, `drum_walls`, `engine_config`, `build_engine`; `phase_steps`;
`drum_slip_criterion`), `bed` (the particles drawn, their insertion in waves, `initial_bed`),
`checkpoint` (`CHECKPOINT_NAME`, save, load, restore), `snapshot` (the cross-section PNGs);
progress on stderr is `seedcal.progress.SimulationProgress`.
"""
from __future__ import annotations

from dem_core.simulate.bed import initial_bed
from dem_core.simulate.checkpoint import CHECKPOINT_NAME
from dem_core.simulate.configure import drum_slip_criterion, phase_steps
from dem_core.simulate.result import DrumResult, Stopped
from dem_core.simulate.run import simulate_drum
# the set-up shared with `dem_core.export` (the same table, walls, engine and templates a run uses)
from dem_core.simulate.bed import draw_templates
from dem_core.simulate.configure import build_engine, drum_walls, engine_config, interaction_table, resolve_config

__all__ = ["DrumResult", "simulate_drum", "drum_slip_criterion", "Stopped", "CHECKPOINT_NAME",
           "phase_steps", "initial_bed", "resolve_config", "interaction_table", "drum_walls", "engine_config",
           "build_engine", "draw_templates"]
