"""The featurizer steps of `attractors.detect.describe_windows`, each alone, on windows
written in closed form (no integration): a circle x = r cos ωt,
y = r sin ωt, and a rotation φ = ωt carrying a ball x = cos 3φ."""

import math

import numpy as np
import pytest
from toy_models import Roller, StuartLandau

from phasejax.attractors import detect

OMEGA, RADIUS, H = 2.0, 0.7, 0.05
T_GRID = np.arange(0.0, 40.0, H)


def circle(t, radius=RADIUS, omega=OMEGA):
    """(T, 2) states and (T, 2) rates of x = r cos ωt, y = r sin ωt."""
    ys = np.stack([radius * np.cos(omega * t), radius * np.sin(omega * t)], axis=-1)
    return ys, np.stack([-omega * ys[:, 1], omega * ys[:, 0]], axis=-1)


def circle_field(rows, states):
    """The field on the circle, f = ω (−y, x), whatever the trajectory."""
    return OMEGA * np.stack([-states[:, 1], states[:, 0]], axis=-1)


def roller_window(t, omega=1.5):
    """(T, 4) states of φ = ωt, φ' = ω, x = cos 3φ, x' = −3ω sin 3φ (Roller's coordinates)."""
    phi = omega * t
    return np.stack([phi, np.full_like(t, omega), np.cos(3 * phi), -3 * omega * np.sin(3 * phi)], axis=-1)


def roller_field(rows, states):
    phi, omega = states[:, 0], states[:, 1]
    return np.stack([omega, np.zeros_like(omega), -3 * omega * np.sin(3 * phi),
                     -9 * omega**2 * np.cos(3 * phi)], axis=-1)


def test_window_extents_tell_a_fixpoint_and_a_shrinking_spiral_from_a_cycle():
    model = StuartLandau()
    steady = circle(T_GRID)[0]
    spiral = steady * np.exp(-T_GRID / 5.0)[:, None]  # extent falls by e^{-4} from one half to the other
    rest = np.tile([0.3, -0.2], (len(T_GRID), 1))
    fixpoint, shrinking = detect.window_extents(model, np.stack([steady, spiral, rest]), settle_tol=1e-3)
    assert fixpoint.tolist() == [False, False, True]
    assert shrinking.tolist() == [False, True, False]


def test_section_crossings_at_the_closed_form_times():
    """x = r cos ωt crosses its level L (the midpoint of its sampled range, within 1e-5 of
    0) upwards at ωt = 2π − arccos(L/r) + 2πk, where y = −√(r² − L²)."""
    model = StuartLandau()
    ys = np.stack([circle(T_GRID)[0], circle(T_GRID, radius=0.3)[0]])
    params = model.default_params().broadcast((2,))
    crossings = detect.section_crossings(model, params, T_GRID, ys, circle_field)
    level = 0.5 * (ys[0, :, 0].max() + ys[0, :, 0].min())
    expected = (2 * math.pi - math.acos(level / RADIUS) + 2 * math.pi * np.arange(20)) / OMEGA
    expected = expected[expected < T_GRID[-1]]
    assert crossings.counts.tolist() == [len(expected), len(expected)]
    assert np.allclose(crossings.times[0], expected, atol=1e-8, rtol=0)  # Hermite: O((ωΔt)⁴)
    assert np.allclose(crossings.states[:len(expected)], [level, -math.sqrt(RADIUS**2 - level**2)], atol=1e-8)
    assert np.allclose(crossings.last_state(1), [0.0, -0.3], atol=1e-5)
    assert np.isnan(crossings.turns).all()  # no winding angle


def test_return_period_finds_the_repeat_and_reduces_a_near_divisor():
    def returns(values):
        return np.asarray(values, dtype=float)[:, None]

    three = returns([0.0, 0.4, 0.9] * 6)
    nearly_one = returns([0.5 + 0.005 * (-1) ** i for i in range(12)])  # repeats every 2, every 1 to 0.01
    two = returns([0.5 + 0.05 * (-1) ** i for i in range(12)])  # a genuine period 2
    short = returns([0.1, 0.1, 0.1, np.nan, np.nan, np.nan, np.nan, np.nan, np.nan, np.nan, np.nan, np.nan])
    width = 18
    points = np.full((4, width, 1), np.nan)
    for row, r in enumerate((three, nearly_one, two, short)):
        points[row, :len(r)] = r
    counts = np.array([18, 12, 12, 3])
    found, best, _ = detect.return_period(points, counts, settle_tol=1e-3, k_max=8)
    assert found.tolist() == [3, 2, 2, 0]
    assert best[:3].tolist() == [0.0, 0.0, 0.0] and best[3] == math.inf
    assert detect.reduce_to_divisor(points, counts, found).tolist() == [3, 1, 2, 0]


