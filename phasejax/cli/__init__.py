"""The `phasejax` command line: a thin layer over the Python API.

Every command that computes has ``--json``: one JSON object on stdout and
nothing else there; messages go to stderr. Bad input exits with code 2 and a
one-line message naming the argument, the value and what is allowed.

Each command lives in a module of its own that registers with `app`.
"""

from . import animate, attractors, basin_stability, bench, cycles, hopf, jobs, kicks, rigid, simulate, switch  # noqa: F401  (registers the commands)
from ._app import CliError, app, main

__all__ = ["CliError", "app", "main"]
