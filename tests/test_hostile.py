"""Hostile inputs: the five that once ended in tracebacks, and generated ones (hypothesis).

Every input either works or is refused with one message naming the field; the
generated job files and command lines are checked without running the engine
(its entry points are replaced by a stub that says "reached"), the API's
argument checks with the real functions. `HYPOTHESIS_PROFILE=nightly` (or
`PHASEJAX_NIGHTLY=1`) runs 10x the examples, with fresh random ones (the
default profile is derandomized: the same examples every run).
"""

import contextlib
import copy
import math
import os
import re
import sys
from pathlib import Path

import pytest
import yaml

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, example, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from phasejax.cli import main  # noqa: E402
from phasejax.config import ConfigError, parse_job  # noqa: E402
from phasejax.models import ParameterError, get_model  # noqa: E402
# bound before the command-line tests stub the engine's entry points out
from phasejax import flow  # noqa: E402
from phasejax.attractors import MappingOptions, catalogue  # noqa: E402
from phasejax.flow import integrate as real_integrate  # noqa: E402

settings.register_profile("default", derandomize=True, deadline=None, database=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("nightly", deadline=None, suppress_health_check=[HealthCheck.too_slow])
# HYPOTHESIS_PROFILE=nightly (or PHASEJAX_NIGHTLY=1, which also runs the long fault chain)
PROFILE = os.environ.get("HYPOTHESIS_PROFILE") or (
    "nightly" if os.environ.get("PHASEJAX_NIGHTLY", "") not in ("", "0") else "default")
settings.load_profile(PROFILE)
SCALE = 10 if PROFILE == "nightly" else 1

CONFIGS = Path(__file__).parent.parent / "configs"


def run_cli(capsys, *args):
    with pytest.raises(SystemExit) as exit_info:
        main(list(args))
    out, err = capsys.readouterr()
    return exit_info.value.code, out, err


# ---------------------------------------------------------------- five inputs that once failed badly

@pytest.fixture
def in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "notds.txt").write_text("not a dataset\n")
    (tmp_path / "emptydir").mkdir()
    return tmp_path


FIVE = [
    (["run", str(CONFIGS / "quick.yaml"), "--out", "/proc/x"], "--out = '/proc/x' is not allowed: cannot write there"),
    (["plot", "notds.txt"], "notds.txt: not a dataset"),
    (["plot", "emptydir"], "emptydir: not a dataset"),
    (["simulate", "--model", "barrel1", "--y0", "0,4,0,0,0", "--plot", "/proc/x/r.png"],
     "--plot = '/proc/x/r.png' is not allowed: cannot write there"),
    (["run", "nope/missing.yaml"], "phasejax: error: nope/missing.yaml: cannot be read (No such file or directory)"),
]


@pytest.mark.parametrize("args,message", FIVE, ids=["run-out-proc", "plot-txt", "plot-emptydir", "simulate-plot",
                                                    "missing-job"])
def test_the_five_inputs_exit_2_with_one_line(in_tmp, capsys, args, message):
    code, out, err = run_cli(capsys, *args)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("phasejax: error: ") and message in err
    assert err.count("missing.yaml") <= 1
    assert not (in_tmp / "results").exists()


def test_debug_shows_the_traceback(in_tmp, capsys):
    from phasejax.cli._app import CliError

    with pytest.raises(CliError):
        main(["--debug", "plot", "notds.txt"])


def test_a_failure_during_the_work_exits_1_and_ctrl_c_130(in_tmp, capsys, monkeypatch):
    import phasejax.flow

    def boom(*args, **kwargs):
        raise RuntimeError("solver exploded")

    monkeypatch.setattr(phasejax.flow, "integrate", boom)
    args = ["simulate", "--model", "barrel1", "--y0", "0,4,0,0,0"]
    code, out, err = run_cli(capsys, *args)
    assert code == 1 and err.count("\n") == 1 and "RuntimeError: solver exploded" in err and "--debug" in err

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(phasejax.flow, "integrate", interrupted)
    code, out, err = run_cli(capsys, *args)
    assert code == 130 and err == "phasejax: error: interrupted: rerun the same command to resume\n"


