"""Small systems with known attractors, for testing the attractor machinery."""

import math
from typing import ClassVar

import jax.numpy as jnp

from phasejax.models import AbstractModel, AbstractParams, Quantity


class OscillatorParams(AbstractParams):
    mu: float = 1.0
    omega: float = 2.0
    omega2: float = 2.0 ** 0.5  # second oscillator (QuasiPeriodic only)


class _RadialOscillator(AbstractModel):
    """ż = g(|z|²) z + iω(|z|²) z, z = x + i y: a planar normal form whose cycles are
    the circles where g = 0, each of period 2π/ω there (ω = p.omega unless `rotation`
    says otherwise)."""

    @property
    def state_names(self):
        return ("x", "y")

    def growth(self, r2, p):
        raise NotImplementedError

    def rotation(self, r2, p):
        return p.omega

    def vector_field(self, t, s, p):
        x, y = s[0], s[1]
        r2 = x * x + y * y
        g, w = self.growth(r2, p), self.rotation(r2, p)
        return jnp.stack([g * x - w * y, g * y + w * x])


class StuartLandau(_RadialOscillator):
    """ż = (μ + iω) z − |z|² z, z = x + i y: for μ > 0 a circular limit cycle of
    radius √μ and period 2π/ω; for μ < 0 a stable focus at 0."""

    name: ClassVar[str] = "stuart_landau"

    def default_params(self):
        return OscillatorParams()

    def growth(self, r2, p):
        return p.mu - r2


class QuasiPeriodic(AbstractModel):
    """Two uncoupled Stuart–Landau oscillators at frequencies ω and ω2 = √2 ω:
    a stable 2-torus with an irrational rotation number, no periodic orbit."""

    name: ClassVar[str] = "two_oscillators"

    @property
    def state_names(self):
        return ("x", "y", "u", "w")

    def default_params(self):
        return OscillatorParams()

    def vector_field(self, t, s, p):
        first = StuartLandau().vector_field(t, s[:2], p)
        second = StuartLandau().vector_field(t, s[2:], p.replace(omega=p.omega2))
        return jnp.concatenate([first, second])


class ShearedTorus(QuasiPeriodic):
    """QuasiPeriodic with a shear: the second oscillator turns at ω2 + c (r1² − μ),
    r1 the first one's radius. The torus r1² = r2² = μ is the same attracting
    2-torus (both Lyapunov exponents on it 0, the others −2μ), but a displacement
    off it in r1 shifts the second phase by c δ(r1²) / (2μ) before it decays: a
    one-off growth by ~c/2 that a Lyapunov estimate must not read as chaos."""

    name: ClassVar[str] = "sheared_torus"
    shear: float = 400.0

    def vector_field(self, t, s, p):
        first = StuartLandau().vector_field(t, s[:2], p)
        r1_squared = s[0] ** 2 + s[1] ** 2
        second = StuartLandau().vector_field(t, s[2:], p.replace(omega=p.omega2 + self.shear * (r1_squared - p.mu)))
        return jnp.concatenate([first, second])


class LorenzParams(AbstractParams):
    sigma: float = 10.0
    rho: float = 28.0
    beta: float = 8.0 / 3.0


class Lorenz(AbstractModel):
    """The Lorenz system at its classical chaotic parameters (λ_max ≈ 0.9 /s)."""

    name: ClassVar[str] = "lorenz"

    @property
    def state_names(self):
        return ("x", "y", "z")

    def default_params(self):
        return LorenzParams()

    def vector_field(self, t, s, p):
        x, y, z = s[0], s[1], s[2]
        return jnp.stack([p.sigma * (y - x), x * (p.rho - z) - y, x * y - p.beta * z])


class RollerParams(AbstractParams):
    R: float = 1.0
    speed: float = 2.0  # the angular velocity φ' relaxes to
    harmonic: float = 3.0  # the ball follows cos(harmonic · φ) ...
    wiggle: float = 0.0  # ... plus wiggle · cos(5 φ)


