"""phasejax: JAX-vectorised phase diagrams of sensorimotor barrel robots.

`import phasejax` is cheap: it does not import JAX. Its names (`integrate`,
`Solver`, `FlowResult`, `Status`, `models`) are imported on first use, and
JAX is configured when the first phasejax module that needs it is imported
(`phasejax/_jaxconfig.py`):

- JAX's 64-bit mode (``jax_enable_x64``) is switched on: every computation
  defaults to float64; float32 is a per-call choice (the `dtype` argument of
  `phasejax.flow.integrate`), since float64 must be enabled for it to be
  available at all. `import phasejax` also sets ``JAX_ENABLE_X64=1`` in the
  environment where it is unset and jax is not imported yet, so that jax
  imported afterwards starts in 64-bit mode too;
- if jax has not started yet, XLA is asked for one CPU device per core
  (``--xla_force_host_platform_device_count``; override the count with the
  environment variable ``PHASEJAX_HOST_DEVICES``), because XLA does not spread
  the small operations of an ensemble integration over cores by itself: the
  RK4 engine splits each batch over these devices;
- JAX's persistent compilation cache is switched on, so that a second process
  does not compile again what a first one did (the certification and shooting
  solves take seconds to compile): in ``$PHASEJAX_CACHE_DIR``, else
  ``$XDG_CACHE_HOME/phasejax/jax`` (``~/.cache/phasejax/jax``); set
  ``PHASEJAX_NO_CACHE=1`` to switch it off. A cache directory set for jax
  already (``JAX_COMPILATION_CACHE_DIR``) is left alone. Beside the compiled
  programs, ``exports/`` in that directory keeps the *traced* programs of the
  equilibrium, Hopf, shooting and Floquet solves (`jax.export`), so that a
  second process does not trace them again either (`phasejax/_exported.py`).
"""

import importlib as _importlib
import os as _os
import sys as _sys

__version__ = "0.1.0"


def _request_host_devices() -> None:
    flags = _os.environ.get("XLA_FLAGS", "")
    if "xla_force_host_platform_device_count" in flags:
        return
    count = _os.environ.get("PHASEJAX_HOST_DEVICES") or str(len(_os.sched_getaffinity(0)))
    _os.environ["XLA_FLAGS"] = f"{flags} --xla_force_host_platform_device_count={int(count)}".strip()


_request_host_devices()
if "jax" in _sys.modules:  # jax came first: configure it now, before it computes anything more
    from . import _jaxconfig  # noqa: F401
else:
    _os.environ.setdefault("JAX_ENABLE_X64", "1")

_LAZY = {"integrate": ".flow", "FlowResult": ".flow", "Solver": ".flow", "Status": ".flow",
         "RungeKutta": ".flow", "Diffrax": ".flow", "ButcherTableau": ".flow"}


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(_importlib.import_module(_LAZY[name], __name__), name)
    if name == "models":
        return _importlib.import_module(".models", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY) | {"models"})


__all__ = ["models", "integrate", "FlowResult", "Solver", "RungeKutta", "Diffrax", "ButcherTableau", "Status",
           "__version__"]
