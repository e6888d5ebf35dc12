"""The defining system of a Hopf point, and Newton corrections on it.

A Hopf point of dy/dt = f(y; p) is an equilibrium y with a pair of eigenvalues
±iω (ω > 0) of J = ∂f/∂y. With the eigenvector q = v + i w, J q = iω q, it
solves the real system (Kuznetsov, *Elements of Applied Bifurcation Theory*,
§10.2)

    f(y; p)               = 0        (n equations)
    J v + ω w             = 0        (n)        real part of (J − iω) q = 0
    J w − ω v             = 0        (n)        imaginary part
    v_r · v + w_r · w − 1 = 0                   Re ⟨q_r, q⟩ = 1   (fixes |q|)
    v_r · w − w_r · v     = 0                   Im ⟨q_r, q⟩ = 0   (fixes the phase of q)

in the unknowns z = (y, v, w, ω, u_1 … u_k), where q_r = v_r + i w_r is a
reference vector (the previous eigenvector) and u_j are the k free parameters.
That is 3n + 2 equations in 3n + 1 + k unknowns: with k = 1 a Hopf point along a
line in parameter space is an isolated root (Newton); with k = 2 the Hopf
points form a curve (continuation). At a generic Hopf point (transversal
crossing, simple pair) the Jacobian of the system has full rank, so Newton
converges quadratically.

J v is evaluated as a Jacobian–vector product (`jax.jvp`), never forming J;
the Jacobian of the whole system, which then holds second derivatives of f,
comes from `jax.jacfwd`.

A free parameter may be continued in log space (u = log p), which keeps it
positive and spaces points evenly over decades (used for ε).
"""

from __future__ import annotations

import phasejax._jaxconfig  # noqa: F401  (float64 and the compilation cache, before jax is used)
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._exported import filter_jit


class HopfSystem(eqx.Module):
    """The defining system above for `model`, with `free` parameters (log-scaled
    where `log` is True)."""

    model: eqx.Module
    free: tuple[str, ...] = eqx.field(static=True)
    log: tuple[bool, ...] = eqx.field(static=True)

    @property
    def n(self) -> int:
        return self.model.dim

    def params_at(self, params, u):
        values = {name: (jnp.exp(u[j]) if lg else u[j]) for j, (name, lg) in enumerate(zip(self.free, self.log))}
        return params.replace(**values)

    def unpack(self, z):
        n = self.n
        return z[:n], z[n:2 * n], z[2 * n:3 * n], z[3 * n], z[3 * n + 1:]

    def pack(self, y, q, omega, values) -> np.ndarray:
        """z from a state, an eigenvector q (complex), ω and the free parameters' values."""
        u = [np.log(v) if lg else v for v, lg in zip(values, self.log)]
        return np.concatenate([np.asarray(y, float), np.real(q), np.imag(q), [omega], u])

    def values(self, z) -> tuple[float, ...]:
        """The free parameters' values at z."""
        u = np.asarray(z)[3 * self.n + 1:]
        return tuple(float(np.exp(x) if lg else x) for x, lg in zip(u, self.log))

    def residual(self, z, args):
        params, v_ref, w_ref = args
        y, v, w, omega, u = self.unpack(z)
        f = lambda s: self.model.vector_field(0.0, s, self.params_at(params, u))
        fy, jv = jax.jvp(f, (y,), (v,))
        _, jw = jax.jvp(f, (y,), (w,))
        norm = jnp.stack([v_ref @ v + w_ref @ w - 1.0, v_ref @ w - w_ref @ v])
        return jnp.concatenate([fy, jv + omega * w, jw - omega * v, norm])


def _newton():
    # optimistix is imported only to trace: a process that finds the export skips it (phasejax/_exported.py)
    import optimistix as optx

    return optx, optx.Newton(rtol=1e-11, atol=1e-11)


def _result(sol):
    import optimistix as optx

    ok = (sol.result == optx.RESULTS.successful) & jnp.all(jnp.isfinite(sol.value))
    return sol.value, ok, sol.stats["num_steps"]


@filter_jit
def solve_point(system: HopfSystem, params, z0, v_ref, w_ref):
    """Newton on the square system (one free parameter): (z, converged, steps)."""
    optx, newton = _newton()
    sol = optx.root_find(system.residual, newton, z0, args=(params, v_ref, w_ref), max_steps=30, throw=False)
    return _result(sol)


@filter_jit
def correct(system: HopfSystem, params, z_pred, v_ref, w_ref, t_plane):
    """Pseudo-arclength corrector (two free parameters): the system plus
    t_plane · (u − u_pred) = 0, i.e. the new point lies on the line through the
    prediction perpendicular to the tangent, measured in the parameter plane."""
    u_pred = z_pred[-2:]

    def fn(z, args):
        return jnp.concatenate([system.residual(z, args), (t_plane @ (z[-2:] - u_pred))[None]])

    optx, newton = _newton()
    sol = optx.root_find(fn, newton, z_pred, args=(params, v_ref, w_ref), max_steps=12, throw=False)
    return _result(sol)


def plane_system(model, plane: tuple[str, str], log: tuple[bool, bool] | None = None) -> HopfSystem:
    """The system with the two parameters of `plane` free, each in log where `log` says
    (default: where the model says it is naturally log-scaled, `model.log_scaled_params`:
    the barrels' (a, ε) plane is (a, log ε)): one compiled corrector serves the curve,
    its turning points and Hopf points on cuts at either parameter fixed."""
    log = tuple(name in model.log_scaled_params for name in plane) if log is None else tuple(map(bool, log))
    return HopfSystem(model, tuple(plane), log)


def solve_fixed(system: HopfSystem, params, z0, v_ref, w_ref, k: int):
    """Newton on a two-parameter system with plane coordinate k held at its value
    in z0 (the corrector with the hyperplane e_k · (u − u0) = 0)."""
    return correct(system, params, z0, v_ref, w_ref, np.eye(2)[k])


@filter_jit
def system_jacobian(system: HopfSystem, params, z, v_ref, w_ref):
    """∂G/∂z, of shape (3n + 2, 3n + 1 + k)."""
    return jax.jacfwd(system.residual)(z, (params, v_ref, w_ref))


def critical_pair(eigenvalues) -> tuple[int, int]:
    """Indices (i, j) of the pair with the smallest |λ_i + λ_j|: the pair that is
    (nearly) ±iω at a Hopf point, or ±μ at a neutral saddle."""
    lam = np.asarray(eigenvalues)
    sums = np.abs(lam[:, None] + lam[None, :])
    sums[np.tril_indices(len(lam))] = np.inf
    i, j = np.unravel_index(np.argmin(sums), sums.shape)
    return int(i), int(j)


def critical_eigenvector(jac):
    """(λ, q) for the eigenvalue with Im λ > 0 closest to the imaginary axis, q of unit norm."""
    lam, vecs = np.linalg.eig(np.asarray(jac))
    upper = np.flatnonzero(lam.imag > 1e-12 * max(1.0, np.max(np.abs(lam))))
    if upper.size == 0:
        raise ValueError("no complex eigenvalue pair: not near a Hopf point")
    k = upper[np.argmin(np.abs(lam[upper].real))]
    q = vecs[:, k]
    return complex(lam[k]), q / np.linalg.norm(q)
