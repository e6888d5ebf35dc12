"""The extended shooting system of a branch: unknowns X = (u, λ), with u the
shooting unknowns (segments, T) and λ one parameter field, and the compiled
pieces continuation needs (residual Jacobian, pseudo-arclength corrector).

    F(u, λ) = 0                  n = m·dim + 1 equations (shooting.return_residual)
    ⟨t, X − X_pred⟩ = 0          the pseudo-arclength condition

The tangent t of the branch at X spans the kernel of the n × (n+1) Jacobian
DF(X); it is the solution of [DF; t_prev] t = (0, …, 0, 1), normalised, and
oriented along t_prev.
"""

from __future__ import annotations

import phasejax._jaxconfig  # noqa: F401  (float64 and the compilation cache, before jax is used)
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx

from .._exported import filter_jit
from ..models._base import replace_field
from .shooting import ShootingOptions, return_residual


def with_value(params, field: str, value):
    """params with one field set to a (traced) value, the rest of the pytree kept:
    `phasejax.models._base.replace_field` (`AbstractParams.with_value` for parameters)."""
    return replace_field(params, field, value)


def _residual(model, opts, field, X, params, shift, ref, ref_direction):
    return return_residual(model, opts, X[:-1], params.with_value(field, X[-1]), shift, ref, ref_direction)


@filter_jit
def reference(model, field: str, X, params):
    """The phase condition's reference point y_0 of X and unit flow direction there."""
    y0 = X[:model.dim]
    f = model.vector_field(0.0, y0, params.with_value(field, X[-1]))
    return y0, f / jnp.linalg.norm(f)


@filter_jit
def jacobian(model, opts: ShootingOptions, field: str, X, params, shift, ref, ref_direction):
    """DF(X), n × (n+1), by forward mode through the solves."""
    return jax.jacfwd(lambda X: _residual(model, opts, field, X, params, shift, ref, ref_direction))(X)


@filter_jit
def correct(model, opts: ShootingOptions, field: str, X_pred, tangent, params, shift, ref, ref_direction):
    """Newton on [F(X); ⟨tangent, X − X_pred⟩] from X_pred. With tangent = e_λ this
    fixes λ = λ_pred (natural-parameter correction, used at a parameter bound)."""

    def fn(X, args):
        return jnp.concatenate([_residual(model, opts, field, X, *args),
                                jnp.dot(tangent, X - X_pred)[None]])

    solver = optx.Newton(rtol=opts.newton_tol, atol=opts.newton_tol)
    args = (params, shift, ref, ref_direction)
    sol = optx.root_find(fn, solver, X_pred, args, max_steps=opts.max_newton, throw=False)
    # the residual the termination test saw, at the iterate before the last step: evaluating
    # fn once more at the result would cost a tenth of the correction, and no caller needs it
    residual = jnp.max(jnp.abs(sol.state.f))
    ok = (sol.result == optx.RESULTS.successful) & jnp.all(jnp.isfinite(sol.value))
    return sol.value, ok, residual, sol.stats["num_steps"]


def tangent_from(J: np.ndarray, previous: np.ndarray) -> tuple[np.ndarray, float]:
    """Unit kernel vector t of J (n × (n+1)), oriented along `previous`, and
    det [J; tᵀ]: nonzero at regular points and at folds (where t merely turns),
    it changes sign at a branch point, where the kernel of J is two-dimensional."""
    A = np.vstack([J, previous[None]])
    rhs = np.zeros(A.shape[0])
    rhs[-1] = 1.0
    t = np.linalg.solve(A, rhs)
    t /= np.linalg.norm(t)
    t = t if np.dot(t, previous) >= 0 else -t
    return t, float(np.linalg.det(np.vstack([J, t[None]])))
