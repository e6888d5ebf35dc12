"""The `phasejax` command line as a user runs it."""

import json
import subprocess
import sys

import pytest

from phasejax.cli import main


def run_cli(capsys, *args):
    with pytest.raises(SystemExit) as exit_info:
        main(list(args))
    out, err = capsys.readouterr()
    return exit_info.value.code, out, err


BAD_INPUT = [
    (["--model", "barrel3", "--y0", "0"], "--model = 'barrel3'", "one of fixed_rod, barrel1, barrel2"),
    (["--model", "barrel1", "--y0", "0,1,0"], "--y0 = '0,1,0'", "needs 5 numbers"),
    (["--model", "barrel2", "--y0", "0,1,0,0,0"], "--y0 = '0,1,0,0,0'", "needs 8 numbers"),
    (["--model", "barrel1", "--y0", "0,1,a,0,0"], "--y0 = '0,1,a,0,0'", "comma-separated numbers"),
    (["--model", "barrel1", "--y0", "0,1,0,0,nan"], "--y0 = nan", "finite"),
    (["--model", "barrel1", "--y0", "0,1,0,0,0", "--t1", "0"], "--t1 = 0.0", "> t0"),
    (["--model", "barrel1", "--y0", "0,1,0,0,0", "--t1", "-5"], "--t1 = -5.0", "> t0"),
    (["--model", "barrel1", "--y0", "0,1,0,0,0", "--a", "inf"], "--a = inf", "finite and > 0"),
    (["--model", "barrel1", "--y0", "0,1,0,0,0", "--eps", "-0.1"], "--eps = -0.1", ">= 0"),
    (["--model", "barrel1", "--y0", "0,1,0,0,0", "--a", "big"], "'big'", "not a valid float"),
    (["--model", "barrel1", "--y0", "0,1,0,0,0", "--window", "700"], "--window = 700.0", "<= t1 - t0"),
    (["--model", "barrel1", "--y0", "0,1,0,0,0", "--set", "psi=-1"], "--set psi = -1.0", ">= 0"),
    (["--model", "barrel1", "--y0", "0,1,0,0,0", "--set", "phi0=1"], "--set phi0 = 1.0", "one of a, eps"),
    (["--model", "barrel1"], "Missing option '--y0'", ""),
]


@pytest.mark.parametrize("args,named,allowed", BAD_INPUT, ids=[" ".join(c[0][2:]) for c in BAD_INPUT])
def test_bad_input_exits_2_with_one_line(capsys, args, named, allowed):
    code, out, err = run_cli(capsys, "simulate", *args)
    assert code == 2
    assert out == ""
    assert err.count("\n") == 1 and err.startswith("phasejax: error: ")
    assert named in err and allowed in err


def test_simulate_json_and_plot(capsys, tmp_path):
    png = tmp_path / "mode.png"
    code, out, err = run_cli(capsys, "simulate", "--model", "barrel1", "--y0", "0,4,0,0,0", "--t1", "20",
                             "--window", "10", "--json", "--plot", str(png))
    assert code == 0
    result = json.loads(out)
    assert set(result) >= {"model", "params", "t1", "final_state", "status", "mean_velocity", "window"}
    assert result["status"] == "ok" and result["params"]["a"] == 1.9 and result["params"]["psi"] == 0.3
    assert len(result["final_state"]) == 5
    # ⟨v_b⟩ is R (φ(t1) − φ(t1 − window)) / window: check it against φ(t1) of a shorter run
    code, out10, _ = run_cli(capsys, "simulate", "--model", "barrel1", "--y0", "0,4,0,0,0", "--t1", "10",
                             "--window", "10", "--json")
    phi10 = json.loads(out10)["final_state"][0]
    assert result["mean_velocity"] == pytest.approx((result["final_state"][0] - phi10) / 10.0, abs=1e-6)
    assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"


def test_fixed_rod_has_no_mean_velocity(capsys):
    code, out, _ = run_cli(capsys, "simulate", "--model", "fixed_rod", "--y0", "0.1,0,0", "--t1", "5",
                           "--window", "1", "--json")
    assert code == 0 and json.loads(out)["mean_velocity"] is None


