"""The time-stepping engine: configuration -> arrays -> ``run(steps)``.

`Engine` combines the pieces of dem_core under their shared conventions: SI units; state as
struct of arrays (float64 C-contiguous, int32 indices; `dem_core.state`: body_pos/vel/quat
(w,x,y,z body -> world)/angvel (WORLD frame)/mass/inertia (principal)/material/bound, CSR
body_first, spheres contiguous per body); sphere pairs i < j of different bodies as a sorted
(m,2) int32 list with (m,3) tangential history aligned to it, carried across rebuilds by
merging the sorted keys (`dem_core.neighbours`), and each pair's R* and m* made at every
build (`dem_core.forces.pair_constants`: the state's radii and masses are fixed for an engine's
life); pair kernels with n from j to i, delta > 0
touching, v_rel = v_i - v_j at the contact point, force returned ON i; each body sums its own
contacts in pair order (`dem_core.forces`), so results are bitwise identical for any thread
count; walls of `dem_core.walls` (dense sphere-wall history); material and pair tables of
`dem_core.materials` indexed by material id.

One step of length dt (velocity Verlet + NO_SQUISH, `dem_core.rigid_body`):

1. kick(dt/2) with the forces and torques of the previous step;
2. drift(dt) of the bodies; the walls move (`dem_core.walls.advance_walls`); sphere positions;
3. forces and torques at the new positions (`dem_core.forces`: pairs, walls, gravity);
4. kick(dt/2).

Each step is one parallel loop (two with crossing pairs between threads): `_forces`' loop over
the threads' runs of bodies sums each run's pairs and then finishes its bodies, each ending with
the kick of 4 and then starting the next step there, body by body (1-2, the sphere positions,
the periodic wrap and the skin check: `dem_core.rigid_body._move_body`); only the first step of a
chunk runs 1-2 in a loop of its own (`dem_core.step._kick_drift_place`). The walls move between two steps'
loops: no body's kinematics depends on them. (Every parallel region is a thread wake-up and a
barrier: measured before the first fusion, the four separate integration regions cost more with
2 threads than with 1.) The steps
run inside one jitted chunk function (`dem_core.step._advance`) that returns early when some sphere has moved
more than half the neighbour skin since the last neighbour-list build; the Python loop then
rebuilds the list, carries the tangential histories over by merging the sorted pair keys, and
continues. Each rebuild also lists the sphere-wall pairs that can touch before the next one
(`dem_core.walls.near_walls`: within half the skin), and the force loop tests only those (most
spheres of a drum are far from its wall and caps); while a wall's motion changes its geometry (a
translating or tilting plate) every pair is tested, as before the list. Every
`EngineConfig.check_every` steps (and at the end of every `run`) the state is checked: a
non-finite position, velocity, orientation or angular velocity, a body faster than
`max_speed_m_s`, or an overlap (sphere pair or sphere-wall) above `max_overlap` of the sphere
radius raises `SimulationError` naming the step, the simulated time and the body.

The time step is checked when the engine is built: `dem_core.timestep.check_time_step` against
the Rayleigh time of the smallest sphere of each body material and the Hertz contact time of
the fastest, stiffest, lightest contact expected (`impact_speed_m_s`); an unstable step raises
`InputError` before anything runs. ``dt_s=None`` takes the recommended step. During the run
the force loop records each body's fastest normal approach at any of its contacts
(`dem_core.forces`, ``body_approach``); at every check the engine takes the fastest since the
last one (``Engine.max_approach_m_s`` keeps the run's largest) and the steps per Hertz contact at
that speed (t_H scales as v^(-1/5)): fewer than `min_steps_per_contact` adds a note to
``Engine.notes`` (once, naming the step, the speed and the body), fewer than
`UNSTABLE_STEPS_PER_CONTACT` raises `SimulationError`. ``Engine.stop`` (an object with
``is_set()``, e.g. a `threading.Event`; None by default) is looked at between chunks, at most
`check_every` steps apart: once set, `run` returns at once with the steps done so far (the
state is whole there), so a stop does not wait for a slow observer period.

Periodic axial boundary (``EngineConfig.period_z_m = L > 0``; 0 = none, and the non-periodic
path is unchanged): z is periodic on ``[z0, z0 + L)`` (``z0 = period_origin_m``), as in an
axial slice of a long drum. After each drift, a body whose centre of mass left the period is
moved back by L (`dem_core.rigid_body._wrap_bodies`), its spheres with it; sphere pairs are
found and computed between a sphere and the nearest image of the other
(`dem_core.neighbours`, `dem_core.forces`: ``dz - L floor(dz / L + 1/2)``; body j's lever from
its image); the rebuild criterion uses the nearest-image displacement, so a wrap does not
rebuild the list, and the tangential and rolling histories, keyed by sphere ids, carry over a
wrap unchanged. Walls are not wrapped: a periodic slice needs walls invariant along z (the
drum's cylinder; no end caps). L must exceed 2 (2 r_max + skin); a body longer than L would
touch its own image, a contact that is ignored (a rigid body cannot push itself). Momentum
is conserved across the boundary (tests/test_periodic.py).

Numbering: ``engine.renumber(order)`` numbers the bodies anew in place (contact histories
kept); `dem_core.simulate` numbers the settled bed in space (`dem_core.neighbours.space_order`,
LIGGGHTS's atom sort), so neighbours are near in memory and the threads' shares of bodies are
slabs that few pairs cross.

Observers: ``engine.run(steps, observers=[(every, fn)])`` calls ``fn(engine)`` every `every`
steps (and never inside a chunk); an observer that returns True stops the run after that step.
"""
from __future__ import annotations