class Roller(AbstractModel):
    """A wheel whose angular velocity relaxes to `speed` and a ball driven, through
    a stiff damped spring, towards cos(n φ) + wiggle · cos(5φ): a rotation with
    p = 1 and q = n per revolution; period 2π / |speed|."""

    name: ClassVar[str] = "roller"
    rolls: ClassVar[bool] = True

    @property
    def state_names(self):
        return ("phi", "dphi", "x", "dx")

    @property
    def angle_indices(self):
        return (0,)

    @property
    def actuator_indices(self):
        return (2,)  # the ball x (the default would take the first non-angle coordinate, φ')

    def default_params(self):
        return RollerParams()

    def vector_field(self, t, s, p):
        phi, dphi, x, dx = s[0], s[1], s[2], s[3]
        target = jnp.cos(p.harmonic * phi) + p.wiggle * jnp.cos(5 * phi)
        return jnp.stack([dphi, p.speed - dphi, dx, -400.0 * (x - target) - 40.0 * dx])

    def velocity(self, y, p):
        return p.R * y[..., 1]

    def mean_velocity(self, y_start, y_end, duration, p):
        return p.R * (y_end[..., 0] - y_start[..., 0]) / duration


PERIOD_OF_ROLLER = lambda p: 2 * math.pi / abs(p.speed)  # noqa: E731


class HopfParams(AbstractParams):
    mu: float = -0.1
    omega: float = 1.0


class SubcriticalHopf(_RadialOscillator):
    """r' = r (μ + r² − r⁴), θ' = ω in Cartesian form: cycles at
    r² = (1 ± √(1 + 4μ))/2 for −1/4 < μ (the outer one stable), meeting in a
    fold of cycles at μ = −1/4, r² = 1/2; period 2π/ω on the whole branch; the
    nontrivial multiplier exp(T (2r² − 4r⁴))."""

    name: ClassVar[str] = "subcritical_hopf"

    def default_params(self):
        return HopfParams()

    def growth(self, r2, p):
        return p.mu + r2 - r2 * r2


class PendulumParams(AbstractParams):
    damping: float = 0.5
    torque: float = 1.2


class DrivenPendulum(AbstractModel):
    """θ'' + γ θ' + sin θ = F: for F > 1 (and large enough for 4γ/π < F) the
    pendulum rotates, θ advancing 2π per period (p = 1). The divergence of the
    field is −γ everywhere, so the one nontrivial multiplier is exactly exp(−γT)."""

    name: ClassVar[str] = "driven_pendulum"

    @property
    def state_names(self):
        return ("theta", "dtheta")

    @property
    def angle_indices(self):
        return (0,)

    def default_params(self):
        return PendulumParams()

    def vector_field(self, t, s, p):
        theta, omega = s[0], s[1]
        return jnp.stack([omega, p.torque - p.damping * omega - jnp.sin(theta)])


class TorquedParams(AbstractParams):
    damping: float = 0.5
    torque: float = 0.85

    constraints: ClassVar[dict[str, str]] = {"damping": ">=0", "torque": ">=0"}
    units: ClassVar[dict[str, str]] = {"damping": "1/s", "torque": "1/s²"}  # θ'' + γθ' + sin θ = F


class TorquedPendulum(DrivenPendulum):
    """DrivenPendulum with its rotation as the velocity, for the bring-your-own-model flow
    (tests/test_user_models.py, docs/models.md). For 0.69 ≲ F < 1 at γ = 0.5 two attractors
    coexist: the fixpoint θ = arcsin F, ω = 0 (eigenvalues λ² + γλ + √(1 − F²) = 0) and the
    rotation, whose one nontrivial multiplier is exp(−γT)."""

    name: ClassVar[str] = "torqued_pendulum"
    rolls: ClassVar[bool] = True
    velocity_quantity: ClassVar[Quantity] = Quantity("angular velocity", "ω", "rad/s")

    @property
    def state_units(self):
        return ("rad", "rad/s")

    def default_params(self):
        return TorquedParams()

    def sampling_box(self, params, *, scaled=True):
        return {"theta": (0.0, 2 * math.pi), "dtheta": (-1.0, 4.0)}

    def velocity(self, y, p):
        return y[..., 1]

    def mean_velocity(self, y_start, y_end, duration, p):
        return (y_end[..., 0] - y_start[..., 0]) / duration


