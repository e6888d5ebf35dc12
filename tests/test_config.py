"""Job files: every mistake is named (field path, value, what is allowed) before any work starts."""

import copy
from pathlib import Path

import pytest
import yaml

from phasejax.cli import main
from phasejax.config import ConfigError, load_job, parse_job

CONFIGS = Path(__file__).parent.parent / "configs"
BASE = yaml.safe_load((CONFIGS / "ci_snapshot.yaml").read_text())
BASINS = yaml.safe_load((CONFIGS / "basins_1p9_0p25.yaml").read_text())


def changed(base, edit):
    job = copy.deepcopy(base)
    edit(job)
    return job


MISTAKES = [
    ("kind", lambda d: d.update(kind="phase_portrait"), "kind = 'phase_portrait'", "one of phase_diagram, basins"),
    ("no name", lambda d: d.pop("name"), "name = missing", "required"),
    ("model", lambda d: d.update(model="barrel3"), "model = 'barrel3'", "one of fixed_rod, barrel1, barrel2"),
    ("unknown parameter", lambda d: d.update(params={"zeta": 1.0}), "params.zeta = 1.0", "has parameters a, eps"),
    ("negative friction", lambda d: d.update(params={"psi": -1.0}), "params.psi = -1.0", ">= 0"),
    ("grid value out of range", lambda d: d["grid"].update(eps={"linspace": [-0.1, 0.5, 3]}), "grid.eps = -0.1",
     ">= 0"),
    ("swept and fixed", lambda d: d.update(params={"a": 1.0}), "grid.a", "also fixed in params"),
    ("three swept parameters", lambda d: d["grid"].update(psi={"values": [0.1]}), "grid =", "one or two"),
    ("two axis specs", lambda d: d["grid"].update(a={"values": [1.0], "linspace": [1, 2, 3]}), "grid.a =",
     "exactly one of linspace, logspace, values"),
    ("logspace from zero", lambda d: d["grid"].update(eps={"logspace": [0, 1, 3]}), "grid.eps =", "> 0"),
    ("values not increasing", lambda d: d["grid"].update(a={"values": [2.0, 1.0]}), "grid.a =",
     "strictly increasing"),
    ("nan in values", lambda d: d["grid"].update(a={"values": [float("nan")]}), "grid.a.values.0 = nan", "finite"),
    ("no initial conditions", lambda d: d["initial_conditions"].update(count=0), "initial_conditions.count = 0",
     "greater than or equal to 1"),
    ("misspelt key", lambda d: d["initial_conditions"].update(cuont=3), "initial_conditions.cuont = 3",
     "Extra inputs are not permitted"),
    ("box coordinate", lambda d: d["initial_conditions"].update(box={"theta": [0, 1]}),
     "initial_conditions.box.theta", "coordinates are phi, dphi, x, dx, b"),
    ("budget too small", lambda d: d["mapping"].update(max_time=50), "mapping.max_time = 50.0",
     ">= t_transient + window"),
    ("adaptive search", lambda d: d["mapping"].update(solver={"method": "tsit5"}), "solver.method = 'tsit5'",
     "fixed-step methods rk4"),
    ("solver", lambda d: d["mapping"].update(solver={"method": "euler"}), "mapping.solver.method = 'euler'",
     "'rk4', 'rk3', 'heun', 'midpoint', 'ralston', 'tsit5', 'dopri5' or 'dopri8'"),
    ("step not a number", lambda d: d["mapping"].update(solver={"dt": "fast"}), "mapping.solver.dt = 'fast'",
     "valid number"),
    ("name with a slash", lambda d: d.update(name="a/b"), "name = 'a/b'", "must be a plain file name"),
    ("executor", lambda d: d.update(executor={"kind": "slurm"}), "executor.kind = 'slurm'", "'local'"),
]


@pytest.mark.parametrize("edit,named,allowed", [m[1:] for m in MISTAKES], ids=[m[0] for m in MISTAKES])
def test_mistake_is_named(edit, named, allowed):
    with pytest.raises(ConfigError) as err:
        parse_job(changed(BASE, edit))
    message = str(err.value)
    assert named in message and allowed in message and "is not allowed" in message


def test_basins_mistakes():
    job = changed(BASINS, lambda d: d["initial_conditions"]["y"].update(coordinate="dphi"))
    with pytest.raises(ConfigError, match=r"initial_conditions.y.coordinate = 'dphi' is not allowed: it must differ"):
        parse_job(job)
    job = changed(BASINS, lambda d: d["initial_conditions"]["fixed"].update(dphi=1.0))
    with pytest.raises(ConfigError, match=r"initial_conditions.fixed.dphi is not allowed"):
        parse_job(job)


def test_every_shipped_config_validates_and_defaults_fill_in():
    for path in CONFIGS.glob("*.yaml"):
        job = load_job(path)
        assert job.mapping.solver.method == "rk4"
    quick = load_job(CONFIGS / "quick.yaml")
    assert quick.executor.kind == "local" and quick.hopf_line and quick.initial_conditions.seed == 0


def test_cli_validate_and_run_refuse_a_bad_file(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(changed(BASE, lambda d: (d.update(model="barrel3"),
                                                          d["mapping"].update(max_time=50)))))
    for command in ("validate", "run"):
        with pytest.raises(SystemExit) as exit_info:
            main([command, str(bad), *(["--out", str(tmp_path / "out")] if command == "run" else [])])
        assert exit_info.value.code == 2
        err = capsys.readouterr().err
        assert "model = 'barrel3' is not allowed" in err
    assert not (tmp_path / "out").exists()  # nothing half-written
    (tmp_path / "broken.yaml").write_text("kind: [unclosed")
    with pytest.raises(SystemExit):
        main(["validate", str(tmp_path / "broken.yaml")])
    assert "not valid YAML" in capsys.readouterr().err
