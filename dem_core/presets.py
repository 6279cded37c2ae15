"""Simulation presets and configuration of the drum (`seedcal simulate`): data, schema, loader.

The presets (`paper`, `reference`, `quick`, `smoke`) are DATA in ``dem_core/presets.toml``; this
module holds their schema (`SCHEMA`: every key, its type, units and meaning, documented for users
in docs/simulate-config.md) and the loader `load_config`:

    defaults  ->  preset (and the presets it `inherits`)  ->  config file  ->  --set NAME=VALUE

each later source overriding the earlier, every key checked against the schema (an unknown key
is an error naming it, with the closest known key). Keys are dotted, ``section.key``
(``drum.rpm``, ``time.dt_s``); two sections hold named entries: ``materials.<name>.<field>``
(``materials.seed.shear_modulus``) and ``pairs.<a>-<b>.<field>`` (``pairs.seed-304.rolling_friction``),
with the field names of `dem_core.materials` (`InteractionTable.set` takes ``<name>.<field>``).

The value ``"study"`` (where `STUDY_VALUES` lists the key) takes the study's number from data/
through `seedcal.data`, so no published number is typed into a preset; ``"auto"`` (where the
schema allows it) leaves the choice to the engine (time step, particle count, threads).

A config file is TOML in the same layout, at top level (``[drum]``, ``[time]``, ...), with an
optional ``preset = "quick"`` to start from. A ``--set`` value is read as a TOML value (``15``,
``0.3``, ``true``, ``[1.0, 2.0]``, ``"ABS"``), or as a bare string when it is not one
(``--set drum.wall=ABS``).
"""
from __future__ import annotations

import difflib
import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources

from seedcal.errors import InputError
from seedcal.provenance import config_hash as _hash
from seedcal.results import SummaryMixin

__all__ = ["SCHEMA", "STUDY_VALUES", "PRESETS", "Key", "SimulationConfig", "load_config",
           "preset_names", "parse_set", "schema_table", "measured_offset"]

_MATERIAL_FIELDS = ("poisson_ratio", "density", "shear_modulus")
_PAIR_FIELDS = ("static_friction", "rolling_friction", "restitution")
_DYNAMIC = {"materials": _MATERIAL_FIELDS, "pairs": _PAIR_FIELDS}
_TOP = ("description", "simplifies")


@dataclass(frozen=True)
class Key:
    """One configuration key: `kind` (float, int, bool, str, floats), `units`, `doc`,
    `choices` (allowed strings), `special` (allowed sentinel strings: "study", "auto", ...),
    `low`/`high` bounds (inclusive unless `open_low`/`open_high`)."""

    kind: str
    units: str
    doc: str
    choices: tuple = ()
    special: tuple = ()
    low: float | None = None
    high: float | None = None
    open_low: bool = False
    open_high: bool = False


def _k(kind, units, doc, **kw):
    return Key(kind, units, doc, **kw)


# Keys added after runs were committed, at the value that reproduces those runs bit for bit: left
# out of the configuration hash at that value, so a committed baseline stays the preset's run.
HASH_NEUTRAL = {"drum.fill_basis": "bulk", "drum.caps_turn": True, "drum.wall_facets": 0,
                "engine.wall_rolling": "own"}

def config_hash(values) -> str:
    """The hash of a configuration's flat values (`seedcal.provenance.config_hash`), the keys at
    their `HASH_NEUTRAL` value left out."""
    return _hash({k: v for k, v in dict(values).items() if not (k in HASH_NEUTRAL and v == HASH_NEUTRAL[k])})


