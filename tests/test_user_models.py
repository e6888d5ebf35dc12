"""Bring your own model (docs/models.md): a model class defined in the test folder
(`toy_models.TorquedPendulum`, θ'' + γθ' + sin θ = F) loaded by ``module:Class`` and
``file.py:Class``, taken through a catalogue, a cycle and a YAML phase-diagram job, and
checked against closed forms and an independent integration (scipy)."""

import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from test_cli import run_cli

from phasejax.attractors import MappingOptions, catalogue
from phasejax.config import ConfigError, load_job, parse_job
from phasejax.models import ParameterError, get_model, spec
from phasejax.sweeps import run_job

TOY_FILE = Path(__file__).parent / "toy_models.py"
MODULE_SPEC = "toy_models:TorquedPendulum"
FILE_SPEC = f"{TOY_FILE}:TorquedPendulum"
OPTIONS = MappingOptions(t_transient=50, window=30, max_time=400)
DAMPING, TORQUE = 0.5, 0.85  # TorquedParams' defaults: a fixpoint and a rotation coexist


def rotation_period(torque: float, damping: float = DAMPING) -> float:
    """The period of the stable rotation by scipy's DOP853, independent of phasejax: settle
    for 200 s, then the time θ takes to advance 2π."""
    def field(t, y):
        return [y[1], torque - damping * y[1] - math.sin(y[0])]

    settled = solve_ivp(field, (0, 200), [0.0, 3.0], method="DOP853", rtol=1e-11, atol=1e-12).y[:, -1]
    turn = lambda t, y: y[0] - settled[0] - 2 * math.pi  # noqa: E731
    turn.terminal = True
    return float(solve_ivp(field, (0, 100), settled, method="DOP853", rtol=1e-12, atol=1e-12,
                           events=turn).t_events[0][0])


def test_loads_by_module_and_by_file():
    by_module, by_file = get_model(MODULE_SPEC), get_model(FILE_SPEC)
    for model in (by_module, by_file):
        assert type(model).__name__ == "TorquedPendulum" and model.state_names == ("theta", "dtheta")
        assert model.default_params().as_dict() == {"damping": DAMPING, "torque": TORQUE}
    assert get_model(FILE_SPEC) is by_file  # loaded once: jax's caches keyed on the class are hit again
    assert spec.parameter_names(FILE_SPEC) == ("damping", "torque")
    assert spec.state_names(MODULE_SPEC) == ("theta", "dtheta")
    with pytest.raises(ParameterError, match="torque = -1.0 is not allowed"):
        spec.check_values(MODULE_SPEC, {"damping": 0.5, "torque": -1.0})


BAD_SPECS = [
    ("toy_models:Nope", "a class defined in toy_models (it defines"),
    ("toy_models:NOT_A_MODEL", "a subclass of phasejax.models.AbstractModel (docs/models.md), not int 42"),
    ("toy_models:TorquedParams", "a subclass of phasejax.models.AbstractModel (docs/models.md), not the class "
                                 "TorquedParams"),
    ("toy_models:IncompleteModel", "a model class that implements default_params"),
    ("toy_models:AllAngles", "a model with at least one actuator coordinate that is not an angle (actuator_indices "
                             "(), angle_indices (0, 1)"),
    ("no_such_module_xyz:Model", "a model class in an importable module (ModuleNotFoundError"),
    ("missing/model.py:Model", "a model class in a file that exists"),
    ("toy_models:", "a model class as package.module:ClassName or path/to/file.py:ClassName"),
    ("barrel3", "one of fixed_rod, barrel1, barrel2, or a model class as package.module:ClassName"),
]


@pytest.mark.parametrize("model_spec,allowed", BAD_SPECS, ids=[s for s, _ in BAD_SPECS])
def test_a_bad_model_spec_names_the_field_the_value_and_what_is_allowed(capsys, model_spec, allowed):
    with pytest.raises(ParameterError) as err:
        get_model(model_spec)
    assert (err.value.field, err.value.value) == ("model", model_spec) and allowed in err.value.allowed
    code, out, message = run_cli(capsys, "simulate", "--model", model_spec, "--y0", "0,0")
    assert code == 2 and out == ""
    assert f"--model = {model_spec!r} is not allowed: model must be {allowed}" in message
    with pytest.raises(ConfigError) as job_err:
        parse_job({"kind": "phase_diagram", "name": "bad", "model": model_spec,
                   "grid": {"torque": {"values": [0.85]}}})
    assert f"model = {model_spec!r} is not allowed: must be {allowed}" in str(job_err.value)


