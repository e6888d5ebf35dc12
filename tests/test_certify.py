"""Certification of catalogue entries by Newton's method: known cycles and
equilibria with closed-form multipliers, a deliberately unstable orbit,
merging of two entries of one orbit, minimal periods, and the barrel's
cycles against shooting with Dopri8 (`phasejax cycle`)."""

import math

import numpy as np
import pytest
from toy_models import DrivenPendulum, StuartLandau, SubcriticalHopf

from phasejax.attractors import Attractor, Catalogue, CertifyOptions, catalogue, certify_cells
from phasejax.cli import main
from phasejax.cycles import floquet, shoot

OPTIONS = CertifyOptions(dt=0.005)


def _entry(kind, state, period=None, p=0, q=1, direction=0, count=1, symmetry_class=0):
    return Attractor(kind=kind, label=None if kind == "fixpoint" else f"{p}:{q}", p=p, q=q, direction=direction,
                     mean_velocity=None, period=period, amplitude=None, count=count, basin_fraction=0.0,
                     basin_fraction_se=0.0, symmetry_class=symmetry_class, state=list(map(float, state)))


def _catalogue(model, params, entries):
    labels = np.concatenate([np.full(e.count, k) for k, e in enumerate(entries)])
    n = len(labels)
    for e in entries:
        e.basin_fraction = e.count / n
    return Catalogue(model.name, params.as_dict(), n, None, entries, labels, {})


def _certify(model, params, entries, options=OPTIONS):
    return certify_cells(model, [params], [_catalogue(model, params, entries)], options=options)[0]


def test_stable_and_unstable_cycles_of_the_subcritical_hopf_normal_form():
    """r' = r(μ + r² − r⁴) at μ = −0.1: cycles at r² = (1 ± √0.6)/2, period 2π,
    nontrivial multiplier exp(2π(2r² − 4r⁴)): the outer one stable, the inner one
    unstable. Sampled states 1 % off each cycle, periods 2 % off."""
    model = SubcriticalHopf()
    p = model.default_params()
    radii = [math.sqrt((1 + s * math.sqrt(1 + 4 * p.mu)) / 2) for s in (1, -1)]
    entries = [_entry("cycle", [r * 1.01, 0.0], 2 * math.pi * 1.02, symmetry_class=k) for k, r in enumerate(radii)]
    cat = _certify(model, p, entries)
    # two orbits of one period: not merged (their multipliers and states differ)
    assert [a.certified for a in cat.attractors] == ["stable", "unstable"]
    for a, r in zip(cat.attractors, radii):
        r2 = r * r
        assert a.period == pytest.approx(2 * math.pi, rel=1e-7)
        assert np.hypot(*a.state) == pytest.approx(r, abs=1e-7)
        assert a.max_multiplier == pytest.approx(math.exp(2 * math.pi * (2 * r2 - 4 * r2 * r2)), rel=1e-6)
        assert a.trivial_multiplier_error < 1e-8
    assert cat.certified and cat.n_nonrolling == 1  # the unstable cycle is not an attractor


def test_fixpoints_stable_and_unstable():
    """Stuart–Landau's origin: eigenvalues μ ± iω, stable for μ < 0."""
    model = StuartLandau()
    for mu, verdict in ((-0.5, "stable"), (0.5, "unstable")):
        p = model.default_params().replace(mu=mu)
        cat = _certify(model, p, [_entry("fixpoint", [1e-4, -2e-4])])
        a = cat.attractors[0]
        assert a.certified == verdict
        assert a.leading_eigenvalue == pytest.approx(mu, abs=1e-9)
        assert np.max(np.abs(a.state)) < 1e-12


def test_rotation_multiplier_is_exp_minus_gamma_T():
    """The driven pendulum's rotation (winding 1): divergence −γ everywhere, so
    the nontrivial multiplier is exp(−γ T) exactly."""
    model = DrivenPendulum()
    p = model.default_params()
    reference = shoot(model, p, [0.0, 2.0], 4.0, 1)
    cat = _certify(model, p, [_entry("rolling", reference.state * 1.01, reference.period * 1.01, p=1, q=1,
                                     direction=1)])
    a = cat.attractors[0]
    assert a.certified == "stable"
    assert a.period == pytest.approx(reference.period, rel=1e-8)
    assert a.max_multiplier == pytest.approx(math.exp(-p.damping * reference.period), rel=1e-7)


