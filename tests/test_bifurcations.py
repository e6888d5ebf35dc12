"""Equilibria, Hopf points, Hopf curves and first Lyapunov coefficients, checked
against independent methods: the hand-derived characteristic polynomial of
model A (Routh–Hurwitz, docs/bifurcations.md), finite differences, closed-form
normal forms."""

import json
import math
from typing import ClassVar

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.optimize import brentq

from phasejax.bifurcations import (
    find_equilibrium, first_lyapunov_coefficient, hopf_curve, hopf_points, hopf_test_function, off_mode,
)
from phasejax.cli import main
from phasejax.models import AbstractModel, AbstractParams, ParameterError

# -- model A by hand ------------------------------------------------------------


def characteristic_coefficients(a, eps, p):
    """c2, c1, c0 of det(λ − J) = λ³ + c2 λ² + c1 λ + c0 at model A's trivial
    fixpoint, with k = R a / 2 and e = ε a² / 2 (derivation: docs/bifurcations.md)."""
    k, e = p.R * a / 2.0, eps * a * a / 2.0
    return p.gamma * (1.0 - k) + e, p.gamma * e + p.omega2 * (1.0 - k), e * p.omega2


def hopf_eps_closed_form(a, p):
    """The roots e of c2 c1 = c0, a quadratic, Γ e² + (Γ²(1 − k) − Ω² k) e + Γ Ω² (1 − k)² = 0,
    as ε = 2e/a², keeping those with c1 > 0."""
    k = p.R * a / 2.0
    roots = np.roots([p.gamma, p.gamma**2 * (1 - k) - p.omega2 * k, p.gamma * p.omega2 * (1 - k) ** 2])
    eps = sorted(2.0 * r.real / a**2 for r in roots if abs(r.imag) < 1e-12 and r.real > 0)
    return [x for x in eps if characteristic_coefficients(a, x, p)[1] > 0]


@pytest.fixture(scope="module")
def rod_curve(fixed_rod):
    return hopf_curve(fixed_rod)


@pytest.fixture(scope="module")
def barrel_curve(barrel1):
    return hopf_curve(barrel1)


def test_hand_derived_polynomial_is_that_of_the_autodiff_jacobian(fixed_rod):
    p = fixed_rod.default_params()
    for a, eps in [(1.9, 0.25), (0.7, 1.3), (2.6, 0.02)]:
        eq = off_mode(fixed_rod, p.replace(a=a, eps=eps))
        assert np.poly(eq.jacobian)[1:] == pytest.approx(characteristic_coefficients(a, eps, p), rel=1e-12)
        c2, c1, c0 = characteristic_coefficients(a, eps, p)
        assert hopf_test_function(eq.eigenvalues) == pytest.approx(c0 - c1 * c2, rel=1e-10)


def test_routh_hurwitz_holds_along_the_whole_curve(rod_curve, fixed_rod):
    p = fixed_rod.default_params()
    assert len(rod_curve) > 50
    c2, c1, c0 = characteristic_coefficients(rod_curve.a, rod_curve.eps, p)
    assert np.all(c1 > 0)
    np.testing.assert_allclose(c2 * c1, c0, rtol=1e-9)
    np.testing.assert_allclose(rod_curve.omega**2, c1, rtol=1e-9)  # λ = ±iω, ω² = c1
    # it spans the box: from its bottom edge to its top edge, through the turn
    assert rod_curve.eps.min() == pytest.approx(0.001) and rod_curve.eps.max() == pytest.approx(3.0)


def test_curve_turns_back_at_a_min(rod_curve, fixed_rod):
    """With Γ = 2Ω the discriminant of the quadratic in e vanishes at k = 8/9, e = Ω/9:
    a = 16/(9R), ε = 2e/a², the smallest a with a Hopf point."""
    p = fixed_rod.default_params()
    assert rod_curve.turns_in == ("a",)
    a_turn, eps_turn = rod_curve.turning_points[0]
    assert a_turn == pytest.approx(16.0 / 9.0, abs=1e-9)
    assert eps_turn == pytest.approx(2.0 * math.sqrt(p.omega2) / 9.0 / (16.0 / 9.0) ** 2, abs=1e-8)
    assert rod_curve.a.min() >= a_turn - 1e-12


def test_hopf_points_at_a_1p9_match_closed_form(fixed_rod):
    p = fixed_rod.default_params()
    points = hopf_points(fixed_rod, p, "eps", 0.001, 3.0)
    expected = hopf_eps_closed_form(1.9, p)
    assert [pt.value for pt in points] == pytest.approx(expected, abs=1e-10)
    for pt in points:
        c2, c1, c0 = characteristic_coefficients(1.9, pt.value, p)
        assert pt.omega == pytest.approx(math.sqrt(c1), rel=1e-10)
        assert pt.lyapunov < 0 and pt.param == "eps" and pt.params.eps == pt.value


