"""The minimally augmented systems of the codimension-two curves, one class per curve type.

With u = (y_0, …, y_{m−1}, T) the shooting unknowns and F(u, λ1, λ2) = 0 the
shooting equations (matching and phase condition), each curve type is a
`CurveType`: its unknowns Z, its residual H(Z) (H: R^{N+1} → R^N), the matrix
whose singularity it follows and its bordering vectors, which other test
functions it watches along the way, what stops it, and its starting Z from a
special point of a branch (docs/cycles.md, section 5):

- `Fold`:            Z = (u, λ1, λ2),    H = (F, g),  [F_u b; cᵀ 0][v; g] = [0; 1];
- `PeriodDoubling`:  Z = (u, λ1, λ2),    H = (F, g),  the same on the cyclic block
                     matrix of the segment Jacobians closed by +I (M + I for one segment);
- `Torus`:           Z = (u, λ1, λ2, κ), H = (F, g_i, g_j),  [A B; Cᵀ 0][V; G] = [0; I₂],
                     A = M² − 2κM + I, κ = cos θ of the critical pair e^{±iθ};
- `PeriodBlowup`:    Z = (y_0 … y_{m−1}, λ1, λ2), T fixed, H = F;
- `Reversal`:        Z = (u, λ1, λ2, τ), H = (F, v(y(τ)), v̇(y(τ))): the orbit's velocity
                     touches zero at the time τ.

The instances are hashable and carry no data: they are static arguments of the
compiled functions (`jacobian`, `info`, `correct`), whose traces are exported
and cached by their repr (`_exported.filter_jit`).
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any, ClassVar, NamedTuple

import phasejax._jaxconfig  # noqa: F401  (float64 and the compilation cache, before jax is used)
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx
from jax.custom_derivatives import SymbolicZero

from .._exported import filter_jit
from ..flow import flow_map
from .floquet import monodromy_from_jacobian
from .shooting import return_residual

#: a corrector iterate Z with |Z_i − Z_pred,i| > TRUST_RADIUS · (1 + |Z_pred,i|) for some i is
#: diverging: it is not integrated (`_within_trust`)
TRUST_RADIUS = 1.0


class CurveArgs(NamedTuple):
    """The data a curve's compiled functions take besides Z (a pytree: traced, not static)."""

    params: Any  # the parameters, with the two continued fields overwritten from Z
    shift: Any  # the angle shift of the orbit's winding
    ref: Any  # the phase condition's reference state and direction
    ref_direction: Any
    B: Any  # the bordering vectors (k columns; 1 × 1 zeros where the type has none)
    C: Any
    pick: Any  # the two entries of G the torus system keeps
    T_fixed: Any  # the period held fixed (period blowup)


def _shooting(model, opts, fields, u, lam, args: CurveArgs):
    p = args.params.with_value(fields[0], lam[0]).with_value(fields[1], lam[1])
    return return_residual(model, opts, u, p, args.shift, args.ref, args.ref_direction)


def _bordered(A, B, C):
    """Solve [A B; Cᵀ 0][V; G] = [0; I] (B, C: k columns); returns V, G and the
    transposed system's W."""
    k = B.shape[1]
    K = jnp.block([[A, B], [C.T, jnp.zeros((k, k))]])
    rhs = jnp.concatenate([jnp.zeros((A.shape[0], k)), jnp.eye(k)])
    sol = jnp.linalg.solve(K, rhs)
    solT = jnp.linalg.solve(K.T, rhs)
    return sol[:-k], sol[-k:], solT[:-k]


