"""The three pieces of the borders on their own: the prediction without JAX, the certified map
built from arrays or from a dataset, the tracer's options, and the adapter's variables."""

import json
import subprocess
import sys
import types

import numpy as np
import pytest
import xarray as xr

from phasejax.errors import ParameterError

CLASSES = ["fixpoint", "rolling 1:1", "backforth_drifting 1:1", "rolling 1:3", "rolling 1:3 #2", "rolling 1:1 +"]
#: (row, col): per slot (class, certified code, direction, basin fraction, period)
CELLS = {
    (0, 0): [(1, 1, 1, 0.6, 2.0), (0, 1, 0, 0.4, np.nan)],
    (0, 1): [(1, 1, -1, 0.5, 2.1), (3, 1, 1, 0.3, 6.0)],     # the 1:1 turns the other way: no start
    (0, 2): [(2, 1, 1, 0.9, 2.5), (3, 0, 1, 0.1, 6.2)],      # back-and-forth drifting; an unstable 1:3
    (1, 0): [(1, -1, 1, 0.7, 2.0), (4, 1, 1, 0.3, 6.1)],     # not converged; a second 1:3 family (rank 2)
    (1, 1): [(1, 1, 1, 0.2, 2.2), (3, 1, 1, 0.8, 5.9)],
    (1, 2): [(5, 1, 1, 1.0, 2.3), (-1, -2, 0, np.nan, np.nan)],  # a class with a direction; an empty slot
}
A, EPS = np.array([1.8, 1.9]), np.array([0.1, 0.2, 0.4])


def _arrays():
    shape = (A.size, EPS.size, 2)
    cls, code, direction = (np.zeros(shape, dtype=t) for t in (np.int32, np.int8, np.int8))
    fraction, period = np.zeros(shape), np.zeros(shape)
    for (i, j), slots in CELLS.items():
        for s, (c, v, d, f, T) in enumerate(slots):
            cls[i, j, s], code[i, j, s], direction[i, j, s], fraction[i, j, s], period[i, j, s] = c, v, d, f, T
    state = np.arange(np.prod(shape) * 3, dtype=float).reshape(shape + (3,))
    return cls, code, direction, fraction, period, state


def _dataset():
    """A finished phase diagram's certified map, as the store holds it (no job run)."""
    cls, code, direction, fraction, period, state = _arrays()
    cell = ("a", "eps", "slot")
    return xr.Dataset({"attractor_class": (cell, cls), "attractor_certified": (cell, code),
                       "attractor_direction": (cell, direction), "attractor_fraction": (cell, fraction),
                       "attractor_period": (cell, period), "attractor_state": (cell + ("coordinate",), state),
                       "n_r": (("a", "eps"), np.array([[0, 1, 1], [0, 1, 0]], dtype=np.int16)),
                       "near_boundary": (("a", "eps"), np.zeros((2, 3), dtype=bool))},
                      coords={"a": A, "eps": EPS, "class": CLASSES})


def _from_arrays():
    from phasejax.sweeps.borders import CertifiedMap
    from phasejax.sweeps.classes import AttractorClass

    cls, code, direction, fraction, period, state = _arrays()
    return CertifiedMap(rows="a", cols="eps", row_values=A, col_values=EPS, attractor_class=cls, stable=code == 1,
                        direction=direction, fraction=fraction, period=period, state=state,
                        classes=[AttractorClass.parse(n) for n in CLASSES], logspace=(False, True))


def test_the_prediction_runs_on_curves_in_memory_without_jax():
    """`predict` on two straight fold curves ε = 0.2 and 0.4 held in a SimpleNamespace: the cells
    between them, in a process where importing it and predicting have loaded no jax."""
    code = """if True:
        import sys, types
        import numpy as np
        from phasejax.sweeps.borders.predict import StableSegment, predict_n_r
        a = np.array([1.0, 2.0])
        curves = [types.SimpleNamespace(type="fold", values={"eps": np.full(2, v), "a": a}) for v in (0.2, 0.4)]
        n_r = predict_n_r([StableSegment("1:1", 1.5, (0.2, 0.4), (0, 1))], curves, "eps", "a",
                          np.array([0.1, 0.3, 0.5]), np.array([1.2, 1.8, 2.5]), logscale=True)
        print(n_r.tolist(), sorted(m for m in sys.modules if m == "jax" or m.startswith("jax.")))
    """
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[[0, 1, 0], [0, 1, 0], [0, 0, 0]] []"