SCHEMA = {
    "description": _k("str", "", "One line: what the preset is."),
    "simplifies": _k("str", "", "What the preset simplifies against the study's set-up."),
    # drum
    "drum.diameter_m": _k("float", "m", "Inner diameter of the drum.", special=("study",), low=0, open_low=True),
    "drum.length_m": _k("float", "m", "Inner axial length (the slice length when periodic).", special=("study",), low=0, open_low=True),
    "drum.rpm": _k("float", "r/min", "Rotation speed (> 0).", special=("study",), low=0, open_low=True),
    "drum.wall": _k("str", "", "Material of the cylindrical wall: 304, Q235, ABS or a user material.", special=("study",)),
    "drum.front_cap": _k("str", "", "Material of the front end cap (camera side); PMMA = transparent cover."),
    "drum.back_cap": _k("str", "", "Material of the back end cap; \"wall\" = the wall material.", special=("wall",)),
    "drum.periodic": _k("bool", "", "Axial slice of a long drum: a periodic axial boundary with period drum.length_m instead of end caps (bodies leaving one end come back through the other and touch across it); needs angle.slab = all."),
    "drum.direction": _k("int", "", "Sense of rotation about +z: 1 counter-clockwise seen from the front, -1 clockwise.", choices=(1, -1)),
    "drum.fill_ratio": _k("float", "-", "With drum.fill_basis = bulk: settled bulk volume of the seeds over the drum's inner volume (0 < f < 1); with solid: the seeds' own volume over the drum's inner volume (0 < f < drum.packing_fraction).", special=("study",), low=0, high=1, open_low=True, open_high=True),
    "drum.packing_fraction": _k("float", "-", "Solid volume over bulk volume of the settled bed (seed count from the fill ratio).", low=0, high=0.74, open_low=True, open_high=True),
    "drum.fill_basis": _k("str", "", "What drum.fill_ratio measures: bulk (settled bulk volume over drum volume) or solid (the seeds' own volume over drum volume; the bed is then filled to that seed count, untrimmed).", choices=("bulk", "solid")),
    "drum.caps_turn": _k("bool", "", "The end caps turn with the drum (true) or stand still (false)."),
    "drum.wall_facets": _k("int", "", "0: the wall is a smooth cylinder; N >= 3: a regular N-gon of flat facets with its vertices on the cylinder, as an STL mesh of the drum is.", low=0, high=100000),
    # particles
    "particles.shape": _k("str", "", "seed (multi-sphere clump of the study's seed) or sphere.", choices=("seed", "sphere")),
    "particles.spheres_per_seed": _k("int", "", "Spheres per seed clump (1..64; the study: 32).", low=1, high=64),
    "particles.size": _k("str", "", "measured: sizes sampled from the study's L/W/T spread; mean: every seed the mean seed.", choices=("measured", "mean")),
    "particles.size_variants": _k("int", "", "Distinct clump templates drawn from the size spread.", low=1, high=1000),
    "particles.sphere_diameter_m": _k("float", "m", "Sphere diameter when shape = sphere.", low=0, open_low=True),
    "particles.count": _k("int", "", "Number of particles; auto: from fill_ratio and packing_fraction.", special=("auto",), low=1),
    "particles.material": _k("str", "", "Material of the particles."),
    # interactions
    "interactions.pairs": _k("str", "", "Default pair properties: calibrated (the study's final values) or single_factor (its sweep baseline).", choices=("calibrated", "single_factor")),
    # time
    "time.dt_s": _k("float", "s", "Time step; auto: the engine's recommended step; study: the study's 1.5 us.", special=("auto", "study"), low=0, open_low=True),
    "time.safety": _k("float", "-", "Fraction of min(Rayleigh time, Hertz time / 10) taken when dt_s = auto.", low=0, high=1, open_low=True),
    "time.fill_s": _k("float", "s", "Insertion and settling time before the drum turns.", low=0),
    "time.spin_up_s": _k("float", "s", "Linear ramp of the drum from rest to rpm.", low=0),
    "time.duration_s": _k("float", "s", "Simulated time with the drum turning (after fill_s).", special=("study",), low=0, open_low=True),
    # engine
    "engine.rolling_model": _k("str", "", "Rolling friction: edem_standard (the study's EDEM), edem_rvd, cdt (LIGGGHTS).", choices=("edem_standard", "edem_rvd", "cdt")),
    "engine.wall_rolling": _k("str", "", "Rolling friction at a wall (the drum's turning wall and caps): on the seed's own angular velocity (own: EDEM's and LIGGGHTS's convention, a seed turning with the drum meets a rolling torque) or on it relative to the wall's rotation (relative).", choices=("own", "relative")),
    "engine.tangential_limit": _k("str", "", "Coulomb limit of the tangential force: coulomb_capped (spring + damping never above mu_s max(F_n, 0)), liggghts_truncate_spring (LIGGGHTS 3.8; old name truncate_spring) or total_force (Luding).", choices=("coulomb_capped", "liggghts_truncate_spring", "truncate_spring", "total_force")),
    "engine.clip_attractive": _k("bool", "", "Clip the damped normal force at zero."),
    "engine.gravity_m_s2": _k("floats", "m/s^2", "Gravity vector (the drum convention: axis z, gravity along -y)."),
    "engine.threads": _k("int", "", "Numba threads; auto: the engine's choice.", special=("auto",), low=1),
    # angle
    "angle.method": _k("str", "", "Free-surface estimator: highest (highest sphere per column) or occupancy (grid threshold).", choices=("highest", "occupancy")),
    "angle.central_fraction": _k("float", "-", "Fraction of the chord used for the line fit (wall regions excluded).", low=0, high=1, open_low=True),
    "angle.slab": _k("str", "", "front: only the layer behind the front cap (what a camera sees); all: the whole drum.", choices=("front", "all")),
    "angle.slab_thickness_m": _k("float", "m", "Thickness of the front slab.", low=0, open_low=True),
    "angle.frame_every_s": _k("float", "s", "Simulated time between angle frames.", low=0, open_low=True),
    # output
    "output.dump_times_s": _k("floats", "s", "Times of particle dumps (CSV), counted from the start of turning as the angle series; the last frame is always dumped."),
    "output.vtk": _k("bool", "", "Also write the dumps as VTK polydata (ParaView)."),
    "output.snapshots": _k("bool", "", "PNG snapshots of the cross-section at the start and the end."),
    "output.checkpoint_every_s": _k("float", "s", "Simulated time between checkpoints, while filling and while turning (0: none).", low=0),
    # run
    "run.seed": _k("int", "", "Random seed (filling, sizes, orientations).", low=0),
}

