"""The Hopf curve in a plane of two parameters, by pseudo-arclength continuation.

The Hopf points with two parameters p_1, p_2 free (the barrels': the gain a
and the adaption rate ε) form a curve: the solutions of the defining system
G(z) = 0 of `system.py` with z = (y, v, w, ω, u_1, u_2), 3n + 2 equations in
3n + 3 unknowns, where u_k = log p_k for a parameter on a log axis (positive,
spanning decades: by default those in `model.log_scaled_params`, the barrels'
ε) and u_k = p_k otherwise. From a point z_k with unit tangent t_k (the null
vector of ∂G/∂z, oriented to continue the previous one) a step of length h in
the parameter plane u = (u_1, u_2) is

    predictor   z* = z_k + h t_k / |t_k,u|
    corrector   G(z) = 0,   t̂_k,u · (u − u*) = 0      (Newton, optimistix)

The arclength condition is a hyperplane in the plane of the parameters, not in
all of z, so points are spaced evenly along the curve as drawn, and the curve
is followed through points where it turns back (p_1 or p_2 extremal, where
natural-parameter continuation in either would fail). A parameter on a log
axis stays positive and the curve is resolved evenly over its decades.

The step grows by 1.5 after a success up to `step` and halves after a failed
corrector. Tracing stops where the curve leaves the box of the two `ranges`
(the last point is put on the box edge: interpolated, then corrected by
Newton with that coordinate held on the edge), when ω → 0 (a
Bogdanov–Takens point, where the defining system degenerates), when the curve
closes on itself, or after `max_points`.

Starting points come from `hopf_points` on a few cuts across the box (p_2
scanned at fixed p_1, and p_1 at fixed p_2); each one not already on a traced
curve starts a new component. Components are joined with a row of NaN
(matplotlib draws a break there).
"""

from __future__ import annotations

import dataclasses
import math
from types import MappingProxyType

import numpy as np

from ..errors import ParameterError
from ..tracer import Advance, Problem, StepControl, trace
from ._util import as_arrays
from .equilibria import find_equilibrium
from .hopf import hopf_points, scan_values
from .lyapunov import first_lyapunov_coefficient
from .system import correct, critical_eigenvector, plane_system, solve_fixed, system_jacobian


#: the box `hopf_curve` traces in by default: the barrels' (a, ε) plane of the paper's figures
DEFAULT_RANGES = MappingProxyType({"a": (0.1, 4.0), "eps": (0.001, 3.0)})


@dataclasses.dataclass(frozen=True)
class HopfCurve:
    """Points of the Hopf curve in the plane of the two parameters `params`, in order
    along it: `values` maps each name to its values (a for the barrels' ``curve.a``;
    a parameter's values read as an attribute too, ``curve.a``, ``curve.eps``), with
    the crossing frequency ω and the first Lyapunov coefficient l1 at each (NaN rows
    separate components). `turning_points` holds the (p_1, p_2) where the curve
    turns back in one of them (`turns_in` names which), located as roots of the
    curve's slope (to round-off); `state` holds the equilibrium at each point."""

    params: tuple[str, str]
    values: dict[str, np.ndarray]
    omega: np.ndarray
    lyapunov: np.ndarray | None = None
    state: np.ndarray | None = None
    turning_points: np.ndarray | None = None
    turns_in: tuple[str, ...] = ()

    def __getattr__(self, name: str):
        values = self.__dict__.get("values") or {}  # absent while a copy or an unpickling builds the curve
        if name in values:
            return values[name]
        raise AttributeError(f"{type(self).__name__!r} has no attribute {name!r} (its parameters: "
                             f"{', '.join(values) or 'none'})")

    def __len__(self) -> int:
        return int(np.sum(np.isfinite(self.values[self.params[0]])))


def _tangent(system, params, z, v_ref, w_ref):
    jac = np.asarray(system_jacobian(system, params, z, v_ref, w_ref))
    t = np.linalg.svd(jac)[2][-1]  # the right singular vector of the smallest singular value: ker ∂G/∂z
    return t / np.linalg.norm(t)


def _inside(u, box):
    return all(lo <= x <= hi for x, (lo, hi) in zip(u, box))


