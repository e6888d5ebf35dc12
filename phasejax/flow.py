"""Batched integration of a model: the only module that calls diffrax.

`integrate(model, params, y0, t1)` solves dy/dt = f(y; params) for every
(parameters, initial state) pair of a batch. Parameter fields and the leading
axes of `y0` broadcast against each other like numpy arrays, so one parameter
set × N states, or an (a, ε) grid × M states, is one call::

    params = model.default_params().replace(a=a_grid[:, None, None], eps=eps_grid[None, :, None])
    result = integrate(model, params, y0_samples[None, None], t1=600.0)   # batch (n_a, n_eps, M)

The batch is cut into chunks of `chunk_size` trajectories, each solved by one
compiled, vmapped `diffrax.diffeqsolve` (the last chunk is padded, so every
chunk reuses the same compiled function); memory is bounded by the chunk size,
not by the batch.

Every trajectory ends with a `Status`:

- ``ok``: reached t1;
- ``max_steps``: ran out of solver steps before t1;
- ``non_finite``: the state became non-finite, or a non-angle coordinate
  exceeded `Solver.divergence_bound` (the trajectory is stopped there);
- ``off_rod``: a ball left its rod (|x_k| > R, `model.outside_domain`). The
  trajectory is stopped at the end of the step on which it happened: outside
  the barrel the model is not physics, and an end stop would invent dynamics
  (and stiffness) that the paper's robots do not have;
- ``solver_failed``: any other diffrax failure.

Trajectories stopped early have `t_final < t1`; their window samples after
`t_final` are NaN.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from typing import Literal

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .models._base import AbstractModel, AbstractParams, ParameterError


class Status(enum.IntEnum):
    OK = 0
    MAX_STEPS = 1
    NON_FINITE = 2
    OFF_ROD = 3
    SOLVER_FAILED = 4

    @property
    def label(self) -> str:
        return self.name.lower()


class RK4(diffrax.AbstractERK):
    """The classical fourth-order Runge–Kutta method (fixed step only: it has
    no embedded error estimate)."""

    tableau = diffrax.ButcherTableau(
        c=np.array([0.5, 0.5, 1.0]),
        b_sol=np.array([1 / 6, 1 / 3, 1 / 3, 1 / 6]),
        b_error=np.zeros(4),
        a_lower=(np.array([0.5]), np.array([0.0, 0.5]), np.array([0.0, 0.0, 1.0])),
    )
    interpolation_cls = diffrax.ThirdOrderHermitePolynomialInterpolation.from_k

    def order(self, terms):
        return 4


_METHODS = {"tsit5": diffrax.Tsit5, "dopri5": diffrax.Dopri5, "dopri8": diffrax.Dopri8, "rk4": RK4}


@dataclasses.dataclass(frozen=True)
class Solver:
    """How to integrate.

    Adaptive (default): error per step below ``atol + rtol·|y|``, starting at
    step `dt0`. Fixed-step (``adaptive=False``): every step is `dt0`.
    """

    method: Literal["tsit5", "dopri5", "dopri8", "rk4"] = "tsit5"
    rtol: float = 1e-8
    atol: float = 1e-8
    dt0: float = 0.01
    adaptive: bool = True
    max_steps: int = 200_000
    divergence_bound: float = 1e8

    def __post_init__(self):
        if self.method not in _METHODS:
            raise ParameterError("method", self.method, f"one of {', '.join(_METHODS)}")
        if self.adaptive and self.method == "rk4":
            raise ParameterError("method", self.method, "an adaptive method (tsit5, dopri5, dopri8) when adaptive=True")
        for name in ("rtol", "atol", "dt0", "divergence_bound"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ParameterError(name, value, "finite and > 0")
        if self.max_steps < 1:
            raise ParameterError("max_steps", self.max_steps, "an integer >= 1")


@dataclasses.dataclass(frozen=True)
class FlowResult:
    """Integration results, as numpy arrays with the batch shape in front.

    final_state: (*batch, dim) the state at `t_final`.
    t_final:     (*batch,) t1, or the time the trajectory was stopped.
    status:      (*batch,) a `Status` code per trajectory.
    n_steps:     (*batch,) accepted solver steps.
    window_t:    (n_window,) sample times of the saved window, or None.
    window:      (*batch, n_window, dim) the saved states, or None.
    """

    final_state: np.ndarray
    t_final: np.ndarray
    status: np.ndarray
    n_steps: np.ndarray
    window_t: np.ndarray | None = None
    window: np.ndarray | None = None

    @property
    def batch_shape(self) -> tuple[int, ...]:
        return self.status.shape

    def status_counts(self) -> dict[str, int]:
        return {s.label: int(np.sum(self.status == s)) for s in Status}


def _check_finite_positive(name, value):
    if not (math.isfinite(value) and value > 0):
        raise ParameterError(name, value, "finite and > 0")


@eqx.filter_jit
def _solve_chunk(model: AbstractModel, solver: Solver, n_window: int, params, y0, t0, t1, window_start):
    non_angles = np.array([i for i in range(model.dim) if i not in model.angle_indices])

    def outside(t, y, args, **kwargs):
        return model.outside_domain(y, args)

    def diverged(t, y, args, **kwargs):
        return ~jnp.all(jnp.isfinite(y)) | (jnp.max(jnp.abs(y[non_angles])) > solver.divergence_bound)

    if n_window:
        saveat = diffrax.SaveAt(ts=window_start + (t1 - window_start) * jnp.linspace(0.0, 1.0, n_window), t1=True)
    else:
        saveat = diffrax.SaveAt(t1=True)
    controller = (
        diffrax.PIDController(rtol=solver.rtol, atol=solver.atol) if solver.adaptive else diffrax.ConstantStepSize()
    )

    def one(p, y):
        sol = diffrax.diffeqsolve(
            diffrax.ODETerm(model.vector_field), _METHODS[solver.method](), t0, t1, solver.dt0, y, args=p,
            saveat=saveat, stepsize_controller=controller, max_steps=solver.max_steps,
            event=diffrax.Event((outside, diverged)), throw=False,
        )
        # On an early stop diffrax writes the t1 entry right after the last saved
        # `ts` sample and fills the rest with inf: the final state is the last
        # entry with a finite time, wherever the layout puts it.
        last = jnp.max(jnp.where(jnp.isfinite(sol.ts), jnp.arange(sol.ts.shape[0]), 0))
        final, t_final = sol.ys[last], sol.ts[last]
        hit_outside, hit_diverged = sol.event_mask
        status = jnp.select(
            [hit_outside, hit_diverged | ~jnp.all(jnp.isfinite(final)),
             sol.result == diffrax.RESULTS.successful, sol.result == diffrax.RESULTS.max_steps_reached],
            [Status.OFF_ROD, Status.NON_FINITE, Status.OK, Status.MAX_STEPS],
            Status.SOLVER_FAILED,
        )
        window = None
        if n_window:
            reached = (jnp.arange(n_window) < last) & jnp.isfinite(sol.ts[:-1])
            window = jnp.where(reached[:, None], sol.ys[:-1], jnp.nan)
        return final, t_final, status.astype(jnp.int8), sol.stats["num_accepted_steps"], window

    return jax.vmap(one)(params, y0)


def integrate(
    model: AbstractModel,
    params: AbstractParams,
    y0,
    t1: float,
    *,
    t0: float = 0.0,
    window: float | None = None,
    save_dt: float = 0.05,
    solver: Solver = Solver(),
    chunk_size: int = 4096,
    dtype=jnp.float64,
) -> FlowResult:
    """Integrate a broadcast batch of (params, y0) from t0 to t1.

    `y0` has shape (..., model.dim); each parameter field is a scalar or an
    array; all leading shapes broadcast to the batch shape. With `window`, the
    states on [t1 − window, t1] are saved every `save_dt`. `dtype` (float64 by
    default, or float32) is the precision of the whole computation.
    """
    params = params.validate()
    y0 = np.asarray(y0, dtype=float)
    if y0.ndim < 1 or y0.shape[-1] != model.dim:
        raise ParameterError(
            "y0", f"shape {y0.shape}", f"shape (..., {model.dim}) with state ({', '.join(model.state_names)})"
        )
    if not np.all(np.isfinite(y0)):
        raise ParameterError("y0", y0[~np.isfinite(y0)].flat[0].item(), "finite numbers")
    if not (math.isfinite(t0) and math.isfinite(t1) and t1 > t0):
        raise ParameterError("t1", t1, f"finite and > t0 = {t0}")
    n_window = 0
    if window is not None:
        if not (math.isfinite(window) and 0 < window <= t1 - t0):
            raise ParameterError("window", window, f"> 0 and <= t1 - t0 = {t1 - t0}")
        _check_finite_positive("save_dt", save_dt)
        n_window = int(round(window / save_dt)) + 1
    if chunk_size < 1:
        raise ParameterError("chunk_size", chunk_size, "an integer >= 1")

    batch_shape = np.broadcast_shapes(y0.shape[:-1], params.batch_shape())
    n = math.prod(batch_shape)
    flat_params = jax.tree_util.tree_map(lambda leaf: leaf.reshape(n), params.broadcast(batch_shape, dtype))
    flat_y0 = np.broadcast_to(y0, batch_shape + (model.dim,)).reshape(n, model.dim).astype(dtype)

    final = np.empty((n, model.dim), dtype=dtype)
    t_final = np.empty(n, dtype=dtype)
    status = np.empty(n, dtype=np.int8)
    n_steps = np.empty(n, dtype=np.int64)
    saved = np.empty((n, n_window, model.dim), dtype=dtype) if n_window else None
    times = [jnp.asarray(t, dtype=dtype) for t in (t0, t1, t1 - (window or 0.0))]

    size = min(chunk_size, n)
    for start in range(0, n, size):
        stop = min(start + size, n)
        take = np.minimum(np.arange(start, start + size), n - 1)  # pad by repeating the last one
        chunk_params = jax.tree_util.tree_map(lambda leaf: leaf[take], flat_params)  # noqa: B023
        out = _solve_chunk(model, solver, n_window, chunk_params, flat_y0[take], *times)
        out = jax.device_get(out)
        m = stop - start
        final[start:stop], t_final[start:stop], status[start:stop], n_steps[start:stop] = (o[:m] for o in out[:4])
        if n_window:
            saved[start:stop] = out[4][:m]

    window_t = None
    if n_window:
        window_t = np.asarray(times[2] + (times[1] - times[2]) * np.linspace(0.0, 1.0, n_window))
        saved = saved.reshape(batch_shape + (n_window, model.dim))
    return FlowResult(
        final_state=final.reshape(batch_shape + (model.dim,)),
        t_final=t_final.reshape(batch_shape),
        status=status.reshape(batch_shape),
        n_steps=n_steps.reshape(batch_shape),
        window_t=window_t,
        window=saved,
    )
