"""Batched integration of a model: the only module that calls diffrax.

`integrate(model, params, y0, t1)` solves dy/dt = f(y; params) for every
(parameters, initial state) pair of a batch. Parameter fields and the leading
axes of `y0` broadcast against each other like numpy arrays, so one parameter
set × N states, or an (a, ε) grid × M states, is one call::

    params = model.default_params().replace(a=a_grid[:, None, None], eps=eps_grid[None, :, None])
    result = integrate(model, params, y0_samples[None, None], t1=600.0)   # batch (n_a, n_eps, M)

How to integrate is an engine, immutable data in the manner of diffrax (a
solver is data), with two implementations behind `AbstractEngine`:

- `RungeKutta(tableau=RK4, dt=0.01)` (the default, the production path): a
  fixed-step explicit Runge–Kutta method given by its Butcher tableau
  (`ButcherTableau`: classical RK4, or `RK3`, `HEUN`, `MIDPOINT`, `RALSTON`),
  its stages unrolled over the tableau's static coefficients in one
  `lax.fori_loop` over a structure-of-arrays batch (a tuple of one (n,) array
  per coordinate, `model.integration_rates`), in the model's integration
  coordinates (`model.to_integration`: the barrel carries cos φ, sin φ, which
  removes all trigonometry from the vector field; they are renormalised every
  `renorm_every` steps), split over one XLA host device per core with
  `shard_map`. See docs/performance.md for what each choice bought.
- `Diffrax(solver=diffrax.Tsit5(), controller=diffrax.PIDController(...))`:
  any diffrax solver and step-size controller, a vmapped
  `diffrax.diffeqsolve` with a terminating event.

Beside the tableaus, `EmbeddedPair` (Dormand and Prince's 5(4), `DOPRI5`) adds
an embedded solution's weights to a tableau, and `embedded_step` one step with
its error estimate: the attractor search's own step control
(`attractors/stream.py`, docs/attractors.md, "Adaptive steps").

`Solver(method="rk4" | "rk3" | "heun" | "midpoint" | "ralston" | "tsit5" |
"dopri5" | "dopri8", dt=…, rtol=…, atol=…)` builds the engine a method name
stands for (the vocabulary of a job file's `mapping.solver`). `flow_map`, the
differentiable flow map of shooting and Floquet multipliers, takes the same
engines.

The batch is cut into chunks of `chunk_size` trajectories (the last chunk is
padded, so every chunk reuses the same compiled function); memory is bounded
by the chunk size, not by the batch.

Every trajectory ends with a `Status`:

- ``ok``: reached t1;
- ``max_steps``: ran out of solver steps before t1 (adaptive solvers only);
- ``non_finite``: the state became non-finite, or a non-angle coordinate
  exceeded the engine's `divergence_bound` (the trajectory is stopped there);
- ``off_rod`` (`Status.OUTSIDE_DOMAIN`): the state left the region where the
  model holds (`model.outside_domain`; for the barrels a ball left its rod,
  |x_k| > R). The trajectory is stopped at the end of the step on which it
  happened: outside that region the model is not physics, and for the barrels
  an end stop would invent dynamics (and stiffness) that the paper's robots do
  not have;
- ``solver_failed``: any other diffrax failure.

Trajectories stopped early have `t_final < t1`; their window samples after
`t_final` are NaN.
"""

from __future__ import annotations

import abc
import dataclasses
import enum
import functools
import math
from typing import ClassVar

import phasejax._jaxconfig  # noqa: F401  (float64 and the compilation cache, before jax is used)
import diffrax
import jax
import jax.numpy as jnp
import numpy as np

from ._exported import filter_jit
from ._display import html_table, value_text
from .errors import ParameterError, check_value
from .models._base import AbstractModel, AbstractParams


class Status(enum.IntEnum):
    """How a trajectory's integration ended (the list in the module docstring).

    `OUTSIDE_DOMAIN` is decided by the model's `outside_domain` hook; `OFF_ROD`,
    the barrels' name for it, is the same member (an alias)."""

    OK = 0
    MAX_STEPS = 1
    NON_FINITE = 2
    OUTSIDE_DOMAIN = 3
    SOLVER_FAILED = 4
    OFF_ROD = 3

    @property
    def label(self) -> str:
        """The name printed, and stored in datasets and JSON (``ok``, …, ``off_rod``)."""
        return _STATUS_LABELS[self]


#: Status names as files, JSON and tables spell them: a stored format, in which
#: OUTSIDE_DOMAIN is the barrels' word "off_rod".
_STATUS_LABELS = {Status.OK: "ok", Status.MAX_STEPS: "max_steps", Status.NON_FINITE: "non_finite",
                  Status.OUTSIDE_DOMAIN: "off_rod", Status.SOLVER_FAILED: "solver_failed"}


# -- Butcher tableaus: a fixed-step explicit Runge–Kutta method as data ---------


