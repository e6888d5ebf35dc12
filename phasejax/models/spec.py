"""What a model is, without JAX: its parameters, their constraints and its state names.

This module imports nothing heavier than numpy, so that the command line can
check a job file (`phasejax validate`) or an argument without starting JAX:
a built-in model is described by the registry (`registry.BUILT_IN`, whose
tables the model classes take their defaults from). A user's model class
(``module:Class``) must be imported for its description, and with it JAX.
"""

from __future__ import annotations

from ..errors import ParameterError, check_value
from .registry import BUILT_IN, MODEL_NAMES


def allowed_models() -> str:
    """What a model may be named, in the words of the error messages."""
    return f"one of {', '.join(MODEL_NAMES)}, or a model class as package.module:ClassName or " \
           "path/to/file.py:ClassName"


def _spec(model: str):
    """(defaults, constraints, state names); a user's model class (``module:Class``) is
    imported for them (with JAX: its module defines an equinox class)."""
    if model in BUILT_IN:
        entry = BUILT_IN[model]
        return entry.defaults, entry.constraints, entry.state_names
    if ":" in model:
        from .loading import describe

        return describe(model)
    raise ParameterError("model", model, allowed_models())


def parameter_names(model: str) -> tuple[str, ...]:
    return tuple(_spec(model)[0])


def default_values(model: str) -> dict[str, float]:
    return dict(_spec(model)[0])


def state_names(model: str) -> tuple[str, ...]:
    return _spec(model)[2]


def check_values(model: str, values: dict) -> None:
    """Raise `ParameterError` for the first of `values` (every parameter of `model`) outside its range."""
    constraints = _spec(model)[1]
    for name in parameter_names(model):
        check_value(name, values[name], constraints.get(name, "any"))
