"""Map initial conditions to outcomes: the streaming search (`stream.py`) gives
every initial condition a record, and the records are named here.

A record says how the trajectory settled (a fixpoint, a periodic orbit with
its k returns, p, q, period, amplitude and whether the velocity changed sign),
or that it did not within `max_time`, or how its integration stopped. Kinds
follow from it (`classify`, vectorised here): periodic orbits by p and the
velocity's sign; trajectories still unsettled at `max_time` get a
largest-Lyapunov-exponent estimate (two nearby copies, renormalised every
`lyapunov_segment` s, Benettin-style) to tell chaos from a torus.
"""

from __future__ import annotations

import dataclasses

import phasejax._jaxconfig  # noqa: F401  (float64 and the compilation cache, before jax is used)
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..flow import AbstractEngine, RungeKutta, Status, flow_map, integrate, padded_take
from ..errors import ParameterError, check_value
from ..models import AbstractModel
from .classify import Outcome
from .detect import VELOCITY_TOL, Features, orbit_mean_velocity
from .kinds import Kind
from .stream import FIXPOINT, PERIODIC, Records, StreamSettings, step_control, stream_search

#: steps a block of the adaptive search (at most 2 s of them: `StreamSettings.max_step`)
ADAPTIVE_BLOCK = 16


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
            check_value(name, getattr(self, name), scalar=True)


@dataclasses.dataclass(frozen=True)
class MappingOptions:
    """Time budgets (s) and tolerances of the attractor search (`stream.py`).

    `t_transient`: no trajectory is called settled before this time;
    `window`: a fixpoint stays within `settle_tol` over `window / 2` (the
    epochs of the search); `max_time`: the budget per trajectory;
    `settle_tol`, `k_max`, `hysteresis`: the return test, the longest period
    in returns, the zig-zag filter's depth; `lyapunov_*`: the exponent of
    trajectories still unsettled at `max_time`; `solver`: a fixed-step
    `RungeKutta` engine, or an adaptive engine of one of the search's embedded
    pairs (``Solver("dopri5", rtol=..., atol=..., dt=first step)``: each lane
    controls its own step, `stream.StreamSettings`); `lanes`: trajectories integrated side by side per
    host device; `save_dt`: the spacing of the one-period orbit samples that
    grouping compares (at most 128 a period); `grouping`: how outcomes are
    grouped into attractors (`GroupingOptions`)."""

    t_transient: float = 10.0
    window: float = 100.0
    save_dt: float = 0.05
    max_time: float = 1600.0
    settle_tol: float = 1e-3
    k_max: int = 32
    hysteresis: float = 0.25
    lyapunov_time: float = 200.0
    lyapunov_segment: float = 10.0
    lyapunov_tol: float = 0.02
    solver: AbstractEngine = RungeKutta()
    lanes: int = 1024
    grouping: GroupingOptions = GroupingOptions()

    def __post_init__(self):
        for name in ("t_transient", "window", "save_dt", "max_time", "settle_tol", "hysteresis",
                     "lyapunov_time", "lyapunov_segment", "lyapunov_tol"):
            check_value(name, getattr(self, name), scalar=True)
        if self.t_transient + self.window > self.max_time:
            raise ParameterError("max_time", self.max_time,
                                 f">= t_transient + window = {self.t_transient + self.window}")
        if self.window < 4 * self.save_dt:
            raise ParameterError("window", self.window, f">= 4 save_dt = {4 * self.save_dt}")
        if not 0 < self.hysteresis < 1:
            raise ParameterError("hysteresis", self.hysteresis, "between 0 and 1")
        if not (isinstance(self.k_max, int) and 1 <= self.k_max <= 64):
            raise ParameterError("k_max", self.k_max, "an integer from 1 to 64")
        if not (isinstance(self.lanes, int) and self.lanes >= 64):
            raise ParameterError("lanes", self.lanes, "an integer >= 64")
        if self.solver.adaptive:
            step_control(self.solver)

    def stream(self) -> StreamSettings:
        # a block is 2 s of fixed steps; an adaptive lane's blocks are ADAPTIVE_BLOCK steps of at
        # most 2 s / ADAPTIVE_BLOCK each (its step is not known in advance)
        block = ADAPTIVE_BLOCK if self.solver.adaptive else max(8, int(round(2.0 / self.solver.dt)))
        return StreamSettings(engine=self.solver, min_time=self.t_transient, max_time=self.max_time,
                              epoch=self.window / 2, settle_tol=self.settle_tol, k_max=self.k_max,
                              hysteresis=self.hysteresis, lanes=self.lanes, block=block)


@dataclasses.dataclass
class MappingResult:
    """Where each initial condition went: its record (`stream.Records`) and, per
    trajectory, its kind, direction and mean velocity (arrays of the batch's length)."""

    records: Records
    kinds: np.ndarray  # Kind per trajectory (an object array)
    directions: np.ndarray
    mean_velocity: np.ndarray
    integrated_time: float  # trajectory-seconds actually integrated
    budget_time: float  # what integrating every trajectory to max_time would cost
    rounds: int = 1

    def __len__(self) -> int:
        return len(self.kinds)

    def outcome(self, i: int) -> Outcome:
        """The `Outcome` of trajectory i (no orbit samples: grouping adds them to representatives)."""
        r, kind = self.records, self.kinds[i]
        settled = kind.is_settled
        features = Features(
            "fixpoint" if r.kind[i] == FIXPOINT else "periodic" if r.kind[i] == PERIODIC else "unsettled",
            period=float(r.period[i]), k_returns=int(r.k_returns[i]), p=int(r.p[i]), q=int(r.q[i]),
            mean_velocity=float(self.mean_velocity[i]), v_changes_sign=bool(r.v_changes_sign[i]),
            amplitude=float(r.amplitude[i]), return_error=float(r.return_error[i]),
            return_error_early=float(r.return_error_early[i]), state=r.state[i])
        return Outcome(kind, features, p=int(r.p[i]) if settled else None, q=int(r.q[i]) if settled else None,
                       direction=int(self.directions[i]), status=int(r.status[i]))

    @property
    def outcomes(self) -> list[Outcome]:
        return [self.outcome(i) for i in range(len(self))]