def _on_edge(system, params, z0, z1, v_ref, w_ref, box):
    """The Hopf point where the step z0 → z1 leaves the box (in the plane u): linear
    interpolation onto the edge, then Newton with the edge's coordinate held on the edge."""
    s, k_edge, bound = 1.0, 0, None
    for k, (lo, hi) in enumerate(box):
        d = z1[-2 + k] - z0[-2 + k]
        for edge in (lo, hi):
            if d != 0 and (z1[-2 + k] - edge) * (z0[-2 + k] - edge) < 0 and (edge - z0[-2 + k]) / d < s:
                s, k_edge, bound = (edge - z0[-2 + k]) / d, k, edge
    z = z0 + s * (z1 - z0)
    if bound is None:
        return z
    z[-2 + k_edge] = bound
    z_fixed, ok, _ = solve_fixed(system, params, z, v_ref, w_ref, k_edge)
    return np.asarray(z_fixed) if bool(ok) else z


class _HopfCurve(Problem):
    """The Hopf curve as the tracer follows it (`phasejax.tracer`): steps measured in the
    parameter plane u (the barrels': (a, log ε)), the corrector's hyperplane in that plane,
    the critical eigenvector's normalisation (v_ref, w_ref) renewed at every point taken,
    and the box edge where the curve leaves it (`box`: the two ranges in u)."""

    grow_below = math.inf  # the step grows after every success

    def __init__(self, system, params, v_ref, w_ref, box):
        self.system, self.params = system, params
        self.v_ref, self.w_ref = v_ref, w_ref
        self.box = box

    def predict(self, z, t, h):
        norm = np.linalg.norm(t[-2:])
        if norm < 1e-9:
            return None  # the curve is perpendicular to the plane: the parametrisation fails
        return z + h * t / norm

    def hyperplane(self, t):
        return t[-2:] / np.linalg.norm(t[-2:])

    def correct(self, z_from, z_pred, normal):
        z_new, ok, _ = correct(self.system, self.params, z_pred, self.v_ref, self.w_ref, normal)
        return np.asarray(z_new), bool(ok), 0

    def admit(self, z_from, z_new, h):
        n = self.system.n
        if np.linalg.norm(z_new[-2:] - z_from[-2:]) > 2.0 * h or z_new[3 * n] <= 0.0:
            return False
        v, w = z_new[n:2 * n], z_new[2 * n:3 * n]
        q2 = v @ v + w @ w
        self.v_ref, self.w_ref = v / q2, w / q2  # ⟨q_ref, q⟩ = 1 at the new point, for the next step
        return True

    def tangent(self, z, previous):
        t = _tangent(self.system, self.params, z, self.v_ref, self.w_ref)
        return (t if t @ previous >= 0 else -t), None

    def advance(self, current, z_new, t, extra, h, step_tangent, on_bound) -> Advance:
        if not _inside(z_new[-2:], self.box):
            return Advance(_on_edge(self.system, self.params, current, z_new, self.v_ref, self.w_ref, self.box),
                           stop_after="left_box")
        if z_new[3 * self.system.n] < 1e-6:
            return Advance(z_new, stop_after="bogdanov_takens")  # ω → 0
        return Advance(z_new)

    def closes(self, points, z0, z, t, first_tangent, h) -> bool:
        return len(points) > 4 and np.linalg.norm(z[-2:] - z0[-2:]) < 0.5 * h


def _trace(system, params, z0, v_ref, w_ref, direction, box, step, max_points):
    """Points from z0 (excluded) in one direction; True as second value if the curve closed."""
    curve = _HopfCurve(system, params, v_ref, w_ref, box)
    t = direction * _tangent(system, params, z0, v_ref, w_ref)
    control = StepControl(step, 1e-4 * step, step, max_points, max_turn=None)
    points, _, reason = trace(curve, z0, z0, t, control)
    return points[1:], reason == "closed_loop"


def _cut_values(lo, hi, n, log):
    """n values from lo to hi: evenly spaced on a linear axis; on a log axis as a scan
    spaces them (`scan_values`: geometric when the range spans two decades or more)."""
    return scan_values(lo, hi, n) if log else np.linspace(lo, hi, n)