def test_cost_guard_refuses_a_long_job_and_passes_the_shipped_ones(in_tmp, capsys, monkeypatch):
    import phasejax.sweeps
    from phasejax.config import load_job
    from phasejax.sweeps.cost import LIMIT_S, estimate

    monkeypatch.chdir(CONFIGS.parent)  # the shipped jobs name model files relative to the repository
    for path in CONFIGS.glob("*.yaml"):
        assert estimate(load_job(path))["seconds"] < LIMIT_S, path.name
    monkeypatch.chdir(in_tmp)
    big = yaml.safe_load((CONFIGS / "fig2_phase_diagram.yaml").read_text())
    big["grid"]["a"]["linspace"][2] = 200
    (in_tmp / "big.yaml").write_text(yaml.safe_dump(big))
    code, out, err = run_cli(capsys, "run", "big.yaml")
    assert code == 2 and err.count("\n") == 1
    assert "estimated to take up to" in err and "--yes" in err and "smaller" in err
    assert not (in_tmp / "results").exists()

    class Reached(BaseException):
        pass

    def reached(*args, **kwargs):
        raise Reached

    monkeypatch.setattr(phasejax.sweeps, "run_job", reached)
    with pytest.raises(Reached):
        main(["run", "big.yaml", "--yes"])


def test_a_search_beyond_the_time_or_memory_guard_is_refused_before_any_array_exists(in_tmp, capsys, monkeypatch):
    import resource

    from phasejax.sweeps import cost

    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    for args in (["attractors", "--model", "barrel1", "--n-ic", "20000000"],
                 ["cycle", "--model", "barrel1", "--mode", "1:1", "--n-ic", "20000000"],
                 ["continue", "--model", "barrel1", "--mode", "1:1", "--n-ic", "20000000", "--param", "eps",
                  "--range", "0.1", "0.3"]):
        code, out, err = run_cli(capsys, *args)
        assert code == 2 and out == "" and err.count("\n") == 1, err
        assert "--n-ic = 20000000 is not allowed without --yes: the search is estimated to take up to" in err
        assert "make --n-ic or --max-time smaller" in err
    for args, message in [(["hopf", "--model", "barrel1", "--a", "1.9", "--n-scan", "1000000000"],
                           "--n-scan = 1000000000 is not allowed: it must be between 2 and 100000"),
                          (["switch", "--model", "barrel1", "--eps-before", "0.25", "--eps-after", "0.5", "--sweep",
                            "0", "10", "100000000"], "N must be at most 10000")]:
        code, out, err = run_cli(capsys, *args)
        assert code == 2 and err.count("\n") == 1 and message in err, err
    # 2e7 initial states alone would be 0.8 GB: none was made
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before < 200_000  # kB
    monkeypatch.setattr(cost, "memory_limit", lambda: 1 << 20)  # a machine with 2 MiB: memory decides
    code, out, err = run_cli(capsys, "attractors", "--model", "barrel1", "--n-ic", "4096", "--max-time", "10",
                             "--t-transient", "2", "--window", "4")
    assert code == 2 and "GiB of memory (more than half of this machine's, 0.0 GiB)" in err
    assert "up to" not in err  # 4096 x 10 s is well inside the time limit


# ---------------------------------------------------------------- generated job files

# "<field path> = <value> is not allowed: <what is>", or "<field path> is not allowed: ..."
FIELD_LINE = re.compile(r"^\S.*? is not allowed: \S")

BASE_JOBS = [yaml.safe_load((CONFIGS / name).read_text()) for name in ("ci_snapshot.yaml", "basins_1p9_0p25.yaml")]

junk = st.one_of(
    st.none(), st.booleans(), st.integers(-10**12, 10**12),
    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0, -1, 0.0, -0.0, 1e308, -1e308, 10**9]),
    st.text(max_size=6), st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=4),
    st.lists(st.integers(-5, 10**9), max_size=4),
    st.dictionaries(st.text(max_size=4), st.integers(), max_size=2),
)
axis = st.one_of(
    st.fixed_dictionaries({"linspace": st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.integers(-3, 10**9))}),
    st.fixed_dictionaries({"logspace": st.tuples(st.floats(-1, 3), st.floats(-1, 3), st.integers(-3, 40))}),
    st.fixed_dictionaries({"values": st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=5)}),
    st.just({}), st.just({"linspace": [2.0, 1.0, 5]}), st.just({"linspace": [1.0, 2.0, 3], "values": [1.0]}),
)


