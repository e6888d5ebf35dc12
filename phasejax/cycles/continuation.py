"""Pseudo-arclength continuation of a periodic orbit in one parameter.

From a point X_k = (u_k, λ_k) of the branch with unit tangent t_k, a step of
arclength Δs predicts X_k + Δs t_k and Newton corrects it on

    F(u, λ) = 0,      ⟨t_k, X − X_k − Δs t_k⟩ = 0

(`_extended.py`). The phase condition of each step refers to the previous
orbit point, so the unknown state slides continuously along the branch. The
arclength condition, unlike a parameter step, stays regular at a fold, where λ
turns back: the branch goes on as the other (usually unstable) cycle.

The loop is `phasejax.tracer.trace` (one for every curve of the package):
a correction that fails (no convergence within `max_newton` iterations, or a
tangent turning by more than `max_turn`) halves Δs and retries; one
converging in ≤ 3 iterations grows Δs by 1.5, up to `ds_max`. This module
says what a point of a branch is (`CycleBranch`).

Along the branch each point carries its state, period, ⟨v_b⟩, amplitude,
Floquet multipliers and verdict; special points are detected by a sign change
of a test function between consecutive points and located by bisection in Δs
(`special.py`).

The branch stops, with `stop_reason`:

- ``parameter_bound``: λ would leave `bounds`; the last point is corrected at
  the bound exactly;
- ``step_limit``: `max_steps` points;
- ``period_blowup``: T > `max_period` (the approach to a homoclinic orbit);
- ``no_convergence``: Δs fell below `ds_min`;
- ``left_domain``: the orbit leaves the model's domain (a ball off its rod);
- ``closed_loop``: the branch came back to its start (an isola);
- ``amplitude_vanished``: the amplitude fell below `min_amplitude`: the
  cycle shrinks onto an equilibrium (a Hopf point ends the branch).
"""

from __future__ import annotations

import dataclasses
import math

import phasejax._jaxconfig  # noqa: F401  (float64 and the compilation cache, before jax is used)
import jax.numpy as jnp
import numpy as np

from .._display import html_table, text_table
from ..models import AbstractModel, ParameterError
from ..models._base import GENERIC_VELOCITY, Quantity
from . import _extended as ext
from .floquet import floquet, monodromy_from_jacobian, multipliers_of
from .shooting import (
    PeriodicOrbit,
    ShootingOptions,
    amplitude,
    angle_shift,
    device_params,
    orbit_samples_outside,
    pack,
)
from ..tracer import Advance, Problem, StepControl, trace
from .special import SpecialPoint, detect_between

CONTINUATION_SHOOTING = ShootingOptions(max_newton=8)


@dataclasses.dataclass(frozen=True)
class ContinuationOptions:
    ds: float = 0.02
    ds_min: float = 1e-5
    ds_max: float = 0.25
    max_steps: int = 400
    max_period: float | None = None  # default: 10 × the starting period
    max_turn: float = 0.5  # radians between successive tangents
    min_amplitude: float = 1e-3  # below it the cycle has shrunk onto an equilibrium
    locate_tol: float = 1e-9  # bracket width in arclength at which location stops
    shooting: ShootingOptions = CONTINUATION_SHOOTING


DEFAULT_CONTINUATION = ContinuationOptions()


@dataclasses.dataclass
class BranchPoint:
    value: float
    state: np.ndarray
    period: float
    mean_velocity: float | None
    amplitude: float
    multipliers: np.ndarray
    trivial: int  # index of the trivial multiplier
    trivial_error: float
    max_multiplier: float
    stable: bool
    X: np.ndarray = dataclasses.field(repr=False)
    tangent: np.ndarray = dataclasses.field(repr=False)
    orientation: float = 1.0  # det [DF; tᵀ], the branch-point test function
    outside: bool = False  # some of the orbit lies outside the model's domain