def _seeds(model, params, names, ranges, log, n_cuts):
    """Hopf points ((p_1, p_2), state) on n_cuts interior cuts in each direction across the box:
    p_2 scanned at fixed p_1, then p_1 at fixed p_2."""
    seeds = []
    for k in (0, 1):
        fixed, scanned = names[k], names[1 - k]
        for value in _cut_values(*ranges[k], n_cuts + 2, log[k])[1:-1]:
            for p in hopf_points(model, params.with_value(fixed, float(value)), scanned, *ranges[1 - k],
                                 n_scan=101, lyapunov=False):
                point = (float(value), p.value) if k == 0 else (p.value, float(value))
                seeds.append((point, p.state))
    return seeds


def _on_curve(u, points, tol):
    """Whether plane point u lies within tol of the polyline through `points`."""
    if len(points) < 2:
        return False
    p0, p1 = points[:-1], points[1:]
    d = p1 - p0
    s = np.clip(np.einsum("ij,ij->i", u - p0, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-300), 0.0, 1.0)
    return bool(np.min(np.linalg.norm(p0 + s[:, None] * d - u, axis=1)) < tol)


def _turn_brackets(zs, step):
    """(k, i) for each interior extremum of plane coordinate k (0: u_1, 1: u_2) at point i.

    A coordinate that stays constant along the curve (a line μ = 0) changes its sign
    of increment at round-off: an extremum counts where the coordinate moves by more
    than 1e-9 `step` on either side of it (at a turn it moves by ~ curvature · step²)."""
    out = []
    for k in (0, 1):
        d = np.diff(zs[:, -2 + k])
        moves = np.maximum(np.abs(d[:-1]), np.abs(d[1:])) > 1e-9 * step
        out += [(k, int(i)) for i in np.flatnonzero((d[:-1] * d[1:] < 0) & moves) + 1]
    return out


def _refine_turn(model, params, zs, k, i, system2):
    """The turning point near zs[i] where coordinate k of the plane is extremal.

    There the other coordinate c is a regular parameter of the curve, and the
    turn is the root of g(c) = t_k / t_c, the slope of coordinate k along the
    curve (t the tangent). For fixed c the Hopf point is found by Newton with
    coordinate k free; g is solved by the Illinois variant of regula falsi
    between the neighbours zs[i − 1], zs[i + 1], where it changes sign."""
    n = model.dim
    fixed = 1 - k
    P = as_arrays(params)

    def slope(c, z_guess):
        z0 = np.array(z_guess)
        z0[-2 + fixed] = c
        v, w = z0[n:2 * n], z0[2 * n:3 * n]
        q2 = v @ v + w @ w
        z, ok, _ = solve_fixed(system2, P, z0, v / q2, w / q2, fixed)
        z = np.asarray(z)
        t = _tangent(system2, P, z, v / q2, w / q2)
        return t[-2 + k] / t[-2 + fixed], z, bool(ok)

    lo, hi = zs[i - 1], zs[i + 1]
    g_lo, z_lo, ok_lo = slope(lo[-2 + fixed], lo)
    g_hi, z_hi, ok_hi = slope(hi[-2 + fixed], hi)
    if not (ok_lo and ok_hi) or g_lo * g_hi > 0:
        return zs[i]  # no clean bracket: keep the curve point itself
    c_lo, c_hi, side = z_lo[-2 + fixed], z_hi[-2 + fixed], 0
    z = zs[i]
    for _ in range(40):
        c = (c_lo * g_hi - c_hi * g_lo) / (g_hi - g_lo)
        g, z, ok = slope(c, z)
        if not ok or abs(c_hi - c_lo) < 1e-13 or g == 0.0:
            break
        if g * g_hi > 0:
            c_hi, g_hi = c, g
            if side == 1:
                g_lo *= 0.5
            side = 1
        else:
            c_lo, g_lo = c, g
            if side == -1:
                g_hi *= 0.5
            side = -1
    return z


def _plane(names, log):
    """u from parameter values, and back: log on a log axis."""
    def to_u(values):
        return [np.log(v) if lg else v for v, lg in zip(values, log)]

    def from_u(u):
        return [np.exp(x) if lg else x for x, lg in zip(u, log)]

    return to_u, from_u


