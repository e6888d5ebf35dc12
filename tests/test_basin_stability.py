"""Basin stability along a parameter against the tilted double well ẋ = tilt + x − x³,
ẏ = −y, whose left rest has the basin x < x_m (the middle root) and vanishes in a
saddle-node at tilt = 2/(3√3): counts against the sample itself, the track's end, the
sum of fractions, the mirror symmetry at tilt 0, seeding, the matching rule and the CLI."""

import json

import numpy as np
import pytest

from phasejax.attractors import Attractor, Kind, MappingOptions, default_box, sample_box
from phasejax.attractors.basin_stability import basin_stability, feature_distance, match, state_distance, track_folds
from phasejax.cli import main
from phasejax.models import ParameterError
from toy_models import SADDLE_NODE_TILT, HopfParams, SubcriticalHopf, TiltedWell, TiltedWellParams

SHORT = MappingOptions(t_transient=20.0, window=40.0, max_time=300.0, lyapunov_time=100.0)
TILTS = [0.0, 0.1, 0.2, 0.3, 0.36, 0.4, 0.5]  # the saddle-node 0.3849 between 0.36 and 0.4
N_IC = 120  # with the seeds under 128 trajectories a value: the search keeps to one device (one compiled loop)


def middle_root(tilt: float) -> float:
    roots = np.sort(np.roots([-1.0, 0.0, 1.0, tilt]).real)
    return float(roots[1])


def _side(track) -> float:
    return np.sign(track.points[0].state[0])


@pytest.fixture(scope="module")
def sweep():
    model = TiltedWell()
    return model, basin_stability(model, TiltedWellParams(), "tilt", TILTS, n_ic=N_IC, seed=3, options=SHORT)


def _left_right(result):
    (left,) = [t for t in result.tracks if t.kind == "fixpoint" and _side(t) < 0]
    (right,) = [t for t in result.tracks if t.kind == "fixpoint" and _side(t) > 0]
    return left, right


def test_two_tracks_the_left_one_ends_at_the_saddle_node(sweep):
    model, result = sweep
    assert [t.name for t in result.tracks] == ["fixpoint", "fixpoint #2"]
    left, right = _left_right(result)
    assert right.values == TILTS
    assert left.values == [v for v in TILTS if v < SADDLE_NODE_TILT]  # present up to 0.36, gone at 0.4
    for track, sign in ((left, -1), (right, 1)):
        for pt in track.points:
            roots = np.roots([-1.0, 0.0, 1.0, pt.value])
            rest = min((r.real for r in roots if abs(r.imag) < 1e-9 and np.sign(r.real) == sign),
                       key=lambda r: -abs(r))  # the outer root of that side
            assert pt.state[0] == pytest.approx(rest, abs=1e-8) and pt.certified == "stable"


def test_left_basin_counts_the_starts_left_of_the_saddle(sweep):
    """The same sample at every value: the left rest's count is the number of starts with
    x0 < x_m, exactly (a start within round-off of the saddle is not among 120)."""
    model, result = sweep
    left, right = _left_right(result)
    x0 = sample_box(model, default_box(model, TiltedWellParams()), N_IC, 3)[:, 0]
    for pt in left.points:
        x_m = middle_root(pt.value)
        assert pt.count == int(np.sum(x0 < x_m))
        closed_form = (1 + x_m) / 2
        assert abs(pt.basin_fraction - closed_form) < 3 * max(pt.basin_fraction_se, 1 / N_IC)
        assert not pt.seed_only
    # past the saddle-node every start goes right
    assert right.at(0.4).count == right.at(0.5).count == N_IC


def test_fractions_add_up_to_one_at_every_value(sweep):
    _, result = sweep
    for v in TILTS:
        points = [t.at(v) for t in result.tracks if t.at(v) is not None]
        assert sum(pt.basin_fraction for pt in points) == pytest.approx(1.0, abs=1e-12)


def test_mirror_symmetric_at_zero_tilt(sweep):
    """At tilt 0 the map x ↦ −x exchanges the two basins: equal fractions within errors."""
    _, result = sweep
    left, right = (t.at(0.0) for t in _left_right(result))
    assert abs(left.basin_fraction - right.basin_fraction) < 2 * np.hypot(left.basin_fraction_se,
                                                                          right.basin_fraction_se)
    assert left.state[0] == pytest.approx(-right.state[0], abs=1e-8)


