"""`filter_jit`: `equinox.filter_jit` whose traced programs outlive the process, by `jax.export`.

JAX's persistent compilation cache (`_jaxconfig`) keeps compiled XLA programs,
but it finds one by a key computed from the *lowered* program: every process
first traces and lowers each jitted function again, and for the Newton,
shooting and Floquet solves through optimistix and diffrax that costs seconds,
more than loading what was compiled. A function decorated with `filter_jit` is
exported instead (`jax.export`: its StableHLO, for the shapes and dtypes of
the call) the first time it meets a new combination of static arguments and
array shapes; the export is written to ``exports/`` beside JAX's cache
(`PHASEJAX_CACHE_DIR`), and a later process deserialises it rather than trace
the function: what is left is lowering a call to it (milliseconds) and loading
its compiled form from the persistent cache. The process that exports runs the
exported program too, so a first and a second run compute with one program.

A file's key is the function (module and qualified name), the static arguments
(their reprs and types, and those of the pytree nodes around them), the
arrays' shapes, dtypes and weak types, and what the trace depended on beyond
those: a hash of phasejax's own source files, the versions of Python, jax,
jaxlib and the libraries phasejax traces through, JAX's settings, the XLA flags
and the devices. Editing phasejax, upgrading a library or changing a JAX
setting therefore traces afresh. A call falls back to plain `equinox.filter_jit`
where a key could not be trusted or the export cannot be used: a class from
outside phasejax and those libraries among the arguments (a user's model,
whose source the key does not cover), a static value whose repr holds an
object's address (a lambda), a tracer (a call from inside another traced
function), arrays spread over several devices, `jax.disable_jit`,
``PHASEJAX_NO_CACHE=1``, no ``flatbuffers`` package (`jax.export` serialises
with it), or a function whose outputs are not all arrays.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata
import importlib.util
import os
import re
import sys
import tempfile

import phasejax._jaxconfig  # noqa: F401  (float64 and the compilation cache, before jax is used)
import equinox as eqx
import jax
import numpy as np

#: top-level packages whose functions are exported: the source hash covers only phasejax's code
SOURCES = ("phasejax",)
#: top-level packages whose classes may appear in a key: their code is covered by
#: the source hash (phasejax) or by the versions in the key (the rest)
TRUSTED = ("builtins", "numpy", "jax", "jaxlib", "equinox", "optimistix", "lineax", "diffrax", "phasejax")
_VERSIONS = ("jax", "jaxlib", "equinox", "optimistix", "lineax", "diffrax", "numpy", "ml_dtypes", "scipy")
#: JAX settings that do not change what a trace produces (logging, caches, diagnostics)
_IGNORED_SETTINGS = re.compile(r"cache|log|dump|explain|traceback|pprint|timeout|profile|verbose")
_ADDRESS = re.compile(r" at 0x[0-9a-fA-F]+")
_MARK_PLAIN = b"plain"  # the file of a key whose function is not exportable


def _directory() -> str | None:
    if os.environ.get("PHASEJAX_NO_CACHE"):
        return None
    base = jax.config.jax_compilation_cache_dir
    return os.path.join(base, "exports") if base else None


@functools.cache
def _available() -> bool:
    return importlib.util.find_spec("flatbuffers") is not None


@functools.cache
def _environment() -> str:
    """What a trace depends on beyond its function's arguments, hashed."""
    digest = hashlib.sha256()
    root = os.path.dirname(os.path.abspath(__file__))
    for folder, subfolders, files in os.walk(root):
        subfolders[:] = sorted(d for d in subfolders if d != "__pycache__")
        for name in sorted(f for f in files if f.endswith(".py")):
            path = os.path.join(folder, name)
            digest.update(os.path.relpath(path, root).encode() + b"\0")
            with open(path, "rb") as f:
                digest.update(f.read())
    versions = {}
    for package in _VERSIONS:  # the whole METADATA, version included: parsing it for the version takes longer
        try:
            versions[package] = hashlib.sha256(
                (importlib.metadata.distribution(package).read_text("METADATA") or "").encode()).hexdigest()
        except importlib.metadata.PackageNotFoundError:
            versions[package] = None
    settings = sorted((k, repr(v)) for k, v in jax.config.values.items() if not _IGNORED_SETTINGS.search(k))
    devices = jax.devices()
    digest.update(repr((sys.version, versions, settings, os.environ.get("XLA_FLAGS", ""), jax.default_backend(),
                        devices[0].client.platform_version, [d.device_kind for d in devices])).encode())
    return digest.hexdigest()


def _trusted_type(cls) -> bool:
    return (getattr(cls, "__module__", None) or "").split(".")[0] in TRUSTED


def _trusted_value(value) -> bool:
    """A static value the key may stand for: of a trusted type, its parts too, and its repr without addresses."""
    if isinstance(value, (tuple, list)):
        return all(_trusted_value(v) for v in value)
    if isinstance(value, dict):
        return all(_trusted_value(k) and _trusted_value(v) for k, v in value.items())
    if isinstance(value, type):
        return _trusted_type(value)
    return _trusted_type(type(value))


def _describe_tree(tree, parts: list) -> bool:
    """Append the node types and aux data of `tree` to `parts`; False if one cannot be trusted."""
    data = tree.node_data()
    if data is not None:
        cls, aux = data
        if not (_trusted_type(cls) and _trusted_value(aux)):
            return False
        parts.append((f"{cls.__module__}.{cls.__qualname__}", repr(aux)))
    return all(_describe_tree(child, parts) for child in tree.children())