def _paths(value, prefix=()):
    """Every key path of a nested mapping (the mapping itself included)."""
    yield prefix
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _paths(v, prefix + (k,))


@st.composite
def hostile_jobs(draw):
    job = copy.deepcopy(draw(st.sampled_from(BASE_JOBS)))
    for _ in range(draw(st.integers(1, 3))):
        paths = list(_paths(job))
        path = draw(st.sampled_from(paths))
        parent = job
        for key in path[:-1]:
            parent = parent[key]
        action = draw(st.sampled_from(["junk", "delete", "unknown key", "axis", "grid axis"]))
        if action == "unknown key" or not path:
            target = parent[path[-1]] if path and isinstance(parent[path[-1]], dict) else parent
            if isinstance(target, dict):
                target[draw(st.sampled_from(["colour", "Count", "seed ", "x_", "dt2"]))] = copy.deepcopy(draw(junk))
        elif action == "delete":
            del parent[path[-1]]
        elif action == "junk":
            parent[path[-1]] = copy.deepcopy(draw(junk))
        elif action == "grid axis" and isinstance(job.get("grid"), dict):
            job["grid"][draw(st.sampled_from(["a", "eps", "psi", "zeta"]))] = copy.deepcopy(draw(axis))
        else:
            parent[path[-1]] = copy.deepcopy(draw(axis))  # st.just gives one object: never mutate it
    return job


def _check_refusal(err):
    lines = str(err).splitlines()
    assert lines, "empty message"
    for line in lines:
        assert FIELD_LINE.match(line), line


@settings(max_examples=700 * SCALE)
@given(hostile_jobs())
def test_generated_job_files_are_valid_or_refused_naming_the_field(data):
    from phasejax.sweeps.cost import estimate

    try:
        job = parse_job(data)
    except ConfigError as err:
        _check_refusal(err)
        return
    cost = estimate(job)  # what `phasejax run` does next, before any work
    assert math.isfinite(cost["seconds"]) and cost["seconds"] > 0
    if job.kind == "phase_diagram":
        for axis_ in job.grid.values():
            values = axis_.array()
            assert len(values) >= 1 and all(map(math.isfinite, values))


@settings(max_examples=60 * SCALE)
@given(st.text(max_size=40))
def test_generated_yaml_text_is_valid_or_refused(tmp_path_factory, text):
    from phasejax.config import load_job

    path = tmp_path_factory.getbasetemp() / "generated.yaml"
    path.write_text(text)
    try:
        load_job(path)
    except ConfigError as err:
        message = str(err)
        assert message.startswith(f"{path}: is not valid YAML") or FIELD_LINE.match(message.splitlines()[0]), message


# ---------------------------------------------------------------- what YAML would accept silently

SNAPSHOT_TEXT = (CONFIGS / "ci_snapshot.yaml").read_text()
def _numeric_paths(value, prefix=()):
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _numeric_paths(v, prefix + (k,))
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        yield prefix


