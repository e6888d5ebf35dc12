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

import phasejax._jaxconfig  # noqa: F401  (float64 and the compilation cache, before jax is used)
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx

from .._exported import filter_jit
from .._display import html_table, value_text
from ..flow import Solver, flow_map
from ..errors import ParameterError, check_value
from ..models import AbstractModel


@dataclasses.dataclass(frozen=True)
class ShootingOptions:
    """Accuracy of the flow map (`method`, a name of `phasejax.flow.Solver`;
    `rtol`, `atol` for the adaptive methods, `dt` for the fixed-step ones) and
    of the Newton solve (`newton_tol`: max-norm of the residual and of the
    last Newton step, `max_newton` iterations)."""

    n_segments: int = 1
    method: str = "dopri8"
    rtol: float = 1e-11
    atol: float = 1e-11
    newton_tol: float = 1e-9
    max_newton: int = 20
    dt: float = 0.01
    max_steps: int = 100_000  # of the flow map over one segment

    def __post_init__(self):
        if self.n_segments < 1:
            raise ParameterError("n_segments", self.n_segments, "an integer >= 1")
        for name in ("rtol", "atol", "newton_tol", "dt"):
            check_value(name, getattr(self, name))

    @property
    def flow(self) -> dict:
        """Keyword arguments of `phasejax.flow.flow_map`: the engine these options name."""
        return {"engine": Solver(self.method, dt=self.dt, rtol=self.rtol, atol=self.atol, max_steps=self.max_steps)}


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

    def _rows(self) -> list[tuple[str, object]]:
        return [("label", self.label), ("period (s)", self.period), ("winding p", self.winding),
                ("converged", self.converged), ("residual", self.residual), ("Newton steps", self.n_newton),
                ("segments", len(self.segments)), ("state", self.state)]

    def __repr__(self) -> str:
        return "PeriodicOrbit(" + ", ".join(f"{k} {value_text(v)}" for k, v in self._rows()) + ")"

    def _repr_html_(self) -> str:
        return html_table(("", "PeriodicOrbit"), self._rows())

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
    ends = jax.vmap(lambda y: flow_map(model, params, y, T / m, **opts.flow))(segments)
    targets = jnp.concatenate([segments[1:], (segments[0] + shift)[None]], axis=0)
    phase = jnp.dot(ref_direction, segments[0] - ref)
    return jnp.concatenate([jnp.ravel(ends - targets), phase[None]])


def jax_params(params):
    """Parameter leaves as arrays, so that jitted solvers trace rather than
    specialise on them (one compilation serves a whole branch).

    Arrays, numpy ones included (traced like jax arrays), pass as they are;
    other leaves become jax arrays. This runs at every Floquet verdict and orbit
    sample, and `jnp.asarray` costs ~10 µs on a jax array and ~50 µs on a float
    (docs/performance.md, "Calls into compiled code")."""
    return jax.tree_util.tree_map(lambda v: v if isinstance(v, (jax.Array, np.ndarray)) else jnp.asarray(v), params)


def device_params(params):
    """Every parameter leaf a jax array: for parameters that a branch or curve passes to
    thousands of compiled calls, where a numpy leaf would be transferred at each (~8 µs)."""
    return jax.tree_util.tree_map(lambda v: v if isinstance(v, jax.Array) else jnp.asarray(v), params)


def _newton_solve(model, opts: ShootingOptions, u0, params, shift, ref, ref_direction):
    def fn(u, args):
        return return_residual(model, opts, u, *args)

    solver = optx.Newton(rtol=opts.newton_tol, atol=opts.newton_tol)
    args = (params, shift, ref, ref_direction)
    sol = optx.root_find(fn, solver, u0, args, max_steps=opts.max_newton, throw=False)
    residual = jnp.max(jnp.abs(fn(sol.value, args)))
    return sol.value, sol.result == optx.RESULTS.successful, residual, sol.stats["num_steps"]


_newton = filter_jit(_newton_solve)


@filter_jit
def _newton_batch(model, opts: ShootingOptions, u0, params, shift, ref, ref_direction):
    return jax.vmap(lambda *args: _newton_solve(model, opts, *args))(u0, params, shift, ref, ref_direction)


@filter_jit
def _unit_field_rows(model, states, params):
    f = jax.vmap(lambda y, p: model.vector_field(0.0, y, p))(states, params)
    return f / jnp.linalg.norm(f, axis=-1, keepdims=True)


#: orbits solved together by `shoot_batch` (a batch is padded to a multiple of it,
#: so that one compiled function serves every batch)
BATCH = 16


