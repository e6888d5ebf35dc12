"""JAX's settings for phasejax, applied when the first phasejax module that uses JAX is imported.

Every phasejax module that imports jax imports this module first, so that
`import phasejax` alone (and the command line's ``--help`` or ``validate``)
does not start JAX. What it sets is described in `phasejax/__init__.py`.
"""

import os

import jax

jax.config.update("jax_enable_x64", True)


def _compilation_cache() -> None:
    if os.environ.get("PHASEJAX_NO_CACHE") or jax.config.jax_compilation_cache_dir:
        return
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    jax.config.update("jax_compilation_cache_dir",
                      os.environ.get("PHASEJAX_CACHE_DIR") or os.path.join(base, "phasejax", "jax"))
    # every compilation: the default (1 s) would leave out the many sub-second ones, which add up
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)


_compilation_cache()
