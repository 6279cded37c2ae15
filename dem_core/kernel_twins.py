"""Serial twins of the parallel kernels, and the choice between them by thread count.

Numba's parallel transform is most of a cold compile: the kernels' prange bodies are typed and
lowered a second time as gufuncs, so compiling a drum's kernels with ``parallel=True`` takes 128 s
of CPU against 48 s for the serial twins (`benchmarks/bench_compile.py`, docs/performance.md).
Yet a bed under `dem_core.config.PARALLEL_MIN_SPHERES` spheres (the smoke preset, the virtual
lab, every test's drum) runs them on one thread. So each parallel kernel has a serial twin: the
same Python source compiled without ``parallel`` (prange runs as range), calling the twins of
the parallel kernels it calls. `for_threads` picks the twin when Numba runs one thread; a run on
one thread then never compiles the parallel versions. Both give the same bits: each body's sums
run in the same order whatever the thread count (tests/test_engine.py, tests/test_rigid_body.py,
in the slow tier, compare one thread with two).
"""
from __future__ import annotations

import types

import numba
from numba import jit

from dem_core.config import JIT

__all__ = ["serial_twin", "for_threads"]


def serial_twin(kernel, **callees):
    """Attach to the parallel `kernel` (a Numba dispatcher) its serial twin, ``kernel.serial``:
    its Python function compiled with `dem_core.config.JIT` (no ``parallel``), with each name
    in `callees` bound to the twin given (the parallel kernels it calls). Call it after every
    name the kernel uses is defined: the twin sees the module's names as they are then.
    Returns `kernel`."""
    f = getattr(kernel, "py_func", None)
    if f is None:   # NUMBA_DISABLE_JIT=1: the kernels are plain functions, and so is the twin
        kernel.serial = kernel
        return kernel
    names = dict(f.__globals__)
    names.update(callees)
    twin = types.FunctionType(f.__code__, names, f.__name__ + "_serial", f.__defaults__, f.__closure__)
    # its own name: Numba's on-disk cache files are named after it (the twin's beside the kernel's)
    twin.__qualname__ = f.__qualname__ + "_serial"
    twin.__module__ = f.__module__
    twin.__doc__ = f.__doc__
    kernel.serial = jit(**JIT)(twin)
    return kernel


def for_threads(kernel):
    """The version of `kernel` to call now: its serial twin where Numba runs one thread
    (`numba.get_num_threads()`), else the parallel kernel itself."""
    return kernel.serial if numba.get_num_threads() == 1 else kernel
