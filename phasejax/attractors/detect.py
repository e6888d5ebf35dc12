"""From one recorded window of a trajectory to the features of where it went.

The window (states y_j at equally spaced times t_j, and the vector field
f(y_j) there) is read in three steps:

1. **Fixpoint.** Every coordinate on the cylinder (angles as cos, sin) varies
   by less than `settle_tol` over the second half of the window.
2. **Poincaré section.** Upward crossings of the first ball's position x_1
   through the midpoint of its range in the window, located by cubic Hermite
   interpolation between samples (the vector field gives the derivatives, so
   the section points are accurate to O(Δt⁴)). The return map is periodic
   with period k if the section points repeat, r_{i+k} ≈ r_i on the cylinder
   (φ mod 2π), to `settle_tol` over the later half of the returns; the
   smallest such k wins. The orbit's period is T = mean(t_{i+k} − t_i), and
   p = (φ_{i+k} − φ_i) / 2π is its winding.
3. **Actuator cycles.** One ball, or a barrel that does not turn (p = 0): q
   counts the swings of the most moving ball's x larger than `hysteresis` × its
   peak-to-peak range (a zig-zag filter), two per cycle, per period. A small
   wiggle in x — a local extremum pair less than that deep — is no cycle, so
   a 1:1 mode with a wiggle stays 1:1, while the 1:3 mode's intermediate
   swings (about half the range) count. Several balls on a
   turning barrel: q is the winding number of (x_1, x_2) about the origin per
   period.

The kind follows from p and the sign of v_b over a period: rolling if p ≠ 0
and v_b never changes sign; back-and-forth if v_b changes sign (stationary if
p = 0, drifting if p ≠ 0); a non-rolling cycle if p = 0 and v_b ≡ 0.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..models import AbstractModel

# |v_b| below this (m/s) is "not moving" when deciding whether v_b changes sign.
VELOCITY_TOL = 1e-3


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
    cols = []
    for i in range(model.dim):
        if i in model.angle_indices:
            cols += [np.cos(ys[..., i]), np.sin(ys[..., i])]
        else:
            cols.append(ys[..., i])
    return np.stack(cols, axis=-1)


def actuator_indices(model: AbstractModel) -> list[int]:
    return [i for i, name in enumerate(model.state_names) if name.startswith("x")]


def _hermite(y0, y1, f0, f1, h, theta):
    t2, t3 = theta**2, theta**3
    return ((2 * t3 - 3 * t2 + 1) * y0 + (t3 - 2 * t2 + theta) * h * f0
            + (-2 * t3 + 3 * t2) * y1 + (t3 - t2) * h * f1)


def _hermite_slope(y0, y1, f0, f1, h, theta):
    t2 = theta**2
    return ((6 * t2 - 6 * theta) * y0 + (3 * t2 - 4 * theta + 1) * h * f0
            + (-6 * t2 + 6 * theta) * y1 + (3 * t2 - 2 * theta) * h * f1)


def section_crossings(t, ys, fs, coord, level):
    """Times and states where ys[:, coord] crosses `level` upwards."""
    s = ys[:, coord] - level
    j = np.nonzero((s[:-1] < 0) & (s[1:] >= 0))[0]
    if j.size == 0:
        return np.empty(0), np.empty((0, ys.shape[1]))
    h = t[1] - t[0]
    y0, y1, f0, f1 = ys[j], ys[j + 1], fs[j], fs[j + 1]
    theta = s[j] / (s[j] - s[j + 1])  # linear guess, then Newton on the cubic
    for _ in range(4):
        value = _hermite(y0[:, coord], y1[:, coord], f0[:, coord], f1[:, coord], h, theta) - level
        slope = _hermite_slope(y0[:, coord], y1[:, coord], f0[:, coord], f1[:, coord], h, theta)
        theta = np.clip(theta - value / np.where(slope == 0, 1.0, slope), 0.0, 1.0)
    states = _hermite(y0, y1, f0, f1, h, theta[:, None])
    return t[j] + theta * h, states


def _return_errors(points, k):
    """max |r_{i+k} − r_i| over the later and the earlier half of the pairs."""
    d = np.max(np.abs(points[k:] - points[:-k]), axis=1)
    half = len(d) // 2
    return float(np.max(d[half:])), float(np.max(d[:max(half, 1)]))


def count_swings(x, hysteresis, count_from=0):
    """Direction reversals of x deeper than `hysteresis` × its peak-to-peak
    range (a zig-zag filter), counting those at index >= `count_from` (the
    samples before it only establish the direction)."""
    delta = hysteresis * (np.max(x) - np.min(x))
    if delta <= 0:
        return 0
    reversals, direction = 0, 0  # direction: +1 rising, −1 falling, 0 not yet known
    low = high = extreme = x[0]
    for j, value in enumerate(x[1:], start=1):
        if direction == 0:
            low, high = min(low, value), max(high, value)
            if value >= low + delta:
                direction, extreme = 1, value
            elif value <= high - delta:
                direction, extreme = -1, value
        elif direction * (value - extreme) > 0:
            extreme = value
        elif direction * (extreme - value) > delta:
            reversals += j >= count_from
            direction, extreme = -direction, value
    return reversals


def describe_window(model: AbstractModel, params, t, ys, fs, *, settle_tol=1e-3, k_max=32,
                    hysteresis=0.25) -> Features:
    """Features of one trajectory from its window (t: (n,), ys, fs: (n, dim))."""
    z = embed(model, ys)
    second_half = z[len(z) // 2:]
    rods = actuator_indices(model)
    amplitude = float(np.max(0.5 * (ys[:, rods].max(axis=0) - ys[:, rods].min(axis=0))))
    duration = t[-1] - t[0]
    rolls = model.rolls
    mean_velocity = float(model.mean_velocity(ys[0], ys[-1], duration, params)) if rolls else 0.0
    if np.max(np.ptp(second_half, axis=0)) < settle_tol:
        return Features("fixpoint", mean_velocity=0.0, amplitude=0.0, return_error=0.0, return_error_early=0.0,
                        state=ys[-1], orbit=ys[-1:])

    coord = rods[0]
    level = 0.5 * (ys[:, coord].max() + ys[:, coord].min())
    times, states = section_crossings(t, ys, fs, coord, level)
    unsettled = Features("unsettled", mean_velocity=mean_velocity, amplitude=amplitude, state=ys[-1])
    if len(times) < 4:
        return unsettled
    points = embed(model, states)
    best, best_early = math.inf, math.inf
    for k in range(1, min(k_max, (len(times) - 1) // 2) + 1):
        err, err_early = _return_errors(points, k)
        if err < best:
            best, best_early = err, err_early
        if err < settle_tol:
            break
    else:
        unsettled.return_error, unsettled.return_error_early = best, best_early
        return unsettled

    period = float(np.mean(times[k:] - times[:-k]))
    p = 0
    if rolls:
        turns = (states[k:, 0] - states[:-k, 0]) / (2 * math.pi)
        p = int(np.round(np.mean(turns)))
        mean_velocity = float(np.asarray(params.R)) * 2 * math.pi * p / period

    # the last whole periods inside the window (after one to settle the zig-zag
    # filter's direction), for q and the sign of v_b
    # (at most 4: the zig-zag filter is a Python loop, and the orbit repeats)
    n_periods = min(4, max(1, int((times[-1] - t[0]) // period) - 1))
    lead = np.searchsorted(t, times[-1] - (n_periods + 1) * period)
    start = np.searchsorted(t, times[-1] - n_periods * period)
    stop = np.searchsorted(t, times[-1])
    segment = ys[start:stop + 1]
    if len(rods) == 1 or p == 0:
        # the rod that moves most; the (x_1, x_2) winding means nothing for a
        # barrel at rest, where the curve may pass through the origin
        widest = rods[int(np.argmax(np.ptp(segment[:, rods], axis=0)))]
        swings = count_swings(ys[lead:stop + 1, widest], hysteresis, count_from=start - lead)
        q = int(np.round(swings / (2 * n_periods)))
    else:
        angle = np.unwrap(np.arctan2(segment[:, rods[1]], segment[:, rods[0]]))
        q = int(np.round(abs(angle[-1] - angle[0]) / (2 * math.pi * n_periods)))
    changes_sign = False
    if rolls:
        v = np.asarray(model.velocity(segment, params))
        changes_sign = bool(np.max(v) > VELOCITY_TOL and np.min(v) < -VELOCITY_TOL)
    one_period = np.searchsorted(t, times[-1] - period)
    return Features("periodic", period=period, k_returns=k, p=p, q=q, mean_velocity=mean_velocity,
                    v_changes_sign=changes_sign, amplitude=amplitude, return_error=best,
                    return_error_early=best_early, state=states[-1], orbit=ys[one_period:stop + 1])