def test_a_job_refuses_parameters_and_coordinates_the_model_lacks():
    with pytest.raises(ConfigError) as err:
        parse_job({"kind": "phase_diagram", "name": "bad", "model": MODULE_SPEC, "grid": {"a": {"values": [1.0]}},
                   "initial_conditions": {"box": {"dphi": [0, 1]}}})
    assert f"grid.a is not allowed: {MODULE_SPEC} has parameters damping, torque" in str(err.value)


@pytest.fixture(scope="module")
def toy_catalogue():
    model = get_model(MODULE_SPEC)
    return catalogue(model, model.default_params(), n_ic=16, seed=0, options=OPTIONS)


def test_catalogue_finds_the_fixpoint_and_the_rotation(toy_catalogue):
    found = {a.kind: a for a in toy_catalogue.attractors}
    assert sorted((a.kind, a.label) for a in toy_catalogue.attractors) == [("fixpoint", "0:0"), ("rolling", "1:1")]
    fixpoint, rotation = found["fixpoint"], found["rolling"]
    # the closed form: sin θ = F, ω = 0, stable (Re λ = −γ/2 < 0)
    assert np.allclose(np.mod(fixpoint.state, 2 * math.pi), [math.asin(TORQUE), 0.0], atol=1e-6)
    assert fixpoint.certified == "stable"
    period = rotation_period(TORQUE)
    assert rotation.direction == 1 and rotation.certified == "stable"
    assert rotation.period == pytest.approx(period, rel=1e-6)
    assert rotation.mean_velocity == pytest.approx(2 * math.pi / period, rel=1e-6)
    assert sum(a.basin_fraction for a in toy_catalogue.attractors) == pytest.approx(1.0)
    header = repr(toy_catalogue).splitlines()[1]  # named by the model's hooks
    assert "<ω> rad/s" in header and "ampl rad/s" in header and "m/s" not in header


def test_cycle_multipliers_against_the_divergence(capsys):
    """`phasejax cycle` on the file's class: the field's divergence is −γ everywhere, so the
    nontrivial multiplier of the rotation is exactly exp(−γT) (Liouville), the other 1."""
    code, out, err = run_cli(capsys, "cycle", "--model", FILE_SPEC, "--mode", "1:1", "--n-ic", "16", "--json")
    assert code == 0, err
    result = json.loads(out)
    assert result["model"] == FILE_SPEC and result["converged"] and result["winding"] == 1
    period = rotation_period(TORQUE)
    assert result["period"] == pytest.approx(period, rel=1e-6)
    moduli = sorted(math.hypot(*pair) for pair in result["multipliers"])
    assert moduli[0] == pytest.approx(math.exp(-DAMPING * period), rel=1e-6)
    assert moduli[1] == pytest.approx(1.0, abs=1e-6)
    assert result["mean_velocity"] == pytest.approx(2 * math.pi / period, rel=1e-9)
    # the model's own velocity and units, not the barrel's
    assert result["units"] == {"mean_velocity": "rad/s", "period": "s", "state": ["rad", "rad/s"]}


def test_yaml_phase_diagram_job_of_a_file_model(tmp_path):
    """A torque sweep across F = 1, where the fixpoint disappears (sin θ = F has no root);
    the rotation exists at both values. The dataset records the model spec and its file."""
    job_file = tmp_path / "torque.yaml"
    job_file.write_text(f"""kind: phase_diagram
name: torque
model: {FILE_SPEC}
grid:
  torque: {{values: [0.85, 1.2]}}
initial_conditions: {{count: 8, seed: 0}}
mapping: {{t_transient: 50, window: 30, max_time: 300}}
output: {{figures: false}}
""")
    ds, _ = run_job(load_job(job_file), tmp_path / "out", log=lambda _: None)
    assert ds.attrs["model"] == FILE_SPEC
    assert ds.attrs["model_sha256"] == hashlib.sha256(TOY_FILE.read_bytes()).hexdigest()
    assert ds["n_r"].values.tolist() == [1, 1]  # the rotation, certified stable, in both cells
    assert ds["n_nonrolling"].values.tolist() == [1, 0]  # the fixpoint, only below F = 1
    periods = ds["attractor_period"].sel(torque=1.2).values
    assert np.nanmax(periods) == pytest.approx(rotation_period(1.2), rel=1e-5)
    assert ds["attractor_velocity"].attrs["units"] == ds["mean_speed"].attrs["units"] == "rad/s"
    assert ds["attractor_velocity"].attrs["long_name"] == "mean angular velocity <ω>"
    assert ds["torque"].attrs == {"long_name": "torque", "units": "1/s²"}  # TorquedParams' own units


