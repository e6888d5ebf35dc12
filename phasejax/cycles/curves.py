"""Two-parameter continuation of the special points of cycle branches.

A fold, period doubling or torus point located on a one-parameter branch
(`continue_orbit`), a branch end whose period blew up, or a reversal of the
rolling velocity, is continued in a second parameter as a solution curve of a
minimally augmented system H(Z) = 0, H: R^{N+1} → R^N, by the pseudo-arclength
tracer (`phasejax.tracer`). Each type of curve is a class of
`cycles/augmented.py` (its unknowns, residual, bordered matrix and bordering
vectors, the test functions it watches and its stops); this module follows one
(`_Curve`, the tracer's problem: borders refreshed after each accepted point,
the other types' test functions and cusps met on the way), starts curves from
a branch's special points (`special_point_curves`), finds reversal points on a
branch (`reversal_points`) and re-verifies a curve point by one-parameter
continuation (`relocate`). The borders start as the right and left singular
vectors of A at the origin and are replaced after each accepted point by the
normalised solutions v (of the system) and w (of the transposed system), which
span the right and left (near-)kernels there. Method, stop rules and results:
docs/cycles.md, section "Two-parameter continuation".
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import phasejax._jaxconfig  # noqa: F401  (float64 and the compilation cache, before jax is used)
import jax.numpy as jnp
import numpy as np

from ..models import AbstractModel, ParameterError
from . import _extended as ext
from ..tracer import Advance, Problem, StepControl, trace
from .continuation import Branch, ContinuationOptions, CycleBranch, continue_orbit
from . import augmented
from .augmented import CURVE_CLASSES, CurveArgs, CurveType, Fold
from .floquet import multipliers_of
from .shooting import (PeriodicOrbit, ShootingOptions, angle_shift, device_params, orbit_sampled_velocity,
                       orbit_samples_outside, vector_field_at)
from .special import SpecialPoint, is_torus

#: the special points a curve can start from (a branch point's curve is not supported)
CURVE_TYPES = ("fold", "period_doubling", "torus", "branch_point", "period_blowup", "reversal")

#: the flow-map accuracy of two-parameter work: re-verification at 1e-11 agrees to < 1e-6 (docs/cycles.md)
CURVE_SHOOTING = ShootingOptions(rtol=1e-9, atol=1e-9, max_newton=8)


@dataclasses.dataclass(frozen=True)
class CurveOptions:
    ds: float = 0.02
    ds_min: float = 1e-5
    ds_max: float = 0.2
    max_steps: int = 200  # points per direction
    max_turn: float = 0.5  # radians between successive tangents
    max_period: float | None = None  # default: 10 × the origin's period (not for period_blowup)
    chord: bool = True  # chord iterations (one Jacobian per correction) rather than Newton
    shooting: ShootingOptions = CURVE_SHOOTING


DEFAULT_CURVE_OPTIONS = CurveOptions()


@dataclasses.dataclass
class SpecialCurve:
    type: str  # "fold" | "period_doubling" | "torus" | "branch_point" | "period_blowup" | "reversal"
    label: str | None
    params: tuple[str, str]
    values: dict[str, np.ndarray]
    period: np.ndarray
    stop_reason: str
    stop_reasons: dict[str, str]
    origin: SpecialPoint
    bounds_stability: bool
    stable_label: str | None
    #: other special points met along the curve (sign changes of the other types'
    #: tests, cusps), bracketed between two curve points, not located
    met: list[dict] = dataclasses.field(default_factory=list)
    Z: np.ndarray | None = dataclasses.field(default=None, repr=False)  # (points, N+1) extended vectors
    winding: int = 0
    same_as: int | None = None  # special_point_curves: index of the curve already through this point
    origin_values: dict[str, float] | None = None  # {first: origin.value, second: its second parameter}

    def as_dict(self) -> dict:
        first, second = self.params

        def clean(values):
            return [float(v) if math.isfinite(v) else None for v in np.asarray(values, dtype=float)]

        return {"type": self.type, "label": self.label, first: clean(self.values[first]),
                second: clean(self.values[second]), "period": clean(self.period), "stop_reason": self.stop_reason,
                "stop_reasons": dict(self.stop_reasons), "bounds_stability": bool(self.bounds_stability),
                "stable_label": self.stable_label,
                "origin": {"type": self.origin.type, first: _finite(self.origin.value)},
                "same_as": self.same_as,
                "origin_values": self.origin_values,
                "met": [{k: (_finite(v) if isinstance(v, float) else v) for k, v in m.items()} for m in self.met]}


def _finite(v):
    return None if v is None or not math.isfinite(v) else float(v)


# ---------------------------------------------------------------- one curve

class _Curve(Problem):
    """One curve's continuation as the tracer follows it (`phasejax.tracer`): compiled
    pieces, borders, phase reference, and the other types' test functions along it."""

    def __init__(self, model, params, kind: CurveType, fields, winding, Z0, T_fixed, opts: CurveOptions):
        self.model, self.kind, self.fields, self.opts, self.sh = model, kind, fields, opts, opts.shooting
        self.params = device_params(params)
        self.shift = angle_shift(model, winding)
        self.T_fixed = jnp.asarray(T_fixed, dtype=jnp.float64)
        self.pick = jnp.asarray([0, 3])
        self.set_reference(Z0)
        self.B = self.C = jnp.zeros((1, 1))
        k = kind.borders
        if k:  # the first borders: the singular vectors of A's smallest singular values at the start
            self.B = self.C = jnp.zeros((kind.matrix_size(Z0.size, model.dim), k))
            A = np.asarray(self.info(Z0)[5])
            U, _, Vt = np.linalg.svd(A)
            self.B, self.C = jnp.asarray(U[:, -k:]), jnp.asarray(Vt[-k:].T)

    def set_reference(self, Z):
        y0 = jnp.asarray(Z[:self.model.dim])
        f = vector_field_at(self.model, y0, self.params_at(Z))
        self.ref, self.ref_direction = y0, f / jnp.linalg.norm(f)

    def params_at(self, Z):
        lam = self.kind.lam_slice(Z)
        # numpy scalars: `jnp.asarray` of a float costs ~50 µs, and this runs at every evaluation
        return self.params.with_value(self.fields[0], np.asarray(float(lam[0]))).with_value(
            self.fields[1], np.asarray(float(lam[1])))

    def lam(self, Z):
        return self.kind.lam_slice(Z).astype(float)

    def period(self, Z):
        if self.kind.fixed_period:
            return float(self.T_fixed)
        return float(Z[self.model.dim * self.kind.segments(Z.size, self.model.dim)])

    def args(self) -> CurveArgs:
        return CurveArgs(self.params, self.shift, self.ref, self.ref_direction, self.B, self.C, self.pick,
                         self.T_fixed)

    def correct(self, Z_from, Z_pred, normal):
        Z_pred, normal, args = jnp.asarray(Z_pred), jnp.asarray(normal), self.args()
        if self.opts.chord:
            J = augmented.jacobian(self.kind, self.model, self.sh, self.fields, Z_pred, args)
            Z, ok, _, steps = augmented.chord(self.kind, self.model, self.sh, self.fields, Z_pred, normal, J, args)
        else:
            Z, ok, _, steps = augmented.correct(self.kind, self.model, self.sh, self.fields, Z_pred, normal, args)
        return np.asarray(Z), bool(ok), int(steps)

    def jacobian(self, Z):
        return np.asarray(augmented.jacobian(self.kind, self.model, self.sh, self.fields, jnp.asarray(Z),
                                             self.args()))

    def tangent(self, Z, previous):
        t, _ = ext.tangent_from(self.jacobian(Z), previous)
        return t, None

    def valid(self, Z, t):
        return self.period(Z) > 0 and bool(np.all(np.isfinite(t)))

    def info(self, Z):
        return augmented.info(self.kind, self.model, self.sh, self.fields, jnp.asarray(Z), self.args())

    def refresh(self, Z, info=None):
        """New borders from the bordered solutions at Z, and Z's orbit as the phase reference."""
        self.set_reference(Z)
        if not self.kind.borders:
            return
        M, _, V, _, W, _ = info if info is not None else self.info(Z)
        self.B, self.C = self.kind.new_borders(V, W)

    def choose_pick(self, Z):
        """The two entries of G whose rows make [DH; tᵀ] best conditioned (torus)."""
        best, best_sigma = None, -1.0
        for pair in itertools.combinations(range(4), 2):
            self.pick = jnp.asarray(pair)
            sigma = np.linalg.svd(self.jacobian(Z), compute_uv=False)[-1]
            if sigma > best_sigma:
                best, best_sigma = pair, sigma
        self.pick = jnp.asarray(best)

    def tests(self, Z, info):
        """The other types' test functions at Z: det F_u (fold or branch point), period doubling, torus."""
        M = np.asarray(info[0])
        fl = multipliers_of(self.model, self.params_at(Z), Z[:self.model.dim], M)
        mu = np.delete(fl.multipliers, fl.trivial)
        # det F_u vanishes at folds and at branch points alike
        out = {"fold_or_branch_point": float(info[1]), "period_doubling": float(np.real(np.prod(1.0 + mu)))}
        out["torus"] = float(np.real(np.prod([mu[i] * mu[j] - 1.0 for i, j in
                                               itertools.combinations(range(mu.size), 2)])))
        return out, fl

    def outside(self, Z):
        u = np.asarray(self.kind.split(Z, np.float64(self.T_fixed))[0])  # numpy: no dispatch per slice
        orbit = PeriodicOrbit(u[:self.model.dim], float(u[-1]), 0, u[:-1].reshape(-1, self.model.dim), True, 0.0,
                              0, None)
        return orbit_samples_outside(self.model, self.params_at(Z), orbit, 32, self.sh)[1]

    def begin(self, Z0, box, max_period) -> None:
        """Set up a direction from Z0: borders and phase reference at Z0, its test functions."""
        info0 = self.info(Z0)
        self.refresh(Z0, info0)
        self._tests_prev, _ = self.tests(Z0, info0)
        self._projection_prev = None
        self._lam_index = self.kind.lam_indices(Z0.size)
        self.bounded = tuple((k, float(lo), float(hi)) for k, (lo, hi) in zip(self._lam_index, box))
        self.grow_below = 6 if self.opts.chord else 3
        self.max_period = max_period

    def advance(self, current, Z, t, extra, ds, step_tangent, on_bound) -> Advance:
        info = self.info(Z)
        if self.outside(Z):
            return Advance(Z, stop_before="left_domain")
        tests, fl = self.tests(Z, info)
        lam_old, lam_new = self.lam(current), self.lam(Z)
        where = {self.fields[0]: float(0.5 * (lam_old[0] + lam_new[0])),
                 self.fields[1]: float(0.5 * (lam_old[1] + lam_new[1]))}
        met = []
        for test, value in tests.items():
            if self.kind.skips(test):
                continue
            if np.sign(value) != np.sign(self._tests_prev[test]):
                if test == "torus" and not is_torus(_FakePoint(fl)):
                    continue
                met.append({"type": test, **where})
        projection = np.array([t[self._lam_index[0]], t[self._lam_index[1]]])
        projection /= max(np.linalg.norm(projection), 1e-300)
        if isinstance(self.kind, Fold) and self._projection_prev is not None \
                and float(np.dot(projection, self._projection_prev)) < 0.0:
            met.append({"type": "cusp", **where})  # the (λ1, λ2) projection reverses: a cusp of the fold curve
        self._projection_prev = projection
        self._tests_prev = tests
        self.refresh(Z, info)
        stop = self.kind.stop(Z)
        if stop is None and self.max_period is not None and self.period(Z) > self.max_period:
            stop = "period_blowup"
        return Advance(Z, met, stop_after=stop)

    def closes(self, points, Z0, Z, t, first_tangent, ds) -> bool:
        return (len(points) > 10 and np.max(np.abs(self.lam(Z) - self.lam(Z0))) < 0.5 * ds
                and abs(self.period(Z) - self.period(Z0)) < 0.5 * ds and np.dot(t, first_tangent) > 0.9)