@pytest.fixture(scope="module")
def maps():
    from phasejax.sweeps.borders import map_from_dataset

    ds = _dataset()
    return {"arrays": _from_arrays(), "dataset": map_from_dataset(ds, "a", "eps", (False, True)),
            # a store whose variables come in another order of dimensions is read the same
            "transposed": map_from_dataset(ds.transpose("eps", "a", ...), "a", "eps", (False, True))}


@pytest.mark.parametrize("source", ["arrays", "dataset", "transposed"])
def test_the_map_gives_the_start_candidates_labels_and_modes_worked_out_by_hand(maps, source):
    """Starts are the certified stable entries of the asked modes' rank-1 classes without a
    direction, turning +1: largest basin first, or nearest `start` in the axes' ranges
    (ptp a = 0.1, ptp ε = 0.3); back-and-forth drifting entries are starts that do not roll."""
    m = maps[source]
    as_tuples = lambda cands: [tuple(c) for c in cands]  # noqa: E731
    assert as_tuples(m.candidates(("1:1", "1:3"))) == [
        (0, 2, 0, "1:1", False), (1, 1, 1, "1:3", True), (0, 0, 0, "1:1", True), (0, 1, 1, "1:3", True),
        (1, 1, 0, "1:1", True)]
    assert as_tuples(m.candidates(("1:3",))) == [(1, 1, 1, "1:3", True), (0, 1, 1, "1:3", True)]
    # distances² from (a, ε) = (1.9, 0.1): row 1, ε = 0.2: 1/9 (twice, kept in map order); row 0: 1 + (ε − 0.1)²/0.09
    assert as_tuples(m.candidates(("1:1", "1:3"), {"a": 1.9, "eps": 0.1})) == [
        (1, 1, 0, "1:1", True), (1, 1, 1, "1:3", True), (0, 0, 0, "1:1", True), (0, 1, 1, "1:3", True),
        (0, 2, 0, "1:1", False)]
    assert [c.col for c in m.candidates(("1:1", "1:3"), {"eps": 0.4})] == [2, 1, 1, 1, 0]
    with pytest.raises(ParameterError, match="start = .* not psi"):
        m.candidates(("1:1",), {"psi": 0.1})
    # a cell's stable rolling entry of a period (2 %): unstable, not converged and non-rolling entries are not
    assert m.label_at(1, 1, 6.0) == "1:3" and m.label_at(1, 1, 2.2) == "1:1"
    assert m.label_at(0, 2, 2.5) is None and m.label_at(0, 2, 6.2) is None and m.label_at(1, 0, 2.0) is None
    assert m.label_at(1, 0, 6.1) == "1:3" and m.label_at(1, 2, 2.3) == "1:1"
    assert m.label_at(0, 0, 2.05) is None and m.label_at(0, 0, 2.05, tol=0.03) == "1:1"
    # the 1:M modes stable in at least min_cells cells: 1:1 in three, 1:3 in two (its rank-2 class not counted)
    assert m.auto_modes(2) == ["1:1", "1:3"] and m.auto_modes(3) == ["1:1"] and m.auto_modes(4) == []
    np.testing.assert_array_equal(m.state[1, 2, 1], _arrays()[-1][1, 2, 1])
    assert m.logspace == (False, True) and list(m.axes) == ["a", "eps"]


def test_a_map_of_mismatched_arrays_is_refused_naming_the_array():
    from phasejax.sweeps.borders import CertifiedMap

    good = _from_arrays()
    fields = {f: getattr(good, f) for f in ("rows", "cols", "row_values", "col_values", "attractor_class", "stable",
                                            "direction", "fraction", "period", "state", "classes")}
    with pytest.raises(ParameterError, match=r"^period = .* period must be of attractor_class's shape \(2, 3, 2\)"):
        CertifiedMap(**fields | {"period": good.period[:, :2]})
    with pytest.raises(ParameterError, match=r"^attractor_class = 5 is not allowed: .* < 5 \(the number of classes"):
        CertifiedMap(**fields | {"classes": good.classes[:-1]})
    with pytest.raises(ParameterError, match="^col_values = "):
        CertifiedMap(**fields | {"col_values": [0.1, np.nan, 0.3]})


