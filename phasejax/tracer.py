"""The pseudo-arclength tracer: one predictor–corrector loop for every curve of solutions.

A curve of solutions of H(X) = 0, H: R^{N+1} → R^N (a branch of cycles in one
parameter, a fold or torus curve in two, the Hopf curve) is followed from a
point X_k with unit tangent t_k by steps of length Δs:

    predictor   X* = X_k + Δs t_k                 (a problem may scale it: `predict`)
    corrector   H(X) = 0,   ⟨n, X − X*⟩ = 0       (n = t_k, or what `hyperplane` says)

`trace` owns what every such continuation shares, written once:

- **step control**: a correction that fails (the problem's corrector gives up,
  the problem does not `admit` the point, the tangent cannot be formed or turns
  by more than `max_turn`) halves Δs and retries, down to `ds_min`
  (``no_convergence``); one that converged within `grow_below` iterations
  grows Δs by `growth`, up to `ds_max`;
- **bounds**: a prediction that leaves a bounded coordinate's interval is cut
  back along the tangent onto the bound and corrected with that coordinate
  held there (the hyperplane e_k), and the curve stops there
  (``parameter_bound``);
- **the step limit** (``step_limit``) and a closed curve (``closed_loop``,
  by the problem's `closes`, whose test depends on what identifies a point).

What a point records, the events between two points (special points, other
test functions changing sign) and the stops that depend on the point (it left
the model's domain, its period blew up, ...) are the problem's (`advance`).
Problems: `cycles.continuation` (a branch of cycles), `cycles.curves` (the
codimension-two curves), `bifurcations.curve` (the Hopf curve).
"""

from __future__ import annotations

import abc
import dataclasses
import math
from typing import Any

import numpy as np


@dataclasses.dataclass(frozen=True)
class StepControl:
    """Step sizes and limits of one continuation (arclength units of the problem's X)."""

    ds: float
    ds_min: float
    ds_max: float
    max_steps: int  # points per direction, the start included
    max_turn: float | None = 0.5  # radians between successive tangents; None: not checked
    growth: float = 1.5


@dataclasses.dataclass
class Advance:
    """What the problem makes of a corrected point: its record, the events found between the
    previous point and it, and a stop reason before it is kept (`stop_before`: the point is
    dropped) or after (`stop_after`: the point is kept, the curve ends there)."""

    point: Any
    events: list = dataclasses.field(default_factory=list)
    stop_before: str | None = None
    stop_after: str | None = None


class Problem(abc.ABC):
    """A curve of solutions, as the tracer asks for it."""

    #: (index into X, lo, hi) of each bounded coordinate
    bounded: tuple[tuple[int, float, float], ...] = ()
    #: the step grows after a correction of at most this many iterations
    grow_below: float = 3

    def predict(self, X: np.ndarray, t: np.ndarray, ds: float) -> np.ndarray | None:
        """The predicted point; None where the parametrisation fails (the curve stops)."""
        return X + ds * t

    def hyperplane(self, t: np.ndarray):
        """The corrector's arclength condition for a step along t."""
        return t

    @abc.abstractmethod
    def correct(self, X_from: np.ndarray, X_pred: np.ndarray, normal) -> tuple[np.ndarray, bool, int]:
        """(X, converged, iterations): Newton (or chord) on H(X) = 0, ⟨normal, X − X_pred⟩ = 0."""

    @abc.abstractmethod
    def tangent(self, X: np.ndarray, previous: np.ndarray) -> tuple[np.ndarray, Any]:
        """(unit tangent at X oriented along `previous`, anything `advance` needs of it); may
        raise `np.linalg.LinAlgError`."""

    def admit(self, X_from: np.ndarray, X: np.ndarray, ds: float) -> bool:
        """Whether a converged correction is taken (before its tangent is formed). A problem
        may update its references here: an admitted point is the next one's origin."""
        return True

    def valid(self, X: np.ndarray, t: np.ndarray) -> bool:
        """Whether the corrected point and its tangent are usable (after the turn test)."""
        return True

    @abc.abstractmethod
    def advance(self, current, X: np.ndarray, t: np.ndarray, extra, ds: float | None, step_tangent: np.ndarray,
                on_bound: bool) -> Advance:
        """The record of the new point X (tangent t, `extra` from `tangent`) after `current`,
        reached by a step of ds along step_tangent (ds None on a bound)."""

    def closes(self, points: list, start_X: np.ndarray, X: np.ndarray, t: np.ndarray, first_tangent: np.ndarray,
               ds: float) -> bool:
        """Whether the curve came back to its start with the step to X."""
        return False


def _onto_bound(problem: Problem, X: np.ndarray, X_pred: np.ndarray, t: np.ndarray, ds: float):
    """(X_pred cut back onto the first bound it crosses, the hyperplane holding it there), or None."""
    hit = None
    for k, lo, hi in problem.bounded:
        if not lo <= X_pred[k] <= hi:
            bound = hi if X_pred[k] > hi else lo
            frac = (bound - X[k]) / (X_pred[k] - X[k])
            if hit is None or frac < hit[2]:
                hit = (k, bound, frac)
    if hit is None:
        return None
    k, bound, frac = hit
    X_pred = X + frac * ds * t
    X_pred[k] = bound
    e = np.zeros_like(t)
    e[k] = 1.0
    return X_pred, e


def trace(problem: Problem, start, start_X: np.ndarray, tangent: np.ndarray, control: StepControl,
          progress=None) -> tuple[list, list, str]:
    """Follow `problem` from the point `start` (its vector start_X) along `tangent` until a stop;
    returns (points from the start on, events, stop reason). `progress(point, events)`, if
    given, after every point kept."""
    points, events = [start], []
    X, t, ds = np.asarray(start_X, dtype=float), np.asarray(tangent, dtype=float), control.ds
    first_tangent = t
    while True:
        if len(points) > control.max_steps:
            return points, events, "step_limit"
        X_pred = problem.predict(X, t, ds)
        if X_pred is None:
            return points, events, "degenerate"
        bound = _onto_bound(problem, X, X_pred, t, ds)
        if bound is not None:
            X_pred, normal = bound
        else:
            normal = problem.hyperplane(t)
        X_new, ok, steps = problem.correct(X, X_pred, normal)
        ok = ok and problem.admit(X, X_new, ds)
        if ok:
            try:
                t_new, extra = problem.tangent(X_new, t)
            except np.linalg.LinAlgError:
                ok = False
            else:
                if control.max_turn is not None:
                    turn = math.acos(min(1.0, abs(float(np.dot(t_new, t)))))
                    ok = turn <= control.max_turn
                ok = ok and problem.valid(X_new, t_new)
        if not ok:
            ds *= 0.5
            if ds < control.ds_min:
                return points, events, "no_convergence"
            continue
        step = problem.advance(points[-1], X_new, t_new, extra, ds if bound is None else None, t, bound is not None)
        if step.stop_before is not None:
            return points, events, step.stop_before
        events += step.events
        points.append(step.point)
        if progress is not None:
            progress(step.point, step.events)
        if bound is not None:
            return points, events, "parameter_bound"
        if step.stop_after is not None:
            return points, events, step.stop_after
        if problem.closes(points, np.asarray(start_X), X_new, t_new, first_tangent, ds):
            return points, events, "closed_loop"
        X, t = X_new, t_new
        ds = min(control.ds_max, ds * control.growth) if steps <= problem.grow_below else ds