class IncompleteModel(AbstractModel):
    """No default_params: not a model (the loader must say what is missing)."""

    name: ClassVar[str] = "incomplete"

    @property
    def state_names(self):
        return ("x",)

    def vector_field(self, t, s, p):
        return -s


NOT_A_MODEL = 42


class NormalParams(AbstractParams):
    lam: float = -0.2  # the normal rate that crosses 0
    lam2: float = -1.0  # the other normal rate (FlipCycle)
    nu: float = 1.3  # rotation of the normal plane (TorusCycle)


def _unit_circle_cycle(x, y):
    r2 = x * x + y * y
    return (1.0 - r2) * x - y, (1.0 - r2) * y + x


class _CycleWithNormalPlane(AbstractModel):
    """The unit-circle cycle in (x, y) with a normal plane (u, w) of the subclass's making."""

    @property
    def state_names(self):
        return ("x", "y", "u", "w")

    def default_params(self):
        return NormalParams()


class FlipCycle(_CycleWithNormalPlane):
    """The cycle x² + y² = 1 (period 2π) with a normal plane (u, w) that turns by
    half a revolution per period (a Möbius band): in the frame rotated by θ/2 the
    normal rates are diag(λ, λ2), so the multipliers are 1, e^{−4π} (radial),
    −e^{2πλ} and −e^{2πλ2}. At λ = 0 one passes −1: a period doubling."""

    name: ClassVar[str] = "flip_cycle"

    def vector_field(self, t, s, p):
        x, y, u, w = s[0], s[1], s[2], s[3]
        r = jnp.sqrt(x * x + y * y)
        c, sn = x / r, y / r  # cos θ, sin θ: R(θ/2) diag(λ, λ2) R(−θ/2) needs only these
        mean, half = 0.5 * (p.lam + p.lam2), 0.5 * (p.lam - p.lam2)
        du = -0.5 * w + mean * u + half * (c * u + sn * w)
        dw = 0.5 * u + mean * w + half * (sn * u - c * w)
        dx, dy = _unit_circle_cycle(x, y)
        return jnp.stack([dx, dy, du, dw])


class TorusCycle(_CycleWithNormalPlane):
    """The cycle x² + y² = 1 (period 2π) times a focus (u, w)' = (λ I + ν J)(u, w):
    multipliers 1, e^{−4π}, e^{2π(λ ± iν)}; at λ = 0 the complex pair crosses the
    unit circle: a Neimark–Sacker (torus) point."""

    name: ClassVar[str] = "torus_cycle"

    def vector_field(self, t, s, p):
        x, y, u, w = s[0], s[1], s[2], s[3]
        dx, dy = _unit_circle_cycle(x, y)
        return jnp.stack([dx, dy, p.lam * u - p.nu * w, p.nu * u + p.lam * w])


# ---- two-parameter normal forms (tests/test_special_curves.py)

class FoldParams(AbstractParams):
    mu: float = -0.1
    beta: float = 1.0
    omega: float = 1.0


class FoldOfCycles(_RadialOscillator):
    """r' = r (μ + β r² − r⁴), θ' = ω: cycles at r² = (β ± √(β² + 4μ))/2, meeting in
    a fold of cycles on the curve μ = −β²/4 (β > 0), where r² = β/2; period 2π/ω."""

    name: ClassVar[str] = "fold_of_cycles"

    def default_params(self):
        return FoldParams()

    def growth(self, r2, p):
        return p.mu + p.beta * r2 - r2 * r2


