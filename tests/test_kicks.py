"""Minimal kicks between attractors against closed forms (a double well, the subcritical
Hopf normal form), the barrel's mirror symmetry, and a second integrator."""

import json
import math

import matplotlib.pyplot as plt
import numpy as np
import pytest

import phasejax
from phasejax.attractors import MappingOptions, catalogue
from phasejax.attractors.kicks import KickOptions, directions, landings, minimal_kicks
from phasejax.cli import main
from phasejax.models import ParameterError
from phasejax.plotting.kicks import kick_table, plot_kick_matrix
from toy_models import DoubleWell, HopfParams, SubcriticalHopf

SHORT = MappingOptions(t_transient=20.0, window=40.0, max_time=300.0, lyapunov_time=100.0)
# radii 0.9 · 2^-j: no bisection midpoint lands exactly on a boundary at a dyadic size
WELL_KICKS = dict(n_radii=6, max_size=0.9, bisections=10)


def _entry_at(cat, x: float) -> int:
    return next(i for i, a in enumerate(cat.attractors) if a.kind == "fixpoint" and abs(a.state[0] - x) < 1e-6)


@pytest.fixture(scope="module")
def well():
    model = DoubleWell()
    params = model.default_params()
    cat = catalogue(model, params, [[0.5, 0.3], [-0.5, -0.2]], options=SHORT)
    return model, params, cat, _entry_at(cat, 1.0), _entry_at(cat, -1.0)


def test_double_well_fatal_shock_in_x_is_the_distance_to_the_boundary(well):
    """From the rest at x = 1 the basin ends at x = 0: the smallest change of x that leaves
    is Δx = −1, of size 1/2 in the box's width 2, and it lands in the rest at x = −1."""
    model, params, cat, right, left = well
    result = minimal_kicks(model, params, cat, options=KickOptions(coords=("x",), **WELL_KICKS), mapping=SHORT)
    assert result.widths == [2.0] and result.coords == ("x",)
    (row,) = [r for r in result.rows if r.source == right]
    fatal = row.fatal
    assert 0 < fatal.tolerance < 1e-3
    assert 0.5 < fatal.size <= 0.5 + fatal.tolerance  # a verified kick crosses x = 0
    assert fatal.kick == pytest.approx([-2 * fatal.size, 0.0])
    assert fatal.state == pytest.approx([1.0, 0.0], abs=1e-6) and fatal.phase == 0.0
    assert fatal.lands_in == result.names[left]
    assert row.to[left].size == fatal.size
    # the mirror image x ↦ −x: from the rest at −1, the same size the other way
    (mirror,) = [r for r in result.rows if r.source == left]
    assert mirror.fatal.size == pytest.approx(fatal.size, abs=fatal.tolerance)
    assert mirror.fatal.kick[0] == pytest.approx(-fatal.kick[0], abs=2 * fatal.tolerance)


def test_double_well_kicks_in_y_alone_never_leave(well):
    model, params, cat, right, left = well
    result = minimal_kicks(model, params, cat, options=KickOptions(coords=("y",), **WELL_KICKS), mapping=SHORT)
    for row in result.rows:
        assert row.fatal.size is None and row.fatal.kick is None and row.fatal.lands_in is None
        assert all(kick.size is None for kick in row.to.values())
    assert result.stats["search_calls"] == 1  # nothing to bisect


def test_double_well_two_coordinate_kicks_find_the_x_direction(well):
    """With kicks in (x, y) the shortest way out is still along −x: any tilt by θ needs
    1/cos θ times the size."""
    model, params, cat, right, left = well
    result = minimal_kicks(model, params, cat, mode="fixpoint",
                           options=KickOptions(coords=("x", "y"), n_dir=8, **WELL_KICKS), mapping=SHORT)
    (row,) = [r for r in result.rows if r.source == right]
    assert 0.5 < row.fatal.size <= 0.5 + row.fatal.tolerance
    assert row.fatal.kick == pytest.approx([-2 * row.fatal.size, 0.0], abs=1e-12)


@pytest.fixture(scope="module")
def hopf():
    """r' = r (μ + r² − r⁴) at μ = −0.2: the rest at 0 inside the unstable cycle r_u, the
    stable cycle r_s outside it; box (−1, 1)², widths 2."""
    model, params = SubcriticalHopf(), HopfParams(mu=-0.2)
    cat = catalogue(model, params, [[0.1, 0.0], [0.9, 0.0]], options=SHORT)
    result = minimal_kicks(model, params, cat, options=KickOptions(n_dir=8, n_phase=4, n_radii=6, max_size=0.9),
                           mapping=SHORT)
    root = math.sqrt(1 + 4 * params.mu)
    radii = math.sqrt((1 - root) / 2), math.sqrt((1 + root) / 2)
    kinds = [a.kind for a in cat.attractors]
    return model, result, kinds.index("fixpoint"), kinds.index("cycle"), radii


