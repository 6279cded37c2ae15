"""The virtual lab: the study's physical tests as simulations on `dem_core.engine`.

- `collide`: two identical bodies head-on at a relative speed, or one body onto a plate; gravity
  off. ``restitution`` from the centre-of-mass velocities along the line of impact,
  e = (v_2' - v_1') / (v_1 - v_2) (onto a plate: e = -v'/v); ``contact_time_s`` from the first
  touch to the last separation.
- `drop`: a seed or sphere released from rest at ``drop_height_m`` (default 0.3 m, the study's
  section 4.2) above a plate of a wall material; ``restitution = sqrt(h/H)`` from the first
  rebound apex, the study's Eq. (1), with H the fall of the body's lowest point to the plate
  (= the fall of its centre of mass before the impact) and h the rise of the centre of mass
  above its height at first touch. The study photographs "the highest rebound point of the
  seed"; for a sphere every point of it rises by h. The velocity ratio ``velocity_restitution``
  = v_z'/v_z of the centre of mass is reported beside it.
- `incline`: a seed (or sphere, or a flat raft of spheres) lying on a plate that tilts slowly at
  ``rate_deg_s``; ``critical_angle_deg`` where it starts to slide.

Shortcuts, each exact for the physics modelled:

* Free flight is ballistic (no air drag in the model, and velocity Verlet is exact for a
  constant acceleration): `drop` starts the body a gap of ``GAP_RADII`` sphere radii above the
  plate with the speed sqrt(2 g (H - gap)) of a fall from H, and once the body has left the
  plate and its bounding sphere clears it, the apex follows from h = z - z_touch + v_z^2/(2g).
  ``simulate_flight=True`` integrates the whole flight instead (for checks; ~0.25 s of fall).
* The plate of `incline` tilts by turning gravity about the y axis (the plate stays z = 0):
  the same statics as a tilting plate without the centrifugal and Euler forces of a rotating
  frame, which a slowly tilting plate makes negligible anyway. The onset of sliding is detected
  from the displacement along the slope, x(t) - x(t_start): with a constant tilt rate and
  Coulomb friction, a body that starts to slide at t0 moves as (t - t0)^3, so from the times t1
  and t2 at which it has moved d and 8 d, t0 = 2 t1 - t2 (the reported angle); the angle at t1
  is reported too (``detected_angle_deg``).

Why a clump does not reproduce its input restitution: the contact law's e is the ratio of
normal velocities of ONE sphere contact along its normal with m* = body mass. A clump hits the
plate at one or several spheres away from below its centre of mass; the impulse then also spins
the body (energy into rotation, lever arm effects), later contacts of other spheres follow
(chattering), and the rebound of the centre of mass is lower than e^2 H. Flat drops (all
spheres at once) come closest; tilted drops can be far off. `drop` reports both numbers.

Options shared by the three tests: ``shape`` ``sphere`` | ``seed``; ``spheres`` (seed template
size, 1..64, the study 32); ``diameter`` [m] (sphere diameter; for a seed, its length with
width and thickness scaled in proportion; default: a sphere of the measured seed's mass at the
seed density, a seed of the measured mean size); ``wall`` (material name); ``material`` of the
bodies (default ``seed``); ``set`` {name: value} with `InteractionTable.set` names
(``seed-304.restitution``, ``seed.shear_modulus``) or `EngineConfig` fields (``dt_s``,
``rolling_model``, ``clip_attractive``, ...); ``orientation`` ``flat`` (thickness vertical,
the body's principal axes on the world axes), a quaternion (w, x, y, z), or an int seed for a
random orientation.
"""
from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from dem_core import walls as W
from dem_core.engine import Engine, EngineConfig
from dem_core.materials import InteractionTable
from dem_core.state import RigidTemplate, build_state
from seedcal.errors import InputError
from seedcal.provenance import stamp
from seedcal.results import SummaryMixin

__all__ = ["collide", "drop", "incline", "CollideResult", "DropResult", "InclineResult",
           "body_template", "GAP_RADII"]

G_STANDARD = 9.81  # [m/s^2], the value the engine's default gravity uses
# Release gap for the ballistic shortcut, in smallest-sphere radii: enough for the neighbour
# skin, small against any drop height.
GAP_RADII = 0.05
# Lab tests are single bodies, cheap per step: they run at half the engine's default step
# fraction (100 steps per Hertz contact), which halves the first-order restitution error of the
# Verlet step (0.8 % -> 0.4 % for a sphere at 2.4 m/s).
LAB_SAFETY = 0.1
_ENGINE_FIELDS = {f.name for f in dataclasses.fields(EngineConfig)}