@dataclasses.dataclass(frozen=True)
class ButcherTableau:
    """An explicit Runge–Kutta method: stage i evaluates f at y + h Σ_{j<i} a[i][j] k_j,
    the step is y + h Σ_i b[i] k_i. `a` holds the strictly lower rows (row i has i
    entries, row 0 none), `c` the nodes (c_i = Σ_j a_ij, checked; the models are
    autonomous, docs/model.md, so the nodes enter nowhere else), `order` the
    convergence order (what tests/test_flow.py measures).

    The kernels unroll the stages in Python over these static numbers, so XLA
    compiles exactly the arithmetic the coefficients ask for (a zero
    coefficient costs nothing, a coefficient of one no multiplication), and
    the step's sum is written as `_weighted_sum` groups it: for RK4 the same
    expression, bit for bit, as the hand-written kernel it replaced
    (docs/performance.md, "Fixed-step RK4, the method as data")."""

    name: str
    a: tuple[tuple[float, ...], ...]
    b: tuple[float, ...]
    c: tuple[float, ...]
    order: int

    def __post_init__(self):
        s = len(self.b)
        if not (len(self.a) == len(self.c) == s >= 1) or any(len(row) != i for i, row in enumerate(self.a)):
            raise ParameterError("tableau", self.name, "rows a[i] of i entries, and as many b and c as stages")
        if not math.isclose(sum(self.b), 1.0, rel_tol=0, abs_tol=1e-12):
            raise ParameterError("tableau", self.name, "weights b summing to 1 (a consistent method)")
        if any(not math.isclose(sum(row), ci, rel_tol=0, abs_tol=1e-12) for row, ci in zip(self.a, self.c)):
            raise ParameterError("tableau", self.name, "nodes c_i equal to the row sums of a")

    @property
    def stages(self) -> int:
        return len(self.b)


def _weighted_sum(weights, terms):
    """Σ w_i t_i with the arithmetic a person writes for a tableau's weights: the
    smallest nonzero |w| taken out as a scale (returned apart, to multiply the
    step), each run of consecutive equal weights summed before it is scaled
    (RK4's (1, 2, 2, 1)/6 becomes k1 + 2 (k2 + k3) + k4, with scale 1/6),
    runs added left to right, zero weights skipped, weights of one not
    multiplied. Returns (scale, the sum); a consistent tableau (weights summing
    to 1) has a nonzero weight."""
    nonzero = [w for w in weights if w != 0]
    scale = min(abs(w) for w in nonzero)
    total, run, run_weight = None, None, None

    def flush(total, run, run_weight):
        if run is None:
            return total
        scaled = run if run_weight == 1.0 else run_weight * run
        return scaled if total is None else total + scaled

    for w, term in zip(weights, terms):
        if w == 0:
            continue
        relative = w / scale
        rounded = round(relative)
        relative = float(rounded) if abs(relative - rounded) < 1e-12 else relative
        if run is not None and relative == run_weight:
            run = run + term
        else:
            total = flush(total, run, run_weight)
            run, run_weight = term, relative
    return scale, flush(total, run, run_weight)


def _scaled_step(h, scale):
    """h · scale, as h / n where scale is 1/n for a whole n (RK4's dt / 6)."""
    inverse = 1.0 / scale
    if scale == 1.0:
        return h
    if abs(inverse - round(inverse)) < 1e-12:
        return h / float(round(inverse))
    return scale * h


def _stages(f, y, h, a, rows: bool, k1=None) -> list:
    """The stages k_i = f(y + h Σ_j a_ij k_j) for the rows `a` of a Butcher tableau,
    unrolled over its static coefficients (zeros skipped, ones not multiplied); `rows`:
    y is a tuple of (n,) rows, else one array; `k1`: f(y) where the caller has it."""
    def axpy(y, c, k):  # y + c·k on the state's layout
        return tuple(yi + c * ki for yi, ki in zip(y, k)) if rows else y + c * k

    ks = []
    for row in a:
        if not ks and k1 is not None:
            ks.append(k1)
            continue
        point = y
        for a_ij, k in zip(row, ks):
            if a_ij != 0:
                point = axpy(point, h if a_ij == 1.0 else a_ij * h, k)
        ks.append(f(point))
    return ks


def rk_step(f, y, h, tableau: ButcherTableau, rows: bool, k1=None):
    """One explicit Runge–Kutta step of `tableau` from y, unrolled over its static
    coefficients; `f` gives the rates at a state. `rows`: the state is a tuple
    of (n,) rows (the batched kernel's structure of arrays), else one array.
    `k1`: f(y), where the caller has it already (the streaming search carries it)."""
    ks = _stages(f, y, h, tableau.a, rows, k1)
    if not rows:
        scale, total = _weighted_sum(tableau.b, ks)
        return y + _scaled_step(h, scale) * total
    out = []
    for r, yr in enumerate(y):
        scale, total = _weighted_sum(tableau.b, [k[r] for k in ks])
        out.append(yr + _scaled_step(h, scale) * total)
    return tuple(out)


