# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 02 One drum simulation and its dynamic angle of repose
#
# `dem_core.simulate.simulate_drum` fills a drum with multi-sphere seeds, lets them settle,
# spins the drum up and turns it, measuring the angle of the free surface on frames of the
# cross-section; the series is then reduced to one dynamic angle by the rule of the flow
# regime it finds (DESIGN.md).
#
# **This is a demonstration run, not the study's drum.** To run in about half a minute on two
# cores it starts from the `smoke` preset (4-sphere seeds of the mean size, coarse time step)
# and shrinks it further: an 80 mm drum (the study's is 150 mm) turning at 30 r/min (the
# study: 10 r/min) for 1.5 s, with its end caps (not a periodic slice). Its angle says
# nothing about the study's 38.6 deg; `seedcal simulate --preset reference` is the full drum
# at a scaled shear modulus (about an hour on two cores; its bed slips on the wall at 37.0 deg,
# docs/presets.md), `paper` the study's own set-up (about 3.5 h here, resumable; its bed slips
# too, at 39.4 deg).

# %%
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt

from analysis.report.plots import show
from dem_core import dynamic_angle, load_config, preset_names, simulate_drum   # the public API
from dem_core.angle import plot_cross_section
from dem_core.dumps import read_frames

print("presets:", preset_names())


# %% [markdown]
# ## The configuration
#
# A preset plus `--set`-style overrides (every key: docs/simulate-config.md). The study's own
# numbers (drum size, speed, wall, fill) come from `seedcal.data` wherever a preset says
# "study".

# %%
SETS = ["drum.diameter_m=0.08", "drum.rpm=30", "drum.periodic=false",
        "time.fill_s=0.4", "time.duration_s=1.5"]
cfg = load_config("smoke", sets=SETS, seed=3)
print(cfg.summary())

# %% [markdown]
# ## The run
#
# The outputs (angle series CSV, particle dump at the end, cross-section snapshots,
# result.json) go to a temporary folder.

# %%
out = Path(tempfile.mkdtemp(prefix="seedcal-drum-"))
res = simulate_drum(cfg, out_dir=out, progress=False)
print(res.summary())

# %%
sorted(p.name for p in out.iterdir())

# %%
show(res.plot())

# %%
frames = res.to_frame()
frames.tail()

# %% [markdown]
# ## The angle estimator on the final dump, on its own
#
# The same estimator (`dem_core.angle.dynamic_angle`) works on any code's dump (CSV, VTK,
# LIGGGHTS). Read back the particle dump written at the end and measure it again: it must
# give the last frame's angle of the series.

# %%
dumps = sorted(out.glob("dump_t*.csv"))
frame = read_frames(dumps[-1])[0]
drum_radius = 0.5 * float(cfg["drum.diameter_m"])
slab = cfg.angle_slab()
print("frame time", frame.time_s, "s;", frame.n, "spheres; slab", slab)
angle = dynamic_angle(frame.positions, frame.radii, drum_radius, slab=slab,
                      method=cfg["angle.method"], central_fraction=cfg["angle.central_fraction"],
                      direction=cfg["drum.direction"])
print(angle.summary())
last = frames.iloc[-1]
print(f"last frame of the series: t = {last['t_s']:.3f} s, angle {last['angle_deg']:.3f} deg; "
      f"from the dump: {angle.angle_deg:.3f} deg")
# the end dump is the last frame: same time, same estimator, same settings -> the same angle
assert abs(frame.time_s - last["t_s"]) < 1e-9 and abs(angle.angle_deg - last["angle_deg"]) < 1e-6

# %%
fig, ax = plt.subplots(figsize=(5.5, 5))
plot_cross_section(frame.positions, frame.radii, angle, drum_radius, velocities=frame.velocities, ax=ax)
fig.tight_layout()
show(fig)

# %% [markdown]
# `res.regime` says how the bed moved (slipping, slumping, rolling, cascading); a slipping
# bed has no dynamic angle of repose, and the notes say so. `res.to_dict()` is the strict
# JSON object that `seedcal simulate --json` prints.

# %%
d = res.to_dict()
{k: d[k] for k in ("angle_deg", "angle_mean_deg", "angle_max_deg", "angle_sem_deg", "regime", "froude",
                   "n_particles", "n_spheres", "dt_s", "steps")}

# %% [markdown]
# ## The contact law in the virtual lab
#
# The drum's contacts are EDEM's Hertz-Mindlin no-slip law. The virtual lab (`dem_core.lab`,
# also `seedcal lab drop`) repeats the study's drop test (its Equation 1, e = sqrt(h/H)): a
# sphere of seed material dropped 0.3 m onto 304 steel should rebound with the seed-304
# restitution the law was given (Table 6; the unclipped damped Hertz law returns it in a
# two-body collision, gravity during the short contact aside).

# %%
from dem_core.lab import drop  # noqa: E402

lab = drop("sphere", diameter=0.008, height=0.3, wall="304")
print(lab.summary())
