"""Parameter schedules: piecewise-constant parameters, integrated from given states.

A `Schedule` is a list of steps ``[(t_0, {name: value, …}), (t_1, {…}), …]``
with t_0 ≤ t_1 ≤ …: from time t_k on, the named parameters take the given
values; the others keep the value they had (the base parameters before the
first step). So ``Schedule([(345.0, {"eps": 0.02})])`` runs at the base ε
until t = 345 s and at ε = 0.02 after.

`integrate_schedule(model, params, schedules, y0, t1)` integrates every
(schedule, initial state) pair of a batch. It cuts [t0, t1] at every step
time of every schedule in the batch and integrates the whole batch over each
piece with `phasejax.flow.integrate`, the parameters of each trajectory on
that piece being a traced (n,) array per field: one compiled function serves
every piece and every schedule, and a batch of schedules costs one
integration of the batch, not one per schedule.

With the fixed-step RK4 engine every step time is rounded to the step grid
t0 + k·dt, so each piece is a whole number of steps of exactly dt: a run then
takes the same RK4 steps whatever other schedules share its batch (they only
add cuts, and a cut between two steps changes nothing but the renormalisation
of (cos φ, sin φ), at the 1e-15 level). Adaptive solvers restart at every cut,
so there a run agrees with its single run to the solver's tolerance.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence

import numpy as np

from .flow import AbstractEngine, FlowResult, RungeKutta, Status, check_run, integrate
from .models import AbstractModel, AbstractParams, ParameterError


@dataclasses.dataclass(frozen=True)
class Schedule:
    """Piecewise-constant parameter changes: `steps` ((t_k, {name: value}), …),
    times nondecreasing; a step sets its parameters from t_k on."""

    steps: tuple[tuple[float, Mapping[str, float]], ...] = ()

    def __init__(self, steps: Sequence = ()):
        clean = []
        for k, step in enumerate(steps):
            try:
                t, changes = step
            except (TypeError, ValueError):
                raise ParameterError(f"schedule[{k}]", step, "a (time, {name: value}) pair") from None
            t = float(t)
            if not math.isfinite(t):
                raise ParameterError(f"schedule[{k}].t", t, "finite")
            if clean and t < clean[-1][0]:
                raise ParameterError(f"schedule[{k}].t", t, f">= the previous step's time {clean[-1][0]}")
            if not isinstance(changes, Mapping):
                raise ParameterError(f"schedule[{k}].params", changes, "a mapping of parameter names to values")
            clean.append((t, {str(name): float(v) for name, v in changes.items()}))
        object.__setattr__(self, "steps", tuple(clean))

    @property
    def times(self) -> tuple[float, ...]:
        return tuple(t for t, _ in self.steps)

    def values_at(self, t: float) -> dict[str, float]:
        """The parameters this schedule has set by time t (steps with t_k <= t)."""
        out: dict[str, float] = {}
        for t_k, changes in self.steps:
            if t_k <= t:
                out.update(changes)
        return out

    def params_at(self, params: AbstractParams, t: float) -> AbstractParams:
        """`params` with this schedule's values at time t."""
        return params.replace(**self.values_at(t))


def _as_schedule(s) -> Schedule:
    return s if isinstance(s, Schedule) else Schedule(s)


