"""phasejax: JAX-vectorised phase diagrams of sensorimotor barrel robots.

Importing phasejax switches on JAX's 64-bit mode (``jax_enable_x64``): every
computation defaults to float64. Float32 is a per-call choice (the `dtype`
argument of `phasejax.flow.integrate`), since float64 must be enabled for it
to be available at all.
"""

import jax

jax.config.update("jax_enable_x64", True)

from . import models  # noqa: E402
from .flow import FlowResult, Solver, Status, integrate  # noqa: E402

__version__ = "0.1.0"

__all__ = ["models", "integrate", "FlowResult", "Solver", "Status", "__version__"]
