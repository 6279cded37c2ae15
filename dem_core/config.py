"""All JIT flags and numeric thresholds of dem_core, each with its reason (as PySDM's conf.py).

Kernels import their decorator options from here so that one switch changes them all.
`NUMBA_DISABLE_JIT=1` runs every kernel as plain Python (for coverage and debugging).
"""
from __future__ import annotations

import os

# Numba's threading layer: OpenMP first (Numba's own order is tbb, omp, workqueue). Measured
# with benchmarks/bench_liggghts_drum.py on 2 idle cores (2026-12-12), two threads gave 1.25e7
# sphere-steps/s under omp against 7.8e6 under tbb for 8-sphere seeds, and 3.4e6 against 2.8e6
# for spheres; one thread was also faster (6.5e6 against 5.6e6). A layer the user names
# (NUMBA_THREADING_LAYER or NUMBA_THREADING_LAYER_PRIORITY) wins; a missing OpenMP runtime falls
# back to the next layer. On an oversubscribed machine OpenMP's waiting threads spin and tbb
# was faster (docs/liggghts-comparison.md): NUMBA_THREADING_LAYER=tbb there. Set before
# the first parallel region runs (Numba reads it then).
if "NUMBA_THREADING_LAYER" not in os.environ and "NUMBA_THREADING_LAYER_PRIORITY" not in os.environ:
    os.environ["NUMBA_THREADING_LAYER_PRIORITY"] = "omp tbb workqueue"
    import numba
    numba.config.THREADING_LAYER_PRIORITY = ["omp", "tbb", "workqueue"]

# cache=True: compiled kernels are written to __pycache__ so the second process start (tests,
# CLI runs) skips compilation. fastmath=False: contact maths must stay IEEE-exact so that
# results are bitwise reproducible for the same seed and thread count; error_model="numpy":
# no Python-style ZeroDivisionError checks inside hot loops (a division by zero gives inf/nan,
# which the Python layer detects and reports).
# (no `nopython` key: it is the default since Numba 0.59 and `njit(nopython=True)` warns.)
JIT = dict(cache=True, fastmath=False, error_model="numpy")
PARALLEL_JIT = dict(JIT, parallel=True)

# Overlaps below this fraction of the smaller radius are treated as touching-but-not-loaded:
# it avoids dividing by a zero-length normal for concentric or coincident spheres.
MIN_NORMAL_LENGTH = 1e-14  # [m]

# Safety fraction applied to min(Rayleigh time, Hertz contact time / 10) for the default step.
TIME_STEP_SAFETY = 0.2

# Below this many spheres the engine runs its parallel kernels on one thread by default: each
# parallel region costs a thread wake-up (measured ~5 us/step serial against 25-200 us/step
# with 2 threads for one sphere on a loaded 2-core machine), which only pays off for large N.
PARALLEL_MIN_SPHERES = 4096

# Neighbour-list skin, as a multiple of the smallest sphere radius (EngineConfig.skin_m=None),
# and the search for clumps (EngineConfig.neighbour_method="auto"). The skin changes no result
# bit, only the balance of list rebuilds against pairs visited per step. Measured with
# benchmarks/bench_skin.py on the drum cases of bench_liggghts_drum.py, 2 idle cores, 2026-12-12
# (benchmarks/results/skin_2core.txt; rates relative to the former 0.4 with the body search):
# 32-sphere seeds, 0.8 with the sphere search 1.12-1.14 (1.2: 1.02, 2.4: 0.53); 8-sphere seeds,
# 0.8 with the sphere search 1.61-1.64 (the body search's rebuild took 3x longer there); 4 mm
# spheres, 0.4 best (0.8: 0.95-0.97), the two searches equal within noise.
SKIN_FACTOR_SPHERES = 0.4
SKIN_FACTOR_CLUMPS = 0.8
