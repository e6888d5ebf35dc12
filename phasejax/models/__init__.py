"""Vector fields, parameters, symmetries and observables of the barrel robots.

`get_model(name)` returns a model by the names the CLI and configs use:
``fixed_rod`` (model A), ``barrel1`` (one rod) and ``barrel2`` (two
perpendicular rods), or a user's model class given as
``package.module:ClassName`` or ``path/to/file.py:ClassName``
(`loading.load_model`; docs/models.md).

`MODEL_NAMES`, `ParameterError` and `spec` (each model's parameters and
state names) are available without importing JAX; the model classes are
imported on first use.
"""

from __future__ import annotations

import importlib
import math

from ..errors import ParameterError
from . import spec
from .spec import MODEL_NAMES

_LAZY = {"AbstractModel": "._base", "AbstractParams": "._base", "Quantity": "._base", "Barrel": ".barrel",
         "BarrelParams": ".barrel", "FixedRod": ".fixed_rod", "FixedRodParams": ".fixed_rod"}


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


def get_model(name: str, field: str = "model"):
    """The model registered under `name` (one of `MODEL_NAMES`) or of the class `name` names
    (``module:Class``, ``file.py:Class``): an `AbstractModel`. `field` names the option or job
    field in the errors."""
    from .loading import is_model_spec, load_model

    if is_model_spec(name):
        return load_model(name, field)
    from .barrel import Barrel
    from .fixed_rod import FixedRod

    models = {
        "fixed_rod": FixedRod,
        "barrel1": lambda: Barrel(rod_angles=(0.0,)),
        "barrel2": lambda: Barrel(rod_angles=(0.0, math.pi / 2)),
    }
    if name not in models:
        raise ParameterError(field, name, spec.allowed_models())
    return models[name]()


__all__ = [
    "AbstractModel", "AbstractParams", "ParameterError", "Barrel", "BarrelParams",
    "FixedRod", "FixedRodParams", "get_model", "MODEL_NAMES", "spec",
]
