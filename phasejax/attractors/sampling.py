"""Initial conditions: uniform samples from a box in state space.

The default box is the model's (`AbstractModel.sampling_box`): for the
barrels it reaches the speeds their fastest rolling modes have (|φ'| ≤ ω/2;
`Barrel.sampling_box` says why). `default_box(model, params, scaled=False)`
is the older box, |φ'| ≤ 4 rad/s, that phase-diagram jobs keep (each shipped
config widens φ' itself), so that their results, the benchmark and the stored
CI snapshot are unchanged.
"""

from __future__ import annotations

import math

import numpy as np

from ..models import AbstractModel, ParameterError

Box = dict[str, tuple[float, float]]


def default_box(model: AbstractModel, params, *, scaled: bool = True) -> Box:
    """The sampling box of `model` at `params` (`AbstractModel.sampling_box`)."""
    return model.sampling_box(params, scaled=scaled)


def sample_box(model: AbstractModel, box: Box, n: int, seed: int) -> np.ndarray:
    """`n` states drawn uniformly from `box` (name → (low, high); names not given
    are taken from nowhere: every state coordinate must be in the box)."""
    if n < 1:
        raise ParameterError("n_ic", n, "an integer >= 1")
    unknown = set(box) - set(model.state_names)
    if unknown:
        name = sorted(unknown)[0]
        raise ParameterError(f"box.{name}", box[name], f"a coordinate of {model.name}: {', '.join(model.state_names)}")
    rng = np.random.default_rng(seed)
    out = np.empty((n, model.dim))
    for i, name in enumerate(model.state_names):
        if name not in box:
            raise ParameterError(f"box.{name}", None, "a (low, high) pair: every coordinate needs a range")
        low, high = map(float, box[name])
        if not (math.isfinite(low) and math.isfinite(high) and low <= high):
            raise ParameterError(f"box.{name}", (low, high), "finite (low, high) with low <= high")
        out[:, i] = rng.uniform(low, high, size=n)
    return out
