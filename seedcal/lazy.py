"""Package attributes imported on first use (PEP 562), for the packages' small public surfaces.

``analysis`` and ``dem_core`` list their public names and the module of each; importing the
package then costs nothing (no statsmodels, no Numba), and ``analysis.fit_response_surface``
imports `analysis.stats.rsm` the first time it is read.
"""
from __future__ import annotations

import importlib

__all__ = ["lazy_exports"]


def lazy_exports(package: str, public: dict, namespace: dict):
    """(``__getattr__``, ``__dir__``) for the module `package` whose globals are `namespace`:
    each name of `public` (name -> defining module) is imported on first access and kept."""
    def __getattr__(name):
        module = public.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        namespace[name] = value   # the next access skips this function
        return value

    def __dir__():
        return sorted(set(namespace) | set(public))
    return __getattr__, __dir__
