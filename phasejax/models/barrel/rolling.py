"""Model B: a barrel rolling without slipping, with K rods through its axis.

Coordinates: φ, the angle of rod 1 from the horizontal (counter-clockwise), and
the ball positions x_k along rod k, which sits at θ_k = φ + α_k. The state is

    (φ, φ', x_1, x_1', b_1, …, x_K, x_K', b_K),

b_k being the threshold of the neuron of rod k. With the axis at X = −Rφ,

    T = ½ (M R² + I_B) φ'² + Σ_k ½ m [x_k'² + (x_k² + R² + 2R x_k sin θ_k) φ'² − 2R cos θ_k x_k' φ']
    V = Σ_k m g x_k sin θ_k

and generalised forces Q_φ = −Ψ φ', Q_{x_k} = F_act,k. The Euler–Lagrange
equations form an arrowhead system

    A φ'' − Σ_k c_k x_k'' = r_φ,      −c_k φ'' + m x_k'' = r_k,      c_k = m R cos θ_k,

which `vector_field` solves in closed form:

    φ'' = (r_φ + Σ_k c_k r_k / m) / (A − Σ_k c_k² / m),    x_k'' = (r_k + c_k φ'') / m.

`lagrangian_vector_field` derives the same accelerations from `lagrangian` by
autodiff; the tests hold the two together.
"""

from __future__ import annotations

import math
from typing import ClassVar

import phasejax._jaxconfig  # noqa: F401  (float64 and the compilation cache, before jax is used)
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._base import AbstractModel, AbstractParams, Quantity
from . import neuron
from .tables import BARREL_CONSTRAINTS, BARREL_DEFAULTS, BARREL_UNITS, LONG_NAMES, barrel_state_names


class BarrelParams(AbstractParams):
    """Parameters of the rolling barrel (SI units; defaults from the paper, `tables.BARREL_DEFAULTS`).

    `inertia_factor` sets I_B = inertia_factor · M R² (½: solid homogeneous
    cylinder; 1: thin-walled tube).
    """

    a: float = BARREL_DEFAULTS["a"]
    eps: float = BARREL_DEFAULTS["eps"]
    omega2: float = BARREL_DEFAULTS["omega2"]
    gamma: float = BARREL_DEFAULTS["gamma"]
    m: float = BARREL_DEFAULTS["m"]
    M: float = BARREL_DEFAULTS["M"]
    R: float = BARREL_DEFAULTS["R"]
    psi: float = BARREL_DEFAULTS["psi"]
    inertia_factor: float = BARREL_DEFAULTS["inertia_factor"]
    g: float = BARREL_DEFAULTS["g"]

    constraints: ClassVar[dict[str, str]] = BARREL_CONSTRAINTS
    units: ClassVar[dict[str, str]] = BARREL_UNITS
    long_names: ClassVar[dict[str, str]] = LONG_NAMES


def _mod_2pi_close(angle: float, target: float) -> bool:
    return abs(math.remainder(angle - target, 2 * math.pi)) < 1e-12