def test_console_script_runs():
    out = subprocess.run([sys.executable, "-m", "phasejax.cli", "simulate", "--model", "barrel2",
                          "--y0", "0,1,0.1,0,0,0,0,0", "--t1", "2", "--window", "1"],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "status ok" in out.stdout and "mean barrel velocity" in out.stdout and "<v_b> = " in out.stdout
    assert out.stdout.rstrip().endswith("m/s")


def test_attractors_json(capsys):
    code, out, err = run_cli(capsys, "attractors", "--model", "barrel1", "--n-ic", "8", "--seed", "2",
                             "--t-transient", "200", "--window", "60", "--max-time", "260", "--json")
    assert code == 0
    result = json.loads(out)
    assert {"model", "params", "n_ic", "seed", "n_r", "n_backforth", "n_nonrolling", "n_unresolved",
            "n_diverged", "attractors"} <= set(result)
    assert result["n_ic"] == 8 and result["seed"] == 2
    assert sum(a["count"] for a in result["attractors"]) == 8
    keys = {"kind", "label", "p", "q", "direction", "mean_velocity", "period", "amplitude", "basin_fraction",
            "basin_fraction_se", "count", "symmetry_class", "state"}
    assert all(keys <= set(a) for a in result["attractors"])
    assert "early stopping" in err


def test_a_table_on_an_ascii_terminal_degrades_instead_of_failing_half_way(monkeypatch):
    """`attractors`' table holds ⟨v_b⟩ and ±: on a stdout whose encoding lacks them
    (PYTHONIOENCODING=ascii, an old terminal) it is written whole with ASCII stand-ins."""
    import io

    raw = io.BytesIO()
    ascii_out = io.TextIOWrapper(raw, encoding="ascii", write_through=True)
    monkeypatch.setattr(sys, "stdout", ascii_out)
    with pytest.raises(SystemExit) as exit_info:
        main(["attractors", "--model", "barrel1", "--n-ic", "8", "--seed", "2", "--t-transient", "200",
              "--window", "60", "--max-time", "260"])
    assert exit_info.value.code == 0
    text = raw.getvalue().decode("ascii")  # ASCII only, or this raises
    assert "+/-" in text and text.count("\n") >= 4
    assert ascii_out.errors == "phasejax-fallback"


@pytest.mark.parametrize("args,named", [
    (["--model", "barrel1", "--n-ic", "0"], "--n-ic = 0"),
    (["--model", "barrel1", "--eps", "-1"], "--eps = -1.0"),
    (["--model", "barrel1", "--window", "0"], "--window = 0.0"),
    (["--model", "barrel1", "--t-transient", "500", "--max-time", "100"], "--max-time = 100.0"),
    (["--model", "nope"], "--model = 'nope'"),
])
def test_attractors_bad_input(capsys, args, named):
    code, out, err = run_cli(capsys, "attractors", *args)
    assert code == 2 and out == "" and err.count("\n") == 1 and named in err


def test_version_and_bare_command(capsys):
    from importlib.metadata import version

    code, out, err = run_cli(capsys, "--version")
    assert code == 0 and out == f"phasejax {version('phasejax')}\n" and err == ""
    code, out, err = run_cli(capsys)
    assert code == 0 and err == ""
    assert out.startswith("Usage: phasejax") and "Commands:" in out and "--version" in out
    code, help_out, _ = run_cli(capsys, "--help")
    assert code == 0 and help_out == out


def test_run_summary_groups_classes_by_kind():
    from phasejax.cli.jobs import group_classes

    names = (["rolling 1:1", "cycle 0:1", "rolling 1:3", "rolling 1:1 #2"]
             + [f"backforth_stationary 0:{k}" for k in range(1, 8)]
             + ["chaotic"] + [f"chaotic #{k}" for k in range(2, 13)]
             + ["quasiperiodic", "fixpoint", "unresolved", "diverged"])
    assert group_classes(names) == (
        "rolling: 1:1, 1:3, 1:1 #2; cycle: 0:1; backforth_stationary: 0:1, 0:2, 0:3, 0:4 (+3 more); "
        "chaotic: 12 classes; quasiperiodic: 1 class; fixpoint; unresolved; diverged")
    assert group_classes(["rolling 1:1 +", "rolling 1:1 -", "fixpoint", "fixpoint #2"]) == (
        "rolling: 1:1 +, 1:1 -; fixpoint: 2 classes")
    assert group_classes([]) == "none"


def test_run_summary_of_basin_entropy_and_the_uncertainty_exponent():
    from phasejax.cli.jobs import basin_uncertainty

    entropy = {"box_size": 5, "n_boxes": 384, "n_boundary_boxes": 77, "basin_entropy": 0.1004,
               "basin_entropy_stderr": 0.0121, "boundary_basin_entropy": 0.5007, "boundary_basin_entropy_stderr": 0.02}
    exponent = {"alpha": 0.9, "alpha_stderr": 0.05, "eps": [1, 2, 3, 4, 6, 8]}
    assert basin_uncertainty(entropy, exponent) == (
        "basin entropy in boxes of 5 × 5 pixels: S_b = 0.100 ± 0.012, S_bb = 0.501 ± 0.020 (77 of 384 boxes on a "
        "boundary; S_bb ≤ log 2: no conclusion on the boundary)\n"
        "uncertainty exponent over ε = 1–8 pixels: α = 0.900 ± 0.050; boundary dimension 2 − α = 1.100")
    # S_bb > log 2 = 0.693 counts where it is more than two standard errors above it
    assert "S_bb > log 2: the boundary is fractal" in basin_uncertainty(
        entropy | {"boundary_basin_entropy": 0.74}, exponent)
    assert "by less than two standard errors: no conclusion" in basin_uncertainty(
        entropy | {"boundary_basin_entropy": 0.72}, exponent)
    lines = basin_uncertainty(entropy | {"n_boundary_boxes": 0, "boundary_basin_entropy": None,
                                         "boundary_basin_entropy_stderr": None},
                              {"alpha": None, "alpha_stderr": None, "eps": [1]})
    assert "S_bb = undefined (0 of 384 boxes on a boundary; no box holds two classes)" in lines
    assert lines.endswith("uncertainty exponent over ε = 1 pixel: α = undefined")


@pytest.mark.parametrize("name", ["job.zarr", "job.nc"])
def test_plot_writes_beside_the_dataset(capsys, tmp_path, monkeypatch, name):
    import phasejax.plotting.sweeps
    import phasejax.sweeps

    dataset = tmp_path / "results" / name
    seen = {}
    monkeypatch.setattr(phasejax.sweeps, "open_dataset", lambda path: seen.setdefault("opened", path))
    monkeypatch.setattr(phasejax.plotting.sweeps, "plot_dataset",
                        lambda ds, out: [seen.setdefault("out", out)])
    monkeypatch.chdir(tmp_path)
    code, out, err = run_cli(capsys, "plot", str(dataset))
    assert code == 0 and seen["opened"] == dataset
    assert seen["out"] == tmp_path / "results" / "job.png"
    assert err == f"wrote {tmp_path / 'results' / 'job.png'}\n"


@pytest.mark.parametrize("args", [["--help"], ["validate", "configs/quick.yaml"], []], ids=["help", "validate", "bare"])
def test_help_and_validate_do_not_import_jax(args):
    """`phasejax --help` and `validate` answer without starting JAX (fast start)."""
    import pathlib

    root = pathlib.Path(__file__).resolve().parents[1]
    script = ("import sys\nfrom phasejax.cli import main\ntry:\n    main(sys.argv[1:])\nexcept SystemExit as e:\n"
              "    code = e.code\nheavy = sorted(m for m in ('jax', 'equinox', 'diffrax', 'matplotlib', 'xarray')"
              " if m in sys.modules)\nprint('HEAVY', heavy, code, file=sys.stderr)\n")
    done = subprocess.run([sys.executable, "-c", script, *args], capture_output=True, text=True, cwd=root,
                          timeout=60)
    assert "HEAVY [] 0" in done.stderr, done.stderr


def test_import_phasejax_is_lazy_and_still_float64():
    script = ("import sys, phasejax\nassert 'jax' not in sys.modules\nimport jax.numpy as jnp\n"
              "assert jnp.ones(2).dtype == jnp.float64\nassert phasejax.integrate.__module__ == 'phasejax.flow'\n"
              "import jax\nassert jax.config.jax_compilation_cache_dir\nprint('ok')\n")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120,
                          env={k: v for k, v in __import__("os").environ.items() if k != "JAX_ENABLE_X64"})
    assert done.stdout == "ok\n", done.stderr