def _aval(x) -> tuple:
    if isinstance(x, jax.Array):
        return x.shape, x.dtype.name, bool(getattr(x, "weak_type", False))
    x = np.asarray(x)
    return x.shape, jax.dtypes.canonicalize_dtype(x.dtype).name, False


def _memo_aval(x) -> tuple:
    """What tells programs apart in a process's memo: `_aval` without its dtype canonicalisation
    (a finer key, never a coarser one), in a fraction of its time."""
    if isinstance(x, jax.Array):
        return x.shape, x.dtype, x.weak_type
    return x.shape, x.dtype, None


def _single_device(x) -> bool:
    return not isinstance(x, jax.Array) or len(x.sharding.device_set) == 1


def _file_key(name: str, static_leaves, static_tree, dynamic_tree, avals) -> str | None:
    """The text a file is named by (its hash), or None where the static arguments cannot be trusted."""
    parts: list = [name, avals, _environment()]
    for value in static_leaves:
        if not _trusted_value(value):
            return None
        parts.append((f"{type(value).__module__}.{type(value).__qualname__}", repr(value)))
    if not (_describe_tree(static_tree, parts) and _describe_tree(dynamic_tree, parts)):
        return None
    text = repr(parts)
    return None if _ADDRESS.search(text) else text


def _write(path: str, blob: bytes) -> None:
    try:
        os.makedirs(os.path.dirname(path), exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=os.path.dirname(path), prefix=".tmp-")
        with os.fdopen(fd, "wb") as f:
            f.write(blob)
        os.replace(tmp, path)  # atomic: a concurrent reader sees the whole file or none
    except OSError:
        pass  # a cache that cannot be written costs only the next process's trace


class _NotArrays(Exception):
    pass


def _exported(fun, name: str, static, dynamic_tree, leaves, path: str | None):
    """The exported program of `fun` for these arguments: read from `path`, or traced (and written there)."""
    if path is not None and os.path.exists(path):
        try:
            with open(path, "rb") as f:
                blob = f.read()
            if blob == _MARK_PLAIN:
                return None
            return jax.export.deserialize(bytearray(blob))
        except Exception:  # noqa: BLE001  (a damaged or foreign file: trace afresh, and overwrite it)
            pass

    def flat(*dynamic_leaves):
        args, kwargs = eqx.combine(jax.tree.unflatten(dynamic_tree, dynamic_leaves), static)
        out = fun(*args, **kwargs)
        if not all(eqx.is_array(leaf) for leaf in jax.tree.leaves(out)):
            raise _NotArrays  # equinox returns those as they are; an export would make arrays of them
        return out

    flat.__name__ = flat.__qualname__ = name.rsplit(".", 1)[-1]
    try:
        exported = jax.export.export(jax.jit(flat))(*leaves)
        blob = exported.serialize()
    except Exception:  # noqa: BLE001  (not exportable, e.g. outputs that are not arrays: plain jit)
        if path is not None:
            _write(path, _MARK_PLAIN)
        return None
    if path is not None:
        _write(path, bytes(blob))
    return exported


def filter_jit(fun):
    """`equinox.filter_jit(fun)`, with its traced programs kept across processes (module docstring)."""
    plain = eqx.filter_jit(fun)
    if fun.__module__.split(".")[0] not in SOURCES:
        return plain
    name = f"{fun.__module__}.{fun.__qualname__}"
    stem = re.sub(r"[^A-Za-z0-9_.]", "_", name)
    memo: dict = {}

    @functools.wraps(fun)
    def call(*args, **kwargs):
        if jax.config.jax_disable_jit or not _available() or (directory := _directory()) is None:
            return plain(*args, **kwargs)
        # one flatten and a key of cheap parts: a call that finds its program in `memo` costs
        # tens of microseconds here, where equinox's partition and the file key's avals took
        # ~300 (docs/performance.md, "Calls into compiled code")
        flat_args, treedef = jax.tree.flatten((args, kwargs))
        arrays, statics, signature = [], [], []
        for x in flat_args:
            if eqx.is_array(x):
                if isinstance(x, jax.core.Tracer) or not _single_device(x):
                    return plain(*args, **kwargs)
                arrays.append(x)
                signature.append(_memo_aval(x))
            else:
                statics.append(x)
                signature.append(None)
        try:
            key = (treedef, tuple((type(v), v) for v in statics), tuple(signature))
            compiled = memo.get(key, False)
        except TypeError:  # an unhashable static argument: equinox would refuse it too
            return plain(*args, **kwargs)
        if compiled is False:
            dynamic, static = eqx.partition((args, kwargs), eqx.is_array)
            leaves, dynamic_tree = jax.tree.flatten(dynamic)
            static_leaves, static_tree = jax.tree.flatten(static)
            avals = tuple(_aval(x) for x in leaves)
            text = _file_key(name, static_leaves, static_tree, dynamic_tree, avals)
            exported = None
            if text is not None:
                path = os.path.join(directory, f"{stem}-{hashlib.sha256(text.encode()).hexdigest()[:40]}.jaxexport")
                exported = _exported(fun, name, static, dynamic_tree, leaves, path)
            compiled = memo[key] = None if exported is None else jax.jit(exported.call)
        if compiled is None:
            return plain(*args, **kwargs)
        return compiled(*arrays)

    return call