RK4 = ButcherTableau("rk4", a=((), (0.5,), (0.0, 0.5), (0.0, 0.0, 1.0)), b=(1 / 6, 1 / 3, 1 / 3, 1 / 6),
                     c=(0.0, 0.5, 0.5, 1.0), order=4)
RK3 = ButcherTableau("rk3", a=((), (0.5,), (-1.0, 2.0)), b=(1 / 6, 2 / 3, 1 / 6), c=(0.0, 0.5, 1.0), order=3)
HEUN = ButcherTableau("heun", a=((), (1.0,)), b=(0.5, 0.5), c=(0.0, 1.0), order=2)
MIDPOINT = ButcherTableau("midpoint", a=((), (0.5,)), b=(0.0, 1.0), c=(0.0, 0.5), order=2)
RALSTON = ButcherTableau("ralston", a=((), (2 / 3,)), b=(0.25, 0.75), c=(0.0, 2 / 3), order=2)


@dataclasses.dataclass(frozen=True)
class EmbeddedPair(ButcherTableau):
    """An embedded explicit Runge–Kutta pair: the tableau's `b` advance the
    solution (order `order`), `b_hat` give a second solution of order
    `embedded_order` from the same stages, and their difference
    e = h Σ_i (b_i − b̂_i) k_i estimates the local error of the lower-order one,
    O(h^(embedded_order + 1)), which a step-size controller keeps below a
    tolerance. `fsal` (first same as last): the last stage row of `a` is `b`
    (and b's last weight is 0), so the last stage is f(y_{n+1}), the first
    stage of the next step (checked)."""

    b_hat: tuple[float, ...] = ()
    embedded_order: int = 0
    fsal: bool = False

    def __post_init__(self):
        super().__post_init__()
        if len(self.b_hat) != self.stages:
            raise ParameterError("tableau", self.name, "as many embedded weights b_hat as stages")
        if not math.isclose(sum(self.b_hat), 1.0, rel_tol=0, abs_tol=1e-12):
            raise ParameterError("tableau", self.name, "embedded weights b_hat summing to 1 (a consistent method)")
        if self.fsal and not (self.b[-1] == 0 and self.a[-1] == self.b[:-1]):
            raise ParameterError("tableau", self.name, "a last stage row equal to b (and b's last weight 0) "
                                                       "where fsal is set")


def embedded_step(f, y, h, pair: EmbeddedPair, k1=None):
    """One step of `pair` from y (a tuple of rows, the structure of arrays of the
    batched kernels), unrolled over its static coefficients; `h` a step per lane
    (or one). Returns (y_{n+1}, the error estimate e = y_{n+1} − ŷ_{n+1} as rows,
    f(y_{n+1}) where the pair is FSAL, else None). `k1`: f(y), where the caller
    has it (an FSAL pair's previous step made it)."""
    # an FSAL pair's last stage is f at the new state, evaluated below once the state is known
    ks = _stages(f, y, h, pair.a[:-1] if pair.fsal else pair.a, True, k1)

    def combination(weights, r):  # Σ_i w_i k_i[r] over the nonzero weights
        terms = [w * k[r] for w, k in zip(weights, ks) if w != 0]
        return functools.reduce(lambda p, q: p + q, terms)

    new = tuple(yr + h * combination(pair.b, r) for r, yr in enumerate(y))
    last = None
    if pair.fsal:
        last = f(new)
        ks.append(last)
    difference = tuple(bi - bh for bi, bh in zip(pair.b, pair.b_hat))
    error = tuple(h * combination(difference, r) for r in range(len(y)))
    return new, error, last


#: Dormand and Prince's 5(4) pair (J. Comput. Appl. Math. 6, 1980): order 5 advancing,
#: an order-4 error estimate, seven stages of which the last is the next step's first
DOPRI5 = EmbeddedPair(
    "dopri5",
    a=((), (1 / 5,), (3 / 40, 9 / 40), (44 / 45, -56 / 15, 32 / 9),
       (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729),
       (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656),
       (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84)),
    b=(35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0.0),
    c=(0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0), order=5,
    b_hat=(5179 / 57600, 0.0, 7571 / 16695, 393 / 640, -92097 / 339200, 187 / 2100, 1 / 40),
    embedded_order=4, fsal=True)
#: the embedded pairs the streaming attractor search steps with, by name (a job's
#: `mapping.solver.method`; `integrate` runs these names through diffrax instead)
EMBEDDED_PAIRS = {p.name: p for p in (DOPRI5,)}
#: the fixed-step methods by name (`Solver(method=...)`, a job's `mapping.solver.method`)
TABLEAUS = {t.name: t for t in (RK4, RK3, HEUN, MIDPOINT, RALSTON)}
#: the adaptive diffrax solvers by name
DIFFRAX_SOLVERS = {"tsit5": diffrax.Tsit5, "dopri5": diffrax.Dopri5, "dopri8": diffrax.Dopri8}
METHODS = tuple(TABLEAUS) + tuple(DIFFRAX_SOLVERS)


# -- engines: how to integrate, as data -------------------------------------------