# Dynamic keys (documented once each)
DYNAMIC_SCHEMA = {
    "materials.<name>.poisson_ratio": _k("float", "-", "Poisson's ratio of a material (overrides data/materials.toml)."),
    "materials.<name>.density": _k("float", "kg/m^3", "Density of a material."),
    "materials.<name>.shear_modulus": _k("float", "Pa", "Shear modulus of a material (e.g. the seed's scaled for speed)."),
    "pairs.<a>-<b>.static_friction": _k("float", "-", "Static friction coefficient of a pair (seed-seed, seed-304, ...)."),
    "pairs.<a>-<b>.rolling_friction": _k("float", "-", "Rolling friction coefficient of a pair."),
    "pairs.<a>-<b>.restitution": _k("float", "-", "Coefficient of restitution of a pair (0 < e <= 1)."),
}

# "study" values: (data set, key path, factor to SI)
STUDY_VALUES = {
    "drum.diameter_m": ("simulation_settings", ("drum", "inner_diameter_mm"), 1e-3),
    "drum.length_m": ("simulation_settings", ("drum", "axial_length_mm"), 1e-3),
    "drum.rpm": ("target_angle", ("conditions", "speed_rpm"), 1.0),
    "drum.wall": ("target_angle", ("conditions", "wall"), None),
    "drum.fill_ratio": ("target_angle", ("conditions", "fill_percent"), 1e-2),
    "time.dt_s": ("simulation_settings", ("time_step_s",), 1.0),
    "time.duration_s": ("simulation_settings", ("duration_s",), 1.0),
}


def _presets_file():
    return resources.files("dem_core") / "presets.toml"


def _load_presets() -> dict:
    with _presets_file().open("rb") as fh:
        return tomllib.load(fh)


