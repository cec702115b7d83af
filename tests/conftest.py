"""Shared pytest fixtures."""

import numpy as np
import pytest


@pytest.fixture
def fp_raise():
    """Make numpy floating-point errors raise inside a kernel test."""
    with np.errstate(all="raise"):
        yield