# ----------------------------------------------------------------------------- set-up

@functools.lru_cache(maxsize=16)
def _seed_template(n_spheres: int, length: float | None, density: float):
    from dem_core.shapes import WedgeShape, fit_template
    shape = WedgeShape.from_measurements()
    if length is not None:
        f = length / shape.length
        shape = WedgeShape(shape.length * f, shape.width * f, shape.thickness * f)
    return fit_template(shape, int(n_spheres), density=density)


def body_template(shape: str = "seed", spheres: int = 32, diameter: float | None = None,
                  density: float | None = None):
    """(RigidTemplate, description dict) of a lab body (options in the module docstring)."""
    from dem_core.shapes import measured_seed
    meas = measured_seed()
    rho = meas["density"] if density is None else float(density)
    if diameter is not None and not (isinstance(diameter, (int, float)) and math.isfinite(diameter)
                                     and diameter > 0):
        raise InputError(f"diameter: must be a length > 0 [m], got {diameter!r}")
    if shape == "sphere":
        if diameter is None:
            # same mass as the measured seed (thousand-kernel weight) at the seed density
            diameter = (6.0 * meas["mass_per_seed"] / (math.pi * rho)) ** (1.0 / 3.0)
        tpl = RigidTemplate.sphere(0.5 * diameter, rho, name="sphere")
        return tpl, {"shape": "sphere", "diameter_m": float(diameter), "n_spheres": 1,
                     "mass_kg": tpl.mass, "density_kg_m3": rho}
    if shape == "seed":
        if isinstance(spheres, bool) or not isinstance(spheres, (int, np.integer)):
            raise InputError(f"spheres: expected an integer 1..64, got {spheres!r}")
        st = _seed_template(int(spheres), None if diameter is None else float(diameter), rho)
        tpl = st.template
        return tpl, {"shape": "seed", "n_spheres": tpl.n_spheres,
                     "length_m": st.shape.length, "width_m": st.shape.width,
                     "thickness_m": st.shape.thickness, "mass_kg": tpl.mass,
                     "density_kg_m3": rho, "bound_m": tpl.bound,
                     "fit_volume_error": _first_number(st.fit_error)}
    raise InputError(f"shape: {shape!r} is not 'sphere' or 'seed'")


def _first_number(d):
    for k in ("volume_error", "relative_volume_error"):
        if k in d:
            return float(d[k])
    return None


def _setup(material, wall, settings, defaults):
    """(InteractionTable, EngineConfig kwargs) with `settings` applied by name."""
    table = InteractionTable.default()
    cfg = dict(defaults)
    for name, value in dict(settings or {}).items():
        if name in _ENGINE_FIELDS:
            cfg[name] = value
            continue
        try:
            table = table.set(name, value)
        except InputError as exc:
            raise InputError(f"set {name}={value}: {exc}") from None
    table.index(material)
    if wall is not None:
        table.index(wall)
    return table, cfg


def _orientation(orientation, template):
    if orientation is None or (isinstance(orientation, str) and orientation == "flat"):
        return np.array([1.0, 0.0, 0.0, 0.0])
    if isinstance(orientation, (int, np.integer)) and not isinstance(orientation, bool):
        q = np.random.default_rng(int(orientation)).normal(size=4)
        return q / np.linalg.norm(q)
    q = np.asarray(orientation, dtype=float)
    if q.shape != (4,) or not np.all(np.isfinite(q)) or np.linalg.norm(q) < 1e-12:
        raise InputError(f"orientation: expected 'flat', an int seed or a quaternion (w, x, y, z), got {orientation!r}")
    return q / np.linalg.norm(q)


