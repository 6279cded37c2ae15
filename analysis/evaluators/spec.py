"""The options of an evaluator's text form, ``KIND[:ARG][,key=value...]`` (`analysis.evaluators.registry`),
that more than one kind takes."""
from __future__ import annotations

from seedcal.errors import InputError

__all__ = ["noise_option"]


def noise_option(options: dict, kind: str) -> float | None:
    """Pop ``noise=SD`` [deg] from the options of ``KIND[,noise=SD]`` (study, synthetic); None when absent."""
    if "noise" not in options:
        return None
    raw = options.pop("noise")
    try:
        return float(raw)
    except ValueError:
        raise InputError(f"--evaluator {kind},noise={raw}: noise must be a number [deg]") from None
