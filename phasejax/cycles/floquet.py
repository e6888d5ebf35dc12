"""Floquet multipliers of a periodic orbit.

The monodromy matrix is the derivative of the flow over one period,

    M = ∂Φ_T/∂y_0 (y_0) = J_{m−1} ⋯ J_1 J_0,      J_i = ∂Φ_{T/m}/∂y (y_i),

computed by forward-mode autodiff through the diffrax solve (`jax.jacfwd` of
`phasejax.flow.flow_map`), segment by segment for multiple shooting. Its
eigenvalues are the Floquet multipliers μ.

On a cylinder the angle is integrated unwrapped, and the vector field is
2π-periodic in it: Φ_T(y + 2π e_angle) = Φ_T(y) + 2π e_angle, so M is also the
derivative of the return map on the cylinder and has the same multipliers.
Differentiating Φ_t(y_0) along the flow gives M f(y_0) = f(Φ_T(y_0)) = f(y_0):
f(y_0) is an eigenvector with multiplier exactly 1, the *trivial* multiplier.
It is identified here as the eigenvalue whose eigenvector is most nearly
parallel to f(y_0) (not simply the one nearest 1, which fails near a fold,
where a second multiplier approaches 1), and |μ_trivial − 1| is the accuracy
diagnostic AUTO reports: it measures how well the computed M represents the
linearised flow.

Precision: the entries of M carry an absolute error of order the solver
tolerance times ‖M‖ (≈ 1e-10 at rtol = atol = 1e-11 for the barrel), so a
multiplier is resolved only where |μ| is well above that: the fast actuator
directions of the barrel (eigenvalues ≈ −14 s⁻¹, |μ| ≈ e^{−14 T} ≈ 1e-12–1e-19)
are noise, which does not matter for stability, decided by the largest
nontrivial |μ|. Strongly unstable cycles (|μ| ≫ 1) amplify the error of the
small multipliers further; multiple shooting helps the Newton solve there,
not the eigenvalues of the product.
"""

from __future__ import annotations

import dataclasses

import phasejax._jaxconfig  # noqa: F401  (float64 and the compilation cache, before jax is used)
import jax
import jax.numpy as jnp
import numpy as np

from .._exported import filter_jit
from .._display import html_table, text_table
from ..flow import flow_map
from ..models import AbstractParams
from .shooting import DEFAULT_SHOOTING, PeriodicOrbit, ShootingOptions, jax_params, vector_field_at


@dataclasses.dataclass
class Floquet:
    """multipliers: all dim of them, sorted by decreasing modulus; `trivial`:
    the index of the trivial one; `stable`: every nontrivial |μ| < 1."""

    multipliers: np.ndarray
    trivial: int
    trivial_error: float
    max_multiplier: float
    stable: bool
    monodromy: np.ndarray

    @property
    def nontrivial(self) -> np.ndarray:
        return np.delete(self.multipliers, self.trivial)

    def _rows(self):
        return [(i, z.real, z.imag, abs(z), "trivial" if i == self.trivial else "")
                for i, z in enumerate(np.asarray(self.multipliers, dtype=complex))]

    def _title(self) -> str:
        return (f"max nontrivial |mu| = {self.max_multiplier:.6g}, "
                f"{'stable' if self.stable else 'unstable'}; trivial multiplier error {self.trivial_error:.1e}")

    def __repr__(self) -> str:
        return f"Floquet({self._title()})\n" + text_table(("#", "re", "im", "|mu|", ""), self._rows())

    def _repr_html_(self) -> str:
        return html_table(("#", "re", "im", "|mu|", ""), self._rows(), caption=self._title())

    def as_pairs(self) -> list[list[float]]:
        """[[re, im], …], for JSON."""
        return [[float(m.real), float(m.imag)] for m in self.multipliers]


@filter_jit
def segment_jacobians(model, opts: ShootingOptions, segments, period, params):
    """J_i = ∂Φ_{T/m}/∂y at each segment start, (m, dim, dim)."""
    m = segments.shape[0]

    def phi(y):
        return flow_map(model, params, y, period / m, **opts.flow)

    return jax.vmap(jax.jacfwd(phi))(segments)


