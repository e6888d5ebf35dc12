"""The click group every command registers with, and the helpers the commands share.

The `phasejax` command line is a thin layer over the Python API.

Every command that computes has ``--json``: one JSON object on stdout and
nothing else there; messages go to stderr. Every command fails with one line
on stderr (no traceback unless ``--debug``): exit code 2 for bad input (an
argument, a job file, a path that cannot be read or written), 1 for a failure
during the work, 130 for Ctrl-C (docs/reliability.md).
"""

from __future__ import annotations

import codecs
import os
import signal
import sys
import tempfile
from pathlib import Path

import click

from ..interrupt import MESSAGE as INTERRUPTED
from ..interrupt import Interrupted
from ..interrupt import handler as _on_sigint
from ..interrupt import reset as _reset_interrupt
from ..models import MODEL_NAMES, ParameterError


def package_version() -> str:
    """The installed distribution's version; phasejax.__version__ where it is not installed."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("phasejax")
    except PackageNotFoundError:
        import phasejax

        return getattr(phasejax, "__version__", "unknown")


class _Group(click.Group):
    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt:  # raised where our SIGINT handler is not installed
            raise Interrupted() from None


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_version(), "--version", prog_name="phasejax", message="%(prog)s %(version)s",
                      help="Print the version and exit.")
@click.option("--debug", is_flag=True, help="On an error, show the Python traceback (also PHASEJAX_DEBUG=1).")
def app(debug):
    """Phase diagrams, attractors and limit cycles of sensorimotor barrel robots."""

# ParameterError fields that are set by an option of their own; the rest by --set.
# A command module with options of its own adds them here.
OPTION_OF_FIELD = {"a": "--a", "eps": "--eps", "y0": "--y0", "t1": "--t1", "window": "--window",
                    "save_dt": "--save-dt", "model": "--model", "rtol": "--rtol", "atol": "--atol",
                    "n_ic": "--n-ic", "t_transient": "--t-transient", "max_time": "--max-time"}


class CliError(Exception):
    """Bad command-line input: printed as one line, exit code 2."""


class OutputPath(click.Path):
    """A path to write to, as a `pathlib.Path`; an empty one is refused (it would mean the
    current folder, which nobody types on purpose as "")."""

    def __init__(self, **kwargs):
        super().__init__(path_type=Path, **kwargs)

    def convert(self, value, param, ctx):
        if isinstance(value, str) and not value.strip():
            self.fail(f"{value!r} is not allowed: give a file or folder name", param, ctx)
        return super().convert(value, param, ctx)


#: the file suffixes a figure may have (matplotlib's savefig formats, without the raw ones)
FIGURE_FORMATS = (".png", ".pdf", ".svg", ".svgz", ".jpg", ".jpeg", ".tif", ".tiff", ".webp", ".eps", ".ps")


def figure_file(option: str, path) -> Path:
    """`path` as a figure file: an image suffix matplotlib writes, and writable (`writable_file`)."""
    path = Path(path)
    if path.suffix.lower() not in FIGURE_FORMATS:
        raise CliError(f"{option} = {str(path)!r} is not allowed: a figure file ending in "
                       f"{', '.join(FIGURE_FORMATS)}")
    return writable_file(option, path)


def _probe(folder: Path) -> None:
    """Write and remove a file in `folder`: the only test of writability that
    holds for every user and file system (os.access lies to root, /proc, ...)."""
    with tempfile.NamedTemporaryFile(dir=folder, prefix=".phasejax-probe-"):
        pass


def _make_writable(path: Path) -> None:
    if path.exists() and not path.is_dir():
        raise NotADirectoryError(20, "it is a file, not a folder")
    path.mkdir(parents=True, exist_ok=True)
    _probe(path)


def writable_dir(option: str, path) -> Path:
    """`path` as an output folder: made if missing, and written to once, before any work."""
    path = Path(path)
    try:
        _make_writable(path)
    except OSError as err:
        raise CliError(f"{option} = {str(path)!r} is not allowed: cannot write there "
                       f"({err.strerror or err})") from None
    return path


def writable_file(option: str, path) -> Path:
    """`path` as an output file: its folder made if missing and written to once, before any work."""
    path = Path(path)
    try:
        if path.is_dir():
            raise IsADirectoryError(21, "it is a folder, not a file")
        _make_writable(path.parent)
        if path.exists() and not os.access(path, os.W_OK):
            raise PermissionError(13, "the file cannot be overwritten")
    except OSError as err:
        raise CliError(f"{option} = {str(path)!r} is not allowed: cannot write there "
                       f"({err.strerror or err})") from None
    return path


def parse_floats(option: str, text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise CliError(f"{option} = {text!r} is not allowed: it must be comma-separated numbers") from None
    return values


def parse_settings(settings: list[str]) -> dict[str, float]:
    out = {}
    for item in settings:
        name, sep, value = item.partition("=")
        if not sep:
            raise CliError(f"--set = {item!r} is not allowed: it must be NAME=VALUE")
        name = name.strip()
        number = parse_floats(f"--set {name}", value)[0]
        if name in out and out[name] != number:
            raise CliError(f"--set {name} = {number!r} is not allowed: {name} is already set to {out[name]!r}")
        out[name] = number
    return out


#: --model's help: the registered names, or a user's class (docs/models.md).
MODEL_HELP = (f"Model: {', '.join(MODEL_NAMES)}, or a model class as package.module:ClassName or "
              "path/to/file.py:ClassName (docs/models.md).")


def trajectory_options(command):
    """The options of one trajectory that `simulate` and `rigid` share: the parameter point,
    the end time and the window recorded before it."""
    for option in reversed([
        click.option("--a", type=float, default=None, help="Neuron gain a (default 1.9)."),
        click.option("--eps", type=float, default=None, help="Adaption rate ε (default 0.25)."),
        click.option("--t1", type=float, default=600.0, show_default=True, help="End time (s)."),
        click.option("--window", type=float, default=100.0, show_default=True,
                     help="Length of the recorded window [t1 - window, t1] (s)."),
        click.option("--save-dt", type=float, default=0.05, show_default=True,
                     help="Sampling interval of the window (s)."),
    ]):
        command = option(command)
    return command


def params_text(params) -> str:
    """'a = 1.9, eps = 0.25' for the barrels (their gain and adaption rate); every field
    for a model without those two."""
    names = [n for n in ("a", "eps") if n in params.field_names()]
    if len(names) < 2:
        names = params.field_names()
    return ", ".join(f"{n} = {float(getattr(params, n)):g}" for n in names)


def guard_search(option: str, n: int, model_name: str, model, options, yes: bool) -> None:
    """Refuse (before any array exists) an attractor search of n initial conditions estimated
    beyond 30 min or half the machine's memory, unless --yes (phasejax/sweeps/cost.py)."""
    from ..sweeps.cost import refusal, search_estimate

    if n < 1:
        raise CliError(f"{option} = {n} is not allowed: it must be an integer >= 1")
    why = refusal(search_estimate(model_name, model.dim, n, options.max_time, options.solver.dt))
    if why is not None and not yes:
        raise CliError(f"{option} = {n} is not allowed without --yes: the search is estimated to take {why}: "
                       f"rerun with --yes to run it anyway, or make {option} or --max-time smaller")


