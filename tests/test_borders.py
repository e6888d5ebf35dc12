"""Borders of the n_r regions: the row-by-row prediction on curves with a known
region, and a small phase-diagram job that computes, stores and draws them."""

import dataclasses
import types

import numpy as np
import pytest

from phasejax.config import parse_job
from phasejax.sweeps import run_job
from phasejax.sweeps.borders import (
    StableSegment,
    predict_n_r,
    reversing_side,
    segment_intervals,
    stability_passed_on,
)


def _curve(eps, a):
    return types.SimpleNamespace(type="fold", values={"eps": np.asarray(eps, float), "a": np.asarray(a, float)})


def test_a_wedge_between_two_curves_closing_in_a_cusp():
    """Two fold curves ε = 0.1 + (a − 1) and ε = 0.5 − (a − 1) meet at a = 1.2: the region
    between them is stable, exactly the cells with ε inside [lo(a), hi(a)] for a < 1.2."""
    a = np.linspace(0.9, 1.4, 11)
    lower, upper = _curve(0.1 + (a - 1), a), _curve(0.5 - (a - 1), a)
    seg = StableSegment("1:1", 1.0, (0.1, 0.5), (0, 1))
    rows = np.array([0.9, 1.0, 1.1, 1.15, 1.25, 1.35])  # none on a boundary, to leave round-off out
    eps = np.linspace(0.0, 0.6, 13) + 0.0125
    predicted = predict_n_r([seg], [lower, upper], "eps", "a", eps, rows, logscale=False)
    inside = (eps[None, :] >= 0.1 + (rows[:, None] - 1)) & (eps[None, :] <= 0.5 - (rows[:, None] - 1))
    np.testing.assert_array_equal(predicted, inside.astype(int))
    assert predicted[4:].sum() == 0 and predicted[:4].sum() > 0  # closed beyond the cusp
    # a second segment of another orbit in the same place counts twice; the same curves held at a
    # range bound (None) keep the interval's end fixed
    held = StableSegment("1:3", 1.0, (0.1, 0.6), (0, None))
    both = predict_n_r([seg, held], [lower, upper], "eps", "a", eps, rows, logscale=False)
    assert both.max() == 2 and np.all(both >= predicted)
    # the same family met again from another start cell is joined, not added
    again = StableSegment("1:1", 1.1, (0.2, 0.4), (0, 1))
    np.testing.assert_array_equal(predict_n_r([seg, again], [lower, upper], "eps", "a", eps, rows, logscale=False),
                                  predicted)
    iv = segment_intervals(held, [lower, upper], "eps", "a", rows, False, (0.0, 0.6))
    np.testing.assert_allclose(iv[:, 1], 0.6)
    np.testing.assert_allclose(iv[:, 0], 0.1 + (rows - 1), atol=1e-12)


def test_a_curve_that_stops_ends_the_region_there():
    a = np.linspace(1.0, 1.2, 5)
    lower = _curve(np.full(5, 0.2), a)
    upper = _curve(np.full(5, 0.4), a)
    seg = StableSegment("1:1", 1.0, (0.2, 0.4), (0, 1))
    rows = np.array([0.9, 1.0, 1.1, 1.3])
    predicted = predict_n_r([seg], [lower, upper], "eps", "a", np.array([0.3]), rows, logscale=True)
    assert predicted[:, 0].tolist() == [0, 1, 1, 0]
    # with no curve at either end (branch points, range bounds) nothing is followed: its own row only
    alone = StableSegment("1:1", 1.0, (0.2, 0.4), (None, None))
    assert predict_n_r([alone], [], "eps", "a", np.array([0.3]), rows, logscale=True)[:, 0].tolist() == [0, 1, 0, 0]


