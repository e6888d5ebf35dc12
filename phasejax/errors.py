"""The error for a value that is not allowed, and the one check of a value against its range.

`ParameterError` names the field, the value and what is allowed
(``a = -1.0 is not allowed: a must be finite and > 0``); every layer raises it
for bad input, the command line prints it as one line with exit code 2, and
the job schema as a field's message (docs/reliability.md). `check_value` is
the test behind "finite and > 0", "finite and >= 0" and "finite": of a model's
parameters (`AbstractParams.validate`, `models/spec.py`), of the engines' and
the searches' options, of times and states.

This module imports nothing of phasejax and nothing heavier than numpy, so
that every module may use it, the JAX-free model table among them.
"""

from __future__ import annotations

import numbers

import numpy as np


class ParameterError(ValueError):
    """A value outside what a model, an option or a function allows.

    The message names the field, the value and the allowed range, e.g.
    ``a = -1.0 is not allowed: a must be > 0``.
    """

    def __init__(self, field: str, value, allowed: str):
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field} = {value!r} is not allowed: {field} must be {allowed}")


#: Each constraint's test and the words that name it.
COMPARE = {
    ">0": (lambda v: v > 0, "> 0"),
    ">=0": (lambda v: v >= 0, ">= 0"),
    "any": (lambda v: np.ones_like(v, dtype=bool), "a finite number"),
}


def check_value(name: str, value, constraint: str = ">0", *, scalar: bool = False) -> None:
    """Raise `ParameterError` naming `name` unless `value` is finite and meets `constraint`:
    ``">0"``, ``">=0"`` or ``"any"`` (finite only).

    `value` may be a number or an array: every element is checked, and the first bad one is
    the value named. With `scalar`, it must be one real number (a string, None or an array is
    refused too)."""
    check, allowed = COMPARE[constraint]
    words = f"finite and {allowed}" if constraint != "any" else allowed
    if scalar and not (isinstance(value, numbers.Real) and np.ndim(value) == 0):
        raise ParameterError(name, value, f"one real number, {words}")
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(name, value, f"a real number, {words}") from None
    bad = ~(np.isfinite(array) & check(array))
    if np.any(bad):
        shown = array.item() if array.ndim == 0 else array[bad].flat[0].item()
        if constraint == "any" and array.ndim:
            words = "finite numbers"
        raise ParameterError(name, shown, words)
