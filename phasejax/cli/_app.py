"""The click group every command registers with, and the helpers the commands share.

The `phasejax` command line is a thin layer over the Python API.

Every command that computes has ``--json``: one JSON object on stdout and
nothing else there; messages go to stderr. Bad input exits with code 2 and a
one-line message naming the argument, the value and what is allowed.
"""

from __future__ import annotations

import sys

import click

from ..models import ParameterError


def package_version() -> str:
    """The installed distribution's version; phasejax.__version__ where it is not installed."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("phasejax")
    except PackageNotFoundError:
        import phasejax

        return getattr(phasejax, "__version__", "unknown")


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_version(), "--version", prog_name="phasejax", message="%(prog)s %(version)s",
                      help="Print the version and exit.")
def app():
    """Phase diagrams, attractors and limit cycles of sensorimotor barrel robots."""

# ParameterError fields that are set by an option of their own; the rest by --set.
# A command module with options of its own adds them here.
OPTION_OF_FIELD = {"a": "--a", "eps": "--eps", "y0": "--y0", "t1": "--t1", "window": "--window",
                    "save_dt": "--save-dt", "model": "--model", "rtol": "--rtol", "atol": "--atol",
                    "n_ic": "--n-ic", "t_transient": "--t-transient", "max_time": "--max-time"}


class CliError(Exception):
    """Bad command-line input: printed as one line, exit code 2."""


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
        out[name.strip()] = parse_floats(f"--set {name}", value)[0]
    return out


def model_and_params(model: str, a, eps, set_):
    from ..models import get_model

    m = get_model(model)
    changes = parse_settings(set_)
    changes.update({k: v for k, v in (("a", a), ("eps", eps)) if v is not None})
    return m, m.default_params().replace(**changes).validate()


def _one_line(prog: str, message: str) -> None:
    print(f"{prog}: error: {' '.join(message.split())}", file=sys.stderr)


def main(argv: list[str] | None = None) -> None:
    """Entry point; turns every input error into one line on stderr and exit code 2."""
    prog = "phasejax"
    args = sys.argv[1:] if argv is None else list(argv)
    if not args:  # the bare command: its help on stdout, exit 0 (click would make it a usage error)
        args = ["--help"]
    try:
        code = app.main(args=args, prog_name=prog, standalone_mode=False)
    except click.exceptions.UsageError as err:
        _one_line(prog, err.format_message())
        sys.exit(2)
    except ParameterError as err:
        option = OPTION_OF_FIELD.get(err.field, f"--set {err.field}")
        _one_line(prog, f"{option} = {err.value!r} is not allowed: {err.field} must be {err.allowed}")
        sys.exit(2)
    except CliError as err:
        _one_line(prog, str(err))
        sys.exit(2)
    except click.exceptions.Abort:
        sys.exit(1)
    sys.exit(code if isinstance(code, int) else 0)

