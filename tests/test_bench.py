"""The benchmark's alternatives compute the same thing as phasejax (a small W1)."""

import json

from phasejax.bench import TOLERANCE, run_benchmark


def test_all_methods_agree_on_a_small_w1():
    out = run_benchmark(size=(64, 5.0), n_scipy=2, log=lambda _: None)
    assert set(out["results"]) == {"phasejax", "vmap_diffrax", "numba_rk4", "numba_rk4_same_formulation",
                                   "scipy_dop853"}
    assert set(out["ratios"]) == set(out["results"]) - {"phasejax"}
    # both numba loops take phasejax's RK4 steps: identical step counts
    assert out["results"]["numba_rk4"]["steps"] == out["results"]["phasejax"]["steps"]
    assert out["max_final_state_diff"] < TOLERANCE
    assert out["fraction_within_tolerance_of_phasejax"]["numba_rk4_same_formulation"] == 1.0
    assert min(out["fraction_within_tolerance_of_phasejax"].values()) > 0.9
    # scipy measures 2 of the 64 and is scaled; the others measure all
    assert out["results"]["scipy_dop853"]["scaled"] and out["results"]["scipy_dop853"]["trajectories_measured"] == 2
    assert not any(r["scaled"] for k, r in out["results"].items() if k != "scipy_dop853")
    json.dumps(out)  # the --json output is serialisable