@dataclasses.dataclass
class Branch:
    """Points ordered along the branch, the special points on it, and why each end stopped."""

    param: str
    label: str | None
    points: list[BranchPoint]
    special_points: list[SpecialPoint]
    stop_reason: str
    stop_reasons: dict[str, str] = dataclasses.field(default_factory=dict)
    winding: int | None = None  # p of the branch's orbits (None: not recorded)
    velocity: Quantity = GENERIC_VELOCITY  # what the points' mean velocity is (the model's `velocity_quantity`)
    amplitude_units: str = ""  # the model's `amplitude_units`

    def column(self, name: str) -> np.ndarray:
        return np.array([getattr(p, name) for p in self.points])

    def _columns(self) -> tuple[str, ...]:
        return ("type", "value", "± tol", self.velocity.heading(), "period s", "max|mu|")

    def _rows(self):
        return [(sp.type, sp.value, sp.tolerance, sp.mean_velocity, sp.period, sp.max_multiplier)
                for sp in self.special_points]

    def _title(self) -> str:
        values = self.column("value") if self.points else np.array([np.nan])
        n_stable = sum(bool(p.stable) for p in self.points)
        return (f"branch {self.label or ''} in {self.param}: {len(self.points)} points ({n_stable} stable), "
                f"{self.param} {np.nanmin(values):.6g} .. {np.nanmax(values):.6g}; "
                f"{len(self.special_points)} special points; stop: {self.stop_reason}")

    def __repr__(self) -> str:
        table = text_table(self._columns(), self._rows()) if self.special_points else "(no special points)"
        return f"Branch({self._title()})\n{table}"

    def _repr_html_(self) -> str:
        return html_table(self._columns(), self._rows(), caption=self._title())

    def as_dict(self) -> dict:
        velocity = [p.mean_velocity for p in self.points]
        return {
            "param": self.param, "label": self.label,
            "branch": {self.param: self.column("value").tolist(), "period": self.column("period").tolist(),
                       "mean_velocity": velocity, "stable": [bool(p.stable) for p in self.points],
                       "max_multiplier": self.column("max_multiplier").tolist(),
                       "amplitude": self.column("amplitude").tolist(),
                       "trivial_multiplier_error": self.column("trivial_error").tolist()},
            "special_points": [s.as_dict(self.param) for s in self.special_points],
            "stop_reason": self.stop_reason, "stop_reasons": self.stop_reasons,
            "units": {"mean_velocity": self.velocity.units, "period": "s", "amplitude": self.amplitude_units},
        }


