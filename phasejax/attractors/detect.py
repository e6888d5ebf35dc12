"""From one recorded window of a trajectory to the features of where it went.

The window (states y_j at equally spaced times t_j, and the vector field
f(y_j) there) is read in three steps, each a function of its own
(tests/test_detect_steps.py checks each on windows in closed form) that
`describe_windows` chains. They read the state only through the model's hooks
(`phasejax.models.AbstractModel`, docs/models.md): the section coordinate and
level, the winding angle φ, the actuator coordinates x_k (the balls, for the
barrels) and the velocity v_b.

1. **Fixpoint** (`window_extents`). Every coordinate on the cylinder (angles
   as cos, sin) varies by less than `settle_tol` over the second half of the
   window. A window whose extent over its second half is less than `SHRINK` of
   that over its first half is still closing in on something and counts as
   unsettled.
2. **Poincaré section** (`section_crossings`, `return_period`,
   `reduce_to_divisor`, `period_and_winding`). Upward crossings of the section
   coordinate (`section_index`; the first ball's position x_1 for the barrels)
   through `section_level` (default: the midpoint of its range in the window),
   located by cubic Hermite interpolation between samples (the vector field
   gives the derivatives, so the section points are accurate to O(Δt⁴)). The
   return map is periodic with period k if the section points repeat,
   r_{i+k} ≈ r_i on the cylinder (angles mod 2π), to `settle_tol` over the later half
   of the returns; the smallest such k wins, and is then reduced to its
   smallest divisor d whose returns agree to `DIVISOR_TOL` (an orbit still
   settling along a Floquet multiplier near −1 repeats better every second
   return than every return). The orbit's period is T = mean(t_{i+k} − t_i),
   and p = (φ_{i+k} − φ_i) / 2π is its winding (φ the `winding_index` angle;
   p = 0 without one).
3. **Actuator cycles** (`actuator_indices`; `counting_window`,
   `actuator_cycles` with `swing_cycles` and `winding_cycles`). One ball, or a
   barrel that does not turn (p = 0): q counts the swings of the most moving
   ball's x larger than `hysteresis` × its peak-to-peak range (a zig-zag
   filter), two per cycle, per period. A small wiggle in x — a local extremum
   pair less than that deep — is no cycle, so a 1:1 mode with a wiggle stays
   1:1, while the 1:3 mode's intermediate swings (about half the range) count.
   Several balls on a turning barrel: q is the winding number of (x_1, x_2)
   about the origin per period.

The kind follows from p and the sign of v_b over a period
(`velocity_changes_sign`): rolling if p ≠ 0 and v_b never changes sign;
back-and-forth if v_b changes sign (stationary if p = 0, drifting if p ≠ 0);
a non-rolling cycle if p = 0 and v_b ≡ 0.
"""

from __future__ import annotations

import dataclasses
import math

import phasejax._jaxconfig  # noqa: F401  (float64 and the compilation cache, before jax is used)
import jax
import jax.numpy as jnp
import numpy as np

from ..flow import padded_take
from ..models import AbstractModel

# |v_b| below this (m/s) is "not moving" when deciding whether v_b changes sign.
VELOCITY_TOL = 1e-3
# Section points of a period-k orbit that agree this well after d | k returns
# make d the period (see describe_windows, step 2'').
DIVISOR_TOL = 0.02
# An orbit whose extent over the window's second half is below this fraction of
# its extent over the first half is still shrinking: not yet periodic.
SHRINK = 0.5


@dataclasses.dataclass
class Features:
    """What a window says about one trajectory. `kind` is ``fixpoint``,
    ``periodic`` (then refined by `classify`) or ``unsettled``."""

    kind: str
    period: float = 0.0
    k_returns: int = 0
    p: int = 0
    q: int = 0
    mean_velocity: float = 0.0
    v_changes_sign: bool = False
    amplitude: float = 0.0
    return_error: float = math.inf  # best max |r_{i+k} − r_i| over k (settledness)
    return_error_early: float = math.inf  # the same over the earlier half of the returns
    state: np.ndarray | None = None
    orbit: np.ndarray | None = None  # states sampled over one period