@st.composite
def silently_accepted_yaml(draw):
    """A shipped job's YAML text with one of: a key given twice, true/false where a number
    goes, a chain of aliases, a deep nesting; and what its refusal must name."""
    kind = draw(st.sampled_from(["duplicate", "boolean", "aliases", "nesting"]))
    if kind == "duplicate":
        key = draw(st.sampled_from(sorted(BASE_JOBS[0])))
        return kind, f"{SNAPSHOT_TEXT}\n{key}: {draw(st.sampled_from(['1', 'x', '[1, 2]', '{}']))}\n", key
    if kind == "boolean":
        job = copy.deepcopy(BASE_JOBS[0])
        path = draw(st.sampled_from(sorted(_numeric_paths(job))))
        parent = job
        for key in path[:-1]:
            parent = parent[key]
        parent[path[-1]] = draw(st.booleans())
        named = ".".join(str(k) for k in path if not isinstance(k, int))
        return kind, yaml.safe_dump(job), named
    if kind == "aliases":
        depth, fan = draw(st.integers(1, 9)), draw(st.integers(1, 9))
        lines = ['bomb0: &b0 ["lol"]'] + [f"bomb{i}: &b{i} [{', '.join([f'*b{i - 1}'] * fan)}]"
                                          for i in range(1, depth + 1)]
        return kind, SNAPSHOT_TEXT + "\n" + "\n".join(lines) + "\n", "bomb" if depth * fan <= 64 else "alias"
    depth = draw(st.integers(1, 200))
    return kind, f"{SNAPSHOT_TEXT}\nextra: {'[' * depth}1{']' * depth}\n", "extra" if depth < 16 else "nesting"


@settings(max_examples=80 * SCALE)
@given(silently_accepted_yaml())
def test_duplicate_keys_booleans_aliases_and_nesting_are_refused_in_short_lines(tmp_path_factory, case):
    from phasejax.config import MAX_QUOTE, load_job

    kind, text, named = case
    path = tmp_path_factory.getbasetemp() / "silent.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as err:
        load_job(path)
    lines = str(err.value).splitlines()
    for line in lines:
        assert FIELD_LINE.match(line.removeprefix(f"{path}: ")), line
        assert len(line) <= len(str(path)) + 3 * MAX_QUOTE, line[:300]
    assert any(named in line for line in lines), (kind, named, lines)
    if kind == "duplicate":
        assert "given twice" in lines[0]


def test_a_job_file_is_read_only_from_a_regular_file_of_bounded_size(tmp_path):
    from phasejax.config import MAX_JOB_BYTES, load_job

    fifo = tmp_path / "pipe.yaml"
    os.mkfifo(fifo)  # opening it would wait for a writer
    with pytest.raises(ConfigError, match="must be a regular file, not a device, pipe or socket"):
        load_job(fifo)
    with pytest.raises(ConfigError, match="must be a regular file, not a folder"):
        load_job(tmp_path)
    big = tmp_path / "big.yaml"
    big.write_text(SNAPSHOT_TEXT + "#" * MAX_JOB_BYTES)
    with pytest.raises(ConfigError, match=f"at most {MAX_JOB_BYTES:,} bytes"):
        load_job(big)


@pytest.mark.parametrize("name", [".", "..", ".hidden", "a/b", "x" * 101, ""])
def test_a_job_name_that_is_not_a_plain_file_name_is_refused(name):
    job = copy.deepcopy(BASE_JOBS[0])
    job["name"] = name
    with pytest.raises(ConfigError, match=r"^name = .* is not allowed: must be a plain file name"):
        parse_job(job)


def test_output_paths_that_would_be_guessed_at_are_refused(in_tmp, capsys):
    simulate = ["simulate", "--model", "barrel1", "--y0", "0,4,0,0,0"]
    for args, message in [
        (["run", str(CONFIGS / "ci_snapshot.yaml"), "--out", ""], "'' is not allowed: give a file or folder name"),
        ([*simulate, "--plot", ""], "'' is not allowed: give a file or folder name"),
        ([*simulate, "--plot", "trace.foo"], "--plot = 'trace.foo' is not allowed: a figure file ending in .png"),
        (["plot", "notds.txt", "--out", "fig.jpg"], "--out = 'fig.jpg' is not allowed: a .png file"),
    ]:
        code, out, err = run_cli(capsys, *args)
        assert code == 2 and out == "" and err.count("\n") == 1 and message in err, (args, err)
    assert sorted(p.name for p in in_tmp.iterdir()) == ["emptydir", "notds.txt"]  # nothing made


def test_an_error_line_quoting_a_huge_value_is_cut(in_tmp, capsys):
    for args in (["simulate", "--model", "x" * 100_000, "--y0", "0"],
                 ["simulate", "--model", "barrel1", "--y0", "0,4,0,0,0", "--set", "q" * 100_000 + "=1"]):
        code, out, err = run_cli(capsys, *args)
        assert code == 2 and err.count("\n") == 1 and len(err) < 700 and "characters)..." in err, err[:200]
        assert err.startswith("phasejax: error: --")