def test_hopf_points_at_eps_0p25_skip_the_neutral_saddle(fixed_rod):
    """ψ changes sign twice in a ∈ (0.1, 4): at a Hopf point (c1 > 0) and at a
    neutral saddle (c1 < 0, real pair ±μ), which is no Hopf point."""
    p = fixed_rod.default_params().replace(eps=0.25)

    def rh(a):
        c2, c1, c0 = characteristic_coefficients(a, 0.25, p)
        return c2 * c1 - c0

    a_hopf, a_saddle = brentq(rh, 1.7, 2.0, xtol=1e-15), brentq(rh, 2.1, 3.0, xtol=1e-15)
    assert characteristic_coefficients(a_saddle, 0.25, p)[1] < 0
    points = hopf_points(fixed_rod, p, "a", 0.1, 4.0)
    assert len(points) == 1
    assert points[0].value == pytest.approx(a_hopf, abs=1e-10)


def test_barrel_off_mode_has_the_hopf_points_of_model_a(fixed_rod, barrel1, rod_curve, barrel_curve):
    """The plane φ = π/2, φ' = 0 is invariant for the one-rod barrel, and on it the
    ball obeys model A with φ0 = π/2: Hopf points, ω and l1 coincide."""
    for param, lo, hi in [("eps", 0.001, 3.0), ("a", 0.1, 4.0)]:
        rod = hopf_points(fixed_rod, fixed_rod.default_params(), param, lo, hi)
        barrel = hopf_points(barrel1, barrel1.default_params(), param, lo, hi)
        assert len(rod) == len(barrel) > 0
        for r, b in zip(rod, barrel):
            assert (b.value, b.omega, b.lyapunov) == pytest.approx((r.value, r.omega, r.lyapunov), rel=1e-9)
            assert b.state[0] == pytest.approx(math.pi / 2) and b.state[2] == pytest.approx(-9.81 / 200.0)
    np.testing.assert_allclose(barrel_curve.a, rod_curve.a, atol=1e-9)
    np.testing.assert_allclose(barrel_curve.eps, rod_curve.eps, rtol=1e-9)


# -- equilibria -----------------------------------------------------------------


@pytest.mark.parametrize("name", ["fixed_rod", "barrel1", "barrel2"])
def test_off_mode_residual(name, request):
    model = request.getfixturevalue(name)
    eq = off_mode(model, model.default_params())
    assert eq.converged and eq.residual < 1e-12
    assert not eq.stable  # a = 1.9, ε = 0.25 is between the two Hopf points: the on mode oscillates
    if name == "barrel2":
        # a circle of equilibria: one zero eigenvalue (the restart below would
        # need the least-squares fallback, slow to compile; not worth the test time)
        assert np.min(np.abs(eq.eigenvalues)) < 1e-9
        return
    # from a perturbed guess Newton comes back to it
    rng = np.random.default_rng(1)
    again = find_equilibrium(model, model.default_params(), eq.state + 1e-3 * rng.standard_normal(model.dim))
    np.testing.assert_allclose(again.state, eq.state, atol=1e-10)
    assert again.converged and again.residual < 1e-12


def test_off_mode_stable_below_the_hopf_point(fixed_rod):
    p = fixed_rod.default_params().replace(phi0=0.4)
    eq = off_mode(fixed_rod, p.replace(eps=0.03))
    assert eq.stable and eq.state[0] == pytest.approx(-9.81 * math.sin(0.4) / 200.0)


def test_barrel_off_mode_eigenvalues(barrel1):
    """Against a central-difference Jacobian of the closed-form vector field, and the
    rolling pair against its closed form: A φ'' = −(m g²/Ω²) δφ − Ψ φ', with
    A = (1 + I_B/(M R²)) M R² + m (R² + x² + 2 R x), x = −g/Ω²."""
    p = barrel1.default_params()
    eq = off_mode(barrel1, p)
    f = lambda y: np.asarray(barrel1.vector_field(0.0, jnp.asarray(y), p))  # noqa: E731
    h = 1e-6
    fd = np.stack([(f(eq.state + h * e) - f(eq.state - h * e)) / (2 * h) for e in np.eye(5)], axis=1)
    np.testing.assert_allclose(eq.jacobian, fd, atol=1e-7)
    fd_eigs = np.sort_complex(np.linalg.eigvals(fd))
    np.testing.assert_allclose(np.sort_complex(eq.eigenvalues), fd_eigs, atol=1e-6)
    x = -p.g / p.omega2
    A = (1 + p.inertia_factor) * p.M * p.R**2 + p.m * (p.R**2 + x * x + 2 * p.R * x)
    rolling = np.roots([1.0, p.psi / A, p.m * p.g**2 / p.omega2 / A])
    for lam in rolling:
        assert np.min(np.abs(eq.eigenvalues - lam)) < 1e-10


