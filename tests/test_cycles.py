"""Periodic orbits, Floquet multipliers and continuation, on systems with
known answers and on the barrel against brute-force integration and the
attractor catalogue."""

import json
import math

import jax.numpy as jnp
import numpy as np
import pytest
from toy_models import DrivenPendulum, FlipCycle, IsolaOscillator, StuartLandau, SubcriticalHopf, TorusCycle

import phasejax
from phasejax.attractors import catalogue
from phasejax.cli import main
from phasejax.cycles import (
    ContinuationOptions,
    ShootingOptions,
    continue_orbit,
    find_entry,
    floquet,
    orbit_samples,
    seed_orbit,
    shoot,
)
from phasejax.cycles import special


def test_stuart_landau_exact_cycle_period_and_multiplier():
    model = StuartLandau()
    p = model.default_params().replace(mu=0.7, omega=2.0)
    for segments in (1, 3):
        opts = ShootingOptions(n_segments=segments)
        orbit = shoot(model, p, [1.0, 0.2], 3.0, options=opts)
        assert orbit.converged
        assert np.hypot(*orbit.state) == pytest.approx(math.sqrt(0.7), abs=1e-9)
        assert orbit.period == pytest.approx(math.pi, abs=1e-9)
        fl = floquet(model, p, orbit, opts)
        assert fl.trivial_error < 1e-9
        # radial linearisation r' = μr − r³ at r² = μ: rate −2μ
        assert fl.nontrivial[0].real == pytest.approx(math.exp(-2 * 0.7 * math.pi), rel=1e-7)
        assert fl.stable


def test_driven_pendulum_rotation_matches_long_integration():
    model = DrivenPendulum()
    p = model.default_params()
    long = phasejax.integrate(model, p, np.array([0.0, 0.0]), t1=200.0, window=50.0, save_dt=0.01,
                              solver=phasejax.Solver(method="dopri8", rtol=1e-12, atol=1e-12))
    settled = long.final_state
    rotations = (long.window[-1, 0] - long.window[0, 0]) / (2 * math.pi)
    period_guess = 50.0 / rotations
    orbit = shoot(model, p, settled, period_guess * 1.05, winding=1)
    assert orbit.converged and orbit.winding == 1
    assert orbit.period == pytest.approx(period_guess, rel=5e-3)  # a window of 50 s holds a fractional turn
    # the long integration ended on the orbit: the phase condition puts y0 at that very point
    assert np.max(np.abs(orbit.state - settled)) < 1e-8
    # integrating on for 20 shot periods lands 20 turns further at the same point
    later = phasejax.integrate(model, p, settled, t1=20 * orbit.period,
                               solver=phasejax.Solver(method="dopri8", rtol=1e-12, atol=1e-12)).final_state
    assert np.max(np.abs(later - settled - np.array([40 * math.pi, 0.0]))) < 1e-7
    fl = floquet(model, p, orbit)
    assert fl.nontrivial[0].real == pytest.approx(math.exp(-p.damping * orbit.period), rel=1e-7)


def test_monodromy_from_the_shooting_jacobian_is_the_integrated_one():
    """The continuation takes M from the diagonal blocks of DF; `monodromy` integrates the
    variational equations segment by segment: the same M, and the exact multiplier."""
    import jax

    from phasejax.cycles.floquet import monodromy, monodromy_from_jacobian
    from phasejax.cycles.shooting import angle_shift, jax_params, pack, return_residual, vector_field_at

    model = StuartLandau()
    p = model.default_params().replace(mu=0.7, omega=2.0)
    for segments in (1, 3):
        opts = ShootingOptions(n_segments=segments)
        orbit = shoot(model, p, [1.0, 0.2], 3.0, options=opts)
        jp = jax_params(p)
        f = vector_field_at(model, jnp.asarray(orbit.state), jp)
        Fu = jax.jacfwd(lambda u: return_residual(model, opts, u, jp, angle_shift(model, 0), jnp.asarray(orbit.state),
                                                  f / jnp.linalg.norm(f)))(pack(orbit.segments, orbit.period))
        M = np.asarray(monodromy_from_jacobian(np.asarray(Fu), model.dim))
        assert np.max(np.abs(M - monodromy(model, p, orbit, opts))) < 1e-12
        mu = np.sort(np.abs(np.linalg.eigvals(M)))
        assert mu[0] == pytest.approx(math.exp(-2 * 0.7 * math.pi), rel=1e-7) and mu[1] == pytest.approx(1.0, abs=1e-9)


