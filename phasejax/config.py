"""YAML job files: the pydantic schema, validated before any work starts.

A job is one of two kinds:

- ``phase_diagram``: an attractor catalogue in every cell of a parameter grid
  (one or two swept parameters), initial conditions sampled from a box;
- ``basins``: one parameter point, initial conditions on a 2-D grid over two
  state coordinates (the others fixed), an attractor label per pixel.

`load_job(path)` returns the validated `Job` or raises `ConfigError`, whose
message names the field path, the bad value and what is allowed. Model
parameters and box coordinates are checked against the model here too, so a
job that validates does not fail later on its inputs.
"""

from __future__ import annotations

import json
import math
import re
import stat
import types
import typing
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
import pydantic
import yaml
from pydantic import BaseModel, ConfigDict, Field

from .errors import ParameterError
from .models import spec
from .models.registry import MODEL_NAMES


class ConfigError(ValueError):
    """A job file that cannot run: one message per mistake, each naming field, value and what is allowed."""


# the most values one axis may have: a grid beyond this is a typo, not a job (and is
# refused before numpy is asked for the array); the cost guard refuses far smaller ones
MAX_AXIS = 10_000
#: a job file is read only if it is a regular file of at most this many bytes (the
#: shipped ones are under 3 kB): a device or an endless stream is never read into memory
MAX_JOB_BYTES = 1 << 20
#: YAML aliases a job file may use, and how deeply its mappings and lists may nest (the
#: schema's deepest field is 4 levels down): an alias bomb or a runaway nesting is refused
#: while it is composed, before anything is expanded or printed
MAX_ALIASES = 64
MAX_DEPTH = 16
#: characters of a value quoted in an error line, at most
MAX_QUOTE = 200


def quoted(value) -> str:
    """repr(value), cut to MAX_QUOTE characters (a line quoting a 100 MB value is no message)."""
    text = repr(value)
    return text if len(text) <= MAX_QUOTE else f"{text[:MAX_QUOTE]}... ({len(text):,} characters)"


def _admits_bool(annotation) -> bool:
    if annotation is bool:
        return True
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        return any(_admits_bool(a) for a in typing.get_args(annotation))
    return False


def _is_model(annotation) -> bool:
    if isinstance(annotation, type):
        return issubclass(annotation, BaseModel)
    return any(_is_model(a) for a in typing.get_args(annotation))


def _holds_bool(value) -> bool:
    """A bool in value, or in its lists and in the values of a mapping of plain values (a
    mapping of mappings is a sub-model's, which checks its own fields)."""
    if isinstance(value, bool):
        return True
    if isinstance(value, (list, tuple)):
        return any(_holds_bool(v) for v in value)
    if isinstance(value, dict):
        return any(_holds_bool(v) for v in value.values() if not isinstance(v, dict))
    return False


class _Strict(BaseModel):
    # NaN and inf are refused in every float field (a budget of inf s would never end)
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    @pydantic.model_validator(mode="before")
    @classmethod
    def _no_booleans_for_numbers(cls, data):
        """YAML's true and false where a number goes: pydantic would read them as 1 and 0."""
        if isinstance(data, dict):
            for name, value in data.items():
                field = cls.model_fields.get(name)
                if field is None or _admits_bool(field.annotation) or (isinstance(value, dict)
                                                                       and _is_model(field.annotation)):
                    continue
                if _holds_bool(value):
                    shown = json.dumps(value, separators=(",", ":"), default=str)[:MAX_QUOTE]
                    raise ValueError(f"{name} = {shown} must be a number or text, not true/false")
        return data


def _finite(value: float, what: str) -> float:
    if not math.isfinite(value):
        raise ValueError(f"{what} must be finite")
    return value