def test_a_branch_point_between_two_stable_runs_bounds_nothing():
    """Two stable runs of one branch one unstable point apart, meeting at a branch point (the
    symmetric cycle's pitchfork: stability passes to the branch not continued) are known at
    their own row only; the same runs meeting at a fold keep their curves, and so does a run
    whose branch point is followed by a long unstable stretch."""
    bp, fold, far = (types.SimpleNamespace(type="branch_point"), types.SimpleNamespace(type="fold"),
                     types.SimpleNamespace(type="fold"))
    curves = [bp, fold, far]
    one = StableSegment("1:3", 2.0, (0.15, 0.26), (1, 0), (14, 279))
    two = StableSegment("1:3", 2.0, (0.26, 1.5), (0, None), (281, 300))
    out = stability_passed_on([(one, 1, 0), (two, 0, None)], curves, 0)
    assert [s.ends for s in out] == [(None, None), (None, None)]
    kept = stability_passed_on([(one, 1, 2), (two, 2, None)], curves, 0)
    assert [s.ends for s in kept] == [one.ends, two.ends]
    apart = dataclasses.replace(two, points=(290, 300))
    assert [s.ends for s in stability_passed_on([(one, 1, 0), (apart, 0, None)], curves, 0)] == [one.ends, two.ends]


def _reversal(eps, a, origin, rolling_side, label="1:1"):
    return types.SimpleNamespace(type="reversal", bounds_stability=True, stable_label=label, params=("eps", "a"),
                                 values={"eps": np.asarray(eps, float), "a": np.asarray(a, float)},
                                 origin=types.SimpleNamespace(value=origin[0], rolling_side=rolling_side),
                                 origin_values={"eps": origin[0], "a": origin[1]})


def test_a_reversal_curve_cuts_the_region_where_the_cycle_stops_rolling():
    """A region bounded left and right by fold curves ε = 0.1 and ε = 0.5, which the row-by-row
    prediction follows from a = 1.0 over every row, and a reversal curve a = 1.1 + (ε − 0.1)
    whose origin at (0.3, 1.3) rolls towards smaller ε (rolling_side −1): below and right of
    it is the rolling side, so the cells above the line (a > 1.1 + ε − 0.1) leave the region,
    also beyond the curve's ends (the line extended along its end pieces)."""
    a = np.linspace(0.9, 1.6, 8)
    lower, upper = _curve(np.full(a.size, 0.1), a), _curve(np.full(a.size, 0.5), a)
    line_eps = np.linspace(0.2, 0.4, 5)
    cut = _reversal(line_eps, 1.1 + (line_eps - 0.1), (0.3, 1.3), -1)
    seg = StableSegment("1:1", 1.0, (0.1, 0.5), (0, 1))
    rows = np.array([0.95, 1.05, 1.15, 1.25, 1.35, 1.45, 1.55])
    eps = np.linspace(0.11, 0.49, 9)
    above = rows[:, None] > 1.1 + (eps[None, :] - 0.1)
    np.testing.assert_array_equal(reversing_side(cut, eps, rows, logscale=False), ~above)
    predicted = predict_n_r([seg], [lower, upper, cut], "eps", "a", eps, rows, logscale=False)
    np.testing.assert_array_equal(predicted, above.astype(int))
    # the orbit rolling on the other side flips the cut; another label's region is left alone
    flipped = _reversal(cut.values["eps"], cut.values["a"], (0.3, 1.3), +1)
    np.testing.assert_array_equal(predict_n_r([seg], [lower, upper, flipped], "eps", "a", eps, rows, False),
                                  (~above).astype(int))
    other = _reversal(cut.values["eps"], cut.values["a"], (0.3, 1.3), -1, label="1:3")
    assert predict_n_r([seg], [lower, upper, other], "eps", "a", eps, rows, False).min() == 1


def _map(eps, entries):
    """A one-row certified map: `entries` {column: (class name, period)}, each a stable entry."""
    from phasejax.sweeps.borders import CertifiedMap
    from phasejax.sweeps.classes import AttractorClass

    names = sorted({name for name, _ in entries.values()})
    cls = np.full((1, eps.size, 1), -1, dtype=np.int32)
    period = np.full((1, eps.size, 1), np.nan)
    for j, (name, T) in entries.items():
        cls[0, j, 0], period[0, j, 0] = names.index(name), T
    return CertifiedMap(rows="a", cols="eps", row_values=[1.9], col_values=eps, attractor_class=cls,
                        stable=np.ones_like(cls, dtype=bool), direction=np.ones_like(cls),
                        fraction=np.ones(cls.shape), period=period, state=np.zeros(cls.shape + (2,)),
                        classes=[AttractorClass.parse(name) for name in names])


