"""Borders of the n_r regions: the row-by-row prediction on curves with a known
region, and a small phase-diagram job that computes, stores and draws them."""

import types

import numpy as np
import pytest

from phasejax.config import parse_job
from phasejax.sweeps import run_job
from phasejax.sweeps.borders import StableSegment, predict_n_r, segment_intervals


def _curve(eps, a):
    return types.SimpleNamespace(values={"eps": np.asarray(eps, float), "a": np.asarray(a, float)})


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
    return ds, summary, directory


def test_job_stores_draws_and_compares_borders(borders_job):
    from phasejax.plotting.sweeps import plot_dataset

    ds, summary, directory = borders_job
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
    png = plot_dataset(ds, directory, stem="borders")[0]
    assert png.stat().st_size > 10_000