@pytest.mark.parametrize("field, value, allowed", [
    ("max_branches", 0, "max_branches must be an integer >= 1"),
    ("curve_steps", 2.5, "curve_steps must be an integer >= 1"),
    ("max_steps", True, "max_steps must be an integer >= 1"),
    ("min_cells", -3, "min_cells must be an integer >= 1"),
    ("max_period", -1.0, "max_period must be finite and > 0"),
    ("max_period", float("inf"), "max_period must be finite and > 0"),
    ("modes", "all", "modes must be 'auto' or a list of p:q labels"),
    ("modes", ["1:1", "1-3"], "('1-3' is not one)"),
    ("start", {"a": "x"}, "start['a'] must be one real number"),
    ("start", [1.9], "start must be None or a mapping"),
    ("shooting", {"dt": 0.02}, "shooting must be a cycles.ShootingOptions"),
])
def test_borders_options_refuse_a_bad_value_naming_the_field(field, value, allowed):
    from phasejax.sweeps.borders import BordersOptions

    with pytest.raises(ParameterError) as err:
        BordersOptions(**{field: value})
    assert err.value.field.startswith(field) and str(err.value).startswith(f"{err.value.field} = ")
    assert allowed in str(err.value)


def _job(method="rk4"):
    from phasejax.config import parse_job

    return parse_job({
        "kind": "phase_diagram", "name": "tiny", "model": "barrel1",
        "grid": {"a": {"values": [1.8, 1.9]}, "eps": {"logspace": [0.1, 0.4, 3]}},
        "mapping": {"solver": {"method": method, "dt": 0.02}}, "hopf_line": False,
        "borders": {"modes": ["1:1", "1:3"], "start": {"a": 1.9}, "max_branches": 2, "curve_steps": 7,
                    "max_steps": 11, "max_period": 15, "min_cells": 2},
    })


def test_options_from_a_job_shoot_as_its_certification_does():
    from phasejax.cycles import ShootingOptions
    from phasejax.sweeps.borders import BordersOptions, options_from_job

    expected = BordersOptions(modes=("1:1", "1:3"), min_cells=2, start={"a": 1.9}, max_branches=2, max_steps=11,
                              curve_steps=7, max_period=15.0,
                              shooting=ShootingOptions(method="rk4", dt=0.02, max_newton=8))
    assert options_from_job(_job()) == expected
    adaptive = options_from_job(_job("dopri5")).shooting
    assert (adaptive.method, adaptive.rtol, adaptive.atol, adaptive.max_newton) == ("dopri8", 1e-9, 1e-9, 8)