class NormalParams2(AbstractParams):
    lam: float = -0.2
    lam2: float = -1.0
    nu: float = 1.3
    beta: float = 0.0  # the second parameter


class FlipCycle2(FlipCycle):
    """FlipCycle with the normal rate λ + sin β: multipliers −e^{2π(λ + sin β)} and
    −e^{2πλ2}; the period doubling curve is λ = −sin β, period 2π."""

    name: ClassVar[str] = "flip_cycle2"

    def default_params(self):
        return NormalParams2()

    def vector_field(self, t, s, p):
        return super().vector_field(t, s, p.replace(lam=p.lam + jnp.sin(p.beta)))


class TorusCycle2(TorusCycle):
    """TorusCycle with normal rate λ + β² − 1/4 and rotation ν + β: the torus curve
    is λ = 1/4 − β², with critical multipliers e^{±2πi(ν + β)}, κ = cos 2π(ν + β)."""

    name: ClassVar[str] = "torus_cycle2"

    def default_params(self):
        return NormalParams2()

    def vector_field(self, t, s, p):
        return super().vector_field(t, s, p.replace(lam=p.lam + p.beta ** 2 - 0.25, nu=p.nu + p.beta))


class SnicParams(AbstractParams):
    mu: float = 1.25
    beta: float = 1.0


class SnicCycle(AbstractModel):
    """r' = r (1 − r²), θ' = μ − β cos θ: for μ > |β| a cycle on the unit circle of
    period 2π/√(μ² − β²), which blows up at the SNIC μ = β; the orbits of a fixed
    period T lie on μ² − β² = (2π/T)²."""

    name: ClassVar[str] = "snic_cycle"

    @property
    def state_names(self):
        return ("x", "y")

    def default_params(self):
        return SnicParams()

    def vector_field(self, t, s, p):
        x, y = s[0], s[1]
        r2 = x * x + y * y
        r = jnp.sqrt(r2)
        w = p.mu - p.beta * x / r
        return jnp.stack([(1.0 - r2) * x - w * y, (1.0 - r2) * y + w * x])


class SurgeParams(AbstractParams):
    R: float = 1.0
    omega: float = 1.0  # the oscillator's angular frequency: T = 2π/ω
    beta: float = 0.5
    gamma: float = 0.1
    kappa: float = 1.0  # how fast φ locks onto the orbit


class SurgingRoller(AbstractModel):
    """A Stuart–Landau oscillator (x, y) = (cos θ, sin θ), θ = ωt, and a wheel angle φ locked
    onto φ = θ + β sin θ + γ sin 2θ by the term κ sin(θ − φ + β y + 2γ x y), which vanishes on
    that orbit. The cycle winds once in φ for every (β, γ) and is stable (multipliers
    e^{−2T}, e^{−κT}); its velocity v = Rω(1 + β cos θ + 2γ cos 2θ) keeps its sign until
    min over θ reaches 0: at β = 1 + 2γ for 0 ≤ γ ≤ 1/6 (the minimum at θ = π). No
    bifurcation happens there: the curve only separates rolling from reversing."""

    name: ClassVar[str] = "surging_roller"
    rolls: ClassVar[bool] = True

    @property
    def state_names(self):
        return ("x", "y", "phi")

    @property
    def angle_indices(self):
        return (2,)

    def default_params(self):
        return SurgeParams()

    def _dphi(self, x, y, phi, p):
        psi = p.beta * y + 2.0 * p.gamma * x * y
        sin_rel = y * jnp.cos(phi) - x * jnp.sin(phi)  # sin(θ − φ) on the unit circle
        cos_rel = x * jnp.cos(phi) + y * jnp.sin(phi)
        lock = p.kappa * (sin_rel * jnp.cos(psi) + cos_rel * jnp.sin(psi))
        return p.omega * (1.0 + p.beta * x + 2.0 * p.gamma * (x * x - y * y)) + lock

    def vector_field(self, t, s, p):
        x, y, phi = s[0], s[1], s[2]
        r2 = x * x + y * y
        return jnp.stack([x * (1 - r2) - p.omega * y, y * (1 - r2) + p.omega * x, self._dphi(x, y, phi, p)])

    def velocity(self, y, p):
        return p.R * self._dphi(y[..., 0], y[..., 1], y[..., 2], p)

    def mean_velocity(self, y_start, y_end, duration, p):
        return p.R * (y_end[..., 2] - y_start[..., 2]) / duration