def test_with_value_replaces_one_field_as_tree_at_does():
    import equinox as eqx

    from phasejax.cycles._extended import with_value

    model = StuartLandau()
    p = model.default_params().replace(mu=0.7, omega=2.0)
    for field in p.field_names():
        ours, reference = with_value(p, field, jnp.asarray(-3.0)), eqx.tree_at(lambda q: getattr(q, field), p,
                                                                               jnp.asarray(-3.0))
        assert type(ours) is type(reference)
        assert {k: float(getattr(ours, k)) for k in p.field_names()} == \
            {k: float(getattr(reference, k)) for k in p.field_names()}
        assert float(getattr(ours, field)) == -3.0

    class WithStatic(eqx.Module):  # a static field is no leaf: it is not mistaken for one
        x: float
        y: float
        n: int = eqx.field(static=True, default=1)

    q = with_value(WithStatic(0.5, 2.0), "y", jnp.asarray(7.0))
    assert (float(q.x), float(q.y), q.n) == (0.5, 7.0, 1)
    with pytest.raises(Exception):  # noqa: B017  (as eqx.tree_at: a static field cannot be replaced)
        with_value(WithStatic(0.5, 2.0), "n", jnp.asarray(7.0))


@pytest.fixture(scope="module")
def rolling11(barrel1, barrel1_catalogue):
    return seed_orbit(barrel1, barrel1.default_params(), "1:1", cat=barrel1_catalogue)


def test_barrel_cycles_agree_with_the_catalogue(barrel1, barrel1_catalogue, rolling11):
    p = barrel1.default_params()
    for mode, orbit in (("1:1", rolling11), ("1:3", seed_orbit(barrel1, p, "1:3", cat=barrel1_catalogue)),
                        ("0:1", seed_orbit(barrel1, p, "0:1", cat=barrel1_catalogue))):
        entry = find_entry(barrel1_catalogue, mode)
        assert orbit.converged and orbit.winding == entry.p
        assert orbit.period == pytest.approx(entry.period, rel=1e-4)
        assert orbit.mean_velocity(barrel1) == pytest.approx(entry.mean_velocity, rel=1e-4)


def test_barrel_floquet_verdict_agrees_with_brute_force(barrel1, rolling11):
    p = barrel1.default_params()
    fl = floquet(barrel1, p, rolling11)
    assert fl.stable and fl.trivial_error < 1e-9
    mu = fl.nontrivial[0]
    assert abs(mu.imag) < 1e-12 and 0.3 < mu.real < 0.9  # the slowest direction is real
    vec = np.real(np.linalg.eig(fl.monodromy)[1][:, np.argmin(np.abs(np.linalg.eigvals(fl.monodromy) - mu))])
    delta = 1e-6
    shift = np.zeros(barrel1.dim)
    shift[0] = 2 * math.pi
    # perturb along the eigenvector and watch, with an independent integrator run
    solver = phasejax.Solver(method="dopri8", rtol=1e-13, atol=1e-13)
    ks = np.array([1, 2, 3])
    starts = np.stack([rolling11.state + delta * vec] * 3)
    ends = [phasejax.integrate(barrel1, p, starts[i], t1=k * rolling11.period, solver=solver).final_state
            for i, k in enumerate(ks)]
    for k, end in zip(ks, ends):
        deviation = end - rolling11.state - k * shift
        assert np.linalg.norm(deviation) / delta == pytest.approx(abs(mu.real) ** k * np.linalg.norm(vec), rel=2e-3)
    # random kicks die out, as the verdict says: the return error after n periods,
    # |Φ_{(n+1)T}(y) − Φ_{nT}(y) − 2π e_φ|, shrinks like μ^n (the phase shift
    # along the orbit stays: that is the trivial multiplier)
    rng = np.random.default_rng(1)
    kicked = rolling11.state + 1e-3 * rng.standard_normal((4, barrel1.dim))
    returns = []
    for n in (5, 10):
        at_n = phasejax.integrate(barrel1, p, kicked, t1=n * rolling11.period, solver=solver).final_state
        after = phasejax.integrate(barrel1, p, at_n, t1=rolling11.period, solver=solver).final_state
        returns.append(np.max(np.abs(after - at_n - shift)))
    assert returns[1] < 1e-5 and returns[1] / returns[0] == pytest.approx(fl.max_multiplier ** 5, rel=0.3)