import contextlib
import math
from dataclasses import asdict, dataclass

import numpy as np

from dem_core import walls as W
import numba

from dem_core.config import (PARALLEL_MIN_SPHERES, SKIN_FACTOR_CLUMPS, SKIN_FACTOR_SPHERES, TIME_STEP_SAFETY,
                             UNSTABLE_STEPS_PER_CONTACT, WALL_LIST_TOLERANCE)
from dem_core.contact.hertz_mindlin import TANGENTIAL_LIMIT_ALIASES, TANGENTIAL_LIMITS
from dem_core.contact.rolling import ROLLING_MODELS
from dem_core import neighbours
from dem_core.materials import InteractionTable
from dem_core.forces import (CROSS_COLUMNS, WALL_ROLLING, _forces, body_arrays, owner_arrays, pair_constants,
                             sphere_arrays, tables_of, wall_state)
from dem_core.kernel_args import BodySums, PairList
from dem_core.rigid_body import _wrap_bodies
from dem_core.step import _advance
from dem_core.state import State
from dem_core.timestep import check_time_step, recommend_time_step
from seedcal.errors import InputError

__all__ = ["EngineConfig", "Engine", "SimulationError", "TANGENTIAL_LIMITS",
           "UNSTABLE_STEPS_PER_CONTACT"]



class SimulationError(InputError):
    """A run became unphysical (NaN, runaway speed, deep overlap): the step, time and body are named.

    An `InputError` because its cause is the input (an unstable step, overlapping initial
    positions, stiff parameters); the command line exits 2 with the one-line message.
    """


