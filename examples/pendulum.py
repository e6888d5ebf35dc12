"""A damped pendulum driven by a constant and a periodic torque, written against docs/models.md only.

    θ'' + γ θ' + sin θ = F + A cos ψ,        ψ = Ω t,

made autonomous by carrying the drive as a point (c, s) = (cos ψ, sin ψ) on an
attracting unit circle:

    θ' = ω
    ω' = −γ ω − sin θ + F + A c
    c' = −Ω s + κ c (1 − c² − s²)
    s' =  Ω c + κ s (1 − c² − s²)

θ is the one angle (it winds: a rotating pendulum has p ≠ 0). The drive is not
a second angle because the engine's orbits carry one winding number for all
angles (docs/models.md, "State layout"), while θ and ψ wind at different rates.
On the circle c² + s² = 1 the drive is exactly cos Ωt; off it, (c, s) relaxes
to it at rate 2κ (a Floquet multiplier e^{−2κT} that says nothing about the
pendulum).

With A = 0 and 4γ/π ≲ F < 1 the pendulum is bistable: it rests at sin θ = F
or it rotates (the tilted-washboard picture of a Josephson junction). A small
periodic torque turns the rest into an oscillation about θ = arcsin F (p = 0)
and locks the rotation to the drive where their frequencies are close (a
Shapiro step: p turns in q drive periods), so that rotating and oscillating
attractors coexist; the defaults are such a point.

Hooks: the Poincaré section is the stroboscopic one, s crossing 0 upwards
(drive phase 0); the "actuator" whose cycles per period are q is the drive c,
so a p:q label reads "p turns of the pendulum in q drive periods"; the
velocity is ω (rad/s). With F ≠ 0 the flow has no mirror symmetry
(θ ↦ −θ reverses the constant torque), so `mirror_maps` keeps its default ().

Use it as ``--model examples/pendulum.py:DrivenPendulum`` (from the repository
root) or ``model: examples/pendulum.py:DrivenPendulum`` in a job file.
"""

from __future__ import annotations

import math
from typing import ClassVar

import jax.numpy as jnp

from phasejax.models import AbstractModel, AbstractParams, Quantity


class PendulumParams(AbstractParams):
    """γ (1/s), F and A (torques per inertia, 1/s²), Ω (rad/s), κ (1/s)."""

    damping: float = 0.5
    torque: float = 0.85
    forcing: float = 0.3
    frequency: float = 1.6
    relax: float = 1.0

    constraints: ClassVar[dict[str, str]] = {"damping": ">=0", "torque": "any", "forcing": ">=0", "frequency": ">0",
                                             "relax": ">0"}


class DrivenPendulum(AbstractModel):
    """State (θ, ω, c, s); see the module docstring."""

    name: ClassVar[str] = "driven_pendulum"
    rolls: ClassVar[bool] = True  # it has a rotation observable: ω, and ⟨ω⟩ from the unwrapped θ
    velocity_quantity: ClassVar[Quantity] = Quantity("angular velocity", "ω", "rad/s")

    @property
    def state_names(self):
        return ("theta", "omega", "c", "s")

    @property
    def angle_indices(self):
        return (0,)

    @property
    def state_units(self):
        return ("rad", "rad/s", "", "")  # the drive's (c, s) is a point on the unit circle

    def default_params(self) -> PendulumParams:
        return PendulumParams()

    def vector_field(self, t, y, p):
        theta, omega, c, s = y[0], y[1], y[2], y[3]
        radial = p.relax * (1.0 - c * c - s * s)
        return jnp.stack([omega, -p.damping * omega - jnp.sin(theta) + p.torque + p.forcing * c,
                          -p.frequency * s + radial * c, p.frequency * c + radial * s])

    # -- hooks of docs/models.md -------------------------------------------------

    @property
    def actuator_indices(self):
        return (2,)  # the drive c: q counts drive periods per period of the orbit

    @property
    def section_index(self):
        return 3  # s ...

    def section_level(self, params):
        return 0.0  # ... crossing 0 upwards: the stroboscopic map at drive phase 0

    def sampling_box(self, params, *, scaled: bool = True):
        # every start at drive phase 0, on the drive's circle
        return {"theta": (0.0, 2 * math.pi), "omega": (-3.0, 3.0), "c": (1.0, 1.0), "s": (0.0, 0.0)}

    def velocity(self, y, params):
        return y[..., 1]

    def mean_velocity(self, y_start, y_end, duration, params):
        return (y_end[..., 0] - y_start[..., 0]) / duration