PRESETS = ("paper", "reference", "quick", "smoke")


def preset_names() -> list:
    """Names of the presets defined in presets.toml."""
    return [k for k in _load_presets() if k != "defaults"]


# --- flattening and checking --------------------------------------------------------------
def _suggest(key):
    close = difflib.get_close_matches(key, list(SCHEMA) + ["materials.seed.shear_modulus",
                                                           "pairs.seed-seed.static_friction"], n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _flatten(tree: dict, where: str, allow_meta=()) -> dict:
    """Nested TOML tables -> {dotted key: value}; unknown keys raise InputError naming them."""
    out = {}
    for k, v in tree.items():
        if k in allow_meta:
            continue
        if k in _DYNAMIC:
            if not isinstance(v, dict):
                raise InputError(f"{where}: '{k}' must be a table of [{k}.<name>] entries")
            for name, fields in v.items():
                if not isinstance(fields, dict):
                    raise InputError(f"{where}: '{k}.{name}' must be a table of fields")
                for f, val in fields.items():
                    out[f"{k}.{name}.{f}"] = val
        elif isinstance(v, dict):
            for kk, vv in v.items():
                if isinstance(vv, dict):
                    raise InputError(f"{where}: unknown table '{k}.{kk}'{_suggest(k + '.' + kk)}")
                out[f"{k}.{kk}"] = vv
        else:
            out[k] = v
    for key in out:
        _key_spec(key, where)
    return out


def _key_spec(key: str, where: str) -> Key:
    if key in SCHEMA:
        return SCHEMA[key]
    section, _, rest = key.partition(".")
    if section in _DYNAMIC:
        name, dot, fld = rest.rpartition(".")
        if not dot or not name:
            raise InputError(f"{where}: key {key!r} must look like '{section}.<name>.<field>'")
        if fld not in _DYNAMIC[section]:
            raise InputError(f"{where}: unknown field {fld!r} in {key!r}; known: {', '.join(_DYNAMIC[section])}")
        units = {"density": "kg/m^3", "shear_modulus": "Pa"}.get(fld, "-")
        if section == "materials":
            if fld == "poisson_ratio":
                return Key("float", units, "", low=-1, high=0.5, open_low=True, open_high=True)
            return Key("float", units, "", low=0, open_low=True)
        if fld == "restitution":
            return Key("float", "-", "", low=0, high=1, open_low=True)
        return Key("float", "-", "", low=0)
    raise InputError(f"{where}: unknown key {key!r}{_suggest(key)}")


def _check_value(key: str, value, spec: Key, where: str):
    """The value converted to the key's kind, or InputError naming the key."""
    if isinstance(value, str) and value in spec.special:
        return value
    kind = spec.kind
    bad = f"{where}: {key} = {value!r}"
    if kind == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            extra = f" or one of {', '.join(map(repr, spec.special))}" if spec.special else ""
            raise InputError(f"{bad} is not a number{extra}")
        value = float(value)
        if not math.isfinite(value):
            raise InputError(f"{bad} is not finite")
    elif kind == "int":
        if isinstance(value, bool) or not (isinstance(value, int) or (isinstance(value, float) and value.is_integer())):
            extra = f" or one of {', '.join(map(repr, spec.special))}" if spec.special else ""
            raise InputError(f"{bad} is not a whole number{extra}")
        value = int(value)
    elif kind == "bool":
        if not isinstance(value, bool):
            raise InputError(f"{bad} must be true or false")
    elif kind == "str":
        if not isinstance(value, str) or not value.strip():
            raise InputError(f"{bad} must be a non-empty string")
    elif kind == "floats":
        if not isinstance(value, list) or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in value):
            raise InputError(f"{bad} must be a list of numbers")
        value = [float(x) for x in value]
        if not all(math.isfinite(x) for x in value):
            raise InputError(f"{bad} holds a non-finite number")
        if key == "engine.gravity_m_s2" and len(value) != 3:
            raise InputError(f"{bad} must be 3 numbers")
    if spec.choices and value not in spec.choices:
        raise InputError(f"{bad} is not one of {', '.join(map(str, spec.choices))}")
    if kind in ("float", "int"):
        if spec.low is not None and (value < spec.low or (spec.open_low and value == spec.low)):
            raise InputError(f"{bad} must be {'>' if spec.open_low else '>='} {spec.low:g}")
        if spec.high is not None and (value > spec.high or (spec.open_high and value == spec.high)):
            raise InputError(f"{bad} must be {'<' if spec.open_high else '<='} {spec.high:g}")
    return value


