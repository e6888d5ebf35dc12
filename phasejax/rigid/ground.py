"""The force the ground exerts on the reduced model's barrel, and the friction it needs.

The reduced model rolls without slipping and never leaves the ground; the
ground's force is whatever keeps it so. Newton's law for the whole robot (the
axis at (X, R) with X = −Rφ, ball k at (X + x_k cos θ_k, R + x_k sin θ_k))
gives it from the accelerations of the vector field:

    N   = (M + K m) g + m Σ_k (x_k sin θ_k)''
    F_t = −(M + K m) R φ'' + m Σ_k (x_k cos θ_k)''

    (x sin θ)'' = x'' sin θ + 2 x' φ' cos θ + x (φ'' cos θ − φ'² sin θ)
    (x cos θ)'' = x'' cos θ − 2 x' φ' sin θ − x (φ'' sin θ + φ'² cos θ)

N is the normal force (up), F_t the friction force (along +x). A 3-D model on
real ground reproduces the motion only where N > 0 (else the barrel jumps)
and |F_t| ≤ μ N (else it slips): `required_friction` is the smallest μ a
trajectory needs, max |F_t| / N.
"""

from __future__ import annotations

import numpy as np

from .mjcf import rod_angles, scalar_params


def ground_reaction(model, params, states) -> tuple[np.ndarray, np.ndarray]:
    """(N, F_t) of the reduced model at `states` (n, dim), in newtons."""
    import jax.numpy as jnp

    p = scalar_params(params)
    angles = rod_angles(model)
    ys = np.atleast_2d(np.asarray(states, dtype=float))
    rates = np.asarray(model.vector_field(0.0, jnp.asarray(ys.T), params)).T
    phi, dphi, ddphi = ys[:, 0], ys[:, 1], rates[:, 1]
    mass = p["M"] + len(angles) * p["m"]
    normal = np.full(len(ys), mass * p["g"])
    tangential = -mass * p["R"] * ddphi
    for k, alpha in enumerate(angles):
        x, dx, ddx = ys[:, 2 + 3 * k], ys[:, 3 + 3 * k], rates[:, 3 + 3 * k]
        s, c = np.sin(phi + alpha), np.cos(phi + alpha)
        normal = normal + p["m"] * (ddx * s + 2 * dx * dphi * c + x * (ddphi * c - dphi**2 * s))
        tangential = tangential + p["m"] * (ddx * c - 2 * dx * dphi * s - x * (ddphi * s + dphi**2 * c))
    return normal, tangential


def required_friction(model, params, states) -> tuple[float, float]:
    """(max |F_t| / N, min N) along `states`: the Coulomb friction the motion needs to roll
    without slipping, and the smallest normal force (<= 0: the barrel would leave the ground)."""
    normal, tangential = ground_reaction(model, params, states)
    if np.min(normal) <= 0:
        return float("inf"), float(np.min(normal))
    return float(np.max(np.abs(tangential) / normal)), float(np.min(normal))