class Barrel(AbstractModel):
    """The rolling barrel with rods at angles `rod_angles` (α_1 = 0) relative to rod 1."""

    rod_angles: tuple[float, ...] = eqx.field(static=True, default=(0.0,))

    rolls: ClassVar[bool] = True
    log_scaled_params: ClassVar[tuple[str, ...]] = ("eps",)
    velocity_quantity: ClassVar[Quantity] = Quantity("barrel velocity", "v_b", "m/s")

    @property
    def name(self) -> str:
        return f"barrel{self.n_rods}"

    def __check_init__(self):
        if len(self.rod_angles) < 1 or self.rod_angles[0] != 0.0:
            raise ValueError(f"rod_angles = {self.rod_angles!r} is not allowed: it must start with 0.0 (rod 1)")

    @property
    def n_rods(self) -> int:
        return len(self.rod_angles)

    @property
    def state_names(self):
        return barrel_state_names(self.n_rods)

    @property
    def angle_indices(self):
        return (0,)

    @property
    def state_symbols(self):
        rods = [("x", "x'", "b")] if self.n_rods == 1 else \
            [(f"x{k}", f"x{k}'", f"b{k}") for k in range(1, self.n_rods + 1)]
        return ("φ", "φ'") + sum(rods, ())

    @property
    def state_units(self):
        """φ in rad, φ' in rad/s; per rod x_k and b_k in m, x_k' in m/s."""
        return ("rad", "rad/s") + ("m", "m/s", "m") * self.n_rods

    def default_params(self) -> BarrelParams:
        return BarrelParams()

    # -- state layout --------------------------------------------------------
    # States have the coordinate axis first and any batch axes after it,
    # (dim, *batch): one call evaluates a whole structure-of-arrays batch.

    def split(self, y):
        """(φ, φ', x, x', b) with x, x', b of shape (K, *batch)."""
        K = self.n_rods
        rods = y[2:2 + 3 * K].reshape((K, 3) + y.shape[1:])
        return y[0], y[1], rods[:, 0], rods[:, 1], rods[:, 2]

    def join(self, phi, dphi, x, dx, b):
        rods = jnp.stack([x, dx, b], axis=1).reshape((3 * self.n_rods,) + x.shape[1:])
        return jnp.concatenate([jnp.stack([phi, dphi]), rods], axis=0)

    def _rod_trig(self, cos_phi, sin_phi):
        """[cos θ_k], [sin θ_k] from cos φ and sin φ (θ_k = φ + α_k)."""
        cos, sin = [], []
        for alpha in self.rod_angles:
            if alpha == 0.0:  # rod 1: no arithmetic at all
                cos.append(cos_phi)
                sin.append(sin_phi)
            else:
                ca, sa = math.cos(alpha), math.sin(alpha)
                cos.append(cos_phi * ca - sin_phi * sa)
                sin.append(sin_phi * ca + cos_phi * sa)
        return cos, sin

    # -- dynamics ------------------------------------------------------------
    # The closed form is written over *rows*: φ' is one array and x, x', b are
    # lists of K arrays (one per rod), each of any common shape. The same code
    # serves one state (scalars) and a structure-of-arrays batch of them, where
    # separate rows let XLA fuse each step into a few loops (about 2× faster than
    # a stacked (dim, n) array on CPU; docs/performance.md).

    def _controller(self, x, dx, b, p):
        """Threshold rate db/dt and actuator force F_act of one rod."""
        rate = neuron.firing_rate(x, b, p.a)
        db = neuron.threshold_rate(rate, p.a, p.eps)
        force = p.m * neuron.actuator_acceleration(x, dx, rate, db, p.a, p.R, p.omega2, p.gamma)
        return db, force

    def _rates(self, cos_phi, sin_phi, dphi, xs, dxs, bs, p):
        """φ'', [x_k''], [b_k'] from the closed form."""
        cos, sin = self._rod_trig(cos_phi, sin_phi)
        A = (1.0 + p.inertia_factor) * p.M * p.R**2
        r_phi = -p.psi * dphi
        r_x, c, db = [], [], []
        for x, dx, b, cos_k, sin_k in zip(xs, dxs, bs, cos, sin):
            db_k, force = self._controller(x, dx, b, p)
            A = A + p.m * (p.R**2 + x * x + 2.0 * p.R * x * sin_k)
            r_phi = r_phi - (2.0 * p.m * (x + p.R * sin_k) * dx * dphi + p.m * p.R * x * dphi * dphi * cos_k
                             + p.m * p.g * x * cos_k)
            r_x.append(force + p.m * x * dphi * dphi - p.m * p.g * sin_k)
            c.append(p.m * p.R * cos_k)
            db.append(db_k)
        numerator, denominator = r_phi, A
        for r_k, c_k in zip(r_x, c):
            numerator = numerator + c_k * r_k / p.m
            denominator = denominator - c_k * c_k / p.m
        ddphi = numerator / denominator
        return ddphi, [(r_k + c_k * ddphi) / p.m for r_k, c_k in zip(r_x, c)], db

    def _rods(self, rows):
        K = self.n_rods
        return [rows[2 + 3 * k] for k in range(K)], [rows[3 + 3 * k] for k in range(K)], \
            [rows[4 + 3 * k] for k in range(K)]

    def _state_rates(self, dphi, ddphi, dxs, ddx, db):
        """The rates of (φ, φ', x_1, x_1', b_1, …) as a tuple of rows."""
        out = [dphi, ddphi]
        for k in range(self.n_rods):
            out += [dxs[k], ddx[k], db[k]]
        return tuple(out)

    def vector_field(self, t, y, p):
        xs, dxs, bs = self._rods(y)
        ddphi, ddx, db = self._rates(jnp.cos(y[0]), jnp.sin(y[0]), y[1], xs, dxs, bs, p)
        return jnp.stack(self._state_rates(y[1], ddphi, dxs, ddx, db))

    # The integration coordinates append (cos φ, sin φ) to the state, with
    # d(cos φ)/dt = −sin φ · φ', d(sin φ)/dt = cos φ · φ': the vector field then
    # needs no trigonometry, which dominates its cost on CPU (docs/performance.md).

    def to_integration(self, y):
        return jnp.concatenate([y, jnp.cos(y[:1]), jnp.sin(y[:1])], axis=0)

    def from_integration(self, u):
        return u[:self.dim]

    def renormalise(self, u):
        norm = jnp.sqrt(u[-2] ** 2 + u[-1] ** 2)
        return jnp.concatenate([u[:-2], (u[-2:] / norm)], axis=0)

    def integration_rates(self, rows, p):
        cos_phi, sin_phi, dphi = rows[-2], rows[-1], rows[1]
        xs, dxs, bs = self._rods(rows)
        ddphi, ddx, db = self._rates(cos_phi, sin_phi, dphi, xs, dxs, bs, p)
        return self._state_rates(dphi, ddphi, dxs, ddx, db) + (-sin_phi * dphi, cos_phi * dphi)

    def outside_domain_rows(self, rows, p):
        """Any ball past its rod's end, |x_k| > R."""
        off = None
        for x in self._rods(rows)[0]:
            off = jnp.abs(x) > p.R if off is None else off | (jnp.abs(x) > p.R)
        return off

    def kinetic_energy(self, q, dq, p):
        """T for generalised coordinates q = (φ, x_1..x_K) and velocities dq."""
        x, dphi, dx = q[1:], dq[0], dq[1:]
        theta = q[0] + jnp.asarray(self.rod_angles, dtype=q.dtype)
        barrel = 0.5 * (1.0 + p.inertia_factor) * p.M * p.R**2 * dphi**2
        balls = 0.5 * p.m * jnp.sum(
            dx**2 + (x**2 + p.R**2 + 2.0 * p.R * x * jnp.sin(theta)) * dphi**2
            - 2.0 * p.R * jnp.cos(theta) * dx * dphi
        )
        return barrel + balls

    def potential_energy(self, q, p):
        """V = Σ_k m g x_k sin θ_k (the balls' height above the axis)."""
        theta = q[0] + jnp.asarray(self.rod_angles, dtype=q.dtype)
        return p.m * p.g * jnp.sum(q[1:] * jnp.sin(theta))

    def lagrangian(self, q, dq, p):
        """L = T − V."""
        return self.kinetic_energy(q, dq, p) - self.potential_energy(q, p)

    def lagrangian_vector_field(self, t, y, p):
        """The vector field from the Euler–Lagrange equations of `lagrangian`, by
        autodiff: H(q, q') q'' = ∂L/∂q − (∂²L/∂q'∂q) q' + Q, with H = ∂²L/∂q'²."""
        phi, dphi, x, dx, b = self.split(y)
        q = jnp.concatenate([phi[None], x])
        dq = jnp.concatenate([dphi[None], dx])
        db, force = self._controller(x, dx, b, p)
        generalised_force = jnp.concatenate([(-p.psi * dphi)[None], force])

        dL_ddq = jax.grad(self.lagrangian, argnums=1)
        mass = jax.jacfwd(dL_ddq, argnums=1)(q, dq, p)
        mixed = jax.jacfwd(dL_ddq, argnums=0)(q, dq, p)
        rhs = jax.grad(self.lagrangian, argnums=0)(q, dq, p) - mixed @ dq + generalised_force
        ddq = jnp.linalg.solve(mass, rhs)
        return self.join(dphi, ddq[0], dx, ddq[1:], db)

    def energy(self, y, p):
        """T + V + Σ_k m U(x_k). Conserved when Ψ = Γ = ε = 0 (b frozen)."""
        phi, dphi, x, dx, b = self.split(y)
        q = jnp.concatenate([phi[None], x])
        dq = jnp.concatenate([dphi[None], dx])
        actuator = p.m * jnp.sum(neuron.actuator_potential(x, b, p.a, p.R, p.omega2))
        return self.kinetic_energy(q, dq, p) + self.potential_energy(q, p) + actuator

    def outside_domain(self, y, p):
        return self.outside_domain_rows(y, p)  # indexing rows works on a (dim, *batch) array too

    # -- attractor search and bifurcation hooks (docs/models.md) -------------

    @property
    def actuator_indices(self):
        """The ball positions x_1 … x_K."""
        return tuple(2 + 3 * k for k in range(self.n_rods))

    def sampling_box(self, params, *, scaled: bool = True):
        """The rolling angle anywhere on the circle, balls within half a rod of the
        axis (|x_k| ≤ R/2), ball speeds |x_k'| ≤ 2 m/s, thresholds |b_k| ≤ R/2, and

            |φ'| ≤ ω/2,        ω = √omega2

        (7.07 rad/s at the paper's ω² = 200 s⁻²). A barrel spinning at φ' weakens
        the actuator's stiffness along the rod from ω² to ω² − φ'² (centrifugal
        force), so rolling modes stay well below φ' = ω; at ω/2 the actuator still
        holds the ball with 3/4 of its stiffness. The fast modes this is for: the
        one-rod 1:1 mode at a = 1.9, ε = 0.9–0.975 (φ' from 4.0 to 7.2 rad/s over
        its orbit) and the two-rod 1:1 at ε = 1.0 and 1.5 (φ' ≈ 5.8 and 6.7 rad/s),
        which the fixed |φ'| ≤ 4 rad/s missed (docs/attractors.md, section 1). Ball
        speeds are not widened with it: starts with |x_k'| up to ω R/2 found the fast
        modes about as often and threw more balls off their rods.

        `scaled=False` is the older box, |φ'| ≤ 4 rad/s. Phase-diagram jobs keep it
        (each shipped config widens φ' itself), so that their results, the benchmark
        and the stored CI snapshot are unchanged."""
        R = float(np.asarray(params.R))
        spin = math.sqrt(float(np.asarray(params.omega2))) / 2 if scaled else 4.0
        box = {"phi": (0.0, 2 * math.pi), "dphi": (-spin, spin)}
        for name in self.state_names[2:]:
            box[name] = (-2.0, 2.0) if name.startswith("dx") else (-R / 2, R / 2)
        return box

    def equilibrium_guess(self, params):
        """The off mode: rod 1 vertical (φ = π/2), at rest, each ball where the actuator
        balances gravity along its rod, x_k = b_k = −g sin θ_k / Ω²."""
        phi = math.pi / 2
        rods = []
        for alpha in self.rod_angles:
            x = -float(params.g) * math.sin(phi + alpha) / float(params.omega2)
            rods += [x, 0.0, x]
        return np.array([phi, 0.0] + rods)

    def pose(self, ys, params):
        """What a drawing of the barrel needs from states ys (n, dim): the rolling angle
        φ (n,), the ball positions x (n, K), the radius R and the rod angles α_k
        (plotting/animation.py)."""
        ys = np.asarray(ys)
        return ys[:, 0], ys[:, list(self.actuator_indices)], float(params.R), self.rod_angles

    # -- observables ---------------------------------------------------------

    def velocity(self, y, p):
        """v_b = R φ' (the sign is a convention: the axis moves at −R φ')."""
        return p.R * y[..., 1]

    def mean_velocity(self, y_start, y_end, duration, p):
        """⟨v_b⟩ = R (φ(t_end) − φ(t_start)) / duration, φ unwrapped."""
        return p.R * (y_end[..., 0] - y_start[..., 0]) / duration

    # -- symmetries ----------------------------------------------------------

    def rod_flip(self, y):
        """S: every rod described from its other end — the same physical state."""
        phi, dphi, x, dx, b = self.split(y)
        return self.join(phi + math.pi, dphi, -x, -dx, -b)

    def _mirror_flips(self) -> np.ndarray | None:
        """Which rods change end under φ ↦ π − φ, or None if the mirror is no symmetry.

        Rod k maps onto itself iff 2α_k ≡ 0, and onto itself reversed iff
        2α_k ≡ π (mod 2π)."""
        flips = []
        for alpha in self.rod_angles:
            if _mod_2pi_close(2 * alpha, 0.0):
                flips.append(1.0)
            elif _mod_2pi_close(2 * alpha, math.pi):
                flips.append(-1.0)
            else:
                return None
        return np.asarray(flips)

    def mirror(self, y):
        """P: the left–right mirror image, φ ↦ π − φ, φ' ↦ −φ', so v_b ↦ −v_b.

        Rods at α_k = π/2 (mod π) come out reversed: for the two-rod barrel P is
        (π − φ, −φ', x_1, x_1', b_1, −x_2, −x_2', −b_2)."""
        flips = self._mirror_flips()
        if flips is None:
            raise ValueError(f"rod_angles = {self.rod_angles!r}: the mirror φ ↦ π − φ is not a symmetry")
        phi, dphi, x, dx, b = self.split(y)
        return self.join(math.pi - phi, -dphi, flips * x, flips * dx, flips * b)

    def _equally_spaced(self) -> bool:
        K = self.n_rods
        return all(_mod_2pi_close(alpha, k * math.pi / K) for k, alpha in enumerate(self.rod_angles))

    def relabel_rods(self, y):
        """Rods spaced by π/K: φ ↦ φ + π/K, rod k ↦ rod k+1, the last rod ↦ rod 1
        reversed. For K = 2: (φ + π/2, x_2, −x_1, b_2, −b_1). Same physical state."""
        if not self._equally_spaced():
            raise ValueError(f"rod_angles = {self.rod_angles!r}: rods are not spaced by π/K, no relabelling symmetry")
        phi, dphi, x, dx, b = self.split(y)
        shift = lambda u: jnp.concatenate([u[1:], -u[:1]])  # noqa: E731
        return self.join(phi + math.pi / self.n_rods, dphi, shift(x), shift(dx), shift(b))

    def same_motion_maps(self):
        # For equally spaced rods the relabelling generates the flip (its K-th power).
        return (self.relabel_rods,) if self.n_rods > 1 and self._equally_spaced() else (self.rod_flip,)

    def mirror_maps(self):
        return (self.mirror,) if self._mirror_flips() is not None else ()
