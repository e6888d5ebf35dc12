"""The streaming search (`attractors/stream.py`): settling inside the loop, lane refill,
bounded memory, every trajectory accounted for."""

import dataclasses
import math
from typing import ClassVar

import jax.numpy as jnp
import numpy as np
import pytest

from phasejax.attractors import MappingOptions, catalogue
from phasejax.attractors import stream
from phasejax.attractors.mapping import map_initial_conditions
from phasejax.attractors.sampling import default_box, sample_box
from phasejax.attractors.detect import orbit_mean_velocity
from phasejax.flow import RungeKutta, Status, integrate
from phasejax.models import AbstractModel
from toy_models import Roller, RollerParams, StuartLandau

# a state on the one-rod 0:1 cycle at (1.9, 0.25) (barrel at rest, rod vertical, the ball swinging)
ON_MODE_0_1 = [np.pi / 2, 0.0, 0.205342, 2.068932, -0.075247]
JOB_OPTIONS = MappingOptions(t_transient=10.0, window=50.0, max_time=800.0, solver=RungeKutta(dt=0.02))


def test_a_decaying_rocking_is_a_cycle_not_back_and_forth(barrel1):
    """Started on the 0:1 cycle with the barrel rocking (φ' = 0.3), v_b changes sign for
    about 100 s while the rocking dies out. Its section returns repeat to settle_tol long
    before that (checked here on a window from `integrate`): a search judging by returns
    alone reads it as stationary back-and-forth. The stream waits for the drift to stop."""
    p = barrel1.default_params()
    y0 = np.array(ON_MODE_0_1)
    y0[1] = 0.3
    res = integrate(barrel1, p, y0, 200.0, window=200.0, save_dt=0.002, solver=RungeKutta(dt=0.002))
    v = p.R * res.window[:, 1]
    calm = res.window_t[np.nonzero(np.abs(v) > 1e-3)[0][-1]]
    assert 60 < calm < 150  # the rocking outlasts any one period by far
    # upward crossings of x through the midpoint of its range: the returns' states
    x = res.window[:, 2]
    level = 0.5 * (x.max() + x.min())
    up = np.nonzero((x[:-1] < level) & (x[1:] >= level))[0]
    w = ((level - x[up]) / (x[up + 1] - x[up]))[:, None]  # linear between samples 2 ms apart: ~1e-5 off
    returns = ((1 - w) * res.window[up] + w * res.window[up + 1])[:, [1, 3, 4]]  # φ', x', b at x = level
    early = res.window_t[up + 1] < calm - 20
    steps = np.max(np.abs(np.diff(returns, axis=0)), axis=1)
    assert np.any(steps[early[1:]] < 1e-3)  # consecutive returns already agree while it still rocks

    mapped = map_initial_conditions(barrel1, p, y0[None], JOB_OPTIONS)
    assert mapped.kinds[0] == "cycle" and mapped.records.q[0] == 1
    assert mapped.records.time[0] > calm


def test_refilled_lanes_give_the_records_of_one_lane_each(barrel1):
    """120 trajectories through 64 lanes (56 of them enter a lane another one left) and the
    same trajectories 60 at a time, one lane each: the same records. A trajectory enters a
    lane at a block boundary, so it meets the same steps and the same bookkeeping wherever
    it runs. (Under 128 trajectories the search keeps to one device, and with queue chunks
    of 64 all three searches run one compiled loop.)"""
    p = barrel1.default_params()
    y0 = sample_box(barrel1, default_box(barrel1, p), 120, 5)
    settings = dataclasses.replace(JOB_OPTIONS.stream(), max_time=300.0, lanes=64, queue_chunk=64)
    few = stream.stream_search(barrel1, p, y0, settings)
    halves = [stream.stream_search(barrel1, p, y0[i:i + 60], settings) for i in (0, 60)]
    many = lambda field: np.concatenate([getattr(h, field) for h in halves])
    assert set(few.status) >= {Status.OK, Status.OFF_ROD}
    for field in ("kind", "status", "k_returns", "p", "q", "v_changes_sign"):
        np.testing.assert_array_equal(getattr(few, field), many(field), err_msg=field)
    for field in ("period", "amplitude", "time", "window_velocity"):
        np.testing.assert_allclose(getattr(few, field), many(field), rtol=1e-9, atol=1e-12, err_msg=field)
    np.testing.assert_allclose(few.state, many("state"), rtol=1e-9, atol=1e-12)


@pytest.mark.slow  # two batch sizes, each through the loop
def test_memory_does_not_grow_with_the_batch(barrel1, monkeypatch):
    """The arrays handed to the compiled loop are the lanes, one queue chunk and one record
    buffer: the same bytes for 128 and for 1024 initial conditions."""
    sizes = []
    original = stream._compiled

    def recording(model, settings, n_devices):
        run = original(model, settings, n_devices)

        def call(*args):
            sizes.append(sum(np.asarray(leaf).nbytes for leaf in __import__("jax").tree_util.tree_leaves(args)))
            return run(*args)
        return call

    monkeypatch.setattr(stream, "_compiled", recording)
    p = barrel1.default_params()
    settings = dataclasses.replace(JOB_OPTIONS.stream(), max_time=40.0, lanes=64, queue_chunk=64)
    peaks = {}
    for n in (128, 1024):
        sizes.clear()
        records = stream.stream_search(barrel1, p, sample_box(barrel1, default_box(barrel1, p), n, 1), settings)
        assert len(records) == n
        peaks[n] = max(sizes)
    assert peaks[128] == peaks[1024]