def test_two_entries_of_one_orbit_are_merged_and_a_multiple_period_reduced():
    """Two sampled entries on the Stuart–Landau circle, at different phases, one
    of them read as going round three times (label 0:3, period 3T): one orbit,
    labelled 0:1, with the basins added and the labels remapped."""
    model = StuartLandau()
    p = model.default_params()  # radius 1, period π
    a = _entry("cycle", [1.002, 0.0], math.pi * 1.01, q=1, count=5)
    b = _entry("cycle", [0.0, 0.998], 3 * math.pi * 0.99, q=3, count=3, symmetry_class=1)
    other = _entry("fixpoint", [0.0, 0.0], count=2, symmetry_class=2)
    cat = _certify(model, p, [a, b, other])
    assert [x.label for x in cat.attractors] == ["0:1", None]
    merged = cat.attractors[0]
    assert merged.count == 8 and merged.basin_fraction == pytest.approx(0.8)
    assert merged.period == pytest.approx(math.pi, rel=1e-7)
    assert merged.max_multiplier == pytest.approx(math.exp(-2 * p.mu * math.pi), rel=1e-6)
    assert cat.attractors[1].certified == "unstable"  # the origin, μ = 1 > 0
    assert list(cat.labels) == [0] * 8 + [1] * 2
    assert cat.stats["merged_entries"] == 1


@pytest.fixture(scope="module")
def barrel_certified(barrel1, barrel1_catalogue):
    p = barrel1.default_params()
    return p, barrel1_catalogue, catalogue(barrel1, p, n_ic=64, seed=0, certify=False)


def test_barrel_cycles_certified_stable_and_match_dopri8_shooting(barrel1, barrel_certified):
    p, cat, sampled = barrel_certified
    kinds = {(a.kind, a.label) for a in cat.attractors}
    assert {("rolling", "1:1"), ("rolling", "1:3"), ("cycle", "0:1")} <= kinds
    assert cat.n_r == sampled.n_r == cat.n_r_sampled == 2
    for a in cat.attractors:
        if a.kind == "diverged":  # starts the model's box flings off the rod (docs/attractors.md, section 1)
            continue
        assert a.certified == "stable"
        winding = a.p * (a.direction or 1)
        orbit = shoot(barrel1, p, a.state, a.period, winding)
        fl = floquet(barrel1, p, orbit)
        # RK4 at dt = 0.01 s against Dopri8 at 1e-11 (docs/cycles.md: about 6e-7)
        assert a.period == pytest.approx(orbit.period, rel=3e-6)
        assert a.max_multiplier == pytest.approx(fl.max_multiplier, abs=3e-6)
        mu = np.array([complex(*z) for z in a.multipliers])
        assert np.allclose(np.sort_complex(mu[np.abs(mu) > 1e-3]), np.sort_complex(fl.multipliers[
            np.abs(fl.multipliers) > 1e-3]), atol=1e-5)


def test_attractors_cli_reports_certification(capsys):
    import json

    main_args = ["attractors", "--model", "barrel1", "--n-ic", "48", "--json"]
    with pytest.raises(SystemExit) as exit_:
        main(main_args)
    assert exit_.value.code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["certified"] and out["n_r"] == 2
    for att in out["attractors"]:
        if att["kind"] == "diverged":  # starts the model's box flings off the rod (docs/attractors.md, section 1)
            continue
        assert att["certified"] == "stable"
        assert 0 < att["max_multiplier"] < 1 and att["trivial_multiplier_error"] < 1e-8
        assert len(att["multipliers"]) == 5


def test_no_cycle_converging_gives_not_converged_not_an_error(barrel1):
    """A batch where no cycle is shot (every period guess beyond max_period) certifies all as not_converged."""
    import numpy as np

    from phasejax.attractors.certify import NOT_CONVERGED, CertifyOptions, _cycle_certificates, _Job

    params = barrel1.default_params().broadcast((1,))
    jobs = [_Job(cell=0, entry=0, state=np.array([0.0, 3.0, 0.1, 0.0, 0.0]), period=100.0, winding=1, q=1)]
    certs = _cycle_certificates(barrel1, params, jobs, CertifyOptions(max_period=60.0))
    assert [c.verdict for c in certs] == [NOT_CONVERGED]


def test_domain_check_of_a_padded_batch_matches_the_rods_ends(barrel1):
    """`_inside` (one compiled call on a batch padded to a power of two) says a cell's
    states are inside exactly when all are finite with |x| <= R at that cell's R."""
    import numpy as np

    from phasejax.attractors.certify import _inside

    rng = np.random.default_rng(3)
    K, n = 7, 11  # 77 rows, padded to 128
    R = np.linspace(0.3, 0.6, K)
    params = type(barrel1.default_params())(**dict(barrel1.default_params().as_dict(), R=R))
    states = rng.normal(size=(K, n, 5)) * 0.05
    states[2, 4, 2] = R[2] * 1.01  # one ball just past its rod's end
    states[5, 0, 2] = -R[5] * 0.99  # just inside
    states[6, 3, 1] = np.nan  # not finite
    expected = np.all(np.abs(states[:, :, 2]) <= R[:, None], axis=1) & np.all(np.isfinite(states), axis=(1, 2))
    assert list(expected) == [True, True, False, True, True, True, False]
    assert list(_inside(barrel1, params, states)) == list(expected)
    assert list(_inside(barrel1, params, states[:, :0])) == [True] * K  # no states: none outside
