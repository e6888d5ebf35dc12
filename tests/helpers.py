"""Shared test helpers."""

import numpy as np


def random_states(model, n, seed=0, scale=0.4):
    """States inside the rods: angles anywhere, positions |x| < 0.5 R, moderate speeds."""
    rng = np.random.default_rng(seed)
    y = rng.uniform(-scale, scale, size=(n, model.dim))
    for i in model.angle_indices:
        y[:, i] = rng.uniform(0, 2 * np.pi, size=n)
    return y