def test_a_segment_takes_the_label_of_the_map_cycle_with_its_interpolated_period():
    """The branch's period at a cell is interpolated between its points: with points at ε = 0.1
    and 0.3 of periods 2 and 4, the cell at ε = 0.2 holds period 3 (either point's period is
    33 % off); a cell whose entry has another period is passed over, and with no match the
    segment keeps the start's label with a suffix."""
    from phasejax.sweeps.borders import label_from_map

    eps = np.array([0.1, 0.15, 0.2, 0.25, 0.3])
    branch = types.SimpleNamespace(points=[types.SimpleNamespace(value=v, period=T)
                                           for v, T in ((0.05, 1.5), (0.1, 2.0), (0.3, 4.0), (0.35, 4.5))])
    seg = StableSegment("1:1", 1.9, (0.1, 0.3), (None, None), (1, 2))
    cmap = _map(eps, {2: ("rolling 1:3", 3.0)})
    assert label_from_map(seg, branch, cmap, 0, 0).label == "1:3"
    # the middle cell holds another cycle; the next cell out (ε = 0.25, period 3.5) is the branch's
    cmap = _map(eps, {2: ("rolling 1:1", 9.0), 3: ("rolling 1:3", 3.5)})
    assert label_from_map(seg, branch, cmap, 0, 0).label == "1:3"
    cmap = _map(eps, {2: ("rolling 1:3", 2.0)})  # the nearest point's period, not the branch's here
    assert label_from_map(seg, branch, cmap, 0, 4).label == "1:1/4"


@pytest.fixture(scope="module")
def borders_job(tmp_path_factory):
    job = parse_job({
        "kind": "phase_diagram", "name": "borders", "model": "barrel1",
        "grid": {"a": {"values": [1.85, 1.9, 1.95]}, "eps": {"logspace": [0.15, 0.3, 3]}},
        "initial_conditions": {"count": 12, "seed": 1, "box": {"dphi": [-7, 7]}, "seed_from_neighbours": 2},
        "mapping": {"t_transient": 100, "window": 40, "max_time": 300, "solver": {"dt": 0.02}},
        "hopf_line": False, "output": {"figures": False},
        "borders": {"modes": ["1:3"], "start": {"a": 1.9, "eps": 0.25}, "max_branches": 1, "curve_steps": 6,
                    "max_steps": 60},
    })
    directory = tmp_path_factory.mktemp("borders")
    ds, summary = run_job(job, directory, log=lambda _: None)
    return ds, summary, directory, job


@pytest.mark.slow  # a phase-diagram job with its borders end to end: the barrel's branches and fold curves continued
def test_job_stores_draws_and_compares_borders(borders_job):
    from phasejax.plotting.sweeps import plot_dataset

    ds, summary, directory, job = borders_job
    assert ds.sizes["border_point"] > 0
    types_ = set(ds["border_type"].values)
    assert "fold" in types_
    # every curve stays in the job's box
    assert np.all((ds["border_a"].values >= 1.85 - 1e-9) & (ds["border_a"].values <= 1.95 + 1e-9))
    assert np.all((ds["border_eps"].values >= 0.15 - 1e-9) & (ds["border_eps"].values <= 0.3 + 1e-9))
    # the 1:3 mode's lower fold at a = 1.9 is at eps = 0.189482 (docs/cycles.md, Dopri8 at 1e-11);
    # RK4 at the job's 0.02 s step puts it within 1e-4
    fold = (ds["border_type"].values == "fold") & (np.abs(ds["border_a"].values - 1.9) < 1e-9)
    assert fold.any() and np.min(np.abs(ds["border_eps"].values[fold] - 0.189482)) < 1e-4
    assert np.all(np.isin(ds["border_n_r"].values, np.arange(0, 5)))
    assert set(np.unique(ds["border_agreement"].values)) <= {0, 1}
    agreement = summary["border_agreement"]
    assert agreement["cells_compared"] == int((~ds["near_boundary"].values).sum())
    assert 0.0 <= agreement["fraction"] <= 1.0
    # the summary gives the borders' share of the job's time; a finished store read back computes none
    assert 0.0 < summary["borders_s"] <= summary["wall_s"]
    again = run_job(job, directory, log=lambda _: None)[1]
    assert again["tiles_computed_now"] == 0 and again["borders_s"] is None
    png = plot_dataset(ds, directory, stem="borders")[0]
    assert png.stat().st_size > 10_000
