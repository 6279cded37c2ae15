"""The drum case another code is given (`export_case`, `DrumCase`, `ExportResult`), calibration
values applied. Part of `dem_core.export` (its docstring describes the formats)."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np
import pandas as pd

from seedcal.errors import InputError
from seedcal.results import SummaryMixin

# the seedcal names of the law LIGGGHTS 3.8 runs (`dem_core.contact.hertz_mindlin`)
_LIGGGHTS_LIMITS = ("liggghts_truncate_spring", "truncate_spring")

FORMATS = ("liggghts", "csv", "yade")
DECK_NAME = "in.drum"
DUMP_NAME = "dump.drum"
_E_SOFT, _E_HARD = 5e6, 1e9  # LIGGGHTS-PUBLIC 3.8's Young's modulus checks [Pa]


def _f(v) -> str:
    """A float as LIGGGHTS reads it back exactly (shortest round-trip repr)."""
    return repr(float(v))


@dataclass(frozen=True, eq=False)
class DrumCase:
    """Everything a drum run of one configuration uses, resolved (see the module docstring).

    Attributes
    ----------
    config : SimulationConfig (calibrated values applied)
    drum : Drum; filling : Filling
    table : InteractionTable (without seedcal's stand-in end walls of a periodic slice)
    particles : ParticleSet (`templates`, the share of each, the density)
    n_particles : int, particles to insert (``particles.count`` or the count of the assumed
        packing fraction)
    dt_s : float, time step [s]
    steps : dict, fill, spin_up, turning, frame_every (step counts), total
    roles : dict, material name -> role (particle, wall, back_cap, front_cap)
    calibration : dict, key -> value applied from a calibration ({} without one)
    notes : tuple of str
    calibration_warning : str or None, set when the calibration did not reach its target: its
        values are then the closest achievable point, not calibrated ones (the caller reads it
        from the calibration folder: `analysis.calibration.files.unreachable_warning`)
    """

    config: object
    drum: object
    filling: object
    table: object
    particles: object
    n_particles: int
    dt_s: float
    steps: dict
    roles: dict
    calibration: dict = field(default_factory=dict)
    notes: tuple = ()
    calibration_warning: str | None = None

    @property
    def calibration_label(self) -> str:
        """What the applied values are: calibrated, or only the closest achievable point."""
        return "closest, not calibrated" if self.calibration_warning else "calibrated"

    @property
    def particle_material(self) -> str:
        return self.config["particles.material"]

    @property
    def materials(self) -> list:
        """Materials in atom-type order: the particles', then wall, back cap, front cap."""
        return list(self.roles)

    def template_shares(self) -> np.ndarray:
        """Share of the bodies of each template (equal shares: templates are drawn uniformly)."""
        k = len(self.particles.templates)
        return np.full(k, 1.0 / k)

    def to_dict(self) -> dict:
        return {"preset": self.config.preset, "config_hash": self.config.config_hash(),
                "drum": self.drum.to_dict(), "filling": self.filling.to_dict(),
                "materials": self.table.materials_frame().to_dict(orient="records"),
                "pairs": self.table.to_frame().to_dict(orient="records"),
                "templates": _templates_frame(self).to_dict(orient="records"),
                "n_particles": self.n_particles, "dt_s": self.dt_s, "steps": dict(self.steps),
                "roles": dict(self.roles), "calibration": dict(self.calibration),
                "calibration_label": self.calibration_label if self.calibration else None,
                "calibration_warning": self.calibration_warning, "notes": list(self.notes)}


@dataclass(frozen=True, eq=False)
class ExportResult(SummaryMixin):
    """What an export wrote.

    Attributes: to (liggghts or csv), out_dir, files (name -> path), case (`DrumCase`), notes,
    phases (LIGGGHTS only: the deck's step counts: fill, spin_up, timing, turning, and
    turning_starts_at, the step at which the drum starts to turn).
    """

    to: str
    out_dir: str
    files: dict
    case: DrumCase
    notes: tuple = ()
    phases: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        from seedcal.provenance import stamp
        c = self.case
        return {"to": self.to, "out_dir": self.out_dir,
                "files": {k: str(v) for k, v in self.files.items()},
                "preset": c.config.preset, "n_particles": c.n_particles,
                "n_spheres_per_particle": [t.n_spheres for t in c.particles.templates],
                "dt_s": c.dt_s, "steps": dict(c.steps),
                "materials": {m: {"atom_type": i + 1, "role": r} for i, (m, r) in enumerate(c.roles.items())},
                "calibration": dict(c.calibration), "case": c.to_dict(), "phases": dict(self.phases),
                "notes": list(self.notes),
                "provenance": stamp(c.config.hash_values, int(c.config["run.seed"]))}

    def to_frame(self) -> pd.DataFrame:
        """The files written: name, path."""
        return pd.DataFrame({"name": list(self.files), "path": [str(p) for p in self.files.values()]})

    def summary(self) -> str:
        c = self.case
        spheres = sorted({t.n_spheres for t in c.particles.templates})
        lines = [f"Export to {self.to} in {self.out_dir} (preset {c.config.preset}, hash {c.config.config_hash()})",
                 f"  {c.drum.summary()}",
                 f"  particles   {c.n_particles} x {c.particles.shape} ({'/'.join(map(str, spheres))} spheres, "
                 f"{len(c.particles.templates)} template(s))",
                 f"  time step   {c.dt_s:.4g} s; steps: fill {c.steps['fill']}, spin-up {c.steps['spin_up']}, "
                 f"turning {c.steps['turning']}",
                 "  materials   " + ", ".join(f"{m} ({r})" for m, r in c.roles.items())]
        if c.calibration:
            lines.append(f"  {c.calibration_label}  " + ", ".join(f"{k} = {v:.6g}" for k, v in c.calibration.items()))
        lines += [f"  wrote {p}" for p in self.files.values()]
        lines += [f"  note: {n}" for n in self.notes]
        return "\n".join(lines)

    def _repr_html_(self):
        import html
        return "<pre>" + html.escape(self.summary()) + "</pre>"


def _steps(cfg, dt) -> dict:
    """Step counts of the phases, as `dem_core.simulate.simulate_drum` rounds them."""
    from dem_core.simulate import phase_steps
    steps = phase_steps(cfg, dt)
    steps.pop("base")
    return steps


def _engine_time_step(cfg, table, walls, particles, material_id) -> float:
    """The engine's time step for this case: an `Engine` on one body per template (two bodies at
    least, as in a bed) decides it exactly as `simulate_drum`'s does."""
    from dem_core import simulate as S
    from dem_core.filling import ParticleSet, insert_bodies
    k = len(particles.templates)
    which = np.arange(max(k, 2), dtype=np.int32) % k
    one_each = ParticleSet(particles.templates, which, particles.shape, particles.sizes_m,
                           particles.volumes_m3, particles.density, particles.notes)
    drum = cfg.drum()
    state = insert_bodies(one_each, drum.radius, drum.length, np.random.default_rng(0),
                          materials=material_id)
    return S.build_engine(state, table, walls, S.engine_config(cfg)).dt_s


def export_case(config=None, *, calibration: Mapping | None = None, calibration_warning: str | None = None
                ) -> DrumCase:
    """Resolve the drum case of `config` (module docstring).

    Parameters
    ----------
    config : SimulationConfig, preset name or None (smoke)
    calibration : {configuration key: value}, optional
        A calibration's chosen settings (`analysis.calibration.files.chosen_settings` of a
        ``calibration.json``); they override the configuration's.
    calibration_warning : str, optional
        Said in the case's notes and every written file's header: the calibration did not
        reach its target (`analysis.calibration.files.unreachable_warning`).
    """
    from dem_core import presets
    from dem_core import simulate as S

    cfg = S.resolve_config(config)
    applied, warning = {}, calibration_warning
    if calibration is not None:
        if not isinstance(calibration, Mapping):
            raise InputError("calibration: expected {configuration key: value}")
        values, sources = dict(cfg.values), dict(cfg.sources)
        for key, v in calibration.items():
            values[key] = presets._check_value(key, v, presets._key_spec(key, "calibration"), "calibration")
            sources[key] = "calibration"
            applied[str(key)] = float(values[key])
        cfg = presets.SimulationConfig(preset=cfg.preset, values=values, sources=sources)
    drum, filling = cfg.drum(), cfg.filling()
    notes = [warning] if warning else []
    table = S.interaction_table(cfg, drum)       # the simulation's table (validates the materials)
    walls = S.drum_walls(drum)
    particle = cfg["particles.material"]
    # the simulation's first draws from its seed: the same templates
    particles = S.draw_templates(cfg, table, np.random.default_rng(int(cfg["run.seed"])))
    count = cfg["particles.count"]
    if count == "auto":
        count = filling.seed_count(drum, particles.mean_volume_m3)
        if filling.basis == "solid":
            notes.append(f"particles.count = auto: {count} particles (a solid fill of {filling.fill_ratio:g} of the "
                         f"drum's volume); seedcal and LIGGGHTS both insert this count")
        else:
            notes.append(f"particles.count = auto: {count} particles (fill ratio {filling.fill_ratio:g} at the assumed "
                         f"packing fraction {filling.packing_fraction:g}); seedcal overfills, settles and trims its bed "
                         f"to the fill ratio, LIGGGHTS inserts this count: set particles.count for identical counts")
    filling.check_count(drum, count, particles.mean_volume_m3)
    dt = cfg["time.dt_s"]
    dt = _engine_time_step(cfg, table, walls, particles, table.index(particle)) if dt == "auto" else float(dt)
    roles = {particle: "particle"}
    for mat, role in ((drum.wall_material, "wall"), (drum.back_cap, "back_cap"),
                      (drum.front_cap_material, "front_cap")):
        if drum.periodic and role != "wall":
            continue
        roles.setdefault(mat, role)
    mirror = getattr(S, "MIRROR_MATERIAL", "mirror")
    if drum.periodic and mirror in table.names:   # stand-in end walls of an older engine: not exported
        from dem_core.materials import InteractionTable
        keep = [m for m in table.materials if m.name != mirror]
        pairs = {(a, b): p for a, b, p in table.pairs() if mirror not in (a, b)}
        table = InteractionTable(keep, pairs, table.notes)
    if drum.periodic and len(walls) > 1:   # a seedcal without a periodic engine boundary
        notes.append("drum.periodic: this seedcal closes the slice with frictionless end walls (dem_core.simulate)")
    return DrumCase(config=cfg, drum=drum, filling=filling, table=table, particles=particles,
                    n_particles=int(count), dt_s=float(dt), steps=_steps(cfg, float(dt)), roles=roles,
                    calibration=applied, notes=tuple(notes), calibration_warning=warning)


def _templates_frame(case) -> pd.DataFrame:
    rows = []
    for k, (t, share) in enumerate(zip(case.particles.templates, case.template_shares())):
        rows.append({"template": k, "n_spheres": t.n_spheres, "mass_kg": t.mass, "inertia_xx_kg_m2": t.inertia[0],
                     "inertia_yy_kg_m2": t.inertia[1], "inertia_zz_kg_m2": t.inertia[2],
                     "volume_m3": float(case.particles.volumes_m3[k]), "bound_m": float(t.bound),
                     "share": float(share), "file": f"template_{k}.csv"})
    return pd.DataFrame(rows)


def _seedcal_bed(case: DrumCase):
    """(state, particles): the bed `dem_core.simulate.simulate_drum` starts from for this case
    and seed (`dem_core.simulate.initial_bed`), with the case's count (``particles.count = auto``:
    seedcal overfills and trims its own bed, so that one is not this)."""
    from dem_core import simulate as S
    count = None if case.config["particles.count"] != "auto" else case.n_particles
    return S.initial_bed(case.config, count=count)