def test_a_parameter_given_twice_or_a_negative_seed_is_refused(in_tmp, capsys):
    simulate = ["simulate", "--model", "barrel1", "--y0", "0,4,0,0,0"]
    code, out, err = run_cli(capsys, "attractors", "--model", "barrel1", "--seed", "-1")
    assert code == 2 and err.count("\n") == 1 and "'--seed': -1 is not in the range x>=0" in err, err
    for args, message in [(["--set", "psi=0.1", "--set", "psi=0.2"], "--set psi = 0.2 is not allowed: psi is already "
                                                                      "set to 0.1"),
                          (["--a", "1.9", "--set", "a=2.0"], "--a = 1.9 is not allowed: --set a=2.0 gives another "
                                                             "value")]:
        code, out, err = run_cli(capsys, *simulate, *args)
        assert code == 2 and out == "" and err.count("\n") == 1 and message in err, err


def test_a_model_file_that_exits_or_raises_on_import_is_bad_input_naming_it(in_tmp, capsys):
    for name, body in [("exits.py", "import sys\nsys.exit(3)\n"), ("raises.py", "raise RuntimeError('no')\n"),
                       ("broken.py", "def f(:\n")]:
        (in_tmp / name).write_text(body)
        code, out, err = run_cli(capsys, "simulate", "--model", f"{name}:M", "--y0", "0,0")
        assert code == 2 and err.count("\n") == 1, err
        assert f"--model = '{name}:M' is not allowed: model must be a file that imports cleanly" in err


# ---------------------------------------------------------------- generated command lines

class Reached(BaseException):
    """The engine stub: the command got past every check of its input."""


@pytest.fixture(scope="module")
def engine_stubbed(tmp_path_factory):
    import phasejax.attractors
    import phasejax.bench
    import phasejax.bifurcations
    import phasejax.cycles
    import phasejax.flow
    import phasejax.sweeps

    def reached(*args, **kwargs):
        raise Reached

    with pytest.MonkeyPatch.context() as mp:
        for module, name in ((phasejax.flow, "integrate"), (phasejax.attractors, "catalogue"),
                             (phasejax.bifurcations, "hopf_curve"), (phasejax.bifurcations, "hopf_points"),
                             (phasejax.cycles, "seed_orbit"), (phasejax.sweeps, "run_job"),
                             (phasejax.bench, "run_benchmark")):
            mp.setattr(module, name, reached)
        folder = tmp_path_factory.mktemp("cli")
        mp.chdir(folder)
        (folder / "job.yaml").write_text((CONFIGS / "ci_snapshot.yaml").read_text())
        (folder / "notds.txt").write_text("x")
        yield folder


NUMBER = st.one_of(st.sampled_from(["0", "-1", "1.9", "0.25", "nan", "inf", "-inf", "1e308", "abc", "", "3",
                                    "1,2", "0x10", "--", "2.5e-3"]),
                   st.floats(allow_nan=True, allow_infinity=True).map(repr), st.integers(-10, 10**6).map(str))
STATE = st.one_of(st.sampled_from(["0,4,0,0,0", "0.1,0,0", "0,1,0.1,0,0,0,0,0", "0,1", "nan,0,0", "a,b", ""]),
                  st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=9).map(
                      lambda v: ",".join(map(repr, v))))
PATH = st.sampled_from(["out.png", "/proc/x/r.png", "sub/dir/f.png", "notds.txt", ".", "job.yaml", "/proc/x",
                        "missing.zarr", "sub"])
MODEL = st.sampled_from(["barrel1", "barrel2", "fixed_rod", "barrel3", ""])
SETTING = st.one_of(st.sampled_from(["psi=0.2", "psi=-1", "phi0=1", "gamma=nan", "m", "=1", "zeta=1", "omega2=0"]),
                    st.tuples(st.sampled_from(["psi", "g", "R", "a"]), NUMBER).map("=".join))