def parse_set(text: str):
    """``NAME=VALUE`` -> (name, value); the value read as TOML, else kept as a bare string."""
    name, eq, raw = str(text).partition("=")
    name, raw = name.strip(), raw.strip()
    if not eq or not name:
        raise InputError(f"--set {text!r}: expected NAME=VALUE (e.g. drum.rpm=15)")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return name, value


# --- the resolved configuration ---------------------------------------------------------
@dataclass(frozen=True, eq=False)
class SimulationConfig(SummaryMixin):
    """A fully resolved drum-simulation configuration.

    Attributes
    ----------
    preset : str or None
        The preset it started from.
    values : dict
        Every key (dotted) -> its value, "study" already replaced by the data's number.
    sources : dict
        Key -> where its value came from ("defaults", "preset paper", "file x.toml",
        "--set", "study: data/target_angle.toml conditions.speed_rpm").
    """

    preset: str | None
    values: dict
    sources: dict = field(default_factory=dict)

    def __getitem__(self, key):
        try:
            return self.values[key]
        except KeyError:
            raise InputError(f"unknown key {key!r}{_suggest(key)}") from None

    def get(self, key, default=None):
        return self.values.get(key, default)

    def section(self, name: str) -> dict:
        """The keys of one section, without the section prefix (e.g. section("drum")["rpm"])."""
        p = name + "."
        return {k[len(p):]: v for k, v in self.values.items() if k.startswith(p)}

    def material_overrides(self) -> list:
        """[(``<name>.<field>`` or ``<a>-<b>.<field>``, value)] for `InteractionTable.set`."""
        out = []
        for k, v in self.values.items():
            sec, _, rest = k.partition(".")
            if sec in _DYNAMIC:
                out.append((rest, v))
        return out

    def drum(self):
        """The `dem_core.drum.Drum` of this configuration."""
        from dem_core.drum import Drum
        d = self.section("drum")
        return Drum(diameter=d["diameter_m"], length=d["length_m"], rpm=d["rpm"], wall_material=d["wall"],
                    front_cap_material=d["front_cap"],
                    back_cap_material=None if d["back_cap"] == "wall" else d["back_cap"],
                    periodic=d["periodic"], direction=d["direction"], caps_turn=d["caps_turn"],
                    wall_facets=d["wall_facets"])

    def filling(self):
        """The `dem_core.drum.Filling` of this configuration."""
        from dem_core.drum import Filling
        return Filling(self["drum.fill_ratio"], self["drum.packing_fraction"], basis=self["drum.fill_basis"])

    def angle_slab(self):
        """The axial slab for the angle estimator [m], or None for the whole drum."""
        if self["angle.slab"] == "all":
            return None
        return self.drum().front_slab(self["angle.slab_thickness_m"])

    @property
    def hash_values(self) -> dict:
        """`values` without the keys at their `HASH_NEUTRAL` value: what identifies the run."""
        return {k: v for k, v in self.values.items()
                if not (k in HASH_NEUTRAL and v == HASH_NEUTRAL[k])}

    def config_hash(self) -> str:
        return config_hash(self.values)

    def to_dict(self) -> dict:
        """Nested like the TOML ({section: {key: value}}, materials/pairs one level deeper)."""
        out = {}
        for k, v in self.values.items():
            parts = k.split(".")
            if parts[0] in _DYNAMIC:
                parts = [parts[0], ".".join(parts[1:-1]), parts[-1]]
            node = out
            for p in parts[:-1]:
                node = node.setdefault(p, {})
            node[parts[-1]] = v
        return out

    def to_toml(self) -> str:
        """The configuration as a TOML file that `load_config(config_file=...)` reads back."""
        d = self.to_dict()
        lines = [f"# seedcal drum configuration (preset {self.preset!r}, hash {self.config_hash()})"]
        for k in _TOP:
            if k in d:
                lines.append(f"{k} = {_toml_value(d[k])}")
        for sec, body in d.items():
            if sec in _TOP:
                continue
            if sec in _DYNAMIC:
                for name, fields in body.items():
                    lines.append(f"\n[{sec}.\"{name}\"]")
                    lines += [f"{f} = {_toml_value(v)}" for f, v in fields.items()]
            else:
                lines.append(f"\n[{sec}]")
                lines += [f"{kk} = {_toml_value(v)}" for kk, v in body.items()]
        return "\n".join(lines) + "\n"

    def summary(self) -> str:
        lines = [f"Drum simulation configuration (preset {self.preset}, hash {self.config_hash()})"]
        for k, v in self.values.items():
            src = self.sources.get(k, "")
            lines.append(f"  {k:32s} {v!r:24s} {src}")
        return "\n".join(lines)


