"""The streaming search with a step per lane (an embedded pair, `stream.StreamSettings`):
the attractors of the fixed-step search, periods to the pair's accuracy, a step that
really is each lane's own, refused configurations, a status for every trajectory."""

import dataclasses
import pathlib

import diffrax
import numpy as np
import pytest

from phasejax.attractors import MappingOptions, stream
from phasejax.attractors.mapping import map_initial_conditions
from phasejax.attractors.sampling import default_box, sample_box
from phasejax.errors import ParameterError
from phasejax.flow import Diffrax, RungeKutta, Solver, Status
from phasejax.models.loading import load_model

ROOT = pathlib.Path(__file__).resolve().parents[1]
#: the rotation's period, certified by Newton on the flow map (docs/performance.md, "pyBasin's pendulum")
ROTATION_PERIOD = 1.257644
OPTIONS = dict(t_transient=10.0, window=40.0, max_time=200.0, lanes=64)
ADAPTIVE = MappingOptions(solver=Solver("dopri5", rtol=1e-6, atol=1e-6, dt=0.05), **OPTIONS)
FIXED = MappingOptions(solver=RungeKutta(dt=0.05), **OPTIONS)


@pytest.fixture(scope="module")
def pendulum():
    model = load_model(str(ROOT / "examples/torqued_pendulum.py") + ":TorquedPendulum")
    params = model.default_params()
    return model, params, sample_box(model, default_box(model, params), 128, 7)


@pytest.fixture(scope="module")
def both(pendulum):
    """The same 128 initial conditions mapped with fixed RK4 steps and with the pair."""
    model, params, y0 = pendulum
    return (map_initial_conditions(model, params, y0, FIXED), map_initial_conditions(model, params, y0, ADAPTIVE))


def test_the_pair_finds_the_attractors_of_the_fixed_step_search(both):
    """Rest and rotation, trajectory by trajectory (a start near the basins' border may go
    either way), the rotation's period to the pair's accuracy: within 1e-5 s of the
    certified one at rtol = atol = 1e-6 (fixed RK4 at dt = 0.05 is 3e-5 s off)."""
    fixed, adaptive = both
    assert set(adaptive.kinds) == {"fixpoint", "rolling"}
    assert np.mean(adaptive.kinds == fixed.kinds) >= 0.97
    assert abs(np.mean(adaptive.kinds == "fixpoint") - np.mean(fixed.kinds == "fixpoint")) <= 0.03
    rolling = adaptive.kinds == "rolling"
    r = adaptive.records
    assert np.all(r.p[rolling] == 1) and np.all(r.k_returns[rolling] == 1)
    np.testing.assert_allclose(r.period[rolling], ROTATION_PERIOD, rtol=0, atol=1e-5)
    # the mean angular velocity of the rotation: 2π a period
    np.testing.assert_allclose(adaptive.mean_velocity[rolling], 2 * np.pi / ROTATION_PERIOD, rtol=1e-5)
    same = rolling & (fixed.kinds == "rolling")
    np.testing.assert_allclose(adaptive.mean_velocity[same], fixed.mean_velocity[same], rtol=1e-4)
    # the rest settles by its epochs' extent, read at block ends: both paths within an epoch
    rest = (adaptive.kinds == "fixpoint") & (fixed.kinds == "fixpoint")
    assert np.all(np.abs(r.time[rest] - fixed.records.time[rest]) <= ADAPTIVE.window / 2 + 2.0)


def test_a_trajectory_steps_alone_whatever_lanes_run_beside_it(pendulum, both):
    """The same initial conditions in reverse order (other lane-mates, other lanes, other
    refill times): every trajectory's record is the same, to round-off: its steps and
    their control are its own."""
    model, params, y0 = pendulum
    r = both[1].records
    again = stream.stream_search(model, params, y0[::-1], ADAPTIVE.stream())
    for field in ("kind", "status", "k_returns", "p", "q"):
        np.testing.assert_array_equal(getattr(again, field)[::-1], getattr(r, field), err_msg=field)
    for field in ("period", "time", "amplitude"):
        np.testing.assert_allclose(getattr(again, field)[::-1], getattr(r, field), rtol=1e-12, err_msg=field)


def test_every_trajectory_has_a_status_and_a_step_budget_stops_it(pendulum):
    """At most `max_steps` tries a trajectory: with 300 none settles, each stops as
    max_steps well before max_time, and its record is still written."""
    model, params, y0 = pendulum
    settings = dataclasses.replace(ADAPTIVE.stream(), engine=Solver("dopri5", rtol=1e-6, atol=1e-6, dt=0.05,
                                                                    max_steps=300))
    r = stream.stream_search(model, params, y0, settings)
    assert np.all(r.status == Status.MAX_STEPS) and np.all(r.kind == stream.UNSETTLED)
    assert np.all((r.time > 0) & (r.time < 300 * settings.largest_step + 1e-9))