class Axis(_Strict):
    """Values of one swept parameter or coordinate: exactly one of `linspace`,
    `logspace` (bounds, not exponents) or `values`."""

    linspace: tuple[float, float, int] | None = Field(None, description="[low, high, count], evenly spaced.")
    logspace: tuple[float, float, int] | None = Field(
        None, description="[low, high, count], evenly spaced in log; low and high are the values, both > 0.")
    values: list[float] | None = Field(None, description="Explicit values, strictly increasing.")

    @pydantic.model_validator(mode="after")
    def _one_spec(self):
        given = [k for k in ("linspace", "logspace", "values") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError(f"give exactly one of linspace, logspace, values (got {given or 'none'})")
        spec = getattr(self, given[0])
        if given[0] == "values":
            if not spec:
                raise ValueError("values must hold at least one number")
            if len(spec) > MAX_AXIS:
                raise ValueError(f"values must hold at most {MAX_AXIS} numbers (got {len(spec)})")
            for v in spec:
                _finite(v, "every value")
            if any(b <= a for a, b in zip(spec, spec[1:])):
                raise ValueError("values must be strictly increasing")
        else:
            low, high, count = spec
            _finite(low, "low")
            _finite(high, "high")
            if not 1 <= count <= MAX_AXIS:
                raise ValueError(f"count = {count} must be between 1 and {MAX_AXIS}")
            if count > 1 and not low < high:
                raise ValueError(f"low = {low} must be < high = {high}")
            if given[0] == "logspace" and low <= 0:
                raise ValueError(f"logspace bounds must be > 0 (got low = {low})")
        return self

    def array(self) -> np.ndarray:
        if self.values is not None:
            return np.asarray(self.values, dtype=float)
        if self.linspace is not None:
            low, high, count = self.linspace
            return np.linspace(low, high, count)
        low, high, count = self.logspace
        return np.geomspace(low, high, count)


# the engines' method names (phasejax.flow.TABLEAUS, DIFFRAX_SOLVERS), spelt out here so that validating
# a job does not start JAX; tests/test_flow.py checks that the two lists agree
FIXED_STEP_METHODS = ("rk4", "rk3", "heun", "midpoint", "ralston")
ADAPTIVE_METHODS = ("tsit5", "dopri5", "dopri8")
#: the adaptive methods the attractor search runs as its own in-loop embedded pair (phasejax.flow.EMBEDDED_PAIRS)
SEARCH_PAIRS = ("dopri5",)


class SolverConfig(_Strict):
    """The engine of the attractor search (`phasejax.flow.Solver(method, dt=..., rtol=..., atol=...)`)."""

    method: Literal["rk4", "rk3", "heun", "midpoint", "ralston", "tsit5", "dopri5", "dopri8"] = Field(
        "rk4", description="rk4 (production), rk3, heun, midpoint, ralston: fixed-step Runge-Kutta; tsit5, dopri5, "
                           "dopri8: adaptive (diffrax, rtol and atol); the attractor search takes the fixed-step "
                           "ones and dopri5 (its own embedded pair, a step per trajectory).")
    dt: Annotated[float, Field(ge=1e-5, le=0.05)] = Field(
        0.01, description="Step of the fixed-step methods, first step of the adaptive ones (s).")
    rtol: Annotated[float, Field(gt=0, lt=1)] = 1e-8
    atol: Annotated[float, Field(gt=0, lt=1)] = 1e-8

    @property
    def fixed_step(self) -> bool:
        return self.method in FIXED_STEP_METHODS


class MappingConfig(_Strict):
    """Time budgets (s) and tolerances of the attractor search (`attractors.MappingOptions`)."""

    t_transient: Annotated[float, Field(gt=0)] = Field(10.0, description="No trajectory settles before this time (s).")
    window: Annotated[float, Field(gt=0)] = Field(
        100.0, description="Twice the search's epoch (s): a fixpoint stays within settle_tol over window / 2, and a "
                           "cycle must not drift over it.")
    save_dt: Annotated[float, Field(ge=1e-4)] = Field(0.05, description="Largest spacing of the orbit samples that "
                                                                         "grouping compares (s).")
    max_time: Annotated[float, Field(gt=0, le=1e7)] = Field(1600.0,
                                                           description="Integration budget per trajectory (s).")
    settle_tol: Annotated[float, Field(gt=0, lt=1)] = Field(1e-3, description="Relative return tolerance.")
    solver: SolverConfig = SolverConfig()

    @pydantic.model_validator(mode="after")
    def _budget(self):
        if self.t_transient + self.window > self.max_time:
            raise ValueError(f"max_time = {self.max_time} must be >= t_transient + window = "
                             f"{self.t_transient + self.window}")
        if not (self.solver.fixed_step or self.solver.method in SEARCH_PAIRS):
            raise ValueError(f"solver.method = {self.solver.method!r} is not allowed for the attractor search: it "
                             f"needs one of the fixed-step methods {', '.join(FIXED_STEP_METHODS)} or an embedded "
                             f"pair of its own ({', '.join(SEARCH_PAIRS)})")
        steps = self.max_time / self.solver.dt
        if self.solver.fixed_step and steps > 2**31 - 1:  # the search counts a trajectory's steps in 32 bits
            raise ValueError(f"max_time = {self.max_time} must be <= {(2**31 - 1) * self.solver.dt:g} "
                             f"at solver.dt = {self.solver.dt} (2^31 steps a trajectory)")
        if self.window < 4 * self.save_dt:
            raise ValueError(f"window = {self.window} must be >= 4 save_dt = {4 * self.save_dt}")
        return self


class BoxSampler(_Strict):
    """Initial conditions drawn uniformly from a box in state space."""

    count: Annotated[int, Field(ge=1, le=100_000)] = Field(64, description="Initial conditions per cell.")
    seed: Annotated[int, Field(ge=0)] = Field(0, description="Seed; cell c uses the seed sequence (seed, c).")
    box: dict[str, tuple[float, float]] | None = Field(
        None, description="coordinate -> [low, high]; coordinates not given keep the jobs' fixed box's range "
                          "(|dphi| <= 4 rad/s; docs/attractors.md).")
    seed_from_neighbours: Annotated[int, Field(ge=0, le=32)] = Field(
        8, description="Up to this many extra initial conditions per cell: states on the attractors found in the "
                       "neighbouring cells of the previous row (Attractors.jl's seeding). Not counted in basin "
                       "fractions. 0 switches it off.")


class SliceAxis(_Strict):
    coordinate: str = Field(description="A state coordinate of the model, e.g. dphi.")
    linspace: tuple[float, float, int] = Field(description="[low, high, count].")

    @pydantic.model_validator(mode="after")
    def _span(self):
        low, high, count = self.linspace
        _finite(low, "low")
        _finite(high, "high")
        if not 2 <= count <= MAX_AXIS or not low < high:
            raise ValueError(f"linspace = {list(self.linspace)} must have low < high and 2 <= count <= {MAX_AXIS}")
        return self

    def array(self) -> np.ndarray:
        return np.linspace(*self.linspace)


class SliceSampler(_Strict):
    """Initial conditions on a grid over two state coordinates, the others fixed."""

    x: SliceAxis
    y: SliceAxis
    fixed: dict[str, float] = Field(default_factory=dict,
                                    description="Values of the other coordinates (default 0).")


class OutputConfig(_Strict):
    directory: str | None = Field(None, description="Output folder (default results/<name>); --out overrides it.")
    figures: bool = Field(True, description="Write the job's figures (PNG) beside the dataset.")
    netcdf: bool = Field(False, description="Also export the dataset to NetCDF (as --netcdf).")


class ExecutorConfig(_Strict):
    kind: Literal["local", "dask"] = Field(
        "local", description="local: in this process, over all cores; dask: a Dask distributed cluster.")
    address: str | None = Field(None, description="dask: the scheduler's address; null starts a local cluster.")
    n_workers: Annotated[int, Field(ge=1)] = Field(2, description="dask, local cluster: worker processes.")
    processes: bool = Field(True, description="dask, local cluster: workers as processes (false: threads).")
    cells_per_tile: Annotated[int, Field(ge=1)] | None = Field(
        None, description="Cells integrated (and written) together, in whole rows; default: one row when seeding from "
                    "neighbours (seeds cross tile boundaries only), else rows making about 4096 trajectories.")


class _JobBase(_Strict):
    name: str = Field(description="Names the dataset and figures: a plain file name (letters, digits, _ . -, "
                                  "not starting with '.', at most 100 characters).")
    model: str = Field(description=f"One of {', '.join(MODEL_NAMES)}, or a model class as package.module:ClassName "
                                   "or path/to/file.py:ClassName (relative to the current folder; docs/models.md).")
    params: dict[str, float] = Field(default_factory=dict, description="Fixed model parameters (others default).")
    mapping: MappingConfig = MappingConfig()
    output: OutputConfig = OutputConfig()
    executor: ExecutorConfig = ExecutorConfig()
    certify: bool = Field(True, description="Refine every fixpoint and cycle found by Newton and decide its "
                                            "stability (docs/jobs.md); n_r then counts certified stable rolling "
                                            "cycles.")

    @pydantic.field_validator("name")
    @classmethod
    def _plain_name(cls, value):
        if not re.fullmatch(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,99}", value):
            raise ValueError("must be a plain file name: letters, digits, _ . - (not starting with '.'), "
                             "1 to 100 characters")
        return value

    @pydantic.field_validator("model")
    @classmethod
    def _known_model(cls, value):
        if value in MODEL_NAMES:
            return value
        if ":" not in value:
            raise ValueError(f"must be {spec.allowed_models()}")
        from .models.loading import load_model

        try:
            load_model(value)
        except ParameterError as err:
            raise ValueError(f"must be {err.allowed}") from None
        return value


class BordersConfig(_Strict):
    """Borders of the n_r regions by continuation (docs/jobs.md, "Borders")."""

    modes: list[Annotated[str, Field(pattern=r"^[1-9][0-9]*:[1-9][0-9]*$")]] | Literal["auto"] = Field(
        "auto", description="p:q labels of the rolling modes whose borders to compute, e.g. ['1:1', '1:3']; auto: "
                            "the 1:M modes the certified map holds (in at least min_cells cells).")
    start: dict[str, float] | None = Field(
        None, description="Try start cells nearest this point of the grid's parameters first; default: the "
                          "entries with the largest basins first.")
    max_period: Annotated[float, Field(gt=0)] = Field(20.0, description="Branches stop at this period (s).")
    max_steps: Annotated[int, Field(ge=1)] = Field(300, description="Points per direction of a branch at most.")
    curve_steps: Annotated[int, Field(ge=1)] = Field(60, description="Points per direction of a border curve at most.")
    max_branches: Annotated[int, Field(ge=1)] = Field(
        4, description="Branches continued at most: each from a certified stable entry in a cell that the branches "
                        "so far do not explain, largest basin first.")
    min_cells: Annotated[int, Field(ge=1)] = Field(
        3, description="modes: auto takes the 1:M modes certified stable in at least this many cells.")


class PhaseDiagramJob(_JobBase):
    """Attractor catalogues over a grid of one or two parameters."""

    kind: Literal["phase_diagram"]
    grid: dict[str, Axis] = Field(description="Swept parameter -> axis; one or two parameters (first = rows).")
    initial_conditions: BoxSampler = BoxSampler()
    hopf_line: bool = Field(True, description="Compute model A's Hopf line over the grid and store it.")
    borders: BordersConfig | None = Field(None, description="Compute the borders of the n_r regions by "
                                                            "continuation and compare them with the map.")

    @pydantic.model_validator(mode="after")
    def _borders_need_two_parameters(self):
        if self.borders is not None:
            if len(self.grid) != 2:
                raise ValueError(f"borders = {self.borders.model_dump()} must come with a grid of two parameters")
            if not self.certify:
                raise ValueError("borders = ... must come with certify: true (they are compared with certified n_r)")
            if self.borders.start is not None:
                unknown = sorted(set(self.borders.start) - set(self.grid))
                if unknown:
                    raise ValueError(f"borders.start = {self.borders.start} must name grid parameters only "
                                     f"({', '.join(self.grid)}), not {', '.join(unknown)}")
        return self

    @pydantic.field_validator("grid")
    @classmethod
    def _one_or_two(cls, value):
        if not 1 <= len(value) <= 2:
            raise ValueError(f"must sweep one or two parameters (got {len(value)})")
        return value


class BasinsJob(_JobBase):
    """A basin map: the attractor reached from each pixel of a 2-D slice of initial conditions."""

    kind: Literal["basins"]
    initial_conditions: SliceSampler


Job = Annotated[PhaseDiagramJob | BasinsJob, Field(discriminator="kind")]
_JOB = pydantic.TypeAdapter(Job)


# "name = value must be ...": how the cross-field checks above word their errors
_FIELD_MESSAGE = re.compile(r"^(?P<name>\w+) = (?P<value>\S+) (?P<allowed>must be .*)$")


def _path(loc) -> str:
    # a key that is not a plain name is quoted: one with a newline would split the message
    parts = [str(p) if re.fullmatch(r"[\w-]+", str(p)) else repr(p)
             for p in loc if p not in ("phase_diagram", "basins")]
    return ".".join(parts) or "(top level)"


def _check_against_model(job) -> list[str]:
    """Parameters, swept parameters and coordinates that the model does not have or allow."""
    errors = []
    fields = spec.parameter_names(job.model)
    for name, value in job.params.items():
        if name not in fields:
            errors.append(f"params.{name} = {value!r} is not allowed: {job.model} has parameters {', '.join(fields)}")
    swept = job.grid if isinstance(job, PhaseDiagramJob) else {}
    for name in swept:
        if name not in fields:
            errors.append(f"grid.{name} is not allowed: {job.model} has parameters {', '.join(fields)}")
        elif name in job.params:
            errors.append(f"grid.{name} is not allowed: {name} is also fixed in params")
    if errors:
        return errors
    base = {**spec.default_values(job.model), **job.params}
    checks = [("params", base)]
    for name, axis in swept.items():
        for value in axis.array():
            checks.append((f"grid.{name}", {**base, name: float(value)}))
    for where, values in checks:
        try:
            spec.check_values(job.model, values)
        except ParameterError as err:
            prefix = where if where.startswith("grid") else f"params.{err.field}"
            errors.append(f"{prefix} = {err.value!r} is not allowed: {err.field} must be {err.allowed}")
            break
    coordinates = spec.state_names(job.model)
    if isinstance(job, PhaseDiagramJob):
        for name, pair in (job.initial_conditions.box or {}).items():
            if name not in coordinates:
                errors.append(f"initial_conditions.box.{name} is not allowed: coordinates are {', '.join(coordinates)}")
            elif not (math.isfinite(pair[0]) and math.isfinite(pair[1]) and pair[0] <= pair[1]):
                errors.append(f"initial_conditions.box.{name} = {list(pair)} is not allowed: finite [low, high] "
                              "with low <= high")
    else:
        ic = job.initial_conditions
        for where, name in (("x", ic.x.coordinate), ("y", ic.y.coordinate)):
            if name not in coordinates:
                errors.append(f"initial_conditions.{where}.coordinate = {name!r} is not allowed: "
                              f"one of {', '.join(coordinates)}")
        if ic.x.coordinate == ic.y.coordinate:
            errors.append(f"initial_conditions.y.coordinate = {ic.y.coordinate!r} is not allowed: "
                          "it must differ from x's")
        for name, value in ic.fixed.items():
            others = [c for c in coordinates if c not in (ic.x.coordinate, ic.y.coordinate)]
            if name not in others:
                errors.append(f"initial_conditions.fixed.{name} is not allowed: one of the coordinates other "
                              f"than x and y ({', '.join(others)})")
            elif not math.isfinite(value):
                errors.append(f"initial_conditions.fixed.{name} = {value!r} is not allowed: a finite number")
    return errors


def parse_job(data) -> PhaseDiagramJob | BasinsJob:
    """Validate a job given as a mapping (the parsed YAML)."""
    if not isinstance(data, dict):
        raise ConfigError(f"(top level) = {quoted(data)} is not allowed: a job file is a mapping with kind, name, "
                          "model, ...")
    try:
        job = _JOB.validate_python(data)
    except pydantic.ValidationError as err:
        lines = []
        for e in err.errors():
            value = e.get("input")
            path = _path(e["loc"])
            shown = "missing" if e["type"] == "missing" else quoted(value)
            message = e["msg"].removeprefix("Value error, ")
            if e["type"] in ("union_tag_invalid", "union_tag_not_found"):
                kind = value.get("kind") if isinstance(value, dict) else value
                path, shown = "kind", "missing" if kind is None else quoted(kind)
                message = "one of phase_diagram, basins"
            field = _FIELD_MESSAGE.match(message)
            if field:  # a check across fields names the field it blames
                path = f"{path}.{field['name']}" if path != "(top level)" else field["name"]
                shown, message = field["value"], field["allowed"]
            lines.append(f"{path} = {shown} is not allowed: {message}")
        raise ConfigError("\n".join(lines)) from None
    errors = _check_against_model(job)
    if errors:
        raise ConfigError("\n".join(errors))
    return job


class _JobLoader(yaml.SafeLoader):
    """PyYAML's safe loader that refuses a key given twice in one mapping (PyYAML keeps the
    last), more than MAX_ALIASES aliases and nesting deeper than MAX_DEPTH."""

    def __init__(self, stream):
        super().__init__(stream)
        self._aliases = 0
        self._depth = 0

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            self._aliases += 1
            if self._aliases > MAX_ALIASES:
                raise _Refused(f"alias *{self.peek_event().anchor} is not allowed: at most {MAX_ALIASES} "
                              "aliases in a job file", self.peek_event())
        elif self.check_event(yaml.MappingStartEvent, yaml.SequenceStartEvent):
            self._depth += 1
            if self._depth > MAX_DEPTH:
                raise _Refused(f"nesting is not allowed: at most {MAX_DEPTH} levels of mappings and lists",
                               self.peek_event())
            try:
                return super().compose_node(parent, index)
            finally:
                self._depth -= 1
        return super().compose_node(parent, index)

    def construct_mapping(self, node, deep=False):
        first = {}
        for key_node, _ in node.value:
            if isinstance(key_node, yaml.ScalarNode) and key_node.tag != "tag:yaml.org,2002:merge":
                key = key_node.value
                if key in first:
                    raise _Refused(f"{quoted(key)[1:-1]} is not allowed: given twice in one mapping (lines "
                                   f"{first[key] + 1} and {key_node.start_mark.line + 1}; YAML would keep the "
                                   "last)", None)
                first[key] = key_node.start_mark.line
        return super().construct_mapping(node, deep=deep)


class _Refused(Exception):
    def __init__(self, message, event):
        line = getattr(getattr(event, "start_mark", None), "line", None)
        super().__init__(message if line is None else f"line {line + 1}: {message}")


def load_job(path: str | Path) -> PhaseDiagramJob | BasinsJob:
    """Read and validate a YAML job file (a regular file of at most MAX_JOB_BYTES)."""
    path = Path(path)
    try:
        # stat before open: opening a pipe would wait for a writer
        info = path.stat()
        if not stat.S_ISREG(info.st_mode):
            raise ConfigError(f"{path}: is not allowed: a job file must be a regular file, not "
                              f"{'a folder' if stat.S_ISDIR(info.st_mode) else 'a device, pipe or socket'}")
        with open(path, "rb") as f:
            raw = f.read(MAX_JOB_BYTES + 1)
    except OSError as err:
        raise ConfigError(f"{path}: cannot be read ({err.strerror})") from None
    if len(raw) > MAX_JOB_BYTES:
        raise ConfigError(f"{path}: is not allowed: a job file must be at most {MAX_JOB_BYTES:,} bytes "
                          f"(this one is {max(len(raw), info.st_size):,} or more)")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ConfigError(f"{path}: is not valid YAML (not UTF-8 text: byte {err.start})") from None
    try:
        data = yaml.load(text, Loader=_JobLoader)  # noqa: S506  (a SafeLoader)
    except _Refused as err:
        raise ConfigError(f"{path}: {err}") from None
    except yaml.YAMLError as err:
        raise ConfigError(f"{path}: is not valid YAML ({' '.join(str(err).split())[:MAX_QUOTE]})") from None
    except RecursionError:
        raise ConfigError(f"{path}: is not allowed: nested too deeply") from None
    return parse_job(data)


def resolved(job) -> dict:
    """The job with every default filled in, as plain data (stored as provenance)."""
    return job.model_dump(mode="json")