def test_the_adapter_writes_the_tracers_curves_and_prediction_as_the_store_variables(monkeypatch):
    """`borders_dataset` with the tracer replaced by two fold curves ε = 0.15 and ε = 0.25 over
    a ∈ [1.7, 2.0] bounding one 1:1 segment at a = 1.9: the tracer is handed the dataset's map
    and the job's options, and the variables hold the curves point by point, the prediction
    (the middle column, ε = 0.2) and its agreement with the stored n_r, and the JSON provenance."""
    from phasejax.models import get_model
    from phasejax.sweeps.borders import StableSegment, dataset, options_from_job

    job, ds = _job(), _dataset()
    a = np.array([1.7, 1.85, 2.0])
    origin = types.SimpleNamespace(value=0.25, rolling_side=None)
    curves = [types.SimpleNamespace(type="fold", label="1:1", stable_label=None, stop_reason="bound",
                                    bounds_stability=True, values={"eps": np.full(3, 0.15), "a": a},
                                    origin=types.SimpleNamespace(value=0.15, rolling_side=None),
                                    origin_values={"eps": 0.15, "a": 1.9}),
              types.SimpleNamespace(type="torus", label=None, stable_label="1:1", stop_reason="max_steps",
                                    bounds_stability=False, values={"eps": np.full(3, 0.25), "a": a},
                                    origin=origin, origin_values=None)]
    segments = [StableSegment("1:1", 1.9, (0.15, 0.25), (0, 1))]
    starts = [{"label": "1:1", "a": 1.9, "eps": 0.2}]
    seen = {}

    def tracer(model, base, certified_map, options, log):
        seen.update(base=base, map=certified_map, options=options)
        log("borders: traced")
        return types.SimpleNamespace(curves=curves, segments=segments, starts=starts)

    monkeypatch.setattr(dataset, "trace_borders", tracer)
    lines = []
    out = dataset.borders_dataset(job, ds, get_model("barrel1"), log=lines.append)
    assert lines == ["[tiny] borders: traced"]
    assert seen["options"] == options_from_job(job) and seen["map"].logspace == (False, True)
    assert seen["map"].candidates(("1:1", "1:3")) == _from_arrays().candidates(("1:1", "1:3"))
    assert seen["base"] == get_model("barrel1").default_params()
    expected = {  # name: (dims, dtype, values)
        "border_a": (("border_point",), "float64", np.concatenate([a, a])),
        "border_eps": (("border_point",), "float64", [0.15] * 3 + [0.25] * 3),
        "border_type": (("border_point",), "<U16", ["fold"] * 3 + ["torus"] * 3),
        "border_label": (("border_point",), "<U16", ["1:1"] * 3 + [""] * 3),
        "border_curve": (("border_point",), "int32", [0, 0, 0, 1, 1, 1]),
        "border_bounds_stability": (("border_point",), "bool", [True] * 3 + [False] * 3),
        "border_n_r": (("a", "eps"), "int16", [[0, 1, 0], [0, 1, 0]]),
        "border_agreement": (("a", "eps"), "int8", [[1, 1, 0], [1, 1, 1]]),
    }
    assert sorted(out.data_vars) == sorted(expected) and not out.coords
    for name, (dims, dtype, values) in expected.items():
        assert out[name].dims == dims and out[name].dtype == np.dtype(dtype), name
        np.testing.assert_array_equal(out[name].values, values, err_msg=name)
    assert out["border_a"].attrs == {"long_name": "border curves: a"}
    assert out["border_n_r"].attrs == {"long_name": "n_r predicted from the border curves", "units": "1"}
    assert out["border_agreement"].attrs == {"long_name": "predicted and certified n_r agree",
                                             "description": "1 agree, 0 differ"}
    assert out["border_type"].attrs["description"].startswith("fold, ")
    attrs = out["border_curve"].attrs
    assert attrs["long_name"] == "index of the curve the point belongs to"
    assert json.loads(attrs["starts"]) == starts
    assert json.loads(attrs["curves"]) == [
        {"type": "fold", "label": "1:1", "stable_label": None, "rolling_side": None, "stop_reason": "bound",
         "bounds_stability": True, "origin": {"eps": 0.15, "a": 1.9}},
        {"type": "torus", "label": None, "stable_label": "1:1", "rolling_side": None, "stop_reason": "max_steps",
         "bounds_stability": False, "origin": {"eps": 0.25}}]
    assert json.loads(attrs["segments"]) == [{"label": "1:1", "a": 1.9, "eps": [0.15, 0.25], "curves": [0, 1]}]


def test_only_special_points_at_a_stable_runs_end_may_bound_a_segment():
    """A branch stable on points 1–2 and 5 (of 0–6): the special points between 0 and 1, 2 and
    3, 4 and 5, 5 and 6 can end a stable segment; one between the unstable 3 and 4 cannot, nor a
    point off the chord; at a stable branch end only a period blowup at its very point."""
    from phasejax.sweeps.borders.predict import may_end_a_run, stable_runs

    stable = [False, True, True, False, False, True, False]
    point = lambda k, s: types.SimpleNamespace(X=np.array([float(k), 0.0]), stable=s)  # noqa: E731
    branch = types.SimpleNamespace(points=[point(k, s) for k, s in enumerate(stable)])
    runs = stable_runs(branch)
    assert runs == [(1, 2), (5, 5)]
    special = lambda x, kind="fold", y=0.0: types.SimpleNamespace(X=np.array([x, y]), type=kind)  # noqa: E731
    assert [may_end_a_run(special(x), branch, runs) for x in (0.5, 2.5, 3.5, 4.5, 5.5)] == [True] * 2 + [False] + \
        [True] * 2
    assert not may_end_a_run(special(2.5, y=1.0), branch, runs)  # far off the chord between points 2 and 3
    assert not may_end_a_run(special(9.0, "period_blowup"), branch, runs)  # nowhere near a run
    stable[-1] = True
    branch = types.SimpleNamespace(points=[point(k, s) for k, s in enumerate(stable)])
    runs = stable_runs(branch)
    assert may_end_a_run(special(6.0, "period_blowup"), branch, runs)
    assert not may_end_a_run(special(6.0, "fold"), branch, runs)  # a branch end bounds by its blowup only
    # the rolling margin takes a stable point that does not roll out of its run
    assert stable_runs(branch, margin=np.array([1, 1, -1, 1, 1, 1, 1.0])) == [(1, 1), (5, 6)]