@pytest.mark.parametrize("tol, first_step, accepted", [(1e-12, 0.125, False), (1e-2, 0.01, True)])
def test_a_rejected_step_leaves_the_lane_where_it_was(pendulum, tol, first_step, accepted):
    """One try each (max_steps = 1): a first step far too long for the tolerance is
    rejected, and the lane stops at t = 0 in its initial state; a short one at a loose
    tolerance is accepted and moves it by exactly that step."""
    model, params, y0 = pendulum
    engine = Solver("dopri5", rtol=tol, atol=tol, dt=first_step, max_steps=1)
    r = stream.stream_search(model, params, y0, dataclasses.replace(ADAPTIVE.stream(), engine=engine))
    assert np.all(r.status == Status.MAX_STEPS)
    if accepted:
        np.testing.assert_allclose(r.time, first_step, rtol=1e-15)
        assert np.all(np.abs(r.state - y0).max(axis=1) > 0)
    else:
        np.testing.assert_array_equal(r.time, 0.0)
        np.testing.assert_array_equal(r.state, y0)


def test_each_lane_has_its_own_step(pendulum):
    """The steps the lanes end with: the rest's grows to the largest allowed (its error
    estimate vanishes as it settles), a rotating lane's stays where its error puts it,
    and they differ from lane to lane."""
    model, params, y0 = pendulum
    settings = dataclasses.replace(ADAPTIVE.stream(), lanes=64)
    layout = stream._Layout(model, settings)
    flat = params.broadcast((64,), np.float64)
    run = stream._compiled(model, settings._shape(64), 1)
    carry, out, written, _ = run(stream._fresh_lanes(layout, 64, flat, np.float64), y0[:64].T, flat,
                                 np.arange(64, dtype=np.int32), np.array([64], np.int32),
                                 stream._records_buffer(layout, 128, np.float64), np.int32(0), settings.knobs())
    assert int(written[0]) == 64
    order = np.argsort(np.asarray(out["traj"])[:64])
    kind, step = np.asarray(out["kind"])[:64][order], np.asarray(carry["h"])
    # a lane keeps its last trajectory's step: lane j ran trajectory j (one each)
    lane_of = np.asarray(out["traj"])[:64][order]
    assert np.array_equal(lane_of, np.arange(64))
    rest, rotating = kind == stream.FIXPOINT, kind == stream.PERIODIC
    assert rest.any() and rotating.any()
    np.testing.assert_allclose(step[rest], settings.largest_step, rtol=1e-12)
    assert np.all(step[rotating] < 0.8 * settings.largest_step)
    assert len(np.unique(step[rotating])) > rotating.sum() // 2


def test_configurations_the_search_cannot_run_are_refused_by_name():
    with pytest.raises(ParameterError, match="rtol"):
        Solver("dopri5", rtol=0.0)
    zero = Diffrax(solver=diffrax.Dopri5(), controller=diffrax.PIDController(rtol=0.0, atol=1e-6))
    with pytest.raises(ParameterError, match="rtol = 0.0.*> 0"):
        MappingOptions(solver=zero)
    constant = Diffrax(solver=diffrax.Dopri5(), controller=diffrax.ConstantStepSize())
    with pytest.raises(ParameterError, match="rtol = None"):
        MappingOptions(solver=constant)
    with pytest.raises(ParameterError, match="solver = 'tsit5'.*embedded pairs \\(dopri5\\)"):
        MappingOptions(solver=Solver("tsit5"))
    with pytest.raises(ParameterError, match="max_step = -0.1"):
        dataclasses.replace(ADAPTIVE.stream(), max_step=-0.1)


def test_provenance_records_the_search_engine():
    from phasejax.config import parse_job
    from phasejax.sweeps.provenance import provenance

    def job(solver):
        return parse_job({"kind": "phase_diagram", "name": "j", "model": "barrel1", "grid": {"a": {"values": [1.9]}},
                          "mapping": {"solver": solver}})

    fixed = provenance(job({"method": "rk4", "dt": 0.02}))
    assert fixed["search_engine"] == "rk4" and fixed["search_dt"] == 0.02 and "search_rtol" not in fixed
    adaptive = provenance(job({"method": "dopri5", "rtol": 1e-6, "atol": 1e-7, "dt": 0.01}))
    assert (adaptive["search_engine"], adaptive["search_rtol"], adaptive["search_atol"],
            adaptive["search_first_step"]) == ("dopri5", 1e-6, 1e-7, 0.01)
