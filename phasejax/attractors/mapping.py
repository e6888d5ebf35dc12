"""Map initial conditions to outcomes: integrate, look, and keep integrating
only the trajectories that have not settled.

Round r integrates every still-active trajectory for `t_transient` and then
records a `window`; those whose window shows a fixpoint or a periodic orbit
(`detect.describe_windows`) are done, the rest go on from where they stopped,
until `max_time` of integration per trajectory is spent (a trajectory that
misses the settle tolerance only narrowly is first looked at again, finely
sampled: `_refine`). Trajectories still
unsettled then get a largest-Lyapunov-exponent estimate (two nearby copies,
renormalised every `lyapunov_segment` s, Benettin-style) to tell chaos from a
torus.
"""

from __future__ import annotations

import dataclasses
import math

import phasejax._jaxconfig  # noqa: F401  (float64 and the compilation cache, before jax is used)
import equinox as eqx
import jax
import numpy as np

from ..flow import AbstractEngine, RungeKutta, Status, integrate, padded_take
from ..models import AbstractModel, ParameterError
from .classify import Outcome, classify_settled, classify_unsettled, from_status
from .detect import Features, describe_windows
from .kinds import Kind


@dataclasses.dataclass(frozen=True)
class GroupingOptions:
    """When two outcomes are one attractor, and two attractors mirror images
    (`group.py`; docs/attractors.md, "Grouping and symmetries").

    `feature_tol`: relative agreement of period, ⟨v_b⟩ and amplitude before
    two settled outcomes are compared as orbits; `orbit_tol`: the largest
    Hausdorff distance on the cylinder (plus the sampling spacing) between
    one attractor's orbit and the other's after the best symmetry;
    `fast_match`: rolling outcomes whose features agree this closely are one
    attractor without the orbit test (settled trajectories on one cycle agree
    to ~1e-5); `irregular_tol`: the agreement of ⟨v_b⟩ and amplitude that
    makes two quasi-periodic or chaotic outcomes one."""

    feature_tol: float = 0.02
    orbit_tol: float = 0.05
    fast_match: float = 1e-3
    irregular_tol: float = 0.05

    def __post_init__(self):
        for name in ("feature_tol", "orbit_tol", "fast_match", "irregular_tol"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ParameterError(name, value, "a finite number > 0")


@dataclasses.dataclass(frozen=True)
class MappingOptions:
    """Time budgets (s) and tolerances of the attractor search; `grouping`:
    how its outcomes are grouped into attractors (`GroupingOptions`)."""

    t_transient: float = 300.0
    window: float = 100.0
    save_dt: float = 0.05
    max_time: float = 1600.0
    settle_tol: float = 1e-3
    k_max: int = 32
    hysteresis: float = 0.25
    lyapunov_time: float = 200.0
    lyapunov_segment: float = 10.0
    lyapunov_tol: float = 0.02
    refine_factor: float = 20.0
    refine_window: float = 30.0
    solver: AbstractEngine = RungeKutta()
    chunk_size: int = 4096
    grouping: GroupingOptions = GroupingOptions()

    def __post_init__(self):
        for name in ("t_transient", "window", "save_dt", "max_time", "settle_tol", "hysteresis",
                     "lyapunov_time", "lyapunov_segment", "lyapunov_tol", "refine_factor", "refine_window"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ParameterError(name, value, "a finite number > 0")
        if self.t_transient + self.window > self.max_time:
            raise ParameterError("max_time", self.max_time,
                                 f">= t_transient + window = {self.t_transient + self.window}")
        if self.window < 4 * self.save_dt:
            raise ParameterError("window", self.window, f">= 4 save_dt = {4 * self.save_dt}")
        if not 0 < self.hysteresis < 1:
            raise ParameterError("hysteresis", self.hysteresis, "between 0 and 1")


@dataclasses.dataclass
class MappingResult:
    outcomes: list[Outcome]
    integrated_time: float  # trajectory-seconds actually integrated
    budget_time: float  # what integrating every trajectory to max_time would cost
    rounds: int


@eqx.filter_jit
def _vector_field_rows(model, params, states):
    """f at states (m, dim), params leaves (m,)."""
    return model.vector_field(0.0, states.T, params).T


def _field_of(model, params):
    """`describe_windows`' field(rows, states): f at states of the trajectories `rows`,
    padded to a power of two (at least 64) so that few shapes are compiled."""
    def field(rows, states):
        take = padded_take(len(rows))
        return np.asarray(_vector_field_rows(model, _take(params, rows[take]), states[take]))[:len(rows)]
    return field


def _take(params, index):
    return jax.tree_util.tree_map(lambda leaf: leaf[index], params)


def map_initial_conditions(model: AbstractModel, params, y0: np.ndarray, opts: MappingOptions,
                           progress=None) -> MappingResult:
    """Outcomes of the states y0 (n, dim); `params` is one parameter point or
    one per initial condition (fields broadcastable to (n,)). `progress(settled, n)`,
    if given, is called after every round of integration."""
    n = len(y0)
    params = params.broadcast((n,))
    outcomes: list[Outcome | None] = [None] * n
    state = np.array(y0, dtype=float)
    elapsed = np.zeros(n)
    active = np.arange(n)
    unsettled: list[int] = []
    round_length = opts.t_transient + opts.window
    rounds = 0
    while active.size:
        rounds += 1
        active_params = _take(params, active)
        result = integrate(model, active_params, state[active], round_length, window=opts.window,
                           save_dt=opts.save_dt, solver=opts.solver, chunk_size=opts.chunk_size)
        elapsed[active] += result.t_final
        state[active] = result.final_state
        ok = result.status == Status.OK
        # every trajectory still active has run `rounds` whole rounds; the first one's own
        # elapsed time was used here, and where it had stopped early (off the rod) the whole
        # batch got another round: results then depended on which cells shared the batch
        last_round = (rounds + 1) * round_length > opts.max_time + 1e-9
        features = iter(())
        if ok.any():
            ok_params = _take(active_params, ok)
            described = describe_windows(model, ok_params, result.window_t, result.window[ok],
                                         _field_of(model, ok_params), settle_tol=opts.settle_tol,
                                         k_max=opts.k_max, hysteresis=opts.hysteresis)
            _refine(model, ok_params, active[ok], described, state, elapsed, opts)
            features = iter(described)
        still = []
        for j, i in enumerate(active):
            if not ok[j]:
                outcomes[i] = from_status(int(result.status[j]), Features("unsettled", state=result.final_state[j]))
                continue
            feature = next(features)
            if feature.kind != "unsettled":
                outcomes[i] = classify_settled(feature)
            elif last_round:
                outcomes[i] = Outcome(Kind.UNRESOLVED, feature)  # refined below
                unsettled.append(i)
            else:
                still.append(i)
        active = np.asarray(still, dtype=int)
        if progress is not None:
            progress(n - active.size, n)

    if unsettled:
        exponents = largest_lyapunov(model, _take(params, np.asarray(unsettled)), state[unsettled], opts)
        for i, lam in zip(unsettled, exponents):
            outcomes[i] = classify_unsettled(outcomes[i].features, float(lam), opts.lyapunov_tol)
    return MappingResult(outcomes, float(elapsed.sum()), n * opts.max_time, rounds)


def _refine(model, params, rows, features: list[Features], state, elapsed, opts: MappingOptions) -> None:
    """Look again, finely sampled, at trajectories that missed `settle_tol` by
    less than `refine_factor`: on a sharp orbit the section points interpolated
    from the window's samples are off by ~h⁴ y⁽⁴⁾, which can exceed the
    tolerance on a settled cycle (seen at a = 2.3, ε = 0.25: return error
    2.5e-3 at save_dt = 0.05, 1.5e-5 at 0.01). They are integrated on for
    `refine_window` with a step of at most 0.005 s sampled every 0.01 s, and
    take those features if they settle. Updates `features`, `state`, `elapsed`."""
    near = [j for j, f in enumerate(features)
            if f.kind == "unsettled" and f.return_error < opts.refine_factor * opts.settle_tol]
    if not near:
        return
    near = np.asarray(near)
    fine = dataclasses.replace(opts.solver, dt=min(opts.solver.dt, 0.005)) if not opts.solver.adaptive \
        else opts.solver
    sub = _take(params, near)
    result = integrate(model, sub, state[rows[near]], opts.refine_window, window=opts.refine_window, save_dt=0.01,
                       solver=fine, chunk_size=opts.chunk_size)
    ok = result.status == Status.OK
    settled = _take(sub, ok)
    again = describe_windows(model, settled, result.window_t, result.window[ok], _field_of(model, settled),
                             settle_tol=opts.settle_tol, k_max=opts.k_max, hysteresis=opts.hysteresis) if ok.any() \
        else []
    for j, f in zip(near[ok], again):
        if f.kind != "unsettled":
            features[j] = f
            state[rows[j]] = result.final_state[np.searchsorted(near, j)]
            elapsed[rows[j]] += opts.refine_window


def largest_lyapunov(model: AbstractModel, params, states: np.ndarray, opts: MappingOptions,
                     d0: float = 1e-7) -> np.ndarray:
    """Largest Lyapunov exponent (1/s) of each state's orbit, from the growth of
    a copy displaced by d0, renormalised back to d0 every `lyapunov_segment`.

    The exponent is the least-squares slope of the accumulated log growth
    against time over the later half of `lyapunov_time` only. In the first
    half the displacement turns from its random start into the most unstable
    direction, and on an attracting torus that turn alone grows it by a
    bounded factor of up to e⁴–e⁵ (the two-rod barrel's slow drifting torus,
    docs/modes.md), which over all of 200 s reads as 0.02 /s, the chaos
    threshold; after it, the growth per segment of a torus still swings by
    ±1.5 about zero, and a slope through every segment's running total feels
    that swing less than the ratio of the last total to the time does. NaN
    where either copy failed to integrate. `params` leaves have shape (n,)."""
    n = len(states)
    params = jax.tree_util.tree_map(lambda leaf: np.concatenate([leaf, leaf]), params.broadcast((n,)))
    direction = np.random.default_rng(0).normal(size=model.dim)
    direction /= np.linalg.norm(direction)
    base = np.array(states, dtype=float)
    other = base + d0 * direction
    n_segments = max(1, int(round(opts.lyapunov_time / opts.lyapunov_segment)))
    n_aligning = n_segments // 2
    log_growth = np.zeros((n_segments - n_aligning + 1, n))  # running totals from the end of the aligning half
    failed = np.zeros(n, dtype=bool)
    for segment in range(n_segments):
        result = integrate(model, params, np.concatenate([base, other]), opts.lyapunov_segment,
                           solver=opts.solver, chunk_size=opts.chunk_size)
        failed |= (result.status[:n] != Status.OK) | (result.status[n:] != Status.OK)
        base, moved = result.final_state[:n], result.final_state[n:]
        gap = moved - base
        distance = np.linalg.norm(gap, axis=1)
        distance = np.where(distance > 0, distance, d0)
        if segment >= n_aligning:
            k = segment - n_aligning + 1
            log_growth[k] = log_growth[k - 1] + np.log(distance / d0)
        other = base + d0 * gap / distance[:, None]
    if n == 0:
        return np.zeros(0)
    times = opts.lyapunov_segment * np.arange(len(log_growth))
    exponents = np.polyfit(times, np.where(np.isfinite(log_growth), log_growth, 0.0), 1)[0]
    return np.where(failed, np.nan, exponents)
