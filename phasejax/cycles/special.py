"""Special points of a branch of periodic orbits: detection and location.

Test functions, evaluated at every branch point, change sign at

- a fold (saddle-node of cycles), where λ turns back: ψ_fold = t_λ, the λ
  component of the branch tangent (a nontrivial multiplier passes +1 there; the
  tangent is the robust detector, since at the fold the trivial and the
  critical multiplier merge into a Jordan block and cannot be told apart);
- a branch point, a real multiplier through +1 while λ does not turn back:
  ψ_BP = det [DF; tᵀ], which stays nonzero through a fold but changes sign
  where the kernel of DF becomes two-dimensional (a pitchfork of cycles: the
  barrel's rolling cycles are symmetric under the rod flip composed with half
  a period, y(t + T/2) = S y(t), and such cycles bifurcate this way). Testing
  Π(μ_i − 1) instead proved unreliable: next to the trivial multiplier a
  second one near 1 makes the trivial one ambiguous;
- a period doubling (flip), a real multiplier through −1:
  ψ_PD = Re Π_i (1 + μ_i) over the nontrivial μ_i (a complex pair contributes
  |1 + μ|² > 0, so only real multipliers can flip its sign);
- a Neimark–Sacker (torus) point, a complex pair through the unit circle:
  ψ_NS = Re Π_{i<j} (μ_i μ_j − 1), which also vanishes at a *neutral saddle*
  (two real multipliers with μ_i μ_j = 1), not a bifurcation; a located zero is
  kept as a torus point only if the pair with μ_i μ_j nearest 1 is a complex
  conjugate pair.

Location: between consecutive points X_k and X_{k+1} = X(Δs) of the branch,
X(s) is the arclength correction from X_k + s t_k, and the zero of ψ(X(s)) on
(0, Δs) is bracketed by the Illinois variant of regula falsi until the bracket
is narrower than `locate_tol` in arclength, or a correction fails. The
reported tolerance is the difference of λ across the final bracket (at a fold
λ is quadratic in s, so it is far below the bracket width). Branch points are
located less well (≈ 1e-4 in λ on the barrel): next to them the corrector's
matrix is singular, and corrections fail or jump onto the crossing branch.
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np


@dataclasses.dataclass
class SpecialPoint:
    type: str  # "fold" | "branch_point" | "period_doubling" | "torus" (| "period_blowup" | "reversal")
    value: float
    state: np.ndarray
    period: float
    mean_velocity: float | None
    multipliers: np.ndarray
    max_multiplier: float
    amplitude: float
    tolerance: float  # |Δλ| across the final bracket
    test_value: float
    # the extended vector X = (u, λ) and the branch tangent there, for two-parameter
    # continuation, and the verdicts of the branch points bracketing it
    X: np.ndarray | None = dataclasses.field(default=None, repr=False)
    tangent: np.ndarray | None = dataclasses.field(default=None, repr=False)
    stable_before: bool | None = None
    stable_after: bool | None = None
    time: float | None = None  # reversal: the time after `state` at which v_b touches zero
    rolling_side: int | None = None  # reversal: the direction of λ (±1) in which the orbit rolls

    def as_dict(self, param: str) -> dict:
        return {"type": self.type, param: self.value, "mean_velocity": self.mean_velocity, "period": self.period,
                "amplitude": self.amplitude,
                "multipliers": [[float(m.real), float(m.imag)] for m in self.multipliers],
                "tolerance": self.tolerance, "state": [float(v) for v in self.state]}


def nontrivial(point) -> np.ndarray:
    return np.delete(point.multipliers, point.trivial)


def psi_fold(point) -> float:
    return float(point.tangent[-1])


def psi_bp(point) -> float:
    return float(point.orientation)


def psi_pd(point) -> float:
    return float(np.real(np.prod(1.0 + nontrivial(point))))


def psi_ns(point) -> float:
    mu = nontrivial(point)
    return float(np.real(np.prod([mu[i] * mu[j] - 1.0 for i, j in itertools.combinations(range(mu.size), 2)])))


TESTS = {"fold": psi_fold, "branch_point": psi_bp, "period_doubling": psi_pd, "torus": psi_ns}


def is_torus(point) -> bool:
    mu = nontrivial(point)
    if mu.size < 2:
        return False
    i, j = min(itertools.combinations(range(mu.size), 2), key=lambda ij: abs(mu[ij[0]] * mu[ij[1]] - 1.0))
    return abs(mu[i].imag) > 1e-8 and abs(mu[i] - np.conj(mu[j])) < 1e-6 * max(1.0, abs(mu[i]))


def _locate(stepper, a, b, t, s_end, test, tol, max_iter=40):
    """Illinois regula falsi for the zero of test(X(s)) on (0, s_end)."""
    s_lo, s_hi = 0.0, s_end
    g_lo, g_hi = test(a), test(b)
    p_lo, p_hi = a, b
    side = 0
    for _ in range(max_iter):
        if s_hi - s_lo < tol or g_hi == g_lo:
            break
        s = (s_lo * g_hi - s_hi * g_lo) / (g_hi - g_lo)
        if not (s_lo < s < s_hi):
            s = 0.5 * (s_lo + s_hi)
        X, ok, _ = stepper.correct(a.X, a.X + s * t, t)
        if not ok:
            break
        p = stepper.point(X, stepper.tangent(X, t))
        g = test(p)
        if np.sign(g) == np.sign(g_lo):
            s_lo, g_lo, p_lo = s, g, p
            if side == -1:
                g_hi *= 0.5
            side = -1
        else:
            s_hi, g_hi, p_hi = s, g, p
            if side == 1:
                g_lo *= 0.5
            side = 1
    best = p_lo if abs(test(p_lo)) <= abs(test(p_hi)) else p_hi
    return best, abs(p_hi.value - p_lo.value)


def detect_between(stepper, a, b, t, ds, opts) -> list[SpecialPoint]:
    """Special points between consecutive branch points a and b (b corrected from
    a + ds t; ds None when b was fixed at a parameter bound)."""
    s_end = ds if ds is not None else float(np.dot(t, b.X - a.X))
    found = []
    changed = {kind: np.sign(test(a)) != np.sign(test(b)) for kind, test in TESTS.items()}
    for kind, test in TESTS.items():
        if not changed[kind] or s_end <= 0:
            continue
        p, tolerance = _locate(stepper, a, b, t, s_end, test, opts.locate_tol)
        if kind == "torus" and not is_torus(p):
            continue  # a neutral saddle: two real multipliers with product 1
        found.append(SpecialPoint(kind, p.value, p.state, p.period, p.mean_velocity, p.multipliers,
                                  p.max_multiplier, p.amplitude, tolerance, test(p), X=p.X, tangent=p.tangent,
                                  stable_before=bool(a.stable), stable_after=bool(b.stable)))
    return found
