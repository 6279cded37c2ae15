"""A test evaluator: the synthetic drum law (analysis/evaluators/synthetic.py) with a second
response 2 deg below it, named as the one a calibration fits (`default_response`), for the
tests that check which response the calibration stages use."""
from analysis.evaluators.synthetic import SyntheticDrumEvaluator

OFFSET_DEG = 2.0


class LowerAngle(SyntheticDrumEvaluator):
    """The synthetic law with a second response OFFSET_DEG below it, the one a calibration fits."""
    responses = ("angle_deg", "angle_lower_deg")
    default_response = "angle_lower_deg"

    def __call__(self, params, seed):
        out = super().__call__(params, seed)
        return {**out, "angle_lower_deg": out["angle_deg"] - OFFSET_DEG}

    def with_settings(self, settings):
        return LowerAngle(self.noise_sd, {**self.settings, **dict(settings)}, self.parameters)

    def with_parameters(self, extra):
        return LowerAngle(self.noise_sd, self.settings, list(self.parameters) + [k for k in extra if k not in self.parameters])

