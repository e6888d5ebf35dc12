"""Parsing of states and sampling boxes given on the command line (shared by
`attractors`, `cycle` and `continue`)."""

from __future__ import annotations

import math

import numpy as np

from ._app import CliError, parse_floats


def parse_state(option: str, text: str, model) -> list[float]:
    """A full state, comma-separated, in the model's order."""
    state = parse_floats(option, text)
    if len(state) != model.dim:
        raise CliError(f"{option} = {text!r} is not allowed: {model.name} needs {model.dim} numbers "
                       f"({','.join(model.state_names)})")
    if not all(math.isfinite(v) for v in state):
        raise CliError(f"{option} = {text!r} is not allowed: it must be finite numbers")
    return state


def parse_states(option: str, texts, model) -> np.ndarray | None:
    """Repeated --OPTION STATE values as an (n, dim) array, or None if none were given."""
    if not texts:
        return None
    return np.array([parse_state(option, t, model) for t in texts])


def parse_box(texts, model) -> dict[str, tuple[float, float]]:
    """``NAME=LO,HI`` items: the box coordinates to change from the default."""
    out = {}
    for item in texts:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep:
            raise CliError(f"--box = {item!r} is not allowed: it must be NAME=LO,HI")
        if name not in model.state_names:
            raise CliError(f"--box = {item!r} is not allowed: NAME must be one of {', '.join(model.state_names)}")
        bounds = parse_floats(f"--box {name}", value)
        if len(bounds) != 2 or not all(math.isfinite(v) for v in bounds) or bounds[0] > bounds[1]:
            raise CliError(f"--box = {item!r} is not allowed: it must be NAME=LO,HI with finite LO <= HI")
        out[name] = (bounds[0], bounds[1])
    return out
