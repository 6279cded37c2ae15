"""The DEM drum as a campaign evaluator: ``dem[,preset=NAME][,config=FILE.toml][,drum.KEY=VALUE...]``.

``DrumEvaluator(params, seed)`` runs `dem_core.simulate.simulate_drum` with the preset (and an
optional config file in the layout of docs/simulate-config.md), the run's parameters as
``--set`` overrides (keys such as ``pairs.seed-304.rolling_friction``) and the run's own seed
as ``run.seed``, so each run of a campaign is its own packing and replicated points measure
the packing-to-packing scatter. Responses (all finite floats, as `doe.campaign` requires):

- ``angle_deg``: the dynamic angle of repose as `simulate_drum` reports it [deg];
- ``angle_mean_deg``, ``angle_std_deg`` [deg];
- ``slipping``: 1.0 when the bed slid on the wall as a block (its angle is then a wall-friction
  angle, not a dynamic angle of repose), else 0.0.

``default_response`` is ``angle_mean_deg``, the response `analysis.calibration.calibrate`
fits unless told otherwise: the study read its EDEM runs (Table 9) off "the seed accumulation
profile in the stable stage" (section 4.3.3), which is the steady mean, not the maximum before
collapse that defines its physical 38.6 deg. Over the four 17-run designs measured, its
packings also scatter less and its reduced quadratic predicts better (docs/drum-response.md).

Each run writes its outputs (angle series, snapshots, result.json) into the empty folder the
campaign gives it (``uses_run_dir``: ``DIR/runs/run-NNNNN``, `doe.campaign`); the folder is not
part of the evaluator's identity (config hash). Its checkpoint (``resume_files``) is kept when a
campaign killed during the run is resumed: the run goes on from it (`simulate_drum` checks that
it belongs to the same configuration) and ends with the uninterrupted run's result, bit for bit.

Drum settings held in every run (a drum condition: ``drum.wall``, ``drum.rpm``,
``drum.fill_ratio``, any configuration key) come from `with_settings` or spec options with a
dot (``dem,preset=smoke,drum.wall=ABS``); they are part of the identity, and the wall and joint
stages (`analysis.calibration.wall_rolling`, `analysis.calibration.joint`) set them per condition.
"""
from __future__ import annotations

from pathlib import Path

from analysis.study import study_parameters
from dem_core.simulate import CHECKPOINT_NAME
from seedcal.errors import InputError

__all__ = ["DrumEvaluator", "make_dem_evaluator", "DEFAULT_PRESET"]

DEFAULT_PRESET = "smoke"