def embed(model: AbstractModel, ys: np.ndarray) -> np.ndarray:
    """Coordinates on the cylinder: each angle replaced by (cos, sin)."""
    cols, angles = [], model.angle_indices  # the model's properties are not free: read once
    for i in range(ys.shape[-1]):
        if i in angles:
            cols += [np.cos(ys[..., i]), np.sin(ys[..., i])]
        else:
            cols.append(ys[..., i])
    return np.stack(cols, axis=-1)


def _extent(model: AbstractModel, ys: np.ndarray) -> np.ndarray:
    """max over the cylinder coordinates of their peak-to-peak range along axis 1
    (the same as on `embed(ys)`, without building it: windows are large)."""
    size, angles = np.zeros(ys.shape[0]), model.angle_indices
    for i in range(ys.shape[-1]):
        columns = (np.cos(ys[:, :, i]), np.sin(ys[:, :, i])) if i in angles else (ys[:, :, i],)
        for c in columns:
            size = np.maximum(size, c.max(axis=1) - c.min(axis=1))
    return size


def _hermite(y0, y1, f0, f1, h, theta):
    t2, t3 = theta**2, theta**3
    return ((2 * t3 - 3 * t2 + 1) * y0 + (t3 - 2 * t2 + theta) * h * f0
            + (-2 * t3 + 3 * t2) * y1 + (t3 - t2) * h * f1)


def _hermite_slope(y0, y1, f0, f1, h, theta):
    t2 = theta**2
    return ((6 * t2 - 6 * theta) * y0 + (3 * t2 - 4 * theta + 1) * h * f0
            + (-6 * t2 + 6 * theta) * y1 + (3 * t2 - 2 * theta) * h * f1)


def zigzag_reversals(x, hysteresis, lead, start, stop):
    """Per row of x (n, T): direction reversals deeper than `hysteresis` × the
    row's peak-to-peak range on samples lead..stop (a zig-zag filter), counting
    those confirmed at index >= start (the samples before only establish the
    direction). One compiled scan over the samples, vectorised over rows
    (`_zigzag_scan`): a numpy loop over the samples cost a third of
    `describe_windows` (docs/performance.md, "The search at the speed of the
    integrator")."""
    x = np.asarray(x, dtype=float)
    n, T = x.shape
    lead, start, stop = (np.asarray(a, dtype=np.int32) for a in (lead, start, stop))
    idx = np.arange(T)
    inside = (idx >= lead[:, None]) & (idx <= stop[:, None])
    delta = hysteresis * (np.where(inside, x, -np.inf).max(axis=1) - np.where(inside, x, np.inf).min(axis=1))
    take = padded_take(n)  # few compiled shapes
    counts = _zigzag_scan(x[take].T, delta[take], lead[take], start[take], stop[take])
    return np.asarray(counts)[:n].astype(int)


@jax.jit
def _zigzag_scan(samples, delta, lead, start, stop):
    """The zig-zag filter of `zigzag_reversals` on samples (T, n), all rows at once; a
    sample outside a row's lead < j <= stop leaves that row's filter as it was."""
    n = samples.shape[1]
    low = samples[lead, jnp.arange(n)]

    def sample(carry, j_v):
        direction, low, high, extreme, reversals = carry
        j, v = j_v
        active = (j > lead) & (j <= stop) & (delta > 0)
        unknown = active & (direction == 0)
        low = jnp.where(unknown, jnp.minimum(low, v), low)
        high = jnp.where(unknown, jnp.maximum(high, v), high)
        up = unknown & (v >= low + delta)
        down = unknown & ~up & (v <= high - delta)
        known = active & (direction != 0)
        further = known & (direction * (v - extreme) > 0)
        flip = known & ~further & (direction * (extreme - v) > delta)
        reversals = reversals + (flip & (j >= start))
        extreme = jnp.where(further | flip | up | down, v, extreme)
        direction = jnp.where(up, 1.0, jnp.where(down, -1.0, jnp.where(flip, -direction, direction)))
        return (direction, low, high, extreme, reversals), None

    # direction: +1 rising, −1 falling, 0 not yet known
    carry = (jnp.zeros(n), low, low, low, jnp.zeros(n, dtype=jnp.int32))
    carry, _ = jax.lax.scan(sample, carry, (jnp.arange(samples.shape[0], dtype=jnp.int32), samples))
    return carry[4]