@dataclasses.dataclass(frozen=True)
class CurveType:
    """What one type of curve is. Defaults: Z = (u, λ1, λ2), no borders, no stop of its own."""

    name: ClassVar[str]
    #: a scalar unknown after (λ1, λ2): κ (torus) or τ (reversal)
    trailing: ClassVar[bool] = False
    #: the period is held at the branch end's (period blowup): T is not an unknown
    fixed_period: ClassVar[bool] = False
    #: columns of the bordering vectors B and C (0: the curve has none)
    borders: ClassVar[int] = 0
    #: whether the other types' test functions are watched along the curve
    watches: ClassVar[bool] = True

    @property
    def n_extra(self) -> int:
        """Unknowns of Z beyond y_0 … y_{m−1} and T (beyond the states for a fixed period)."""
        return 1 if self.fixed_period else (3 if self.trailing else 2)

    def split(self, Z, T_fixed):
        """u, (λ1, λ2) and the trailing unknown (or None) of Z."""
        if self.fixed_period:
            return jnp.concatenate([Z[:-2], T_fixed[None]]), Z[-2:], None
        if self.trailing:
            return Z[:-3], Z[-3:-1], Z[-1]
        return Z[:-2], Z[-2:], None

    def lam_slice(self, Z):
        return Z[-3:-1] if self.trailing else Z[-2:]

    def lam_indices(self, size: int) -> tuple[int, int]:
        return (size - 3, size - 2) if self.trailing else (size - 2, size - 1)

    def segments(self, Z_size: int, dim: int) -> int:
        """m, the shooting segments of a Z of this size."""
        return ((Z_size - 2) if self.fixed_period else (Z_size - self.n_extra - 1)) // dim

    def matrix(self, Fu, M, kappa, m: int, d: int):
        """A, the matrix whose singularity the curve follows (F_u where there is none)."""
        return Fu

    def matrix_size(self, Z_size: int, d: int) -> int:
        return Z_size - self.n_extra + (1 if self.fixed_period else 0)

    def residual(self, model, opts, fields, Z, args):
        """H(Z)."""
        u, lam, _ = self.split(Z, args.T_fixed)
        return _shooting(model, opts, fields, u, lam, args)

    def skips(self, test: str) -> bool:
        """Whether the test function `test` changing sign along the curve is not reported."""
        return not self.watches or test == self.name

    def stop(self, Z) -> str | None:
        """A stop reason of this type at the point Z, or None."""
        return None

    def new_borders(self, V, W):
        """(B, C) from the bordered solutions v (of the system) and w (of its transpose) at a point."""
        return jnp.asarray(np.asarray(W) / np.linalg.norm(W)), jnp.asarray(np.asarray(V) / np.linalg.norm(V))

    def test_value(self, G, pick):
        return G[0]

    def start(self, X: np.ndarray, point, value2: float) -> np.ndarray:
        """Z at the origin from the special point's X = (u, λ1)."""
        return np.concatenate([X, [value2]])


class _ScalarBorder(CurveType):
    borders = 1

    def residual(self, model, opts, fields, Z, args):
        return _H_scalar_border(self, model, opts, fields, Z, args)


@dataclasses.dataclass(frozen=True)
class Fold(_ScalarBorder):
    name = "fold"

    def skips(self, test):
        return test in ("fold", "fold_or_branch_point")  # det F_u vanishes on the fold curve itself


@dataclasses.dataclass(frozen=True)
class PeriodDoubling(_ScalarBorder):
    name = "period_doubling"

    def matrix(self, Fu, M, kappa, m, d):
        return Fu[:m * d, :m * d].at[(m - 1) * d:, :d].add(2.0 * jnp.eye(d))  # closure −I → +I

    def matrix_size(self, Z_size, d):
        return super().matrix_size(Z_size, d) - 1  # A omits the T column


@dataclasses.dataclass(frozen=True)
class Torus(CurveType):
    name = "torus"
    trailing = True
    borders = 2

    def matrix(self, Fu, M, kappa, m, d):
        return M @ M - 2.0 * kappa * M + jnp.eye(d)

    def matrix_size(self, Z_size, d):
        return d

    def residual(self, model, opts, fields, Z, args):
        return _H_bordered(self, model, opts, fields, Z, args)

    def test_value(self, G, pick):
        return G.ravel()[pick]

    def new_borders(self, V, W):
        return jnp.asarray(np.linalg.qr(np.asarray(W))[0]), jnp.asarray(np.linalg.qr(np.asarray(V))[0])

    def stop(self, Z):
        return "strong_resonance" if abs(float(Z[-1])) >= 1.0 else None

    def start(self, X, point, value2):
        mu = np.delete(point.multipliers, trivial_index(point.multipliers))
        pair = [z for z in mu if z.imag > 0]
        z = min(pair, key=lambda z: abs(abs(z) - 1.0)) if pair else mu[np.argmin(np.abs(np.abs(mu) - 1.0))]
        return np.append(super().start(X, point, value2), float(np.real(z) / abs(z)))


@dataclasses.dataclass(frozen=True)
class PeriodBlowup(CurveType):
    name = "period_blowup"
    fixed_period = True
    watches = False

    def start(self, X, point, value2):
        return np.concatenate([X[:-2], [X[-1], value2]])


@dataclasses.dataclass(frozen=True)
class Reversal(CurveType):
    name = "reversal"
    trailing = True
    watches = False

    def residual(self, model, opts, fields, Z, args):
        return jnp.concatenate([super().residual(model, opts, fields, Z, args),
                                _velocity_at(self, model, opts, fields, Z, args)])

    def start(self, X, point, value2):
        return np.append(super().start(X, point, value2), float(point.time))


