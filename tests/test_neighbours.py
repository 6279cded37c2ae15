"""Cell list + Verlet list against the O(N^2) twin (tests/naive_neighbours.py) on random
packings of spheres and of clumps, with and without a periodic z axis; determinism across runs
and thread counts; the skin/2 rebuild criterion (across a periodic boundary too); history
remapping and the per-body contact index against plain loops.
"""
import numba
import numpy as np
import pytest

from dem_core import neighbours as nbm
from dem_core import rigid_body as rb
from dem_core.shapes import WedgeShape, fit_template
from dem_core.state import RigidTemplate, build_state
from naive_neighbours import naive_pair_owners, naive_pairs, naive_remap
from seedcal.errors import InputError


def _random_packing(rng, nb, template, box):
    q = rng.normal(size=(nb, 4))
    q /= np.linalg.norm(q, axis=1)[:, None]
    pos = rng.uniform(0.0, box, size=(nb, 3))
    return build_state(template, pos, q)


def _clump(rng, k):
    local = rng.normal(size=(k, 3)) * np.array([4e-3, 1.5e-3, 0.8e-3])
    radius = rng.uniform(4e-4, 1.6e-3, k)
    return RigidTemplate(local - local.mean(0), radius, 1e-4, np.array([1e-9, 3e-9, 4e-9]))


def _polydisperse_spheres(rng, nb, box):
    radius = rng.uniform(0.5e-3, 2e-3, nb)
    tpls = [RigidTemplate.sphere(r, 489.0) for r in radius]
    return build_state(tpls, rng.uniform(0, box, (nb, 3)), body_template=np.arange(nb))


