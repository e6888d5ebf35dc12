"""Periodic orbits started from the attractor search: ``seed_orbit(model,
params, "1:1")`` takes the catalogue entry with that p:q label (direction +1
where there are two) as the guess and refines it by shooting;
`orbit_from_state` shoots from wherever one trajectory settles.

These sit above both the catalogue and shooting (`phasejax.cycles.shooting`,
which certification uses too); `phasejax.cycles` re-exports `seed_orbit` and
`find_entry` on first use."""

from __future__ import annotations

import numpy as np

from ..cycles.shooting import DEFAULT_SHOOTING, PeriodicOrbit, ShootingOptions, shoot
from ..errors import ParameterError
from ..models import AbstractModel
from .catalogue import catalogue as run_catalogue
from .mapping import MappingOptions, map_initial_conditions


def find_entry(cat, mode: str, direction: int = 1):
    """The catalogue entry labelled `mode`, preferring `direction`; a
    `ParameterError` naming the modes found if there is none."""
    matches = [a for a in cat.attractors if a.label == mode and a.kind.is_periodic and a.period]
    if not matches:
        found = sorted({a.label for a in cat.attractors if a.label and a.kind.is_periodic})
        allowed = f"one of the periodic modes found here: {', '.join(found)}" if found else \
            "a periodic mode, but the catalogue found none here"
        raise ParameterError("mode", mode, allowed)
    return next((a for a in matches if a.direction == direction), matches[0])


def seed_orbit(model: AbstractModel, params, mode: str, *, direction: int = 1, n_ic: int = 256, seed: int = 0,
               cat=None, options: ShootingOptions = DEFAULT_SHOOTING) -> PeriodicOrbit:
    """Shoot from the catalogue's attractor labelled `mode` (running the catalogue
    at `params` unless `cat` is given). The winding p is the entry's p times its
    direction (a leftward rotation winds φ by −2πp)."""
    if cat is None:
        cat = run_catalogue(model, params, n_ic=n_ic, seed=seed)
    entry = find_entry(cat, mode, direction)
    winding = (entry.p or 0) * (entry.direction if entry.direction else 1)
    orbit = shoot(model, params, entry.state, entry.period, winding, options=options)
    orbit.label = entry.label
    return orbit


def orbit_from_state(model: AbstractModel, params, y0, *, mapping=None,
                     options: ShootingOptions = DEFAULT_SHOOTING) -> PeriodicOrbit:
    """Shoot from wherever the trajectory from `y0` settles: the attractor search
    (`mapping.py`) integrates it until it is periodic, and its
    window's period, winding and state are the guess. A `ParameterError` on
    `y0` if it settles on no periodic orbit."""
    y0 = np.asarray(y0, dtype=float).reshape(1, model.dim)
    outcome = map_initial_conditions(model, params, y0, mapping or MappingOptions()).outcomes[0]
    if not outcome.kind.is_periodic or not outcome.features.period:
        raise ParameterError("y0", [float(v) for v in y0[0]],
                             f"a state that settles on a periodic orbit (it went to: {outcome.kind})")
    f = outcome.features
    state = np.array(f.state, dtype=float)
    state[list(model.angle_indices)] = np.mod(state[list(model.angle_indices)], 2 * np.pi)
    orbit = shoot(model, params, state, f.period, int(f.p), options=options)
    orbit.label = outcome.label
    return orbit