def _toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    s = str(v).replace("\\", "\\\\").replace('"', '\\"')
    return f'"{s}"'


def _study_value(key):
    from seedcal import data
    name, path, factor = STUDY_VALUES[key]
    node = data.load_properties(name)
    for p in path:
        node = node[p]
    return (node if factor is None else float(node) * factor), f"study: data/{name}.toml {'.'.join(path)}"


def _preset_chain(presets: dict, name: str) -> list:
    chain, seen = [], set()
    while name is not None:
        if name not in presets or name == "defaults":
            known = ", ".join(k for k in presets if k != "defaults")
            raise InputError(f"unknown preset {name!r}; known: {known}")
        if name in seen:
            raise InputError(f"preset {name!r}: circular 'inherits'")
        seen.add(name)
        chain.append(name)
        name = presets[name].get("inherits")
    return chain[::-1]


DEFAULT_PRESET = "smoke"   # the command line's preset when none is named


def load_config(preset: str | None = DEFAULT_PRESET, config_file=None, sets=(), seed=None) -> SimulationConfig:
    """Resolve a drum-simulation configuration (see the module docstring for the order).

    Parameters
    ----------
    preset : str or None
        A preset name (`preset_names()`); None: the file's ``preset`` key, else `DEFAULT_PRESET`
        for what the file leaves out (``cfg.preset`` is None when it leaves out nothing).
    config_file : path, optional
        A TOML file in the layout of docs/simulate-config.md.
    sets : iterable of str or (name, value)
        ``--set NAME=VALUE`` overrides.
    seed : int, optional
        Overrides ``run.seed`` (the command line's ``--seed``).
    """
    presets = _load_presets()
    values = _flatten(presets["defaults"], "presets.toml [defaults]")
    sources = {k: "defaults" for k in values}
    file_tree, file_name = None, None
    if config_file is not None:
        from pathlib import Path
        file_name = str(config_file)
        try:
            with open(Path(config_file), "rb") as fh:
                file_tree = tomllib.load(fh)
        except OSError as exc:
            raise InputError(f"{file_name}: cannot read ({exc.strerror or exc})") from None
        except tomllib.TOMLDecodeError as exc:
            raise InputError(f"{file_name}: not valid TOML ({str(exc).splitlines()[0]})") from None
        except UnicodeDecodeError as exc:   # a binary file
            raise InputError(f"{file_name}: not valid TOML (not UTF-8 text: byte {exc.start})") from None
        if preset is None and "preset" in file_tree:
            preset = file_tree["preset"]
            if not isinstance(preset, str):
                raise InputError(f"{file_name}: preset = {preset!r} must be a preset name")
    # no preset named and no `preset =` line (optional, docs/simulate-config.md): the values the
    # file leaves out come from the command line's default preset, not from the bare defaults
    # (which are no configuration: their description is empty)
    implicit = preset is None
    if implicit:
        preset = DEFAULT_PRESET
    if preset is not None:
        for name in _preset_chain(presets, preset):
            flat = _flatten(presets[name], f"presets.toml [{name}]", allow_meta=("inherits",))
            values.update(flat)
            sources.update({k: f"preset {name}" for k in flat})
    if file_tree is not None:
        flat = _flatten(file_tree, file_name, allow_meta=("preset",))
        values.update(flat)
        sources.update({k: f"file {file_name}" for k in flat})
    for item in sets:
        name, value = parse_set(item) if isinstance(item, str) else item
        _key_spec(name, "--set")
        values[name] = value
        sources[name] = "--set"
    if seed is not None:
        values["run.seed"] = seed
        sources["run.seed"] = "--seed"
    # check every value; "study" -> the data's number
    out = {}
    for key in sorted(values, key=_order):
        where = "--set" if sources[key] == "--set" else sources[key]
        spec = _key_spec(key, where)
        v = values[key]
        if isinstance(v, str) and v == "study":
            if key not in STUDY_VALUES:
                raise InputError(f"{where}: {key} = 'study' has no study value (known for: {', '.join(STUDY_VALUES)})")
            v, sources[key] = _study_value(key)
        out[key] = _check_value(key, v, spec, where)
    if implicit and not any(src.startswith("preset ") for src in sources.values()):
        preset = None   # a file that gives every key (`to_toml`) owes nothing to the preset
    cfg = SimulationConfig(preset=preset, values=out, sources={k: sources[k] for k in out})
    cfg.drum()      # validates the drum (rpm, diameter, materials) naming the setting
    cfg.filling()   # validates fill ratio and packing fraction
    if cfg["angle.slab"] == "front":
        if cfg["drum.periodic"]:
            raise InputError("angle.slab = 'front' needs a front cap, but drum.periodic = true has none "
                             "(set angle.slab = 'all')")
        cfg.angle_slab()
    return cfg


