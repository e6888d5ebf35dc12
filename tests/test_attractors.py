"""The attractor catalogue on systems with known answers, and on the barrel's
symmetries."""

import math

import jax

import phasejax
import numpy as np
import pytest

from phasejax.attractors import MappingOptions, catalogue
from phasejax.attractors.lyapunov import lyapunov_spectrum
from phasejax.attractors.mapping import largest_lyapunov
from phasejax.models import ParameterError
from toy_models import (Lorenz, LorenzParams, OscillatorParams, QuasiPeriodic, Roller, RollerParams, ShearedTorus,
                        StuartLandau)

SHORT = MappingOptions(t_transient=40.0, window=40.0, max_time=80.0, lyapunov_time=100.0)


def test_fixpoint():
    cat = catalogue(StuartLandau(), OscillatorParams(mu=-0.5), [[1.0, 0.5], [-2.0, 1.0]], options=SHORT)
    assert [a.kind for a in cat.attractors] == ["fixpoint"]
    np.testing.assert_allclose(cat.attractors[0].state, [0.0, 0.0], atol=1e-6)
    assert cat.n_nonrolling == 1 and cat.n_r == 0


def test_limit_cycle_of_known_period():
    p = OscillatorParams(mu=1.0, omega=2.0)
    cat = catalogue(StuartLandau(), p, [[0.1, 0.0], [2.0, -1.0], [0.0, 0.3]], options=SHORT)
    (cycle,) = cat.attractors
    assert (cycle.kind, cycle.label, cycle.count) == ("cycle", "0:1", 3)
    assert cycle.period == pytest.approx(math.pi, rel=1e-6)
    assert cycle.amplitude == pytest.approx(1.0, rel=1e-3)  # radius √μ
    assert cycle.basin_fraction == 1.0 and cycle.basin_fraction_se == 0.0


@pytest.mark.parametrize("harmonic,wiggle,label", [pytest.param(3.0, 0.0, "1:3", marks=pytest.mark.slow),
                                                     (1.0, 0.1, "1:1"), (5.0, 0.0, "1:5")])
def test_rotation_with_known_p_q(harmonic, wiggle, label):
    p = RollerParams(harmonic=harmonic, wiggle=wiggle)
    y0 = [[0.0, 0.0, 0.0, 0.0], [1.0, 3.0, 0.5, 0.0]]
    cat = catalogue(Roller(), p, y0, options=SHORT)
    (rot,) = cat.attractors
    assert (rot.kind, rot.label, rot.direction) == ("rolling", label, 1)
    assert rot.period == pytest.approx(math.pi, rel=1e-6)  # one revolution at φ' = 2
    assert rot.mean_velocity == pytest.approx(2.0, rel=1e-6)
    assert cat.n_r == 1


def test_reverse_rotation_has_negative_direction():
    cat = catalogue(Roller(), RollerParams(speed=-2.0, harmonic=1.0), [[0.0, 0.0, 0.0, 0.0]], options=SHORT)
    (rot,) = cat.attractors
    assert (rot.kind, rot.label, rot.direction) == ("rolling", "1:1", -1)
    assert rot.mean_velocity == pytest.approx(-2.0, rel=1e-6)


def test_quasiperiodic_orbit_is_not_a_cycle():
    cat = catalogue(QuasiPeriodic(), OscillatorParams(mu=1.0, omega=1.0), [[1.0, 0.0, 0.5, 0.5]], options=SHORT)
    (torus,) = cat.attractors
    assert torus.kind == "quasiperiodic" and torus.label is None and torus.period is None
    assert cat.n_nonrolling == 0


def test_a_sheared_torus_is_quasiperiodic_not_chaotic():
    """The displacement's one-off growth by ~c/2 = 200 while it turns onto the torus
    (ln 200 = 5.3 in the first second) averaged over the whole 100 s would read
    0.053 /s, past the chaos threshold 0.02: the estimate uses the later half only."""
    model, start = ShearedTorus(), np.array([[1.0, 0.0, 0.0, 1.0]])
    params = model.default_params().broadcast((1,))
    (lam,) = largest_lyapunov(model, params, start, SHORT)
    assert abs(lam) < 0.005
    (torus,) = catalogue(model, model.default_params(), start, options=SHORT).attractors
    assert torus.kind == "quasiperiodic"


def test_lorenz_exponent():
    """The Lorenz attractor's largest exponent is 0.906 /s (Sprott's value, to 3 digits)."""
    state = np.array([[-6.2, -9.0, 18.9]])  # near the attractor
    opts = MappingOptions(lyapunov_time=200.0)
    (lam,) = largest_lyapunov(Lorenz(), LorenzParams().broadcast((1,)), state, opts)
    assert lam == pytest.approx(0.906, rel=0.15)


