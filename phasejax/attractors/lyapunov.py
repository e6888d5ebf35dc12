"""The leading Lyapunov exponents of one orbit, from its tangent flow.

k tangent vectors Q (dim × k) ride along the orbit y(t) under the linearised
flow, Q' = J(y) Q, both advanced by one classical RK4 step (the tangent step
is the forward-mode derivative of the state step, so it is the exact
linearisation of the discrete map); every `reorthonormalise` seconds Q = Q̃R
is re-orthonormalised and log|R_ii| accumulated. The i-th exponent is the
accumulated log|R_ii| over the time after `transient` (Benettin et al. 1980;
Shimada & Nagashima 1979). Independent checks (tests/test_attractors.py): the
exponents sum to the divergence of the vector field where that is constant
(Lorenz: −(σ + 1 + β)), one is 0 on any cycle or torus (the flow direction),
and a 2-torus has two zeros.

This is the tool that tells a torus from chaos when the catalogue's one-number
estimate (`mapping.largest_lyapunov`, a finite difference over 200 s) is near
its threshold: docs/modes.md, "The two-rod barrel's slow drifting motion".
"""

from __future__ import annotations

import dataclasses
import functools
import math

import phasejax._jaxconfig  # noqa: F401  (float64 and the compilation cache, before jax is used)
import jax
import jax.numpy as jnp
import numpy as np

from ..errors import ParameterError, check_value
from ..models import AbstractModel


@dataclasses.dataclass(frozen=True)
class LyapunovSpectrum:
    """`exponents` (k,), 1/s, in decreasing order; `history` (n, k): the running
    estimates after each re-orthonormalisation past the transient, at `times` (n,)
    (seconds since the transient ended), to judge convergence; `final_state` the
    orbit's state at the end."""

    exponents: np.ndarray
    times: np.ndarray
    history: np.ndarray
    final_state: np.ndarray


@functools.lru_cache(maxsize=16)
def _compiled(model: AbstractModel, dt: float, steps_per_block: int, n_blocks: int, k: int):
    def f(y, p):
        return model.vector_field(0.0, y, p)

    def rk4(y, p):
        k1 = f(y, p)
        k2 = f(y + 0.5 * dt * k1, p)
        k3 = f(y + 0.5 * dt * k2, p)
        k4 = f(y + dt * k3, p)
        return y + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)

    def step(carry, _):
        y, Q, p = carry
        y_next, Q_next = jax.vmap(lambda q: jax.jvp(lambda z: rk4(z, p), (y,), (q,)), out_axes=(None, 1))(Q.T)
        return (y_next, Q_next, p), None

    def block(carry, _):
        (y, Q, p), _ = jax.lax.scan(step, carry, None, length=steps_per_block)
        Q, R = jnp.linalg.qr(Q)
        signs = jnp.sign(jnp.diag(R))
        return (y, Q * signs, p), jnp.log(jnp.abs(jnp.diag(R)))

    @jax.jit
    def run(y, Q, p):
        (y, Q, _), logs = jax.lax.scan(block, (y, Q, p), None, length=n_blocks)
        return y, Q, logs

    return run


def lyapunov_spectrum(model: AbstractModel, params, state, *, time: float = 2000.0, transient: float = 100.0,
                      k: int | None = None, dt: float = 0.01, reorthonormalise: float = 1.0,
                      seed: int = 0) -> LyapunovSpectrum:
    """The k leading Lyapunov exponents (default: all `model.dim`) of the orbit from
    `state`, averaged over `time` s after `transient` s (during which the tangent
    vectors align and nothing is accumulated). `params` is one parameter point."""
    params = params.validate()
    if params.batch_shape():
        raise ParameterError("params", f"batch shape {params.batch_shape()}", "one parameter point")
    state = np.asarray(state, dtype=float)
    if state.shape != (model.dim,) or not np.all(np.isfinite(state)):
        raise ParameterError("state", state.tolist(), f"{model.dim} finite numbers")
    k = model.dim if k is None else int(k)
    if not 1 <= k <= model.dim:
        raise ParameterError("k", k, f"an integer from 1 to {model.dim}")
    for name, value in (("time", time), ("dt", dt), ("reorthonormalise", reorthonormalise)):
        check_value(name, value)
    check_value("transient", transient, ">=0")
    steps_per_block = max(1, int(round(reorthonormalise / dt)))
    block_time = steps_per_block * dt
    jp = jax.tree_util.tree_map(jnp.asarray, params)
    Q = np.linalg.qr(np.random.default_rng(seed).normal(size=(model.dim, k)))[0]
    y = jnp.asarray(state)
    n_transient = int(math.ceil(transient / block_time))
    if n_transient:
        y, Q, _ = _compiled(model, dt, steps_per_block, n_transient, k)(y, jnp.asarray(Q), jp)
    n_blocks = max(1, int(round(time / block_time)))
    y, _, logs = _compiled(model, dt, steps_per_block, n_blocks, k)(y, jnp.asarray(Q), jp)
    logs = np.asarray(logs)
    if not np.all(np.isfinite(logs)):
        raise ParameterError("state", state.tolist(), "a start whose orbit stays finite (it diverged)")
    times = block_time * np.arange(1, n_blocks + 1)
    history = np.cumsum(logs, axis=0) / times[:, None]
    return LyapunovSpectrum(history[-1], times, history, np.asarray(y))