@pytest.mark.parametrize("case", ["spheres", "clump8", "clump32", "sparse", "seed32"])
def test_cell_list_matches_naive_search(case):
    rng = np.random.default_rng({"spheres": 1, "clump8": 2, "clump32": 3, "sparse": 4,
                                 "seed32": 5}[case])
    if case == "seed32":  # the production template, 40 seeds in a 30 mm box
        tpl = fit_template(WedgeShape.from_measurements(), 32).template
        state = _random_packing(rng, 40, tpl, 0.03)
    elif case == "spheres":
        state = _polydisperse_spheres(rng, 600, 0.03)
    elif case == "sparse":  # a few bodies far apart: the grid cap enlarges the cells
        state = _random_packing(rng, 40, _clump(rng, 8), 1.0)
        state.body_pos[:3] = [[0, 0, 0], [0.004, 0, 0], [0.0, 0.006, 0.001]]
        rb.sphere_positions(state)
    else:
        k = int(case[5:])
        state = _random_packing(rng, 1200 // k, _clump(rng, k), 0.03)
    for skin in (0.0, 2e-4, 1e-3):
        nl = nbm.build_neighbour_list(state, skin)
        ref = naive_pairs(state.sphere_pos, state.sphere_radius, state.sphere_body, skin)
        assert ref.shape[0] > 0
        np.testing.assert_array_equal(nl.pairs, ref)
        by_spheres = nbm.build_neighbour_list(state, skin, method="spheres")
        np.testing.assert_array_equal(by_spheres.pairs, ref)
        np.testing.assert_array_equal(by_spheres.sphere_first, nl.sphere_first)
        # sphere_first is the CSR of the first member
        counts = np.bincount(ref[:, 0], minlength=state.n_spheres)
        np.testing.assert_array_equal(np.diff(nl.sphere_first), counts)


@pytest.mark.parametrize("period", [0.0, 0.03])
def test_a_sphere_with_more_partners_than_its_scratch_row(period):
    """The sphere-level search keeps SPHERE_SCRATCH partners per sphere in its one scan; a big
    sphere (index 0, so every neighbour is a partner j > i) touching many small ones is scanned
    again when the list is filled: same list as the naive search."""
    rng = np.random.default_rng(11)
    n_small = 300
    d = rng.normal(size=(n_small, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    centre = np.array([0.02, 0.02, 0.012])
    pos = np.vstack([centre, centre + d * rng.uniform(5.2e-3, 6.5e-3, (n_small, 1))])
    radius = np.concatenate([[5e-3], np.full(n_small, 5e-4)])
    tpls = [RigidTemplate.sphere(r, 489.0) for r in radius]
    state = build_state(tpls, pos, body_template=np.arange(n_small + 1))
    nl = nbm.build_neighbour_list(state, 2e-4, method="spheres", period=period)
    ref = naive_pairs(state.sphere_pos, state.sphere_radius, state.sphere_body, 2e-4, period=period)
    assert np.diff(nl.sphere_first).max() > nbm.SPHERE_SCRATCH   # the overflow path ran
    np.testing.assert_array_equal(nl.pairs, ref)
    np.testing.assert_array_equal(nl.pairs, nbm.build_neighbour_list(state, 2e-4, period=period).pairs)


@pytest.mark.parametrize("case,period", [
    ("spheres", 0.012),    # one-sphere bodies, many cells along z
    ("clump8", 0.02),      # clumps about 10 mm long: one or two body cells along z
    ("clump8", 0.009),     # period shorter than a clump: a body reaches a sphere via two images
    ("seed32", 0.021),     # the production seed (20 mm long) in a slice as long as itself
])
def test_periodic_cell_list_matches_naive_minimum_image_search(case, period):
    # positions spread over -0.3..1.3 periods (unwrapped): the search takes z modulo the period
    rng = np.random.default_rng({"spheres": 21, "clump8": 22, "seed32": 23}[case])
    if case == "spheres":
        state = _polydisperse_spheres(rng, 400, 0.03)
    elif case == "seed32":
        state = _random_packing(rng, 40, fit_template(WedgeShape.from_measurements(), 32).template, 0.03)
    else:
        state = _random_packing(rng, 60, _clump(rng, 8), 0.03)
    state.body_pos[:, 2] = rng.uniform(-0.3 * period, 1.3 * period, state.n_bodies)
    rb.sphere_positions(state)
    for skin in (0.0, 3e-4):
        ref = naive_pairs(state.sphere_pos, state.sphere_radius, state.sphere_body, skin, period)
        plain = naive_pairs(state.sphere_pos, state.sphere_radius, state.sphere_body, skin)
        assert ref.shape[0] > plain.shape[0] + 10   # many pairs meet across the boundary
        for method in ("bodies", "spheres"):
            nl = nbm.build_neighbour_list(state, skin, method, period=period)
            np.testing.assert_array_equal(nl.pairs, ref)
            np.testing.assert_array_equal(np.diff(nl.sphere_first),
                                          np.bincount(ref[:, 0], minlength=state.n_spheres))
        # shifting every body by whole periods changes no pair
        moved = state.copy()
        moved.body_pos[:, 2] += period * rng.integers(-2, 3, state.n_bodies)
        rb.sphere_positions(moved)
        np.testing.assert_array_equal(nbm.build_neighbour_list(moved, skin, period=period).pairs, ref)
    # the non-periodic path is untouched by the new argument
    np.testing.assert_array_equal(nbm.build_neighbour_list(state, 3e-4).pairs, plain)
    # the same bits with two threads (each body writes only its own slice)
    old = numba.get_num_threads()
    try:
        numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        two = nbm.build_neighbour_list(state, 3e-4, "bodies", period=period)
    finally:
        numba.set_num_threads(old)
    assert two.pairs.tobytes() == ref.tobytes()


def test_periodic_rebuild_criterion_uses_the_unwrapped_displacement():
    rng = np.random.default_rng(24)
    L, skin = 0.02, 4e-4
    state = _random_packing(rng, 80, _clump(rng, 4), 0.03)
    state.body_pos[:, 2] = rng.uniform(0, L, 80)
    rb.sphere_positions(state)
    nl = nbm.build_neighbour_list(state, skin, period=L)
    moved = state.sphere_pos.copy()
    # a sphere wrapped by one period has not moved: no rebuild ...
    moved[5, 2] += L
    moved[9, 2] -= L
    assert not nl.needs_rebuild(moved)
    # ... one that crossed the boundary by 0.49 skin (and was wrapped) has moved 0.49 skin
    moved[5, 2] = state.sphere_pos[5, 2] - L + 0.49 * skin
    assert not nl.needs_rebuild(moved)
    moved[5, 2] += 0.02 * skin
    assert nl.needs_rebuild(moved)
    # the same positions without the period: every wrapped sphere counts as a jump
    assert nbm.build_neighbour_list(state, skin).needs_rebuild(state.sphere_pos + [0, 0, L])


def test_period_too_short_for_the_pair_reach_is_refused():
    rng = np.random.default_rng(25)
    state = _polydisperse_spheres(rng, 20, 0.01)     # radii up to 2 mm
    rmax = state.sphere_radius.max()
    with pytest.raises(InputError, match=r"period: a period of .* must exceed 2 \(2 r_max \+ skin\)"):
        nbm.build_neighbour_list(state, 1e-4, period=2 * (2 * rmax + 1e-4))
    nbm.build_neighbour_list(state, 1e-4, period=2 * (2 * rmax + 1e-4) * 1.001)
    for bad in (-0.1, np.nan, "long", True):
        with pytest.raises(InputError, match="period"):
            nbm.build_neighbour_list(state, 1e-4, period=bad)


def test_output_is_bitwise_identical_across_runs_and_thread_counts():
    rng = np.random.default_rng(7)
    state = _random_packing(rng, 300, _clump(rng, 8), 0.035)
    old = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = nbm.build_neighbour_list(state, 3e-4)
        one_s = nbm.build_neighbour_list(state, 3e-4, method="spheres")
        numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        two = nbm.build_neighbour_list(state, 3e-4)
        two_s = nbm.build_neighbour_list(state, 3e-4, method="spheres")
        again = nbm.build_neighbour_list(state, 3e-4)
    finally:
        numba.set_num_threads(old)
    for a, b in ((one, two), (two, again), (one_s, two_s), (one, one_s)):
        assert a.pairs.tobytes() == b.pairs.tobytes()


@pytest.mark.parametrize("owners", [1, 2, 3, 5])
def test_pair_owners_match_plain_loop(owners):
    rng = np.random.default_rng(8)
    state = _random_packing(rng, 100, _clump(rng, 8), 0.025)
    nl = nbm.build_neighbour_list(state, 0.0)
    po = nbm.pair_owners(nl.pairs, state.sphere_body, state.n_bodies, owners)
    assert po.n_owners == owners and nl.pairs.shape[0] > 50
    ref = naive_pair_owners(nl.pairs, state.sphere_body, state.n_bodies, po.bodies)
    assert po.first.tolist() == ref["first"]
    assert po.cross.tolist() == ref["cross"]
    assert po.cross_first.tolist() == ref["cross_first"]
    got = [[int(po.cross[c]) for c in po.cross_body[po.cross_body_first[b]:po.cross_body_first[b + 1]]]
           for b in range(state.n_bodies)]
    assert got == ref["cross_of_body"]
    # the owners' bodies cover all bodies in order, in shares of the work (pair sides plus
    # spheres) within one body's work of the even share
    assert po.bodies[0] == 0 and po.bodies[-1] == state.n_bodies and np.all(np.diff(po.bodies) >= 0)
    work = (np.bincount(state.sphere_body[nl.pairs.ravel()], minlength=state.n_bodies)
            + np.bincount(state.sphere_body, minlength=state.n_bodies))
    share = np.add.reduceat(work, po.bodies[:-1]) if owners > 1 else [work.sum()]
    assert max(abs(s - work.sum() / owners) for s in share) <= work.max() + 1
    assert (len(po.cross) > 0) == (owners > 1)
    # without any pair (a fill's rain) the bodies are still shared, by their spheres
    none = nbm.pair_owners(np.zeros((0, 2), dtype=np.int32), state.sphere_body, state.n_bodies, owners)
    spheres = np.add.reduceat(np.bincount(state.sphere_body, minlength=state.n_bodies), none.bodies[:-1])
    assert max(abs(s - state.n_spheres / owners) for s in spheres) <= 8 + 1


def test_pair_owners_refuse_bad_input():
    pairs = np.array([[0, 1]], dtype=np.int32)
    with pytest.raises(InputError, match="n_owners"):
        nbm.pair_owners(pairs, np.array([0, 1], dtype=np.int32), 2, 0)
    with pytest.raises(InputError, match="ordered by body"):
        nbm.pair_owners(pairs, np.array([1, 0], dtype=np.int32), 2, 2)
    with pytest.raises(InputError, match="out of range"):
        nbm.pair_owners(np.array([[0, 5]], dtype=np.int32), np.array([0, 1], dtype=np.int32), 2, 1)


def test_space_order_walks_the_cells_x_fastest_then_y_then_z():
    rng = np.random.default_rng(9)
    state = _random_packing(rng, 120, _clump(rng, 4), 0.03)
    order = nbm.space_order(state, cell=0.006)
    assert np.array_equal(np.sort(order), np.arange(state.n_bodies))
    c = np.floor((state.body_pos - state.body_pos.min(axis=0)) / 0.006).astype(int)[order]
    key = (c[:, 2] * 1000 + c[:, 1]) * 1000 + c[:, 0]
    assert np.all(np.diff(key) >= 0) and len(np.unique(c[:, 2])) > 2
    # ties keep their order: within a cell, ascending body index
    same = np.diff(key) == 0
    assert same.any() and np.all(np.diff(order)[same] > 0)
    with pytest.raises(InputError, match="cell"):
        nbm.space_order(state, cell=0.0)


def test_rebuild_criterion_is_half_skin_and_list_stays_complete():
    rng = np.random.default_rng(9)
    state = _random_packing(rng, 150, _clump(rng, 8), 0.03)
    skin = 4e-4
    nl = nbm.build_neighbour_list(state, skin)
    assert not nl.needs_rebuild(state.sphere_pos)
    moved = state.sphere_pos.copy()
    moved[17, 0] += 0.49 * skin
    assert not nl.needs_rebuild(moved)
    moved[17, 0] += 0.02 * skin
    assert nl.needs_rebuild(moved)
    # Random motion (translation + rotation) until just before the criterion fires: every
    # pair now touching (skin 0) must already be in the old list.
    state.body_vel[:] = rng.normal(size=state.body_vel.shape) * 0.05
    state.body_angvel[:] = rng.normal(size=state.body_angvel.shape) * 20.0
    old_keys = set(map(tuple, nl.pairs.tolist()))
    steps = 0
    while True:
        trial = state.copy()
        rb.drift(trial, 1e-4)
        if nl.needs_rebuild(trial.sphere_pos):
            break
        rb.drift(state, 1e-4)
        steps += 1
    assert steps > 3
    touching = naive_pairs(state.sphere_pos, state.sphere_radius, state.sphere_body, 0.0)
    assert set(map(tuple, touching.tolist())) <= old_keys


def test_history_remap_matches_dict_twin():
    rng = np.random.default_rng(10)
    state = _random_packing(rng, 120, _clump(rng, 8), 0.03)
    old = nbm.build_neighbour_list(state, 2e-4)
    hist = rng.normal(size=(old.n_pairs, 3))
    state.body_pos[:] += rng.normal(size=state.body_pos.shape) * 5e-4
    rb.sphere_positions(state)
    new = nbm.build_neighbour_list(state, 2e-4)
    got = nbm.remap_history(old.pairs, hist, new.pairs)
    np.testing.assert_array_equal(got, naive_remap(old.pairs, hist, new.pairs))
    kept = int(np.count_nonzero(np.any(got != 0, axis=1)))
    assert 0 < kept < new.n_pairs  # both carried and new keys occur in this case


def test_bad_input_is_named():
    rng = np.random.default_rng(11)
    state = _random_packing(rng, 10, _clump(rng, 4), 0.01)
    with pytest.raises(InputError, match="skin"):
        nbm.build_neighbour_list(state, -1e-3)
    with pytest.raises(InputError, match="method"):
        nbm.build_neighbour_list(state, 1e-3, method="octree")
    state.sphere_pos[5, 2] = np.nan
    with pytest.raises(InputError, match=f"body {state.sphere_body[5]}: sphere 5"):
        nbm.build_neighbour_list(state, 1e-3)
    with pytest.raises(InputError, match="sorted"):
        nbm.remap_history(np.array([[2, 3], [1, 5]]), np.zeros((2, 3)), np.zeros((0, 2), int))
