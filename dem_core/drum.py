"""The rotating drum of the experiment: geometry, speed, materials, end caps, filling.

Coordinates (the convention the angle estimator and the engine share): the drum axis is the z
axis, the cross-section's centre at x = y = 0; the drum spans 0 <= z <= length; the BACK cap is
at z = 0, the FRONT cap (the camera's side, filmed through) at z = length; gravity is along -y.
The drum turns at angular velocity ``omega = direction * 2 pi rpm / 60`` about +z: with
``direction=+1`` it turns counter-clockwise seen from the front, so its bed is dragged up on the
+x side and its surface rises towards +x (a positive angle in `dem_core.angle`).

End caps. The study filmed the bed through the drum's front ("the drum cover was secured",
section 3; camera 450 mm in front, aligned with the drum's centre), so the front cover must be
transparent: the default front cap is ``"PMMA"`` (acrylic; the study gives no data for it:
its material values are literature values, marked as such in data/materials.toml). The study
says nothing of the back end; by default it is of the wall material (a drum body closed by
its own end plate, lined like its wall) -- an assumption, configurable. Both caps turn with the
drum. ``periodic=True`` models an axial slice of a long drum instead: no caps (`walls()` gives
the cylinder only), `length` is the slice length and the period of a periodic axial boundary
(`dem_core.engine.EngineConfig.period_z_m`; `dem_core.simulate` sets it): z is periodic on
0 <= z < length, a body leaving one end comes back through the other, and bodies touch across
the boundary. The cylinder is invariant along z, so it needs nothing more.

Filling. The fill ratio is the SETTLED BULK VOLUME of the seeds over the drum's inner volume
(pi R^2 L): the volume the bed would occupy at rest, voids included, as one reads it off a
filled drum. The number of seeds follows from a bulk packing fraction phi (solid volume over
bulk volume): ``n = fill_ratio * V_drum * phi / v_seed``. The study gives no bulk density
(its "bulk density" of 489 kg/m^3, by water displacement, is the seeds' own density, see
data/seed_measurements.md), so phi is an input; the default 0.50 lies in the middle of the
porosities reported for sunflower seeds, 0.41-0.61 (Santalla & Mascheroni, "Physical
properties of high oleic sunflower seeds", Food Sci. Technol. Int., 2003: 41-47 %; Isik & Izli,
"Physical properties of sunflower seeds", Int. J. Agric. Res. 2:677-686, 2007: 53-55 %; Seifi &
Alimardani, "Moisture-dependent physical properties of sunflower (SHF8190)", Mod. Appl. Sci.,
2010: 45-61 %), i.e. phi 0.39-0.59. Other varieties than the study's; an assumption to replace
by the settled bulk density the filling simulation measures. The filling procedure of the
engine measures the settled bulk density itself and reports it; `Filling.fill_ratio_of` gives
the fill ratio of a bed of known count and packing.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from seedcal.errors import InputError
from seedcal.results import SummaryMixin

__all__ = ["Drum", "Filling", "study_drum", "study_filling", "bed_surface_offset", "FILL_BASES"]

# What drum.fill_ratio measures: the settled bulk volume, or the seeds' own volume (the study's
# "seed volume filling ratio" admits both readings).
FILL_BASES = ("bulk", "solid")


def _num(name, value, *, positive=True):
    if isinstance(value, bool):
        raise InputError(f"{name}: {value!r} is not a number")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name}: {value!r} is not a number") from None
    if not math.isfinite(v) or (positive and v <= 0):
        raise InputError(f"{name}: {v!r} must be a positive, finite number")
    return v


def _material(name, value):
    from dem_core.materials import canonical_name
    try:
        return canonical_name(value)
    except InputError:
        raise InputError(f"{name}: {value!r} is not a material name") from None


@dataclass(frozen=True)
class Drum(SummaryMixin):
    """A horizontal rotating drum (tilt 0), in the coordinates of the module docstring.

    Parameters
    ----------
    diameter : float
        Inner diameter [m].
    length : float
        Inner axial length [m] (the slice length when `periodic`).
    rpm : float
        Rotation speed [r/min], > 0.
    wall_material : str
        Material of the cylindrical wall (`304`, `Q235`, `ABS`, or a user material).
    front_cap_material : str
        Material of the front cap (camera side), default `PMMA` (transparent cover).
    back_cap_material : str or None
        Material of the back cap; None: the wall material.
    periodic : bool
        An axial slice of a long drum with a periodic axial boundary (period `length`) instead
        of end caps.
    direction : +1 or -1
        Sense of rotation about +z (+1: counter-clockwise seen from the front).
    caps_turn : bool
        The end caps turn with the drum (True) or stand still.
    wall_facets : int
        0: the wall is the smooth cylinder. N >= 3: a regular N-gon of flat facets with its
        vertices on the cylinder (the polygon an STL mesh of the drum is), turning with the drum;
        seeds are inserted inside its inscribed circle (`inner_radius`).
    """

    diameter: float
    length: float
    rpm: float
    wall_material: str = "304"
    front_cap_material: str = "PMMA"
    back_cap_material: str | None = None
    periodic: bool = False
    direction: int = 1
    caps_turn: bool = True
    wall_facets: int = 0

    def __post_init__(self):
        object.__setattr__(self, "diameter", _num("drum.diameter", self.diameter))
        object.__setattr__(self, "length", _num("drum.length", self.length))
        object.__setattr__(self, "rpm", _num("drum.rpm", self.rpm))
        object.__setattr__(self, "wall_material", _material("drum.wall", self.wall_material))
        object.__setattr__(self, "front_cap_material", _material("drum.front_cap", self.front_cap_material))
        if self.back_cap_material is not None:  # None: follows the wall (see `back_cap`)
            object.__setattr__(self, "back_cap_material", _material("drum.back_cap", self.back_cap_material))
        if not isinstance(self.periodic, bool):
            raise InputError(f"drum.periodic: {self.periodic!r} must be true or false")
        if not isinstance(self.caps_turn, bool):
            raise InputError(f"drum.caps_turn: {self.caps_turn!r} must be true or false")
        n = self.wall_facets
        if isinstance(n, bool) or not isinstance(n, int) or n < 0 or n in (1, 2):
            raise InputError(f"drum.wall_facets: {n!r} must be 0 (a smooth cylinder) or a whole number >= 3")
        if self.direction not in (1, -1):
            raise InputError(f"drum.direction: {self.direction!r} must be +1 or -1")

    # --- derived quantities
    @property
    def back_cap(self) -> str:
        """Material of the back cap (the wall material unless set)."""
        return self.wall_material if self.back_cap_material is None else self.back_cap_material

    @property
    def radius(self) -> float:
        """Inner radius [m]."""
        return 0.5 * self.diameter

    @property
    def inner_radius(self) -> float:
        """The radius of the largest circle inside the wall [m]: the drum radius, or a faceted
        wall's apothem R cos(pi / N)."""
        return self.radius if not self.wall_facets else self.radius * math.cos(math.pi / self.wall_facets)

    @property
    def omega(self) -> float:
        """Signed angular velocity about +z [rad/s]."""
        return self.direction * 2.0 * math.pi * self.rpm / 60.0

    @property
    def volume(self) -> float:
        """Inner volume pi R^2 L [m^3] (of the slice when periodic)."""
        return math.pi * self.radius ** 2 * self.length

    @property
    def revolution_s(self) -> float:
        """Time of one revolution [s]."""
        return 60.0 / self.rpm

    def froude(self, g=None) -> float:
        """Froude number omega^2 R / g [-] (g default: standard gravity)."""
        from dem_core.angle_series import STANDARD_GRAVITY, froude_number
        return froude_number(self.rpm, self.diameter, STANDARD_GRAVITY if g is None else g)

    def front_slab(self, thickness) -> tuple:
        """The axial slab (z_min, z_max) [m] of the layer `thickness` [m] behind the front cap."""
        t = _num("slab thickness", thickness)
        if t > self.length:
            raise InputError(f"slab thickness: {t:g} m is more than the drum length {self.length:g} m")
        return (self.length - t, self.length)

    def walls(self):
        """The drum as analytic walls (`dem_core.walls`): the cylinder and, unless periodic, the
        back cap (z = 0) and the front cap (z = length), the caps turning with the drum unless
        `caps_turn` is False (then they stand still, as a fixed cover would)."""
        from dem_core import walls as W
        w = self.omega
        wc = w if self.caps_turn else 0.0
        if not self.wall_facets:
            out = [W.cylinder((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), self.radius, self.wall_material, w)]
        else:   # one plane per facet, its normal into the drum, turning about the axis
            a = self.inner_radius
            out = []
            for k in range(self.wall_facets):
                phi = 2.0 * math.pi * (k + 0.5) / self.wall_facets   # facet centres between vertices
                c, s_ = math.cos(phi), math.sin(phi)
                out.append(W.plane((a * c, a * s_, 0.0), (-c, -s_, 0.0), self.wall_material,
                                   omega=(0.0, 0.0, w), origin=(0.0, 0.0, 0.0)))
        if not self.periodic:
            out.append(W.disc((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), self.radius, self.back_cap,
                              omega=(0.0, 0.0, wc), origin=(0.0, 0.0, 0.0)))
            out.append(W.disc((0.0, 0.0, self.length), (0.0, 0.0, -1.0), self.radius, self.front_cap_material,
                              omega=(0.0, 0.0, wc), origin=(0.0, 0.0, self.length)))
        return out

    def with_(self, **changes) -> "Drum":
        return replace(self, **changes)

    def to_dict(self) -> dict:
        return {"diameter_m": self.diameter, "length_m": self.length, "rpm": self.rpm,
                "wall": self.wall_material, "front_cap": self.front_cap_material,
                "back_cap": self.back_cap, "caps_turn": self.caps_turn, "wall_facets": self.wall_facets,
                "periodic": self.periodic,
                "direction": self.direction, "omega_rad_s": self.omega, "volume_m3": self.volume,
                "froude": self.froude()}

    def summary(self) -> str:
        ends = "periodic slice" if self.periodic else f"caps: front {self.front_cap_material}, back {self.back_cap}"
        return (f"Drum {1e3 * self.diameter:.0f} x {1e3 * self.length:.0f} mm, {self.rpm:g} r/min "
                f"(Fr = {self.froude():.4f}), wall {self.wall_material}, {ends}")