class CycleBranch(Problem):
    """A branch of periodic orbits in one parameter by shooting, X = (u, λ), as the tracer
    follows it (`phasejax.tracer`): the compiled corrector, Jacobian and monodromy, and
    turning an extended vector X into a `BranchPoint`. `within(bounds)` and `max_period`
    are set by `continue_orbit`; `correct`, `tangent` and `point` also serve the location of special points
    (`special.detect_between`) and of reversal points (`curves`)."""

    def __init__(self, model, params, orbit: PeriodicOrbit, field: str, opts: ContinuationOptions):
        self.model, self.field, self.opts, self.sh = model, field, opts, opts.shooting
        self.params = device_params(params)
        self.winding = orbit.winding
        self.shift = angle_shift(model, orbit.winding)
        self.dim = model.dim
        self._jacobian_at = (None, None)  # (X, DF(X)) of the last tangent
        self.max_period: float | None = None

    def within(self, bounds) -> CycleBranch:
        self.bounded = ((-1, float(bounds[0]), float(bounds[1])),)
        return self

    def reference(self, X):
        return ext.reference(self.model, self.field, jnp.asarray(X), self.params)

    def correct(self, X_from, X_pred, normal):
        ref, ref_direction = self.reference(X_from)
        X, ok, _, steps = ext.correct(self.model, self.sh, self.field, jnp.asarray(X_pred),
                                      jnp.asarray(normal), self.params, self.shift, ref, ref_direction)
        return np.asarray(X), bool(ok), int(steps)

    def tangent(self, X, previous):
        ref, ref_direction = self.reference(X)
        J = np.asarray(ext.jacobian(self.model, self.sh, self.field, jnp.asarray(X), self.params, self.shift,
                                    ref, ref_direction))
        self._jacobian_at = (X, J)  # `point` takes the monodromy from it
        return ext.tangent_from(J, previous)

    def valid(self, X, t):
        return bool(X[-2] > 0)  # a positive period

    def point(self, X, tangent_and_det) -> BranchPoint:
        tangent, orientation = tangent_and_det
        value = float(X[-1])
        params = self.params.with_value(self.field, jnp.asarray(value))
        segments, T = np.asarray(X[:-2]).reshape(-1, self.dim), float(X[-2])
        orbit = PeriodicOrbit(segments[0], T, self.winding, segments, True, 0.0, 0, params)
        at, J = self._jacobian_at
        if at is X:  # the monodromy is in DF(X), which the tangent at X needed: not integrated again
            fl = multipliers_of(self.model, params, orbit.state, monodromy_from_jacobian(J[:, :-1], self.dim))
        else:
            fl = floquet(self.model, params, orbit, self.sh)
        samples, outside = orbit_samples_outside(self.model, params, orbit, 64, self.sh)
        bp = BranchPoint(value=value, state=segments[0], period=T, mean_velocity=orbit.mean_velocity(self.model),
                         amplitude=amplitude(self.model, samples) if not outside else math.nan,
                         multipliers=fl.multipliers, trivial=fl.trivial, trivial_error=fl.trivial_error,
                         max_multiplier=fl.max_multiplier, stable=fl.stable, X=np.asarray(X), tangent=tangent,
                         orientation=orientation, outside=outside)
        return bp

    def advance(self, current, X, t, orientation, ds, step_tangent, on_bound) -> Advance:
        new = self.point(X, (t, orientation))
        if new.outside:
            return Advance(new, stop_before="left_domain")
        found = detect_between(self, current, new, step_tangent, ds, self.opts)
        if any(sp.type == "fold" and not sp.amplitude >= self.opts.min_amplitude for sp in found):
            # not a fold: the cycle went through zero amplitude (a Hopf point) and
            # the shooting branch came back as the same cycles, phase-shifted
            return Advance(new, stop_before="amplitude_vanished")
        stop = None
        if new.amplitude < self.opts.min_amplitude:
            stop = "amplitude_vanished"
        elif self.max_period is not None and new.period > self.max_period:
            stop = "period_blowup"
        return Advance(new, found, stop_after=stop)

    def closes(self, points, start_X, X, t, first_tangent, ds) -> bool:
        return len(points) > 10 and _passes_start(points[0], points[1], points[-2], points[-1])


def _invariants(point: BranchPoint) -> np.ndarray:
    """(λ, T, amplitude): what does not change when the same orbit is met again with its
    phase shifted. The state in X does (the phase condition only ties each point to the one
    before), so X itself cannot tell that a branch came back to its start."""
    return np.array([point.value, point.period, point.amplitude], dtype=float)


def _passes_start(start: BranchPoint, after: BranchPoint, current: BranchPoint, new: BranchPoint,
                  tol: float = 0.25) -> bool:
    """Whether the step current → new goes through the start again, in the same direction
    as the branch left it (start → after): the start lies within `tol` of the step's length
    of the chord, in (λ, T, amplitude)."""
    P0, P1, Pc, Pn = (_invariants(p) for p in (start, after, current, new))
    d = Pn - Pc
    length2 = float(d @ d)
    if not (np.all(np.isfinite(d)) and np.all(np.isfinite(P0)) and length2 > 0):
        return False
    w = min(1.0, max(0.0, float((P0 - Pc) @ d) / length2))
    return bool(np.linalg.norm(Pc + w * d - P0) <= tol * math.sqrt(length2) and (P1 - P0) @ d > 0)


