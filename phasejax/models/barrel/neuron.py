"""The controller: one rate-encoding neuron with an adapting threshold, and the
damped-spring actuator it drives (docs/model.md, "Controller and actuator").

With membrane potential x (the ball's position on its rod), gain a and
threshold b::

    y      = σ(a (x − b))                  firing rate in (0, 1)
    db/dt  = ε a (2y − 1)                  threshold adaption
    x_t    = 2R (y − ½)                    target position in (−R, R)
    dx_t/dt = 2R a y (1 − y) (dx/dt − db/dt)

and the actuator force per unit ball mass is

    F/m = −Ω² (x − x_t) − Γ (dx/dt − dx_t/dt).

All functions are elementwise, so one call serves every rod of a barrel.
"""

from __future__ import annotations

import phasejax._jaxconfig  # noqa: F401  (float64 and the compilation cache, before jax is used)
import jax
import jax.numpy as jnp


def firing_rate(x, b, a):
    """y = σ(a (x − b))."""
    return jax.nn.sigmoid(a * (x - b))


def threshold_rate(rate, a, eps):
    """db/dt = ε a (2y − 1): the threshold chases the input until y = ½."""
    return eps * a * (2.0 * rate - 1.0)


def actuator_acceleration(x, v, rate, db, a, R, omega2, gamma):
    """F_act / m, the pull of the damped spring towards the neuron's target."""
    target = 2.0 * R * (rate - 0.5)
    target_rate = 2.0 * R * a * rate * (1.0 - rate) * (v - db)
    return -omega2 * (x - target) - gamma * (v - target_rate)


def actuator_potential(x, b, a, R, omega2):
    """U / m with −dU/dx = F_act / m when Γ = 0 and b is frozen (ε = 0):

        U/m = Ω² [x²/2 + R x − (2R/a) log(1 + exp(a (x − b)))].
    """
    return omega2 * (0.5 * x**2 + R * x - (2.0 * R / a) * jnp.logaddexp(0.0, a * (x - b)))
