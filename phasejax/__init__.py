"""phasejax: JAX-vectorised phase diagrams of sensorimotor barrel robots.

Importing phasejax

- switches on JAX's 64-bit mode (``jax_enable_x64``): every computation
  defaults to float64; float32 is a per-call choice (the `dtype` argument of
  `phasejax.flow.integrate`), since float64 must be enabled for it to be
  available at all;
- if jax has not started yet, asks XLA for one CPU device per core
  (``--xla_force_host_platform_device_count``; override the count with the
  environment variable ``PHASEJAX_HOST_DEVICES``), because XLA does not spread
  the small operations of an ensemble integration over cores by itself: the
  RK4 engine splits each batch over these devices;
- switches on JAX's persistent compilation cache, so that a second process
  does not compile again what a first one did (the certification and shooting
  solves take seconds to compile): in ``$PHASEJAX_CACHE_DIR``, else
  ``$XDG_CACHE_HOME/phasejax/jax`` (``~/.cache/phasejax/jax``); set
  ``PHASEJAX_NO_CACHE=1`` to switch it off. A cache directory set for jax
  already (``JAX_COMPILATION_CACHE_DIR``) is left alone.
"""

import os as _os


def _request_host_devices() -> None:
    flags = _os.environ.get("XLA_FLAGS", "")
    if "xla_force_host_platform_device_count" in flags:
        return
    count = _os.environ.get("PHASEJAX_HOST_DEVICES") or str(len(_os.sched_getaffinity(0)))
    _os.environ["XLA_FLAGS"] = f"{flags} --xla_force_host_platform_device_count={int(count)}".strip()


_request_host_devices()

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)


def _compilation_cache() -> None:
    if _os.environ.get("PHASEJAX_NO_CACHE") or jax.config.jax_compilation_cache_dir:
        return
    base = _os.environ.get("XDG_CACHE_HOME") or _os.path.join(_os.path.expanduser("~"), ".cache")
    jax.config.update("jax_compilation_cache_dir",
                      _os.environ.get("PHASEJAX_CACHE_DIR") or _os.path.join(base, "phasejax", "jax"))
    # the default (1 s) would leave out the many half-second compilations of a command
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.2)


_compilation_cache()

from . import models  # noqa: E402
from .flow import FlowResult, Solver, Status, integrate  # noqa: E402

__version__ = "0.1.0"

__all__ = ["models", "integrate", "FlowResult", "Solver", "Status", "__version__"]
