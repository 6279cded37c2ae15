"""Serial twins of the parallel kernels (dem_core.kernel_twins): what they bind, when they run."""
import numba
import numpy as np
from numba import jit, prange

from dem_core import forces as FL
from dem_core import step
from dem_core import walls as W
from dem_core.config import PARALLEL_JIT
from dem_core.engine import Engine, EngineConfig
from dem_core.kernel_twins import for_threads, serial_twin
from dem_core.materials import InteractionTable
from dem_core.state import RigidTemplate, build_state


@jit(**PARALLEL_JIT)
def _double(a):
    for i in prange(a.shape[0]):
        a[i] *= 2.0


@jit(**PARALLEL_JIT)
def _double_then_add(a, x):
    _double(a)
    for i in prange(a.shape[0]):
        a[i] += x


serial_twin(_double)
serial_twin(_double_then_add, _double=_double.serial)


def test_a_twin_is_compiled_without_parallel_and_calls_the_twins_it_is_given():
    assert _double_then_add.targetoptions.get("parallel") and not _double_then_add.serial.targetoptions.get("parallel")
    assert _double_then_add.serial.py_func.__globals__["_double"] is _double.serial
    assert _double_then_add.serial.py_func.__qualname__ == "_double_then_add_serial"   # its own cache files
    a = np.arange(5.0)
    _double_then_add.serial(a, 1.0)
    assert a.tolist() == [1.0, 3.0, 5.0, 7.0, 9.0]
    # the engine's fused step calls the twins of the force loop and of the first kick and drift
    assert step._advance.serial.py_func.__globals__["_forces"] is FL._forces.serial
    assert step._advance.serial.py_func.__globals__["_kick_drift_place"] is step._kick_drift_place.serial


def test_for_threads_picks_the_twin_on_one_thread():
    old = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        assert for_threads(_double) is _double.serial
        if numba.config.NUMBA_NUM_THREADS >= 2:
            numba.set_num_threads(2)
            assert for_threads(_double) is _double
    finally:
        numba.set_num_threads(old)


def test_an_engine_on_one_thread_compiles_no_parallel_kernel():
    # two spheres pressed together on a plate: a run on one thread calls only the serial twins
    before = {k: len(k.signatures) for k in (FL._forces, step._advance, step._kick_drift_place)}
    tpl = RigidTemplate.sphere(2e-3, 489.0)
    st = build_state(tpl, np.array([[0.0, 0.0, 2.0e-3], [3.9e-3, 0.0, 2.0e-3]]), materials=0)
    eng = Engine(st, InteractionTable.default(), [W.plane((0, 0, 0), (0, 0, 1), "304")],
                 EngineConfig(threads=1, dt_s=2e-6))
    eng.run(50)
    assert np.all(np.isfinite(st.body_pos)) and eng.contacts.sum() > 0
    assert len(FL._forces.serial.signatures) >= 1 and len(step._advance.serial.signatures) >= 1
    assert {k: len(k.signatures) for k in before} == before