def test_a_resume_after_the_model_file_was_edited_is_refused_and_restart_computes_afresh(tmp_path, capsys):
    """A store holds the rows of one model: once the model's file changes (one default
    edited), the same command refuses with exit 2 naming the change, and --restart computes
    the store afresh with the new file, whose sha256 it then records."""
    model_file = tmp_path / "pendulum.py"
    model_file.write_text(TOY_FILE.read_text())
    job_file = tmp_path / "torque.yaml"
    job_file.write_text(f"""kind: phase_diagram
name: torque
model: {model_file}:TorquedPendulum
grid:
  torque: {{values: [0.85, 1.2]}}
initial_conditions: {{count: 4, seed: 0}}
mapping: {{t_transient: 50, window: 30, max_time: 300}}
certify: false
hopf_line: false
output: {{figures: false}}
""")
    run = ["run", str(job_file), "--out", str(tmp_path / "out"), "--json", "--quiet"]
    code, out, err = run_cli(capsys, *run)
    assert code == 0, err
    tiles = json.loads(out)["tiles_computed_now"]
    before = hashlib.sha256(model_file.read_bytes()).hexdigest()
    model_file.write_text(model_file.read_text().replace("damping: float = 0.5", "damping: float = 0.4"))
    after = hashlib.sha256(model_file.read_bytes()).hexdigest()
    assert after != before
    code, out, err = run_cli(capsys, *run)
    assert code == 2 and out == "" and err.count("\n") == 1
    assert f"was computed with another model source (sha256 {before[:12]} -> sha256 {after[:12]})" in err
    assert "--restart" in err
    code, out, err = run_cli(capsys, *run, "--restart")
    assert code == 0, err
    assert json.loads(out)["tiles_computed_now"] == tiles
    from phasejax.sweeps import open_dataset

    ds = open_dataset(tmp_path / "out" / "torque.zarr")
    assert ds.attrs["model_sha256"] == after
    assert json.loads(ds.attrs["config"])["model"].endswith("pendulum.py:TorquedPendulum")


def test_basin_map_of_a_file_model_is_named_by_its_hooks(tmp_path):
    """A basin slice of the toy pendulum in (θ, ω): its axes carry the model's units, its
    title the job's parameters (the model has no a or ε), its per-class ⟨ω⟩ rad/s; at
    F = 0.85 starts at rest near θ = arcsin F = 1.016 stay at the fixpoint, fast ones rotate."""
    from phasejax.plotting.sweeps import plot_dataset

    job = parse_job({"kind": "basins", "name": "slice", "model": FILE_SPEC, "params": {"torque": TORQUE},
                     "initial_conditions": {"x": {"coordinate": "theta", "linspace": [0.9, 1.1, 2]},
                                            "y": {"coordinate": "dtheta", "linspace": [0.0, 3.5, 2]}},
                     "mapping": {"t_transient": 50, "window": 30, "max_time": 300}, "output": {"figures": False}})
    ds, _ = run_job(job, tmp_path / "out", log=lambda _: None)
    assert ds["theta_0"].attrs == {"long_name": "initial theta", "units": "rad"}  # state_symbols' default: names
    assert ds["dtheta_0"].attrs["units"] == "rad/s"
    assert ds.attrs["parameter_point"] == "torque = 0.85"
    names = [str(n) for n in ds["class"].values]
    reached = [names[k] for k in ds["label"].values[:, 0]]
    assert reached[0].startswith("fixpoint") and reached[1].startswith("rolling")
    assert ds["class_mean_velocity"].attrs["units"] == "rad/s"
    rolling = names.index(reached[1])
    assert ds["class_mean_velocity"].values[rolling] == pytest.approx(2 * math.pi / rotation_period(TORQUE),
                                                                      rel=1e-6)
    (png,) = plot_dataset(ds, tmp_path / "slice.png")
    assert png.exists()


def test_the_documented_example_and_its_job_validate(monkeypatch):
    """docs/models.md's pendulum and configs/pendulum_quick.yaml, with the spec read relative
    to the repository root as the doc runs it (no integration: the doc shows the measured runs)."""
    root = Path(__file__).parent.parent
    monkeypatch.chdir(root)
    job = load_job(root / "configs" / "pendulum_quick.yaml")
    model = get_model(job.model)
    assert job.model == "examples/pendulum.py:DrivenPendulum" and model.state_names == ("theta", "omega", "c", "s")
    assert (model.section_index, model.section_level(model.default_params()), model.actuator_indices) == (3, 0.0, (2,))
    with pytest.raises(ConfigError, match="grid.eps is not allowed: examples/pendulum.py:DrivenPendulum has "):
        parse_job({**job.model_dump(mode="json"), "grid": {"eps": {"values": [0.1]}}})
