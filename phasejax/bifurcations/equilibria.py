"""Equilibria f(y*; p) = 0 by Newton's method, and their linear stability.

Newton iterates y ← y − J(y)⁻¹ f(y) with the Jacobian J = ∂f/∂y from
`jax.jacfwd` (optimistix does the iteration and the linear solves). An
equilibrium is *stable* when every eigenvalue of J(y*) has a negative real
part (linearised stability; a zero or imaginary eigenvalue is reported as not
stable, since the linearisation cannot decide).

The off mode (docs/model.md, "Model A" and "Modes") is the resting, non-rolling fixpoint:

- model A, `fixed_rod`: x = b = −g sin φ0 / Ω², v = 0 (y = σ(0) = ½, so the
  target is x_t = 0 and the spring balances gravity);
- the barrel, `barrel1` / `barrel2`: rod 1 vertical (φ = π/2), at rest, each ball
  where its spring balances gravity along its rod, x_k = b_k = −g sin θ_k / Ω²
  (ball 1 just below the axis). The torque m g x_k cos θ_k vanishes because
  cos θ_1 = 0 and, for a perpendicular rod 2, x_2 = 0. The guess is polished by
  Newton, so the result is an equilibrium of the model as implemented.
  (For two perpendicular rods the balanced balls' centre of mass sits below the
  axis whatever φ is: the off mode is then a circle of equilibria, with one zero
  eigenvalue.)
"""

from __future__ import annotations

import dataclasses

import phasejax._jaxconfig  # noqa: F401  (float64 and the compilation cache, before jax is used)
import jax
import jax.numpy as jnp
import numpy as np

from .._exported import filter_jit
from ._util import as_arrays, field, jacobian


@dataclasses.dataclass(frozen=True)
class Equilibrium:
    """An equilibrium and its linearisation.

    `eigenvalues` are sorted by decreasing real part; `residual` is max |f(state)|;
    `converged` says whether Newton met its tolerance."""

    state: np.ndarray
    eigenvalues: np.ndarray
    stable: bool
    residual: float
    converged: bool
    jacobian: np.ndarray | None = None

    @property
    def leading(self) -> complex:
        """The eigenvalue with the largest real part."""
        return complex(self.eigenvalues[0])


def _newton_equilibrium(model, params, guess, rtol, atol):
    """Newton from `guess`, then the residual and Jacobian there, in one compiled call."""
    import optimistix as optx  # only to trace: a process that finds the export skips the import (_exported)

    f = field(model, params)
    start = jnp.max(jnp.abs(f(guess)))
    fn = lambda y, p: model.vector_field(0.0, y, p)
    sol = optx.root_find(fn, optx.Newton(rtol=rtol, atol=atol), guess, args=params, max_steps=64, throw=False)
    # A guess that already is an equilibrium is kept: a Newton step would only
    # add noise, or worse, fail where J is singular (a line or circle of equilibria).
    done = start <= atol
    y = jnp.where(done, guess, sol.value)
    ok = done | ((sol.result == optx.RESULTS.successful) & jnp.all(jnp.isfinite(sol.value)))
    return y, ok, jnp.max(jnp.abs(f(y))), jax.jacfwd(f)(y)


_solve = filter_jit(_newton_equilibrium)


@filter_jit
def _solve_batch(model, params, guesses, rtol, atol):
    return jax.vmap(lambda p, y: _newton_equilibrium(model, p, y, rtol, atol))(params, guesses)