def test_fold_of_the_subcritical_hopf_normal_form():
    model = SubcriticalHopf()
    p = model.default_params()  # μ = −0.1: cycles at r² = (1 ± √0.6)/2
    r_outer = math.sqrt((1 + math.sqrt(1 + 4 * p.mu)) / 2)
    orbit = shoot(model, p, [r_outer * 1.02, 0.0], 6.0, options=ContinuationOptions().shooting)
    branch = continue_orbit(model, p, orbit, "mu", (-0.5, 0.3))
    assert branch.stop_reasons == {"down": "amplitude_vanished", "up": "parameter_bound"}
    folds = [s for s in branch.special_points if s.type == "fold"]
    assert len(folds) == 1 and len(branch.special_points) == 1
    fold = folds[0]
    assert fold.value == pytest.approx(-0.25, abs=1e-9)
    assert np.hypot(*fold.state) ** 2 == pytest.approx(0.5, abs=1e-5)
    assert fold.period == pytest.approx(2 * math.pi, abs=1e-8)
    for pt in branch.points:
        r2 = pt.state[0] ** 2 + pt.state[1] ** 2
        assert pt.value + r2 - r2 * r2 == pytest.approx(0.0, abs=1e-8)
        assert pt.period == pytest.approx(2 * math.pi, abs=1e-8)
        exact = math.exp(2 * math.pi * (2 * r2 - 4 * r2 * r2))
        assert np.delete(pt.multipliers, pt.trivial)[0].real == pytest.approx(exact, rel=1e-6, abs=1e-9)
        if abs(r2 - 0.5) > 1e-3:
            assert pt.stable == (r2 > 0.5)
    assert branch.points[-1].value == pytest.approx(0.3, abs=1e-12)  # ends exactly on the bound


class _FakePoint:
    def __init__(self, multipliers, trivial=0, tangent=(0.0, 1.0)):
        self.multipliers = np.asarray(multipliers, dtype=complex)
        self.trivial = trivial
        self.tangent = np.asarray(tangent)


def test_test_functions_change_sign_at_their_bifurcations():
    before, after = _FakePoint([1, -0.9, 0.2]), _FakePoint([1, -1.1, 0.2])
    assert np.sign(special.psi_pd(before)) != np.sign(special.psi_pd(after))
    assert np.sign(special.psi_ns(before)) == np.sign(special.psi_ns(after))
    inside = _FakePoint([1, 0.5 + 0.8j, 0.5 - 0.8j, 0.1])
    outside = _FakePoint([1, 0.7 + 0.8j, 0.7 - 0.8j, 0.1])
    assert np.sign(special.psi_ns(inside)) != np.sign(special.psi_ns(outside))
    assert np.sign(special.psi_pd(inside)) == np.sign(special.psi_pd(outside))
    assert special.is_torus(_FakePoint([1, 0.6 + 0.8j, 0.6 - 0.8j, 0.1]))
    assert not special.is_torus(_FakePoint([1, 2.0, 0.5, 0.1]))  # a neutral saddle


@pytest.mark.slow  # a barrel branch continued against its catalogue
def test_stable_barrel_branch_agrees_with_the_catalogue(barrel1, rolling11):
    p = barrel1.default_params()
    branch = continue_orbit(barrel1, p, rolling11, "eps", (0.2, 0.32),
                            options=ContinuationOptions(ds_max=0.1, shooting=ShootingOptions(max_newton=8)))
    assert branch.stop_reasons == {"down": "parameter_bound", "up": "parameter_bound"}
    assert all(pt.stable for pt in branch.points) and not branch.special_points
    for end in (branch.points[0], branch.points[-1]):
        cat = catalogue(barrel1, p.replace(eps=end.value), n_ic=64, seed=1)
        entry = find_entry(cat, "1:1")
        assert end.mean_velocity == pytest.approx(entry.mean_velocity, rel=1e-3)
    samples = orbit_samples(barrel1, p, rolling11, 32)
    assert np.all(np.abs(samples[:, 2]) < p.R)
    assert branch.points[0].value == 0.2 and branch.points[-1].value == pytest.approx(0.32, abs=1e-12)


def run_cli(capsys, *args):
    with pytest.raises(SystemExit) as exit_info:
        main(list(args))
    out, err = capsys.readouterr()
    return exit_info.value.code, out, err


def test_cycle_cli_json(capsys):
    code, out, _ = run_cli(capsys, "cycle", "--model", "barrel1", "--mode", "1:1", "--n-ic", "64", "--json")
    assert code == 0
    result = json.loads(out)
    assert set(result) >= {"model", "params", "label", "period", "mean_velocity", "state", "multipliers",
                           "trivial_multiplier_error", "stable"}
    assert result["label"] == "1:1" and result["stable"] is True
    assert result["mean_velocity"] == pytest.approx(3.3203, abs=1e-3)
    assert len(result["multipliers"]) == 5 and all(len(z) == 2 for z in result["multipliers"])
    assert result["trivial_multiplier_error"] < 1e-8


