"""Compile seedcal's Numba kernels into the on-disk cache before the default tier's workers start.

On a cold cache (a fresh clone, or any edit of dem_core/, which keys the cache) every pytest-xdist
worker, and every `seedcal` subprocess a test starts, compiles the same kernels at the same time:
Numba looks in the cache only when a signature is first called, so none of them finds the
others' work. tests/conftest.py runs the parts below once, before the workers start; the
workers and subprocesses then load the kernels from the cache. The parts run in one process, in
order: they share most kernels, which parallel processes would each compile.

    python tests/kernel_warmup.py [drum_periodic] [drum_open] [lab]    # no name: all (conftest)

Each part runs the smallest real case of its kernels (a few hundred steps), so it compiles the
signatures the tests call: periodic and closed drums (one compiled version serves both, the
period being a float, 0 when closed), the virtual lab's drop, collide and incline.
"""
from __future__ import annotations

import sys
import tempfile

from test_simulate import TINY  # (this folder is on sys.path, as for the tests)

# The tiny drum of the tests, turning for a few frames only.
TINY_DRUM = [s for s in TINY if not s.startswith(("time.fill_s", "time.spin_up_s", "time.duration_s",
                                                  "output."))] + [
    "time.fill_s=0.1", "time.spin_up_s=0.02", "time.duration_s=0.05", "output.snapshots=false"]


def _drum(extra):
    from dem_core.presets import load_config
    from dem_core.simulate import simulate_drum
    with tempfile.TemporaryDirectory() as out:
        simulate_drum(load_config("smoke", sets=TINY_DRUM + extra), out_dir=out, progress=False)


def _lab():
    from dem_core import lab
    lab.drop(spheres=4, orientation=1)
    lab.collide()
    lab.collide(target="plate")
    lab.incline(shape="sphere", max_angle_deg=30.0)


PARTS = {
    "drum_periodic": lambda: _drum([]),
    "drum_open": lambda: _drum(["drum.periodic=false"]),
    "lab": _lab,
}


def main(argv) -> int:
    unknown = [a for a in argv if a not in PARTS]
    if unknown:
        print(f"usage: python tests/kernel_warmup.py [{'] ['.join(PARTS)}]", file=sys.stderr)
        return 2
    for part in argv or PARTS:
        PARTS[part]()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
