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


def test_bench_table_marks_scaled_rows(capsys, monkeypatch):
    import pytest

    import phasejax.bench
    from phasejax.cli import main

    row = {"wall_s": 1.0, "compile_s": 0.5, "traj_steps_per_s": 4e7, "steps": 1000, "peak_rss_mb": 300.0,
           "trajectories_measured": 512, "scaled": False}
    canned = {"workload": {"n_trajectories": 512, "t1": 60.0, "dtype": "float64", "host_devices": 2,
                           "machine": {"cores": 2, "cpu": "test"}},
              "results": {"phasejax": row, "scipy_dop853": dict(row, wall_s=120.9, trajectories_measured=4,
                                                                scaled=True)},
              "ratios": {"scipy_dop853": 120.9}, "max_final_state_diff": 1e-3, "tolerance": 1e-2,
              "fraction_within_tolerance_of_phasejax": {"phasejax": 1.0}}
    monkeypatch.setattr(phasejax.bench, "run_benchmark", lambda **kw: canned)
    with pytest.raises(SystemExit) as done:
        main(["bench", "--quick"])
    out = capsys.readouterr().out
    assert done.value.code == 0
    lines = out.splitlines()
    scipy = next(line for line in lines if line.startswith("scipy_dop853"))
    phasejax_row = next(line for line in lines if line.startswith("phasejax"))
    assert "120.90*" in scipy and scipy.split()[-1] == "4" and "*" not in phasejax_row
    assert "* scipy_dop853: measured on 4 of 512 trajectories; its wall time and steps are scaled to 512" in lines