def test_continue_cli_json_and_plot(capsys, tmp_path):
    png = tmp_path / "branch.png"
    code, out, _ = run_cli(capsys, "continue", "--model", "barrel1", "--mode", "1:1", "--n-ic", "64", "--param",
                           "eps", "--range", "0.24", "0.26", "--json", "--plot", str(png))
    assert code == 0
    result = json.loads(out)
    assert set(result) >= {"model", "param", "label", "branch", "special_points", "stop_reason"}
    assert set(result["branch"]) >= {"eps", "period", "mean_velocity", "stable", "max_multiplier"}
    n = len(result["branch"]["eps"])
    assert n >= 2 and all(len(result["branch"][k]) == n for k in ("period", "mean_velocity", "stable"))
    assert min(result["branch"]["eps"]) == pytest.approx(0.24) and max(result["branch"]["eps"]) == pytest.approx(0.26)
    assert result["stop_reason"] == "down: parameter_bound; up: parameter_bound"
    assert png.stat().st_size > 10_000


@pytest.mark.parametrize("args,named,allowed", [
    (["--mode", "1:7"], "--mode = '1:7'", "one of the periodic modes found here"),
    (["--mode", "1:1", "--range", "0.3", "0.2"], "--range = 0.3 0.2", "LO < HI"),
    (["--mode", "1:1", "--range", "-0.1", "0.3"], "--range = -0.1 0.3", ">= 0"),
    (["--mode", "1:1", "--param", "zeta"], "--param = 'zeta'", "one of a, eps"),
])
def test_continue_cli_bad_input(capsys, args, named, allowed):
    code, out, err = run_cli(capsys, "continue", "--model", "barrel1", "--n-ic", "32", *args)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and named in err and allowed in err


def test_flow_map_derivative_in_time_is_the_vector_field(barrel1, rolling11):
    import jax

    from phasejax.cycles.shooting import jax_params
    from phasejax.flow import flow_map

    p = jax_params(barrel1.default_params())
    y0, T = jnp.asarray(rolling11.state), jnp.asarray(0.7)
    dT = jax.jacfwd(lambda T: flow_map(barrel1, p, y0, T))(T)
    expected = barrel1.vector_field(0.0, flow_map(barrel1, p, y0, T), p)
    assert np.max(np.abs(np.asarray(dT - expected))) < 1e-8


@pytest.mark.parametrize("model,kind", [(FlipCycle(), "period_doubling"),
                                        pytest.param(TorusCycle(), "torus", marks=pytest.mark.slow)],
                         ids=["flip", "torus"])
def test_period_doubling_and_torus_points_located(model, kind):
    p = model.default_params()
    orbit = shoot(model, p, [1.0, 0.0, 0.0, 0.0], 2 * math.pi, options=ContinuationOptions().shooting)
    branch = continue_orbit(model, p, orbit, "lam", (-0.3, 0.2), directions="up",
                            options=ContinuationOptions(ds_max=0.1))
    assert branch.stop_reason == "parameter_bound"
    assert [s.type for s in branch.special_points] == [kind]
    point = branch.special_points[0]
    assert point.value == pytest.approx(0.0, abs=1e-9)
    mu = np.delete(point.multipliers, np.argmin(np.abs(point.multipliers - 1.0)))
    critical = mu[np.argmin(np.abs(np.abs(mu) - 1.0))]
    if kind == "period_doubling":
        assert critical == pytest.approx(-1.0, abs=1e-8)
    else:
        assert abs(critical) == pytest.approx(1.0, abs=1e-8)
        assert abs(np.angle(critical)) == pytest.approx(2 * math.pi * (p.nu - 1), abs=1e-7)
    assert [pt.stable for pt in branch.points] == [pt.value < 0 for pt in branch.points]


def test_two_rod_barrel_cycle(barrel2):
    """Shooting in 8 dimensions from a rounded guess of the 1:3 mode at ε = 1
    (what `phasejax cycle --model barrel2 --eps 1 --mode 1:3` starts from)."""
    p = barrel2.default_params().replace(eps=1.0)
    guess = [5.436, 3.93, 0.0, 3.78, -0.065, 0.421, 3.016, -0.043]
    orbit = shoot(barrel2, p, guess, 2.27, winding=1)
    assert orbit.converged
    assert orbit.period == pytest.approx(2.270684, abs=1e-5)
    assert orbit.mean_velocity(barrel2) == pytest.approx(2 * math.pi / orbit.period)
    fl = floquet(barrel2, p, orbit)
    assert fl.trivial_error < 1e-9 and fl.stable and len(fl.multipliers) == 8