class IsolaParams(AbstractParams):
    mu: float = 0.0
    omega: float = 1.0


class IsolaOscillator(_RadialOscillator):
    """ż = g z + iω(1 + |z|²/2) z with g = 0.1 (1 − (μ/0.5)² − ((|z|² − 1)/0.5)²): its cycles
    are the circles |z|² = r² on the ellipse (μ/0.5)² + ((r² − 1)/0.5)² = 1 of the
    (μ, r²) plane, a closed branch (an isola) with folds at μ = ±0.5 (r² = 1), stable
    where r² > 1 (dg/dr² < 0), of period 2π / (ω (1 + r²/2)). The factor 0.1 keeps the
    unstable half's multipliers moderate, so single shooting stays well conditioned."""

    name: ClassVar[str] = "isola"

    def default_params(self):
        return IsolaParams()

    def growth(self, r2, p):
        return 0.1 * (1.0 - (p.mu / 0.5) ** 2 - ((r2 - 1.0) / 0.5) ** 2)

    def rotation(self, r2, p):
        return p.omega * (1.0 + 0.5 * r2)


class AllAngles(AbstractModel):
    """Two angles and nothing else: no coordinate to count actuator cycles on, refused by the loader."""

    name: ClassVar[str] = "all_angles"

    @property
    def state_names(self):
        return ("u", "v")

    @property
    def angle_indices(self):
        return (0, 1)

    def default_params(self):
        return OscillatorParams()

    def vector_field(self, t, s, p):
        return jnp.stack([jnp.ones_like(s[0]) * p.omega, jnp.ones_like(s[1]) * p.omega2])


class DoubleWellParams(AbstractParams):
    rate: float = 1.0  # how fast y relaxes


class DoubleWell(AbstractModel):
    """ẋ = x − x³, ẏ = −rate · y: the gradient flow of x⁴/4 − x²/2 + rate · y²/2, two stable
    rests at (±1, 0) (eigenvalues −2 and −rate) and a saddle at the origin. The basins are
    the half-planes x > 0 and x < 0, so from (1, 0) the smallest change of x that lands in
    the other rest's basin is exactly −1 (to just past x = 0), and no change of y alone
    leaves. Sampling box (−1, 1)² (the default): widths 2."""

    name: ClassVar[str] = "double_well"

    @property
    def state_names(self):
        return ("x", "y")

    def default_params(self):
        return DoubleWellParams()

    def vector_field(self, t, s, p):
        x, y = s[0], s[1]
        return jnp.stack([x - x ** 3, -p.rate * y])


class TiltedWellParams(AbstractParams):
    tilt: float = 0.0
    rate: float = 1.0


class TiltedWell(DoubleWell):
    """ẋ = tilt + x − x³, ẏ = −rate · y: the double well tilted. For |tilt| < 2/(3√3) two
    stable rests and a saddle between them at the middle root x_m of tilt + x − x³ = 0; the
    left rest's basin is x < x_m, so in the box (−1, 1)² it holds (1 + x_m)/2 of it. At
    tilt = 2/(3√3) = 0.3849 the left rest and the saddle meet at x = −1/√3 (a saddle-node)
    and beyond it only the right rest is left."""

    name: ClassVar[str] = "tilted_well"

    def default_params(self):
        return TiltedWellParams()

    def vector_field(self, t, s, p):
        x, y = s[0], s[1]
        return jnp.stack([p.tilt + x - x ** 3, -p.rate * y])


SADDLE_NODE_TILT = 2 / (3 * math.sqrt(3))