@dataclass(frozen=True)
class EngineConfig:
    """Numerical settings of a run.

    Attributes:
        dt_s (float | None): time step [s]; None takes the recommended one
            (`dem_core.timestep.recommend_time_step` with `safety`).
        gravity_m_s2 (tuple): gravitational acceleration [m/s^2].
        skin_m (float | None): neighbour-list skin [m]; None: the measured default,
            `dem_core.config.SKIN_FACTOR_SPHERES` (0.4) x the smallest sphere radius for
            single spheres, `SKIN_FACTOR_CLUMPS` (0.8) x it when some body has several spheres.
        neighbour_method (str): ``auto`` (default: ``spheres`` when some body has several
            spheres, else ``bodies``, as measured), ``bodies`` or ``spheres``, the search of
            `dem_core.neighbours.build_neighbour_list` (the same list either way).
            Neither setting changes a result bit (a pair not touching adds nothing), only
            the speed.
        rolling_model (str): ``edem_standard`` (default, as the study's EDEM), ``edem_rvd``, ``cdt``.
        wall_rolling (str): rolling friction at a wall acts on the body's ``own`` angular
            velocity (default, EDEM's and LIGGGHTS's convention) or on it ``relative`` to the
            wall's rotation (`dem_core.forces.WALL_ROLLING`).
        tangential_limit (str): the Coulomb limit of the tangential force
            (`dem_core.contact.hertz_mindlin`): ``coulomb_capped`` (default: spring + damping
            never above mu_s max(F_n, 0)), ``liggghts_truncate_spring`` (LIGGGHTS 3.8, for the
            peer comparison; ``truncate_spring`` is its old name, stored as the new one) or
            ``total_force`` (Luding).
        clip_attractive (bool): clip the damped normal force at zero (default False: the
            unclipped law returns the input restitution exactly).
        impact_speed_m_s (float): largest normal impact speed expected [m/s], for the Hertz
            contact-time check.
        safety (float): fraction of min(t_R, t_H/10) used when `dt_s` is None.
        min_steps_per_contact (int): refuse a step that resolves a Hertz contact in fewer steps
            at `impact_speed_m_s`; during the run, a note when a faster contact gets fewer
            (module docstring).
        check_every (int): steps between state checks (NaN, speed, overlap).
        max_speed_m_s (float): a body faster than this has blown up [m/s].
        max_overlap (float): a pair overlap above this fraction of the smaller radius has blown up.
        period_z_m (float): axial period [m]: 0 (default) for none; > 0 makes z periodic on
            [period_origin_m, period_origin_m + period_z_m) (an axial slice of a long drum;
            see the module docstring). Must exceed 2 (2 r_max + skin).
        period_origin_m (float): lower end of the period along z [m].
        threads (int | None): Numba threads for the run; None: one thread below
            `dem_core.config.PARALLEL_MIN_SPHERES` spheres, else Numba's default. Results are
            bitwise identical for any thread count (each body sums its contacts in pair order).
    """

    dt_s: float | None = None
    gravity_m_s2: tuple = (0.0, 0.0, -9.81)
    skin_m: float | None = None
    neighbour_method: str = "auto"
    rolling_model: str = "edem_standard"
    wall_rolling: str = "own"
    tangential_limit: str = "coulomb_capped"
    clip_attractive: bool = False
    impact_speed_m_s: float = 2.5
    safety: float = TIME_STEP_SAFETY
    min_steps_per_contact: int = 10
    check_every: int = 200
    max_speed_m_s: float = 100.0
    max_overlap: float = 0.5
    period_z_m: float = 0.0
    period_origin_m: float = 0.0
    threads: int | None = None

    def __post_init__(self):
        g = np.asarray(self.gravity_m_s2, dtype=float)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise InputError(f"gravity_m_s2: expected 3 finite numbers, got {self.gravity_m_s2!r}")
        object.__setattr__(self, "gravity_m_s2", tuple(float(c) for c in g))
        if self.dt_s is not None and not (math.isfinite(self.dt_s) and self.dt_s > 0):
            raise InputError(f"dt_s: must be a finite time step > 0 [s], got {self.dt_s!r}")
        if self.skin_m is not None and not (math.isfinite(self.skin_m) and self.skin_m > 0):
            raise InputError(f"skin_m: must be > 0 [m], got {self.skin_m!r}")
        if self.neighbour_method not in ("auto", "bodies", "spheres"):
            raise InputError(f"neighbour_method: {self.neighbour_method!r} is not one of auto, "
                             f"bodies, spheres")
        if self.rolling_model not in ROLLING_MODELS:
            raise InputError(f"rolling_model: {self.rolling_model!r} is not one of {', '.join(ROLLING_MODELS)}")
        if self.wall_rolling not in WALL_ROLLING:
            raise InputError(f"wall_rolling: {self.wall_rolling!r} is not one of {', '.join(WALL_ROLLING)}")
        limit = TANGENTIAL_LIMIT_ALIASES.get(self.tangential_limit, self.tangential_limit)
        if not isinstance(limit, str) or limit not in TANGENTIAL_LIMITS:
            raise InputError(f"tangential_limit: {self.tangential_limit!r} is not one of "
                             f"{', '.join([*TANGENTIAL_LIMITS, *TANGENTIAL_LIMIT_ALIASES])}")
        object.__setattr__(self, "tangential_limit", limit)
        for name in ("impact_speed_m_s", "max_speed_m_s", "max_overlap"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InputError(f"{name}: must be > 0, got {v!r}")
        for name in ("period_z_m", "period_origin_m"):
            v = getattr(self, name)
            if isinstance(v, bool) or not (isinstance(v, (int, float, np.floating)) and math.isfinite(v)):
                raise InputError(f"{name}: must be a finite length [m], got {v!r}")
            object.__setattr__(self, name, float(v))
        if self.period_z_m < 0:
            raise InputError(f"period_z_m: must be >= 0 [m] (0: not periodic), got {self.period_z_m!r}")
        if not (0 < self.safety <= 1):
            raise InputError(f"safety: must be in (0, 1], got {self.safety!r}")
        if self.threads is not None and not (isinstance(self.threads, (int, np.integer))
                                             and 1 <= self.threads <= numba.config.NUMBA_NUM_THREADS):
            raise InputError(f"threads: must be an integer in 1..{numba.config.NUMBA_NUM_THREADS}, "
                             f"got {self.threads!r}")
        for name in ("check_every", "min_steps_per_contact"):
            v = getattr(self, name)
            if not (isinstance(v, (int, np.integer)) and v >= 1):
                raise InputError(f"{name}: must be an integer >= 1, got {v!r}")

    def to_dict(self) -> dict:
        return asdict(self)


class Engine:
    """A DEM system that advances in time: state + interactions + walls + `EngineConfig`.

    Args:
        state: `dem_core.state.State` (updated in place by `run`).
        interactions: `dem_core.materials.InteractionTable` (material ids of the bodies are
            its ids; wall materials are looked up by name); every material pair that can
            touch (body-body, body-wall) must be defined in it.
        walls: sequence of `dem_core.walls.Wall`.
        config: `EngineConfig`.

    Attributes: ``time_s`` [s], ``step`` (steps done), ``dt_s`` [s], ``time_step`` (the
    `TimeStepEstimate`), ``force``/``torque`` (nb,3) on each body now [N], [N m],
    ``contacts`` (nb,) touching contacts per body, ``overlap`` (nb,) deepest overlap of each
    body relative to the sphere radius, ``neighbour_search`` (the search in effect, ``bodies``
    or ``spheres``), ``gravity`` (3,) [m/s^2] (may be changed
    between runs, e.g. to tilt a plate quasi-statically), ``rebuilds``.
    """

    def __init__(self, state: State, interactions, walls=(), config: EngineConfig | None = None):
        if not isinstance(state, State):
            raise InputError("state: expected a dem_core.state.State")
        self.config = config if config is not None else EngineConfig()
        if not isinstance(self.config, EngineConfig):
            raise InputError("config: expected an EngineConfig")
        state.validate()
        self.state = state
        if not isinstance(interactions, InteractionTable):
            raise InputError("interactions: expected a dem_core.materials.InteractionTable")
        self.table = interactions
        self.interactions = interactions.arrays()
        self.walls = W.wall_arrays(walls, interactions.index)
        self._check_materials()
        self.wall_defs = tuple(walls)
        ns, nb = state.n_spheres, state.n_bodies
        self.gravity = np.array(self.config.gravity_m_s2, dtype=float)
        # measured defaults (benchmarks/bench_skin.py; dem_core.config): clumps move their
        # spheres further per rebuild interval than spheres do, so a wider skin pays off there
        clumps = ns > nb
        factor = SKIN_FACTOR_CLUMPS if clumps else SKIN_FACTOR_SPHERES
        self.skin_m = float(self.config.skin_m if self.config.skin_m is not None
                            else factor * state.sphere_radius.min())
        # the neighbour search in effect (EngineConfig.neighbour_method, "auto" resolved)
        method = self.config.neighbour_method
        self.neighbour_search = method if method != "auto" else ("spheres" if clumps else "bodies")
        self.period = neighbours.check_period(self.config.period_z_m, state, self.skin_m,
                                              "period_z_m")
        self.period_origin = self.config.period_origin_m
        self._kperiod = neighbours.kernel_period(self.period)  # float, 0.0: not periodic
        if self.period > 0:  # the bodies start inside the period
            _wrap_bodies(self.period, self.period_origin, state.body_pos, state.body_first,
                         state.sphere_pos)
        self.time_step = self._time_step_estimate()
        dt = self.config.dt_s if self.config.dt_s is not None else self.time_step.dt_s
        self.dt_s = check_time_step(float(dt), self.time_step,
                                    min_steps_per_contact=self.config.min_steps_per_contact)
        self.time_s = 0.0
        self.step = 0
        self.rebuilds = 0
        self.force = np.zeros((nb, 3))
        self.torque = np.zeros((nb, 3))
        self.contacts = np.zeros(nb, dtype=np.int32)
        self.overlap = np.zeros(nb)
        self.notes = []                # what a run found worth saying (the step per contact)
        self.max_approach_m_s = 0.0    # fastest normal approach at a contact so far [m/s]
        self.stop = None               # an object with is_set(): run() returns when it is set
        self._speed_noted = False
        self.approach = np.zeros(nb)   # largest normal approach speed since the last check [m/s]
        self.wall_history = np.zeros((ns, self.walls.n, 3))
        self.pairs = np.zeros((0, 2), dtype=np.int32)
        self.pair_history = np.zeros((0, 3))
        self._moving_walls = bool(np.any(self.walls.velocity != 0) or np.any(self.walls.omega != 0))
        self._wall_tol = WALL_LIST_TOLERANCE * self.skin_m
        self._limit_mode = TANGENTIAL_LIMITS[self.config.tangential_limit]
        self._rolling = ROLLING_MODELS[self.config.rolling_model]
        self._rebuild()
        with self._threads():
            self._compute_forces()
        self._check(initial=True)

    # ---- set-up helpers
    def _check_materials(self):
        st, inter, names = self.state, self.interactions, self.table.names
        nmat = len(names)
        if st.n_bodies and st.body_material.max() >= nmat:
            b = int(np.argmax(st.body_material >= nmat))
            raise InputError(f"body {b}: material id {int(st.body_material[b])} is not in the "
                             f"interaction table ({nmat} materials: {', '.join(names)})")
        mats = np.unique(st.body_material)
        # every pair that can touch needs contact properties (undefined pairs would silently
        # get friction 0 and restitution 1)
        need = [(a, b) for a in mats for b in mats if a <= b and st.n_bodies > 1]
        need += [(a, int(w)) for a in mats for w in np.unique(self.walls.material)]
        for a, b in need:
            if not inter.defined[a, b]:
                raise InputError(f"no contact properties for pair {names[a]}-{names[b]}; "
                                 f"set them (e.g. --set {names[a]}-{names[b]}.restitution=...)")

    def _time_step_estimate(self):
        st, inter = self.state, self.interactions
        mat_s = st.body_material[st.sphere_body]
        mats = np.unique(st.body_material)
        used = np.unique(np.concatenate([mats, self.walls.material]))
        e_max = float(np.max(inter.E_eff[np.ix_(mats, used)]))
        m_min = float(st.body_mass.min())
        # the lightest contact: two of the lightest bodies (m/2), or the lightest on a wall (m)
        m_eff = m_min / 2 if st.n_bodies > 1 else m_min
        return recommend_time_step(
            radius=st.sphere_radius, density=inter.density[mat_s],
            shear_modulus=inter.shear_modulus[mat_s],
            poisson_ratio=inter.poisson[mat_s],
            m_eff=m_eff, r_eff=float(st.sphere_radius.max()), e_eff=e_max,
            speed=self.config.impact_speed_m_s, safety=self.config.safety)

    # ---- numbering
    def renumber(self, order):
        """Number the bodies anew, in place: body k becomes old body ``order[k]`` (a
        permutation, e.g. `dem_core.neighbours.space_order` of the state), in `state` and in
        every per-body and per-sphere array here; each contact keeps its tangential history.
        The physics is unchanged, but the forces are then summed in the new order: later
        results differ from the old numbering's in the last bits at first, and a chaotic bed
        then goes its own way (a slipping drum bed's angle by about 1 deg, as between
        packings: docs/liggghts-comparison.md)."""
        st = self.state
        nb, ns = st.n_bodies, st.n_spheres
        order = np.asarray(order)
        if (order.shape != (nb,) or not np.issubdtype(order.dtype, np.integer)
                or not np.array_equal(np.sort(order), np.arange(nb))):
            raise InputError(f"order: expected a permutation of the {nb} body indices")
        counts = np.diff(st.body_first)[order]
        first = np.zeros(nb + 1, dtype=st.body_first.dtype)
        np.cumsum(counts, out=first[1:])
        # new sphere s is old sphere sphere_order[s]: each body's spheres move as a block
        sphere_order = np.repeat(st.body_first[order] - first[:-1], counts) + np.arange(ns)
        for name in ("body_pos", "body_vel", "body_quat", "body_angvel", "body_mass",
                     "body_inertia", "body_material", "body_bound"):
            a = getattr(st, name)
            a[...] = a[order]
        for name in ("sphere_local", "sphere_radius", "sphere_pos"):
            a = getattr(st, name)
            a[...] = a[sphere_order]
        st.body_first[...] = first
        st.sphere_body[...] = np.repeat(np.arange(nb, dtype=st.sphere_body.dtype), counts)
        for a in (self.force, self.torque, self.contacts, self.overlap, self.approach):
            a[...] = a[order]
        self.wall_history = np.ascontiguousarray(self.wall_history[sphere_order])
        # the listed pairs under the new sphere ids, as sorted keys, with their histories: the
        # rebuild carries them over to the new list. A pair whose two spheres swap sides (i < j
        # in the new ids) has its spring reversed: it is the displacement of i against j
        new_id = np.empty(ns, dtype=np.int64)
        new_id[sphere_order] = np.arange(ns)
        ij = new_id[self.pairs]
        swapped = ij[:, 0] > ij[:, 1]
        lo, hi = ij.min(axis=1), ij.max(axis=1)
        keys = np.lexsort((hi, lo))
        self.pairs = np.ascontiguousarray(np.stack([lo[keys], hi[keys]], axis=1), dtype=np.int32)
        self.pair_history = np.ascontiguousarray(
            np.where(swapped[:, None], -self.pair_history, self.pair_history)[keys])
        self._rebuild()

    # ---- neighbour list
    def _rebuild(self):
        nl = neighbours.build_neighbour_list(self.state, self.skin_m, self.neighbour_search,
                                             period=self.period)
        # tangential springs of pairs still in the list are carried over by their sorted keys
        self.pair_history = neighbours.remap_history(self.pairs, self.pair_history, nl.pairs)
        self.neighbour_list = nl
        self.pairs = nl.pairs
        self.pair_overlap = np.zeros(nl.n_pairs)
        st = self.state
        self.pair_const = pair_constants(nl.pairs, st.sphere_body, st.sphere_radius, st.body_mass)
        self.pair_owners = None   # made by _owners() for the thread count that runs
        self.ref_pos = nl.ref_pos
        self._list_walls(0.5 * self.skin_m)
        self.rebuilds += 1

    def _list_walls(self, reach):
        """The wall list (`walls.near_walls`) for spheres that move up to `reach` [m] from here
        (a rebuild: half the skin, the rebuild trigger), or every pair while a wall's motion
        changes its geometry, or while a periodic axis crosses a wall that is not the same along
        it; the history of a pair off the list is cleared (not touching)."""
        w = self.walls
        self._wall_shape = (w.point.copy(), w.normal.copy(), w.radius.copy())
        # a periodic wrap moves a sphere by a period without a rebuild: only walls that look the
        # same from there (the drum's cylinder about z) can keep a list across it
        if W.keeps_geometry(w) and (self.period == 0 or W.invariant_along(w, (0.0, 0.0, 1.0))):
            # margin: the geometry may drift by round-off up to _wall_tol before run() relists
            self.wall_near = W.near_walls(w, self.state.sphere_pos, self.state.sphere_radius,
                                          reach + 2.0 * self._wall_tol)
            self.wall_history[~self.wall_near] = 0.0
        else:
            self.wall_near = np.ones((self.state.n_spheres, w.n), dtype=np.bool_)

    def _wall_list_current(self):
        """Keep the wall list valid for the run about to start: relisted for every sphere's
        remaining move (up to a whole skin since the last rebuild) when the walls were moved
        or their motion now changes their geometry (set between runs)."""
        point, normal, radius = self._wall_shape
        w = self.walls
        moved = not (np.abs(w.point - point).max(initial=0.0) <= self._wall_tol
                     and np.abs(w.normal - normal).max(initial=0.0) <= 1e-12
                     and np.array_equal(w.radius, radius))
        if moved or not W.keeps_geometry(w):
            self._list_walls(self.skin_m)

    def _owners(self):
        """The split of the pair stage between the threads now running
        (`neighbours.pair_owners`), made after each rebuild or change of thread count, with the
        crossing pairs' buffer (not zeroed: a row is read only in a step its pair touches, which
        writes it first). One thread: no crossing pairs, no buffer."""
        n = numba.get_num_threads()
        if self.pair_owners is None or self.pair_owners.n_owners != n:
            self.pair_owners = neighbours.pair_owners(self.pairs, self.state.sphere_body,
                                                      self.state.n_bodies, n)
            self.cross_out = np.empty((self.pair_owners.cross.shape[0], CROSS_COLUMNS))
        return self.pair_owners

    def _args(self):
        """The kernels' array groups (`dem_core.kernel_args`) and law switches, in `_forces`'
        order from ``bodies`` to ``sums``."""
        st, it = self.state, self.interactions
        owners = self._owners()   # before self.cross_out is read: it may size that buffer
        return (body_arrays(st), sphere_arrays(st, self.ref_pos),
                PairList(pairs=self.pairs, hist=self.pair_history, overlap=self.pair_overlap, const=self.pair_const),
                owner_arrays(owners, self.cross_out), wall_state(self.walls, self.wall_history, self.wall_near, self.config.wall_rolling),
                tables_of(it), bool(self.config.clip_attractive), self._limit_mode, self._rolling,
                BodySums(force=self.force, torque=self.torque, contacts=self.contacts, overlap=self.overlap,
                         approach=self.approach))

    def _compute_forces(self, kick_h=0.0):
        """Forces at the current positions; then a kick by kick_h when it is > 0."""
        g = self.gravity
        _forces(self.dt_s, kick_h, g[0], g[1], g[2], self._kperiod, *self._args(), 0.0, 0.0, 0.0)

    # ---- checks
    def _check(self, initial=False):
        st = self.state
        where = "at the start" if initial else f"at step {self.step} (t = {self.time_s:.6g} s)"
        for name in ("body_pos", "body_vel", "body_quat", "body_angvel"):
            a = getattr(st, name)
            bad = ~np.isfinite(a).all(axis=1)
            if bad.any():
                b = int(np.argmax(bad))
                raise SimulationError(f"{where}: body {b} {name[5:]} is not finite "
                                      f"({a[b].tolist()}); the time step {self.dt_s:.3g} s is "
                                      f"probably unstable for these parameters")
        for name, a in (("force", self.force), ("torque", self.torque)):
            bad = ~np.isfinite(a).all(axis=1)
            if bad.any():
                b = int(np.argmax(bad))
                raise SimulationError(f"{where}: body {b} {name} is not finite ({a[b].tolist()})")
        speed = np.linalg.norm(st.body_vel, axis=1)
        if speed.size and speed.max() > self.config.max_speed_m_s:
            b = int(np.argmax(speed))
            raise SimulationError(f"{where}: body {b} moves at {speed[b]:.3g} m/s, above "
                                  f"max_speed_m_s = {self.config.max_speed_m_s:g}: the run has "
                                  f"blown up (time step {self.dt_s:.3g} s too large?)")
        if st.n_bodies:
            self._check_approach(where)
            b = int(np.argmax(self.overlap))
            if self.overlap[b] > self.config.max_overlap:
                raise SimulationError(
                    f"{where}: body {b} overlaps a neighbour or a wall by {self.overlap[b]:.0%} "
                    f"of a sphere radius, above max_overlap = {self.config.max_overlap:g} "
                    f"(overlapping start, or the time step {self.dt_s:.3g} s is too large)")

    def _check_approach(self, where):
        """The steps per Hertz contact at the fastest normal approach since the last check
        (module docstring): a note below `min_steps_per_contact`, `SimulationError` below
        `UNSTABLE_STEPS_PER_CONTACT`."""
        b = int(np.argmax(self.approach))
        v = float(self.approach[b])
        self.approach[...] = 0.0
        self.max_approach_m_s = max(self.max_approach_m_s, v)
        v0 = self.config.impact_speed_m_s
        if not v > v0:
            return
        steps = self.time_step.hertz_s * (v0 / v) ** 0.2 / self.dt_s
        said = (f"{where}: body {b} met a contact at a normal speed of {v:.3g} m/s, above "
                f"impact_speed_m_s = {v0:g}: {steps:.1f} steps of {self.dt_s:.3g} s per Hertz "
                f"contact")
        if steps < UNSTABLE_STEPS_PER_CONTACT:
            raise SimulationError(f"{said}, below {UNSTABLE_STEPS_PER_CONTACT:g}: the time step is "
                                  f"unstable for this speed (raise impact_speed_m_s to the speeds "
                                  f"that occur, or lower the time step)")
        if steps < self.config.min_steps_per_contact and not self._speed_noted:
            self._speed_noted = True
            self.notes.append(f"{said}, fewer than min_steps_per_contact = "
                              f"{self.config.min_steps_per_contact}: such impacts are resolved "
                              f"coarsely (their restitution is too high); raise impact_speed_m_s "
                              f"or lower the time step")

    # ---- running
    def run(self, steps: int, observers=()):
        """Advance `steps` steps of `dt_s`; observers are ``(every, fn)`` pairs (see module doc).

        Returns the number of steps done (fewer than `steps` when an observer stopped the run).
        """
        if not isinstance(steps, (int, np.integer)) or steps < 0:
            raise InputError(f"steps: must be an integer >= 0, got {steps!r}")
        obs = []
        for o in observers:
            every, fn = o
            if not (isinstance(every, (int, np.integer)) and every >= 1) or not callable(fn):
                raise InputError("observers: expected (every >= 1, callable) pairs")
            obs.append((int(every), fn))
        self._wall_list_current()
        with self._threads():
            return self._run(steps, obs)

    @contextlib.contextmanager
    def _threads(self):
        """Numba's thread count set to this engine's (``config.threads``; None: one below
        `PARALLEL_MIN_SPHERES` spheres, else all) while the kernels run, then put back."""
        threads = self.config.threads
        if threads is None:
            threads = 1 if self.state.n_spheres < PARALLEL_MIN_SPHERES else numba.config.NUMBA_NUM_THREADS
        previous = numba.get_num_threads()
        numba.set_num_threads(int(threads))
        try:
            yield
        finally:
            numba.set_num_threads(previous)

    def _run(self, steps, obs):
        done = 0
        half_skin = 0.5 * self.skin_m
        check_every = self.config.check_every
        while done < steps:
            if self.stop is not None and self.stop.is_set():
                break
            # run up to the next observer call, state check or the end, whichever comes first
            limit = steps - done
            limit = min(limit, check_every - self.step % check_every)
            for every, _ in obs:
                limit = min(limit, every - self.step % every)
            g = self.gravity
            n, midway = _advance(limit, self.dt_s, g[0], g[1],
                                 g[2], half_skin, self._moving_walls, self._kperiod,
                                 self.period_origin, *self._args())
            if midway:
                self._rebuild()
                self._compute_forces(kick_h=0.5 * self.dt_s)
                n += 1
            done += n
            self.step += n
            self.time_s = self.step * self.dt_s
            if midway or self.step % check_every == 0:
                self._check()
            stop = False
            for every, fn in obs:
                if self.step % every == 0 and fn(self):
                    stop = True
            if stop:
                break
        self._check()
        return done

    def summary(self) -> str:
        st = self.state
        per = f", periodic in z with period {self.period:g} m" if self.period > 0 else ""
        return (f"Engine: {st.n_bodies} bodies, {st.n_spheres} spheres, {self.walls.n} walls{per}; "
                f"dt = {self.dt_s:.4g} s ({self.dt_s / self.time_step.rayleigh_s:.0%} of the "
                f"Rayleigh time, {self.time_step.hertz_s / self.dt_s:.0f} steps per Hertz "
                f"contact); step {self.step}, t = {self.time_s:.6g} s; {self.pairs.shape[0]} "
                f"pairs in the list, {self.rebuilds} rebuilds")

    def to_dict(self) -> dict:
        return {"n_bodies": self.state.n_bodies, "n_spheres": self.state.n_spheres,
                "walls": [w.to_dict() for w in self.wall_defs], "dt_s": self.dt_s,
                "time_step": self.time_step.to_dict(), "step": self.step, "time_s": self.time_s,
                "config": self.config.to_dict()}