@pytest.mark.slow  # a whole branch continued
def test_on_mode_branch_of_the_fixed_rod_ends_at_the_hopf_point(fixed_rod):
    """The 0:1 cycle of model A, continued down in ε, shrinks onto the off mode
    where phasejax.bifurcations puts its Hopf point."""
    from phasejax.bifurcations import hopf_points

    p = fixed_rod.default_params()
    orbit = seed_orbit(fixed_rod, p, "0:1", n_ic=32, options=ContinuationOptions().shooting)
    branch = continue_orbit(fixed_rod, p, orbit, "eps", (0.01, 0.25), directions="down")
    assert branch.stop_reason == "amplitude_vanished"
    assert all(pt.stable for pt in branch.points)
    (hopf,) = hopf_points(fixed_rod, p, "eps", 0.01, 0.25)
    end = branch.points[0]
    assert end.amplitude < 0.03 and 0 < end.value - hopf.value < 1e-3
    assert end.period == pytest.approx(hopf.period, rel=1e-3)


@pytest.mark.slow  # an isola continued round
def test_an_isola_is_followed_once_round():
    """The cycles of `IsolaOscillator` lie on an ellipse of the (μ, r²) plane: continued from
    μ = 0.2 the branch comes back to its start (`closed_loop`), once round, through exactly
    its two folds at μ = ±0.5, every point on the ellipse with the closed-form period."""
    model = IsolaOscillator()
    p = model.default_params().replace(mu=0.2)
    r2 = 1 + 0.5 * math.sqrt(1 - (0.2 / 0.5) ** 2)
    orbit = shoot(model, p, [math.sqrt(r2), 0.0], 2 * math.pi / (1 + r2 / 2), options=ContinuationOptions().shooting)
    branch = continue_orbit(model, p, orbit, "mu", (-1.0, 1.0))
    assert branch.stop_reasons == {"down": "closed_loop", "up": "closed_loop"}
    folds = sorted(s.value for s in branch.special_points if s.type == "fold")
    assert folds == pytest.approx([-0.5, 0.5], abs=1e-7) and len(branch.special_points) == 2
    angle = []
    for pt in branch.points:
        r2 = pt.state[0] ** 2 + pt.state[1] ** 2
        assert (pt.value / 0.5) ** 2 + ((r2 - 1) / 0.5) ** 2 == pytest.approx(1.0, abs=1e-7)
        assert pt.period == pytest.approx(2 * math.pi / (1 + r2 / 2), rel=1e-8)
        angle.append(math.atan2(r2 - 1, pt.value))
    # once round: the angle on the ellipse advances by 2π in all (to within one step)
    turned = np.sum(np.abs(np.diff(np.unwrap(angle))))
    assert 2 * math.pi - 0.5 < turned < 2 * math.pi + 0.5


@pytest.mark.slow  # ~25 s: shooting and continuing a cycle of the two-rod barrel
def test_a_closed_loop_lists_each_special_point_once(barrel2):
    """The two-rod barrel's 1:2 isola at a = 1.9 (docs/modes.md, Fig. 8): started at
    ε = 0.5, 0.0026 above a torus point, the first step down crosses that torus point and
    so does the step that closes the loop. Each of its four special points (folds at
    ε = 0.4465 and 0.5162, torus points at 0.4554 and 0.4974) is listed once."""
    p = barrel2.default_params().replace(a=1.9, eps=0.5)
    state = [3.377393, 1.7964328, 0.0681333, 4.3527297, -0.0787447, 0.653268, 0.5476223, 0.0200412]
    orbit = shoot(barrel2, p, state, 1.9668768, 1, options=ContinuationOptions().shooting)
    assert orbit.converged
    # Δs up to 0.1, as `phasejax continue` steps: with 0.25 the closing step ends short of it
    branch = continue_orbit(barrel2, p, orbit, "eps", (0.3, 1.6), options=ContinuationOptions(ds_max=0.1))
    assert branch.stop_reasons["down"] == "closed_loop"
    found = sorted((s.type, round(s.value, 4)) for s in branch.special_points)
    assert found == [("fold", 0.4465), ("fold", 0.5162), ("torus", 0.4554), ("torus", 0.4974)]
    # between the torus points no cycle of the isola is stable; beyond each, one side is
    between = [pt.stable for pt in branch.points if 0.4564 < pt.value < 0.4964]
    assert between and not any(between)
    assert any(pt.stable for pt in branch.points if pt.value > 0.4974)
    assert any(pt.stable for pt in branch.points if pt.value < 0.4554)