def model_and_params(model: str, a, eps, set_):
    from ..models import get_model

    m = get_model(model, field="model")
    changes = parse_settings(set_)
    for name, value in (("a", a), ("eps", eps)):
        if value is None:
            continue
        if name in changes and changes[name] != value:
            raise CliError(f"--{name} = {value!r} is not allowed: --set {name}={changes[name]!r} gives another value")
        changes[name] = value
    return m, m.default_params().replace(**changes).validate()


#: how a character that the output's encoding lacks is written (an ASCII or Latin-1 terminal,
#: PYTHONIOENCODING=ascii): a table degrades to these rather than stopping half-way
ASCII_FALLBACKS = {"⟨": "<", "⟩": ">", "±": "+/-", "×": "x", "−": "-", "–": "-", "—": "-", "…": "...", "→": "->",
                   "≤": "<=", "≥": ">=", "≈": "~", "²": "^2", "³": "^3", "·": "*", "°": "deg", "ε": "eps",
                   "ω": "omega", "φ": "phi", "θ": "theta", "μ": "mu", "λ": "lambda", "κ": "kappa", "τ": "tau",
                   "γ": "gamma", "ψ": "psi", "β": "beta", "Δ": "Delta", "α": "alpha"}


def _fallback(err: UnicodeError):
    if not isinstance(err, UnicodeEncodeError):
        raise err
    return "".join(ASCII_FALLBACKS.get(ch, "?") for ch in err.object[err.start:err.end]), err.end