@pytest.mark.slow  # a grid of kicks on the Hopf normal form
def test_hopf_from_the_rest_the_smallest_kick_reaches_the_unstable_cycle(hopf):
    model, result, rest, cycle, (r_u, r_s) = hopf
    (row,) = [r for r in result.rows if r.source == rest]
    kick = row.to[cycle]
    assert r_u / 2 < kick.size <= r_u / 2 + kick.tolerance
    assert np.hypot(*kick.kick) == pytest.approx(2 * kick.size)
    assert row.fatal.size == kick.size and row.fatal.lands_in == result.names[cycle]


@pytest.mark.slow  # a grid of kicks on the Hopf normal form
def test_hopf_from_the_cycle_the_smallest_kick_is_the_nearest_ray_into_the_unstable_disc(hopf):
    """From y on the circle r_s, along the unit vector u, the kick first enters |y| < r_u at
    t = −y·u − √((y·u)² − r_s² + r_u²); the phases are 4 points a quarter turn apart (θ' = ω)."""
    model, result, rest, cycle, (r_u, r_s) = hopf
    (row,) = [r for r in result.rows if r.source == cycle]
    start = np.array(result.catalogue.attractors[cycle].state)
    assert np.hypot(*start) == pytest.approx(r_s, rel=1e-6)
    theta0 = math.atan2(start[1], start[0])
    best = math.inf
    for k in range(4):
        y = r_s * np.array([math.cos(theta0 + k * math.pi / 2), math.sin(theta0 + k * math.pi / 2)])
        for u in directions(8, 2):
            along = float(y @ u)
            if along < 0 and along ** 2 > r_s ** 2 - r_u ** 2:
                best = min(best, (-along - math.sqrt(along ** 2 - r_s ** 2 + r_u ** 2)) / 2)  # box width 2
    fatal = row.fatal
    assert math.isfinite(best)
    assert best - 1e-6 < fatal.size <= best + fatal.tolerance + 1e-6
    assert fatal.lands_in == result.names[rest] and row.to[rest].size == fatal.size


@pytest.fixture(scope="module")
def barrel_on_mode(barrel1, barrel1_catalogue):
    params, cat = barrel1.default_params(), barrel1_catalogue  # a = 1.9, eps = 0.25
    result = minimal_kicks(barrel1, params, cat, mode="0:1",
                           options=KickOptions(coords=("dphi", "x"), n_dir=4, n_phase=2, n_radii=5, bisections=6))
    return params, result


def test_barrel_on_mode_kicks_into_both_rolling_directions_alike(barrel_on_mode):
    """The 0:1 orbit (φ = π/2, φ' = 0) is its own mirror image, and the mirror sends a kick
    +Δφ' to −Δφ': the smallest kicks into a rolling mode and into its twin are equal."""
    params, result = barrel_on_mode
    (row,) = result.rows
    by_name = {result.names[t]: k for t, k in row.to.items()}
    for label in ("1:1", "1:3"):
        plus, minus = by_name[f"rolling {label} +"], by_name[f"rolling {label} -"]
        assert plus.size is not None and plus.size == pytest.approx(minus.size, abs=1e-12)
        assert plus.kick[1] == pytest.approx(-minus.kick[1], abs=1e-12)


def test_barrel_fatal_shock_is_a_threshold_for_a_second_integrator(barrel1, barrel_on_mode):
    """0.95 times the fatal kick stays on the 0:1 mode (⟨v_b⟩ = 0), 1.05 times goes where the
    kicks say: Tsit5 at 1e-8, 400 s, ⟨v_b⟩ over the last 60 s."""
    params, result = barrel_on_mode
    (row,) = result.rows
    fatal = row.fatal
    assert fatal.tolerance < 0.02 * fatal.size
    kicked = np.array(fatal.state) + np.outer([0.95, 1.05], fatal.kick)
    run = phasejax.integrate(barrel1, params, kicked, t1=400.0, window=60.0,
                             solver=phasejax.Solver(method="tsit5", rtol=1e-8, atol=1e-8))
    assert np.all(run.status == phasejax.Status.OK)
    velocity = np.asarray(barrel1.mean_velocity(run.window[:, 0], run.window[:, -1], 60.0, params))
    landed = next(a for a, name in zip(result.catalogue.attractors, result.names) if name == fatal.lands_in)
    assert abs(velocity[0]) < 1e-3
    assert velocity[1] == pytest.approx(landed.mean_velocity, rel=0.01)