@dataclass(frozen=True)
class Filling:
    """How full the drum is (definitions in the module docstring).

    Parameters
    ----------
    fill_ratio : float
        With ``basis="bulk"``: settled bulk volume over the drum's inner volume, 0 < f < 1 [-].
        With ``basis="solid"``: the seeds' own (solid) volume over the drum's inner volume,
        0 < f < packing_fraction [-] (the study's "seed volume filling ratio" read as the seeds'
        volume; its settled bulk fill is f / the settled packing fraction).
    packing_fraction : float
        Solid volume over bulk volume of the settled bed, 0 < phi < 0.74 [-] (0.74: the densest
        packing of equal spheres; no random bed of seeds is denser). With ``basis="solid"`` only
        the estimate of the bulk fill before the bed has settled.
    basis : "bulk" or "solid"
        What `fill_ratio` measures (above).
    """

    fill_ratio: float
    packing_fraction: float = 0.50
    notes: tuple = field(default=())
    basis: str = "bulk"

    def __post_init__(self):
        f = _num("drum.fill_ratio", self.fill_ratio, positive=False)
        if not 0 < f < 1:
            raise InputError(f"drum.fill_ratio: {f:g} must be between 0 and 1 (exclusive)")
        phi = _num("drum.packing_fraction", self.packing_fraction, positive=False)
        if not 0 < phi < 0.74:
            raise InputError(f"drum.packing_fraction: {phi:g} must be between 0 and 0.74")
        if self.basis not in FILL_BASES:
            raise InputError(f"drum.fill_basis: {self.basis!r} is not one of {', '.join(FILL_BASES)}")
        if self.basis == "solid" and not f < phi:
            raise InputError(f"drum.fill_ratio: a solid fill of {f:g} needs a settled packing fraction above "
                             f"it, but drum.packing_fraction is {phi:g} (the bed would overfill the drum)")
        object.__setattr__(self, "fill_ratio", f)
        object.__setattr__(self, "packing_fraction", phi)

    @property
    def bulk_fill_ratio(self) -> float:
        """The settled bulk fill ratio [-]: `fill_ratio` itself, or for a solid fill its estimate
        at the assumed packing fraction."""
        return self.fill_ratio if self.basis == "bulk" else self.fill_ratio / self.packing_fraction

    @property
    def solid_fraction(self) -> float:
        """The seeds' solid volume over the drum volume [-] (for a bulk fill, at the assumed packing)."""
        return self.fill_ratio if self.basis == "solid" else self.fill_ratio * self.packing_fraction

    def bulk_volume(self, drum: Drum) -> float:
        """Settled bulk volume [m^3] (for a solid fill, at the assumed packing fraction)."""
        return self.bulk_fill_ratio * drum.volume

    def seed_count(self, drum: Drum, particle_volume) -> int:
        """Number of particles of volume `particle_volume` [m^3] for this fill (rounded)."""
        v = _num("particle volume", particle_volume)
        solid = (self.bulk_volume(drum) * self.packing_fraction if self.basis == "bulk"
                 else self.fill_ratio * drum.volume)
        n = int(round(solid / v))
        if n < 1:
            raise InputError(f"drum.fill_ratio: {self.fill_ratio:g} of a {drum.volume:.3g} m^3 drum holds "
                             f"no particle of {v:.3g} m^3")
        return n

    def bulk_density(self, particle_density) -> float:
        """Settled bulk density phi * rho_particle [kg/m^3]."""
        return self.packing_fraction * _num("particle density", particle_density)

    def fill_ratio_of(self, drum: Drum, count, particle_volume) -> float:
        """Fill ratio of `count` particles at this packing fraction [-]."""
        return count * _num("particle volume", particle_volume) / self.packing_fraction / drum.volume

    def check_count(self, drum: Drum, count, particle_volume) -> None:
        """Raise InputError when `count` particles do not fit the drum at this packing."""
        if isinstance(count, bool) or int(count) != count or count < 1:
            raise InputError(f"particles.count: {count!r} must be a positive whole number")
        f = self.fill_ratio_of(drum, count, particle_volume)
        if f >= 1.0:
            cap = int(drum.volume * self.packing_fraction / particle_volume)
            raise InputError(f"particles.count: {int(count)} seeds need {f:.2f} of the drum's volume at "
                             f"packing fraction {self.packing_fraction:g}; at most {cap} fit")

    def surface_offset(self, drum: Drum) -> float:
        """Height of the settled, flat bed surface above the drum axis [m] (negative below it), at
        the settled bulk fill (`bulk_fill_ratio`: for a solid fill, at the assumed packing)."""
        return bed_surface_offset(self.bulk_fill_ratio, drum.radius)

    def to_dict(self) -> dict:
        return {"fill_ratio": self.fill_ratio, "packing_fraction": self.packing_fraction,
                "basis": self.basis, "bulk_fill_ratio": self.bulk_fill_ratio,
                "solid_fraction": self.solid_fraction, "notes": list(self.notes)}