class DrumEvaluator:
    """The drum simulation as ``evaluator(params, seed) -> {response: value}`` (module docstring).

    Parameters
    ----------
    preset : str
        A `dem_core.presets` preset (smoke, quick, reference, paper).
    config_file : path, optional
        TOML overrides (docs/simulate-config.md).
    parameters : sequence of str, optional
        Configuration keys a plan provides per run; default the study's free parameters
        (`analysis.study.study_parameters`: seed-304 rolling friction, seed-seed static and
        rolling friction).
    """

    kind = "dem"
    uses_run_dir = True  # doe.campaign passes run_dir=DIR/runs/run-NNNNN
    # kept there for a killed run's next attempt: the checkpoint, and the start snapshot, which a
    # run resumed while turning does not draw again (a fresh start or a filling one redraws it)
    resume_files = (CHECKPOINT_NAME, "snapshot_start.png")
    responses = ("angle_deg", "angle_mean_deg", "angle_std_deg", "slipping")
    default_response = "angle_mean_deg"   # as the study read its simulations (module docstring)
    # what each calibrated response is, for the calibration's notes and report
    response_descriptions = {
        "angle_mean_deg": "the steady mean of each run's angle series, as the study read its EDEM runs (Table 9: "
                          "'the seed accumulation profile in the stable stage'); the study's physical 38.6 deg is the "
                          "maximum before collapse, and the study matched the one to the other (--response angle_deg "
                          "fits the simulated maximum before collapse instead)",
        "angle_deg": "the dynamic angle as seedcal reports it: the mean maximum before collapse where the bed "
                     "avalanches (the physical target's definition), else the steady mean; its packings scatter "
                     "more than the steady mean's (docs/drum-response.md)",
    }

    settable = None  # any configuration key can be held (`with_settings`)

    def __init__(self, preset: str = DEFAULT_PRESET, config_file=None, parameters=None, settings=None):
        from dem_core.presets import load_config, parse_set
        self.preset = str(preset)
        self.config_file = None if config_file is None else str(config_file)
        # held drum settings; a text value is read as --set reads it (15 -> 15, ABS -> "ABS")
        self.settings = {str(k): (parse_set(f"{k}={v}")[1] if isinstance(v, str) else v)
                         for k, v in dict(settings or {}).items()}
        # InputError for an unknown preset, a bad file or a bad setting
        base = load_config(self.preset, self.config_file, sets=list(self.settings.items()))
        if parameters is None:
            parameters = [p.key for p in study_parameters()]
        self.parameters = tuple(str(p) for p in parameters)
        for key in self.parameters:  # an unknown key is named here (0.01: valid for friction and restitution)
            load_config(self.preset, self.config_file, sets=list(self.settings.items()) + [(key, 0.01)])
        self.parameter_kinds = {k: "numeric" for k in self.parameters}
        self.spec = f"dem,preset={self.preset}" + (f",config={self.config_file}" if self.config_file else "") + "".join(
            f",{k}={v}" for k, v in self.settings.items())
        # (hash_values: a key added later at its old behaviour leaves a campaign's identity as it was)
        self.config = {"evaluator": "dem", "preset": self.preset, "values": base.hash_values,
                       "parameters": list(self.parameters)}
        if self.settings:  # only then: the identity of campaigns without settings is unchanged
            self.config["settings"] = dict(self.settings)
        self.description = (f"seedcal's DEM drum, preset {self.preset}"
                            + (f" with {self.config_file}" if self.config_file else "")
                            + (f": {base['description']}" if base.get("description") else ""))
        self.offset_vs_reference_deg, offset_detail = _offset(self.preset, self.settings or self.config_file)
        self.fidelity = {"kind": "dem", "preset": self.preset, "offset_vs_reference_deg": self.offset_vs_reference_deg,
                         "offset_detail": offset_detail,
                         "statement": f"Parameters calibrated on the {self.preset} preset belong to that model "
                                      f"({base.get('simplifies') or 'see its description'}); they are not the "
                                      f"physical seed's parameters unless the preset reproduces the reference drum."}

    def __call__(self, params, seed: int, run_dir=None) -> dict:
        from dem_core.presets import load_config
        from dem_core.simulate import simulate_drum
        unknown = [k for k in params if k not in self.parameters]
        if unknown:
            raise InputError(f"dem evaluator: unknown parameter {unknown[0]!r} ({', '.join(self.parameters)})")
        cfg = load_config(self.preset, self.config_file,
                          sets=list(self.settings.items()) + [(k, float(v)) for k, v in params.items()], seed=int(seed))
        res = simulate_drum(cfg, out_dir=None if run_dir is None else Path(run_dir), progress=False)
        return {"angle_deg": float(res.angle_deg), "angle_mean_deg": float(res.angle_mean_deg),
                "angle_std_deg": float(res.angle_std_deg), "slipping": 1.0 if res.regime == "slipping" else 0.0}

    def slip_criterion(self, target_angle_deg=None):
        """The analytic slip criterion of this drum set-up (`dem_core.slip`) before any run."""
        from dem_core.presets import load_config
        from dem_core.simulate import drum_slip_criterion
        cfg = load_config(self.preset, self.config_file, sets=list(self.settings.items()))
        return drum_slip_criterion(cfg, target_angle_deg=target_angle_deg)

    def with_parameters(self, extra) -> "DrumEvaluator":
        """The same drum taking more configuration keys per run (e.g. a constant held by --fix)."""
        keys = list(self.parameters) + [str(k) for k in extra if str(k) not in self.parameters]
        return DrumEvaluator(self.preset, self.config_file, keys, self.settings)

    def with_settings(self, settings) -> "DrumEvaluator":
        """The same drum with configuration settings held in every run (e.g. ``drum.wall``)."""
        return DrumEvaluator(self.preset, self.config_file, self.parameters, {**self.settings, **dict(settings)})

    def __getstate__(self):
        return dict(self.__dict__)

    def __repr__(self) -> str:
        return f"<DrumEvaluator {self.spec}>"


def make_dem_evaluator(arg: str, options: dict) -> DrumEvaluator:
    """Factory for ``make_evaluator("dem[,preset=NAME][,config=FILE.toml]")``."""
    if arg:
        raise InputError(f"--evaluator dem:{arg}: the dem evaluator takes options, not an argument "
                         f"(dem,preset=NAME,config=FILE.toml)")
    options = dict(options)
    preset = options.pop("preset", DEFAULT_PRESET)
    config = options.pop("config", None)
    settings = {k: options.pop(k) for k in list(options) if "." in k}  # drum.wall=ABS, ...
    if options:
        raise InputError(f"--evaluator dem: unknown option {next(iter(options))!r} (preset, config, drum.KEY)")
    return DrumEvaluator(preset, config, settings=settings)


def _offset(preset, changed) -> tuple:
    """(the preset's measured offset from `reference` [deg] or None, a sentence saying what it
    is): dem_core/preset_offsets.json through `dem_core.presets.measured_offset`, which is
    None once either preset has changed since the measurement. Measured at the study's baseline
    with the preset's own settings, so not claimed for a drum changed by settings or a file."""
    from dem_core.presets import measured_offset
    if preset == "reference":
        return 0.0, "the reference preset is the yardstick itself"
    if changed:
        return None, (f"not known for these settings: the offset of {preset} from reference was measured only at the "
                      f"preset's own settings")
    rec = measured_offset(preset)
    if rec is None:
        return None, f"not known: no current measurement of {preset} against reference (dem_core/preset_offsets.json)"
    se = rec.get("minus_reference_se_deg")
    ref = rec["reference"]
    # an SE needs several packings of both presets: say which one has a single packing
    single = " and ".join(n for n, r in ((preset, rec), ("reference", ref)) if len(r["seeds"]) < 2)
    return rec["minus_reference_deg"], (
        f"{preset} - reference at the study's baseline: {rec['minus_reference_deg']:+.2f} deg"
        + (f" (SE {se:.2f})" if se is not None else f" (no SE: {single or 'a preset'} has one packing)")
        + f"; {preset}: {len(rec['seeds'])} packing(s), {', '.join(sorted(set(rec['regimes'])))}; reference: "
        f"{len(ref['seeds'])} packing(s), {', '.join(sorted(set(ref['regimes'])))}; measured "
        f"{rec['measured'].get('date', '?')} ({rec['measured'].get('command', '')})")