def _checked_box(model, params, ranges, log):
    """(names, ranges, log flags) of the plane, each range checked (`ParameterError` naming it)."""
    names = tuple(ranges)
    fields = params.field_names()
    if len(names) != 2 or not set(names) <= set(fields):
        raise ParameterError("ranges", names, f"two parameters of {type(params).__name__} "
                                              f"({', '.join(fields)}), each with its (lo, hi)")
    if log is None:
        logged = tuple(n for n in fields if n in model.log_scaled_params)
    else:
        logged = (log,) if isinstance(log, str) else tuple(log)
    if not set(logged) <= set(fields):
        raise ParameterError("log", logged, f"names of parameters ({', '.join(fields)})")
    flags = tuple(n in logged for n in names)
    out = []
    for name, lg in zip(names, flags):
        value = ranges[name]
        try:
            lo, hi = map(float, value)
        except (TypeError, ValueError):
            raise ParameterError(f"{name}_range", value, "two numbers (lo, hi)") from None
        if not (np.isfinite(lo) and np.isfinite(hi) and (0 < lo if lg else True) and lo < hi):
            raise ParameterError(f"{name}_range", (lo, hi), "two finite numbers " + ("0 < lo < hi (a log axis)"
                                                                                   if lg else "lo < hi"))
        out.append((lo, hi))
    for corner in (0, 1):  # both corners must be valid parameters (e.g. a > 0, ε ≥ 0)
        params.replace(**{name: r[corner] for name, r in zip(names, out)}).validate()
    return names, tuple(out), flags


def hopf_curve(model, params=None, *, ranges=DEFAULT_RANGES, log=None, step: float = 0.05,
               max_points: int = 2000, n_cuts: int = 6, lyapunov: bool = True) -> HopfCurve:
    """The Hopf curve of the reference equilibrium of `model` (`equilibrium_guess`: the
    barrels' off mode) in the box of `ranges`: {name: (lo, hi)} for two parameters, the
    first p_1, the second p_2 (default: the barrels' a in (0.1, 4) and ε in (0.001, 3)).

    `log` names the parameters traced on a log axis (a positive range; the curve is
    resolved evenly over its decades); None: those of the model's `log_scaled_params`
    (the barrels' ε). `step` is the largest step along the curve in the plane u
    (module docstring); the other parameters are those of `params` (default: the
    model's)."""
    params = model.default_params() if params is None else params
    names, box, flags = _checked_box(model, params, ranges, log)
    to_u, from_u = _plane(names, flags)
    u_box = tuple(tuple(np.log(r)) if lg else r for r, lg in zip(box, flags))
    system = plane_system(model, names, flags)
    P = as_arrays(params)

    def at(values):
        return params.replace(**{name: float(v) for name, v in zip(names, values)})

    components, plane = [], []
    for values, state in _seeds(model, params, names, box, flags, n_cuts):
        u = np.array(to_u(values))
        if any(_on_curve(u, c, 2.0 * step) for c in plane):
            continue
        eq = find_equilibrium(model, at(values), state)
        lam, q = critical_eigenvector(eq.jacobian)
        z0 = system.pack(eq.state, q, lam.imag, values)
        forward, closed = _trace(system, P, z0, q.real, q.imag, 1.0, u_box, step, max_points)
        backward = [] if closed else _trace(system, P, z0, q.real, q.imag, -1.0, u_box, step, max_points)[0]
        zs = np.array(backward[::-1] + [z0] + forward)
        components.append(zs)
        plane.append(zs[:, -2:])

    n = model.dim
    rows, turns, turns_in = [], [], []
    for zs in components:
        if rows:
            rows.append(np.full(zs.shape[1], np.nan))
        rows.extend(zs)
        for k, i in _turn_brackets(zs, step):
            turns.append(_refine_turn(model, params, zs, k, i, system)[-2:])
            turns_in.append(names[k])
    if not rows:
        empty = {name: np.array([]) for name in names}
        return HopfCurve(names, empty, np.array([]), np.array([]), np.zeros((0, n)), np.zeros((0, 2)))
    Z = np.array(rows)
    first, second = from_u((Z[:, -2], Z[:, -1]))
    l1 = np.full(len(Z), np.nan)
    if lyapunov:
        for k in np.flatnonzero(np.isfinite(first)):
            l1[k] = first_lyapunov_coefficient(model, at((first[k], second[k])), Z[k, :n])
    turning = np.array([from_u(u) for u in turns]).reshape(-1, 2)
    return HopfCurve(names, {names[0]: first, names[1]: second}, np.abs(Z[:, 3 * n]), l1, Z[:, :n], turning,
                     tuple(turns_in))
