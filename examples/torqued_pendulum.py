"""A damped pendulum under a constant torque, written against docs/models.md only:

    θ'' + α θ' + K sin θ = T,        α = 0.1, T = 0.5, K = 1   (per unit inertia)

the pendulum case study of the basin-stability library pyBasin (and of bSTAB
before it), which `phasejax bench --pendulum` runs beside it. For 4α/π ≲ T/K < 1
two attractors coexist: the rest at sin θ = T/K, ω = 0 (a stable focus,
eigenvalues λ² + αλ + K cos θ* = 0) and a rotation, θ advancing 2π a period,
whose one nontrivial Floquet multiplier is exactly exp(−αT_rot) (the divergence
of the field is −α everywhere).

State (θ, ω) (integrated with cos θ and sin θ carried along: no trigonometry in
the engine's steps); θ is the one angle (it winds: the rotation has p = 1), the
Poincaré section is the default one (ω crossing the midpoint of its range
upwards), ω is the velocity. Initial conditions as pyBasin draws them: θ in
[−π + arcsin(T/K), π + arcsin(T/K)], ω in [−10, 10].

Use it as ``--model examples/torqued_pendulum.py:TorquedPendulum`` from the
repository's root.
"""

from __future__ import annotations

import math
from typing import ClassVar

import jax.numpy as jnp

from phasejax.models import AbstractModel, AbstractParams, Quantity


class TorquedPendulumParams(AbstractParams):
    """α (1/s), T and K (1/s²)."""

    alpha: float = 0.1
    torque: float = 0.5
    stiffness: float = 1.0

    constraints: ClassVar[dict[str, str]] = {"alpha": ">=0", "torque": "any", "stiffness": ">0"}
    units: ClassVar[dict[str, str]] = {"alpha": "1/s", "torque": "1/s²", "stiffness": "1/s²"}


class TorquedPendulum(AbstractModel):
    """State (θ, ω); see the module docstring."""

    name: ClassVar[str] = "torqued_pendulum"
    rolls: ClassVar[bool] = True  # it rotates: ω, and ⟨ω⟩ from the unwrapped θ
    velocity_quantity: ClassVar[Quantity] = Quantity("angular velocity", "ω", "rad/s")

    @property
    def state_names(self):
        return ("theta", "omega")

    @property
    def angle_indices(self):
        return (0,)

    @property
    def state_units(self):
        return ("rad", "rad/s")

    def default_params(self) -> TorquedPendulumParams:
        return TorquedPendulumParams()

    def vector_field(self, t, y, p):
        theta, omega = y[0], y[1]
        return jnp.stack([omega, -p.alpha * omega + p.torque - p.stiffness * jnp.sin(theta)])

    # Integration coordinates (docs/models.md): (cos θ, sin θ) carried beside the state, so
    # that the fixed-step engine's vector field needs no trigonometry (XLA's sin on the CPU
    # costs more than the rest of this field together); the engines call `renormalise`
    # between segments (the streaming search: every block of steps).

    def to_integration(self, y):
        return jnp.concatenate([y, jnp.cos(y[:1]), jnp.sin(y[:1])], axis=0)

    def from_integration(self, u):
        return u[:2]

    def renormalise(self, u):
        # back onto (cos θ, sin θ) of the integrated θ itself, not only onto the unit circle: the
        # two are stepped separately and their phases part by O(dt⁴) a step, which the section
        # points (read from θ) would otherwise show as a slow drift
        return self.to_integration(u[:2])

    def integration_rates(self, rows, p):
        theta, omega, c, s = rows
        return (omega, -p.alpha * omega + p.torque - p.stiffness * s, -s * omega, c * omega)

    def sampling_box(self, params, *, scaled: bool = True):
        shift = math.asin(float(params.torque) / float(params.stiffness))
        return {"theta": (-math.pi + shift, math.pi + shift), "omega": (-10.0, 10.0)}

    def velocity(self, y, params):
        return y[..., 1]

    def mean_velocity(self, y_start, y_end, duration, params):
        return (y_end[..., 0] - y_start[..., 0]) / duration

    def equilibrium_guess(self, params):
        return [math.asin(float(params.torque) / float(params.stiffness)), 0.0]
