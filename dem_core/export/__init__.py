"""Export a drum case (and so a calibrated parameter set) for other codes: CSV, LIGGGHTS, Yade.

``export_case(config, calibration=None, calibration_warning=None) -> DrumCase`` resolves what a `seedcal simulate` run of
`config` would use: the drum (`dem_core.drum.Drum`), the materials and contact pairs
(`dem_core.materials.InteractionTable`, calibrated values applied), the clump templates
(`dem_core.filling.particle_templates`, drawn from the same seed as the simulation, so the same
templates), the particle count, the time step (the engine's own choice for ``time.dt_s =
"auto"``: an `Engine` is built on one body per template to get it) and the step counts of the
phases (fill, spin-up, turning, one angle frame every ``angle.frame_every_s``, the arithmetic of
`dem_core.simulate.simulate_drum`). Writers:

- `write_csv(case, out_dir)`: ``materials.csv`` (name, role, density [kg/m^3], shear modulus
  [Pa], Poisson's ratio [-], Young's modulus [Pa]), ``pairs.csv`` (pair, static_friction,
  rolling_friction, restitution), ``templates.csv`` (per clump template: spheres, mass [kg],
  principal inertia [kg m^2], volume [m^3], bounding radius [m], share of the bodies),
  ``template_<k>.csv`` (x, y, z, r [m] in the principal body frame, `dem_core.shapes`
  format), ``drum.csv`` (key, value, units), ``config.toml`` (the resolved configuration).
- `write_liggghts(case, out_dir)`: a runnable LIGGGHTS-PUBLIC 3.8 deck ``in.drum`` with the
  drum as STL meshes written here (``drum_wall.stl``: a triangulated cylinder; ``drum_back.stl``,
  ``drum_front.stl``: the end caps, unless periodic), the clump sphere files
  (``template_<k>.txt``) and the same configuration. Materials are atom types (1 = the
  particles, then the wall and cap materials), ``fix property/global`` matrices, Hertz-Mindlin
  with ``tangential history rolling_friction cdt``, ``fix mesh/surface`` + ``fix wall/gran``,
  the rotation by ``fix move/mesh`` (``rotate/variable``, a linear ramp over the spin-up,
  then ``rotate`` at the drum's period), insertion by ``fix insert/rate/region`` of
  ``particletemplate/multisphere`` (or ``/sphere``) templates, ``fix multisphere`` (or
  ``nve/sphere``), gravity along -y, the time step, and a ``dump custom`` of ``id x y z vx vy
  vz radius`` every angle frame that `dem_core.dumps.read_liggghts` and the angle estimator
  read (the coordinates are seedcal's: axis z, 0 <= z <= length, gravity along -y).
- `write_yade(case, out_dir)`: a Yade script ``drum_yade.py`` (same materials, pair friction,
  damping, clumps, STL drum and seedcal's own initial bed; NO rolling friction: see its
  docstring); periodic slices are refused.

Where the two codes differ, the deck says so in a comment and `ExportResult.notes` lists it:

- rolling friction: seedcal's default is EDEM's standard model (the study's); LIGGGHTS has no
  such model, the deck uses ``rolling_friction cdt`` (its lever is R*, it acts on the relative
  angular velocity, against walls on the absolute one). ``engine.rolling_model = "cdt"`` makes
  seedcal run the same law (the benchmark does).
- the Coulomb limit: LIGGGHTS 3.8 truncates the spring (seedcal's
  ``liggghts_truncate_spring``, old name ``truncate_spring``); seedcal's default
  ``coulomb_capped`` and ``total_force`` have no LIGGGHTS counterpart.
- ``engine.clip_attractive = true`` is written as ``limitForce on``.
- periodic slices: LIGGGHTS gets a periodic boundary in z (``boundary f f p``), as seedcal's
  engine has (``EngineConfig.period_z_m``). LIGGGHTS cannot insert bodies into a slice that is
  not longer than their bounding diameter (plus a sphere): such a slice is refused
  (`InputError` naming ``drum.length_m``; smoke's 20 mm slice of 21 mm seeds is one).
- filling: LIGGGHTS inserts the configured count (``particles.count``, or the count of the
  assumed packing fraction for ``auto``) in waves (``fix insert/rate/region`` into a box in the
  upper drum, one wave falling out of the box before the next: random insertion of the whole
  count at once jams far below it with LIGGGHTS's bounding spheres) and lets it settle for at
  least `settle_s` after the last wave, so its fill can last longer than ``time.fill_s``;
  seedcal places the whole count at once (``auto``: overfilled by
  `dem_core.filling.FILL_OVERFILL`, settled and trimmed to the fill ratio). Set
  ``particles.count`` for identical counts.
- the wall is a polygon of `segments` facets (its largest gap to the true cylinder is stated).

LIGGGHTS limits Young's moduli to 5 MPa..1 GPa unless told otherwise; the deck says
``soft_particles yes`` / ``hard_particles yes`` where a material lies outside.

The package, by concern: `case` (the resolved case), `stl`, `files` (CSV and what the
writers share), `liggghts`, `yade` (its script's text is `yade_script.txt`).
"""
from __future__ import annotations

from dem_core.export.case import (
    FORMATS,
    DrumCase,
    ExportResult,
    export_case,
)
from dem_core.export.files import write_csv
from dem_core.export.liggghts import (
    contact_model,
    liggghts_deck,
    material_commands,
    multisphere_template,
    sphere_file,
    write_liggghts,
)
from dem_core.export.stl import cylinder_stl, disc_stl
from dem_core.export.yade import write_yade
from seedcal.errors import InputError

__all__ = ["DrumCase", "ExportResult", "export_case", "write_csv",
           "write_liggghts", "liggghts_deck", "export", "cylinder_stl", "disc_stl", "contact_model",
           "material_commands", "multisphere_template", "sphere_file", "write_yade", "FORMATS"]


def export(config=None, to="liggghts", out_dir=".", *, calibration=None, calibration_warning=None,
           **options) -> ExportResult:
    """`export_case` + the writer of `to` (liggghts, csv or yade)."""
    if to not in FORMATS:
        raise InputError(f"--to {to!r}: not one of {', '.join(FORMATS)}")
    case = export_case(config, calibration=calibration, calibration_warning=calibration_warning)
    if to == "csv":
        if options:
            raise InputError(f"csv export takes no options ({', '.join(options)})")
        return write_csv(case, out_dir)
    if to == "yade":
        return write_yade(case, out_dir, **options)
    return write_liggghts(case, out_dir, **options)
