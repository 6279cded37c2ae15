"""All JIT flags and numeric thresholds of dem_core, each with its reason (as PySDM's conf.py).

Kernels import their decorator options from here so that one switch changes them all.
`NUMBA_DISABLE_JIT=1` runs every kernel as plain Python (for coverage and debugging).
"""
from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
import time
from pathlib import Path

_PACKAGE_DIR = Path(__file__).resolve().parent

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


def source_stamp(package_dir: Path = _PACKAGE_DIR) -> str:
    """A hash of every .py file under `package_dir` (names and bytes): the key of the kernel cache."""
    h = hashlib.sha1()
    for path in sorted(package_dir.rglob("*.py")):
        h.update(path.relative_to(package_dir).as_posix().encode())
        h.update(b"\0")
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def _cache_roots() -> list[Path]:
    """Where the kernel cache may live, first choice first: $SEEDCAL_CACHE_DIR, then the per-user
    cache folder ($XDG_CACHE_HOME or ~/.cache)/seedcal/numba, then one under the system's temporary
    folder. Never inside the installed package: pip's uninstall leaves a folder it did not install,
    and a stale site-packages/dem_core/ left that way shadowed a later editable install."""
    roots = []
    if os.environ.get("SEEDCAL_CACHE_DIR"):
        roots.append(Path(os.environ["SEEDCAL_CACHE_DIR"]).expanduser())
    cache_home = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    roots.append(cache_home / "seedcal" / "numba")
    roots.append(Path(tempfile.gettempdir()) / f"seedcal-{os.getuid() if hasattr(os, 'getuid') else 'user'}" / "numba")
    return roots


def _kernel_cache_dir(stamp: str) -> str | None:
    """The first writable of `_cache_roots()`, with the folder `stamp` in it; folders of other
    stamps that nobody has touched for an hour are removed (nothing can load them any more).
    None: none is writable (then Numba's own default applies)."""
    for root in _cache_roots():
        try:
            (root / stamp).mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryFile(dir=root / stamp):
                pass
        except OSError:
            continue
        for old in root.iterdir():
            try:
                if old.name != stamp and old.is_dir() and time.time() - old.stat().st_mtime > 3600:
                    shutil.rmtree(old, ignore_errors=True)
            except OSError:
                pass
        return str(root / stamp)
    return None


# Numba's on-disk cache keys a kernel by the timestamp and size of its OWN file only: a kernel
# that calls (inlines) a kernel of another file keeps its cached machine code when only the
# callee's file changes. Seen here: after an edit of contact/rolling.py, forces._forces still
# ran the old rolling torque from its cache; a `git pull` into an editable install would do
# the same to a user, silently. So the kernels' cache lives in a folder named after a hash of
# all of dem_core's sources, and any change starts a fresh one. Set here, before any kernel is
# decorated (Numba picks a kernel's cache folder then). A NUMBA_CACHE_DIR the user sets wins.
KERNEL_CACHE_DIR = None
if "NUMBA_CACHE_DIR" not in os.environ:
    import numba
    KERNEL_CACHE_DIR = _kernel_cache_dir(source_stamp())
    if KERNEL_CACHE_DIR is not None:
        numba.config.CACHE_DIR = KERNEL_CACHE_DIR

# cache=True: compiled kernels are written to the folder above so the second process start
# (tests, CLI runs) skips compilation. fastmath=False: contact maths must stay IEEE-exact so that
# results are bitwise reproducible for the same seed and thread count; error_model="numpy":
# no Python-style ZeroDivisionError checks inside hot loops (a division by zero gives inf/nan,
# which the Python layer detects and reports).
# (no `nopython` key: it is the default since Numba 0.59 and `njit(nopython=True)` warns.)
JIT = dict(cache=True, fastmath=False, error_model="numpy")
# Kernels called once per contact (the contact laws, rolling torques, the wall contact) are also
# decorated inline="always": Numba compiles each jitted function into its own library, and LLVM
# left the calls to tangential_spring, _rolling_torques and _wall_contact out of line in the
# force loop (an argument block and a returned tuple through memory, per contact). Inlined, the
# loop is one body the compiler schedules across: the same bits, 14-16 % off a force call
# (docs/liggghts-comparison.md, "Inlined contact laws"), for about 15 s more compilation.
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

# Fewer steps than this per Hertz contact at the fastest approach seen stops the run
# (`dem_core.engine`): velocity Verlet on a linear spring is unstable below about 1.6 steps per
# contact (half a period, omega dt = 2); the Hertz spring stiffens as it loads, so the stop
# keeps a margin of 2.
UNSTABLE_STEPS_PER_CONTACT = 3.0

# Geometry drift the wall list tolerates before the engine relists, as a fraction of the skin:
# wall points by this times the skin [m], unit normals by 1e-12 (a surface point within 1e6
# skins of the wall's point moves by less than this again).
WALL_LIST_TOLERANCE = 1e-6
