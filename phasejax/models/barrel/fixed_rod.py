"""Model A: the barrel clamped, one rod at a fixed angle φ0 ("self-coupled actuator").

State (x, v, b)::

    dx/dt = v
    dv/dt = −Ω² (x − x_t) − Γ (v − dx_t/dt) − g sin φ0
    db/dt = ε a (2y − 1)

Gravity only shifts x and b by δ = g sin φ0 / Ω² (`gravity_shift`): if (x, v, b)
solves the model with φ0 = 0, then (x − δ, v, b − δ) solves it with φ0. The
trivial fixpoint x = b = −δ, v = 0 is the off mode; its Hopf bifurcation gives
the 0:1 on mode.
"""

from __future__ import annotations

from typing import ClassVar

import phasejax._jaxconfig  # noqa: F401  (float64 and the compilation cache, before jax is used)
import jax.numpy as jnp
import numpy as np

from .._base import AbstractModel, AbstractParams
from . import neuron
from .tables import FIXED_ROD_CONSTRAINTS, FIXED_ROD_DEFAULTS, FIXED_ROD_STATE_NAMES, FIXED_ROD_UNITS, LONG_NAMES


class FixedRodParams(AbstractParams):
    """Parameters of model A (per unit ball mass; defaults from the paper, `tables.FIXED_ROD_DEFAULTS`)."""

    a: float = FIXED_ROD_DEFAULTS["a"]
    eps: float = FIXED_ROD_DEFAULTS["eps"]
    omega2: float = FIXED_ROD_DEFAULTS["omega2"]
    gamma: float = FIXED_ROD_DEFAULTS["gamma"]
    R: float = FIXED_ROD_DEFAULTS["R"]
    phi0: float = FIXED_ROD_DEFAULTS["phi0"]
    g: float = FIXED_ROD_DEFAULTS["g"]

    constraints: ClassVar[dict[str, str]] = FIXED_ROD_CONSTRAINTS
    units: ClassVar[dict[str, str]] = FIXED_ROD_UNITS
    long_names: ClassVar[dict[str, str]] = LONG_NAMES


class FixedRod(AbstractModel):
    """Model A, state (x, v, b)."""

    name: ClassVar[str] = "fixed_rod"
    log_scaled_params: ClassVar[tuple[str, ...]] = ("eps",)

    @property
    def state_names(self):
        return FIXED_ROD_STATE_NAMES

    @property
    def state_units(self):
        return ("m", "m/s", "m")

    def default_params(self) -> FixedRodParams:
        return FixedRodParams()

    def vector_field(self, t, y, p):
        x, v, b = y[0], y[1], y[2]
        rate = neuron.firing_rate(x, b, p.a)
        db = neuron.threshold_rate(rate, p.a, p.eps)
        dv = neuron.actuator_acceleration(x, v, rate, db, p.a, p.R, p.omega2, p.gamma) - p.g * jnp.sin(p.phi0)
        return jnp.stack([v, dv, db])

    @property
    def actuator_indices(self):
        """The ball position x."""
        return (0,)

    def sampling_box(self, params, *, scaled: bool = True):
        """|x| ≤ R/2, |v| ≤ 2 m/s, |b| ≤ R/2 (the barrels' ranges for the same
        coordinates; `scaled` changes nothing: the rod does not roll)."""
        R = float(np.asarray(params.R))
        return {"x": (-R / 2, R / 2), "v": (-2.0, 2.0), "b": (-R / 2, R / 2)}

    def equilibrium_guess(self, params):
        """The off mode x = b = −δ, v = 0 (`gravity_shift`)."""
        shift = float(self.gravity_shift(params))
        return np.array([-shift, 0.0, -shift])

    def outside_domain(self, y, p):
        return jnp.abs(y[0]) > p.R

    @staticmethod
    def gravity_shift(p):
        """δ = g sin φ0 / Ω²: the off-mode fixpoint sits at x = b = −δ."""
        return p.g * jnp.sin(p.phi0) / p.omega2
