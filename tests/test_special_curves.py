"""Two-parameter continuation of special points of cycle branches: normal forms
with the curves in closed form, re-verification by one-parameter continuation
(on a normal form and on the barrel), and the command line."""

import dataclasses
import json
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from toy_models import FlipCycle2, FoldOfCycles, FoldParams, SnicCycle, SurgingRoller, TorusCycle2

from phasejax.cli import main
from phasejax.cycles import (
    Branch,
    ContinuationOptions,
    CurveOptions,
    ShootingOptions,
    SpecialPoint,
    continue_orbit,
    continue_special_point,
    relocate,
    shoot,
    special_point_curves,
)
from phasejax.cycles import augmented
from phasejax.cycles import curves as curves_module
from phasejax.cycles.curves import reversal_points, rolling_margin

SH = ShootingOptions(rtol=1e-9, atol=1e-9, max_newton=8)
COPTS = ContinuationOptions(ds=0.05, ds_max=0.1, shooting=SH)
CURVE = CurveOptions(shooting=SH, max_steps=40)
#: re-verification at the toys' own tolerance (shares the one-parameter compilation)
RELOCATE = ContinuationOptions(ds=0.01, ds_max=0.02, max_steps=30, shooting=SH)


def _branch(model, p, state, period, param, bounds, **kw):
    orbit = shoot(model, p, state, period, options=SH)
    assert orbit.converged
    return continue_orbit(model, p, orbit, param, bounds, options=dataclasses.replace(COPTS, **kw))


def _exact_point(model, p, kind, value, critical):
    """The special point of the unit-circle cycle at λ = value, from its closed form."""
    mu = np.array([1.0, *critical, math.exp(-4 * math.pi)], dtype=complex)
    return SpecialPoint(kind, value, np.array([1.0, 0.0, 0.0, 0.0]), 2 * math.pi, None, mu, 1.0, 1.0, 0.0, 0.0,
                        stable_before=True, stable_after=False)


@pytest.fixture(scope="module")
def fold_curve():
    model = FoldOfCycles()
    p = model.default_params().replace(mu=-0.1, beta=1.0)
    r = math.sqrt((1 + math.sqrt(1 - 0.4)) / 2)
    branch = _branch(model, p, [r, 0.0], 2 * math.pi, "mu", (-0.5, 0.2))
    fold = next(s for s in branch.special_points if s.type == "fold")
    return model, p, branch, continue_special_point(model, p, branch, fold, "beta", (0.5, 1.6), (-1.0, 0.2),
                                                    options=CURVE)


def test_fold_curve_of_the_normal_form_is_mu_equals_minus_beta_squared_over_four(fold_curve):
    model, p, branch, c = fold_curve
    mu, beta = c.values["mu"], c.values["beta"]
    assert c.type == "fold" and c.params == ("mu", "beta")
    assert c.stop_reason == "down: parameter_bound; up: parameter_bound"
    assert beta.min() == pytest.approx(0.5) and beta.max() == pytest.approx(1.6)
    assert np.all(np.diff(beta) > 0)  # ordered along the curve, from its β-decreasing end
    assert np.max(np.abs(mu + beta ** 2 / 4)) < 1e-8
    r2 = c.Z[:, 0] ** 2 + c.Z[:, 1] ** 2  # the phase condition puts y0 on the cycle
    assert np.max(np.abs(r2 - beta / 2)) < 1e-8
    assert np.max(np.abs(c.period - 2 * math.pi)) < 1e-7
    assert c.bounds_stability  # the outer cycle is stable, the inner one not
    assert c.met == []
    out = c.as_dict()
    json.dumps(out, allow_nan=False)
    assert set(out) >= {"type", "label", "mu", "beta", "period", "stop_reason", "bounds_stability"}


class _NamedFoldParams(FoldParams):
    units = {"beta": "1/s"}
    long_names = {"beta": "cubic coefficient β", "mu": "growth rate μ"}


class _NamedFold(FoldOfCycles):
    log_scaled_params = ("beta",)

    def default_params(self):
        return _NamedFoldParams()


