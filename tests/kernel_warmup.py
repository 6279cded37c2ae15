"""Compile seedcal's Numba kernels into the on-disk cache once for the default tier's workers.

On a cold cache (a fresh clone, or any edit of dem_core/, which keys the cache) every pytest-xdist
worker, and every `seedcal` subprocess a test starts, compiles the same kernels at the same time:
Numba looks in the cache only when a signature is first called, so none of them finds the
others' work. tests/conftest.py starts the parts below once in a process of their own while the
workers run the tests that need no kernel; a worker's first compile of a dem_core kernel waits
for this process, then loads the kernels from the cache. The parts run in one process, in
order: they share most kernels (the lab's compile alone takes 104 s of CPU, the drum's 87, all
three 105), which parallel processes would each compile.

    python tests/kernel_warmup.py [--done FILE] [drum_periodic] [drum_open] [lab]    # no name: all

``--done FILE`` (conftest's): on success FILE gets the seconds it took; on a failure FILE.failed
gets the error, so that the tests waiting for it go on and compile what they need themselves.

Each part runs the smallest real case of its kernels (a few hundred steps), so it compiles the
signatures the tests call: periodic and closed drums (one compiled version serves both, the
period being a float, 0 when closed), the virtual lab's drop, collide and incline.
"""
from __future__ import annotations

import sys
import tempfile
import time
import traceback
from pathlib import Path


def _drum(extra):
    from test_simulate import TINY  # (this folder is on sys.path, as for the tests)
    # the tiny drum of the tests, turning for a few frames only
    tiny_drum = [s for s in TINY if not s.startswith(("time.fill_s", "time.spin_up_s", "time.duration_s",
                                                      "output."))] + [
        "time.fill_s=0.1", "time.spin_up_s=0.02", "time.duration_s=0.05", "output.snapshots=false"]
    from dem_core.presets import load_config
    from dem_core.simulate import simulate_drum
    with tempfile.TemporaryDirectory() as out:
        simulate_drum(load_config("smoke", sets=tiny_drum + extra), out_dir=out, progress=False)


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


def warmup_over(pid: int, done) -> bool:
    """The warm-up wrote its marker (or its failure), or its process is gone."""
    done = Path(done)
    if done.exists() or done.with_name(done.name + ".failed").exists():
        return True
    try:
        with open(f"/proc/{pid}/stat") as fh:      # a zombie (not reaped yet) has ended too
            return fh.read().rsplit(")", 1)[1].split()[0] == "Z"
    except OSError:
        return True


def wait_before_compiling(env: str, wait_s: float) -> None:
    """In a worker: Numba's first compile of a dem_core kernel waits until the warm-up named by
    environment variable `env` ("PID:MARKER") has filled the cache (at most `wait_s`), then
    finds the kernel there. Other functions compile at once."""
    import os

    from numba.core.dispatcher import Dispatcher
    pid, done = os.environ[env].split(":", 1)
    compile_ = Dispatcher.compile
    state = {"over": False}

    def compile(self, sig):
        if not state["over"] and getattr(self.py_func, "__module__", "").startswith("dem_core"):
            t0 = time.monotonic()
            while not warmup_over(int(pid), done) and time.monotonic() - t0 < wait_s:
                time.sleep(0.2)
            state["over"] = True
        return compile_(self, sig)

    Dispatcher.compile = compile


def main(argv) -> int:
    argv = list(argv)
    done = None
    if "--done" in argv:
        i = argv.index("--done")
        if i + 1 >= len(argv):
            argv.append("--done needs a FILE")
        else:
            done = argv[i + 1]
            del argv[i:i + 2]
    unknown = [a for a in argv if a not in PARTS]
    if unknown:
        print(f"usage: python tests/kernel_warmup.py [--done FILE] [{'] ['.join(PARTS)}]", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    try:
        for part in argv or PARTS:
            PARTS[part]()
    except BaseException:
        if done is not None:
            Path(done + ".failed").write_text(traceback.format_exc()[-4000:])
        raise
    if done is not None:
        Path(done).write_text(f"{time.perf_counter() - t0:.0f} s\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