def test_lorenz_is_chaotic():
    opts = MappingOptions(t_transient=20.0, window=20.0, max_time=40.0, lyapunov_time=40.0, save_dt=0.005)
    cat = catalogue(Lorenz(), LorenzParams(), [[1.0, 1.0, 20.0]], options=opts)
    assert [a.kind for a in cat.attractors] == ["chaotic"]


# --- the one-rod barrel at the paper's parameters ----------------------------

KNOWN_STARTS = {"1:1": [0.0, 4.0, 0.0, 0.0, 0.0], "1:3": [0.0, 2.0, 0.0, 0.0, 0.0], "0:1": [1.4, 0.0, -0.05, 0.0, 0.0]}


@pytest.fixture(scope="module")
def barrel_symmetry_catalogue(barrel1):
    """Each known start, its rod-flip image S(y0) and its mirror image P(y0)."""
    starts = np.array(list(KNOWN_STARTS.values()))
    flipped = np.asarray(jax.vmap(barrel1.rod_flip)(starts))
    mirrored = np.asarray(jax.vmap(barrel1.mirror)(starts))
    cat = catalogue(barrel1, barrel1.default_params(), np.concatenate([starts, flipped, mirrored]))
    return cat, len(starts)


def test_barrel_symmetry_related_starts(barrel_symmetry_catalogue):
    cat, n = barrel_symmetry_catalogue
    labels = cat.labels
    own, flipped, mirrored = labels[:n], labels[n:2 * n], labels[2 * n:]
    assert np.array_equal(own, flipped), "S-related starts must reach the same attractor"
    by_label = {cat.attractors[i].label: cat.attractors[i] for i in own}
    assert set(by_label) == set(KNOWN_STARTS)
    for i, j in zip(own, mirrored):
        a, b = cat.attractors[i], cat.attractors[j]
        assert a.symmetry_class == b.symmetry_class
        assert b.direction == -a.direction
    # the 0:1 mode is one attractor (rod vertical up or down is the same motion)
    assert sum(a.kind == "cycle" for a in cat.attractors) == 1
    assert cat.n_r == 2 and cat.n_nonrolling == 1 and cat.n_backforth == 0
    assert len(cat.attractors) == 5  # 1:1 ±, 1:3 ±, 0:1


@pytest.mark.parametrize("eps,expected", [
    (0.25, {("rolling", "1:1"), ("rolling", "1:3"), ("cycle", "0:1")}),          # the paper's case 2 (docs/model.md)
    (0.017, {("backforth_stationary", "0:3"), ("fixpoint", "0:0")}),             # §7.4
    (0.015, {("backforth_drifting", "1:1"), ("fixpoint", "0:0")}),               # §7.4
])
def test_paper_cases(barrel1, eps, expected):
    cat = catalogue(barrel1, barrel1.default_params().replace(eps=eps), n_ic=64, seed=3)
    found = {(a.kind, a.label) for a in cat.attractors if a.kind not in ("diverged", "unresolved")}
    assert found == expected
    for a in cat.attractors:  # every directed mode has its mirror twin in the same class
        if a.direction != 0 and a.count >= 3:
            twins = [b for b in cat.attractors if b.symmetry_class == a.symmetry_class and b is not a]
            assert [b.direction for b in twins] == [-a.direction]
            assert twins[0].mean_velocity == pytest.approx(-a.mean_velocity, rel=1e-3)
    assert sum(a.basin_fraction for a in cat.attractors) == pytest.approx(1.0)


def test_catalogue_grid_matches_cell_by_cell(barrel1):
    """One batch over a 1 × 2 grid gives each cell the catalogue computed alone
    from the same initial conditions."""
    from phasejax.attractors import catalogue_grid, default_box, sample_box

    params = barrel1.default_params().replace(eps=np.array([[0.25, 0.017]]))
    grid = catalogue_grid(barrel1, params, n_ic=12, seed=5)
    assert grid.shape == (1, 2)
    for c, eps in enumerate((0.25, 0.017)):
        cell_params = barrel1.default_params().replace(eps=eps)
        y0 = sample_box(barrel1, default_box(barrel1, cell_params), 12, [5, c])
        alone = catalogue(barrel1, cell_params, y0)
        got = grid[0, c]
        assert got.params["eps"] == eps
        assert [(a.kind, a.label, a.direction, a.count) for a in got.attractors] == \
            [(a.kind, a.label, a.direction, a.count) for a in alone.attractors]


def test_orbit_settling_along_a_multiplier_near_minus_one_keeps_its_fundamental_period(barrel1):
    # here trajectories still settling repeat better every second return than every
    # return: without the divisor reduction the 1:1 mode read 2:2 and the 1:3 mode 3:9
    params = barrel1.default_params().replace(a=1.9142857142857144, eps=0.358385887189059)
    cat = catalogue(barrel1, params, n_ic=64, seed=0,
                    options=MappingOptions(t_transient=150.0, window=50.0, max_time=800.0))
    rolling = {a.label for a in cat.attractors if a.kind == "rolling"}
    assert rolling == {"1:1", "1:3"} and cat.n_r == 2


