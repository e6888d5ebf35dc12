"""The barrel robots of docs/model.md: the controller and the two models.

- `neuron`: the rate-encoding neuron and the damped-spring actuator it drives;
- `fixed_rod`: model A, the barrel clamped and one rod at a fixed angle (`FixedRod`);
- `rolling`: model B, the barrel rolling without slipping with K rods (`Barrel`);
- `tables`: their parameters' defaults, constraints, units and names and their
  state names, without JAX (the registry and `phasejax validate` read them).

Importing the package imports no JAX; the model classes are imported on first use.
"""

from __future__ import annotations

from ..._lazy import lazy_attributes

_LAZY = {"Barrel": ".rolling", "BarrelParams": ".rolling", "FixedRod": ".fixed_rod",
         "FixedRodParams": ".fixed_rod"}

__getattr__, __dir__ = lazy_attributes(__name__, _LAZY, globals())

__all__ = ["Barrel", "BarrelParams", "FixedRod", "FixedRodParams"]