_KINDS = np.array(list(Kind), dtype=object)


def _kinds(model: AbstractModel, params, r: Records, lyapunov: np.ndarray, opts: MappingOptions):
    """Kind, direction and mean velocity per record (the rules of `classify`, on arrays)."""
    n = len(r)
    code = {kind: i for i, kind in enumerate(_KINDS)}
    kinds = np.full(n, code[Kind.UNRESOLVED])
    ok = r.status == Status.OK
    kinds[np.isin(r.status, (Status.NON_FINITE, Status.OUTSIDE_DOMAIN))] = code[Kind.DIVERGED]
    fix = ok & (r.kind == FIXPOINT)
    per = ok & (r.kind == PERIODIC)
    kinds[fix] = code[Kind.FIXPOINT]
    still, rolls = per & (r.p == 0), per & (r.p != 0)
    kinds[still] = np.where(r.v_changes_sign[still], code[Kind.BACKFORTH_STATIONARY], code[Kind.CYCLE])
    kinds[rolls] = np.where(r.v_changes_sign[rolls], code[Kind.BACKFORTH_DRIFTING], code[Kind.ROLLING])
    unsettled = ok & (r.kind != FIXPOINT) & (r.kind != PERIODIC)
    chaotic = unsettled & np.isfinite(lyapunov) & (lyapunov > opts.lyapunov_tol)
    torus = unsettled & np.isfinite(lyapunov) & ~chaotic & np.isfinite(r.return_error) \
        & (r.return_error_early < 2.0 * r.return_error)
    kinds[chaotic] = code[Kind.CHAOTIC]
    kinds[torus] = code[Kind.QUASIPERIODIC]
    kinds = _KINDS[kinds]
    velocity = np.where(unsettled, r.window_velocity, 0.0)
    if model.rolls and per.any():
        rows = np.nonzero(per)[0]
        velocity[rows] = orbit_mean_velocity(model, params.take(rows), r.state[rows], r.p[rows], r.period[rows])
    directions = np.where(per, np.sign(r.p), 0).astype(int)
    irregular = chaotic | torus
    directions[irregular] = np.where(np.abs(velocity[irregular]) > VELOCITY_TOL, np.sign(velocity[irregular]), 0)
    if not model.rolls:
        velocity[:] = 0.0
    return kinds, directions, velocity


def map_initial_conditions(model: AbstractModel, params, y0: np.ndarray, opts: MappingOptions,
                           progress=None) -> MappingResult:
    """Outcomes of the states y0 (n, dim); `params` is one parameter point or
    one per initial condition (fields broadcastable to (n,)). `progress(settled, n)`,
    if given, is called after every compiled call of the search."""
    n = len(y0)
    params = params.broadcast((n,))
    calls = [0]

    def counted(done, total):
        calls[0] += 1
        if progress is not None:
            progress(done, total)

    records = stream_search(model, params, np.asarray(y0, dtype=float), opts.stream(), progress=counted)
    lyapunov = np.full(n, np.nan)
    unsettled = np.nonzero((records.status == Status.OK) & (records.kind != FIXPOINT) & (records.kind != PERIODIC))[0]
    if unsettled.size:
        lyapunov[unsettled] = largest_lyapunov(model, params.take(unsettled), records.state[unsettled], opts)
    kinds, directions, velocity = _kinds(model, params, records, lyapunov, opts)
    return MappingResult(records, kinds, directions, velocity, float(records.time.sum()), n * opts.max_time,
                         calls[0])


ORBIT_POINTS = 128  # samples of one period that grouping compares


@eqx.filter_jit
def _period_samples(model, engine, states, periods, params):
    fractions = jnp.arange(ORBIT_POINTS) / ORBIT_POINTS
    return jax.vmap(lambda y, T, p: flow_map(model, p, y, T, fractions=fractions, engine=engine))(states, periods,
                                                                                                   params)


def orbit_sampler(model: AbstractModel, params, mapped: MappingResult, opts: MappingOptions):
    """samples(rows): `ORBIT_POINTS` states over one period of the periodic trajectories
    `rows` of `mapped`, from their last section return, by the search's own engine
    (`params` leaves of the batch's length). Batches are padded to a power of two."""
    def samples(rows):
        take = rows[padded_take(len(rows))]
        ys = _period_samples(model, opts.solver, jnp.asarray(mapped.records.state[take]),
                             jnp.asarray(mapped.records.period[take]), params.take(take))
        return list(np.asarray(ys)[:len(rows)])
    return samples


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
    params = params.broadcast((n,)).take(np.tile(np.arange(n), 2))  # each point twice: a trajectory and its copy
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
                           solver=opts.solver)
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
