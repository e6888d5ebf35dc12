"""Periodic orbits: shooting, Floquet multipliers, continuation of branches.

- `shoot(model, params, state, period, winding)`: a periodic orbit by single or
  multiple shooting (Newton with optimistix, Jacobians by forward-mode autodiff
  through the diffrax solve);
- `floquet(model, params, orbit)`: monodromy matrix, multipliers, trivial
  multiplier error, stability;
- `continue_orbit(model, params, orbit, param, bounds)`: pseudo-arclength
  continuation with fold, period-doubling and torus points located;
- `seed_orbit(model, params, "1:1")`: the start taken from the attractor catalogue
  (`phasejax.attractors.orbits`: it runs the catalogue, which certifies with
  this package's shooting, so it is loaded on first use, not with the package);
- `continue_special_point` / `special_point_curves`: folds, period doublings,
  torus points and period-blowup ends continued in a second parameter
  (`SpecialCurve`).

Method and measured precision: docs/cycles.md.
"""

import importlib

from .continuation import Branch, BranchPoint, ContinuationOptions, continue_orbit
from .curves import CurveOptions, SpecialCurve, continue_special_point, relocate, special_point_curves
from .floquet import Floquet, floquet, monodromy
from .shooting import PeriodicOrbit, ShootingOptions, orbit_samples, shoot
from .special import SpecialPoint

#: names of the layer above (the attractor search), loaded on first use
_LAZY = {"find_entry": "phasejax.attractors.orbits", "seed_orbit": "phasejax.attractors.orbits"}


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "Branch",
    "BranchPoint",
    "ContinuationOptions",
    "CurveOptions",
    "Floquet",
    "PeriodicOrbit",
    "ShootingOptions",
    "SpecialCurve",
    "SpecialPoint",
    "continue_orbit",
    "continue_special_point",
    "find_entry",
    "floquet",
    "monodromy",
    "orbit_samples",
    "relocate",
    "seed_orbit",
    "shoot",
    "special_point_curves",
]
