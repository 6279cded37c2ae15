"""Union-of-spheres mass properties against closed form and a Monte Carlo twin.

References (closed form, none computed by this project):
- one sphere: V = 4/3 pi r^3, I = 2/5 m r^2 about any axis through the centre;
- two disjoint spheres: masses add; the inertia follows from the parallel-axis theorem
  (Steiner): I_perp = sum(2/5 m_k r_k^2 + m_k d_k^2), I_axis = sum(2/5 m_k r_k^2);
- two equal overlapping spheres (radius r, centre distance d < 2r): the lens common to both
  has V_lens = pi (4 r + d) (2 r - d)^2 / 12 (Weisstein, "Sphere-Sphere Intersection",
  MathWorld, Eq. 16 with R = r), so V_union = 2 (4/3 pi r^3) - V_lens.
"""
import numpy as np
import pytest

from dem_core.mass_properties import rigid_template, union_mass_properties
from seedcal.errors import InputError

RHO = 489.0  # seed density [kg/m^3] (study, Table 4)


def _monte_carlo(centres, radii, n, seed):
    """Slow obviously-correct twin: uniform points in the bounding box, inside any sphere."""
    rng = np.random.default_rng(seed)
    lo = (centres - radii[:, None]).min(0)
    hi = (centres + radii[:, None]).max(0)
    p = rng.uniform(lo, hi, size=(n, 3))
    inside = np.zeros(n, bool)
    for c, r in zip(centres, radii):
        inside |= np.sum((p - c) ** 2, axis=1) < r * r
    box = np.prod(hi - lo)
    q = p[inside]
    vol = box * inside.mean()
    com = q.mean(0)
    d = q - com
    second = vol * (d.T @ d) / len(q)
    return vol, com, np.trace(second) * np.eye(3) - second


def test_one_sphere_closed_form():
    r = 1.5e-3
    mp = union_mass_properties([[1e-3, -2e-3, 3e-3]], [r], RHO)
    vol = 4.0 / 3.0 * np.pi * r**3
    # closed form: V = 1.41372e-8 m^3, I = 2/5 m r^2 = 6.2212e-12 kg m^2
    assert abs(mp.volume / vol - 1) < 1e-4  # measured 5.5e-6 at the default resolution
    np.testing.assert_allclose(mp.principal_moments, 0.4 * RHO * vol * r * r, rtol=2e-4)
    np.testing.assert_allclose(mp.centre_of_mass, [1e-3, -2e-3, 3e-3], rtol=0, atol=1e-9)
    assert mp.convergence < 1e-3  # a-posteriori estimate agrees with the closed-form error


def test_two_disjoint_spheres_parallel_axis_theorem():
    c = np.array([[0.0, 0.0, 0.0], [5e-3, 0.0, 0.0]])
    r = np.array([1e-3, 2e-3])
    m = RHO * 4.0 / 3.0 * np.pi * r**3
    com_x = (m[1] * 5e-3) / m.sum()
    own = 0.4 * m * r * r
    i_axis = own.sum()
    i_perp = own.sum() + m[0] * com_x**2 + m[1] * (5e-3 - com_x) ** 2
    mp = union_mass_properties(c, r, RHO)
    assert abs(mp.mass / m.sum() - 1) < 1e-4
    assert abs(mp.centre_of_mass[0] / com_x - 1) < 1e-4
    np.testing.assert_allclose(mp.principal_moments, [i_axis, i_perp, i_perp], rtol=3e-4)
    np.testing.assert_allclose(np.abs(mp.principal_axes[:, 0]), [1, 0, 0], atol=1e-9)


@pytest.mark.parametrize("d_over_r", [0.3, 1.0, 1.7])
def test_symmetric_overlapping_pair_lens_volume(d_over_r):
    r = 1.2e-3
    d = d_over_r * r
    lens = np.pi * (4 * r + d) * (2 * r - d) ** 2 / 12.0
    union = 2 * 4.0 / 3.0 * np.pi * r**3 - lens
    axis = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])  # tilted to the grid
    mp = union_mass_properties([-0.5 * d * axis, 0.5 * d * axis], [r, r], RHO)
    assert abs(mp.volume / union - 1) < 2e-4  # measured 3.3e-6, 6.5e-6, 9.7e-7
    assert mp.volume < mp.sum_of_spheres_volume  # the union, not the sum
    np.testing.assert_allclose(mp.centre_of_mass, 0, atol=1e-9)
    assert abs(abs(mp.principal_axes[:, 0] @ axis) - 1) < 1e-6  # smallest moment on the axis


def test_random_clump_matches_monte_carlo_twin():
    rng = np.random.default_rng(2)
    c = rng.normal(size=(12, 3)) * np.array([4e-3, 1.5e-3, 0.6e-3])
    r = rng.uniform(4e-4, 1.6e-3, 12)
    mp = union_mass_properties(c, r, 1.0)
    vol, com, inertia = _monte_carlo(c, r, 2_000_000, 3)
    # Monte Carlo standard error with 2e6 points is ~0.1 %; bounds are 5 sigma.
    assert abs(mp.volume / vol - 1) < 5e-3
    np.testing.assert_allclose(mp.centre_of_mass, com, atol=2e-5)
    np.testing.assert_allclose(mp.inertia_tensor, inertia, rtol=0,
                               atol=1e-2 * np.abs(inertia).max())


def test_rigid_template_is_in_principal_frame():
    rng = np.random.default_rng(4)
    c = rng.normal(size=(8, 3)) * 1e-3
    r = rng.uniform(5e-4, 1e-3, 8)
    tpl = rigid_template(c, r, RHO)
    again = union_mass_properties(tpl.sphere_local, tpl.sphere_radius, RHO)
    # the grid is laid anew in the body frame: quadrature error ~1e-5 of the extent (measured)
    np.testing.assert_allclose(again.centre_of_mass, 0, atol=1e-4 * np.abs(c).max())
    off = again.inertia_tensor - np.diag(np.diag(again.inertia_tensor))
    assert np.abs(off).max() < 1e-3 * again.principal_moments.max()
    np.testing.assert_allclose(np.diag(again.inertia_tensor), tpl.inertia, rtol=1e-3)


def test_bad_input():
    with pytest.raises(InputError, match="radii"):
        union_mass_properties([[0, 0, 0]], [-1.0], RHO)
    with pytest.raises(InputError, match="density"):
        union_mass_properties([[0, 0, 0]], [1.0], 0.0)
    with pytest.raises(InputError, match="centres: non-finite value at sphere 1"):
        union_mass_properties([[0, 0, 0], [np.nan, 0, 0]], [1.0, 1.0], RHO)


def test_bitwise_identical_across_thread_counts():
    # rows are summed in a fixed order after the parallel loop
    import numba
    rng = np.random.default_rng(6)
    c = rng.normal(size=(20, 3)) * 2e-3
    r = rng.uniform(4e-4, 1.5e-3, 20)
    old = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = union_mass_properties(c, r, RHO)
        numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        two = union_mass_properties(c, r, RHO)
    finally:
        numba.set_num_threads(old)
    assert one.volume == two.volume
    assert one.inertia_tensor.tobytes() == two.inertia_tensor.tobytes()
