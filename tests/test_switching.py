"""The direction-switching experiment and `phasejax switch`."""

import json

import numpy as np
import pytest

from phasejax.cli import main


def run_cli(capsys, *args):
    with pytest.raises(SystemExit) as exit_info:
        main(list(args))
    out, err = capsys.readouterr()
    return exit_info.value.code, out, err


PAPER = ["switch", "--model", "barrel1", "--a", "1.9", "--eps-before", "0.017", "--eps-after", "0.02"]


@pytest.mark.slow  # the paper's protocol end to end
def test_switch_json_paper_protocol(capsys, tmp_path):
    """The paper's protocol: the same start, switched 8 s apart, rolls off in
    opposite directions in the 1:1 mode (docs/switching.md)."""
    plot = tmp_path / "switch.png"
    code, out, err = run_cli(capsys, *PAPER, "--t-switch", "45", "53", "--json", "--plot", str(plot))
    assert code == 0, err
    doc = json.loads(out)
    assert doc["start"]["kind"] == "backforth_stationary"
    runs = doc["runs"]
    assert [r["t_switch"] for r in runs] == [45.0, 53.0]
    assert {"t_switch", "label", "direction", "mean_velocity"} <= set(runs[0]) and "phase" not in runs[0]
    assert [r["label"] for r in runs] == ["1:1", "1:1"]
    assert runs[0]["direction"] == -runs[1]["direction"] != 0
    assert runs[0]["mean_velocity"] == pytest.approx(-runs[1]["mean_velocity"], rel=1e-6)
    assert np.sign(runs[1]["mean_velocity"]) == runs[1]["direction"]
    assert plot.stat().st_size > 10_000


def test_switch_sweep_phase(capsys):
    """--sweep adds a phase in [0, 1) that advances by Δt / T between runs."""
    code, out, err = run_cli(capsys, *PAPER, "--settle", "20", "--sweep", "40", "60", "6", "--json")
    assert code == 0, err
    doc = json.loads(out)
    period = doc["start"]["period"]
    assert period == pytest.approx(17.448, abs=1e-2)
    phases = np.array([r["phase"] for r in doc["runs"]])
    assert np.all((phases >= 0) & (phases < 1))
    steps = np.mod(np.diff(phases), 1.0)
    np.testing.assert_allclose(steps, 4.0 / period, atol=1e-9)
    assert {r["direction"] for r in doc["runs"]} == {-1, 1}


def test_switch_times_greedy_or_repeated_and_bad_input(capsys):
    code, out, err = run_cli(capsys, *PAPER, "--t-switch")
    assert code == 2
    code, out, err = run_cli(capsys, *PAPER)
    assert code == 2 and "--t-switch" in err
    code, out, err = run_cli(capsys, *PAPER, "--t-switch", "1", "--sweep", "0", "1", "2")
    assert code == 2 and "--sweep" in err
    code, out, err = run_cli(capsys, *PAPER, "--t-switch", "-1")
    assert code == 2 and "--t-switch = [-1.0]" in err and ">= 0" in err