COMMANDS = {
    "simulate": {"--model": MODEL, "--y0": STATE, "--a": NUMBER, "--eps": NUMBER, "--t1": NUMBER, "--window": NUMBER,
                 "--save-dt": NUMBER, "--rtol": NUMBER, "--atol": NUMBER, "--set": SETTING, "--plot": PATH,
                 "--json": None},
    "attractors": {"--model": MODEL, "--a": NUMBER, "--eps": NUMBER, "--n-ic": NUMBER, "--seed": NUMBER,
                   "--t-transient": NUMBER, "--window": NUMBER, "--max-time": NUMBER, "--set": SETTING,
                   "--no-certify": None, "--json": None},
    "hopf": {"--model": MODEL, "--a": NUMBER, "--eps": NUMBER, "--curve": None, "--n-scan": NUMBER,
             "--a-range": st.tuples(NUMBER, NUMBER), "--eps-range": st.tuples(NUMBER, NUMBER), "--set": SETTING,
             "--plot": PATH, "--json": None},
    "cycle": {"--model": MODEL, "--a": NUMBER, "--eps": NUMBER, "--mode": st.sampled_from(["1:1", "1:3", "x", "0:1"]),
              "--direction": st.sampled_from(["1", "-1", "0"]), "--n-ic": NUMBER, "--seed": NUMBER,
              "--segments": NUMBER, "--set": SETTING, "--json": None},
    "continue": {"--model": MODEL, "--a": NUMBER, "--eps": NUMBER, "--mode": st.sampled_from(["1:1", "x"]),
                 "--param": st.sampled_from(["eps", "a", "psi", "zeta"]), "--range": st.tuples(NUMBER, NUMBER),
                 "--max-steps": NUMBER, "--ds-max": NUMBER, "--plot": PATH,
                 "--curves": st.sampled_from(["a", "eps", "zeta"]), "--range2": st.tuples(NUMBER, NUMBER),
                 "--curve-steps": NUMBER, "--n-ic": NUMBER, "--json": None},
    "run": {"job": st.sampled_from(["job.yaml", "missing.yaml", "notds.txt", "."]), "--out": PATH,
            "--netcdf": None, "--no-figures": None, "--json": None, "--yes": None},
    "validate": {"job": st.sampled_from(["job.yaml", "missing.yaml", "notds.txt", "."]), "--json": None},
    "plot": {"dataset": st.sampled_from(["missing.zarr", "notds.txt", ".", "job.yaml"]), "--out": PATH},
    "bench": {"--quick": None, "--json": None},
}


@st.composite
def command_lines(draw):
    command = draw(st.sampled_from(sorted(COMMANDS)))
    options = COMMANDS[command]
    argv = [command]
    for name in draw(st.lists(st.sampled_from(sorted(options)), max_size=7)):
        strategy = options[name]
        if not name.startswith("--"):
            argv.append(draw(strategy))
        elif strategy is None:
            argv.append(name)
        else:
            value = draw(strategy)
            argv += [name, *value] if isinstance(value, tuple) else [name, value]
    if draw(st.integers(0, 9)) == 0:
        argv.insert(draw(st.integers(1, len(argv))), draw(st.sampled_from(["--bogus", "-x", "extra", "--help"])))
    return argv


@settings(max_examples=500 * SCALE, suppress_health_check=[HealthCheck.too_slow])
@given(command_lines())
def test_generated_command_lines_work_or_exit_2_with_one_line(engine_stubbed, argv):
    stdout, stderr = sys.stdout, sys.stderr
    import io

    out, err = io.StringIO(), io.StringIO()
    sys.stdout, sys.stderr = out, err
    try:
        with contextlib.suppress(Reached):
            try:
                main(argv)
            except SystemExit as exit_info:
                code = exit_info.code
                message = err.getvalue()
                assert code in (0, 2), (argv, code, message)
                if code == 2:
                    assert message.count("\n") == 1 and message.startswith("phasejax: error: "), (argv, message)
                    assert "Traceback" not in message
    finally:
        sys.stdout, sys.stderr = stdout, stderr


# ---------------------------------------------------------------- generated API arguments

