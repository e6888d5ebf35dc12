"""Hopf points along a line in parameter space.

One parameter p (any field, e.g. ε at fixed a, or a at fixed ε) is scanned over
[lo, hi] while the equilibrium is followed by Newton from one scan value to
the next. At each value the test function

    ψ(p) = Re Π_{i<j} (λ_i + λ_j)

of the eigenvalues of J is evaluated. It is real (conjugate pairs give real
factors), continuous in p, and vanishes exactly where two eigenvalues sum to
zero: at a Hopf point (λ = ±iω) or at a neutral saddle (λ = ±μ real). It is
det(2 J ⊙ I), the determinant of the bialternate product, computed from the
eigenvalues; for n = 3 it equals c0 − c1 c2 of the characteristic polynomial
λ³ + c2 λ² + c1 λ + c0 — the Routh–Hurwitz quantity.

Each sign change of ψ between neighbouring scan values is narrowed by
bisection, then refined by Newton on the Hopf defining system (`system.py`),
which converges quadratically to round-off (|Δp| ≲ 1e-12). Neutral saddles
(a real pair ±μ) are discarded. Two crossings closer together than the scan
spacing cancel in ψ and would be missed: raise `n_scan` if in doubt.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..models import ParameterError
from ._util import as_arrays
from .equilibria import find_equilibrium
from .lyapunov import first_lyapunov_coefficient
from .system import HopfSystem, critical_eigenvector, critical_pair, plane_system, solve_fixed, solve_point

#: the plane whose compiled corrector a cut shares with `hopf_curve`'s default box (the
#: barrels' (a, ε)); a cut in any other parameter gets a one-parameter system of its own
PLANE = ("a", "eps")


@dataclasses.dataclass(frozen=True)
class HopfPoint:
    """A Hopf point: the equilibrium `state` at `param` = `value` has eigenvalues
    ±i `omega`; `lyapunov` is its first Lyapunov coefficient (< 0 supercritical)."""

    param: str
    value: float
    omega: float
    lyapunov: float
    state: np.ndarray
    params: object

    @property
    def period(self) -> float:
        """2π/ω, the period of the cycle born at the point."""
        return 2.0 * math.pi / self.omega

    @property
    def kind(self) -> str:
        return "supercritical" if self.lyapunov < 0 else "subcritical"


#: the most scan points along a line: the scan holds one equilibrium and spectrum per point
MAX_SCAN = 100_000

def hopf_test_function(eigenvalues) -> float:
    """ψ = Re Π_{i<j} (λ_i + λ_j) (see the module docstring)."""
    lam = np.asarray(eigenvalues)
    i, j = np.triu_indices(len(lam), k=1)
    return float(np.real(np.prod(lam[i] + lam[j])))


def scan_values(lo: float, hi: float, n: int) -> np.ndarray:
    """n values from lo to hi: geometric when lo > 0 and hi/lo ≥ 100 (a scan over
    decades, e.g. ε from 0.001 to 3), evenly spaced otherwise."""
    if lo > 0 and hi / lo >= 100:
        return np.geomspace(lo, hi, n)
    return np.linspace(lo, hi, n)


def _check_line(params, param, lo, hi, n_scan):
    if param not in params.field_names():
        raise ParameterError("param", param, f"one of {', '.join(params.field_names())}")
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ParameterError(f"{param}_range", (lo, hi), "two finite numbers lo < hi")
    if not 2 <= n_scan <= MAX_SCAN:
        raise ParameterError("n_scan", n_scan, f"between 2 and {MAX_SCAN} (a scan of 10^5 points resolves "
                                               "Hopf points 1e-5 of the range apart)")
    # both ends must be valid parameters (e.g. a > 0, ε ≥ 0)
    params.with_value(param, lo).validate()
    params.with_value(param, hi).validate()


def _hopf_at(model, params, param, lo, hi, y_lo, psi_lo, lyapunov):
    """Refine one sign change of ψ in [lo, hi]; None for a neutral saddle or a failure."""
    at = lambda v: params.with_value(param, float(v))
    y = y_lo
    # bisection on the sign of ψ, down to a bracket Newton cannot miss
    while hi - lo > 1e-6 * max(1.0, abs(lo)):
        mid = 0.5 * (lo + hi)
        eq = find_equilibrium(model, at(mid), y)
        if not eq.converged:
            return None
        psi = hopf_test_function(eq.eigenvalues)
        if np.sign(psi) == np.sign(psi_lo):
            lo, y, psi_lo = mid, eq.state, psi
        else:
            hi = mid
    mid = 0.5 * (lo + hi)
    eq = find_equilibrium(model, at(mid), y)
    i, j = critical_pair(eq.eigenvalues)
    lam_i, lam_j = eq.eigenvalues[i], eq.eigenvalues[j]
    scale = max(1.0, float(np.max(np.abs(eq.eigenvalues))))
    if abs(lam_i.imag) < 1e-9 * scale or abs(lam_i - np.conj(lam_j)) > 1e-6 * scale:
        return None  # ±μ real: a neutral saddle, not a Hopf point
    lam, q = critical_eigenvector(eq.jacobian)
    z, ok, value = _newton_on_line(model, params, param, eq.state, q, lam.imag, mid)
    if not ok or not (lo - 1e-6 <= value <= hi + 1e-6):
        return None
    state, omega = z[:model.dim], float(z[3 * model.dim])
    point_params = at(value)
    l1 = first_lyapunov_coefficient(model, point_params, state) if lyapunov else math.nan
    return HopfPoint(param, float(value), abs(omega), l1, state, point_params)


def _newton_on_line(model, params, param, state, q, omega, value):
    """Newton on the Hopf defining system with `param` free, from an estimate:
    (z, converged, the value of `param` at z).

    For a parameter of `PLANE` (of a model that has both) this is the plane system
    of the curve with the other coordinate held fixed, so that one compiled corrector
    serves cuts, curves and turning points; any other parameter gets a system of its own."""
    if param in PLANE and set(PLANE) <= set(params.field_names()):
        system = plane_system(model, PLANE)
        values = (value, float(params.eps)) if param == "a" else (float(params.a), value)
        z0 = system.pack(state, q, omega, values)
        z, ok, _ = solve_fixed(system, as_arrays(params), z0, np.real(q), np.imag(q), PLANE.index(param) ^ 1)
    else:
        system = HopfSystem(model, (param,), (param in model.log_scaled_params,))
        z, ok, _ = solve_point(system, as_arrays(params), system.pack(state, q, omega, (value,)),
                               np.real(q), np.imag(q))
    z = np.asarray(z)
    return z, bool(ok), system.values(z)[system.free.index(param)]


def hopf_points(model, params, param: str, lo: float, hi: float, *, n_scan: int = 201,
                guess=None, lyapunov: bool = True) -> list[HopfPoint]:
    """Every Hopf point of the equilibrium branch through `guess` (default: the
    off mode) with `param` in [lo, hi], the other parameters as in `params`.

    Sorted by value. Each is located to round-off by Newton on the defining
    system (|error| well below 1e-8), with its frequency ω and first Lyapunov
    coefficient (NaN if `lyapunov` is False)."""
    _check_line(params, param, float(lo), float(hi), n_scan)
    values = scan_values(float(lo), float(hi), n_scan)
    at = lambda v: params.with_value(param, float(v))
    y = np.asarray(model.equilibrium_guess(at(values[0])) if guess is None else guess, dtype=float)
    psi, states = [], []
    for v in values:
        eq = find_equilibrium(model, at(v), y)
        if eq.converged:
            y = eq.state
            psi.append(hopf_test_function(eq.eigenvalues))
        else:
            psi.append(np.nan)  # lost the branch here; the scan goes on from the last good state
        states.append(y)
    points = []
    for k in range(len(values) - 1):
        a, b = psi[k], psi[k + 1]
        if np.isfinite(a) and np.isfinite(b) and a != 0.0 and a * b <= 0.0:
            point = _hopf_at(model, params, param, values[k], values[k + 1], states[k], a, lyapunov)
            if point is not None:
                points.append(point)
    return sorted(points, key=lambda p: p.value)