def shoot_batch(model: AbstractModel, params, states, periods, windings, *,
                options: ShootingOptions = DEFAULT_SHOOTING) -> list[PeriodicOrbit]:
    """`shoot` for many orbits in one compiled, vmapped Newton solve (single shooting).

    `params` has leaves of shape (n,) (one parameter point per orbit, e.g.
    `params.replace(a=..., eps=...)` with arrays), `states` (n, dim),
    `periods` (n,), `windings` (n,) integers. Orbits are solved `BATCH` at a
    time, in order of period, so that the fixed-step flow's loop runs about as
    long for every member of a batch (a vmapped loop runs until its longest
    member is done).
    """
    if options.n_segments != 1:
        raise ParameterError("n_segments", options.n_segments, "1 (shoot_batch shoots single segments)")
    states = np.asarray(states, dtype=float).reshape(-1, model.dim)
    n = len(states)
    periods = np.asarray(periods, dtype=float).reshape(n)
    windings = np.asarray(windings, dtype=int).reshape(n)
    if n == 0:
        return []
    check_value("period", periods)
    check_value("state", states, "any")
    params = params.broadcast((n,))
    shifts = np.stack([np.asarray(angle_shift(model, int(w))) for w in windings])
    out: list[PeriodicOrbit | None] = [None] * n
    order = np.argsort(periods, kind="stable")
    for start in range(0, n, BATCH):
        idx = order[start:start + BATCH]
        take = np.concatenate([idx, np.repeat(idx[-1:], BATCH - len(idx))])
        p = jax_params(params.take(take))
        ref = jnp.asarray(states[take])
        u0 = jnp.concatenate([ref, jnp.asarray(periods[take])[:, None]], axis=1)
        ref_direction = _unit_field_rows(model, ref, p)
        u, ok, residual, steps = _newton_batch(model, options, u0, p, jnp.asarray(shifts[take]), ref, ref_direction)
        u, ok, residual, steps = (np.asarray(v) for v in (u, ok, residual, steps))
        for row, i in enumerate(idx):
            point = params.take(i)
            out[i] = orbit_from_u(model, point, u[row], int(windings[i]), bool(ok[row]), float(residual[row]),
                                  int(steps[row]))
    return out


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
    check_value("state", state, "any")  # Newton from inf ran to its iteration limit (found by hypothesis)
    check_value("period", period)
    shift = angle_shift(model, int(winding))
    jp = jax_params(params)
    segments = initial_segments(model, params, state, period, options.n_segments, options)
    ref = jnp.asarray(state)
    ref_direction = vector_field_at(model, ref, jp)
    ref_direction = ref_direction / jnp.linalg.norm(ref_direction)
    u, ok, residual, steps = _newton(model, options, pack(segments, period), jp, shift, ref, ref_direction)
    return orbit_from_u(model, params, u, int(winding), bool(ok), float(residual), int(steps))


def orbit_from_u(model, params, u, winding, converged, residual, n_newton) -> PeriodicOrbit:
    segments, T = unpack(np.asarray(u), model.dim)
    converged = converged and bool(np.all(np.isfinite(u))) and float(T) > 0
    return PeriodicOrbit(state=np.array(segments[0]), period=float(T), winding=winding, segments=np.array(segments),
                         converged=converged, residual=residual, n_newton=n_newton, params=params)


@filter_jit
def _samples(model, opts: ShootingOptions, n: int, state, period, params):
    return flow_map(model, params, state, period, fractions=jnp.arange(n) / n, **opts.flow)


def orbit_samples(model: AbstractModel, params, orbit: PeriodicOrbit, n: int = 128,
                  options: ShootingOptions = DEFAULT_SHOOTING) -> np.ndarray:
    """n states evenly spaced in time over one period, (n, dim)."""
    return np.asarray(_samples(model, options, n, jnp.asarray(orbit.state), jnp.asarray(orbit.period),
                               jax_params(params)))


@filter_jit
def _samples_outside(model, opts: ShootingOptions, n: int, state, period, params):
    samples = _samples(model, opts, n, state, period, params)  # inlined into this trace
    return samples, jnp.any(model.outside_domain(samples.T, params))


def orbit_samples_outside(model: AbstractModel, params, orbit: PeriodicOrbit, n: int = 128,
                          options: ShootingOptions = DEFAULT_SHOOTING) -> tuple[np.ndarray, bool]:
    """`orbit_samples`, and whether any of them is outside the model's domain
    (`model.outside_domain`), in one compiled call."""
    samples, outside = _samples_outside(model, options, n, jnp.asarray(orbit.state), jnp.asarray(orbit.period),
                                        jax_params(params))
    return np.asarray(samples), bool(outside)


@filter_jit
def _sampled_velocity(model, opts: ShootingOptions, n: int, state, period, params):
    return model.velocity(_samples(model, opts, n, state, period, params), params)


def orbit_sampled_velocity(model: AbstractModel, params, orbit: PeriodicOrbit, n: int = 128,
                           options: ShootingOptions = DEFAULT_SHOOTING) -> np.ndarray:
    """The rolling velocity v_b at `orbit_samples`' n states, (n,), in one compiled call
    (evaluated eagerly, `model.velocity` dispatches each of its operations separately)."""
    return np.asarray(_sampled_velocity(model, options, n, jnp.asarray(orbit.state), jnp.asarray(orbit.period),
                                        jax_params(params)))


@filter_jit
def vector_field_at(model, state, params):
    """f(state) = dy/dt, compiled: evaluated eagerly, each of the model's operations is a
    separate dispatch (about 10 ms for the barrel, which the continuations pay per point)."""
    return model.vector_field(0.0, state, params)


def amplitude(model: AbstractModel, samples: np.ndarray) -> float:
    """Half the largest peak-to-peak range of the actuator coordinates (`model.actuator_indices`,
    the ball positions x_k of the barrels): the catalogue's definition."""
    return float(0.5 * np.max(np.ptp(samples[:, list(model.actuator_indices)], axis=0)))