def test_barrel_a_kick_past_the_rods_end_has_diverged(barrel1, barrel_on_mode):
    """A kicked state with the ball past its rod's end (|x| > R = 1) is outside the model's
    domain: diverged, although integrated from there the actuator would pull the ball back
    within the first step."""
    params, result = barrel_on_mode
    on = next(a for a, name in zip(result.catalogue.attractors, result.names) if name == "cycle 0:1")
    states = np.array([on.state] * 3)
    states[1, 2] = states[2, 2] = 1.001
    states[2, 3] = -1.0  # moving back onto the rod
    assert landings(barrel1, params, result.catalogue, states) == ["cycle 0:1", "diverged", "diverged"]
    run = phasejax.integrate(barrel1, params, states[2:], t1=0.02)
    assert run.status[0] == phasejax.Status.OK and run.final_state[0, 2] < 1.0  # what the search alone would see


def run_cli(capsys, *args):
    with pytest.raises(SystemExit) as exit_info:
        main(list(args))
    out, err = capsys.readouterr()
    return exit_info.value.code, out, err


def test_cli_json(capsys, well):
    code, out, err = run_cli(capsys, "kicks", "--model", "toy_models:DoubleWell", "--n-ic", "8", "--coords", "x",
                             "--n-radii", "6", "--max-size", "0.9", "--json")
    assert code == 0
    result = json.loads(out)
    assert set(result) == {"model", "params", "coords", "widths", "kicks", "stats"}
    assert result["coords"] == ["x"] and result["widths"] == [2.0]
    assert {"wall_s", "trajectories"} <= set(result["stats"])
    assert len(result["kicks"]) == 2
    for entry in result["kicks"]:
        assert entry["attractor"]["kind"] == "fixpoint" and entry["attractor"]["certified"] == "stable"
        fatal = entry["minimal_fatal_shock"]
        assert set(fatal) >= {"size", "kick", "state", "phase", "lands_in"}
        assert 0.5 < fatal["size"] <= 0.5 + fatal["tolerance"]
        assert fatal["kick"][0] == pytest.approx(-2 * np.sign(entry["attractor"]["state"][0]) * fatal["size"])
        (to,) = entry["to"]
        assert set(to) >= {"label", "kind", "size", "kick", "state", "phase"}
        assert to["size"] == fatal["size"] and fatal["lands_in"] == to["name"]


def test_cli_plot_draws_the_matrix_it_prints(capsys, well, tmp_path):
    png = tmp_path / "kicks.png"
    code, out, err = run_cli(capsys, "kicks", "--model", "toy_models:DoubleWell", "--n-ic", "8", "--coords", "x",
                             "--n-radii", "6", "--max-size", "0.9", "--json", "--plot", str(png))
    assert code == 0 and f"wrote {png}" in err
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    result = json.loads(out)
    rows, columns, sizes, lands = kick_table(result)
    # the two rests, each the other's only target: the square block, then nothing else
    assert columns == ["fatal shock", *rows] and len(rows) == 2
    assert np.isnan(sizes[0, 1]) and np.isnan(sizes[1, 2])
    for i, entry in enumerate(result["kicks"]):
        other = columns.index(entry["to"][0]["name"])
        assert sizes[i, 0] == sizes[i, other] == entry["minimal_fatal_shock"]["size"]
        assert lands[i] == columns[other]
    # every cell off the diagonal is written in the figure with its size
    figure = plot_kick_matrix(result)
    texts = [t.get_text() for t in figure.axes[0].texts]
    plt.close(figure)
    assert texts.count("·") == 2
    assert all(any(t.startswith(f"{s:.4f}") for t in texts) for s in sizes[np.isfinite(sizes)])


BAD_INPUT = [
    (["--plot", "kicks.txt"], "--plot = 'kicks.txt'", "a figure file ending in"),
    (["--coords", "x,z"], "--coords = 'x,z'", "'z' must be a coordinate of double_well: x, y"),
    (["--coords", "x,x"], "--coords = 'x,x'", "distinct"),
    (["--n-dir", "0"], "--n-dir = 0", "integer >= 1"),
    (["--n-phase", "-2"], "--n-phase = -2", "integer >= 1"),
    (["--n-radii", "0"], "--n-radii = 0", "integer >= 1"),
    (["--max-size", "0"], "--max-size = 0.0", "> 0"),
    (["--mode", "blob"], "--mode = 'blob'", "a p:q label (e.g. 1:1) or the kind"),
    (["--mode", "1:1", "--n-ic", "8"], "--mode = '1:1'", "of the catalogue: 0:0, fixpoint"),
]


@pytest.mark.parametrize("args,named,allowed", BAD_INPUT, ids=[" ".join(c[0]) for c in BAD_INPUT])
def test_cli_bad_input_exits_2_with_one_line(capsys, args, named, allowed):
    code, out, err = run_cli(capsys, "kicks", "--model", "toy_models:DoubleWell", *args)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("phasejax: error: ")
    assert named in err and allowed in err


def test_python_options_refuse_bad_values():
    with pytest.raises(ParameterError, match="n_dir = 0"):
        KickOptions(n_dir=0)
    with pytest.raises(ParameterError, match="coords = 'q' is not allowed.*a coordinate of double_well"):
        KickOptions(coords=("q",)).kicked(DoubleWell())