def test_period_winding_and_swings_of_a_rotation_with_three_ball_cycles():
    """φ = ωt with x = cos 3φ: three section crossings per turn, so the returns repeat
    after k = 3, T = 2π/ω, p = 1, and q = 3 (six swings of x per period)."""
    model, omega = Roller(), 1.5
    ys = roller_window(T_GRID, omega)[None]
    crossings = detect.section_crossings(model, model.default_params().broadcast((1,)), T_GRID, ys, roller_field)
    found, _, _ = detect.return_period(crossings.points, crossings.counts, settle_tol=1e-3, k_max=8)
    assert found.tolist() == [3]
    period, p = detect.period_and_winding(crossings, found, np.array([0]))
    assert period[0] == pytest.approx(2 * math.pi / omega, rel=1e-9) and p.tolist() == [1]
    window = detect.counting_window(T_GRID, crossings, period)
    assert window.n_periods.tolist() == [4]
    assert window.stop[0] - window.start[0] == pytest.approx(4 * period[0] / H, abs=1.5)
    assert window.start[0] - window.lead[0] == pytest.approx(period[0] / H, abs=1.5)
    assert detect.swing_cycles(ys[:, :, 2], 0.25, window, np.array([0])).tolist() == [3]
    ranges = np.ptp(ys[:, :, [2]], axis=1)
    assert detect.actuator_cycles(model, ys, ranges, p, window, np.array([0]), 0.25).tolist() == [3]


def test_winding_cycles_count_turns_of_two_actuators_about_the_origin():
    period = 3.0
    window = detect.CountingWindow(n_periods=np.array([2]), lead=np.array([0]), start=np.array([100]),
                                   stop=np.array([100 + round(2 * period / H)]), one_period=np.array([0]))
    turn = 2 * math.pi * 5 * T_GRID / period  # five turns per period
    assert detect.winding_cycles(np.cos(turn), np.sin(turn), window, 0) == 5


def test_velocity_changes_sign_only_when_it_reverses_beyond_the_tolerance():
    v = np.stack([0.5 + np.cos(T_GRID), 2.0 + np.cos(T_GRID), np.cos(T_GRID) * 0.5 * detect.VELOCITY_TOL])
    rows = np.arange(3)
    window = detect.CountingWindow(n_periods=np.ones(3, int), lead=np.zeros(3, int), start=np.zeros(3, int),
                                   stop=np.full(3, len(T_GRID) - 1), one_period=np.zeros(3, int))
    assert detect.velocity_changes_sign(v, window, rows).tolist() == [True, False, False]


def _zigzag_one(x, hysteresis, lead, start, stop):
    """A zig-zag filter written sample by sample for one signal (the reference): the
    direction is set by the first move deeper than δ = hysteresis × range(x[lead..stop]),
    then every retreat of more than δ from the running extreme is a reversal."""
    delta = hysteresis * (max(x[lead:stop + 1]) - min(x[lead:stop + 1]))
    if delta <= 0:
        return 0
    direction, low, high, extreme, count = 0, x[lead], x[lead], x[lead], 0
    for j in range(lead + 1, stop + 1):
        v = x[j]
        if direction == 0:
            low, high = min(low, v), max(high, v)
            if v >= low + delta:
                direction, extreme = 1, v
            elif v <= high - delta:
                direction, extreme = -1, v
        elif direction * (v - extreme) > 0:
            extreme = v
        elif direction * (extreme - v) > delta:
            direction, extreme, count = -direction, v, count + (j >= start)
    return count


def test_zigzag_reversals_equal_a_sample_by_sample_filter():
    """The compiled scan over all rows at once counts what the one-signal loop counts, on
    noisy two-tone signals with per-row spans (rows padded to a compiled shape: 37 → 64)."""
    rng = np.random.default_rng(3)
    n, t = 37, T_GRID
    x = (np.sin(rng.uniform(0.5, 6, (n, 1)) * t) + rng.uniform(0, 0.6, (n, 1)) * np.sin(rng.uniform(2, 20, (n, 1)) * t)
         + 1e-2 * rng.normal(size=(n, len(t))))
    x[0] = 0.3  # a constant row: no range, no reversal
    lead = rng.integers(0, 200, n)
    start = lead + rng.integers(0, 100, n)
    stop = np.minimum(start + rng.integers(0, 500, n), len(t) - 1)
    expected = [_zigzag_one(x[r], 0.25, lead[r], start[r], stop[r]) for r in range(n)]
    assert detect.zigzag_reversals(x, 0.25, lead, start, stop).tolist() == expected
    assert sum(expected) > 10 * n  # the signals do reverse


def test_orbit_mean_velocity_from_the_winding_over_a_period():
    """⟨v⟩ = R · 2πp / T for a Roller orbit of winding p and period T, all rows in one call;
    zero for a model without a winding angle."""
    model = Roller()
    params = model.default_params().replace(R=np.array([1.0, 0.5, 2.0]))
    states = np.zeros((3, 4))
    v = detect.orbit_mean_velocity(model, params, states, np.array([1, -2, 3]), np.array([2.0, 4.0, 1.5]))
    np.testing.assert_allclose(v, [2 * math.pi / 2.0, -0.5 * 4 * math.pi / 4.0, 2.0 * 6 * math.pi / 1.5])
    assert detect.orbit_mean_velocity(StuartLandau(), None, np.zeros((2, 2)), [0, 0], [1.0, 1.0]).tolist() == [0, 0]