def test_barrel_rocking_to_rest_is_a_fixpoint_not_a_cycle(barrel1):
    # the rod swings about the off mode, damped only by rolling friction (decay
    # ~0.06 /s): its tiny returns repeat to settle_tol while the swing still shrinks
    params = barrel1.default_params().replace(a=1.1959, eps=0.2921)
    cat = catalogue(barrel1, params, n_ic=64, seed=0,
                    options=MappingOptions(t_transient=150.0, window=50.0, max_time=800.0))
    assert [a.kind for a in cat.attractors] == ["fixpoint"]


def test_sharp_cycle_is_periodic_although_coarse_samples_blur_its_returns(barrel1):
    # the ball swings to 0.92 R: section points interpolated from 0.04 s samples
    # scatter by 2.5e-3 > settle_tol on the settled cycle; the fine second look sees it
    params = barrel1.default_params().replace(a=2.3, eps=0.25)
    cat = catalogue(barrel1, params, n_ic=64, seed=0, options=MappingOptions(
        t_transient=150.0, window=50.0, max_time=800.0, solver=phasejax.Solver(dt=0.02)))
    kinds = {a.kind for a in cat.attractors}
    assert "quasiperiodic" not in kinds and "chaotic" not in kinds
    drifting = [a for a in cat.attractors if a.kind == "backforth_drifting"]
    assert {a.label for a in drifting} == {"1:1"} and abs(abs(drifting[0].mean_velocity) - 3.2536) < 1e-3


# --- Lyapunov spectra from the tangent flow ------------------------------------

def test_lorenz_spectrum_sums_to_the_divergence():
    """Lorenz's divergence is −(σ + 1 + β) everywhere, so the three exponents sum to
    it exactly (up to RK4's O(dt⁴)); the largest is 0.906 /s, the middle one 0
    (the flow direction)."""
    p = LorenzParams()
    spec = lyapunov_spectrum(Lorenz(), p, [1.0, 1.0, 20.0], time=500.0, transient=20.0)
    divergence = -(float(p.sigma) + 1.0 + float(p.beta))
    assert spec.exponents.sum() == pytest.approx(divergence, rel=1e-4)
    assert spec.exponents[0] == pytest.approx(0.906, rel=0.1)
    assert abs(spec.exponents[1]) < 0.02
    assert np.all(np.diff(spec.exponents) <= 0) and spec.history.shape == (500, 3)


def test_torus_spectrum_is_two_zeros_and_the_radial_rates():
    """Two Stuart–Landau oscillators: a 2-torus with exponents (0, 0, −2μ, −2μ)."""
    spec = lyapunov_spectrum(QuasiPeriodic(), OscillatorParams(mu=1.0), [1.0, 0.0, 0.0, 1.0], time=200.0)
    np.testing.assert_allclose(spec.exponents, [0.0, 0.0, -2.0, -2.0], atol=0.02)


def test_lyapunov_spectrum_refuses_bad_input():
    with pytest.raises(ParameterError, match="k"):
        lyapunov_spectrum(Lorenz(), LorenzParams(), [1.0, 1.0, 20.0], k=4)
    with pytest.raises(ParameterError, match="state"):
        lyapunov_spectrum(Lorenz(), LorenzParams(), [1.0, 1.0])


@pytest.mark.slow  # two-rod tori followed to their class
def test_two_rod_slow_drift_is_one_torus_class_with_its_mirror_twin(barrel2):
    """The two-rod barrel's slow drifting motion at (1.9, 1.0) is a 2-torus (tangent-flow
    spectrum ≈ (0, 0, −0.11, −0.36) /s, docs/modes.md): from a state on it and from that
    state's mirror image the catalogue reads `quasiperiodic` twice (not `chaotic`, as the
    whole-run Lyapunov average did), with opposite drift, in one symmetry class."""
    on_torus = np.array([1.076747, -0.698061, -0.498389, 2.981672, -0.140484, -0.097563, 3.979834, -0.107443])
    mirrored = np.asarray(barrel2.mirror(on_torus))
    cat = catalogue(barrel2, barrel2.default_params().replace(a=1.9, eps=1.0), np.stack([on_torus, mirrored]),
                    options=MappingOptions(t_transient=100.0, window=100.0, max_time=300.0), certify=False)
    a, b = (cat.attractors[i] for i in cat.labels)
    assert a.kind == b.kind == "quasiperiodic"
    assert a.mean_velocity == pytest.approx(0.27, abs=0.02) and b.mean_velocity == pytest.approx(-a.mean_velocity,
                                                                                                  rel=0.05)
    assert a.symmetry_class == b.symmetry_class
