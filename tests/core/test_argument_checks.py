"""Bad arguments to the decision and estimation kernels raise a ValueError that names the
argument and the value (docs/design.md), instead of a number computed from nonsense."""

from __future__ import annotations

import numpy as np
import pytest

from ssa.core.belief import log_belief
from ssa.core.detection import bayes_update, detection_risks, run_sequential_detection
from ssa.core.estimation import uniform_miss_probability
from ssa.core.kalman import kf_predict, kf_update

X, P = np.zeros((1, 2)), np.eye(2)[None]


@pytest.mark.parametrize("call, words", [
    (lambda: bayes_update(0.5, 2, 0.8), "y must be 0 or 1; got 2"),
    (lambda: bayes_update(0.5, 1, 2.0), "beta must be a probability in [0, 1]; got 2.0"),
    (lambda: bayes_update(np.nan, 1, 0.8), "p must be a probability in [0, 1]; got nan"),
    (lambda: detection_risks(0.5, 1.5, 0.05), "beta must be a probability in [0, 1]; got 1.5"),
    (lambda: detection_risks(-0.1, 0.8, 0.05), "p must be a probability in [0, 1]; got -0.1"),
    (lambda: detection_risks(0.5, 0.8, 0.05, c_d=(1.0,)), "c_d must be a pair (c_d(0), c_d(1))"),
    (lambda: run_sequential_detection(0.5, 1.5, 0.05, 10, np.random.default_rng(0)),
     "beta must be a probability in [0, 1]; got 1.5"),
    (lambda: run_sequential_detection(1.2, 0.8, 0.05, 10, np.random.default_rng(0)),
     "prior must be a probability in [0, 1]; got 1.2"),
    (lambda: uniform_miss_probability(-np.eye(2), 0.1), "cov must be positive semi-definite; got an eigenvalue -1.0"),
    (lambda: uniform_miss_probability(-np.eye(1), 0.1), "cov must be positive semi-definite; got an eigenvalue -1.0"),
    (lambda: uniform_miss_probability(np.array([[1.0, 2.0], [0.0, 1.0]]), 0.1), "cov must be symmetric"),
    (lambda: kf_update(X, P, np.array([[1.0]]), np.array([[1.0, 0.0]]), np.array([[-0.5]])),
     "R must be positive semi-definite; got an eigenvalue -0.5"),
    (lambda: kf_predict(X, P, np.eye(2), np.array([[1.0, 0.0], [0.0, -1.0]])),
     "Q must be positive semi-definite; got an eigenvalue -1.0"),
    (lambda: log_belief(np.array([0.7, 0.1, 0.3]), 5), "prior must sum to 1 within 1e-09; it sums to 1.09"),
])
def test_a_bad_argument_is_named(call, words):
    with pytest.raises(ValueError) as info:
        call()
    assert str(info.value).startswith(words), str(info.value)


def test_rounding_is_not_a_bad_argument():
    """A covariance that is PSD up to rounding, and 0/1 probabilities, are accepted."""
    tiny = np.array([[1.0, 1.0], [1.0, 1.0 - 1e-16]])  # one eigenvalue ~ -5e-17
    assert 0.0 <= float(uniform_miss_probability(tiny, 0.1)) <= 1.0
    np.testing.assert_array_equal(bayes_update(np.array([0.0, 1.0]), np.array([1, 0]), 1.0), [0.0, 1.0])
    x, c = kf_update(X, P, np.array([[1.0]]), np.array([[1.0, 0.0]]), np.zeros((1, 1)))  # a perfect measurement
    assert x[0, 0] == pytest.approx(1.0) and c[0, 0, 0] == pytest.approx(0.0, abs=1e-15)