def test_curve_and_branch_figures_name_their_axes_by_the_model(fold_curve):
    """The parameter axes take the model's long names and units (`AbstractParams.label`),
    a log-scaled parameter (`log_scaled_params`) goes on a log x axis; without a model,
    the bare field names on linear axes."""
    import matplotlib.pyplot as plt

    from phasejax.plotting.branches import plot_branch
    from phasejax.plotting.curves import plot_curves

    _, _, branch, curve = fold_curve
    assert curve.params == ("mu", "beta")
    named = plot_curves([curve], model=_NamedFold()).axes[0]
    assert (named.get_xlabel(), named.get_ylabel(), named.get_xscale()) == \
        ("cubic coefficient β (1/s)", "growth rate μ", "log")
    plain = plot_curves([curve]).axes[0]
    assert (plain.get_xlabel(), plain.get_ylabel(), plain.get_xscale()) == ("mu", "beta", "linear")
    assert plot_branch(branch, model=_NamedFold()).axes[0].get_xlabel() == "growth rate μ"
    plt.close("all")


def test_fold_curve_reverified_by_one_parameter_continuation(fold_curve):
    model, p, branch, c = fold_curve
    for k in (len(c.period) // 4, 3 * len(c.period) // 4):
        found = relocate(model, p, c, k, options=RELOCATE)
        assert found is not None and found.type == "fold"
        assert found.value == pytest.approx(c.values["mu"][k], abs=1e-6)
        assert found.value == pytest.approx(-c.values["beta"][k] ** 2 / 4, abs=1e-6)


@pytest.mark.slow  # the bordered solve differentiated both ways
@pytest.mark.parametrize("kind", ["fold", "period_doubling"])
def test_scalar_border_jacobian_equals_forward_mode_through_the_bordered_solve(fold_curve, kind):
    """The fold and period-doubling systems differentiate g by dg = −wᵀ(dA)v; forward mode
    through the bordered linear solve (`_H_bordered`) is the independent reference."""
    model, p, branch, c = fold_curve
    Z = c.Z[len(c.Z) // 2]
    curve_type = augmented.CURVE_CLASSES[kind]
    curve = curves_module._Curve(model, p, curve_type, ("mu", "beta"), 0, Z, float(c.period[0]), CURVE)
    args, Zj = curve.args(), jnp.asarray(Z)
    by_identity = np.asarray(jax.jacfwd(lambda Z: curve_type.residual(model, SH, curve.fields, Z, args))(Zj))
    through_solve = np.asarray(jax.jacfwd(
        lambda Z: augmented._H_bordered(curve_type, model, SH, curve.fields, Z, args))(Zj))
    assert by_identity.shape == (Z.size - 1, Z.size)
    assert np.abs(by_identity[-1]).max() > 1e-3  # the test function's row is not trivially zero
    np.testing.assert_allclose(by_identity, through_solve, rtol=0, atol=1e-10)


def test_corrector_does_not_evaluate_far_from_its_predictor():
    """An iterate outside the trust region gets the constant residual without H being
    evaluated (H here is NaN everywhere); inside, H's value is returned."""
    Z_pred = jnp.array([1.0, -2.0, 0.5])
    poisoned = lambda Z: jnp.full(2, jnp.nan) * Z[0]  # noqa: E731
    far = Z_pred.at[1].add(-3.5)  # |ΔZ_1| = 3.5 > 1 + |−2|
    inside = Z_pred.at[1].add(-2.9)
    assert np.all(np.asarray(augmented._within_trust(poisoned, far, Z_pred)) == 1e10)
    assert np.all(np.isnan(np.asarray(augmented._within_trust(poisoned, inside, Z_pred))))
    assert np.all(np.asarray(augmented._within_trust(poisoned, Z_pred.at[0].set(jnp.nan), Z_pred)) == 1e10)


@pytest.mark.slow  # a period-doubling curve traced
def test_period_doubling_curve_of_the_flip_cycle():
    model = FlipCycle2()
    p = model.default_params().replace(lam=-0.2, beta=0.3)
    # the period doubling of the one-parameter branch (tested in tests/test_cycles.py), in closed form
    pd = _exact_point(model, p, "period_doubling", -math.sin(0.3), [-1.0, -math.exp(-2 * math.pi)])
    branch = Branch("lam", None, [], [pd], "", winding=0)
    c = continue_special_point(model, p, branch, pd, "beta", (-0.8, 0.8), (-1.0, 1.0), options=CURVE)
    lam, beta = c.values["lam"], c.values["beta"]
    assert c.stop_reason == "down: parameter_bound; up: parameter_bound"
    assert beta.min() == pytest.approx(-0.8) and beta.max() == pytest.approx(0.8)
    assert np.max(np.abs(lam + np.sin(beta))) < 1e-8
    assert np.max(np.abs(c.period - 2 * math.pi)) < 1e-7
    k = len(lam) // 3
    found = relocate(model, p, c, k, options=RELOCATE)
    assert found is not None and found.value == pytest.approx(lam[k], abs=1e-6)


@pytest.mark.slow  # a torus curve traced
def test_torus_curve_with_its_rotation_kappa():
    model = TorusCycle2()
    p = model.default_params().replace(lam=-0.2, beta=0.0)  # torus at λ = 1/4; ν + β ∈ (1, 1.5) below
    z = np.exp(2j * math.pi * p.nu)
    ns = _exact_point(model, p, "torus", 0.25, [z, np.conj(z)])
    branch = Branch("lam", None, [], [ns], "", winding=0)
    c = continue_special_point(model, p, branch, ns, "beta", (-0.25, 0.15), (-1.0, 1.0), options=CURVE)
    lam, beta, kappa = c.values["lam"], c.values["beta"], c.Z[:, -1]
    assert c.stop_reason == "down: parameter_bound; up: parameter_bound"
    assert np.max(np.abs(lam - (0.25 - beta ** 2))) < 1e-8
    assert np.max(np.abs(kappa - np.cos(2 * math.pi * (p.nu + beta)))) < 1e-7
    k = len(lam) // 3
    found = relocate(model, p, c, k, options=RELOCATE)
    assert found is not None and found.value == pytest.approx(lam[k], abs=1e-6)


@pytest.mark.slow  # a branch to its period blow-up, then a curve
def test_period_blowup_end_continued_at_fixed_period():
    model = SnicCycle()
    p = model.default_params()
    branch = _branch(model, p, [1.0, 0.0], 2 * math.pi / math.sqrt(1.25 ** 2 - 1), "mu", (1.0, 2.0),
                     max_period=30.0)
    assert branch.stop_reasons["down"] == "period_blowup"
    curves = special_point_curves(model, p, branch, "beta", (0.5, 1.5), (1.0, 2.0), options=CURVE)
    assert [c.type for c in curves] == ["period_blowup"]
    c = curves[0]
    mu, beta = c.values["mu"], c.values["beta"]
    assert np.all(c.period == c.period[0]) and c.period[0] > 30.0
    assert np.max(np.abs(mu ** 2 - beta ** 2 - (2 * math.pi / c.period[0]) ** 2)) < 1e-9
    assert beta.max() == pytest.approx(1.5) and "parameter_bound" in c.stop_reason


@pytest.mark.slow  # a reversal curve traced
def test_reversal_curve_of_the_surging_roller_is_beta_equals_one_plus_two_gamma():
    """The surging roller's cycle winds once for every β, with v = 1 + β cos θ + 2γ cos 2θ:
    its minimum 1 − β + 2γ (at θ = π, half a period after the state at θ = 0) reaches 0 at
    β = 1 + 2γ for γ ≤ 1/6, with no bifurcation. The branch in β brackets the sign change of
    the sampled minimum; the tangency system corrects it onto the curve and follows it in γ."""
    model = SurgingRoller()
    p = model.default_params().replace(beta=0.8, gamma=0.1)
    orbit = shoot(model, p, [1.0, 0.0, 0.0], 2 * math.pi, 1, options=SH)
    branch = continue_orbit(model, p, orbit, "beta", (0.5, 1.6), options=COPTS)
    assert branch.winding == 1 and not branch.special_points and all(pt.stable for pt in branch.points)
    margin, _ = rolling_margin(model, p, branch, SH)
    beta = branch.column("value")
    c = np.clip(-beta / 0.8, -1.0, 1.0)  # cos θ at the minimum of 1 − 2γ + β c + 4γ c², γ = 0.1
    np.testing.assert_allclose(margin, 0.8 + beta * c + 0.4 * c ** 2, atol=2e-3)
    np.testing.assert_allclose(margin[beta >= 0.8], 1.2 - beta[beta >= 0.8], atol=1e-6)  # θ = π is a sample
    (point,) = reversal_points(model, p, branch, SH)
    assert point.rolling_side == -1 and point.stable_before != point.stable_after
    curve = continue_special_point(model, p, branch, point, "gamma", (0.0, 0.15), options=CURVE)
    assert curve.stop_reasons == {"down": "parameter_bound", "up": "parameter_bound"}
    assert curve.bounds_stability
    assert curve.origin.value == pytest.approx(1.2, abs=1e-9)
    assert curve.origin.time == pytest.approx(math.pi, abs=1e-6)
    gamma, beta = curve.values["gamma"], curve.values["beta"]
    assert gamma.min() == pytest.approx(0.0) and gamma.max() == pytest.approx(0.15)
    np.testing.assert_allclose(beta, 1 + 2 * gamma, atol=1e-8)


def test_branch_point_is_reported_not_supported(fold_curve):
    model, p, branch, _ = fold_curve
    bp = SpecialPoint("branch_point", -0.2, np.array([0.9, 0.0]), 2 * math.pi, None, np.array([1.0, 1.0]), 1.0,
                      0.9, 1e-5, 0.0, stable_before=True, stable_after=False)
    c = continue_special_point(model, p, branch, bp, "beta", (0.5, 1.6))
    assert c.stop_reason.startswith("down: not_supported") and c.bounds_stability
    json.dumps(c.as_dict(), allow_nan=False)


# ---- the barrel: the fold of the 1:3 mode at ε = 0.18948214, a = 1.9, continued in a

FOLD_13 = dict(value=0.18948214415163336, period=3.0305680780228723,
               state=[4.242855082722178, 2.309212200321133, 0.19628362627351328, 0.6291867384244372,
                      0.010872538753850362])


@pytest.mark.slow  # the barrel's fold curve, re-verified by continuation
def test_barrel_fold_curve_reverified(barrel1):
    p = barrel1.default_params()
    fold = SpecialPoint("fold", FOLD_13["value"], np.array(FOLD_13["state"]), FOLD_13["period"], None,
                        np.ones(5), 1.0, 0.5, 1e-15, 0.0, stable_before=True, stable_after=False)
    branch = Branch("eps", "1:3", [], [fold], "", winding=1)
    c = continue_special_point(barrel1, p, branch, fold, "a", (1.85, 1.95), (0.005, 1.5),
                               options=CurveOptions(max_steps=4, ds_max=0.05))
    assert c.bounds_stability and c.stable_label == "1:3" and len(c.period) >= 5
    i0 = int(np.argmin(np.abs(c.values["a"] - 1.9)))
    assert c.values["eps"][i0] == pytest.approx(FOLD_13["value"], abs=1e-6)  # starts on the located fold
    # one-parameter continuations (default accuracy, 1e-11) at two other gains find the same fold
    for k in (0, len(c.period) - 1):
        found = relocate(barrel1, p, c, k)
        assert found is not None and found.type == "fold"
        assert abs(c.values["a"][k] - 1.9) > 1e-3
        assert found.value == pytest.approx(c.values["eps"][k], abs=1e-6)


def run_cli(capsys, *args):
    with pytest.raises(SystemExit) as exit_info:
        main(list(args))
    captured = capsys.readouterr()
    return exit_info.value.code, captured.out, captured.err


@pytest.mark.parametrize("args,named,allowed", [
    (["--curves", "eps"], "--curves = 'eps'", "not --param"),
    (["--curves", "zeta"], "--curves = 'zeta'", "one of a"),
    (["--range2", "1", "2"], "--range2 = 1.0 2.0", "needs --curves"),
    (["--curves", "a", "--range2", "2", "2.5"], "--range2 = 2.0 2.5", "containing a = 1.9"),
])
def test_continue_curves_cli_bad_input(capsys, args, named, allowed):
    code, out, err = run_cli(capsys, "continue", "--model", "barrel1", "--mode", "1:1", "--n-ic", "4",
                             "--param", "eps", *args)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and named in err and allowed in err