# -- the first Lyapunov coefficient -------------------------------------------------


class NormalFormParams(AbstractParams):
    mu: float = 0.0
    omega: float = 1.7
    sigma: float = -0.6
    beta: float = 0.4
    kappa: float = 0.0  # 3-D version: coupling to a stable direction
    lam: float = 2.0


class NormalForm(AbstractModel):
    """ż = (μ + iω) z + (σ + iβ) z|z|² in (x, y) = (Re z, Im z): l1 = 2σ/ω at μ = 0.
    With `warp`, the same system in the coordinates u of x = u + Q(u) (a
    near-identity quadratic change, which leaves l1 unchanged but makes the
    second derivatives B nonzero, so the h20 and h11 terms are exercised)."""

    name: ClassVar[str] = "normal_form"
    warp: bool = False

    @property
    def state_names(self):
        return ("x", "y")

    def default_params(self):
        return NormalFormParams()

    @staticmethod
    def _base(s, p):
        x, y = s[0], s[1]
        r2 = x * x + y * y
        return jnp.stack([p.mu * x - p.omega * y + r2 * (p.sigma * x - p.beta * y),
                          p.omega * x + p.mu * y + r2 * (p.beta * x + p.sigma * y)])

    def vector_field(self, t, u, p):
        if not self.warp:
            return self._base(u, p)
        h = lambda u: u + jnp.stack([0.8 * u[0] * u[1] - 0.3 * u[1] ** 2, 0.5 * u[0] ** 2 + 0.9 * u[0] * u[1]])  # noqa: E731
        return jnp.linalg.solve(jax.jacfwd(h)(u), self._base(h(u), p))


class Slaved(AbstractModel):
    """ẋ = −ωy + x z, ẏ = ωx + y z, ż = −λ z + κ (x² + y²): on the centre manifold
    z = κ r²/λ + O(r⁴), so ṙ = κ r³/λ and l1 = 2κ/(λω) (the A⁻¹ B(q, q̄) term)."""

    name: ClassVar[str] = "slaved"

    @property
    def state_names(self):
        return ("x", "y", "z")

    def default_params(self):
        return NormalFormParams(kappa=0.7)

    def vector_field(self, t, s, p):
        x, y, z = s[0], s[1], s[2]
        return jnp.stack([p.mu * x - p.omega * y + x * z, p.omega * x + p.mu * y + y * z,
                          -p.lam * z + p.kappa * (x * x + y * y)])


@pytest.mark.parametrize("warp", [False, True])
@pytest.mark.parametrize("sigma", [-0.6, 0.45])
def test_lyapunov_normal_form(warp, sigma):
    model = NormalForm(warp=warp)
    p = model.default_params().replace(sigma=sigma)
    assert first_lyapunov_coefficient(model, p, np.zeros(2)) == pytest.approx(2 * sigma / p.omega, rel=1e-10)


def test_lyapunov_through_the_centre_manifold():
    model = Slaved()
    p = model.default_params()
    assert first_lyapunov_coefficient(model, p, np.zeros(3)) == pytest.approx(
        2 * p.kappa / (p.lam * p.omega), rel=1e-10)


def test_hopf_points_of_a_generic_model_and_parameter():
    """Any parameter field can be scanned; μ crosses at 0 with ω and l1 as set."""
    model = NormalForm(warp=True)
    points = hopf_points(model, model.default_params(), "mu", -1.0, 0.7, n_scan=21, guess=np.zeros(2))
    assert len(points) == 1
    pt = points[0]
    assert abs(pt.value) < 1e-10 and pt.omega == pytest.approx(1.7) and pt.kind == "supercritical"
    with pytest.raises(ParameterError, match="param = 'nu'"):
        hopf_points(model, model.default_params(), "nu", -1.0, 1.0)