@dataclasses.dataclass(frozen=True, kw_only=True)
class AbstractEngine(abc.ABC):
    """How `integrate` and `flow_map` integrate. An engine is immutable, hashable
    data (it keys compiled functions); two implementations: `RungeKutta` (fixed
    steps, a Butcher tableau) and `Diffrax` (any diffrax solver and step-size
    controller).

    `dt`: the step (fixed-step engines) or the first step (adaptive);
    `max_steps`: at most this many steps per trajectory (adaptive), or per
    stretch of a fixed-step flow map; `divergence_bound`: a trajectory whose
    non-angle coordinates exceed it is stopped as ``non_finite``."""

    dt: float = 0.01
    max_steps: int = 200_000
    divergence_bound: float = 1e8

    adaptive: ClassVar[bool]

    def __post_init__(self):
        for name in ("dt", "divergence_bound"):
            check_value(name, getattr(self, name))
        if self.max_steps < 1:
            raise ParameterError("max_steps", self.max_steps, "an integer >= 1")

    @property
    @abc.abstractmethod
    def method(self) -> str:
        """The method's name (``rk4``, ``tsit5``, ...): what provenance and messages show."""

    @abc.abstractmethod
    def _prepare(self, t0: float, t1: float, window: float | None, save_dt: float, n_window: int, dtype):
        """(window sample times or None, what `_solve_chunk` needs of the time grid)."""

    @abc.abstractmethod
    def _solve_chunk(self, model, n_window: int, grid, params, y0):
        """One padded chunk: numpy (final (n, dim), t_final (n,), status (n,), steps (n,), window or None)."""

    @abc.abstractmethod
    def flow_map(self, model, params, y0, T, fractions=None):
        """Φ_T(y0) (or the states at `fractions` · T), traceable and forward-differentiable;
        NaN where the solve failed (see `phasejax.flow.flow_map`)."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class RungeKutta(AbstractEngine):
    """A fixed-step explicit Runge–Kutta method (`tableau`, classical RK4 by
    default), the production path: one `lax.fori_loop` over a
    structure-of-arrays batch in the model's integration coordinates,
    renormalised every `renorm_every` steps, split over the host devices
    (module docstring; docs/performance.md). Its accuracy at dt = 0.01 s on
    the barrel is measured in docs/performance.md."""

    tableau: ButcherTableau = RK4
    renorm_every: int = 1000

    adaptive: ClassVar[bool] = False

    def __post_init__(self):
        super().__post_init__()
        if self.renorm_every < 1:
            raise ParameterError("renorm_every", self.renorm_every, "an integer >= 1")

    @property
    def method(self) -> str:
        return self.tableau.name

    def _prepare(self, t0, t1, window, save_dt, n_window, dtype):
        # t1 − t0 in a whole number of steps, the window sampled every `save_every`
        # of them (save_dt rounded to a multiple of the step)
        total = max(1, int(round((t1 - t0) / self.dt)))
        dt = (t1 - t0) / total
        save_every = max(1, int(round(save_dt / dt))) if n_window else 1
        n_pre = total - (n_window - 1) * save_every if n_window else total
        if n_pre < 0:
            raise ParameterError("window", window, f"<= t1 - t0 = {t1 - t0} at save_dt = {save_every * dt}")
        window_t = t1 - dt * save_every * np.arange(n_window - 1, -1, -1) if n_window else None
        return window_t, (t0, dt, jnp.asarray(dt, dtype=dtype), n_pre, save_every)

    def compiled(self, model, n_window: int, n_devices: int):
        """The jitted kernel over `n_devices` host devices (cached): run(params, y0 (dim, n), dt,
        n_pre, save_every) → final (n, dim), status (n,), steps (n,), window (n, n_window, dim) or None,
        after n_pre steps and then n_window − 1 samples `save_every` steps apart, NaN where a
        trajectory had stopped before the sample (benchmarks and tests call it directly)."""
        return _rk_compiled(model, self.tableau, n_window, self.divergence_bound, self.renorm_every, n_devices)

    def _solve_chunk(self, model, n_window, grid, params, y0):
        t0, dt, dt_traced, n_pre, save_every = grid
        n_devices = min(len(host_devices()), y0.shape[0])
        while y0.shape[0] % n_devices:
            n_devices -= 1
        run = self.compiled(model, n_window, n_devices)
        final, status, steps, window = jax.device_get(
            run(params, jnp.asarray(y0.T), dt_traced, jnp.int32(n_pre), jnp.int32(save_every)))
        t_final = (t0 + steps * dt).astype(final.dtype)
        return final, t_final, status, steps, window

    def flow_map(self, model, params, y0, T, fractions=None):
        """Between consecutive output times (0 → T, or the `fractions` f_j · T)
        it takes n_j = ⌈(f_j − f_{j−1}) T / dt⌉ steps of (f_j − f_{j−1}) T / n_j:
        the step counts are traced (a `fori_loop` with a traced bound, which
        forward mode and vmap go through), so the compiled function does not
        depend on T, and the result is a smooth function of T at fixed n_j. Its
        derivative is the exact derivative of the discrete map; the error
        against the flow is O(dt^order) (docs/attractors.md, "Certification").
        A stretch that would need more than `max_steps` steps (a Newton iterate
        whose T ran away) is not integrated: the result is NaN."""
        y0 = jnp.asarray(y0)
        T = jnp.asarray(T, dtype=y0.dtype)
        tableau, dt, max_steps = self.tableau, self.dt, self.max_steps

        def f(y):
            return model.vector_field(0.0, y, params)

        def advance(y, duration):
            wanted = jnp.ceil(jnp.abs(jax.lax.stop_gradient(duration)) / dt)
            too_long = ~(wanted <= max_steps)  # also NaN
            n = jnp.where(too_long, 1, jnp.maximum(1, wanted)).astype(jnp.int32)
            h = duration / n
            stepped = jax.lax.fori_loop(0, n, lambda _, y: rk_step(f, y, h, tableau, rows=False), y)
            return jnp.where(too_long, jnp.nan, stepped)

        def finite(y):
            return jnp.where(jnp.all(jnp.isfinite(y)), y, jnp.nan)

        if fractions is None:
            return finite(advance(y0, T))
        times = jnp.asarray(fractions, dtype=y0.dtype) * T
        gaps = jnp.diff(jnp.concatenate([jnp.zeros(1, dtype=y0.dtype), times]))

        def sample(y, gap):
            y = advance(y, gap)
            return y, y

        _, ys = jax.lax.scan(sample, y0, gaps)
        return jax.vmap(finite)(ys)


@dataclasses.dataclass(frozen=True, kw_only=True)
class Diffrax(AbstractEngine):
    """Any diffrax solver (`solver`, Tsit5 by default) with any step-size
    controller (`controller`, a PID controller at rtol = atol = 1e-8 by
    default): a vmapped `diffrax.diffeqsolve` with a terminating event; `dt` is
    the first step, `max_steps` the most steps per trajectory."""

    solver: diffrax.AbstractSolver = diffrax.Tsit5()
    controller: diffrax.AbstractStepSizeController = diffrax.PIDController(rtol=1e-8, atol=1e-8)

    adaptive: ClassVar[bool] = True

    @property
    def method(self) -> str:
        return type(self.solver).__name__.lower()

    def _prepare(self, t0, t1, window, save_dt, n_window, dtype):
        times = tuple(jnp.asarray(t, dtype=dtype) for t in (t0, t1, t1 - (window or 0.0)))
        window_t = np.linspace(t1 - (window or 0.0), t1, n_window) if n_window else None
        return window_t, times

    def _solve_chunk(self, model, n_window, grid, params, y0):
        return jax.device_get(_diffrax_solve(model, self, n_window, params, y0, *grid))

    def flow_map(self, model, params, y0, T, fractions=None):
        """Time is rescaled to s = t/T ∈ [0, 1], dy/ds = T f(y), so that T is an
        ordinary input rather than an integration bound (diffrax's adjoints do
        not differentiate a traced t1 in forward mode); `diffrax.ForwardMode`
        makes the jvp go through the adaptive loop. The first step is 1 % of the
        period (`dt` is in the model's time, and s is not). The Jacobian is the
        derivative of the discrete solution, which at tight tolerances equals
        the variational equation's to about the tolerance."""
        y0 = jnp.asarray(y0)

        def rescaled(s, y, args):
            p, period = args
            return period * model.vector_field(s, y, p)

        saveat = diffrax.SaveAt(t1=True) if fractions is None else diffrax.SaveAt(ts=jnp.asarray(fractions))
        sol = diffrax.diffeqsolve(
            diffrax.ODETerm(rescaled), self.solver, 0.0, 1.0, 1e-2, y0, args=(params, T),
            saveat=saveat, stepsize_controller=self.controller,
            max_steps=self.max_steps, adjoint=diffrax.ForwardMode(), throw=False,
        )
        ok = (sol.result == diffrax.RESULTS.successful) & jnp.all(jnp.isfinite(sol.ys))
        ys = jnp.where(ok, sol.ys, jnp.nan)
        return ys[-1] if fractions is None else ys


def Solver(method: str = "rk4", *, dt: float = 0.01, rtol: float = 1e-8, atol: float = 1e-8,  # noqa: N802
           max_steps: int = 200_000, divergence_bound: float = 1e8, renorm_every: int = 1000) -> AbstractEngine:
    """The engine a method name stands for (the vocabulary of a job's
    `mapping.solver`, docs/jobs.md): a tableau name (``rk4``, the default;
    ``rk3``, ``heun``, ``midpoint``, ``ralston``) gives `RungeKutta` at step
    `dt` (`rtol`, `atol` unused; `max_steps` bounds a flow map's stretch); a
    diffrax name (``tsit5``, ``dopri5``, ``dopri8``) gives `Diffrax` with a PID
    controller at `rtol`, `atol`, first step `dt`, at most `max_steps` steps
    (`renorm_every` unused). For another diffrax solver or controller build
    `Diffrax(solver=..., controller=...)` directly."""
    for name, value in (("rtol", rtol), ("atol", atol)):  # checked for every method, as a job file's are
        check_value(name, value)
    if method in TABLEAUS:
        return RungeKutta(tableau=TABLEAUS[method], dt=dt, max_steps=max_steps, divergence_bound=divergence_bound,
                          renorm_every=renorm_every)
    if method not in DIFFRAX_SOLVERS:
        raise ParameterError("method", method, f"one of {', '.join(METHODS)}")
    return Diffrax(solver=DIFFRAX_SOLVERS[method](), controller=diffrax.PIDController(rtol=rtol, atol=atol), dt=dt,
                   max_steps=max_steps, divergence_bound=divergence_bound)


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

    @property
    def status_names(self) -> np.ndarray:
        """`status` as names (``ok``, ``max_steps``, ``non_finite``, ``off_rod``, ``solver_failed``), same shape."""
        names = np.array([s.label for s in Status])
        return names[np.asarray(self.status, dtype=int)]

    def _summary(self) -> list[tuple[str, str]]:
        rows = [("batch shape", str(self.batch_shape)), ("dim", str(self.final_state.shape[-1])),
                ("status", ", ".join(f"{k} {v}" for k, v in self.status_counts().items() if v) or "-"),
                ("t_final", value_text(self.t_final)), ("steps", value_text(self.n_steps))]
        if self.window_t is not None:
            rows.append(("window", f"{len(self.window_t)} samples, t {self.window_t[0]:g} .. {self.window_t[-1]:g}"))
        return rows

    def __repr__(self) -> str:
        return "FlowResult(" + "; ".join(f"{k} {v}" for k, v in self._summary()) + ")"

    def _repr_html_(self) -> str:
        return html_table(("", "FlowResult"), self._summary())


def host_devices() -> list:
    """The CPU devices the RK4 engine splits batches over (one per core when
    `phasejax` was imported before jax initialised; see phasejax/__init__.py)."""
    return jax.devices("cpu")


def _rk_kernel(model: AbstractModel, tableau: ButcherTableau, n_window: int, bound: float, renorm_every: int,
               params, y0, dt, n_pre, save_every):
    """`tableau`'s steps on one device's share: y0 (dim, n), params leaves (n,). Returns
    the final state (dim, n), status (n,), accepted steps (n,), window (n_window, dim, n),
    NaN at the samples after a trajectory stopped.

    The state is carried as a tuple of rows, one (n,) array per coordinate
    (structure of arrays), which XLA fuses far better than a stacked array."""
    u = tuple(model.to_integration(y0))
    unbounded = [i for i in range(len(u)) if i not in model.angle_indices]
    tree_map = jax.tree_util.tree_map

    def f(u):
        return model.integration_rates(u, params)

    def step(_, carry):
        u, status, steps = carry
        new = rk_step(f, u, dt, tableau, rows=True)
        alive = status == Status.OK
        off = model.outside_domain_rows(new, params)
        largest = functools.reduce(jnp.maximum, [jnp.abs(new[i]) for i in unbounded])
        bad = ~(largest <= bound)  # NaN fails every comparison
        status = jnp.where(alive & off, jnp.int8(Status.OUTSIDE_DOMAIN),
                           jnp.where(alive & bad, jnp.int8(Status.NON_FINITE), status))
        return tree_map(lambda a, b: jnp.where(alive, a, b), new, u), status, steps + alive

    def renormalise(u):
        return tuple(model.renormalise(jnp.stack(u)))

    def advance(carry, n_steps):
        def segment(_, carry):
            u, status, steps = jax.lax.fori_loop(0, renorm_every, step, carry)
            return renormalise(u), status, steps

        carry = jax.lax.fori_loop(0, n_steps // renorm_every, segment, carry)
        u, status, steps = jax.lax.fori_loop(0, n_steps % renorm_every, step, carry)
        return renormalise(u), status, steps

    def state(u):
        return model.from_integration(jnp.stack(u))

    def recorded(carry, count):
        # a trajectory that stopped before its `count`-th step has no state there: NaN (masked
        # here, not in numpy afterwards, where it copied every window of a batch with a stop)
        u, _, steps = carry
        return jnp.where(steps < count, jnp.nan, state(u))

    n = y0.shape[1]
    carry = (u, jnp.zeros(n, dtype=jnp.int8), jnp.zeros(n, dtype=jnp.int32))
    carry = advance(carry, n_pre)
    window = None
    if n_window:
        window = jnp.zeros((n_window,) + y0.shape, dtype=y0.dtype).at[0].set(recorded(carry, n_pre))

        def sample(j, saved):
            carry, window = saved
            carry = advance(carry, save_every)
            return carry, window.at[j].set(recorded(carry, n_pre + j * save_every))

        carry, window = jax.lax.fori_loop(1, n_window, sample, (carry, window))
    u, status, steps = carry
    return state(u), status, steps, window


@functools.lru_cache(maxsize=32)
def _rk_compiled(model: AbstractModel, tableau: ButcherTableau, n_window: int, bound: float, renorm_every: int,
                 n_devices: int):
    kernel = functools.partial(_rk_kernel, model, tableau, n_window, bound, renorm_every)
    if n_devices > 1:
        kernel = _sharded(kernel, n_window, n_devices)

    def batch_first(*args):  # transpose inside XLA: far cheaper than numpy on big windows
        final, status, steps, window = kernel(*args)
        return final.T, status, steps, None if window is None else jnp.transpose(window, (2, 0, 1))

    return jax.jit(batch_first)


def _sharded(kernel, n_window: int, n_devices: int):
    mesh = jax.sharding.Mesh(np.array(host_devices()[:n_devices]), ("batch",))
    batch = jax.sharding.PartitionSpec("batch")
    columns = jax.sharding.PartitionSpec(None, "batch")
    scalar = jax.sharding.PartitionSpec()
    out_specs = (columns, batch, batch, jax.sharding.PartitionSpec(None, None, "batch") if n_window else None)
    return jax.shard_map(kernel, mesh=mesh, in_specs=(batch, columns, scalar, scalar, scalar),
                         out_specs=out_specs, check_vma=False)


@filter_jit
def _diffrax_solve(model: AbstractModel, engine: Diffrax, n_window: int, params, y0, t0, t1, window_start):
    non_angles = np.array([i for i in range(model.dim) if i not in model.angle_indices])

    def outside(t, y, args, **kwargs):
        return model.outside_domain(y, args)

    def diverged(t, y, args, **kwargs):
        return ~jnp.all(jnp.isfinite(y)) | (jnp.max(jnp.abs(y[non_angles])) > engine.divergence_bound)

    if n_window:
        saveat = diffrax.SaveAt(ts=window_start + (t1 - window_start) * jnp.linspace(0.0, 1.0, n_window), t1=True)
    else:
        saveat = diffrax.SaveAt(t1=True)

    def one(p, y):
        sol = diffrax.diffeqsolve(
            diffrax.ODETerm(model.vector_field), engine.solver, t0, t1, engine.dt, y, args=p,
            saveat=saveat, stepsize_controller=engine.controller, max_steps=engine.max_steps,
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
            [Status.OUTSIDE_DOMAIN, Status.NON_FINITE, Status.OK, Status.MAX_STEPS],
            Status.SOLVER_FAILED,
        )
        window = None
        if n_window:
            reached = (jnp.arange(n_window) < last) & jnp.isfinite(sol.ts[:-1])
            window = jnp.where(reached[:, None], sol.ys[:-1], jnp.nan)
        return final, t_final, status.astype(jnp.int8), sol.stats["num_accepted_steps"], window

    return jax.vmap(one)(params, y0)


MAX_WINDOW_SAMPLES = 10_000_000  # samples per trajectory's window: beyond it, no memory holds a batch


def check_run(model: AbstractModel, y0, t0: float, t1: float, window: float | None, save_dt: float):
    """The initial states as an array (..., dim) and the number of window samples (0 without a
    window), after checking them, the time span and the window; a `ParameterError` names the
    first bad one. `integrate` and `protocols.integrate_schedule` check their arguments here."""
    y0 = np.asarray(y0, dtype=float)
    if y0.ndim < 1 or y0.shape[-1] != model.dim:
        raise ParameterError(
            "y0", f"shape {y0.shape}", f"shape (..., {model.dim}) with state ({', '.join(model.state_names)})"
        )
    check_value("y0", y0, "any")
    if not (math.isfinite(t0) and math.isfinite(t1) and t1 > t0):
        raise ParameterError("t1", t1, f"finite and > t0 = {t0}")
    n_window = 0
    if window is not None:
        if not (math.isfinite(window) and 0 < window <= t1 - t0):
            raise ParameterError("window", window, f"> 0 and <= t1 - t0 = {t1 - t0}")
        check_value("save_dt", save_dt)
        if not window / save_dt <= MAX_WINDOW_SAMPLES:  # a save_dt of 1e-300 overflowed int() here
            raise ParameterError("save_dt", save_dt, f">= window / {MAX_WINDOW_SAMPLES:.0e} = "
                                                     f"{window / MAX_WINDOW_SAMPLES:g} (at most that many samples)")
        n_window = int(round(window / save_dt)) + 1
    return y0, n_window


#: the smallest chunk a batch is cut into; a rest below it is padded to a power of two (at least 64)
MIN_CHUNK = 256


def padded_size(n: int) -> int:
    """n rounded up to a power of two, at least 64: the batch sizes the compiled helpers
    of the attractor search see, so that a process compiles few shapes (a new size is a
    new compile, or at least a load from the persistent cache: tens of ms)."""
    if n < 1:
        raise ValueError(f"padded_size: n = {n}; at least one row is needed")
    return max(64, 1 << (n - 1).bit_length())


def padded_take(n: int) -> np.ndarray:
    """Indices 0 … n−1 padded with n−1 to `padded_size(n)`: x[padded_take(len(x))] pads
    any batch by repeating its last row, and out[:n] drops the padding again."""
    return np.minimum(np.arange(padded_size(n)), n - 1)


def chunk_spans(n: int, chunk_size: int) -> list[tuple[int, int, int]]:
    """How `integrate` cuts a batch of n: (start, stop, compiled size) per call.

    Whole chunks of `chunk_size` first; the rest in powers of two, largest first,
    down to `MIN_CHUNK`; what is left below that padded to a power of two (at least
    64). Every size but `chunk_size` is a power of two, so that the attractor
    search's shrinking batches reuse a few compiled shapes, and a batch pads by less
    than `MIN_CHUNK` trajectories: padding 3 600 (a fig2 row) to 4 096, as one
    power of two, integrated 14 % of the lanes for nothing (docs/performance.md,
    "Host devices with `shard_map`")."""
    spans, start = [], 0
    while n - start >= chunk_size:
        spans.append((start, start + chunk_size, chunk_size))
        start += chunk_size
    while n - start >= MIN_CHUNK:
        size = 1 << ((n - start).bit_length() - 1)
        spans.append((start, start + size, size))
        start += size
    if start < n:
        spans.append((start, n, min(chunk_size, padded_size(n - start))))
    return spans


def integrate(
    model: AbstractModel,
    params: AbstractParams,
    y0,
    t1: float,
    *,
    t0: float = 0.0,
    window: float | None = None,
    save_dt: float = 0.05,
    solver: AbstractEngine = RungeKutta(),
    chunk_size: int = 4096,
    dtype=jnp.float64,
) -> FlowResult:
    """Integrate a broadcast batch of (params, y0) from t0 to t1.

    `y0` has shape (..., model.dim); each parameter field is a scalar or an
    array; all leading shapes broadcast to the batch shape. With `window`, the
    states on [t1 − window, t1] are saved every `save_dt` (for a fixed-step
    engine: rounded to a whole number of steps; `FlowResult.window_t` has the
    sample times). `solver` is the engine (`RungeKutta`, the default: RK4 at
    dt = 0.01; `Diffrax`; or `Solver(method=...)` by name).
    `dtype` (float64 by default, or float32) is the precision of the whole
    computation.
    """
    params = params.validate()
    y0, n_window = check_run(model, y0, t0, t1, window, save_dt)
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

    window_t, grid = solver._prepare(t0, t1, window, save_dt, n_window, dtype)
    for start, stop, size in chunk_spans(n, chunk_size):
        take = np.minimum(np.arange(start, start + size), n - 1)  # pad by repeating the last one
        chunk_params = flat_params.take(take)
        m = stop - start
        out = solver._solve_chunk(model, n_window, grid, chunk_params, flat_y0[take])
        final[start:stop], t_final[start:stop], status[start:stop], n_steps[start:stop] = (o[:m] for o in out[:4])
        if n_window:
            saved[start:stop] = out[4][:m]
    if n_window:
        saved = saved.reshape(batch_shape + (n_window, model.dim))
    return FlowResult(
        final_state=final.reshape(batch_shape + (model.dim,)),
        t_final=t_final.reshape(batch_shape),
        status=status.reshape(batch_shape),
        n_steps=n_steps.reshape(batch_shape),
        window_t=window_t,
        window=saved,
    )


# -- a differentiable flow map, for shooting and Floquet multipliers ----------


#: the flow map's default engine: Dopri8 at rtol = atol = 1e-11, at most 1e5 steps
FLOW_MAP_ENGINE = Diffrax(solver=diffrax.Dopri8(), controller=diffrax.PIDController(rtol=1e-11, atol=1e-11),
                          max_steps=100_000)


def flow_map(model: AbstractModel, params, y0, T, *, fractions=None, engine: AbstractEngine = FLOW_MAP_ENGINE):
    """Φ_T(y0), the state at time T of the solution from y0 (shape (dim,)), by `engine`.

    Traceable and differentiable in forward mode (`jax.jvp`, `jax.jacfwd`) in
    y0, T and the parameters: `phasejax.cycles` gets monodromy matrices
    ∂Φ_T/∂y0 and the period derivative ∂Φ_T/∂T = f(Φ_T) from it. How each
    engine makes T an ordinary input: `Diffrax.flow_map` (rescaled time, the
    default, Dopri8 at 1e-11) and `RungeKutta.flow_map` (⌈T/dt⌉ equal steps,
    their count traced, so one compiled function serves every period and a
    vmapped batch of orbits of different periods).

    With `fractions` (a sorted 1-D array in [0, 1]) it returns the states at
    times `fractions * T`, shape (n, dim). A failed solve (out of steps, or
    non-finite) returns NaN, so that Newton iterations see it.
    """
    return engine.flow_map(model, params, y0, T, fractions)
