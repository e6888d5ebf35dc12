import pytest

import phasejax._jaxconfig  # noqa: F401  (switches on float64)
from phasejax.models import get_model


@pytest.fixture(scope="session")
def barrel1():
    return get_model("barrel1")


@pytest.fixture(scope="session")
def barrel2():
    return get_model("barrel2")


@pytest.fixture(scope="session")
def fixed_rod():
    return get_model("fixed_rod")
