"""What the attractor search says about one trajectory (`Features`), and the
coordinates on the cylinder that orbits are compared in (`embed`).

The search itself (`stream.py`) reads a trajectory as it is integrated; its
record becomes a `Features` of kind ``fixpoint``, ``periodic`` or ``unsettled``
(`mapping.MappingResult.outcome`). The state is read only through the model's
hooks (`phasejax.models.AbstractModel`, docs/models.md).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..models import AbstractModel

# |v| below this is "not moving" when deciding whether the velocity changes sign.
VELOCITY_TOL = 1e-3


@dataclasses.dataclass
class Features:
    """What the search found of one trajectory. `kind` is ``fixpoint``, ``periodic``
    (then refined by `classify`) or ``unsettled``; `orbit` (states over one period) is
    integrated for a group's representative only (`group.group_records`)."""

    kind: str
    period: float = 0.0
    k_returns: int = 0
    p: int = 0
    q: int = 0
    mean_velocity: float = 0.0
    v_changes_sign: bool = False
    amplitude: float = 0.0
    return_error: float = math.inf  # max |r_i − r_{i−k}| over the last group of return pairs (settledness)
    return_error_early: float = math.inf  # the same over the group (or epoch) before it
    state: np.ndarray | None = None
    orbit: np.ndarray | None = None  # states sampled over one period


def embed(model: AbstractModel, ys: np.ndarray) -> np.ndarray:
    """Coordinates on the cylinder: each angle replaced by (cos, sin)."""
    cols, angles = [], model.angle_indices  # the model's properties are not free: read once
    for i in range(ys.shape[-1]):
        if i in angles:
            cols += [np.cos(ys[..., i]), np.sin(ys[..., i])]
        else:
            cols.append(ys[..., i])
    return np.stack(cols, axis=-1)


def orbit_mean_velocity(model: AbstractModel, params, states, winding, period) -> np.ndarray:
    """⟨v⟩ of periodic orbits through `states` (m, dim), one model call for all of them:
    over one period (m,) the winding angle advances 2πp (winding (m,)); params leaves (m,)."""
    if model.winding_index is None:
        return np.zeros(len(states))
    end = np.array(states, dtype=float)
    end[:, model.winding_index] += 2 * math.pi * np.asarray(winding)
    return np.asarray(model.mean_velocity(states, end, np.asarray(period), params), dtype=float)