#: the curve types by name; a branch point has a name but no curve (not supported)
CURVE_CLASSES = {cls.name: cls() for cls in (Fold, PeriodDoubling, Torus, PeriodBlowup, Reversal)}


def trivial_index(mu) -> int:
    return int(np.argmin(np.abs(np.asarray(mu) - 1.0)))


def _matrices(kind: CurveType, model, opts, fields, Z, args):
    """F, F_u, the monodromy M, and the matrix A whose singularity the test detects."""
    u, lam, kappa = kind.split(Z, args.T_fixed)
    F = _shooting(model, opts, fields, u, lam, args)
    Fu = jax.jacfwd(lambda u: _shooting(model, opts, fields, u, lam, args))(u)
    d = model.dim
    m = (u.shape[0] - 1) // d
    M = monodromy_from_jacobian(Fu, d)
    return F, Fu, M, kind.matrix(Fu, M, kappa, m, d)


def _velocity_at(kind: CurveType, model, opts, fields, Z, args):
    """v and v̇ at the time τ of a reversal vector Z, from the orbit's first segment start."""
    u, lam, tau = kind.split(Z, args.T_fixed)
    p = args.params.with_value(fields[0], lam[0]).with_value(fields[1], lam[1])
    y = flow_map(model, p, u[:model.dim], tau, **opts.flow)
    v, dv = jax.jvp(lambda y: model.velocity(y, p), (y,), (model.vector_field(0.0, y, p),))
    return jnp.stack([v, dv])


def _H_bordered(kind: CurveType, model, opts, fields, Z, args):
    """(F, g) with g from the bordered system; differentiated by forward mode through it."""
    F, _, _, A = _matrices(kind, model, opts, fields, Z, args)
    _, G, _ = _bordered(A, args.B, args.C)
    return jnp.concatenate([F, kind.test_value(G, args.pick)])


@functools.partial(jax.custom_jvp, nondiff_argnums=(0, 1, 2, 3))
def _H_scalar_border(kind, model, opts, fields, Z, args):
    """`_H_bordered` for a scalar test function g (fold, period doubling), with its derivative
    from the bordered system's identity instead of forward mode through the linear solve.

    Differentiating [A B; Cᵀ 0][v; g] = [0; 1] along dZ and multiplying by the solution
    [w; h] of the transposed system (Aᵀw + Ch = 0, Bᵀw = 1) gives

        dg = −wᵀ (dA) v,

    and (dA) v is one second-order directional derivative of the shooting map F (of
    F_u v along dZ, v fixed). So a column of the Jacobian costs one such derivative
    instead of dim·m + 1 of them (the whole F_u differentiated), the same numbers to
    round-off: both are exact derivatives of the computed F."""
    return _H_bordered(kind, model, opts, fields, Z, args)


def _H_scalar_border_jvp(kind, model, opts, fields, primals, tangents):
    Z, args = primals
    dZ, dargs = tangents
    if any(not isinstance(t, SymbolicZero) for t in jax.tree_util.tree_leaves(dargs)):
        raise NotImplementedError("the fold / period-doubling system is differentiated in Z only")
    if isinstance(dZ, SymbolicZero):
        dZ = jnp.zeros_like(Z)
    F, _, _, A = _matrices(kind, model, opts, fields, Z, args)
    V, G, W = _bordered(A, args.B, args.C)
    v, w = V[:, 0], W[:, 0]
    direction = v if v.size == Z.size - kind.n_extra else jnp.concatenate([v, jnp.zeros(1)])  # A may omit T

    def F_and_Fu_v(Z):
        u, lam, _ = kind.split(Z, args.T_fixed)
        return jax.jvp(lambda u: _shooting(model, opts, fields, u, lam, args), (u,), (direction,))

    _, (dF, dFu_v) = jax.jvp(F_and_Fu_v, (Z,), (dZ,))
    dg = -jnp.dot(w, dFu_v[:v.size])  # the closure's +I of period doubling is constant
    return jnp.concatenate([F, G[0]]), jnp.concatenate([dF, dg[None]])


_H_scalar_border.defjvp(_H_scalar_border_jvp, symbolic_zeros=True)


@filter_jit
def jacobian(kind: CurveType, model, opts, fields, Z, args):
    return jax.jacfwd(lambda Z: kind.residual(model, opts, fields, Z, args))(Z)


def _info(kind: CurveType, model, opts, fields, Z, args):
    if not kind.borders:  # a type without borders: the fold system's matrices give M and det F_u
        u, lam, _ = kind.split(Z, args.T_fixed)
        kind, Z = CURVE_CLASSES["fold"], jnp.concatenate([u, lam])
        args = args._replace(B=jnp.zeros((u.size, 1)), C=jnp.zeros((u.size, 1)))
    F, Fu, M, A = _matrices(kind, model, opts, fields, Z, args)
    V, G, W = _bordered(A, args.B, args.C)
    return M, jnp.linalg.det(Fu), V, G, W, A


