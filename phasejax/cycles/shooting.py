"""Periodic orbits by single and multiple shooting.

A periodic orbit of dy/dt = f(y; params) with period T and winding p is a
zero of the return condition

    Φ_T(y_0) − y_0 − 2π p e_angle = 0,

where Φ_T is the flow map and e_angle has ones at the model's angle
coordinates (`model.angle_indices`; a rotation advances φ by 2πp while every
other coordinate returns). A point on the orbit is fixed by the Poincaré phase
condition

    ⟨f(y_ref), y_0 − y_ref⟩ = 0,

y_ref being the guess (in continuation: the previous point of the branch), so
the unknowns u = (y_0, T) meet dim + 1 equations.

Multiple shooting with m segments splits the period into m pieces of T/m and
takes the segments' starting states y_0 … y_{m−1} as unknowns, with the
matching conditions Φ_{T/m}(y_i) = y_{i+1} (i < m−1) and
Φ_{T/m}(y_{m−1}) = y_0 + 2πp e_angle. Each segment is shorter, so its
Jacobian is better conditioned on unstable or long cycles.

The Newton iteration is `optimistix.Newton`; its Jacobians are forward-mode
derivatives through the diffrax solve (`phasejax.flow.flow_map`), never finite
differences.
"""

from __future__ import annotations

import dataclasses
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx

from ..flow import flow_map
from ..models import AbstractModel, ParameterError


