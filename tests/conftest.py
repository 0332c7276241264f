import numpy as np
import pytest

import parawrist as pw


@pytest.fixture(params=pw.Design.preset_names())
def preset(request):
    return pw.Design.preset(request.param)


@pytest.fixture
def optimized():
    return pw.Design.preset("paper-optimized")


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)