FLOAT = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.0, -1.0, 1e308]))


def _refused_naming(err, fields):
    assert isinstance(err, ParameterError), repr(err)
    assert err.field in fields and str(err).startswith(f"{err.field} = "), str(err)


@settings(max_examples=150 * SCALE)
@given(a=st.one_of(st.just(1.9), FLOAT), eps=st.one_of(st.just(0.25), FLOAT),
       y0=st.one_of(st.just([0.0, 4.0, 0.0, 0.0, 0.0]), st.lists(FLOAT, max_size=6)),
       t1=st.one_of(st.just(0.5), FLOAT), window=st.one_of(st.just(0.2), st.none(), FLOAT),
       save_dt=st.one_of(st.just(0.05), FLOAT))
@example(a=1.9, eps=0.25, y0=[0.0, 4.0, 0.0, 0.0, 0.0], t1=0.5, window=0.2, save_dt=5e-324)  # found by nightly
def test_integrate_arguments_work_or_are_refused_naming_the_field(a, eps, y0, t1, window, save_dt):
    model = get_model("barrel1")
    valid = (a == 1.9 and eps == 0.25 and len(y0) == 5 and y0[1] == 4.0 and t1 == 0.5 and window in (0.2, None)
             and save_dt == 0.05)
    try:
        params = model.default_params().replace(a=a, eps=eps)
        result = real_integrate(model, params, y0, t1, window=window, save_dt=save_dt,
                                solver=flow.Solver(method="rk4", dt=0.01)) if valid else None
        if not valid:
            real_integrate(model, params, y0, t1, window=window, save_dt=save_dt, chunk_size=0)
    except ParameterError as err:
        _refused_naming(err, {"a", "eps", "y0", "t1", "window", "save_dt", "chunk_size"})
        assert not valid, str(err)
        return
    assert valid and result is not None and math.isfinite(float(result.t_final))


@settings(max_examples=150 * SCALE)
@given(a=st.one_of(st.just(1.9), FLOAT), n_ic=st.one_of(st.just(4), st.integers(-3, 0)),
       t_transient=st.one_of(st.just(10.0), FLOAT), window=st.one_of(st.just(5.0), FLOAT),
       max_time=st.one_of(st.just(20.0), FLOAT), save_dt=st.one_of(st.just(0.05), FLOAT))
def test_catalogue_arguments_are_refused_naming_the_field(a, n_ic, t_transient, window, max_time, save_dt):
    model = get_model("barrel1")
    hypothesis.assume(not (a == 1.9 and n_ic == 4 and t_transient == 10.0 and window == 5.0 and max_time == 20.0
                           and save_dt == 0.05) or True)
    try:
        params = model.default_params().replace(a=a)
        options = MappingOptions(t_transient=t_transient, window=window, max_time=max_time, save_dt=save_dt)
        if n_ic < 1:
            catalogue(model, params, n_ic=n_ic, options=options, certify=False)
        else:
            params.validate()
            return  # every argument valid: the engine's own tests run it
    except ParameterError as err:
        _refused_naming(err, {"a", "n_ic", "t_transient", "window", "max_time", "save_dt"})
        return
    raise AssertionError(f"n_ic = {n_ic} accepted")


@settings(max_examples=150 * SCALE)
@given(a=st.one_of(st.just(1.9), FLOAT), state=st.lists(FLOAT, min_size=0, max_size=7),
       period=FLOAT, winding=st.integers(-3, 3))
@example(a=1.9, state=[0.0, 0.0, 0.0, 0.0, math.inf], period=1.0, winding=0)  # was accepted (full suite)
def test_shoot_arguments_are_refused_naming_the_field(a, state, period, winding):
    from phasejax.cycles import shoot

    model = get_model("barrel1")
    hypothesis.assume(not (len(state) == 5 and all(map(math.isfinite, state)) and math.isfinite(period)
                           and period > 0 and (a == 1.9 or (math.isfinite(a) and a > 0))))
    with pytest.raises(ParameterError) as info:
        shoot(model, model.default_params().replace(a=a), state, period, winding)
    _refused_naming(info.value, {"a", "state", "period"})