def find_equilibria(model, params, guesses, *, rtol: float = 1e-12, atol: float = 1e-12,
                    batch: int = 16) -> list[Equilibrium]:
    """`find_equilibrium` for many guesses (n, dim) at once, `params` leaves of
    shape (n,) (one parameter point each): one compiled, vmapped Newton solve
    per `batch` guesses (padded), without the least-squares fallback."""
    guesses = np.asarray(guesses, dtype=float).reshape(-1, model.dim)
    n = len(guesses)
    params = params.broadcast((n,))
    out = []
    for start in range(0, n, batch):
        idx = np.arange(start, min(start + batch, n))
        take = np.concatenate([idx, np.repeat(idx[-1:], batch - len(idx))])
        p = as_arrays(params.take(take))
        y, ok, residual, jac = (np.asarray(v) for v in _solve_batch(model, p, jnp.asarray(guesses[take]), rtol, atol))
        for row in range(len(idx)):
            if not np.all(np.isfinite(jac[row])):
                out.append(Equilibrium(y[row], np.full(model.dim, np.nan + 0j), False, float(residual[row]), False,
                                       jac[row]))
            else:
                out.append(_verdict(y[row], jac[row], float(residual[row]), bool(ok[row])))
    return out


def sorted_eigenvalues(matrix) -> np.ndarray:
    lam = np.linalg.eigvals(np.asarray(matrix))
    return lam[np.lexsort((-lam.imag, -lam.real))]


@filter_jit
def _solve_least_squares(model, params, guess, rtol, atol):
    """Levenberg–Marquardt on |f|², for when Newton fails."""
    import optimistix as optx

    f = field(model, params)
    fn = lambda y, p: model.vector_field(0.0, y, p)
    sol = optx.least_squares(fn, optx.LevenbergMarquardt(rtol=rtol, atol=atol), guess, args=params,
                             max_steps=256, throw=False)
    y = sol.value
    residual = jnp.max(jnp.abs(f(y)))
    ok = jnp.all(jnp.isfinite(y)) & (residual < 1e3 * atol)
    return y, ok, residual, jax.jacfwd(f)(y)


def _verdict(y, jac, residual, converged) -> Equilibrium:
    lam = sorted_eigenvalues(jac)
    # "stable" needs a margin above round-off: an eigenvalue at 0 (e.g. ε = 0,
    # a line of equilibria) must not pass as stable by its sign alone.
    margin = 1e-10 * max(1.0, float(np.max(np.abs(lam))))
    return Equilibrium(y, lam, bool(np.all(lam.real < -margin)), residual, converged, jac)


def characterise(model, params, state) -> Equilibrium:
    """Eigenvalues and stability verdict at a given state (no Newton)."""
    params = as_arrays(params)
    y = jnp.asarray(state, dtype=float)
    residual = float(jnp.max(jnp.abs(field(model, params)(y))))
    return _verdict(np.asarray(y), np.asarray(jacobian(model, params, y)), residual, True)


def find_equilibrium(model, params, guess, *, rtol: float = 1e-12, atol: float = 1e-12) -> Equilibrium:
    """Newton's method for f(y; params) = 0 from `guess` (shape (dim,)).

    `converged` is False when Newton stopped without meeting its tolerance (the
    state is then the last iterate, and `residual` tells how far off it is)."""
    guess = jnp.asarray(guess, dtype=float)
    if guess.shape != (model.dim,):
        raise ValueError(f"guess has shape {guess.shape}; {model.name} needs ({model.dim},)")
    params = as_arrays(params)
    y, ok, residual, jac = _solve(model, params, guess, rtol, atol)
    if not bool(ok):
        # Newton fails where J is singular (e.g. a circle of equilibria); a damped
        # least-squares method still finds a root there.
        y, ok, residual, jac = _solve_least_squares(model, params, guess, rtol, atol)
    y, jac = np.asarray(y), np.asarray(jac)
    if not np.all(np.isfinite(jac)):
        nan = np.full(model.dim, np.nan + 0j)
        return Equilibrium(y, nan, False, float(residual), False, jac)
    return _verdict(y, jac, float(residual), bool(ok))


def off_mode(model, params) -> Equilibrium:
    """The model's reference equilibrium (the off mode of `fixed_rod` and the barrels), by
    Newton from `model.equilibrium_guess(params)`, with its eigenvalues and stability."""
    return find_equilibrium(model, params, model.equilibrium_guess(params))