def integrate_schedule(
    model: AbstractModel,
    params: AbstractParams,
    schedules,
    y0,
    t1: float,
    *,
    t0: float = 0.0,
    window: float | None = None,
    save_dt: float = 0.05,
    solver: AbstractEngine = RungeKutta(),
    chunk_size: int = 4096,
) -> FlowResult:
    """Integrate every (schedule, initial state) pair from t0 to t1.

    `params` holds the base parameters (scalars); `schedules` is one schedule
    (a `Schedule` or its list of steps) or a sequence of them; `y0` has shape
    (..., dim). The batch shape is (n_schedules, *y0 batch), or the y0 batch
    alone for a single schedule. With `window`, the states at
    t1 − window + j·save_dt (j = 0 … window/save_dt) are saved, across the
    schedules' cuts; `FlowResult.window_t` has the times.

    A trajectory stopped on one piece (`Status` other than ok) stays stopped:
    its final state, t_final and status are those of the stop, and its window
    samples after it are NaN.
    """
    params = params.validate()
    if params.batch_shape() != ():
        raise ParameterError("params", f"batch shape {params.batch_shape()}",
                             "scalar base parameters (batch over schedules and initial states)")
    # one schedule (its steps, or none) or a sequence of schedules
    single = isinstance(schedules, Schedule) or len(schedules) == 0 or (
        not isinstance(schedules[0], Schedule) and _looks_like_step(schedules[0]))
    scheds = [_as_schedule(schedules)] if single else [_as_schedule(s) for s in schedules]
    for s in scheds:  # names and values checked once, before any work
        for t_k, _ in s.steps:
            s.params_at(params, t_k).validate()
    y0, n_samples = check_run(model, y0, t0, t1, window, save_dt)

    def snap(t):
        return t if solver.adaptive else t0 + solver.dt * round((t - t0) / solver.dt)

    # the schedules as integrated: step times on the step grid, steps before t0 at t0
    scheds = [Schedule([(max(snap(t), t0), v) for t, v in s.steps]) for s in scheds]
    cuts = sorted({t for s in scheds for t in s.times if t0 < t < t1})
    sample_t = None
    if window is not None:
        sample_t = t1 - save_dt * np.arange(n_samples - 1, -1, -1)
        # every piece that holds samples ends on one, so that `integrate`'s window
        # (the last stretch of a call, ending at its t1) lands on the sample grid
        extra = [float(sample_t[np.searchsorted(sample_t, c, side="right") - 1]) for c in cuts
                 if c > sample_t[0]]
        cuts = sorted(set(cuts) | {snap(t) for t in extra if t0 < snap(t) < t1})
    edges = [t0] + cuts + [t1]

    batch_shape = (len(scheds),) * (not single) + y0.shape[:-1]
    n_y0 = math.prod(y0.shape[:-1])
    flat_y0 = y0.reshape(n_y0, model.dim)
    n = len(scheds) * n_y0
    state = np.tile(flat_y0, (len(scheds), 1))
    start_state = state.copy()
    status = np.zeros(n, dtype=np.int8)
    t_final = np.full(n, float(t1))
    n_steps = np.zeros(n, dtype=np.int64)
    saved = np.full((n, len(sample_t), model.dim), np.nan) if sample_t is not None else None
    if saved is not None and np.isclose(sample_t[0], t0):
        saved[:, 0] = state

    for lo, hi in zip(edges[:-1], edges[1:]):
        piece = _piece_params(params, scheds, lo, n_y0)
        alive = status == Status.OK
        # stopped trajectories ride along from a harmless state (their own start),
        # so that the batch keeps its shape; their results are dropped
        y_in = np.where(alive[:, None], state, start_state)
        inside = None
        if sample_t is not None:
            tol = 1e-9 * max(1.0, abs(hi))
            inside = np.nonzero((sample_t > lo + tol) & (sample_t <= hi + tol))[0]
        if inside is not None and len(inside) > 0:
            span = hi - sample_t[inside[0]]
            res = integrate(model, piece, y_in, hi, t0=lo, window=span if span > 0 else None,
                            save_dt=save_dt, solver=solver, chunk_size=chunk_size)
            got = res.window if span > 0 else res.final_state[:, None, :]
            got = got[:, -len(inside):]
            saved[np.ix_(np.nonzero(alive)[0], inside)] = got[alive]
        else:
            res = integrate(model, piece, y_in, hi, t0=lo, solver=solver, chunk_size=chunk_size)
        stopped_here = alive & (res.status != Status.OK)
        state[alive] = res.final_state[alive]
        n_steps[alive] += res.n_steps[alive]
        status[stopped_here] = res.status[stopped_here]
        t_final[stopped_here] = res.t_final[stopped_here]
        if saved is not None and inside is not None and len(inside):
            late = np.nonzero(stopped_here)[0]
            if len(late):  # samples past the stop are not states
                after = sample_t[inside][None, :] > res.t_final[late][:, None] + 1e-9
                block = saved[np.ix_(late, inside)]
                block[after] = np.nan
                saved[np.ix_(late, inside)] = block

    return FlowResult(
        final_state=state.reshape(batch_shape + (model.dim,)),
        t_final=t_final.reshape(batch_shape),
        status=status.reshape(batch_shape),
        n_steps=n_steps.reshape(batch_shape),
        window_t=sample_t,
        window=None if saved is None else saved.reshape(batch_shape + saved.shape[1:]),
    )


def _looks_like_step(item) -> bool:
    """A (time, mapping) pair: `schedules` was a single schedule's list of steps."""
    return isinstance(item, (tuple, list)) and len(item) == 2 and isinstance(item[1], Mapping)


def _piece_params(params: AbstractParams, scheds: list[Schedule], t: float, n_y0: int) -> AbstractParams:
    """The parameters on the piece starting at t: one value per trajectory for
    every field some schedule has changed by then, scalars for the rest."""
    values = [s.values_at(t) for s in scheds]
    changed = {name for v in values for name in v}
    changes = {}
    for name in changed:
        base = float(np.asarray(getattr(params, name)))
        per_schedule = np.array([v.get(name, base) for v in values])
        changes[name] = np.repeat(per_schedule, n_y0)
    return params.replace(**changes)


__all__ = ["Schedule", "integrate_schedule"]