def bed_surface_offset(fill_ratio, radius) -> float:
    """Signed distance d [m] of a flat bed surface from the axis for a fill ratio (cross-section).

    Solves (R^2 (pi - acos(d/R)) + d sqrt(R^2 - d^2)) / (pi R^2) = fill (circular segment).
    """
    from scipy.optimize import brentq
    f = _num("fill_ratio", fill_ratio)
    R = _num("radius", radius)
    if not f < 1:
        raise InputError(f"fill_ratio: {f:g} must be below 1")

    def below(d):
        return (R * R * (math.pi - math.acos(d / R)) + d * math.sqrt(R * R - d * d)) / (math.pi * R * R) - f
    return brentq(below, -R, R, xtol=1e-15 * R)


def study_drum(**changes) -> Drum:
    """The study's drum and baseline (data/simulation_settings.toml, data/target_angle.toml):
    150 x 200 mm, 10 r/min, 304 stainless wall; front cap PMMA, back cap of the wall material."""
    from seedcal import data
    d = data.load_properties("simulation_settings")["drum"]
    c = data.load_properties("target_angle")["conditions"]
    args = dict(diameter=d["inner_diameter_mm"] / 1e3, length=d["axial_length_mm"] / 1e3,
                rpm=c["speed_rpm"], wall_material=c["wall"])
    args.update(changes)
    return Drum(**args)


def study_filling(packing_fraction=0.50) -> Filling:
    """The study's baseline fill, 30 % (data/target_angle.toml), at `packing_fraction`."""
    from seedcal import data
    c = data.load_properties("target_angle")["conditions"]
    return Filling(fill_ratio=c["fill_percent"] / 100.0, packing_fraction=packing_fraction)
