"""Parameter schedules against plain and chained integrations."""

import numpy as np
import pytest

from phasejax import integrate
from phasejax.models import ParameterError
from phasejax.protocols import Schedule, integrate_schedule

Y0 = np.array([[0.0, 1.0, 0.1, 0.0, 0.0], [0.3, -2.0, 0.2, 0.0, 0.1]])


@pytest.fixture(scope="module")
def params(barrel1):
    return barrel1.default_params().replace(a=1.9, eps=0.017)


def test_one_segment_equals_plain_integration(barrel1, params):
    """A schedule whose only step is at t0 (or that has none) is `integrate` itself."""
    plain = integrate(barrel1, params.replace(eps=0.02), Y0, 20.0, window=10.0)
    sched = integrate_schedule(barrel1, params, [(0.0, {"eps": 0.02})], Y0, 20.0, window=10.0)
    np.testing.assert_array_equal(sched.final_state, plain.final_state)
    np.testing.assert_allclose(sched.window_t, plain.window_t, atol=1e-9)
    np.testing.assert_array_equal(sched.window, plain.window)
    none = integrate_schedule(barrel1, params, [], Y0, 20.0)
    np.testing.assert_array_equal(none.final_state, integrate(barrel1, params, Y0, 20.0).final_state)


def test_two_segments_equal_two_chained_integrations(barrel1, params):
    first = integrate(barrel1, params, Y0, 7.0)
    second = integrate(barrel1, params.replace(eps=0.02, a=2.0), first.final_state, 20.0, t0=7.0)
    sched = integrate_schedule(barrel1, params, Schedule([(7.0, {"eps": 0.02, "a": 2.0})]), Y0, 20.0)
    np.testing.assert_array_equal(sched.final_state, second.final_state)
    assert np.all(sched.status == 0)
    np.testing.assert_array_equal(sched.n_steps, first.n_steps + second.n_steps)


@pytest.mark.slow  # a batch and each of its runs
def test_a_batch_of_schedules_equals_its_single_runs(barrel1, params):
    """Batch shape (schedules, states); each run as it would be alone. The other
    schedules' cuts only move the renormalisation of (cos φ, sin φ), which the
    RK4 engine does at the end of every piece: that changes the state at the
    1e-7 level (measured 8e-7 after 20 s), never more."""
    scheds = [[(7.0, {"eps": 0.02})], [(3.0, {"eps": 0.03, "a": 2.0}), (11.0, {"eps": 0.02})]]
    batch = integrate_schedule(barrel1, params, scheds, Y0, 20.0, window=15.0, save_dt=0.05)
    assert batch.final_state.shape == (2, 2, 5) and batch.window.shape == (2, 2, 301, 5)
    np.testing.assert_allclose(batch.window_t[[0, -1]], [5.0, 20.0])
    for k, s in enumerate(scheds):
        alone = integrate_schedule(barrel1, params, s, Y0, 20.0, window=15.0, save_dt=0.05)
        np.testing.assert_allclose(batch.final_state[k], alone.final_state, atol=1e-5)
        np.testing.assert_allclose(batch.window[k], alone.window, atol=1e-5)
    # and the schedules did differ
    assert np.max(np.abs(batch.final_state[0] - batch.final_state[1])) > 1e-2


def test_schedule_validation(barrel1, params):
    with pytest.raises(ParameterError, match="schedule"):
        Schedule([(5.0, {"eps": 0.02}), (3.0, {"eps": 0.03})])
    with pytest.raises(ParameterError, match="eps"):
        integrate_schedule(barrel1, params, [(5.0, {"eps": -1.0})], Y0, 10.0)
    with pytest.raises(ParameterError, match="nope"):
        integrate_schedule(barrel1, params, [(5.0, {"nope": 1.0})], Y0, 10.0)
    assert Schedule([(1.0, {"eps": 0.1}), (2.0, {"a": 2.0})]).values_at(2.5) == {"eps": 0.1, "a": 2.0}
