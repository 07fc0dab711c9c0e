import mpic
import numpy as np
import pytest


@pytest.fixture
def rng():
    return np.random.default_rng(20251212)


@pytest.fixture(scope="session")
def ur5():
    return mpic.load_robot("ur5")
