"""Initial conditions: uniform samples from a box in state space.

The default box (`default_box`) is sized by the model, so that it reaches the
speeds its fastest rolling modes have: the rolling angle anywhere on the
circle, balls within half a rod of the axis (|x_k| ≤ R/2), ball speeds
|x_k'| ≤ 2 m/s, thresholds |b_k| ≤ R/2, and for a rolling barrel

    |φ'| ≤ ω/2,        ω = √omega2

(7.07 rad/s at the paper's ω² = 200 s⁻²). A barrel spinning at φ' weakens
the actuator's stiffness along the rod from ω² to ω² − φ'² (centrifugal
force), so rolling modes stay well below φ' = ω; at ω/2 the actuator still
holds the ball with 3/4 of its stiffness. The fast modes this is for: the
one-rod 1:1 mode at a = 1.9, ε = 0.9–0.975 (φ' from 4.0 to 7.2 rad/s over
its orbit) and the two-rod 1:1 at ε = 1.0 and 1.5 (φ' ≈ 5.8 and 6.7 rad/s),
which the fixed |φ'| ≤ 4 rad/s missed (docs/attractors.md, section 1). Ball
speeds are not widened with it: starts with |x_k'| up to ω R/2 found the fast
modes about as often and threw more balls off their rods.

`default_box(model, params, scaled=False)` is the older box, |φ'| ≤ 4 rad/s.
Phase-diagram jobs keep it (each shipped config widens φ' itself), so that
their results, the benchmark and the stored CI snapshot are unchanged; the
fixed rod, which does not roll, has the same box either way.
"""

from __future__ import annotations

import math

import numpy as np

from ..models import AbstractModel, ParameterError

Box = dict[str, tuple[float, float]]


def default_box(model: AbstractModel, params, *, scaled: bool = True) -> Box:
    """The sampling box of `model` at `params` (see the module docstring)."""
    R = float(np.asarray(params.R))
    spin = math.sqrt(float(np.asarray(params.omega2))) / 2 if scaled and model.rolls else 4.0
    ranges = {"phi": (0.0, 2 * math.pi), "dphi": (-spin, spin), "x": (-R / 2, R / 2), "dx": (-2.0, 2.0),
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