def _one_direction(curve: _Curve, Z0, t0, sign, box, opts: CurveOptions, max_period):
    """Points Z from Z0 along sign · t0 until a stop condition; (points, met, reason)."""
    curve.begin(Z0, box, max_period)
    control = StepControl(opts.ds, opts.ds_min, opts.ds_max, opts.max_steps, opts.max_turn)
    return trace(curve, Z0, Z0, sign * t0, control)


class _FakePoint:
    def __init__(self, fl):
        self.multipliers, self.trivial = fl.multipliers, fl.trivial


def _origin_Z(model, point: SpecialPoint, value2: float, kind: CurveType, n_segments: int):
    """Z at the origin from the special point's X = (u, λ1) (or its state and period), and T there."""
    X = point.X if point.X is not None else np.concatenate([np.asarray(point.state, dtype=float),
                                                             [point.period, point.value]])
    X = np.asarray(X, dtype=float)
    if (X.size - 2) // model.dim != n_segments:
        raise ParameterError("n_segments", (X.size - 2) // model.dim, f"{n_segments} (as in the options)")
    return kind.start(X, point, value2), float(X[-2])


def _failed(kind, label, fields, origin, reason, bounds_stability, stable_label, winding=0, value2=math.nan):
    return SpecialCurve(kind, label, fields, {fields[0]: np.array([origin.value]), fields[1]: np.array([value2])},
                        np.array([origin.period]), f"down: {reason}; up: {reason}", {"down": reason, "up": reason},
                        origin, bounds_stability,
                        stable_label, [], None, winding,
                        origin_values={fields[0]: float(origin.value), fields[1]: float(value2)})


def bounds_stability(point: SpecialPoint) -> bool:
    """Whether the branch changes stability at `point` (its neighbours on the branch differ in
    `stable`): a curve through it bounds the region where the branch's cycle is stable."""
    before, after = point.stable_before, point.stable_after
    return bool(before is not None and after is not None and before != after)


def _stability(branch: Branch, point: SpecialPoint):
    bounds = bounds_stability(point)
    return bounds, (branch.label if bounds else None)


def continue_special_point(model: AbstractModel, params, branch: Branch, point: SpecialPoint, second: str, bounds2,
                           bounds1=None, *, options: CurveOptions = DEFAULT_CURVE_OPTIONS) -> SpecialCurve:
    """Continue `point` (a special point of `branch`, computed at `params`) in
    (branch.param, `second`) within bounds1 × bounds2; bounds1 defaults to the
    range the branch covers. Returns a `SpecialCurve` ordered from its
    λ2-decreasing end to its λ2-increasing end."""
    params = params.validate()
    first = branch.param
    fields = (first, second)
    if second not in params.field_names() or second == first:
        raise ParameterError("second", second, f"a parameter field other than {first}: "
                             f"{', '.join(f for f in params.field_names() if f != first)}")
    if bounds1 is None:
        values = [p.value for p in branch.points] + [s.value for s in branch.special_points]
        bounds1 = (min(values), max(values))
        if not bounds1[0] < bounds1[1]:
            raise ParameterError("bounds1", None, f"given: the branch does not span a range of {first}")
    box = ((float(bounds1[0]), float(bounds1[1])), (float(bounds2[0]), float(bounds2[1])))
    value2 = float(getattr(params, second))
    kind = point.type
    bounds_stability, stable_label = _stability(branch, point)
    winding = branch.winding if branch.winding is not None else 0
    if kind not in CURVE_TYPES:
        raise ParameterError("type", kind, f"one of {', '.join(CURVE_TYPES)}")
    if kind == "branch_point":
        return _failed(kind, branch.label, fields, point, "not_supported", bounds_stability, stable_label, winding,
                       value2)
    if not (box[1][0] <= value2 <= box[1][1]):
        raise ParameterError("bounds2", list(bounds2), f"an interval containing {second} = {value2}")
    curve_type = CURVE_CLASSES[kind]
    Z0, T0 = _origin_Z(model, point, value2, curve_type, options.shooting.n_segments)
    curve = _Curve(model, params, curve_type, fields, winding, Z0, T0, options)
    max_period = None if curve_type.fixed_period else \
        (options.max_period if options.max_period is not None else 10.0 * T0)
    # first correction at fixed λ2, from the one-parameter point
    e2 = np.zeros(Z0.size)
    e2[curve_type.lam_indices(Z0.size)[1]] = 1.0
    if curve_type.borders == 2:  # the two entries of G that the torus system keeps
        curve.choose_pick(Z0)
    Z, ok, _ = curve.correct(Z0, Z0, e2)
    if not ok:
        return _failed(kind, branch.label, fields, point, "no_convergence at the start", bounds_stability,
                       stable_label, winding, value2)
    curve.refresh(Z)
    if kind == "reversal":  # the branch only brackets it: the located point is the corrected one
        X = np.concatenate([Z[:-3], Z[-3:-2]])
        point = dataclasses.replace(point, value=float(Z[-3]), X=X, state=X[:model.dim], period=float(X[-2]),
                                    time=float(Z[-1]))
    try:
        t0, _ = curve.tangent(Z, e2)
    except np.linalg.LinAlgError:
        return _failed(kind, branch.label, fields, point, "singular at the start", bounds_stability, stable_label,
                       winding, value2)
    B, C, ref = curve.B, curve.C, (curve.ref, curve.ref_direction)
    runs = {}
    for name, sign in (("down", -1), ("up", 1)):
        if name == "up" and runs.get("down", (None, None, ""))[2] == "closed_loop":
            runs["up"] = ([Z], [], "closed_loop")
            continue
        curve.B, curve.C, (curve.ref, curve.ref_direction) = B, C, ref
        runs[name] = _one_direction(curve, Z, t0, sign, box, options, max_period)
    pts = runs["down"][0][::-1] + runs["up"][0][1:]
    Zs = np.array(pts)
    lam = np.array([curve.lam(z) for z in Zs])
    periods = np.array([curve.period(z) for z in Zs])
    reasons = {name: run[2] for name, run in runs.items()}
    return SpecialCurve(kind, branch.label, fields, {first: lam[:, 0], second: lam[:, 1]}, periods,
                        "; ".join(f"{n}: {r}" for n, r in reasons.items()), reasons, point, bounds_stability,
                        stable_label, runs["down"][1][::-1] + runs["up"][1], Zs, winding,
                        origin_values={first: float(point.value), second: value2})


def blowup_points(branch: Branch) -> list[SpecialPoint]:
    """The ends of `branch` that stopped with period_blowup, as special points."""
    out = []
    ends = {"down": branch.points[0], "up": branch.points[-1]} if len(branch.stop_reasons) > 1 else \
        {next(iter(branch.stop_reasons), "up"): branch.points[-1]}
    for name, end in ends.items():
        if branch.stop_reasons.get(name) == "period_blowup":
            out.append(SpecialPoint("period_blowup", end.value, end.state, end.period, end.mean_velocity,
                                    end.multipliers, end.max_multiplier, end.amplitude, 0.0, 0.0, X=end.X,
                                    tangent=end.tangent, stable_before=end.stable, stable_after=end.stable))
    return out


def _margin(model, params, state, period: float, sign: float, shooting: ShootingOptions, n: int):
    """min over n samples of one period of sign · v_b, and the time of that minimum after `state`."""
    orbit = PeriodicOrbit(np.asarray(state), float(period), 0, np.asarray(state)[None], True, 0.0, 0, params)
    v = sign * orbit_sampled_velocity(model, params, orbit, n, shooting)
    i = int(np.argmin(v))
    return float(v[i]), i * float(period) / n


def rolling_margin(model: AbstractModel, params, branch: Branch, shooting: ShootingOptions = CURVE_SHOOTING,
                   n: int = 256) -> tuple[np.ndarray, np.ndarray]:
    """For each point of a branch of rotating orbits: min over n samples of one period of s·v_b
    (s the sign of ⟨v_b⟩; > 0: v_b keeps its sign, the orbit counts as ``rolling``; < 0: it
    changes sign, ``backforth_drifting``) and the time of that minimum after the point's state.
    NaN where the model does not roll or the branch does not wind."""
    margin, times = np.full(len(branch.points), np.nan), np.full(len(branch.points), np.nan)
    if not getattr(model, "rolls", False) or not branch.winding:
        return margin, times
    for k, pt in enumerate(branch.points):
        if pt.mean_velocity:
            p = params.with_value(branch.param, float(pt.value))
            margin[k], times[k] = _margin(model, p, pt.state, pt.period, np.sign(pt.mean_velocity), shooting, n)
    return margin, times


def _bisect_reversal(model, params, branch: Branch, a, b, g_a: float, shooting: ShootingOptions, n: int,
                     steps: int = 6):
    """(X, margin, τ) nearest the sign change of the rolling margin between branch points a and
    b: bisection along the chord, each point corrected onto the branch (pseudo-arclength)."""
    seg = np.asarray(a.X[:-2]).reshape(-1, model.dim)
    orbit = PeriodicOrbit(seg[0], float(a.X[-2]), branch.winding, seg, True, 0.0, 0, None)
    stepper = CycleBranch(model, params.with_value(branch.param, float(a.value)), orbit, branch.param,
                       ContinuationOptions(shooting=shooting))
    sign = np.sign(a.mean_velocity)
    chord = np.asarray(b.X - a.X, dtype=float)
    length = float(np.linalg.norm(chord))
    t = chord / length
    lo, hi, best = 0.0, length, None
    for _ in range(steps):
        s = 0.5 * (lo + hi)
        X, ok, _ = stepper.correct(a.X, a.X + s * t, t)
        if not ok:
            break
        p = params.with_value(branch.param, float(X[-1]))
        g, tau = _margin(model, p, X[:model.dim], float(X[-2]), sign, shooting, n)
        if best is None or abs(g) < abs(best[1]):
            best = (X, g, tau)
        lo, hi = (s, hi) if (g > 0) == (g_a > 0) else (lo, s)
    return best


def reversal_points(model: AbstractModel, params, branch: Branch, shooting: ShootingOptions = CURVE_SHOOTING,
                    n: int = 256, margin=None) -> list[SpecialPoint]:
    """The places between consecutive branch points where the rolling margin (`rolling_margin`)
    changes sign, as `reversal` special points: bracketed by bisection on the branch (a few
    corrections; the chord's interpolation where they fail), the time τ of the minimum from
    the sample nearest zero. `continue_special_point` corrects them onto v = v̇ = 0;
    stable_before / stable_after say whether the two points are stable *and* rolling (a
    reversal between them bounds the region of a rolling mode), rolling_side in which
    direction of the parameter the orbit rolls. `margin`: `rolling_margin`'s result for this
    branch, shooting and n, where the caller has it already."""
    margin, times = margin if margin is not None else rolling_margin(model, params, branch, shooting, n)
    out = []
    for k in range(len(branch.points) - 1):
        g0, g1 = margin[k], margin[k + 1]
        if not (np.isfinite(g0) and np.isfinite(g1)) or (g0 > 0) == (g1 > 0):
            continue
        a, b = branch.points[k], branch.points[k + 1]
        if a.X is None or b.X is None or a.X.shape != b.X.shape:
            continue
        near = a if abs(g0) <= abs(g1) else b
        w = g0 / (g0 - g1)
        X, tau = (1.0 - w) * a.X + w * b.X, float(times[k] if near is a else times[k + 1])
        best = _bisect_reversal(model, params, branch, a, b, g0, shooting, n)
        if best is not None and abs(best[1]) < min(abs(g0), abs(g1)):
            X, _, tau = best
        out.append(SpecialPoint("reversal", float(X[-1]), X[:model.dim], float(X[-2]), near.mean_velocity,
                                near.multipliers, near.max_multiplier, near.amplitude, abs(b.value - a.value), 0.0,
                                X=X, tangent=near.tangent, stable_before=bool(a.stable and g0 > 0),
                                stable_after=bool(b.stable and g1 > 0), time=tau,
                                rolling_side=1 if (b.value > a.value) == (g1 > 0) else -1))
    return out


def special_point_curves(model: AbstractModel, params, branch: Branch, second: str, bounds2, bounds1=None, *,
                         types=CURVE_TYPES, options: CurveOptions = DEFAULT_CURVE_OPTIONS,
                         progress=None, margin=None, keep=None) -> list[SpecialCurve]:
    """One `SpecialCurve` per special point of `branch` of the given types (and per
    period_blowup end) for which `keep(point)` is true (every one without `keep`); a failure
    gives a curve whose stop_reason says why. `progress(curve)` is called after each curve;
    `margin` (the branch's `rolling_margin` at options.shooting, if the caller has it) saves
    sampling the orbits again."""
    params = params.validate()
    if second not in params.field_names() or second == branch.param:
        raise ParameterError("second", second, f"a parameter field other than {branch.param}")
    points = [s for s in branch.special_points if s.type in types]
    if "period_blowup" in types:
        points += blowup_points(branch)
    if "reversal" in types:
        points += reversal_points(model, params, branch, options.shooting, margin=margin)
    if keep is not None:
        points = [sp for sp in points if keep(sp)]
    curves = []
    value2 = float(getattr(params, second))
    for sp in points:
        same = next((i for i, c in enumerate(curves) if c.type == sp.type and c.same_as is None
                     and _passes_through(c, value2, sp)), None)
        if same is not None:
            bounds_stability, stable_label = _stability(branch, sp)
            c = dataclasses.replace(curves[same], origin=sp, bounds_stability=bounds_stability,
                                    stable_label=stable_label, same_as=same,
                                    origin_values={branch.param: float(sp.value), second: value2})
            curves.append(c)
            if progress is not None:
                progress(c)
            continue
        try:
            c = continue_special_point(model, params, branch, sp, second, bounds2, bounds1, options=options)
        except Exception as err:  # noqa: BLE001 — a failed curve is reported, never raised
            bounds_stability, stable_label = _stability(branch, sp)
            c = _failed(sp.type, branch.label, (branch.param, second), sp, f"error: {type(err).__name__}: {err}",
                        bounds_stability, stable_label, branch.winding or 0, value2)
        curves.append(c)
        if progress is not None:
            progress(c)
    return curves


def _passes_through(curve: SpecialCurve, value2: float, point: SpecialPoint) -> bool:
    """Whether `curve` crosses λ2 = value2 at the λ1 and period of `point` (linear
    interpolation between its points: to 2e-3 relative in λ1, 2 % in period)."""
    first, second = curve.params
    l1, l2, T = curve.values[first], curve.values[second] - value2, curve.period
    for i in range(len(l2) - 1):
        if not (np.isfinite(l2[i]) and np.isfinite(l2[i + 1])) or l2[i] * l2[i + 1] > 0 or l2[i] == l2[i + 1]:
            continue
        w = l2[i] / (l2[i] - l2[i + 1])
        x, period = l1[i] + w * (l1[i + 1] - l1[i]), T[i] + w * (T[i + 1] - T[i])
        close_in_value = abs(x - point.value) < 2e-3 * max(1.0, abs(point.value))
        if close_in_value and abs(period - point.period) < 0.02 * point.period:
            return True
    return False


# ---------------------------------------------------------------- re-verification

def relocate(model: AbstractModel, params, curve: SpecialCurve, index: int, *, delta: float = 0.01,
             options: ContinuationOptions | None = None) -> SpecialPoint | None:
    """Re-verify point `index` of `curve`: at its second-parameter value, a
    one-parameter continuation (`continue_orbit`, in the first parameter) from a
    point a step `delta` off the curve's orbit along the branch locates the
    special point of the curve's type; returns the nearest such point (None if
    none is found)."""
    first, second = curve.params
    Z = curve.Z[index]
    kind = curve.type
    if kind in ("period_blowup", "reversal"):
        raise ParameterError("type", kind, "fold, period_doubling or torus")
    n_extra = CURVE_CLASSES[kind].n_extra
    X = np.asarray(Z[:-(n_extra - 1)], dtype=float)  # (u, λ1)
    p2 = params.with_value(second, float(Z[-n_extra + 1])).validate()
    options = options if options is not None else ContinuationOptions(ds=delta, ds_max=2 * delta, max_steps=30)
    sh = options.shooting
    seg = X[:-2].reshape(-1, model.dim)
    orbit = PeriodicOrbit(seg[0], float(X[-2]), curve.winding, seg, True, 0.0, 0, p2)
    stepper = CycleBranch(model, p2.with_value(first, float(X[-1])), orbit, first, options)
    ref, ref_dir = stepper.reference(X)
    J = np.asarray(ext.jacobian(model, sh, first, jnp.asarray(X), stepper.params, stepper.shift, ref, ref_dir))
    t = np.linalg.svd(J)[2][-1]
    X1, ok, _ = stepper.correct(X, X + delta * t, t)
    if not ok:
        return None
    seg1 = X1[:-2].reshape(-1, model.dim)
    start = PeriodicOrbit(seg1[0], float(X1[-2]), curve.winding, seg1, True, 0.0, 0, None)
    p1 = p2.with_value(first, float(X1[-1]))
    width = 5 * delta
    branch = continue_orbit(model, p1, start, first, (float(X[-1]) - width, float(X[-1]) + width), options=options)
    found = [s for s in branch.special_points if s.type == kind]
    return min(found, key=lambda s: abs(s.value - X[-1])) if found else None
