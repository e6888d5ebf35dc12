"""The benchmark's alternatives compute the same thing as phasejax (a small W1)."""

import json

import pytest

from phasejax.bench import TOLERANCE, run_benchmark


@pytest.mark.slow  # numba, diffrax and scipy compiled and run beside phasejax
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


@pytest.mark.slow  # a job beside numba's W1
def test_phase_diagram_workload_reports_the_job_over_numba_ratio(tmp_path):
    """`--phase-diagram` at a tiny size: a 3-row job, 2 rows of it measured after a warm-up
    row, against a small W1; the ratio is the extrapolated job time over numba's, and the
    measured rows are the first and the last of the grid."""
    import yaml

    from phasejax.bench import run_phase_diagram_benchmark

    job = {"kind": "phase_diagram", "name": "tiny", "model": "barrel1",
           "grid": {"a": {"linspace": [1.5, 2.3, 3]}, "eps": {"values": [0.1, 0.5]}},
           "initial_conditions": {"count": 4, "seed": 0, "seed_from_neighbours": 1},
           "mapping": {"t_transient": 20, "window": 10, "max_time": 60, "solver": {"dt": 0.02}},
           "certify": False, "hopf_line": False}
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(job))
    out = run_phase_diagram_benchmark(path, rows=2, log=lambda _: None, w1_size=(16, 1.0), directory=tmp_path)
    assert (out["rows"], out["rows_measured"], out["whole_job"]) == (3, 2, False)
    assert out["phase_diagram_wall_extrapolated_s"] == pytest.approx(1.5 * out["phase_diagram_wall_s"], rel=1e-3)
    assert out["ratio"] == pytest.approx(out["phase_diagram_wall_extrapolated_s"] / out["numba_rk4"]["wall_s"],
                                         rel=1e-2)
    # 2 rows x 2 cells x 4 random starts, plus seeds from the first measured row's attractors in the second
    assert 16 <= out["trajectories_measured"] <= 16 + 2
    assert out["borders_s"] is None and out["ratio_without_borders"] is None  # rows: no borders
    assert out["numba_rk4"]["steps"] == 16 * 100  # W1's numba loop at dt = 0.01 to t = 1
    # W1 timed before and after the job; the ratio's denominator is their mean
    before, after = out["numba_rk4"]["runs_s"]
    assert out["numba_rk4"]["wall_s"] == pytest.approx(0.5 * (before + after), rel=2e-3)
    json.dumps(out)
    with pytest.raises(ValueError, match="rows = 3"):
        run_phase_diagram_benchmark(path, rows=3, log=lambda _: None, w1_size=(16, 1.0))


def test_bench_phase_diagram_option_prints_the_ratio(capsys, monkeypatch, tmp_path):
    import phasejax.bench
    from phasejax.cli import main

    seen = {}
    canned = {"job": "fig2", "rows": 50, "rows_measured": 5, "whole_job": False, "phase_diagram_wall_s": 20.0,
              "phase_diagram_wall_extrapolated_s": 200.0, "trajectories_measured": 17000,
              "numba_rk4": {"wall_s": 25.0, "runs_s": [24.0, 26.0]}, "ratio": 8.0}
    monkeypatch.setattr(phasejax.bench, "run_phase_diagram_benchmark",
                        lambda path, rows, log: seen.update(path=path, rows=rows) or canned)
    job = tmp_path / "job.yaml"
    job.write_text("kind: phase_diagram\n")
    with pytest.raises(SystemExit) as done:
        main(["bench", "--phase-diagram", str(job), "--rows", "5"])
    assert done.value.code == 0 and seen == {"path": str(job), "rows": 5}
    printed = capsys.readouterr().out
    assert "5 of 50 rows, extrapolated to 200.0 s" in printed
    assert "25.00 s (mean of 24.00 s before and 26.00 s after)" in printed
    with pytest.raises(SystemExit) as done:
        main(["bench", "--rows", "5"])
    assert done.value.code != 0