@filter_jit
def info(kind: CurveType, model, opts, fields, Z, args):
    """At a point: the monodromy M, det F_u, V, G and W of the bordered system, and A."""
    return _info(kind, model, opts, fields, Z, args)


def _within_trust(H, Z, Z_pred):
    """H(Z), or a constant residual of 1e10 without evaluating H where Z is outside the trust
    region around Z_pred (|Z_i − Z_pred,i| > TRUST_RADIUS · (1 + |Z_pred,i|) for some i, or Z
    not finite). Such an iterate belongs to a diverging correction, which fails either way,
    and integrating the flow there can cost seconds (periods and parameters of 1e40 take the
    adaptive solver to its step limit); one such correction was a third of a curve's time."""
    far = ~jnp.all(jnp.abs(Z - Z_pred) <= TRUST_RADIUS * (1.0 + jnp.abs(Z_pred)))
    return jax.lax.cond(far, lambda Z: jnp.full(Z.size - 1, 1e10, dtype=Z.dtype), H, Z)


def _corrector_system(kind: CurveType, model, opts, fields, Z_pred, tangent, args):
    """Z ↦ [H(Z); ⟨tangent, Z − Z_pred⟩], H not integrated outside the trust region."""
    def fn(Z):
        H = _within_trust(lambda Z: kind.residual(model, opts, fields, Z, args), Z, Z_pred)
        return jnp.concatenate([H, jnp.dot(tangent, Z - Z_pred)[None]])

    return fn


def _converged(Z, step, f, tol):
    """The Cauchy test of a Newton-type iteration: the last step within tol·(1 + |Z|) and the
    residual before it within tol, entry by entry (max-norm), as optimistix tests it."""
    return (jnp.max(jnp.abs(step) / (tol + tol * jnp.abs(Z))) < 1.0) & (jnp.max(jnp.abs(f)) < tol)


@filter_jit
def chord(kind: CurveType, model, opts, fields, Z_pred, tangent, J, args):
    """Chord iterations on [H(Z); ⟨tangent, Z − Z_pred⟩] = 0 from Z_pred, with the one matrix
    [J; tangentᵀ] (J = DH(Z_pred), from `jacobian`) factorised once: (Z, converged, the residual
    before the last step, iterations), at most 3 · max_newton of them.

    The Jacobian is a separate compiled call, not part of this loop, so that the tracer's
    corrector and its tangent (`jacobian` at the corrected point) share one compiled
    second-derivative program; a chord iteration costs one evaluation of H."""
    fn = _corrector_system(kind, model, opts, fields, Z_pred, tangent, args)
    lu = jax.scipy.linalg.lu_factor(jnp.concatenate([J, tangent[None]]))
    tol = opts.newton_tol

    def unfinished(carry):
        Z, step, f, n = carry
        return ~_converged(Z, step, f, tol) & (n < 3 * opts.max_newton)

    def iteration(carry):
        Z, _, _, n = carry
        f = fn(Z)
        step = jax.scipy.linalg.lu_solve(lu, f)
        return Z - step, step, f, n + 1

    far = jnp.full_like(Z_pred, jnp.inf)
    Z, step, f, n = jax.lax.while_loop(unfinished, iteration, (Z_pred, far, far, jnp.int32(0)))
    ok = _converged(Z, step, f, tol) & jnp.all(jnp.isfinite(Z))
    return Z, ok, jnp.max(jnp.abs(f)), n


@filter_jit
def correct(kind: CurveType, model, opts, fields, Z_pred, tangent, args):
    """Newton iterations on [H(Z); ⟨tangent, Z − Z_pred⟩] from Z_pred, a Jacobian at each:
    (Z, converged, the residual before the last step, iterations)."""
    fn = _corrector_system(kind, model, opts, fields, Z_pred, tangent, args)
    solver = optx.Newton(rtol=opts.newton_tol, atol=opts.newton_tol)
    sol = optx.root_find(lambda Z, _: fn(Z), solver, Z_pred, None, max_steps=opts.max_newton, throw=False)
    # the residual the termination test saw, at the iterate before the last step: evaluating
    # fn once more at the result would cost a tenth of the correction, and no caller needs it
    residual = jnp.max(jnp.abs(sol.state.f))
    ok = (sol.result == optx.RESULTS.successful) & jnp.all(jnp.isfinite(sol.value))
    return sol.value, ok, residual, sol.stats["num_steps"]