@pytest.mark.slow  # a second sweep, seeded
def test_a_basin_the_sample_misses_is_followed_from_the_previous_states():
    """Starts in x ∈ (−0.2, 1) only: from tilt 0.2 on (x_m < −0.2) no start is left of the
    saddle, yet the left rest, seeded with its state at the value before, stays a track
    (basin 0, seed only) up to the saddle-node."""
    model = TiltedWell()
    box = {"x": (-0.2, 1.0), "y": (-1.0, 1.0)}
    result = basin_stability(model, TiltedWellParams(), "tilt", TILTS, n_ic=64, seed=0, box=box, options=SHORT)
    left, _ = _left_right(result)
    assert left.values == [0.0, 0.1, 0.2, 0.3, 0.36]
    assert [pt.seed_only for pt in left.points] == [False, False, True, True, True]
    assert all(pt.basin_fraction == 0.0 for pt in left.points[2:])
    assert result.stats["n_seeds"][0] == 0 and result.stats["n_seeds"][1] == 2
    table = result.table()
    assert "0.000 ± 0.000*" in table and table.splitlines()[0].split() == ["tilt", "fixpoint", "fixpoint", "#2"]


@pytest.mark.slow  # a sweep of the Hopf normal form, its tracks shot and continued
def test_a_cycle_track_ends_at_the_fold_that_continuation_locates():
    """r' = r (μ + r² − r⁴), θ' = 1 swept down from μ = −0.15: the stable cycle r_s² =
    (1 + √(1 + 4μ))/2 is followed with its multiplier exp(2π (2r² − 4r⁴)) and ends between
    −0.24 and −0.26; continuing its orbit locates the fold of cycles there, at μ = −1/4."""
    model = SubcriticalHopf()
    mus = [-0.15, -0.2, -0.24, -0.26, -0.3]
    result = basin_stability(model, HopfParams(), "mu", mus, n_ic=32, seed=0, options=SHORT)
    (cycle,) = [t for t in result.tracks if t.kind == "cycle"]
    (rest,) = [t for t in result.tracks if t.kind == "fixpoint"]
    assert cycle.values == [-0.15, -0.2, -0.24] and rest.values == mus
    assert len(result.tracks) == 2  # the orbit shot as a seed past the fold, if at all, is no attractor
    assert all(pt.certified == "stable" for t in result.tracks for pt in t.points)
    for pt in cycle.points:
        r2 = (1 + np.sqrt(1 + 4 * pt.value)) / 2
        assert np.hypot(*pt.state) ** 2 == pytest.approx(r2, rel=1e-7)
        assert pt.max_multiplier == pytest.approx(np.exp(2 * np.pi * (2 * r2 - 4 * r2 ** 2)), rel=1e-5)
    (fold,) = track_folds(model, HopfParams(), result)
    assert fold.track == cycle.name and fold.value == pytest.approx(-0.25, abs=1e-8)
    assert fold.period == pytest.approx(2 * np.pi, rel=1e-8)


def _att(kind="rolling", p=1, q=1, direction=1, v=3.0, period=2.0, amplitude=0.5, state=(0.0, 0.0)):
    return Attractor(kind=Kind(kind), label=None if p is None else f"{p}:{q}", p=p, q=q, direction=direction,
                     mean_velocity=v, period=period, amplitude=amplitude, count=1, basin_fraction=0.5,
                     basin_fraction_se=0.1, symmetry_class=0, state=list(state))


