"""Vector fields, parameters, symmetries and observables of the barrel robots.

`get_model(name)` returns a model by the names the CLI and configs use:
``fixed_rod`` (model A), ``barrel1`` (one rod) and ``barrel2`` (two
perpendicular rods).
"""

from __future__ import annotations

import math

from ._base import AbstractModel, AbstractParams, ParameterError
from .barrel import Barrel, BarrelParams
from .fixed_rod import FixedRod, FixedRodParams

_MODELS = {
    "fixed_rod": FixedRod,
    "barrel1": lambda: Barrel(rod_angles=(0.0,)),
    "barrel2": lambda: Barrel(rod_angles=(0.0, math.pi / 2)),
}

MODEL_NAMES = tuple(_MODELS)


def get_model(name: str) -> AbstractModel:
    """The model registered under `name` (one of `MODEL_NAMES`)."""
    try:
        return _MODELS[name]()
    except KeyError:
        raise ParameterError("model", name, f"one of {', '.join(MODEL_NAMES)}") from None


__all__ = [
    "AbstractModel", "AbstractParams", "ParameterError", "Barrel", "BarrelParams",
    "FixedRod", "FixedRodParams", "get_model", "MODEL_NAMES",
]
