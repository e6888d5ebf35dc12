"""The Hopf curve in the (a, ε) plane, by pseudo-arclength continuation.

The Hopf points with both a and ε free form a curve: the solutions of the
defining system G(z) = 0 of `system.py` with z = (y, v, w, ω, a, log ε), 3n + 2
equations in 3n + 3 unknowns. From a point z_k with unit tangent t_k (the null
vector of ∂G/∂z, oriented to continue the previous one) a step of length h in
the parameter plane u = (a, log ε) is

    predictor   z* = z_k + h t_k / |t_k,u|
    corrector   G(z) = 0,   t̂_k,u · (u − u*) = 0      (Newton, optimistix)

The arclength condition is a hyperplane in the plane of the parameters, not in
all of z, so points are spaced evenly along the curve as drawn, and the curve
is followed through points where it turns back (a or ε extremal, where
natural-parameter continuation in either would fail). ε enters as log ε: it
stays positive and the curve is resolved evenly over decades.

The step grows by 1.5 after a success up to `step` and halves after a failed
corrector. Tracing stops where the curve leaves the box `a_range` × `eps_range`
(the last point is put on the box edge: interpolated, then corrected by
Newton with that coordinate held on the edge), when ω → 0 (a
Bogdanov–Takens point, where the defining system degenerates), when the curve
closes on itself, or after `max_points`.

Starting points come from `hopf_points` on a few cuts across the box (ε scanned
at fixed a, and a at fixed ε); each one not already on a traced curve starts a
new component. Components are joined with a row of NaN (matplotlib draws a
break there).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..tracer import Advance, Problem, StepControl, trace
from ._util import as_arrays
from .equilibria import find_equilibrium
from .hopf import hopf_points, scan_values
from .lyapunov import first_lyapunov_coefficient
from .system import correct, critical_eigenvector, plane_system, solve_fixed, system_jacobian


@dataclasses.dataclass(frozen=True)
class HopfCurve:
    """Points (a, ε) of the Hopf curve in order along it, with the crossing
    frequency ω and the first Lyapunov coefficient l1 at each (NaN rows separate
    components). `turning_points` holds the (a, ε) where the curve turns back
    in a or in ε (`turns_in` says which), located as roots of the curve's slope
    (to round-off); `state` holds the equilibrium at each point."""

    a: np.ndarray
    eps: np.ndarray
    omega: np.ndarray
    lyapunov: np.ndarray | None = None
    state: np.ndarray | None = None
    turning_points: np.ndarray | None = None
    turns_in: tuple[str, ...] = ()

    def __len__(self) -> int:
        return int(np.sum(np.isfinite(self.a)))


def _tangent(system, params, z, v_ref, w_ref):
    jac = np.asarray(system_jacobian(system, params, z, v_ref, w_ref))
    t = np.linalg.svd(jac)[2][-1]  # the right singular vector of the smallest singular value: ker ∂G/∂z
    return t / np.linalg.norm(t)


def _inside(u, a_range, log_eps_range):
    return a_range[0] <= u[0] <= a_range[1] and log_eps_range[0] <= u[1] <= log_eps_range[1]


def _on_edge(system, params, z0, z1, v_ref, w_ref, a_range, log_eps_range):
    """The Hopf point where the step z0 → z1 leaves the box: linear interpolation
    onto the edge, then Newton with the edge's coordinate held on the edge."""
    s, k_edge, bound = 1.0, 0, None
    for k, (lo, hi) in enumerate((a_range, log_eps_range)):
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
    parameter plane u = (a, log ε), the corrector's hyperplane in that plane, the critical
    eigenvector's normalisation (v_ref, w_ref) renewed at every point taken, and the box
    edge where the curve leaves it."""

    grow_below = math.inf  # the step grows after every success

    def __init__(self, system, params, v_ref, w_ref, a_range, log_eps_range):
        self.system, self.params = system, params
        self.v_ref, self.w_ref = v_ref, w_ref
        self.a_range, self.log_eps_range = a_range, log_eps_range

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
        if not _inside(z_new[-2:], self.a_range, self.log_eps_range):
            return Advance(_on_edge(self.system, self.params, current, z_new, self.v_ref, self.w_ref, self.a_range,
                                    self.log_eps_range), stop_after="left_box")
        if z_new[3 * self.system.n] < 1e-6:
            return Advance(z_new, stop_after="bogdanov_takens")  # ω → 0
        return Advance(z_new)

    def closes(self, points, z0, z, t, first_tangent, h) -> bool:
        return len(points) > 4 and np.linalg.norm(z[-2:] - z0[-2:]) < 0.5 * h


def _trace(system, params, z0, v_ref, w_ref, direction, a_range, log_eps_range, step, max_points):
    """Points from z0 (excluded) in one direction; True as second value if the curve closed."""
    curve = _HopfCurve(system, params, v_ref, w_ref, a_range, log_eps_range)
    t = direction * _tangent(system, params, z0, v_ref, w_ref)
    control = StepControl(step, 1e-4 * step, step, max_points, max_turn=None)
    points, _, reason = trace(curve, z0, z0, t, control)
    return points[1:], reason == "closed_loop"


def _seeds(model, params, a_range, eps_range, n_cuts):
    """Hopf points on n_cuts interior cuts in each direction across the box."""
    seeds = []
    for a in np.linspace(*a_range, n_cuts + 2)[1:-1]:
        for p in hopf_points(model, params.replace(a=float(a)), "eps", *eps_range, n_scan=101, lyapunov=False):
            seeds.append((float(a), p.value, p.state))
    for eps in scan_values(*eps_range, n_cuts + 2)[1:-1]:
        for p in hopf_points(model, params.replace(eps=float(eps)), "a", *a_range, n_scan=101, lyapunov=False):
            seeds.append((p.value, float(eps), p.state))
    return seeds


def _on_curve(u, points, tol):
    """Whether plane point u lies within tol of the polyline through `points`."""
    if len(points) < 2:
        return False
    p0, p1 = points[:-1], points[1:]
    d = p1 - p0
    s = np.clip(np.einsum("ij,ij->i", u - p0, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-300), 0.0, 1.0)
    return bool(np.min(np.linalg.norm(p0 + s[:, None] * d - u, axis=1)) < tol)


def _turn_brackets(zs):
    """(k, i) for each interior extremum of coordinate k (0: a, 1: log ε) at point i."""
    out = []
    for k in (0, 1):
        d = np.diff(zs[:, -2 + k])
        out += [(k, int(i)) for i in np.flatnonzero(d[:-1] * d[1:] < 0) + 1]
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


def hopf_curve(model, params=None, *, a_range=(0.1, 4.0), eps_range=(0.001, 3.0), step: float = 0.05,
               max_points: int = 2000, n_cuts: int = 6, lyapunov: bool = True) -> HopfCurve:
    """The Hopf curve of the off mode of `model` in the box a_range × eps_range.

    `step` is the largest step along the curve in the plane (a, log ε); the
    other parameters are those of `params` (default: the model's)."""
    params = model.default_params() if params is None else params
    a_range, eps_range = tuple(map(float, a_range)), tuple(map(float, eps_range))
    for name, (lo, hi) in (("a_range", a_range), ("eps_range", eps_range)):
        if not (np.isfinite(lo) and np.isfinite(hi) and 0 < lo < hi):
            from ..models import ParameterError
            raise ParameterError(name, (lo, hi), "two finite numbers 0 < lo < hi")
    params.replace(a=a_range[0], eps=eps_range[0]).validate()
    if plane_system(model).log != (False, True):
        raise ValueError(f"model {model.name!r}: hopf_curve traces the plane (a, log ε), which needs a linear "
                         f"and eps log-scaled (model.log_scaled_params = {model.log_scaled_params!r})")
    log_eps_range = tuple(np.log(eps_range))
    system = plane_system(model)
    P = as_arrays(params)

    components, plane = [], []
    for a, eps, state in _seeds(model, params, a_range, eps_range, n_cuts):
        u = np.array([a, np.log(eps)])
        if any(_on_curve(u, c, 2.0 * step) for c in plane):
            continue
        eq = find_equilibrium(model, params.replace(a=a, eps=eps), state)
        lam, q = critical_eigenvector(eq.jacobian)
        z0 = system.pack(eq.state, q, lam.imag, (a, eps))
        forward, closed = _trace(system, P, z0, q.real, q.imag, 1.0, a_range, log_eps_range, step, max_points)
        backward = [] if closed else _trace(system, P, z0, q.real, q.imag, -1.0, a_range, log_eps_range, step,
                                            max_points)[0]
        zs = np.array(backward[::-1] + [z0] + forward)
        components.append(zs)
        plane.append(zs[:, -2:])

    n = model.dim
    rows, turns, turns_in = [], [], []
    for zs in components:
        if rows:
            rows.append(np.full(zs.shape[1], np.nan))
        rows.extend(zs)
        for k, i in _turn_brackets(zs):
            turns.append(_refine_turn(model, params, zs, k, i, system)[-2:])
            turns_in.append(("a", "eps")[k])
    if not rows:
        return HopfCurve(np.array([]), np.array([]), np.array([]), np.array([]), np.zeros((0, n)), np.zeros((0, 2)))
    Z = np.array(rows)
    a_, eps_ = Z[:, -2], np.exp(Z[:, -1])
    l1 = np.full(len(Z), np.nan)
    if lyapunov:
        for k in np.flatnonzero(np.isfinite(a_)):
            l1[k] = first_lyapunov_coefficient(model, params.replace(a=float(a_[k]), eps=float(eps_[k])), Z[k, :n])
    turning = np.array([[a, np.exp(le)] for a, le in turns]).reshape(-1, 2)
    return HopfCurve(a_, eps_, np.abs(Z[:, 3 * n]), l1, Z[:, :n], turning, tuple(turns_in))
