"""The force loop and the engine: against a naive twin, closed-form dynamics, and bad input."""
import math
from types import SimpleNamespace

import numpy as np
import pytest

from dem_core import forces as FL
from dem_core import neighbours
from dem_core import walls as W
from dem_core.state import RigidTemplate, build_state
from seedcal.errors import InputError

import naive_contact as NC


def _quat_matrix(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _interactions(nmat, rng):
    """Random symmetric (nmat, nmat) parameter tables (values of the order of the study's)."""
    def sym(lo, hi):
        a = rng.uniform(lo, hi, (nmat, nmat))
        return np.ascontiguousarray((a + a.T) / 2)
    return SimpleNamespace(E_eff=sym(5e6, 5e7), G_eff=sym(2e6, 2e7), beta=-sym(0.2, 0.4),
                           static_friction=sym(0.2, 0.6), rolling_friction=sym(0.005, 0.05))


def _random_clumps(rng, nb, box):
    templates = []
    for k in range(3):
        ns = (1, 4, 9)[k]
        local = rng.normal(0, 1.2e-3, (ns, 3)) if ns > 1 else np.zeros((1, 3))
        local -= local.mean(axis=0) if ns > 1 else 0
        rad = rng.uniform(0.6e-3, 1.4e-3, ns)
        templates.append(RigidTemplate(local, rad, 1e-5 * (k + 1), np.array([1e-10, 2e-10, 2.5e-10]) * (k + 1)))
    q = rng.normal(size=(nb, 4))
    q /= np.linalg.norm(q, axis=1)[:, None]
    return build_state(templates, rng.uniform(0, box, (nb, 3)), quaternions=q,
                       velocities=rng.normal(0, 0.3, (nb, 3)),
                       angular_velocities=rng.normal(0, 30, (nb, 3)),
                       body_template=rng.integers(0, 3, nb), materials=rng.integers(0, 2, nb))


def _all_pairs(state):
    """O(N^2) list of sphere pairs of different bodies (i < j), lexicographic."""
    sb = state.sphere_body
    i, j = np.triu_indices(state.n_spheres, 1)
    keep = sb[i] != sb[j]
    return np.ascontiguousarray(np.stack([i[keep], j[keep]], 1), dtype=np.int32)


def _naive_forces(state, pairs, hist, walls, wall_hist, inter, dt, g, period=0.0, mode=2, wall_rolling="own"):
    """Slow, obviously correct twin of forces._forces: loops with numpy vectors, EDEM standard
    rolling friction written from its formula T_i = -mu_r |F_n| R_i w_i/|w_i|. With a period L
    along z, sphere j and its body are replaced by the image (k L e_z, k = -2..2) nearest to
    sphere i, and the pair is then computed as an ordinary one. With ``wall_rolling="relative"``
    a wall's rolling torque opposes w_b - w_wall instead of w_b."""
    nb = state.n_bodies
    F = np.zeros((nb, 3))
    T = np.zeros((nb, 3))
    X, V, Wb = state.body_pos, state.body_vel, state.body_angvel
    hist = hist.copy()
    wall_hist = wall_hist.copy()

    def rolling(mu, fn, c, b, w_wall=None):
        w = Wb[b] if w_wall is None else Wb[b] - w_wall
        if np.linalg.norm(w) == 0:
            return np.zeros(3)
        return -mu * abs(fn) * np.linalg.norm(c - X[b]) * w / np.linalg.norm(w)

    for k, (i, j) in enumerate(pairs):
        bi, bj = state.sphere_body[i], state.sphere_body[j]
        xi, xj = state.sphere_pos[i], state.sphere_pos[j]
        Xj = X[bj]
        if period:
            images = [np.array([0.0, 0.0, k * period]) for k in range(-2, 3)]
            shift = min(images, key=lambda s: np.linalg.norm(xi - xj - s))
            xj, Xj = xj + shift, Xj + shift
        ri, rj = state.sphere_radius[i], state.sphere_radius[j]
        delta = ri + rj - np.linalg.norm(xi - xj)
        if delta <= 0:
            hist[k] = 0
            continue
        n = (xi - xj) / np.linalg.norm(xi - xj)
        c = xi - (ri - delta / 2) * n
        vrel = (V[bi] + np.cross(Wb[bi], c - X[bi])) - (V[bj] + np.cross(Wb[bj], c - Xj))
        mi, mj = state.body_material[bi], state.body_material[bj]
        mstar = 1 / (1 / state.body_mass[bi] + 1 / state.body_mass[bj])
        f, hist[k], fn, fel, _ = NC.hertz_mindlin(delta, n, vrel, hist[k], dt, inter.E_eff[mi, mj],
                                                  inter.G_eff[mi, mj], ri * rj / (ri + rj), mstar,
                                                  inter.beta[mi, mj], inter.static_friction[mi, mj],
                                                  False, mode)
        F[bi] += f
        F[bj] -= f
        T[bi] += np.cross(c - X[bi], f) + rolling(inter.rolling_friction[mi, mj], fn, c, bi)
        T[bj] += np.cross(c - Xj, -f) + rolling(inter.rolling_friction[mi, mj], fn, c - Xj + X[bj], bj)
    geo = W.contact(walls, state.sphere_pos, state.sphere_radius)
    for s in range(state.n_spheres):
        b = state.sphere_body[s]
        for w in range(walls.n):
            delta = geo["overlap"][s, w]
            if delta <= 0:
                wall_hist[s, w] = 0
                continue
            n, c, vw = geo["normal"][s, w], geo["point"][s, w], geo["wall_velocity"][s, w]
            vrel = V[b] + np.cross(Wb[b], c - X[b]) - vw
            mb, mw = state.body_material[b], walls.material[w]
            f, wall_hist[s, w], fn, _, _ = NC.hertz_mindlin(
                delta, n, vrel, wall_hist[s, w], dt, inter.E_eff[mb, mw], inter.G_eff[mb, mw],
                state.sphere_radius[s], state.body_mass[b], inter.beta[mb, mw],
                inter.static_friction[mb, mw], False, mode)
            F[b] += f
            w_wall = walls.omega[w] if wall_rolling == "relative" else None
            T[b] += np.cross(c - X[b], f) + rolling(inter.rolling_friction[mb, mw], fn, c, b, w_wall)
    F += state.body_mass[:, None] * np.asarray(g)
    return F, T, hist, wall_hist


def _twin_case():
    """40 random clumps of three templates against a moving plane and a spinning cylinder, with a
    non-zero history for every pair and wall contact (the spring and Coulomb paths both run)."""
    rng = np.random.default_rng(11)
    state = _random_clumps(rng, 40, 0.012)
    pairs = _all_pairs(state)
    inter = _interactions(3, rng)
    walls = W.wall_arrays([W.plane((0, 0, 0.002), (0, 0, 1), "ABS", velocity=(0.1, 0, 0)),
                           W.cylinder((0.006, 0.006, 0), (0, 0, 1), 0.0075, "ABS", omega_about_axis=3.0)],
                          {"ABS": 2})
    hist = np.ascontiguousarray(rng.normal(0, 2e-5, (pairs.shape[0], 3)))
    whist = np.ascontiguousarray(rng.normal(0, 2e-5, (state.n_spheres, walls.n, 3)))
    return state, pairs, hist, walls, whist, inter, 2e-6, (0.0, -3.0, -9.81)


def test_force_loop_matches_naive_twin():
    state, pairs, hist, walls, whist, inter, dt, g = _twin_case()
    F_ref, T_ref, h_ref, wh_ref = _naive_forces(state, pairs, hist, walls, whist, inter, dt, g)
    F, T, contacts, pair_overlap = FL.compute_forces(state, pairs, hist, walls, whist, inter, dt, g)
    n_pair_contacts = int(np.count_nonzero(pair_overlap > 0))
    assert n_pair_contacts > 20 and np.count_nonzero(W.contact(walls, state.sphere_pos, state.sphere_radius)["overlap"]) > 10
    scale_f = np.abs(F_ref).max()
    scale_t = np.abs(T_ref).max()
    np.testing.assert_allclose(F, F_ref, rtol=0, atol=1e-11 * scale_f)
    np.testing.assert_allclose(T, T_ref, rtol=0, atol=1e-11 * scale_t)
    np.testing.assert_allclose(hist, h_ref, rtol=0, atol=1e-18)
    np.testing.assert_allclose(whist, wh_ref, rtol=0, atol=1e-18)


def _clumps_in_a_turning_cylinder(rng, n, period=0.0):
    """n random clumps in a turning cylinder, spread over -0.3..1.3 periods in z when `period`
    > 0, with every pair listed and a random spring on every pair and wall contact:
    (state, pairs, interactions, walls, pair history, wall history)."""
    from dem_core.rigid_body import sphere_positions
    state = _random_clumps(rng, n, 0.012)
    if period:
        state.body_pos[:, 2] = rng.uniform(-0.3 * period, 1.3 * period, n)
        sphere_positions(state)
    pairs = _all_pairs(state)
    inter = _interactions(3, rng)
    walls = W.wall_arrays([W.cylinder((0.006, 0.006, 0), (0, 0, 1), 0.0075, "ABS", omega_about_axis=3.0)],
                          {"ABS": 2})
    hist = np.ascontiguousarray(rng.normal(0, 2e-5, (pairs.shape[0], 3)))
    whist = np.ascontiguousarray(rng.normal(0, 2e-5, (state.n_spheres, walls.n, 3)))
    return state, pairs, inter, walls, hist, whist


def test_force_loop_matches_naive_twin_with_a_periodic_axis():
    # the same random clumps in a box whose z is periodic (period 12 mm, positions spread over
    # -0.3..1.3 periods, so many pairs meet across the boundary): the kernel against the twin
    # that picks the nearest image explicitly; and every pair the kernel loads is one the
    # non-periodic kernel does not see, or sees with the same force
    L = 0.012
    state, pairs, inter, walls, hist, whist = _clumps_in_a_turning_cylinder(np.random.default_rng(12), 40, L)
    dt, g = 2e-6, (0.0, -3.0, -9.81)
    F_ref, T_ref, h_ref, wh_ref = _naive_forces(state, pairs, hist, walls, whist, inter, dt, g, period=L)
    F0, _, _, overlap0 = FL.compute_forces(state, pairs, hist.copy(), walls, whist.copy(), inter, dt, g)
    F, T, contacts, pair_overlap = FL.compute_forces(state, pairs, hist, walls, whist, inter, dt, g, period=L)
    across = (pair_overlap > 0) & (overlap0 == 0)
    assert np.count_nonzero(pair_overlap > 0) > 20 and np.count_nonzero(across) > 5
    np.testing.assert_allclose(F, F_ref, rtol=0, atol=1e-11 * np.abs(F_ref).max())
    np.testing.assert_allclose(T, T_ref, rtol=0, atol=1e-11 * np.abs(T_ref).max())
    np.testing.assert_allclose(hist, h_ref, rtol=0, atol=1e-18)
    np.testing.assert_allclose(whist, wh_ref, rtol=0, atol=1e-18)
    assert not np.allclose(F, F0)   # the boundary matters in this case


@pytest.mark.parametrize("period", [0.0, 0.012])
def test_force_loop_gives_the_same_bits_for_any_split_between_threads(period):
    # the pair stage split between 2, 3 and 7 owners (more owners than threads is allowed: each
    # is one prange iteration) against one owner, the plain loop in pair order: every body must
    # get the same force, torque, contact count and overlap to the bit, as must the histories
    state, pairs, inter, walls, hist0, whist0 = _clumps_in_a_turning_cylinder(np.random.default_rng(13), 60, period)
    out = []
    for owners in (1, 2, 3, 7):
        index = neighbours.pair_owners(pairs, state.sphere_body, state.n_bodies, owners)
        assert (index.cross.shape[0] > 10) == (owners > 1)
        hist, whist = hist0.copy(), whist0.copy()
        F, T, contacts, overlap = FL.compute_forces(state, pairs, hist, walls, whist, inter, 2e-6,
                                                    pair_index=index, period=period)
        out.append((F, T, contacts, overlap, hist, whist))
    assert np.count_nonzero(out[0][3] > 0) > 20
    for other in out[1:]:
        for a, b in zip(out[0], other):
            assert a.tobytes() == b.tobytes()


def test_pair_constants_of_two_spheres_in_two_bodies():
    # spheres of 1 and 3 mm in bodies of 0.02 and 0.06 g: R* = 1*3/4 mm, m* = 0.02*0.06/0.08 g
    tpl = [RigidTemplate(np.zeros((1, 3)), np.array([1e-3]), 2e-5, np.full(3, 1e-11)),
           RigidTemplate(np.zeros((1, 3)), np.array([3e-3]), 6e-5, np.full(3, 1e-10))]
    st = build_state(tpl, np.array([[0.0, 0, 0], [0.0, 0, 3.9e-3]]), body_template=[0, 1], materials=0)
    const = FL.pair_constants(np.array([[0, 1]], dtype=np.int32), st.sphere_body, st.sphere_radius,
                              st.body_mass)
    assert const.shape == (1, FL.PAIR_CONSTANT_COLUMNS)
    np.testing.assert_allclose(const[0], [0.75e-3, 1.5e-5, 1e3], rtol=1e-15)


def test_force_loop_newton_third_law_without_walls_and_gravity():
    # internal forces only: total force is zero and total torque about the origin is the sum of
    # the rolling torques (EDEM standard is not equal and opposite); with mu_r = 0 it is zero
    rng = np.random.default_rng(5)
    state = _random_clumps(rng, 60, 0.01)
    pairs = _all_pairs(state)
    inter = _interactions(2, rng)
    inter.rolling_friction[:] = 0.0
    walls = W.wall_arrays([], {})
    hist = np.zeros((pairs.shape[0], 3))
    F, T, _, pair_overlap = FL.compute_forces(state, pairs, hist, walls, np.zeros((state.n_spheres, 0, 3)),
                                          inter, 1e-6, (0, 0, 0))
    assert np.count_nonzero(pair_overlap) > 20
    np.testing.assert_allclose(F.sum(0), 0, atol=1e-12 * np.abs(F).max())
    L = (np.cross(state.body_pos, F) + T).sum(0)
    np.testing.assert_allclose(L, 0, atol=1e-12 * np.abs(T).max() + 1e-12 * np.abs(np.cross(state.body_pos, F)).max())


# ---------------------------------------------------------------- the full engine
from dem_core.engine import Engine, EngineConfig, SimulationError  # noqa: E402
from dem_core.materials import InteractionTable  # noqa: E402

TABLE = InteractionTable.default()  # the study's materials and pairs, from data/
G = 9.81


def _sphere_on_plate(r=2e-3, v0=1.0, gap=1e-5, wall="304", **cfg):
    from dem_core.state import RigidTemplate
    tpl = RigidTemplate.sphere(r, TABLE.material("seed").density)
    st = build_state(tpl, [[0, 0, r + gap]], velocities=[[0, 0, -v0]], materials=TABLE.index("seed"))
    return Engine(st, TABLE, [W.plane((0, 0, 0), (0, 0, 1), wall)], EngineConfig(**cfg))


@pytest.mark.parametrize("wall", ["304", "Q235", "ABS"])
def test_sphere_on_plate_recovers_the_laws_restitution(wall):
    # unclipped Hertz-Mindlin against an immovable wall (m* = m): the law returns the input e
    # exactly (EDEM help, Hertz-Mindlin (no slip); DESIGN.md); gravity off, 1 m/s impact.
    e_in = TABLE.pair("seed", wall).restitution
    results = []
    for f in (1.0, 0.5):
        eng = _sphere_on_plate(wall=wall, gravity_m_s2=(0, 0, 0))
        if f != 1.0:
            eng = _sphere_on_plate(wall=wall, gravity_m_s2=(0, 0, 0), dt_s=eng.dt_s * f)
        eng.run(int(round(3 * eng.time_step.hertz_s / eng.dt_s)))
        assert eng.contacts[0] == 0  # separated
        results.append(eng.state.body_vel[0, 2] / 1.0)
    # the Verlet step's damping sees half-step velocities: a first-order error of ~0.5 % at
    # the default step (50 steps per Hertz contact), halving with dt
    assert results[0] == pytest.approx(e_in, rel=0.01)
    assert results[1] == pytest.approx(e_in, rel=0.01)
    assert abs(results[0] - results[1]) < 0.01 * e_in


def test_unstable_time_step_is_refused_at_start():
    eng = _sphere_on_plate()
    with pytest.raises(InputError, match="unstable.*Rayleigh"):
        _sphere_on_plate(dt_s=1.5 * eng.time_step.rayleigh_s)
    with pytest.raises(InputError, match="steps per Hertz contact"):
        _sphere_on_plate(dt_s=eng.time_step.hertz_s / 5, impact_speed_m_s=2.5)


def test_nan_during_a_run_names_the_step_time_and_body():
    eng = _sphere_on_plate(check_every=50)

    def poison(e):
        if e.step == 100:
            e.state.body_vel[0, 0] = np.nan
    with pytest.raises(SimulationError, match=r"at step 150 \(t = .* s\): body 0 (vel|pos)"):
        eng.run(1000, observers=[(10, poison)])


def test_unknown_wall_material_and_undefined_pair():
    with pytest.raises(InputError, match="unknown material 'steel'"):
        _sphere_on_plate(wall="steel")
    from dem_core.materials import Material
    table = TABLE.with_material("glass", Material(name="glass", poisson_ratio=0.2, density=2500.0,
                                                  shear_modulus=2e10))
    from dem_core.state import RigidTemplate
    st = build_state(RigidTemplate.sphere(1e-3, 489.0), [[0, 0, 1e-3]], materials=0)
    with pytest.raises(InputError, match="no contact properties for pair seed-glass"):
        Engine(st, table, [W.plane((0, 0, 0), (0, 0, 1), "glass")])


def _block(table, tilt_deg, n=3, r=1.5e-3):
    """A flat n x n raft of touching spheres (one rigid body) resting on the plate z = 0, under
    gravity tilted by tilt_deg about y (equivalent to a plate tilted by that angle)."""
    from dem_core.mass_properties import rigid_template
    xs = (np.arange(n) - (n - 1) / 2) * 2 * r
    local = np.array([[x, y, 0.0] for x in xs for y in xs])
    tpl = rigid_template(local, np.full(n * n, r), table.material("seed").density)
    t = math.radians(tilt_deg)
    # the raft starts resting at its static overlap (no drop): overlap per sphere from Hertz
    arr = table.arrays()
    i, j = table.index("seed"), table.index("304")
    fn = tpl.mass * G * math.cos(t) / (n * n)
    delta = (3 * fn / (4 * arr.E_eff[i, j] * math.sqrt(r))) ** (2 / 3)
    st = build_state(tpl, [[0, 0, r - delta]], materials=i)
    return st, (G * math.sin(t), 0.0, -G * math.cos(t))


@pytest.mark.parametrize("below", [True, False])
def test_block_on_incline_sticks_below_atan_mu_and_slides_above(below):
    # closed form (Coulomb block on an incline): at rest for tan t < mu_s; above, the block
    # slides with a = g (sin t - mu_s cos t). mu_s = seed-304 static friction (Table 5: 0.32).
    # Rolling friction off: it does not act on a sliding, non-rotating raft anyway.
    table = TABLE.with_pair("seed", "304", rolling_friction=0.0).scale_shear_modulus(value=1e6)
    mu = table.pair("seed", "304").static_friction
    crit = math.degrees(math.atan(mu))
    tilt = crit - 3 if below else crit + 5
    st, g = _block(table, tilt)
    eng = Engine(st, table, [W.plane((0, 0, 0), (0, 0, 1), "304")], EngineConfig(gravity_m_s2=g))
    settle = int(0.02 / eng.dt_s)
    eng.run(settle)
    x0, v0, t0 = st.body_pos[0, 0], st.body_vel[0, 0], eng.time_s
    eng.run(int(0.05 / eng.dt_s))
    T = eng.time_s - t0
    if below:
        # stuck: creep of the tangential springs only, well below a micrometre
        assert abs(st.body_pos[0, 0] - x0) < 1e-6
        assert abs(st.body_vel[0, 0]) < 1e-4
    else:
        a = 2 * (st.body_pos[0, 0] - x0 - v0 * T) / T ** 2
        t = math.radians(tilt)
        a_ref = G * (math.sin(t) - mu * math.cos(t))   # 0.8977 m/s^2 at 22.74 deg
        assert a == pytest.approx(a_ref, rel=0.02)
        assert (st.body_vel[0, 0] - v0) / T == pytest.approx(a_ref, rel=0.02)


def _clump_grid(rng):
    """A 4 x 4 x 3 grid of 2-sphere clumps (spheres of r = 1 mm) just above z = 0, jittered:
    (template, centres (48, 3) [m], r)."""
    from dem_core.mass_properties import rigid_template
    r = 1e-3
    tpl = rigid_template(np.array([[-0.6 * r, 0, 0], [0.6 * r, 0, 0]]), np.array([r, r]), 489.0)
    grid = np.array([[x, y, z] for x in range(4) for y in range(4) for z in range(3)], float)
    return tpl, grid * 3.3 * r + rng.uniform(-0.04 * r, 0.04 * r, grid.shape) + [0, 0, 1.7 * r], r


def test_renumbering_keeps_the_bodies_their_springs_and_their_forces():
    # a heap of 2-sphere clumps falling into a cup, renumbered by a random
    # permutation: every body array moves with its body, every contact keeps its spring (the
    # same displacement, reversed where the pair's spheres swap sides), and
    # the forces are the old ones to round-off (only the order of the sums changed)
    rng = np.random.default_rng(4)
    tpl, pos, r = _clump_grid(rng)
    vel = rng.normal(0, 0.05, pos.shape) + [0, 0, -0.3]
    st = build_state(tpl, pos, velocities=vel, materials=0)
    cup = [W.plane((0, 0, 0), (0, 0, 1), "304"), W.cylinder((0.005, 0.005, 0), (0, 0, 1), 0.0085, "304")]
    # (the LIGGGHTS law leaves more springs loaded in this heap at the end; renumbering does not
    # depend on the law)
    eng = Engine(st, TABLE.scale_shear_modulus(value=1e6), cup,
                 EngineConfig(threads=1, dt_s=2e-6, tangential_limit="liggghts_truncate_spring"))
    eng.run(16000)
    # forces from these springs (a force call moves them on by a step: put them back after)
    hist, whist = eng.pair_history.copy(), eng.wall_history.copy()
    eng._compute_forces()
    force, torque = eng.force.copy(), eng.torque.copy()
    eng.pair_history[...], eng.wall_history[...] = hist, whist
    before = {k: v.copy() for k, v in st.arrays().items()}
    springs = {(int(i), int(j)): h.copy() for (i, j), h in zip(eng.pairs, eng.pair_history) if h.any()}
    assert len(springs) > 15 and np.count_nonzero(whist) > 10
    order = rng.permutation(st.n_bodies)
    eng.renumber(order)
    for name in ("body_pos", "body_vel", "body_quat", "body_angvel", "body_mass", "body_inertia"):
        assert np.array_equal(getattr(st, name), before[name][order])
    old_sphere = np.concatenate([np.arange(before["body_first"][b], before["body_first"][b + 1]) for b in order])
    for name in ("sphere_pos", "sphere_local", "sphere_radius"):
        assert np.array_equal(getattr(st, name), before[name][old_sphere])
    assert np.array_equal(st.sphere_body, np.repeat(np.arange(st.n_bodies), 2))
    assert np.array_equal(eng.wall_history, whist[old_sphere])
    kept = {}
    for (i, j), h in zip(eng.pairs, eng.pair_history):
        a, b = int(old_sphere[i]), int(old_sphere[j])
        if (min(a, b), max(a, b)) in springs:   # the spring of i against j: reversed if swapped
            kept[(min(a, b), max(a, b))] = h if a < b else -h
    assert kept.keys() == springs.keys()
    assert all(np.array_equal(kept[k], springs[k]) for k in springs)
    assert any(old_sphere[i] > old_sphere[j] for i, j in eng.pairs)   # some pairs swapped
    eng._compute_forces()
    scale = np.abs(force).max()
    np.testing.assert_allclose(eng.force, force[order], rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(eng.torque, torque[order], rtol=0, atol=1e-12 * np.abs(torque).max())
    with pytest.raises(InputError, match="permutation"):
        eng.renumber(np.zeros(st.n_bodies, dtype=int))


def test_results_identical_for_thread_counts_and_neighbour_skins():
    # a falling heap of 2-sphere clumps on a plate: 1 vs 2 threads, and a small skin (many
    # list rebuilds, histories carried by sorted keys) vs a large one must give the same bits:
    # each body sums its touching contacts in pair order, and non-touching pairs add nothing.
    rng = np.random.default_rng(3)
    tpl, pos, r = _clump_grid(rng)
    q = rng.normal(size=(len(pos), 4))
    q /= np.linalg.norm(q, axis=1)[:, None]
    table = TABLE.scale_shear_modulus(value=1e6)
    finals = []
    vel = rng.normal(0, 0.5, pos.shape) + [0, 0, -0.5]
    for threads, skin, search in ((1, 0.4 * r, "bodies"), (2, 0.4 * r, "bodies"),
                                  (1, 0.05 * r, "bodies"), (2, 1.5 * r, "spheres")):
        st = build_state(tpl, pos, quaternions=q, velocities=vel, materials=0)
        eng = Engine(st, table, [W.plane((0, 0, 0), (0, 0, 1), "304")],
                     EngineConfig(threads=threads, skin_m=skin, dt_s=2e-6, neighbour_method=search))
        seen = []
        # few steps: on a loaded machine every 2-thread parallel region waits for a core
        eng.run(1000, observers=[(20, lambda e: seen.append(int(e.contacts.sum())))])
        finals.append((st.body_pos.copy(), st.body_angvel.copy(), eng.rebuilds, sum(seen)))
        # the pair stage is split between the threads that ran, and only then are there
        # crossing pairs, each with its row in the buffer
        assert eng.pair_owners.n_owners == threads
        # each pair's R*, m* belong to the list now in use, after all those rebuilds
        assert np.array_equal(eng.pair_const, FL.pair_constants(eng.pairs, st.sphere_body,
                                                                st.sphere_radius, st.body_mass))
        assert eng.cross_out.shape[0] == eng.pair_owners.cross.shape[0]
        assert (eng.cross_out.shape[0] > 0) == (threads > 1)
    assert finals[0][3] > 200                 # many contacts happened, not a free fall
    assert finals[2][2] > finals[0][2] + 5    # the small skin rebuilt the list many more times
    for other in finals[1:]:
        assert np.array_equal(finals[0][0], other[0]) and np.array_equal(finals[0][1], other[1])
    with pytest.raises(InputError, match="neighbour_method"):
        EngineConfig(neighbour_method="cells")


def test_rolling_sphere_decelerates_at_the_closed_form_rate():
    # EDEM standard rolling friction (constant torque mu_r |F_n| L opposing w, L = distance from
    # the centre to the contact point = r - delta/2): a sphere rolling without slip on a plate
    # decelerates at a = mu_r g / (1 + I/(m L^2)) = mu_r g / 1.4 for a solid sphere
    # (m v' = F, I w' = -L F - mu_r N L, v = L w).
    from dem_core.state import RigidTemplate
    table = TABLE.with_pair("seed", "304", rolling_friction=0.05).scale_shear_modulus(value=1e6)
    r = 2e-3
    tpl = RigidTemplate.sphere(r, TABLE.material("seed").density)
    arr = table.arrays()
    i, j = table.index("seed"), table.index("304")
    delta = (3 * tpl.mass * G / (4 * arr.E_eff[i, j] * math.sqrt(r))) ** (2 / 3)  # static Hertz
    L = r - delta / 2
    v0 = 0.2
    st = build_state(tpl, [[0, 0, r - delta]], velocities=[[v0, 0, 0]],
                     angular_velocities=[[0, v0 / L, 0]], materials=i)
    eng = Engine(st, table, [W.plane((0, 0, 0), (0, 0, 1), "304")])
    ts, vs = [], []
    eng.run(int(0.1 / eng.dt_s), observers=[(50, lambda e: ts.append(e.time_s) or vs.append(e.state.body_vel[0, 0]))])
    a = -np.polyfit(ts, vs, 1)[0]
    a_ref = 0.05 * G / (1 + 0.4 * r * r / (L * L))   # 0.3503 m/s^2
    assert a == pytest.approx(a_ref, rel=0.02)
    # still rolling, not sliding: contact-point speed ~ 0 against the centre's speed
    assert abs(st.body_vel[0, 0] - L * st.body_angvel[0, 1]) < 0.01 * st.body_vel[0, 0]


def test_deep_wall_overlap_is_a_clear_error():
    # a sphere started half-way into the plate: refused at the start, naming the body
    from dem_core.state import RigidTemplate
    st = build_state(RigidTemplate.sphere(1e-3, 489.0), [[0, 0, 0.3e-3]], materials=0)
    with pytest.raises(SimulationError, match="at the start: body 0 overlaps a neighbour or a wall by 70%"):
        Engine(st, TABLE, [W.plane((0, 0, 0), (0, 0, 1), "304")])


def test_fused_first_half_step_matches_the_separate_kernels_bit_for_bit():
    # two 2-sphere clumps near the periodic boundary, one of them about to leave it: the fused
    # loop (kick, drift, positions, wrap, skin check) against the kernels one after the other
    from dem_core import neighbours
    from dem_core import rigid_body as rb
    from dem_core.step import _kick_drift_place
    from dem_core.mass_properties import rigid_template
    r, L = 1e-3, 0.02
    tpl = rigid_template(np.array([[-0.6 * r, 0, 0], [0.6 * r, 0, 0]]), np.array([r, 0.7 * r]),
                         489.0)
    rng = np.random.default_rng(11)
    q = rng.normal(size=(2, 4))
    q /= np.linalg.norm(q, axis=1)[:, None]
    pos = np.array([[0.0, 0.0, L - 1e-6], [2.5 * r, 0.0, 0.5 * L]])
    force, torque = rng.normal(0, 1e-3, (2, 3)), rng.normal(0, 1e-7, (2, 3))
    h, dt, half_skin = 5e-5, 1e-4, 0.2 * r
    runs = []
    for fused in (True, False):
        st = build_state(tpl, pos, quaternions=q, velocities=[[0, 0, 3.0], [0.01, 0, 0]],
                         angular_velocities=[[3.0, -2.0, 40.0], [0.0, 5.0, 0.0]], materials=0)
        ref = st.sphere_pos.copy()
        args = (st.body_pos, st.body_vel, st.body_quat, st.body_angvel)
        if fused:
            far = _kick_drift_place(h, dt, L, 0.0, half_skin, *args, st.body_mass,
                                    st.body_inertia, force, torque, st.body_first,
                                    st.sphere_local, st.sphere_pos, ref)
            moved = None
        else:
            rb._kick(h, st.body_vel, st.body_angvel, st.body_quat, st.body_mass, st.body_inertia,
                     force, torque)
            rb._drift(dt, *args, st.body_inertia)
            rb._sphere_positions(st.body_pos, st.body_quat, st.body_first, st.sphere_local,
                                 st.sphere_pos)
            moved = rb._wrap_bodies(L, 0.0, st.body_pos, st.body_first, st.sphere_pos)
            far = neighbours._needs_rebuild(st.sphere_pos, ref, half_skin, L)
        runs.append((far, moved, [a.copy() for a in (*args, st.sphere_pos)]))
    (far_f, _, fused), (far_s, moved, separate) = runs
    assert moved == 1 and fused[0][0, 2] < 1e-3     # clump 0 crossed z = L and was wrapped
    assert far_s and far_f == 2                     # both spheres of clump 0 moved > half skin
    for a, b in zip(fused, separate):
        assert np.array_equal(a, b)


def _heap_in_a_turning_cup(skin):
    """The clump grid falling into a cup whose floor and wall turn about its axis."""
    rng = np.random.default_rng(7)
    tpl, pos, r = _clump_grid(rng)
    st = build_state(tpl, pos, velocities=rng.normal(0, 0.3, pos.shape) + [0, 0, -0.3], materials=0)
    cup = [W.disc((0.005, 0.005, 0), (0, 0, 1), 0.0085, "304", omega=(0, 0, 20.0)),
           W.cylinder((0.005, 0.005, 0), (0, 0, 1), 0.0085, "304", omega_about_axis=20.0)]
    return Engine(st, TABLE.scale_shear_modulus(value=1e6), cup,
                  EngineConfig(threads=1, dt_s=2e-6, skin_m=skin * r))


def test_wall_list_gives_the_bits_of_testing_every_wall(monkeypatch):
    # the force loop tests only the sphere-wall pairs listed at the last rebuild: with walls
    # that keep their geometry while they turn, the run must be the one that tests every pair
    # each step (as when keeps_geometry is False), to the bit, over many rebuilds
    runs = []
    for listed in (True, False):
        if not listed:
            monkeypatch.setattr(W, "keeps_geometry", lambda walls, tol=1e-12: False)
        eng = _heap_in_a_turning_cup(0.1)
        seen = []   # sphere-wall contacts (their springs), every 50 steps
        eng.run(6000, observers=[(50, lambda e: seen.append(int(e.wall_history.any(axis=2).sum())))])
        runs.append((eng.state.body_pos.copy(), eng.state.body_angvel.copy(),
                     eng.wall_history.copy(), eng.wall_near.copy(), eng.rebuilds, sum(seen)))
    (pos, w, whist, near, rebuilds, touched), (pos2, w2, whist2, near2, _, _) = runs
    assert rebuilds > 10 and touched > 200   # the walls held the heap
    assert near.sum() < 0.5 * near.size and near2.all()     # the list left most pairs out
    assert np.array_equal(pos, pos2) and np.array_equal(w, w2) and np.array_equal(whist, whist2)


def test_wall_moved_or_set_tilting_between_runs_is_relisted():
    # a sphere 3 mm above a fixed plate, gravity off: off the list; the plate raised between
    # runs to overlap it by 1 % of its radius must push it at once (run() relists)
    eng = _sphere_on_plate(v0=0.0, gap=3e-3, gravity_m_s2=(0.0, 0.0, 0.0))
    eng.run(5)
    assert not eng.wall_near.any() and eng.contacts[0] == 0
    eng.walls.point[0, 2] = 3e-3 + 2e-5
    eng.run(1)
    assert eng.wall_near[0, 0] and eng.contacts[0] == 1 and eng.force[0, 2] > 0
    # a plate that tilts changes its geometry as it moves: every pair is tested each step
    eng = _sphere_on_plate(v0=0.0, gap=3e-3, gravity_m_s2=(0.0, 0.0, 0.0))
    eng.walls.omega[0] = (0.5, 0.0, 0.0)
    eng.run(1)
    assert eng.wall_near.all()


def test_periodic_axis_keeps_a_wall_list_only_for_walls_the_same_along_it():
    # a wrap moves a sphere by a whole period without a rebuild: a wall list may skip it only for
    # walls unchanged along z (a side plate, the drum's cylinder); a plate across z, or a disc,
    # is tested for every sphere each step
    from dem_core.state import RigidTemplate
    tpl = RigidTemplate.sphere(2e-3, TABLE.material("seed").density)
    cfg = EngineConfig(period_z_m=0.03, gravity_m_s2=(0.0, 0.0, 0.0))
    def near(wall):
        st = build_state(tpl, [[0.0, 0.0, 0.01]], materials=TABLE.index("seed"))
        return Engine(st, TABLE, [wall], cfg).wall_near
    assert not near(W.plane((-0.01, 0, 0), (1, 0, 0), "304")).any()            # 8 mm away: off
    assert not near(W.cylinder((0, 0, 0), (0, 0, 1), 0.02, "304")).any()
    assert near(W.plane((0, 0, -0.01), (0, 0, 1), "304")).all()                # across z
    assert near(W.disc((0.01, 0, 0), (1, 0, 0), 0.005, "304")).all()


def _sphere_on_plate_at(v0, **cfg):
    tpl = RigidTemplate.sphere(2e-3, TABLE.material("seed").density)
    st = build_state(tpl, [[0, 0, 2e-3 + 1e-7]], velocities=[[0, 0, -v0]], materials=TABLE.index("seed"))
    return Engine(st, TABLE, [W.plane((0, 0, 0), (0, 0, 1), "304")],
                  EngineConfig(gravity_m_s2=(0, 0, 0), **cfg))


def test_contacts_faster_than_the_step_was_set_for_are_noted_then_stopped():
    # the step is set for impacts at v0 with 12 steps per Hertz contact there (v0 chosen so
    # that step is below the Rayleigh time); t_H scales as v^(-1/5): an impact at 200 v0 gets
    # 4.2 steps (noted, the run goes on), one at 4000 v0 gets 2.3, below
    # UNSTABLE_STEPS_PER_CONTACT: stopped with a SimulationError naming the speed
    from dem_core.engine import UNSTABLE_STEPS_PER_CONTACT
    probe = _sphere_on_plate_at(1.0, impact_speed_m_s=1.0)
    ts = probe.time_step
    v0 = min(1.0, (ts.hertz_s / (12 * 0.8 * ts.rayleigh_s)) ** 5)
    dt = ts.hertz_s * (1.0 / v0) ** 0.2 / 12
    assert dt < ts.rayleigh_s
    t_contact = 12 * dt
    slow = _sphere_on_plate_at(v0, impact_speed_m_s=v0, dt_s=dt)
    slow.run(int(3 * t_contact / dt) + int(2e-7 / v0 / dt) + 10)
    assert slow.notes == [] and slow.max_approach_m_s == pytest.approx(v0, rel=0.05)
    steps_at = {k: 12 * k ** -0.2 for k in (200, 4000)}
    assert UNSTABLE_STEPS_PER_CONTACT < steps_at[200] < 10 and steps_at[4000] < UNSTABLE_STEPS_PER_CONTACT
    fast = _sphere_on_plate_at(200 * v0, impact_speed_m_s=v0, dt_s=dt)
    fast.run(int(3 * t_contact / dt) + 10)
    assert fast.max_approach_m_s == pytest.approx(200 * v0, rel=0.05)
    assert len(fast.notes) == 1 and "fewer than min_steps_per_contact" in fast.notes[0]
    assert f"{fast.max_approach_m_s:.3g} m/s" in fast.notes[0]
    faster = _sphere_on_plate_at(4000 * v0, impact_speed_m_s=v0, dt_s=dt)
    with pytest.raises(SimulationError, match=r"normal speed of .* m/s.*unstable for this speed"):
        faster.run(int(3 * t_contact / dt) + 10)


def test_a_set_stop_ends_the_run_at_once():
    # Engine.stop is looked at between chunks: set by an observer at step 10, the run returns
    # there, with the state whole (not at the end of a long observer period)
    import threading
    eng = _sphere_on_plate(gravity_m_s2=(0, 0, 0))
    eng.stop = threading.Event()

    def at_ten(e):
        if e.step == 10:
            e.stop.set()
    assert eng.run(100_000, observers=[(1, at_ten)]) == 10 and eng.step == 10
    assert eng.run(100_000) == 0        # still set: nothing runs
    eng.stop.clear()
    assert eng.run(20) == 20


def test_wall_rolling_relative_to_the_wall_matches_the_twin_and_differs_from_own():
    # the twin's clumps against a plane and a spinning cylinder: "relative" takes each body's
    # angular velocity less the wall's in the rolling torque (the cylinder's 3 rad/s matters)
    state, pairs, hist, walls, whist, inter, dt, g = _twin_case()
    _, T_ref, _, _ = _naive_forces(state, pairs, hist, walls, whist, inter, dt, g, wall_rolling="relative")
    _, T_own, _, _ = FL.compute_forces(state, pairs, hist.copy(), walls, whist.copy(), inter, dt, g)
    _, T, _, _ = FL.compute_forces(state, pairs, hist.copy(), walls, whist.copy(), inter, dt, g,
                                   wall_rolling="relative")
    scale_t = np.abs(T_ref).max()
    np.testing.assert_allclose(T, T_ref, rtol=0, atol=1e-11 * scale_t)
    assert np.abs(T - T_own).max() > 1e-6 * scale_t
    with pytest.raises(InputError, match="wall_rolling"):
        FL.compute_forces(state, pairs, hist.copy(), walls, whist.copy(), inter, dt, g, wall_rolling="wall")


@pytest.mark.parametrize("model", [0, 2])   # EDEM standard, LIGGGHTS CDT
def test_a_sphere_turning_with_the_drum_wall_meets_rolling_friction_only_in_its_own_frame(model):
    # one sphere resting inside a cylinder that turns at w about z, the sphere turning with it as
    # a rigid body (no motion relative to the wall): "own" resists its rotation with the full
    # constant torque mu_r F_n R along -z; "relative" gives none (it does not roll on the wall)
    w, radius, R = 1.05, 2e-3, 0.075
    mass, inertia = 1e-5, 1.6e-11
    d0 = 1e-6                                     # overlap with the wall
    pos = np.array([0.0, -(R - radius + d0), 0.0])
    state = build_state([RigidTemplate(np.zeros((1, 3)), np.array([radius]), mass,
                                       np.array([inertia] * 3))], pos[None, :],
                        velocities=np.cross([0.0, 0.0, w], pos)[None, :],
                        angular_velocities=np.array([[0.0, 0.0, w]]), materials=np.array([0]))
    walls = W.wall_arrays([W.cylinder((0, 0, 0), (0, 0, 1), R, "ABS", omega_about_axis=w)], {"ABS": 0})
    inter = SimpleNamespace(E_eff=np.array([[1e7]]), G_eff=np.array([[4e6]]), beta=np.array([[-0.3]]),
                            static_friction=np.array([[0.5]]), rolling_friction=np.array([[0.02]]))
    args = (state, np.zeros((0, 2), dtype=np.int32), np.zeros((0, 3)), walls, np.zeros((1, 1, 3)), inter, 1e-6,
            (0.0, 0.0, 0.0))
    F, T_own, _, _ = FL.compute_forces(*args, rolling_model=model)
    _, T_rel, _, _ = FL.compute_forces(*args, rolling_model=model, wall_rolling="relative")
    fn = np.linalg.norm(F[0])
    lever = radius - d0 / 2      # EDEM's centre-of-mass-to-contact-point, CDT's r - delta/2: the same here
    assert fn > 0
    np.testing.assert_allclose(T_own[0], [0.0, 0.0, -0.02 * fn * lever], rtol=1e-6, atol=1e-18)
    np.testing.assert_allclose(T_rel[0], 0.0, atol=1e-18)
