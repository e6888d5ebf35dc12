"""The barrel robots' parameters and state names, without JAX.

The equinox classes (`FixedRodParams`, `BarrelParams`, `Barrel.state_names`)
take their defaults, constraints, units and names from here, and the model
registry (`phasejax.models.registry`) hands the same tables to
`phasejax validate` and the command line, which check a job file or an
argument without starting JAX. This module imports nothing.
"""

from __future__ import annotations

G = 9.81

#: Model A, the fixed rod (per unit ball mass; defaults from the paper).
FIXED_ROD_DEFAULTS = {"a": 1.9, "eps": 0.25, "omega2": 200.0, "gamma": 2.0 * 200.0**0.5, "R": 1.0,
                      "phi0": 0.0, "g": G}
FIXED_ROD_CONSTRAINTS = {"a": ">0", "eps": ">=0", "omega2": ">0", "gamma": ">=0", "R": ">0", "phi0": "any",
                         "g": ">=0"}
FIXED_ROD_STATE_NAMES = ("x", "v", "b")

#: Model B, the rolling barrel (SI units; defaults from the paper).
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


def barrel_state_names(n_rods: int) -> tuple[str, ...]:
    """(phi, dphi, x1, dx1, b1, …, xK, dxK, bK); one rod is (phi, dphi, x, dx, b)."""
    if n_rods == 1:
        return ("phi", "dphi", "x", "dx", "b")
    rods = tuple(name for k in range(1, n_rods + 1) for name in (f"x{k}", f"dx{k}", f"b{k}"))
    return ("phi", "dphi") + rods