@dataclasses.dataclass(frozen=True)
class ShootingOptions:
    """Accuracy of the flow map (`method`, `rtol`, `atol`) and of the Newton
    solve (`newton_tol`: max-norm of the residual and of the last Newton step,
    `max_newton` iterations)."""

    n_segments: int = 1
    method: str = "dopri8"
    rtol: float = 1e-11
    atol: float = 1e-11
    newton_tol: float = 1e-9
    max_newton: int = 20

    def __post_init__(self):
        if self.n_segments < 1:
            raise ParameterError("n_segments", self.n_segments, "an integer >= 1")
        for name in ("rtol", "atol", "newton_tol"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ParameterError(name, value, "finite and > 0")


DEFAULT_SHOOTING = ShootingOptions()


@dataclasses.dataclass
class PeriodicOrbit:
    """A converged (or not) periodic orbit: `state` (dim,) a point on it, with the
    angle unwrapped as the Newton solve left it, `period` T, `winding` p, and
    `segments` (m, dim) the starting states of the shooting segments."""

    state: np.ndarray
    period: float
    winding: int
    segments: np.ndarray
    converged: bool
    residual: float
    n_newton: int
    params: object = None
    label: str | None = None  # the p:q label of the catalogue entry it was seeded from

    def mean_velocity(self, model: AbstractModel) -> float | None:
        """⟨v_b⟩ = R · 2πp / T for a rolling model (exactly: φ advances 2πp per period)."""
        if not model.rolls:
            return None
        shifted = np.array(self.state, dtype=float)
        shifted[list(model.angle_indices)] += 2 * math.pi * self.winding
        return float(model.mean_velocity(self.state, shifted, self.period, self.params))


def angle_shift(model: AbstractModel, winding: int, dtype=jnp.float64):
    """2πp e_angle: what one period adds to the state."""
    shift = np.zeros(model.dim)
    shift[list(model.angle_indices)] = 2 * math.pi * winding
    if winding and not model.angle_indices:
        raise ParameterError("winding", winding, f"0: model {model.name!r} has no angle coordinate")
    return jnp.asarray(shift, dtype=dtype)


def pack(segments, period):
    """u = (y_0, …, y_{m−1}, T) as one flat vector."""
    return jnp.concatenate([jnp.ravel(segments), jnp.atleast_1d(period)])


def unpack(u, dim: int):
    return u[:-1].reshape(-1, dim), u[-1]


def return_residual(model: AbstractModel, opts: ShootingOptions, u, params, shift, ref, ref_direction):
    """The shooting residual F(u) (matching conditions, then the phase condition),
    of length m·dim + 1."""
    segments, T = unpack(u, model.dim)
    m = segments.shape[0]
    ends = jax.vmap(lambda y: flow_map(model, params, y, T / m, method=opts.method, rtol=opts.rtol,
                                       atol=opts.atol))(segments)
    targets = jnp.concatenate([segments[1:], (segments[0] + shift)[None]], axis=0)
    phase = jnp.dot(ref_direction, segments[0] - ref)
    return jnp.concatenate([jnp.ravel(ends - targets), phase[None]])


def jax_params(params):
    """Parameter leaves as jax arrays, so that jitted solvers trace rather than
    specialise on them (one compilation serves a whole branch)."""
    return jax.tree_util.tree_map(jnp.asarray, params)


@eqx.filter_jit
def _newton(model, opts: ShootingOptions, u0, params, shift, ref, ref_direction):
    def fn(u, args):
        return return_residual(model, opts, u, *args)

    solver = optx.Newton(rtol=opts.newton_tol, atol=opts.newton_tol)
    args = (params, shift, ref, ref_direction)
    sol = optx.root_find(fn, solver, u0, args, max_steps=opts.max_newton, throw=False)
    residual = jnp.max(jnp.abs(fn(sol.value, args)))
    return sol.value, sol.result == optx.RESULTS.successful, residual, sol.stats["num_steps"]


def initial_segments(model: AbstractModel, params, state, period, n_segments: int, opts: ShootingOptions):
    """Starting states of m segments along the guess's trajectory."""
    state = jnp.asarray(state, dtype=jnp.float64)
    if n_segments == 1:
        return state[None]
    return _samples(model, opts, n_segments, state, jnp.asarray(period, dtype=jnp.float64), jax_params(params))


def shoot(model: AbstractModel, params, state, period: float, winding: int = 0, *,
          options: ShootingOptions = DEFAULT_SHOOTING) -> PeriodicOrbit:
    """Solve for the periodic orbit near (`state`, `period`) with winding p = `winding`.

    `state` is a point near the orbit (dim,), `period` a guess of T. Returns a
    `PeriodicOrbit`; `converged` says whether Newton reached `newton_tol`
    (residual and step), `residual` is the max-norm of F at the result.
    """
    params = params.validate()
    state = np.asarray(state, dtype=float)
    if state.shape != (model.dim,):
        raise ParameterError("state", f"shape {state.shape}", f"shape ({model.dim},)")
    if not (math.isfinite(period) and period > 0):
        raise ParameterError("period", period, "finite and > 0")
    shift = angle_shift(model, int(winding))
    jp = jax_params(params)
    segments = initial_segments(model, params, state, period, options.n_segments, options)
    ref = jnp.asarray(state)
    ref_direction = model.vector_field(0.0, ref, jp)
    ref_direction = ref_direction / jnp.linalg.norm(ref_direction)
    u, ok, residual, steps = _newton(model, options, pack(segments, period), jp, shift, ref, ref_direction)
    return orbit_from_u(model, params, u, int(winding), bool(ok), float(residual), int(steps))


def orbit_from_u(model, params, u, winding, converged, residual, n_newton) -> PeriodicOrbit:
    segments, T = unpack(np.asarray(u), model.dim)
    converged = converged and bool(np.all(np.isfinite(u))) and float(T) > 0
    return PeriodicOrbit(state=np.array(segments[0]), period=float(T), winding=winding, segments=np.array(segments),
                         converged=converged, residual=residual, n_newton=n_newton, params=params)


@eqx.filter_jit
def _samples(model, opts: ShootingOptions, n: int, state, period, params):
    return flow_map(model, params, state, period, fractions=jnp.arange(n) / n, method=opts.method,
                    rtol=opts.rtol, atol=opts.atol)


def orbit_samples(model: AbstractModel, params, orbit: PeriodicOrbit, n: int = 128,
                  options: ShootingOptions = DEFAULT_SHOOTING) -> np.ndarray:
    """n states evenly spaced in time over one period, (n, dim)."""
    return np.asarray(_samples(model, options, n, jnp.asarray(orbit.state), jnp.asarray(orbit.period),
                               jax_params(params)))


def amplitude(model: AbstractModel, samples: np.ndarray) -> float:
    """Half the largest peak-to-peak range of the ball positions x_k (the
    catalogue's definition); of all non-angle coordinates for models without balls."""
    rods = [i for i, name in enumerate(model.state_names) if name.startswith("x")]
    if not rods:
        rods = [i for i in range(model.dim) if i not in model.angle_indices]
    return float(0.5 * np.max(np.ptp(samples[:, rods], axis=0)))
