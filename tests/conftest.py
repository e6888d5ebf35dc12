import gc

import jax
import pytest

import phasejax._jaxconfig  # noqa: F401  (switches on float64)
from phasejax.models import get_model


def _memory_maps() -> tuple[int, int] | None:
    """(mappings this process holds, the kernel's limit per process), where Linux says."""
    try:
        with open("/proc/sys/vm/max_map_count") as limit, open("/proc/self/maps") as maps:
            return sum(1 for _ in maps), int(limit.read())
    except OSError:
        return None


@pytest.fixture(autouse=True, scope="module")
def _release_compiled_programs():
    """Every XLA CPU executable holds about six memory mappings for its code and data,
    and JAX keeps every executable it compiled for the life of the process. The whole
    suite compiles over ten thousand; past the kernel's limit on mappings (vm.max_map_count,
    65 530 by default) the next compilation's mmap fails and XLA crashes the process with a
    segmentation fault. So after a module, when half the limit is used, the compiled
    programs are dropped: later ones load from the persistent cache again."""
    yield
    counts = _memory_maps()
    if counts is not None and counts[0] > counts[1] // 2:
        jax.clear_caches()
        gc.collect()


@pytest.fixture(scope="session")
def barrel1():
    return get_model("barrel1")


@pytest.fixture(scope="session")
def barrel2():
    return get_model("barrel2")


@pytest.fixture(scope="session")
def fixed_rod():
    return get_model("fixed_rod")


@pytest.fixture(scope="session")
def barrel1_catalogue(barrel1):
    """The certified catalogue of the one-rod barrel at its defaults (a = 1.9, ε = 0.25) from
    64 starts of the default box (seed 0): the 1:1 and 1:3 rolling modes, each with its mirror
    twin, and the 0:1 cycle (checked by tests/test_certify.py). Shared, as it is read only:
    certification, cycles and kicks all start from it."""
    from phasejax.attractors import catalogue

    return catalogue(barrel1, barrel1.default_params(), n_ic=64, seed=0)