def test_every_trajectory_has_a_record_and_a_status(barrel1):
    """Starts that throw the ball off its rod are stopped and recorded as such (off_rod,
    diverged), the others settle or run out of time; none is lost or counted twice."""
    p = barrel1.default_params()
    y0 = sample_box(barrel1, default_box(barrel1, p), 96, 2)
    y0[:8, 3] = 30.0  # a ball thrown along its rod at 30 m/s leaves it at once
    mapped = map_initial_conditions(barrel1, p, y0, dataclasses.replace(JOB_OPTIONS, max_time=60.0))
    r = mapped.records
    assert np.all(r.status[:8] == Status.OFF_ROD) and all(k == "diverged" for k in mapped.kinds[:8])
    assert np.all(r.time[:8] < 1.0)
    ok = r.status == Status.OK
    assert np.all(np.isin(r.kind[ok], (stream.UNSETTLED, stream.FIXPOINT, stream.PERIODIC)))
    assert np.all(r.time[ok & (r.kind == stream.UNSETTLED)] == pytest.approx(60.0))
    assert np.all(np.isfinite(r.state))


def test_the_stream_finds_the_catalogue_of_the_paper_point(barrel1):
    """(1.9, 0.25): the 1:1 and 1:3 rolling modes (each with its mirror twin) and the 0:1
    cycle, with the periods of docs/cycles.md, before a fifth of the old 400 s budget."""
    cat = catalogue(barrel1, barrel1.default_params(), n_ic=64, seed=0, options=JOB_OPTIONS, certify=False)
    found = {(a.kind, a.label, a.direction): a for a in cat.attractors}
    assert {("rolling", "1:1", 1), ("rolling", "1:1", -1), ("rolling", "1:3", 1), ("rolling", "1:3", -1),
            ("cycle", "0:1", 0)} <= set(found)
    assert found[("rolling", "1:1", 1)].period == pytest.approx(1.892351, abs=2e-4)
    assert found[("rolling", "1:3", -1)].period == pytest.approx(3.17586, abs=2e-4)
    assert found[("cycle", "0:1", 0)].period == pytest.approx(1.155558, abs=2e-4)
    assert cat.n_r == 2 and cat.stats["settled_time_median"] < 150


class _CirclingBalls(AbstractModel):
    """A wheel turning at φ' → `speed` and two balls pulled towards (cos Mφ, sin Mφ):
    (x_1, x_2) winds M times about the origin per revolution, a 1:M orbit of period 2π/speed."""

    name: ClassVar[str] = "circling_balls"
    rolls: ClassVar[bool] = True
    winds: int = 3

    @property
    def state_names(self):
        return ("phi", "dphi", "x1", "x2")

    @property
    def angle_indices(self):
        return (0,)

    @property
    def actuator_indices(self):
        return (2, 3)

    def default_params(self):
        return RollerParams(speed=1.5)

    def vector_field(self, t, s, p):
        phi, dphi, x1, x2 = s
        return jnp.stack([dphi, p.speed - dphi, 20.0 * (jnp.cos(self.winds * phi) - x1),
                          20.0 * (jnp.sin(self.winds * phi) - x2)])

    def velocity(self, y, p):
        return y[..., 1]

    def mean_velocity(self, y_start, y_end, duration, p):
        return (y_end[..., 0] - y_start[..., 0]) / duration


@pytest.mark.parametrize("winds", [1, pytest.param(3, marks=pytest.mark.slow), pytest.param(5, marks=pytest.mark.slow)])
def test_two_actuators_count_their_winding_about_the_origin(winds):
    model = _CirclingBalls(winds=winds)
    options = MappingOptions(t_transient=10.0, window=40.0, max_time=200.0)
    mapped = map_initial_conditions(model, model.default_params(), np.array([[0.3, 0.0, 0.0, 0.0]]), options)
    assert mapped.kinds[0] == "rolling" and mapped.records.p[0] == 1 and mapped.records.q[0] == winds
    assert mapped.records.period[0] == pytest.approx(2 * math.pi / 1.5, rel=1e-6)


def test_orbit_mean_velocity_from_the_winding_over_a_period():
    """⟨v⟩ = R · 2πp / T for a Roller orbit of winding p and period T, all rows in one call;
    zero for a model without a winding angle."""
    model = Roller()
    params = model.default_params().replace(R=np.array([1.0, 0.5, 2.0]))
    v = orbit_mean_velocity(model, params, np.zeros((3, 4)), np.array([1, -2, 3]), np.array([2.0, 4.0, 1.5]))
    np.testing.assert_allclose(v, [2 * math.pi / 2.0, -0.5 * 4 * math.pi / 4.0, 2.0 * 6 * math.pi / 1.5])
    assert orbit_mean_velocity(StuartLandau(), None, np.zeros((2, 2)), [0, 0], [1.0, 1.0]).tolist() == [0, 0]
