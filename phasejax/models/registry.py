"""The built-in models, by the names the command line and job files use: one table, without JAX.

Each name maps to what `get_model` makes of it — a class named as
``module:Class`` (relative to `phasejax.models`, imported on first use) and
the keyword arguments it is made with — and to what `spec` answers about it
without importing that class: its parameters' defaults and constraints and its
state names. `MODEL_NAMES` is the table's names in order.
"""

from __future__ import annotations

import dataclasses
import importlib
import math

from .barrel import tables


@dataclasses.dataclass(frozen=True, eq=False)
class BuiltIn:
    """One built-in model: ``model_class(**kwargs)``, and its JAX-free description."""

    model_class: str  # "module:Class", the module relative to phasejax.models
    kwargs: dict
    defaults: dict[str, float]
    constraints: dict[str, str]
    state_names: tuple[str, ...]

    def build(self):
        """A new model object (imports its class, and with it JAX)."""
        module, _, class_name = self.model_class.partition(":")
        return getattr(importlib.import_module(module, __package__), class_name)(**self.kwargs)


#: name -> built-in model, in the order the command line lists them.
BUILT_IN = {
    "fixed_rod": BuiltIn(".barrel.fixed_rod:FixedRod", {},
                         tables.FIXED_ROD_DEFAULTS, tables.FIXED_ROD_CONSTRAINTS, tables.FIXED_ROD_STATE_NAMES),
    "barrel1": BuiltIn(".barrel.rolling:Barrel", {"rod_angles": (0.0,)},
                       tables.BARREL_DEFAULTS, tables.BARREL_CONSTRAINTS, tables.barrel_state_names(1)),
    "barrel2": BuiltIn(".barrel.rolling:Barrel", {"rod_angles": (0.0, math.pi / 2)},
                       tables.BARREL_DEFAULTS, tables.BARREL_CONSTRAINTS, tables.barrel_state_names(2)),
}

MODEL_NAMES = tuple(BUILT_IN)
