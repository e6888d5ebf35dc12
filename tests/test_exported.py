"""phasejax/_exported.py: `filter_jit` keeps traced programs across processes (`jax.export`)."""

import math
import os
import subprocess
import sys
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from phasejax import _exported
from phasejax._exported import filter_jit

pytest.importorskip("flatbuffers")  # jax.export serialises with it; without it filter_jit is equinox's

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def exports(tmp_path, monkeypatch):
    monkeypatch.setattr(_exported, "_directory", lambda: str(tmp_path))
    monkeypatch.setattr(_exported, "SOURCES", (*_exported.SOURCES, __name__.split(".")[0]))
    return tmp_path


class Local(eqx.Module):  # a class from outside phasejax: its source is not in any key
    k: float = eqx.field(static=True, default=2.0)


traces = []


def _scaled(model, x, power: int):
    traces.append(power)
    return jnp.sin(x) ** power * 3.0, jnp.sum(x)


def _counting(x):
    traces.append("counting")
    return 2 * x + 1


def test_a_new_wrapper_loads_the_export_instead_of_tracing(exports, fixed_rod):
    x = jnp.linspace(0.0, 1.0, 5)
    expected = eqx.filter_jit(_scaled)(fixed_rod, x, 3)
    traces.clear()
    first = filter_jit(_scaled)(fixed_rod, x, 3)
    assert traces == [3] and len(list(exports.iterdir())) == 1
    again = filter_jit(_scaled)(fixed_rod, x, 3)  # a fresh wrapper, as in a second process
    assert traces == [3]  # not traced again: deserialised
    for a, b, c in zip(expected, first, again):
        assert np.array_equal(np.asarray(a), np.asarray(b)) and np.array_equal(np.asarray(b), np.asarray(c))


def test_each_shape_dtype_and_static_value_has_its_own_file(exports, fixed_rod):
    f = filter_jit(_scaled)
    f(fixed_rod, jnp.ones(3), 2)
    f(fixed_rod, jnp.ones(4), 2)
    f(fixed_rod, jnp.ones(4, dtype=jnp.float32), 2)
    f(fixed_rod, jnp.ones(4), 3)
    f(fixed_rod, np.ones(4), 3)  # a numpy array is the same input as a jax array of its dtype
    assert len(list(exports.iterdir())) == 4
    out, total = f(fixed_rod, jnp.ones(4, dtype=jnp.float32), 2)
    assert out.dtype == jnp.float32 and float(total) == 4.0



def test_the_memo_tells_weak_types_and_static_values_apart(exports, fixed_rod):
    """A call that finds its program in the wrapper's memo (its fast path) runs the program
    of its own arguments: a weakly typed scalar, a numpy one and another static value each
    have theirs; a new value of the same kind does not trace again."""
    f = filter_jit(_scaled)
    traces.clear()
    weak, strong = f(fixed_rod, jnp.asarray(0.5), 2), f(fixed_rod, np.asarray(0.5), 2)
    cubed, again = f(fixed_rod, jnp.asarray(0.5), 3), f(fixed_rod, jnp.asarray(0.7), 2)
    assert traces == [2, 2, 3] and len(list(exports.iterdir())) == 3
    assert weak[0].weak_type and not strong[0].weak_type
    for out, x, power in ((weak, 0.5, 2), (strong, 0.5, 2), (cubed, 0.5, 3), (again, 0.7, 2)):
        assert float(out[0]) == pytest.approx(3.0 * math.sin(x) ** power, rel=1e-15)

def test_untrusted_arguments_and_tracers_take_equinox_path(exports):
    f = filter_jit(_scaled)
    traces.clear()
    out, _ = f(Local(), jnp.ones(2), 2)  # a class defined here
    assert np.allclose(out, 3 * np.sin(1.0) ** 2)
    jax.jit(lambda x: f(None, x, 2)[0])(jnp.ones(2))  # called while tracing: plain equinox
    assert not list(exports.iterdir())
    g = filter_jit(lambda x, fn: fn(x))  # a lambda as a static argument: its repr holds an address
    assert float(g(jnp.float64(1.0), lambda y: y + 1)) == 2.0
    assert not list(exports.iterdir())


def test_damaged_file_is_traced_again_and_replaced(exports):
    x = jnp.arange(3.0)
    filter_jit(_counting)(x)
    (path,) = exports.iterdir()
    path.write_bytes(b"not an export")
    traces.clear()
    assert np.array_equal(filter_jit(_counting)(x), 2 * np.arange(3.0) + 1)
    assert traces == ["counting"] and path.read_bytes() != b"not an export"


def test_outputs_that_are_not_arrays_are_marked_plain(exports):
    def with_int(x):
        traces.append("int")
        return x + 1, 7

    traces.clear()
    out, seven = filter_jit(with_int)(jnp.ones(2))
    assert seven == 7 and np.array_equal(out, [2.0, 2.0])
    (path,) = exports.iterdir()
    assert path.read_bytes() == _exported._MARK_PLAIN
    assert filter_jit(with_int)(jnp.ones(2))[1] == 7  # the mark: straight to equinox
    assert path.read_bytes() == _exported._MARK_PLAIN


def test_functions_outside_phasejax_are_plain_equinox():
    assert type(filter_jit(_counting)) is type(eqx.filter_jit(_counting))  # the key would not cover its source


def test_no_cache_means_no_exports(monkeypatch):
    assert _exported._directory() == os.path.join(jax.config.jax_compilation_cache_dir, "exports")
    monkeypatch.setenv("PHASEJAX_NO_CACHE", "1")
    assert _exported._directory() is None


def test_hopf_scan_second_process_traces_nothing_and_agrees(tmp_path):
    """The CLI end to end: the second run deserialises every solve and prints the same numbers."""
    env = dict(os.environ, PHASEJAX_CACHE_DIR=str(tmp_path), JAX_LOG_COMPILES="1")
    env.pop("PHASEJAX_NO_CACHE", None)
    command = [sys.executable, "-m", "phasejax.cli", "hopf", "--model", "fixed_rod", "--a", "1.9",
               "--n-scan", "41", "--json"]
    runs = [subprocess.run(command, capture_output=True, text=True, cwd=ROOT, env=env, timeout=300)
            for _ in range(2)]
    assert all(r.returncode == 0 for r in runs), runs[-1].stderr
    assert runs[0].stdout == runs[1].stdout
    exported = sorted(p.name.split("-")[0] for p in (tmp_path / "exports").iterdir())
    assert "phasejax.bifurcations.equilibria._newton_equilibrium" in exported
    assert "Finished tracing _newton_equilibrium" in runs[0].stderr
    assert "Finished tracing _newton_equilibrium" not in runs[1].stderr
    assert "Finished tracing correct" not in runs[1].stderr