@filter_jit
def _monodromy_batch(model, opts: ShootingOptions, states, periods, params):
    """∂Φ_T/∂y for single-shooting orbits, (n, dim, dim), and f at each state, (n, dim)."""
    def one(y, T, p):
        return jax.jacfwd(lambda y: flow_map(model, p, y, T, **opts.flow))(y), model.vector_field(0.0, y, p)

    return jax.vmap(one)(states, periods, params)


def floquet_batch(model, orbits: list[PeriodicOrbit], options: ShootingOptions = DEFAULT_SHOOTING,
                  batch: int = 16) -> list[Floquet]:
    """`floquet` of many single-shooting orbits (each with its own `params`), `batch` per compiled call."""
    out = []
    for start in range(0, len(orbits), batch):
        group = orbits[start:start + batch]
        take = group + [group[-1]] * (batch - len(group))
        states = jnp.asarray(np.stack([o.state for o in take]))
        periods = jnp.asarray([o.period for o in take])
        params = AbstractParams.stack(o.params for o in take)
        M, flow = (np.asarray(v) for v in _monodromy_batch(model, options, states, periods, params))
        out += [multipliers_from(M[k], flow[k]) for k in range(len(group))]
    return out


def monodromy(model, params, orbit: PeriodicOrbit, options: ShootingOptions = DEFAULT_SHOOTING) -> np.ndarray:
    """M = J_{m−1} ⋯ J_0, (dim, dim)."""
    jac = np.asarray(segment_jacobians(model, options, jnp.asarray(orbit.segments), jnp.asarray(orbit.period),
                                       jax_params(params)))
    out = jac[0]
    for j in jac[1:]:
        out = j @ out
    return out


def monodromy_from_jacobian(Fu, dim: int):
    """M = J_{m−1} ⋯ J_0 from the Jacobian F_u of the shooting residual with m segments
    (`shooting.return_residual`): its diagonal blocks are the segments' J_i, except that a
    single segment's block is M − I (its closure subtracts y_0). numpy or jax arrays."""
    m = (Fu.shape[1] - 1) // dim
    if m == 1:
        return Fu[:dim, :dim] + np.eye(dim)
    M = Fu[:dim, :dim]
    for i in range(1, m):
        M = Fu[i * dim:(i + 1) * dim, i * dim:(i + 1) * dim] @ M
    return M


def multipliers_of(model, params, state, M: np.ndarray) -> Floquet:
    """Multipliers, trivial one and verdict from a monodromy matrix M at `state`."""
    return multipliers_from(M, np.asarray(vector_field_at(model, jnp.asarray(state), jax_params(params)),
                                          dtype=float))


def multipliers_from(M: np.ndarray, flow: np.ndarray) -> Floquet:
    """Multipliers, trivial one and verdict from a monodromy matrix M and the
    vector field `flow` at the orbit point it was computed from."""
    mu, vecs = np.linalg.eig(M)
    order = np.argsort(-np.abs(mu), kind="stable")
    mu, vecs = mu[order], vecs[:, order]
    alignment = np.abs(vecs.conj().T @ flow) / (np.linalg.norm(vecs, axis=0) * np.linalg.norm(flow))
    trivial = int(np.argmax(alignment))
    rest = np.abs(np.delete(mu, trivial))
    largest = float(rest.max()) if rest.size else 0.0
    return Floquet(multipliers=mu, trivial=trivial, trivial_error=float(abs(mu[trivial] - 1.0)),
                   max_multiplier=largest, stable=largest < 1.0, monodromy=M)


def floquet(model, params, orbit: PeriodicOrbit, options: ShootingOptions = DEFAULT_SHOOTING) -> Floquet:
    """The Floquet multipliers of `orbit` and its stability verdict."""
    return multipliers_of(model, params, orbit.state, monodromy(model, params, orbit, options))