codecs.register_error("phasejax-fallback", _fallback)


def _degrade_unencodable_output() -> None:
    for stream in (sys.stdout, sys.stderr):
        encoding = (getattr(stream, "encoding", None) or "").lower().replace("-", "")
        if hasattr(stream, "reconfigure") and not encoding.startswith("utf"):
            stream.reconfigure(errors="phasejax-fallback")


#: an error line longer than this is cut in its middle (a value of 100 000 characters quoted
#: whole is no message): its start names the field, its end says what is allowed
MAX_ERROR_LINE = 600


def _one_line(prog: str, message: str) -> None:
    line = " ".join(message.split())
    if len(line) > MAX_ERROR_LINE:
        cut = len(line) - MAX_ERROR_LINE + 40
        line = f"{line[:360]} ...({cut:,} characters)... {line[360 + cut:]}"
    print(f"{prog}: error: {line}", file=sys.stderr)


def _config_error() -> type[Exception]:
    """`phasejax.config.ConfigError` once a command has imported it; the other commands do not
    import pydantic and yaml for it (an except clause is evaluated only when an error reaches it)."""
    config = sys.modules.get("phasejax.config")
    return CliError if config is None else config.ConfigError


def main(argv: list[str] | None = None) -> None:
    """Entry point: every error one line on stderr; exit 2 for bad input, 1 for a
    failure during the work, 130 for Ctrl-C; `--debug` shows the traceback instead."""
    prog = "phasejax"
    args = sys.argv[1:] if argv is None else list(argv)
    debug = os.environ.get("PHASEJAX_DEBUG", "") not in ("", "0")
    if "--debug" in args:  # anywhere on the line: it decides how errors below are shown
        debug = True
        args = [a for a in args if a != "--debug"]
    if not args:  # the bare command: its help on stdout, exit 0 (click would make it a usage error)
        args = ["--help"]
    _reset_interrupt()
    _degrade_unencodable_output()
    unraisable = sys.unraisablehook

    def quiet_interrupt(info):  # a Ctrl-C raised in a gc callback: dropped there, raised again later
        if not isinstance(info.exc_value, (Interrupted, KeyboardInterrupt)):
            unraisable(info)

    sys.unraisablehook = quiet_interrupt
    # not where a caller (a test, a notebook) has its own handlers
    previous = signal.getsignal(signal.SIGINT)
    if previous is signal.default_int_handler:
        signal.signal(signal.SIGINT, _on_sigint)
    previous_term = signal.getsignal(signal.SIGTERM)
    if previous_term is signal.SIG_DFL:
        signal.signal(signal.SIGTERM, _on_sigint)
    try:
        code = app.main(args=args, prog_name=prog, standalone_mode=False)
    except click.exceptions.UsageError as err:
        _one_line(prog, err.format_message())
        sys.exit(2)
    except ParameterError as err:
        if debug:
            raise
        option = OPTION_OF_FIELD.get(err.field, f"--set {err.field}")
        _one_line(prog, f"{option} = {err.value!r} is not allowed: {err.field} must be {err.allowed}")
        sys.exit(2)
    except (CliError, _config_error()) as err:
        if debug:
            raise
        _one_line(prog, str(err).splitlines()[0] if str(err) else type(err).__name__)
        sys.exit(2)
    except Interrupted as err:
        if debug:
            raise
        _one_line(prog, err.message)
        sys.exit(err.exit_code)
    except (KeyboardInterrupt, click.exceptions.Abort):
        if debug:
            raise
        _one_line(prog, INTERRUPTED)
        sys.exit(130)
    except OSError as err:  # a disk or file problem during the work
        if debug:
            raise
        where = f"{err.filename}: " if err.filename else ""
        _one_line(prog, f"{where}{err.strerror or err} (rerun the same command to resume once it is fixed)")
        sys.exit(1)
    except Exception as err:  # noqa: BLE001  (a failure inside the work: one line, the traceback with --debug)
        if debug:
            raise
        _one_line(prog, f"failed: {type(err).__name__}: {err} (rerun with --debug for the traceback)")
        sys.exit(1)
    finally:
        sys.unraisablehook = unraisable
        if previous is signal.default_int_handler:
            signal.signal(signal.SIGINT, previous)
        if previous_term is signal.SIG_DFL:
            signal.signal(signal.SIGTERM, previous_term)
    sys.exit(code if isinstance(code, int) else 0)
