"""Hertz-Mindlin kernel against its obviously correct twin and against closed form."""

import numpy as np
import pytest

import naive_contact as naive
from dem_core.contact.hertz_mindlin import (
    LIMIT_TOTAL_FORCE, LIMIT_TRUNCATE_SPRING, hertz_mindlin)


def _call(delta, n, v, xi, dt, E, G, R, m, beta, mu, clip, mode):
    out = hertz_mindlin(delta, n[0], n[1], n[2], v[0], v[1], v[2], xi[0], xi[1], xi[2], dt,
                        E, G, R, m, beta, mu, clip, mode)
    return np.array(out[:3]), np.array(out[3:6]), out[6], out[7], out[8]


def _random_case(rng):
    n = rng.normal(size=3)
    n /= np.linalg.norm(n)
    R = rng.uniform(2e-4, 3e-3)
    delta = R * 10 ** rng.uniform(-6, -2)
    E = 10 ** rng.uniform(6, 11)
    G = E / (2 * (1 + rng.uniform(0.2, 0.45)))
    m = 10 ** rng.uniform(-7, -3)
    beta = naive.beta_from_restitution(rng.uniform(0.05, 1.0))
    mu = rng.uniform(0.0, 0.8)
    v = rng.normal(size=3) * 10 ** rng.uniform(-3, 0.5)
    xi = rng.normal(size=3) * delta * rng.uniform(0, 2)   # not in the tangent plane: tests projection
    dt = 10 ** rng.uniform(-8, -5)
    return delta, n, v, xi, dt, E, G, R, m, beta, mu


@pytest.mark.parametrize("mode", [LIMIT_TRUNCATE_SPRING, LIMIT_TOTAL_FORCE])
@pytest.mark.parametrize("clip", [False, True])
def test_kernel_matches_twin_on_random_inputs(mode, clip):
    rng = np.random.default_rng(20261212 + 2 * mode + clip)
    n_slide = 0
    for _ in range(400):
        args = _random_case(rng)
        got = _call(*args, clip, mode)
        ref = naive.hertz_mindlin(*args, clip, mode)
        scale_f = max(np.linalg.norm(ref[0]), 1e-300)
        np.testing.assert_allclose(got[0], ref[0], rtol=1e-9, atol=1e-12 * scale_f)
        np.testing.assert_allclose(got[1], ref[1], rtol=1e-9, atol=1e-12 * args[0])
        assert got[2] == pytest.approx(ref[2], rel=1e-12, abs=1e-12 * abs(ref[3]))
        assert got[3] == pytest.approx(ref[3], rel=1e-12)
        assert got[4] == ref[4]
        n_slide += got[4]
    # the random set must exercise both branches of the Coulomb limit
    assert 20 < n_slide < 380


def test_elastic_normal_force_closed_form():
    # Hertz (1882), Johnson "Contact Mechanics" eq. 4.23: P = 4/3 E* R*^1/2 delta^3/2.
    # E* = 1e7 Pa, R* = 1e-3 m, delta = 1e-5 m: P = 4/3 * 1e7 * 0.0316227766 * 3.16227766e-8
    #   = 0.013333333 N; static (v = 0), no damping contribution.
    f = hertz_mindlin(1e-5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1e-6,
                      1e7, 4e6, 1e-3, 1e-5, -0.3, 0.5, False, 0)
    assert f[2] == pytest.approx(0.013333333333, rel=1e-9)
    assert f[7] == pytest.approx(0.013333333333, rel=1e-9)
    assert f[0] == 0.0 and f[1] == 0.0


def test_separated_contact_returns_zero_and_resets_history():
    f = hertz_mindlin(-1e-6, 0.0, 0.0, 1.0, 0.1, 0.0, -1.0, 1e-6, 0.0, 0.0, 1e-6,
                      1e7, 4e6, 1e-3, 1e-5, -0.3, 0.5, False, 0)
    assert f == (0.0,) * 9


def test_force_on_j_is_minus_force_on_i():
    # swapping the roles (n -> -n, v_rel -> -v_rel, history -> -history) flips the force
    rng = np.random.default_rng(7)
    for _ in range(50):
        delta, n, v, xi, dt, E, G, R, m, beta, mu = _random_case(rng)
        fi = _call(delta, n, v, xi, dt, E, G, R, m, beta, mu, False, 0)
        fj = _call(delta, -n, -v, -xi, dt, E, G, R, m, beta, mu, False, 0)
        np.testing.assert_allclose(fj[0], -fi[0], rtol=1e-12, atol=1e-14 * np.linalg.norm(fi[0]))


def test_clipping_never_attractive():
    # strongly separating at small overlap with heavy damping: the unclipped force is attractive
    args = (1e-8, 0.0, 0.0, 1.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 1e-7,
            1e7, 4e6, 1e-3, 1e-5, naive.beta_from_restitution(0.1), 0.5)
    assert hertz_mindlin(*args, False, 0)[6] < 0.0
    assert hertz_mindlin(*args, True, 0)[6] == 0.0


def test_callable_inside_prange_and_thread_count_independent():
    # the kernel is called per pair inside a prange loop (no allocation, no Python objects);
    # each "body" then sums its own pairs in a fixed order, so the result does not depend on
    # the number of threads
    import numba
    from numba import prange

    @numba.njit(parallel=True, cache=False)
    def per_pair(delta, nrm, vel, out):
        for k in prange(delta.shape[0]):
            f = hertz_mindlin(delta[k], nrm[k, 0], nrm[k, 1], nrm[k, 2], vel[k, 0], vel[k, 1],
                              vel[k, 2], 0.0, 0.0, 0.0, 1e-6, 2e7, 4e6, 1e-3, 1e-6, -0.27,
                              0.3, False, 0)
            out[k, 0] = f[0]
            out[k, 1] = f[1]
            out[k, 2] = f[2]

    rng = np.random.default_rng(3)
    m = 2000
    delta = rng.uniform(0, 1e-5, m)
    nrm = rng.normal(size=(m, 3))
    nrm /= np.linalg.norm(nrm, axis=1)[:, None]
    vel = rng.normal(size=(m, 3))
    out1 = np.empty((m, 3))
    out2 = np.empty((m, 3))
    numba.set_num_threads(1)
    per_pair(delta, nrm, vel, out1)
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    per_pair(delta, nrm, vel, out2)
    np.testing.assert_array_equal(out1, out2)
    serial = np.array([hertz_mindlin(delta[k], *nrm[k], *vel[k], 0.0, 0.0, 0.0, 1e-6, 2e7, 4e6,
                                     1e-3, 1e-6, -0.27, 0.3, False, 0)[:3] for k in range(50)])
    np.testing.assert_array_equal(out1[:50], serial)
