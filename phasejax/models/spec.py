"""What the models are, without JAX: names, parameters, constraints, state names.

This module imports nothing heavier than numpy, so that the command line can
check a job file (`phasejax validate`) or an argument without starting JAX
(unless the model is a user's class, ``module:Class``, which must be imported).
The equinox parameter classes (`BarrelParams`, `FixedRodParams`) declare the
same fields and defaults; a test keeps the two in step.
"""

from __future__ import annotations

from ..errors import COMPARE, ParameterError, check_value  # noqa: F401  (COMPARE: re-exported)

G = 9.81


FIXED_ROD_DEFAULTS = {"a": 1.9, "eps": 0.25, "omega2": 200.0, "gamma": 2.0 * 200.0**0.5, "R": 1.0,
                      "phi0": 0.0, "g": G}
FIXED_ROD_CONSTRAINTS = {"a": ">0", "eps": ">=0", "omega2": ">0", "gamma": ">=0", "R": ">0", "phi0": "any",
                         "g": ">=0"}

BARREL_DEFAULTS = {"a": 1.9, "eps": 0.25, "omega2": 200.0, "gamma": 2.0 * 200.0**0.5, "m": 1.0, "M": 1.0,
                   "R": 1.0, "psi": 0.3, "inertia_factor": 0.5, "g": G}
BARREL_CONSTRAINTS = {"a": ">0", "eps": ">=0", "omega2": ">0", "gamma": ">=0", "m": ">0", "M": ">0",
                      "R": ">0", "psi": ">=0", "inertia_factor": ">=0", "g": ">=0"}

#: Units and names in words of the parameters (tables, figures, stores). The neuron's
#: y = σ(a (x − b)) makes a an inverse length; db/dt = ε a (2y − 1) makes ε m²/s.
FIXED_ROD_UNITS = {"a": "1/m", "eps": "m²/s", "omega2": "1/s²", "gamma": "1/s", "R": "m", "phi0": "rad",
                   "g": "m/s²"}
BARREL_UNITS = {"a": "1/m", "eps": "m²/s", "omega2": "1/s²", "gamma": "1/s", "m": "kg", "M": "kg", "R": "m",
                "psi": "N·m·s", "inertia_factor": "1", "g": "m/s²"}
LONG_NAMES = {"a": "neuron gain a", "eps": "adaption rate ε", "omega2": "actuator stiffness Ω²",
              "gamma": "actuator damping Γ", "m": "ball mass m", "M": "barrel mass M", "R": "barrel radius R",
              "psi": "rolling friction Ψ", "inertia_factor": "inertia factor I_B/(M R²)", "g": "gravity g",
              "phi0": "rod angle φ0"}

#: name -> (parameter defaults, constraints, state names), in the order of `MODEL_NAMES`.
MODELS = {
    "fixed_rod": (FIXED_ROD_DEFAULTS, FIXED_ROD_CONSTRAINTS, ("x", "v", "b")),
    "barrel1": (BARREL_DEFAULTS, BARREL_CONSTRAINTS, ("phi", "dphi", "x", "dx", "b")),
    "barrel2": (BARREL_DEFAULTS, BARREL_CONSTRAINTS, ("phi", "dphi", "x1", "dx1", "b1", "x2", "dx2", "b2")),
}

MODEL_NAMES = tuple(MODELS)


def allowed_models() -> str:
    """What a model may be named, in the words of the error messages."""
    return f"one of {', '.join(MODEL_NAMES)}, or a model class as package.module:ClassName or " \
           "path/to/file.py:ClassName"


def _spec(model: str):
    """(defaults, constraints, state names); a user's model class (``module:Class``) is
    imported for them (with JAX: its module defines an equinox class)."""
    if model in MODELS:
        return MODELS[model]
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