def _order(key):
    sections = ["description", "simplifies", "drum", "particles", "interactions", "materials", "pairs",
                "time", "engine", "angle", "output", "run"]
    head = key.split(".")[0]
    return (sections.index(head) if head in sections else len(sections), key)


def schema_table() -> list:
    """[(key, kind, units, allowed specials/choices, doc)] for the documentation."""
    rows = []
    for key, spec in list(SCHEMA.items()) + list(DYNAMIC_SCHEMA.items()):
        allowed = ", ".join(map(str, spec.choices + spec.special))
        rows.append((key, spec.kind, spec.units, allowed, spec.doc))
    return rows


# ---------------------------------------------------------------------------------------------
# measured distance of each preset from `reference` (issue 5's table): DATA, written by
# ``benchmarks/bench_presets.py --offsets RESULTS.json ... --write dem_core/preset_offsets.json``
def _offsets_file():
    return resources.files("dem_core") / "preset_offsets.json"


def measured_offset(preset: str) -> dict | None:
    """The measured difference of `preset`'s baseline angle from `reference`'s, or None.

    A record of ``dem_core/preset_offsets.json`` (``minus_reference_deg``, its SE where both
    presets have several packings, the packing seeds, both presets' regimes, the result files it
    came from, the command that wrote it). None where none is recorded, or where `preset` or
    `reference` has changed since the measurement (its config hash at the recorded seed is not
    the recorded one): an offset measured on another model is not this model's.
    """
    import json
    f = _offsets_file()
    if not f.is_file():
        return None
    with f.open() as fh:
        doc = json.load(fh)
    rec = doc.get("offsets", {}).get(preset)
    ref = doc.get("reference")
    if rec is None or ref is None:
        return None
    for name, r in ((preset, rec), ("reference", ref)):
        if load_config(name, seed=r["hash_seed"]).config_hash() != r["config_hash"]:
            return None
    return {**rec, "reference": ref, "measured": doc.get("measured", {})}