def test_match_takes_the_nearest_of_the_same_family_within_the_tolerance():
    from phasejax.sweeps.classes import AttractorClass

    model = TiltedWell()
    fam = lambda att: AttractorClass.family_of(att, fold_mirror=False)  # noqa: E731
    old = [_att(v=3.0), _att(v=3.5), _att(direction=-1, v=-3.0), _att(p=1, q=3, v=2.0)]
    previous = [(fam(a), [a.mean_velocity, a.period, a.amplitude], a.state) for a in old]
    current = [_att(v=3.4), _att(v=3.05), _att(direction=-1, v=-3.1), _att(p=1, q=3, v=3.0), _att(p=1, q=5)]
    # 3.4 is nearer 3.5, 3.05 nearer 3.0; the mirror twin keeps its own track; the 1:3's
    # ⟨v_b⟩ jumped by a third (beyond 0.25): a new track, as is the 1:5
    assert match(model, previous, current) == [1, 0, 2, None, None]
    assert match(model, previous, current, feature_tol=0.5) == [1, 0, 2, 3, None]
    # two of the same features: the nearer state decides
    rests = [_att("fixpoint", None, None, 0, None, None, 0.0, (x, 0.0)) for x in (-1.0, 1.0)]
    prev_rests = [(fam(a), [None, None, 0.0], a.state) for a in rests]
    assert match(model, prev_rests, [_att("fixpoint", None, None, 0, None, None, 0.0, (1.05, 0.0))]) == [1]
    assert feature_distance([3.0, 2.0, None], [3.3, 2.0, None]) == pytest.approx(0.3 / 3.3)
    assert feature_distance([3.0, 2.0, 0.5], [3.0, None, 0.5]) == np.inf


def test_state_distance_wraps_angles(barrel1):
    a = [0.05, 1.0, 0.0, 0.0, 0.0]
    b = [2 * np.pi - 0.05, 1.0, 0.0, 0.0, 0.0]
    assert state_distance(barrel1, a, b) == pytest.approx(0.1)
    assert state_distance(barrel1, a, []) == np.inf


@pytest.mark.parametrize("kwargs, field", [(dict(name="zeta"), "name"), (dict(values=[]), "values"),
                                           (dict(values=[0.1, 0.1]), "values"), (dict(values=[0.0, np.nan]), "values"),
                                           (dict(n_ic=0), "n_ic"), (dict(feature_tol=0.0), "feature_tol")])
def test_bad_arguments_are_refused_naming_the_field(kwargs, field):
    args = dict(name="tilt", values=[0.0, 0.1], n_ic=4) | kwargs
    with pytest.raises(ParameterError) as err:
        basin_stability(TiltedWell(), TiltedWellParams(), args.pop("name"), args.pop("values"), **args)
    assert err.value.field == field


def run_cli(capsys, *args):
    with pytest.raises(SystemExit) as exit_info:
        main(list(args))
    out, err = capsys.readouterr()
    return exit_info.value.code, out, err


CLI = ("continue-attractors", "--model", "toy_models:TiltedWell", "--param", "tilt", "--from", "0.3", "--to", "0.4",
       "--steps", "2", "--n-ic", "100", "--max-time", "300")  # with the seeds, the batch shape of `sweep`


def test_cli_json_and_plot(capsys, tmp_path):
    figure = tmp_path / "bs.png"
    code, out, err = run_cli(capsys, *CLI, "--json", "--plot", str(figure), "--mark", "saddle-node=0.3849")
    assert code == 0, err
    data = json.loads(out)
    assert data["param"] == "tilt" and data["values"] == [0.3, 0.4] and data["marks"] == {"saddle-node": 0.3849}
    ends = sorted((t["points"][0]["value"], t["points"][-1]["value"]) for t in data["tracks"])
    assert ends == [(0.3, 0.3), (0.3, 0.4)]  # the left rest ends past the saddle-node
    assert figure.stat().st_size > 10_000
    code, out, _ = run_cli(capsys, *CLI)
    assert code == 0 and out.splitlines()[1].split()[0] == "tilt" and "ended" in out


@pytest.mark.parametrize("extra, message", [
    (("--param", "zeta"), "--param = 'zeta' is not allowed: it must be one of tilt, rate"),
    (("--steps", "1"), "--steps = 1 is not allowed"),
    (("--mark", "fold"), "--mark = 'fold' is not allowed"),
    (("--to", "0.3"), "--from/--to = 0.3, 0.3 is not allowed"),
    (("--set", "tilt=1"), "--set tilt is not allowed"),
    (("--feature-tol", "-1"), "--feature-tol = -1.0 is not allowed"),
])
def test_cli_bad_input_exits_2_with_one_line(capsys, extra, message):
    code, _, err = run_cli(capsys, *CLI, *extra)
    assert code == 2 and err.count("\n") == 1 and message in err, err