def test_hopf_curve_of_a_generic_model_in_its_own_plane():
    """The normal form's Hopf curve in (μ, ω) is the line μ = 0, crossed at frequency ω
    with l1 = 2σ/ω; ω on a log axis (`log`) is resolved evenly in log ω, edge to edge."""
    model = NormalForm()
    p = model.default_params()
    curve = hopf_curve(model, p, ranges={"mu": (-1.0, 1.0), "omega": (0.5, 3.0)}, log=("omega",), step=0.1)
    assert curve.params == ("mu", "omega") and curve.turns_in == () and len(curve.turning_points) == 0
    mu, omega = curve.values["mu"], curve.values["omega"]
    assert np.all(np.isfinite(mu)) and len(curve) == len(mu) > 15
    np.testing.assert_allclose(mu, 0.0, atol=1e-10)
    assert curve.mu is mu  # a parameter's values read as an attribute too
    np.testing.assert_allclose(curve.omega, omega, rtol=1e-10)  # the crossing frequency is the parameter ω
    np.testing.assert_allclose(curve.lyapunov, 2 * p.sigma / omega, rtol=1e-8)
    assert sorted([omega[0], omega[-1]]) == pytest.approx([0.5, 3.0], rel=1e-12)
    steps = np.abs(np.diff(np.log(omega)))
    assert steps.max() <= 0.1 * (1 + 1e-9) and np.median(steps) == pytest.approx(0.1, rel=1e-6)
    with pytest.raises(AttributeError, match="its parameters: mu, omega"):
        curve.a  # noqa: B018


@pytest.mark.parametrize("ranges,log,named,allowed", [
    ({"mu": (-1.0, 1.0)}, None, "ranges = ('mu',)", "two parameters of NormalFormParams"),
    ({"mu": (-1.0, 1.0), "nu": (0.5, 3.0)}, None, "ranges = ('mu', 'nu')", "two parameters of NormalFormParams"),
    ({"mu": (-1.0, 1.0), "omega": (0.0, 3.0)}, ("omega",), "omega_range = (0.0, 3.0)", "0 < lo < hi (a log axis)"),
    ({"mu": (1.0, -1.0), "omega": (0.5, 3.0)}, None, "mu_range = (1.0, -1.0)", "two finite numbers lo < hi"),
    ({"mu": (-1.0, 1.0), "omega": (0.5, 3.0)}, ("nu",), "log = ('nu',)", "names of parameters"),
])
def test_hopf_curve_bad_box(ranges, log, named, allowed):
    with pytest.raises(ParameterError) as err:
        hopf_curve(NormalForm(), ranges=ranges, log=log)
    assert named in str(err.value) and allowed in str(err.value)


# -- the command line -------------------------------------------------------------


def run_cli(capsys, *args):
    with pytest.raises(SystemExit) as exit_info:
        main(["hopf", *args])
    out, err = capsys.readouterr()
    return exit_info.value.code, out, err


def test_cli_cuts_json(capsys, fixed_rod):
    code, out, _ = run_cli(capsys, "--model", "fixed_rod", "--a", "1.9", "--json")
    assert code == 0
    result = json.loads(out)
    assert set(result) == {"model", "a", "eps", "omega", "lyapunov"} and result["a"] == 1.9
    assert result["eps"] == sorted(result["eps"]) and len(result["eps"]) == len(result["omega"]) == 2
    assert result["eps"] == pytest.approx(hopf_eps_closed_form(1.9, fixed_rod.default_params()), abs=1e-10)
    code, out, _ = run_cli(capsys, "--model", "barrel1", "--eps", "0.25", "--a-range", "1", "3", "--json")
    result = json.loads(out)
    assert code == 0 and result["eps"] == 0.25 and len(result["a"]) == 1 and result["model"] == "barrel1"


def test_cli_curve_json_and_plot(capsys, tmp_path, rod_curve):
    png = tmp_path / "hopf.png"
    code, out, err = run_cli(capsys, "--model", "fixed_rod", "--curve", "--json", "--plot", str(png))
    assert code == 0 and "wrote" in err
    result = json.loads(out)
    assert set(result["curve"]) >= {"a", "eps"}
    np.testing.assert_allclose(result["curve"]["a"], rod_curve.a, atol=1e-12)
    assert result["turning_points"][0]["a"] == pytest.approx(16 / 9, abs=1e-9)
    assert png.read_bytes()[:4] == b"\x89PNG" and png.stat().st_size > 10_000


@pytest.mark.parametrize("args,named,allowed", [
    (["--model", "fixed_rod", "--a", "1.9", "--eps-range", "3", "0.1"], "--eps-range = 3 0.1", "0 < lo < hi"),
    (["--model", "fixed_rod", "--a", "1.9", "--eps", "0.2"], "--a / --eps", "exactly one of"),
    (["--model", "barrel2", "--a", "1.9"], "--model = 'barrel2'", "fixed_rod, barrel1"),
    (["--model", "fixed_rod", "--eps", "-1"], "--eps = -1.0", ">= 0"),
])
def test_cli_bad_input(capsys, args, named, allowed):
    code, out, err = run_cli(capsys, *args)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("phasejax: error: ")
    assert named in err and allowed in err
