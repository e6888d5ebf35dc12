"""The models: the interface every model implements, the barrel robots, and models by name.

`get_model(name)` returns a model by the names the CLI and configs use:
``fixed_rod`` (model A), ``barrel1`` (one rod) and ``barrel2`` (two
perpendicular rods), or a user's model class given as
``package.module:ClassName`` or ``path/to/file.py:ClassName``
(`loading.load_model`; docs/models.md).

The built-in models are one table, `registry.BUILT_IN`; their code is the
package `barrel` (docs/model.md). `MODEL_NAMES`, `ParameterError` and `spec`
(each model's parameters and state names) are available without importing
JAX; the model classes are imported on first use.
"""

from __future__ import annotations

from .._lazy import lazy_attributes
from ..errors import ParameterError
from . import spec
from .registry import BUILT_IN, MODEL_NAMES

_LAZY = {"AbstractModel": "._base", "AbstractParams": "._base", "Quantity": "._base",
         "Barrel": ".barrel.rolling", "BarrelParams": ".barrel.rolling", "FixedRod": ".barrel.fixed_rod",
         "FixedRodParams": ".barrel.fixed_rod"}

__getattr__, __dir__ = lazy_attributes(__name__, _LAZY, globals())


def get_model(name: str, field: str = "model"):
    """The model registered under `name` (one of `MODEL_NAMES`) or of the class `name` names
    (``module:Class``, ``file.py:Class``): an `AbstractModel`. `field` names the option or job
    field in the errors."""
    from .loading import is_model_spec, load_model

    if is_model_spec(name):
        return load_model(name, field)
    if name not in BUILT_IN:
        raise ParameterError(field, name, spec.allowed_models())
    return BUILT_IN[name].build()


__all__ = [
    "AbstractModel", "AbstractParams", "Quantity", "ParameterError", "Barrel", "BarrelParams",
    "FixedRod", "FixedRodParams", "get_model", "MODEL_NAMES", "spec",
]
