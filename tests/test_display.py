"""What result objects show in a terminal (repr) and in Jupyter (_repr_html_, a table)."""

import dataclasses

import numpy as np

import phasejax
from phasejax.attractors.catalogue import Attractor, Catalogue
from phasejax.cycles.continuation import Branch, BranchPoint
from phasejax.cycles.floquet import Floquet
from phasejax.cycles.shooting import PeriodicOrbit
from phasejax.cycles.special import SpecialPoint
from phasejax.models import Barrel, Quantity
from phasejax.models._base import GENERIC_VELOCITY


def test_flow_result_status_names_and_repr(barrel1):
    y0 = np.array([[0, 4, 0, 0, 0], [0, 0, 0.9, 0, 0], [0, 0, 1.5, 0, 0]], dtype=float)
    params = barrel1.default_params().replace(a=np.array([1.9, 1.9, 1.9]))
    result = phasejax.integrate(barrel1, params, y0, t1=2.0, window=1.0)
    assert result.status_names.shape == result.status.shape
    assert [phasejax.Status[n.upper()] for n in result.status_names] == list(result.status)
    assert result.status_names[0] == "ok" and result.status_names[2] == "off_rod"
    text = repr(result)
    assert text.startswith("FlowResult(batch shape (3,); dim 5; status ok ") and "off_rod 1" in text
    assert "window 21 samples, t 1 .. 2" in text
    html = result._repr_html_()
    assert html.startswith("<table>") and "<td>status</td>" in html


def _attractor(**kw):
    base = dict(kind="rolling", label="1:1", p=1, q=1, direction=1, mean_velocity=3.3203, period=1.8924,
                amplitude=0.503, count=60, basin_fraction=0.234, basin_fraction_se=0.026, symmetry_class=0,
                state=[0.0] * 5, certified="stable", max_multiplier=0.5434)
    return Attractor(**{**base, **kw})


def test_catalogue_repr_is_a_table():
    cat = Catalogue(model="barrel1", params={"a": 1.9, "eps": 0.25}, n_ic=256, seed=0,
                    attractors=[_attractor(), _attractor(direction=-1, mean_velocity=-3.3203),
                                _attractor(kind="cycle", label="0:1", direction=0, mean_velocity=0.0,
                                           symmetry_class=1, certified="unstable", max_multiplier=1.2)],
                    labels=np.zeros(256, dtype=int), stats={}, certified=True, n_r_sampled=2,
                    velocity=Barrel.velocity_quantity, amplitude_units=Barrel().amplitude_units)
    text = repr(cat)
    first, header, *rows = text.splitlines()
    assert first.startswith("Catalogue(barrel1 at a = 1.9, eps = 0.25: 256 initial conditions, seed 0, certified;")
    assert "n_r = 1 (sampled: 2)" in first
    assert header.split()[:3] == ["class", "kind", "label"] and len(rows) == 3
    assert rows[1].split()[:5] == ["0", "rolling", "1:1", "-1", "-3.3203"]
    html = cat._repr_html_()
    assert html.count("<tr>") == 4 and "<td>unstable</td>" in html and "&lt;v_b&gt; m/s" in html
    assert "ampl m" in header and cat.as_dict()["units"] == {"mean_velocity": "m/s", "period": "s", "amplitude": "m"}
    # a catalogue that was not told its model's velocity says so, in no units
    plain = dataclasses.replace(cat, velocity=GENERIC_VELOCITY, amplitude_units="")
    assert "&lt;v&gt;</th>" in plain._repr_html_() and "m/s" not in repr(plain).splitlines()[1]


def test_orbit_floquet_and_branch_repr():
    orbit = PeriodicOrbit(state=np.array([2.795, 2.096, 0.0, 3.043, -0.070]), period=1.892351, winding=1,
                          segments=np.zeros((1, 5)), converged=True, residual=3e-15, n_newton=2, label="1:1")
    assert repr(orbit).startswith("PeriodicOrbit(label 1:1, period (s) 1.89235, winding p 1, converged True")
    assert "<td>period (s)</td><td>1.89235</td>" in orbit._repr_html_()

    mu = np.array([1.0, 0.5434, 0.0516, -0.011 + 0.0009j, -0.011 - 0.0009j])
    fl = Floquet(multipliers=mu, trivial=0, trivial_error=2e-12, max_multiplier=0.5434, stable=True,
                 monodromy=np.eye(5))
    lines = repr(fl).splitlines()
    assert lines[0] == "Floquet(max nontrivial |mu| = 0.5434, stable; trivial multiplier error 2.0e-12)"
    assert len(lines) == 7 and lines[2].split()[-1] == "trivial"
    assert fl._repr_html_().count("<tr>") == 6

    def point(v):
        return BranchPoint(value=v, state=np.zeros(5), period=1.9, mean_velocity=3.3, amplitude=0.5,
                           multipliers=mu, trivial=0, trivial_error=1e-12, max_multiplier=0.54, stable=v < 0.9,
                           X=np.zeros(6), tangent=np.zeros(6))
    fold = SpecialPoint(type="fold", value=0.975487, state=np.zeros(5), period=1.0433, mean_velocity=6.0224,
                        multipliers=mu, max_multiplier=0.999999, amplitude=0.5, tolerance=5e-14, test_value=0.0)
    branch = Branch(param="eps", label="1:1", points=[point(v) for v in (0.25, 0.5, 0.97)],
                    special_points=[fold], stop_reason="step_limit",
                    velocity=Quantity("angular velocity", "ω", "rad/s"))
    first, header, row = repr(branch).splitlines()
    assert "<ω> rad/s" in header and branch.as_dict()["units"]["mean_velocity"] == "rad/s"
    # its <ω> is 3.3 at every point: drawn flat, not its round-off stretched over the axis
    import matplotlib.pyplot as plt

    from phasejax.plotting.branches import plot_branch

    ax = plot_branch(branch).axes[0]
    assert np.allclose(ax.get_ylim(), (3.3 - 0.165, 3.3 + 0.165)) and ax.get_ylabel() == \
        r"mean angular velocity $\langle ω\rangle$ (rad/s)"
    plt.close("all")
    assert first == ("Branch(branch 1:1 in eps: 3 points (2 stable), eps 0.25 .. 0.97; 1 special points; "
                     "stop: step_limit)")
    assert row.split()[:2] == ["fold", "0.975487"]
    assert "<td>fold</td>" in branch._repr_html_()
    empty = Branch(param="a", label=None, points=[point(0.3)], special_points=[], stop_reason="bounds")
    assert repr(empty).endswith("(no special points)")
