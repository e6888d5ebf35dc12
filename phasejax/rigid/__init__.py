"""The reduced barrel beside a 3-D rigid-body engine: the one- and two-rod barrels
built in MuJoCo from the same `BarrelParams` (docs/rigid.md).

Needs MuJoCo (``pip install 'phasejax[rigid]'``); `import phasejax` and the rest
of phasejax do not. Its names are imported on first use:

- `RigidBarrel(model, params, options)`: the MuJoCo model, its state in reduced
  coordinates, `run(y0, t1, window=…)` → `RigidResult` (`engine.py`);
- `RigidOptions`: contact, integrator and body sizes (`options.py`);
- `barrel_mjcf(model, params, options)`: the MJCF text (`mjcf.py`);
  `equivalent_params(model, params, options)`: the reduced model's parameters
  of the MuJoCo barrel whose rods have mass (`RigidOptions.rod_mass`) or whose
  balls are solid spheres (`RigidOptions.solid_balls`);
- `ground_reaction`, `required_friction`: the ground's force on the reduced
  model's barrel, and the friction it needs to roll without slipping
  (`ground.py`; these two need no MuJoCo).
"""

import importlib as _importlib

MISSING = "phasejax rigid needs MuJoCo: pip install 'phasejax[rigid]'"

_LAZY = {"RigidBarrel": ".engine", "RigidResult": ".engine", "RigidOptions": ".options", "barrel_mjcf": ".mjcf",
         "equivalent_params": ".mjcf",
         "ground_reaction": ".ground", "required_friction": ".ground"}
_NEEDS_MUJOCO = {".engine"}


def mujoco_available() -> bool:
    """Whether MuJoCo can be imported."""
    try:
        import mujoco  # noqa: F401
    except ImportError:
        return False
    return True


def __getattr__(name: str):
    if name in _LAZY:
        module = _LAZY[name]
        if module in _NEEDS_MUJOCO and not mujoco_available():
            raise ImportError(MISSING)
        return getattr(_importlib.import_module(module, __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


__all__ = list(_LAZY) + ["MISSING", "mujoco_available"]
