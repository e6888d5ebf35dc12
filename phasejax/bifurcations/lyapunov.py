"""The first Lyapunov coefficient l1 of a Hopf point, by autodiff of the vector field.

At a Hopf point y0 with A = ∂f/∂y(y0), A q = iω q, Aᵀ p = −iω p, normalised so
that ⟨q, q⟩ = 1 and ⟨p, q⟩ = 1 (⟨u, v⟩ = Σ ū_i v_i), write the Taylor expansion

    f(y0 + x) = A x + ½ B(x, x) + ⅙ C(x, x, x) + O(|x|⁴),
    B_i(x, y)    = Σ_jk ∂²f_i/∂y_j∂y_k x_j y_k,
    C_i(x, y, z) = Σ_jkl ∂³f_i/∂y_j∂y_k∂y_l x_j y_k z_l.

Then (Kuznetsov, *Elements of Applied Bifurcation Theory*, 3rd ed., eq. (3.20)
and §5.4)

    l1 = 1/(2ω) Re[ ⟨p, C(q, q, q̄)⟩ − 2 ⟨p, B(q, A⁻¹ B(q, q̄))⟩
                    + ⟨p, B(q̄, (2iω I − A)⁻¹ B(q, q))⟩ ].

l1 < 0: supercritical Hopf (a stable limit cycle is born where the equilibrium
loses stability); l1 > 0: subcritical (an unstable cycle shrinks onto it).
With this normalisation l1 = Re c₁ / ω, where ż = iω z + c₁ z|z|² + … is the
normal form in the coordinate z = ⟨p, x⟩, x ≈ z q + z̄ q̄. So the planar system
ż = (μ + iω) z + c z|z|² written in (x, y) = (Re z, Im z) has l1 = 2 Re c / ω:
there q = (1, −i)/√2 and x + i y = √2 z.

B and C are contracted from the derivative tensors ∂²f/∂y² and ∂³f/∂y³, each
one `jax.jacfwd` nest (n⁴ numbers: nothing for n ≲ 10, and one traced
derivative chain compiles much faster than a dozen separate directional
derivatives).
"""

from __future__ import annotations

import phasejax._jaxconfig  # noqa: F401  (float64 and the compilation cache, before jax is used)
import jax
import jax.numpy as jnp
import numpy as np

from .._exported import filter_jit
from ._util import as_arrays, field, jacobian
from .system import critical_eigenvector


@filter_jit
def _l1(model, params, y, q, p, omega):
    f = field(model, params)
    jac = jax.jacfwd(f)
    A = jac(y).astype(complex)
    d2 = jax.jacfwd(jac)(y).astype(complex)  # [i, j, k] = ∂²f_i/∂y_j∂y_k
    d3 = jax.jacfwd(jax.jacfwd(jac))(y).astype(complex)
    B = lambda u, v: jnp.einsum("ijk,j,k->i", d2, u, v)
    qb = jnp.conj(q)
    c = jnp.einsum("ijkl,j,k,l->i", d3, q, q, qb)
    h11 = jnp.linalg.solve(A, B(q, qb))
    h20 = jnp.linalg.solve(2j * omega * jnp.eye(y.shape[0]) - A, B(q, q))
    return jnp.real(jnp.vdot(p, c - 2.0 * B(q, h11) + B(qb, h20))) / (2.0 * omega)


def first_lyapunov_coefficient(model, params, state) -> float:
    """l1 at the equilibrium `state` (formula in the module docstring).

    The critical pair is the complex pair closest to the imaginary axis; ω is
    its imaginary part. Meaningful at a Hopf point (Re λ = 0), where
    `hopf_points` and `hopf_curve` call it."""
    params = as_arrays(params)
    y = jnp.asarray(state, dtype=float)
    jac = np.asarray(jacobian(model, params, y))
    lam, q = critical_eigenvector(jac)
    mu, left = np.linalg.eig(jac.T)
    p = left[:, np.argmin(np.abs(mu - np.conj(lam)))]  # Aᵀ p = −iω p, i.e. conj(λ)
    p = p / np.conj(np.vdot(p, q))  # ⟨p, q⟩ = 1
    return float(_l1(model, params, y, jnp.asarray(q), jnp.asarray(p), jnp.asarray(lam.imag)))