def _first_of_each(specials: list, rel: float = 1e-6) -> list:
    """The special points of a closed loop without the ones its closing step met again: a
    step that passes the start runs on past it, through any special point between the start
    and the first point after it, already found on the first step."""
    kept = []
    for sp in specials:
        if not any(sp.type == k.type and abs(sp.value - k.value) <= rel * max(1.0, abs(k.value))
                   and abs(sp.period - k.period) <= rel * max(1.0, k.period) for k in kept):
            kept.append(sp)
    return kept


def _one_direction(branch: CycleBranch, start: BranchPoint, sign: int, opts: ContinuationOptions, progress=None):
    """Step from `start` along sign · tangent until a stop condition; returns
    (points from the start on, special points found, stop reason)."""
    # oriented along the travel (flipping t flips the sign of det [DF; tᵀ] too)
    start = dataclasses.replace(start, tangent=start.tangent * sign, orientation=start.orientation * sign)
    control = StepControl(opts.ds, opts.ds_min, opts.ds_max, opts.max_steps, opts.max_turn)
    points, specials, reason = trace(branch, start, start.X, start.tangent, control, progress)
    return points, (_first_of_each(specials) if reason == "closed_loop" else specials), reason


def continue_orbit(model: AbstractModel, params, orbit: PeriodicOrbit, param: str, bounds, *,
                   directions: str = "both", options: ContinuationOptions = DEFAULT_CONTINUATION,
                   label: str | None = None, progress=None) -> Branch:
    """Continue `orbit` (a converged `PeriodicOrbit` at `params`) in the field
    `param` within `bounds` = (lo, hi); `directions` is ``"up"`` (λ increasing
    first), ``"down"``, or ``"both"`` (the branch is returned ordered from its
    lower-λ-going end to its other end). `progress(point, special_points)`, if
    given, is called with every new `BranchPoint` and the special points found
    just before it."""
    params = params.validate()
    if param not in params.field_names():
        raise ParameterError("param", param, f"one of {', '.join(params.field_names())}")
    lo, hi = float(bounds[0]), float(bounds[1])
    value = float(getattr(params, param))
    if not (lo < hi and lo <= value <= hi):
        raise ParameterError("range", [lo, hi], f"an interval lo < hi containing {param} = {value}")
    if directions not in ("both", "up", "down"):
        raise ParameterError("directions", directions, "one of both, up, down")
    if not orbit.converged:
        raise ValueError("the starting orbit did not converge: shoot it first")
    sh = options.shooting
    if orbit.segments.shape[0] != sh.n_segments:
        raise ParameterError("n_segments", orbit.segments.shape[0], f"{sh.n_segments} (as in the options)")
    max_period = options.max_period if options.max_period is not None else 10.0 * orbit.period
    branch = CycleBranch(model, params, orbit, param, options).within((lo, hi))
    branch.max_period = max_period
    X = np.append(np.asarray(pack(orbit.segments, orbit.period)), value)
    e_lambda = np.zeros_like(X)
    e_lambda[-1] = 1.0
    start = branch.point(X, branch.tangent(X, e_lambda))
    runs = {}
    for name, sign in (("down", -1), ("up", 1)):
        if directions not in (name, "both"):
            continue
        if runs.get("down", (None, None, ""))[2] == "closed_loop":  # the other way round is the same loop
            runs[name] = ([start], [], "closed_loop")
            continue
        runs[name] = _one_direction(branch, start, sign, options, progress)
    points, specials = [], []
    if "down" in runs:
        points += runs["down"][0][::-1]
        specials += runs["down"][1]
    if "up" in runs:
        points += runs["up"][0][1:] if points else runs["up"][0]
        specials += runs["up"][1]
    reasons = {name: run[2] for name, run in runs.items()}
    reason = "; ".join(f"{name}: {why}" for name, why in reasons.items()) if len(reasons) > 1 else \
        next(iter(reasons.values()))
    return Branch(param, label if label is not None else orbit.label, points, specials,
                  reason, reasons, winding=orbit.winding, velocity=model.velocity_quantity,
                  amplitude_units=model.amplitude_units)
