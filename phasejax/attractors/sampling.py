"""Initial conditions: uniform samples from a box in state space.

The default box (`default_box`) holds every mode the paper describes with room
to spare: the rolling angle anywhere on the circle, barrel speeds up to
|φ'| = 4 rad/s (the fastest 1:1 mode rolls at ≈ 3.3 m/s with R = 1 m), balls
within half a rod of the axis (|x_k| ≤ R/2), ball speeds |x_k'| ≤ 2 m/s and
thresholds |b_k| ≤ R/2.
"""

from __future__ import annotations

import math

import numpy as np

from ..models import AbstractModel, ParameterError

Box = dict[str, tuple[float, float]]


def default_box(model: AbstractModel, params) -> Box:
    R = float(np.asarray(params.R))
    ranges = {"phi": (0.0, 2 * math.pi), "dphi": (-4.0, 4.0), "x": (-R / 2, R / 2), "dx": (-2.0, 2.0),
              "v": (-2.0, 2.0), "b": (-R / 2, R / 2)}
    return {name: ranges[name.rstrip("0123456789")] for name in model.state_names}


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
