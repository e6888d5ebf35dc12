"""The tracer's contract (phasejax/tracer.py) on a curve with a closed form: the unit circle
x² + y² = 1, by Newton on [H; ⟨n, X − X*⟩] in numpy. Every continuation of the package
(branches, codimension-two curves, the Hopf curve) runs on this loop; their own tests are
in test_cycles.py, test_special_curves.py and test_bifurcations.py."""

import math

import numpy as np
import pytest

from phasejax.tracer import Advance, Problem, StepControl, trace


class Circle(Problem):
    def __init__(self, bounded=(), converges=True):
        self.bounded = bounded
        self.converges = converges
        self.corrections = 0

    def correct(self, X_from, X_pred, normal):
        self.corrections += 1
        X = np.array(X_pred, dtype=float)
        for k in range(20):
            F = np.array([X @ X - 1.0, normal @ (X - X_pred)])
            if np.max(np.abs(F)) < 1e-13:
                return X, self.converges, k
            X = X - np.linalg.solve(np.array([2 * X, normal]), F)
        return X, False, 20

    def tangent(self, X, previous):
        t = np.array([-X[1], X[0]]) / np.linalg.norm(X)
        return (t if t @ previous >= 0 else -t), None

    def advance(self, current, X, t, extra, ds, step_tangent, on_bound):
        return Advance(X, [("step", ds)])

    def closes(self, points, X0, X, t, first_tangent, ds):
        return len(points) > 10 and np.linalg.norm(X - X0) < 0.5 * ds and t @ first_tangent > 0.9


CONTROL = StepControl(ds=0.05, ds_min=1e-6, ds_max=0.2, max_steps=1000, max_turn=0.5)
START = np.array([1.0, 0.0])


def test_the_circle_is_followed_once_round_and_closes_on_itself():
    points, events, reason = trace(Circle(), START, START, np.array([0.0, 1.0]), CONTROL)
    assert reason == "closed_loop"
    P = np.array(points)
    assert np.allclose(np.hypot(P[:, 0], P[:, 1]), 1.0, atol=1e-12)
    angles = np.unwrap(np.arctan2(P[:, 1], P[:, 0]))
    assert np.all(np.diff(angles) > 0)  # counter-clockwise, through both turning points in x
    assert angles[-1] - angles[0] == pytest.approx(2 * math.pi, abs=0.2)
    # the step grows by 1.5 from 0.05 up to ds_max (Newton converges in a few iterations)
    steps = [ds for _, ds in events]
    assert steps[:4] == pytest.approx([0.05, 0.075, 0.1125, 0.16875]) and max(steps) == 0.2
    # the arclength condition: each step's projection on the previous tangent is ds, so on the
    # unit circle the angle advances by asin(ds)
    assert np.diff(angles) == pytest.approx(np.arcsin(steps), abs=1e-12)


def test_a_bound_is_reached_exactly_and_ends_the_curve():
    points, _, reason = trace(Circle(bounded=((1, -2.0, 0.5),)), START, START, np.array([0.0, 1.0]), CONTROL)
    assert reason == "parameter_bound"
    assert points[-1][1] == 0.5 and points[-1][0] == pytest.approx(math.sqrt(0.75), abs=1e-12)
    assert all(p[1] <= 0.5 for p in points)


def test_a_corrector_that_never_converges_halves_the_step_to_its_minimum():
    circle = Circle(converges=False)
    points, events, reason = trace(circle, START, START, np.array([0.0, 1.0]), CONTROL)
    assert reason == "no_convergence" and len(points) == 1 and events == []
    assert circle.corrections == math.ceil(math.log2(CONTROL.ds / CONTROL.ds_min))  # 0.05 · 2^-k < 1e-6


def test_a_step_turning_the_tangent_too_far_is_retried_shorter():
    big = StepControl(ds=1.2, ds_min=1e-6, ds_max=2.0, max_steps=6, max_turn=0.5)
    points, events, reason = trace(Circle(), START, START, np.array([0.0, 1.0]), big)
    assert reason == "step_limit" and len(points) == 7
    P = np.array(points)
    turns = np.diff(np.unwrap(np.arctan2(P[:, 1], P[:, 0])))
    assert np.all(turns <= 0.5 + 1e-9)  # on the unit circle the tangent turns by the arc
    assert events[0][1] == pytest.approx(0.3)  # 1.2 and 0.6 turned it too far
