"""A user's model class from a spec string: ``package.module:ClassName`` or ``path/to/file.py:ClassName``.

The CLI's ``--model`` and a job file's ``model:`` take either a registered name
(`MODEL_NAMES`) or such a spec (docs/models.md, "Bring your own model"). A
file path is read relative to the current folder. The class must be a
subclass of `AbstractModel` that implements its abstract hooks, can be made
without arguments, has a `name`, and whose `default_params()` is an
`AbstractParams`; anything else is a `ParameterError` naming the field, the
spec and what is allowed.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import importlib.util
import sys
from pathlib import Path

from ..errors import ParameterError

#: What a model spec may be, in the words of the error messages.
SPEC_FORMS = "package.module:ClassName or path/to/file.py:ClassName"


def is_model_spec(text: str) -> bool:
    """True for ``module:Class`` / ``file.py:Class`` (a registered name has no colon)."""
    return ":" in text


def _split(spec: str, field: str) -> tuple[str, str]:
    where, _, class_name = spec.rpartition(":")
    if not where or not class_name.isidentifier():
        raise ParameterError(field, spec, f"a model class as {SPEC_FORMS}")
    return where, class_name


def _module_from_file(path: Path, spec: str, field: str):
    if not path.is_file():
        raise ParameterError(field, spec, f"a model class in a file that exists ({str(path)!r} does not)")
    resolved = path.resolve()
    # one module per file and content (keyed by its absolute path and sha256), registered in
    # sys.modules so that its classes pickle and jax/equinox caches keyed on them are hit on
    # a second load, and an edited file is a new module
    name = "phasejax_user_model_" + hashlib.sha1(f"{resolved}:{_digest(resolved)}".encode()).hexdigest()[:12]
    if name in sys.modules:
        return sys.modules[name]
    loader_spec = importlib.util.spec_from_file_location(name, resolved)
    module = importlib.util.module_from_spec(loader_spec)
    sys.modules[name] = module
    try:
        loader_spec.loader.exec_module(module)
    except (Exception, SystemExit) as err:  # noqa: BLE001  (any failure of the user's file is bad input, named)
        del sys.modules[name]
        raise ParameterError(field, spec, f"a file that imports cleanly ({type(err).__name__}: {err})") from err
    return module


def _module(where: str, spec: str, field: str):
    if where.endswith(".py"):
        return _module_from_file(Path(where), spec, field)
    try:
        return importlib.import_module(where)
    except (Exception, SystemExit) as err:  # noqa: BLE001
        raise ParameterError(field, spec, f"a model class in an importable module ({type(err).__name__}: {err})") \
            from err


def _check_class(cls, spec: str, field: str):
    from ._base import AbstractModel, AbstractParams

    if not (isinstance(cls, type) and issubclass(cls, AbstractModel)):
        shown = f"the class {cls.__name__}" if isinstance(cls, type) else f"{type(cls).__name__} {cls!r}"
        raise ParameterError(field, spec, f"a subclass of phasejax.models.AbstractModel (docs/models.md), "
                                          f"not {shown}")
    missing = sorted(getattr(cls, "__abstractmethods__", ()))
    if missing:
        raise ParameterError(field, spec, f"a model class that implements {', '.join(missing)} (docs/models.md)")
    try:
        model = cls()
    except Exception as err:  # noqa: BLE001
        raise ParameterError(field, spec, f"a model class that can be made without arguments "
                                          f"({type(err).__name__}: {err})") from err
    if not isinstance(getattr(model, "name", None), str):
        raise ParameterError(field, spec, "a model class with a name (name: ClassVar[str] = ...)")
    params = model.default_params()
    if not isinstance(params, AbstractParams):
        raise ParameterError(field, spec, f"a model whose default_params() is an AbstractParams, not "
                                          f"{type(params).__name__}")
    bad = [i for i in model.angle_indices if not 0 <= i < model.dim]
    if bad:
        raise ParameterError(field, spec, f"a model whose angle_indices are coordinates 0..{model.dim - 1} "
                                          f"(not {bad[0]})")
    actuators = tuple(model.actuator_indices)
    if not actuators or any(not 0 <= i < model.dim or i in model.angle_indices for i in actuators):
        raise ParameterError(field, spec, f"a model with at least one actuator coordinate that is not an angle "
                                          f"(actuator_indices {actuators}, angle_indices "
                                          f"{tuple(model.angle_indices)}; docs/models.md)")
    return model


@functools.lru_cache(maxsize=32)
def _load(where: str, class_name: str, spec: str, field: str, digest: str):
    # `digest`: the file's sha256, so that a model file edited in a running process (a
    # notebook) is loaded again rather than served from the cache with the old code
    module = _module(where, spec, field)
    if not hasattr(module, class_name):
        defined = sorted(n for n, v in vars(module).items() if isinstance(v, type) and v.__module__ == module.__name__)
        raise ParameterError(field, spec, f"a class defined in {where} (it defines {', '.join(defined) or 'none'})")
    return _check_class(getattr(module, class_name), spec, field)


def load_model(spec: str, field: str = "model"):
    """The model of class `spec` (``module:Class`` or ``file.py:Class``), checked against the
    interface; `field` names the option or job field in the errors."""
    where, class_name = _split(spec, field)
    return _load(where, class_name, spec, field, _digest(Path(where)) if where.endswith(".py") else "")


def _digest(path: Path) -> str:
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError:
        return ""  # missing or unreadable: `_module_from_file` names the problem


def describe(spec: str, field: str = "model") -> tuple[dict, dict, tuple[str, ...]]:
    """(parameter defaults, constraints, state names) of the model of `spec`, as the registry has them for
    a built-in model (`spec._spec`)."""
    model = load_model(spec, field)
    params = model.default_params()
    return params.as_dict(), dict(params.constraints), tuple(model.state_names)


def model_source(spec: str) -> dict[str, str]:
    """Where the model of `spec` came from, for provenance: its source file and that file's sha256."""
    where, _ = _split(spec, "model")
    path = Path(where) if where.endswith(".py") else Path(getattr(importlib.import_module(where), "__file__", "") or "")
    if not path.is_file():
        return {"model_file": str(path), "model_sha256": ""}
    return {"model_file": str(path.resolve()), "model_sha256": _digest(path)}