def _lowest_offset(template, q):
    """Height of the body's lowest sphere surface below its centre of mass [m] for orientation q."""
    w, x, y, z = q
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                  [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                  [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    zs = template.sphere_local @ R[2]
    return float(np.max(template.sphere_radius - zs))


def _params(table, material, wall, body, cfg, engine):
    pair = {}
    names = [(material, material)] + ([(material, wall)] if wall else [])
    for a, b in names:
        if table.has_pair(a, b):
            p = table.pair(a, b)
            pair[f"{a}-{b}"] = {"restitution": p.restitution, "static_friction": p.static_friction,
                                "rolling_friction": p.rolling_friction}
    m = table.material(material)
    out = {"material": material, "wall": wall, "body": body, "pairs": pair,
           "shear_modulus_pa": m.shear_modulus, "shear_modulus_scale": m.shear_modulus_scale,
           "poisson_ratio": m.poisson_ratio, "dt_s": engine.dt_s,
           "rayleigh_time_s": engine.time_step.rayleigh_s,
           "hertz_time_s": engine.time_step.hertz_s,
           "rolling_model": engine.config.rolling_model,
           "clip_attractive": engine.config.clip_attractive,
           "tangential_limit": engine.config.tangential_limit}
    return out


class _Result(SummaryMixin):
    """Results-object protocol shared by the lab tests (statsmodels style)."""

    _headline: tuple = ()

    def to_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        d["provenance"] = stamp({k: v for k, v in d.items() if k == "params"}, None)
        return d

    def to_frame(self) -> pd.DataFrame:
        rows = [{"quantity": k, "value": getattr(self, k)} for k in self._headline]
        return pd.DataFrame(rows, columns=["quantity", "value"])

    def summary(self) -> str:
        title = type(self).__name__.replace("Result", " test")
        lines = [title]
        for k in self._headline:
            v = getattr(self, k)
            lines.append(f"  {k:<24} {v:.6g}" if isinstance(v, float) else f"  {k:<24} {v}")
        p = self.params
        body = p["body"]
        lines.append(f"  body: {body['shape']}, {body['n_spheres']} sphere(s), "
                     f"{body['mass_kg'] * 1e3:.4g} g; material {p['material']}"
                     + (f" on {p['wall']}" if p.get("wall") else ""))
        lines.append(f"  dt = {p['dt_s']:.3g} s, shear modulus {p['shear_modulus_pa']:.3g} Pa "
                     f"(x{p['shear_modulus_scale']:g} of published), rolling {p['rolling_model']}")
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)

    def _repr_html_(self):
        return "<pre>" + self.summary() + "</pre>"


# ----------------------------------------------------------------------------- collide

@dataclass(frozen=True)
class CollideResult(_Result):
    """Head-on collision. restitution [-] from velocities; contact_time_s [s]; speed_m_s [m/s]
    the approach speed; input_restitution [-] of the pair; target 'body' or 'plate'."""

    restitution: float
    contact_time_s: float
    speed_m_s: float
    input_restitution: float
    target: str
    params: dict
    notes: list = field(default_factory=list)
    _headline = ("restitution", "input_restitution", "contact_time_s", "speed_m_s", "target")


def collide(shape: str = "sphere", spheres: int = 32, diameter: float | None = None,
            speed: float = 1.0, target: str = "body", material: str = "seed",
            wall: str = "304", set: dict | None = None, orientation="flat",
            max_time_s: float = 0.05) -> CollideResult:
    """Two identical bodies head-on at relative `speed` [m/s] along x, or one body onto a plate
    (`target='plate'`, the plate z = 0 of material `wall`, impact along -z). Gravity off."""
    if not (isinstance(speed, (int, float)) and math.isfinite(speed) and speed > 0):
        raise InputError(f"speed: must be > 0 [m/s], got {speed!r}")
    if target not in ("body", "plate"):
        raise InputError(f"target: {target!r} is not 'body' or 'plate'")
    table, cfg = _setup(material, wall if target == "plate" else None, set,
                        {"gravity_m_s2": (0.0, 0.0, 0.0), "impact_speed_m_s": float(speed),
                         "safety": LAB_SAFETY})
    tpl, body = body_template(shape, spheres, diameter, table.material(material).density)
    q = _orientation(orientation, tpl)
    mat = table.index(material)
    gap = GAP_RADII * float(tpl.sphere_radius.min())
    if target == "plate":
        z0 = _lowest_offset(tpl, q) + gap
        state = build_state(tpl, [[0.0, 0.0, z0]], quaternions=[q], velocities=[[0, 0, -speed]],
                            materials=mat)
        walls = [W.plane((0, 0, 0), (0, 0, 1), wall)]
        e_in = table.pair(material, wall).restitution
    else:
        # along x: the extent of the body in +x and -x for orientation q
        w_, x_, y_, z_ = q
        Rx = np.array([1 - 2 * (y_ * y_ + z_ * z_), 2 * (x_ * y_ - w_ * z_), 2 * (x_ * z_ + w_ * y_)])
        xs = tpl.sphere_local @ Rx
        right = float(np.max(xs + tpl.sphere_radius))
        left = float(np.max(tpl.sphere_radius - xs))
        # body 0's right extent and body 1's left extent are `gap` apart
        state = build_state(tpl, [[-right - gap / 2, 0, 0], [left + gap / 2, 0, 0]],
                            quaternions=[q, q], velocities=[[speed / 2, 0, 0], [-speed / 2, 0, 0]],
                            materials=mat)
        walls = []
        e_in = table.pair(material, material).restitution
    eng = Engine(state, table, walls, EngineConfig(**cfg))
    v_before = (-speed if target == "plate" else speed)
    track = {"first": None, "last": None}

    def watch(e):
        touching = int(e.contacts.sum()) > 0
        if touching:
            if track["first"] is None:
                track["first"] = e.time_s
            track["last"] = e.time_s
        elif track["first"] is not None:
            # separated and moving apart: done (the bodies cannot meet again without forces)
            if target == "plate":
                return e.state.body_vel[0, 2] > 0
            return e.state.body_vel[1, 0] - e.state.body_vel[0, 0] > 0
        return False

    n = int(max_time_s / eng.dt_s)
    eng.run(n, observers=[(1, watch)])
    notes = []
    if track["first"] is None:
        raise InputError("collide: the bodies never touched within max_time_s; raise max_time_s")
    if target == "plate":
        e = -eng.state.body_vel[0, 2] / v_before
    else:
        e = (eng.state.body_vel[1, 0] - eng.state.body_vel[0, 0]) / v_before
    if int(eng.contacts.sum()) > 0:
        notes.append("still in contact at max_time_s: restitution and contact time are not final")
    # the contact lasted from the step before the first touching step to the last one
    contact_time = track["last"] - track["first"] + eng.dt_s
    params = _params(table, material, wall if target == "plate" else None, body, cfg, eng)
    params["orientation"] = q.tolist()
    return CollideResult(float(e), float(contact_time), float(speed), float(e_in), target, params, notes)


# ----------------------------------------------------------------------------- drop

@dataclass(frozen=True)
class DropResult(_Result):
    """Drop test. restitution = sqrt(h/H) [-] (study Eq. 1); drop_height_m H [m];
    rebound_height_m h [m]; velocity_restitution v_z'/v_z [-] of the centre of mass;
    input_restitution [-] of the seed-wall pair; rotation_energy_fraction: rotational share of
    the kinetic energy when the body last left the plate [-]; max_contacts: most sphere-plate
    contacts at one time during the impact."""

    restitution: float
    drop_height_m: float
    rebound_height_m: float
    velocity_restitution: float
    input_restitution: float
    impact_speed_m_s: float
    rotation_energy_fraction: float
    max_contacts: int
    params: dict
    notes: list = field(default_factory=list)
    _headline = ("restitution", "input_restitution", "velocity_restitution", "drop_height_m",
                 "rebound_height_m", "impact_speed_m_s", "rotation_energy_fraction")


def drop(shape: str = "seed", spheres: int = 32, diameter: float | None = None,
         height: float = 0.3, wall: str = "304", material: str = "seed",
         set: dict | None = None, orientation="flat", simulate_flight: bool = False,
         max_contact_time_s: float = 0.05) -> DropResult:
    """Release a body from rest with its lowest point `height` [m] above a plate of `wall`
    (z = 0) and measure the first rebound (module docstring)."""
    if not (isinstance(height, (int, float)) and math.isfinite(height) and height > 0):
        raise InputError(f"height: must be > 0 [m], got {height!r}")
    g = G_STANDARD
    v_impact = math.sqrt(2 * g * height)
    table, cfg = _setup(material, wall, set, {"gravity_m_s2": (0.0, 0.0, -g),
                                              "impact_speed_m_s": v_impact, "safety": LAB_SAFETY})
    g = -float(cfg["gravity_m_s2"][2])
    if g <= 0 or cfg["gravity_m_s2"][0] or cfg["gravity_m_s2"][1]:
        raise InputError("gravity_m_s2: the drop needs gravity along -z")
    tpl, body = body_template(shape, spheres, diameter, table.material(material).density)
    q = _orientation(orientation, tpl)
    low = _lowest_offset(tpl, q)
    gap = min(GAP_RADII * float(tpl.sphere_radius.min()), 0.5 * height)
    if simulate_flight:
        z0, v0 = low + height, 0.0
    else:
        z0, v0 = low + gap, math.sqrt(2 * g * (height - gap))
    z_touch = low  # centre-of-mass height when the lowest point meets the plate
    state = build_state(tpl, [[0.0, 0.0, z0]], quaternions=[q], velocities=[[0, 0, -v0]],
                        materials=table.index(material))
    eng = Engine(state, table, [W.plane((0, 0, 0), (0, 0, 1), wall)], EngineConfig(**cfg))
    st = eng.state
    track = {"touched": False, "left": False, "rose": False, "v_after": None, "apex": None,
             "contacts": 0, "t_touch": None, "rot_fraction": None}

    def rot_fraction(e):
        from dem_core.rigid_body import kinetic_energy
        trans, rot = kinetic_energy(e.state)
        return rot / (trans + rot) if trans + rot > 0 else 0.0

    def watch(e):
        # first rebound: from the first touch, through any chatter of several spheres hitting
        # in turn (contacts while the centre of mass still rises), to the apex of the flight;
        # a touch while descending after the body had left the plate is the second impact
        touching = int(e.contacts[0]) > 0
        z, vz = st.body_pos[0, 2], st.body_vel[0, 2]
        if touching:
            if not track["touched"]:
                track["touched"] = True
                track["t_touch"] = e.time_s
            track["contacts"] = max(track["contacts"], int(e.contacts[0]))
            if track["rose"] and vz < 0:
                return True
            track["left"] = False
            return False
        if not track["touched"]:
            return False
        if not track["left"]:
            track["left"] = True
            track["v_after"] = vz
            track["rot_fraction"] = rot_fraction(e)
        if vz > 0:
            track["rose"] = True
            # ballistic apex of the centre of mass from here (exact in free flight)
            track["apex"] = max(track["apex"] or -np.inf, z + vz * vz / (2 * g))
            if not simulate_flight and z - st.body_bound[0] > 0:
                return True  # the bounding sphere clears the plate: no contact before the apex
        else:
            track["apex"] = max(track["apex"] or -np.inf, z)
        return False

    t_fall = math.sqrt(2 * height / g) if simulate_flight else 0.0
    n = int((t_fall + max_contact_time_s + 2 * v_impact / g) / eng.dt_s) + 10
    eng.run(n, observers=[(1, watch)])
    notes = []
    if not track["touched"]:
        raise InputError("drop: the body never reached the plate (check height and gravity)")
    if not track["rose"] or track["apex"] is None or track["apex"] <= z_touch:
        notes.append("the body did not leave the plate upwards: no rebound (restitution 0)")
        h = 0.0
        v_after = 0.0
    else:
        h = max(track["apex"] - z_touch, 0.0)
        v_after = max(track["v_after"], 0.0)
    e_in = table.pair(material, wall).restitution
    v_before = math.sqrt(2 * g * height)
    if shape == "seed":
        notes.append("a clump's apparent restitution differs from the pair's input e: the impact "
                     "spins the body and several spheres hit in turn (lab module docstring)")
    notes.append("H is the fall of the lowest point; h the rise of the centre of mass above its "
                 "height at first touch (study Eq. 1: e = sqrt(h/H))")
    params = _params(table, material, wall, body, cfg, eng)
    params["orientation"] = q.tolist()
    params["simulate_flight"] = bool(simulate_flight)
    return DropResult(float(math.sqrt(h / height)), float(height), float(h),
                      float(v_after / v_before), float(e_in), float(v_before),
                      float(track["rot_fraction"] or 0.0), int(track["contacts"]), params, notes)


# ----------------------------------------------------------------------------- incline

@dataclass(frozen=True)
class InclineResult(_Result):
    """Tilting-plate test. critical_angle_deg [deg] where sliding starts (onset extrapolated,
    module docstring); detected_angle_deg [deg] when the body had moved `threshold_m`;
    friction_angle_deg = atan(mu_s) of the pair [deg], for comparison; rate_deg_s [deg/s]."""

    critical_angle_deg: float | None
    detected_angle_deg: float | None
    friction_angle_deg: float
    rate_deg_s: float
    start_angle_deg: float
    threshold_m: float
    params: dict
    notes: list = field(default_factory=list)
    _headline = ("critical_angle_deg", "friction_angle_deg", "detected_angle_deg", "rate_deg_s",
                 "start_angle_deg")


def _raft(n, r, density):
    from dem_core.mass_properties import rigid_template
    xs = (np.arange(n) - (n - 1) / 2) * 2 * r
    local = np.array([[x, y, 0.0] for x in xs for y in xs])
    return rigid_template(local, np.full(n * n, r), density, name=f"raft-{n}x{n}")


def incline(shape: str = "seed", spheres: int = 32, diameter: float | None = None,
            wall: str = "304", material: str = "seed", set: dict | None = None,
            rate_deg_s: float = 10.0, start_angle_deg: float | None = None,
            max_angle_deg: float = 60.0, threshold_m: float = 5e-4,
            settle_s: float = 0.05, orientation="flat") -> InclineResult:
    """Tilt the plate (material `wall`) under a body lying on it at `rate_deg_s` [deg/s] from
    `start_angle_deg` (default half the friction angle atan(mu_s)) and report where it slides.

    shape may also be ``raft`` (a flat 3 x 3 raft of spheres of `diameter`, one rigid body:
    it slides and cannot roll, the closed-form Coulomb case).
    """
    for name, v in (("rate_deg_s", rate_deg_s), ("threshold_m", threshold_m),
                    ("max_angle_deg", max_angle_deg)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise InputError(f"{name}: must be > 0, got {v!r}")
    table, cfg = _setup(material, wall, set, {"impact_speed_m_s": 0.5, "safety": LAB_SAFETY})
    mu = table.pair(material, wall).static_friction
    friction_angle = math.degrees(math.atan(mu))
    start = 0.5 * friction_angle if start_angle_deg is None else float(start_angle_deg)
    if not (0 <= start < max_angle_deg < 90):
        raise InputError(f"start_angle_deg: need 0 <= start < max_angle_deg < 90, got {start}")
    rho = table.material(material).density
    if shape == "raft":
        d = 3e-3 if diameter is None else float(diameter)
        tpl = _raft(3, 0.5 * d, rho)
        body = {"shape": "raft", "n_spheres": 9, "diameter_m": d, "mass_kg": tpl.mass,
                "density_kg_m3": rho}
    else:
        tpl, body = body_template(shape, spheres, diameter, rho)
    q = _orientation(orientation, tpl)
    g = G_STANDARD

    def gravity(angle_deg):
        t = math.radians(angle_deg)
        return (g * math.sin(t), 0.0, -g * math.cos(t))

    cfg["gravity_m_s2"] = gravity(start)
    z0 = _lowest_offset(tpl, q)  # resting on the plate, touching; settles during settle_s
    state = build_state(tpl, [[0.0, 0.0, z0]], quaternions=[q], materials=table.index(material))
    eng = Engine(state, table, [W.plane((0, 0, 0), (0, 0, 1), wall)], EngineConfig(**cfg))
    eng.run(int(settle_s / eng.dt_s))
    st = eng.state
    x_start = st.body_pos[0, 0]
    rate = float(rate_deg_s)
    t0 = eng.time_s
    hits = {}

    def tilt(e):
        angle = start + rate * (e.time_s - t0)
        e.gravity[:] = gravity(angle)
        moved = st.body_pos[0, 0] - x_start
        for k, d in (("t1", threshold_m), ("t2", 8 * threshold_m)):
            if k not in hits and moved > d:
                hits[k] = e.time_s - t0
        return "t2" in hits or angle >= max_angle_deg

    every = max(1, int(1e-4 / eng.dt_s))  # gravity turned every 0.1 ms: 0.001 deg at 10 deg/s
    n = int((max_angle_deg - start) / rate / eng.dt_s) + every
    eng.run(n, observers=[(every, tilt)])
    notes = []
    crit = det = None
    if "t1" in hits:
        det = start + rate * hits["t1"]
    if "t2" in hits:
        crit = start + rate * (2 * hits["t1"] - hits["t2"])
    else:
        notes.append(f"no sliding up to max_angle_deg = {max_angle_deg:g}: critical angle absent")
    if crit is not None and crit <= start + 1e-9:
        notes.append("slid at or before the start angle: lower start_angle_deg")
    params = _params(table, material, wall, body, cfg, eng)
    params["orientation"] = q.tolist()
    return InclineResult(crit, det, friction_angle, rate, start, float(threshold_m), params, notes)