def count_swings(x, hysteresis, count_from=0):
    """`zigzag_reversals` of one signal x (T,) over all of it."""
    x = np.asarray(x)[None, :]
    zero = np.zeros(1, dtype=int)
    return int(zigzag_reversals(x, hysteresis, zero, zero + count_from, zero + x.shape[1] - 1)[0])


def _return_errors(points, counts, rows, k):
    """max |r_{i+k} − r_i| over the later and the earlier half of each row's return pairs."""
    width = int(counts[rows].max())
    d = np.max(np.abs(points[rows, k:width] - points[rows, :width - k]), axis=2)  # NaN past each row's pairs
    pairs = counts[rows] - k
    i = np.arange(width - k)[None, :]
    half = (pairs // 2)[:, None]
    later = np.where((i >= half) & (i < pairs[:, None]), d, -np.inf).max(axis=1)
    early = np.where((i < np.maximum(half, 1)) & (i < pairs[:, None]), d, -np.inf).max(axis=1)
    return later, early


def _rows_of(params, rows):
    """The parameters of trajectories `rows` (leaves of shape (n,)), shaped to broadcast
    against per-sample arrays of those trajectories: (m, 1) for an index array, () for one."""
    return jax.tree_util.tree_map(lambda leaf: leaf[rows, None] if np.ndim(rows) else leaf[rows], params)


def orbit_mean_velocity(model: AbstractModel, params, states, winding, period) -> np.ndarray:
    """⟨v⟩ of periodic orbits through `states` (m, dim), one model call for all of them:
    over one period (m,) the winding angle advances 2πp (winding (m,)); params leaves (m,)."""
    if model.winding_index is None:
        return np.zeros(len(states))
    end = np.array(states, dtype=float)
    end[:, model.winding_index] += 2 * math.pi * np.asarray(winding)
    return np.asarray(model.mean_velocity(states, end, np.asarray(period), params), dtype=float)


@dataclasses.dataclass
class Crossings:
    """The Poincaré section points of n windows (step 2), padded per trajectory to the most
    crossings any has (NaN past each row's own `counts`)."""

    counts: np.ndarray  # (n,) crossings per trajectory
    first: np.ndarray  # (n,) where each trajectory's crossings start in `states`
    states: np.ndarray  # (Σ counts, dim) the section states, by trajectory then time
    points: np.ndarray  # (n, m, dim + angles) the states on the cylinder (`embed`)
    times: np.ndarray  # (n, m) the crossing times
    turns: np.ndarray  # (n, m) the winding angle there (NaN without one)

    def last_state(self, row: int) -> np.ndarray:
        """The last section state of trajectory `row`."""
        return self.states[self.first[row] + self.counts[row] - 1]


def window_extents(model: AbstractModel, ys: np.ndarray, settle_tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Step 1, per window: (fixpoint, shrinking). A fixpoint varies by less than
    `settle_tol` on the cylinder over the window's second half. A window whose extent
    over its second half is below `SHRINK` of that over its first is still shrinking:
    a spiral still closing in on a fixpoint (e.g. the barrel rocking, its swing damped
    by rolling friction over tens of seconds) can repeat its tiny returns to
    settle_tol, but it is not periodic."""
    T = ys.shape[1]
    late_size = _extent(model, ys[:, T // 2:])
    return late_size < settle_tol, late_size < SHRINK * _extent(model, ys[:, :T // 2])


def section_crossings(model: AbstractModel, params, t, ys, field) -> Crossings:
    """Step 2: upward crossings of `model.section_index` through `model.section_level`
    (default: the midpoint of its range in each window), all trajectories at once,
    located by Newton on the cubic Hermite interpolant between samples (O(Δt⁴))."""
    n = ys.shape[0]
    coord = model.section_index
    x = ys[:, :, coord]
    level = model.section_level(params)
    level = 0.5 * (x.max(axis=1) + x.min(axis=1)) if level is None else np.broadcast_to(level, (n,))
    s = x - level[:, None]
    traj, j = np.nonzero((s[:, :-1] < 0) & (s[:, 1:] >= 0))
    h = t[1] - t[0]
    y0, y1 = ys[traj, j], ys[traj, j + 1]
    f0, f1 = np.split(field(np.concatenate([traj, traj]), np.concatenate([y0, y1])), 2) if traj.size else (y0, y1)
    theta = s[traj, j] / (s[traj, j] - s[traj, j + 1])
    for _ in range(4):
        value = _hermite(y0[:, coord], y1[:, coord], f0[:, coord], f1[:, coord], h, theta) - level[traj]
        slope = _hermite_slope(y0[:, coord], y1[:, coord], f0[:, coord], f1[:, coord], h, theta)
        theta = np.clip(theta - value / np.where(slope == 0, 1.0, slope), 0.0, 1.0)
    states = _hermite(y0, y1, f0, f1, h, theta[:, None])
    counts = np.bincount(traj, minlength=n)
    first = np.concatenate([[0], np.cumsum(counts)[:-1]])
    m_max = max(int(counts.max()) if n else 0, 1)
    position = np.arange(len(traj)) - first[traj]
    points = np.full((n, m_max, model.dim + len(model.angle_indices)), np.nan)
    points[traj, position] = embed(model, states)
    times = np.full((n, m_max), np.nan)
    times[traj, position] = t[j] + theta * h
    turns = np.full((n, m_max), np.nan)
    if model.winding_index is not None:
        turns[traj, position] = states[:, model.winding_index]
    return Crossings(counts, first, states, points, times, turns)


def return_period(points, counts, settle_tol: float, k_max: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Step 2': per row, the smallest k ≤ k_max whose returns repeat, max |r_{i+k} − r_i|
    < settle_tol over the later half of the pairs (0: none; rows with fewer than 4 returns
    or 2k + 1 of them are not tried), and the best later- and earlier-half errors over k."""
    n = len(counts)
    best, best_early = np.full(n, np.inf), np.full(n, np.inf)
    found = np.zeros(n, dtype=int)
    for k in range(1, min(k_max, points.shape[1]) + 1):
        e = np.nonzero((found == 0) & (counts >= 4) & (k <= (counts - 1) // 2))[0]
        if not e.size:
            continue
        later, early = _return_errors(points, counts, e, k)
        better = later < best[e]
        best[e[better]], best_early[e[better]] = later[better], early[better]
        found[e[later < settle_tol]] = k
    return found, best, best_early


def reduce_to_divisor(points, counts, found: np.ndarray) -> np.ndarray:
    """Step 2'': a multiplier near −1 makes an orbit still settling repeat better every
    second return than every return: k is then a multiple of the true period. A divisor
    d of k whose returns agree to DIVISOR_TOL (far above settle_tol, far below the split
    of a genuinely period-doubled orbit) is the period. Returns the reduced k per row."""
    found = found.copy()
    for k in range(2, int(found.max(initial=0)) + 1):
        for d in (d for d in range(1, k) if k % d == 0):
            e = np.nonzero(found == k)[0]
            if not e.size:
                break
            later, _ = _return_errors(points, counts, e, d)
            found[e[later < DIVISOR_TOL]] = d
    return found


def period_and_winding(crossings: Crossings, found: np.ndarray, rows) -> tuple[np.ndarray, np.ndarray]:
    """Per row of `rows` (periodic, k = found > 0 returns): T = mean(t_{i+k} − t_i) and
    p = round(mean(φ_{i+k} − φ_i) / 2π) (0 without a winding angle); zeros elsewhere."""
    n = len(found)
    period, p = np.zeros(n), np.zeros(n, dtype=int)
    times, turns = crossings.times, crossings.turns
    for r in rows:
        k, m = found[r], crossings.counts[r]
        period[r] = np.mean(times[r, k:m] - times[r, :m - k])
        if not np.isnan(turns[r, 0]):
            p[r] = int(np.round(np.mean((turns[r, k:m] - turns[r, :m - k]) / (2 * math.pi))))
    return period, p


@dataclasses.dataclass
class CountingWindow:
    """Sample indices of the last whole periods inside each window, for q and the sign of
    v: `lead` (one period before `start`, to settle the zig-zag filter's direction),
    `start`, `stop` (the last section crossing), `one_period` (one period before stop),
    and `n_periods` between start and stop (1 to 4: the orbit repeats)."""

    n_periods: np.ndarray
    lead: np.ndarray
    start: np.ndarray
    stop: np.ndarray
    one_period: np.ndarray


def counting_window(t, crossings: Crossings, period: np.ndarray) -> CountingWindow:
    """The `CountingWindow` of each row, ending at its last section crossing (the window's
    end without one); rows without a period (0) get windows of 1 s periods."""
    T = len(t)
    rows = np.arange(len(period))
    last_time = np.nan_to_num(crossings.times[rows, np.maximum(crossings.counts - 1, 0)], nan=t[-1])
    safe_period = np.where(period > 0, period, 1.0)
    n_periods = np.clip(((last_time - t[0]) // safe_period).astype(int) - 1, 1, 4)
    index = lambda time: np.clip(np.searchsorted(t, time), 0, T - 1)  # noqa: E731
    return CountingWindow(n_periods, index(last_time - (n_periods + 1) * safe_period),
                          index(last_time - n_periods * safe_period), index(last_time),
                          index(last_time - safe_period))


def swing_cycles(signal, hysteresis: float, window: CountingWindow, rows) -> np.ndarray:
    """Step 3, one actuator: q of rows `rows` from their actuator `signal` (m, T), the swings
    deeper than `hysteresis` × its range in the counting window, two per cycle, per period."""
    reversals = zigzag_reversals(signal, hysteresis, window.lead[rows], window.start[rows], window.stop[rows])
    return np.round(reversals / (2 * window.n_periods[rows])).astype(int)


def winding_cycles(first, second, window: CountingWindow, row: int) -> int:
    """Step 3, several actuators on a winding orbit: q of trajectory `row` as the winding
    number of (first, second) (each (T,)) about the origin per period."""
    span = slice(window.start[row], window.stop[row] + 1)
    angle = np.unwrap(np.arctan2(second[span], first[span]))
    return int(np.round(abs(angle[-1] - angle[0]) / (2 * math.pi * window.n_periods[row])))


def velocity_changes_sign(v, window: CountingWindow, rows) -> np.ndarray:
    """Whether v (m, T) of rows `rows` exceeds VELOCITY_TOL in both directions inside
    the counting window (a back-and-forth motion rather than rolling)."""
    index = np.arange(v.shape[1])[None, :]
    segment = (index >= window.start[rows, None]) & (index <= window.stop[rows, None])
    vmax = np.where(segment, v, -np.inf).max(axis=1)
    vmin = np.where(segment, v, np.inf).min(axis=1)
    return (vmax > VELOCITY_TOL) & (vmin < -VELOCITY_TOL)


def actuator_cycles(model: AbstractModel, ys, ranges, p, window: CountingWindow, rows, hysteresis) -> np.ndarray:
    """Step 3: q per row (zero outside `rows`): `swing_cycles` of the most moving actuator
    for one actuator or a non-winding orbit, else `winding_cycles` of the first two."""
    rods = list(model.actuator_indices)
    q = np.zeros(len(ys), dtype=int)
    swing = rows if len(rods) == 1 else rows[p[rows] == 0]
    if swing.size:
        widest = np.asarray(rods)[np.argmax(ranges[swing], axis=1)]
        q[swing] = swing_cycles(ys[swing, :, :][np.arange(swing.size), :, widest], hysteresis, window, swing)
    for r in np.setdiff1d(rows, swing):
        q[r] = winding_cycles(ys[r, :, rods[0]], ys[r, :, rods[1]], window, r)
    return q


def describe_windows(model: AbstractModel, params, t, ys, field, *, settle_tol=1e-3, k_max=32,
                     hysteresis=0.25) -> list[Features]:
    """Features of n trajectories from their windows: t (T,), ys (n, T, dim),
    params leaves of shape (n,). `field(rows, states)` is the vector field at
    `states` (m, dim) of trajectories `rows` (m,): it is needed only next to
    section crossings, a few per cent of the samples. The steps of the module
    docstring, each a function of its own, vectorised over trajectories."""
    n = ys.shape[0]
    params = params.broadcast((n,))
    rods = list(model.actuator_indices)
    ranges = ys[:, :, rods].max(axis=1) - ys[:, :, rods].min(axis=1)  # (n, K)
    amplitude = 0.5 * ranges.max(axis=1)
    fixpoint, shrinking = window_extents(model, ys, settle_tol)
    crossings = section_crossings(model, params, t, ys, field)
    found, best, best_early = return_period(crossings.points, crossings.counts, settle_tol, k_max)
    found = reduce_to_divisor(crossings.points, crossings.counts, found)
    found[shrinking] = 0
    periodic = np.nonzero(~fixpoint & (found > 0))[0]
    period, p = period_and_winding(crossings, found, periodic)
    window = counting_window(t, crossings, period)
    q = actuator_cycles(model, ys, ranges, p, window, periodic, hysteresis)
    changes_sign = np.zeros(n, dtype=bool)
    if model.rolls and periodic.size:
        v = np.asarray(model.velocity(ys[periodic], _rows_of(params, periodic)))
        changes_sign[periodic] = velocity_changes_sign(v, window, periodic)
    window_velocity = np.asarray(model.mean_velocity(ys[:, 0], ys[:, -1], t[-1] - t[0], params)) if model.rolls \
        else np.zeros(n)

    orbit_velocity = np.zeros(n)
    if model.rolls and periodic.size:
        last_states = crossings.states[crossings.first[periodic] + crossings.counts[periodic] - 1]
        orbit_velocity[periodic] = orbit_mean_velocity(
            model, jax.tree_util.tree_map(lambda leaf: np.asarray(leaf)[periodic], params), last_states,
            p[periodic], period[periodic])

    out: list[Features] = []
    for r in range(n):
        if fixpoint[r]:
            out.append(Features("fixpoint", return_error=0.0, return_error_early=0.0,
                                state=ys[r, -1], orbit=ys[r, -1:]))
        elif found[r]:
            state = crossings.last_state(r)
            out.append(Features("periodic", period=float(period[r]), k_returns=int(found[r]), p=int(p[r]),
                                q=int(q[r]), mean_velocity=float(orbit_velocity[r]),
                                v_changes_sign=bool(changes_sign[r]),
                                amplitude=float(amplitude[r]), return_error=float(best[r]),
                                return_error_early=float(best_early[r]), state=state,
                                orbit=ys[r, window.one_period[r]:window.stop[r] + 1]))
        else:
            out.append(Features("unsettled", mean_velocity=float(window_velocity[r]), amplitude=float(amplitude[r]),
                                return_error=float(best[r]), return_error_early=float(best_early[r]),
                                state=ys[r, -1]))
    return out
