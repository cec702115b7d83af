"""Bad limits and likelihoods raise a ValueError naming the argument, not a wrong mask or draw."""

from __future__ import annotations

import numpy as np
import pytest

from sensors import ObservationSampler, in_field_of_regard, link_graph, sample_observations
from sensors.geometry import FieldOfRegard

S, PT = np.array([[6378.137, 0.0]]), np.array([[7378.137, 0.0]])


@pytest.mark.parametrize("call, words", [
    (lambda: in_field_of_regard(S, PT, -40000.0, 1.0), "max_range must be >= 0 km (inf: no limit); got -40000.0"),
    (lambda: in_field_of_regard(S, PT, np.nan, 1.0), "max_range must be >= 0 km (inf: no limit); got nan"),
    (lambda: in_field_of_regard(S, PT, 4e4, -1.0), "max_half_angle must be >= 0 rad (>= pi: every direction); got -1.0"),
    (lambda: FieldOfRegard(1, 4e4, -1.0), "max_half_angle must be >= 0 rad"),
    (lambda: link_graph(np.array([[7000.0, 0.0], [0.0, 7000.0]]), np.array([1.0]), np.pi),
     "comm_range must be a scalar or have shape (2,)"),
    (lambda: link_graph(np.array([[7000.0, 0.0], [0.0, 7000.0]]), -1.0, np.pi), "comm_range must be >= 0 km"),
    (lambda: sample_observations(np.array([[0.5, 0.1], [0.2, 0.8]]), np.zeros(4, int), np.random.default_rng(0)),
     "likelihood rows must sum to 1 within 1e-09; row 0 sums to 0.6"),
    (lambda: ObservationSampler(np.array([[1.5, -0.5], [0.2, 0.8]])), "likelihood must be >= 0"),
])
def test_a_bad_argument_is_named(call, words):
    with pytest.raises(ValueError) as info:
        call()
    assert str(info.value).startswith(words), str(info.value)


def test_the_sampler_draws_what_sample_observations_draws():
    lik = np.array([[0.7, 0.2, 0.1], [0.1, 0.8, 0.1], [0.05, 0.15, 0.8]])
    truth = np.random.default_rng(1).integers(0, 3, 5000)
    a = sample_observations(lik, truth, np.random.default_rng(7))
    b = ObservationSampler(lik).draw(truth, np.random.default_rng(7))
    np.testing.assert_array_equal(a, b)
    for x in range(3):  # and the draw follows the row (a chi-square-free check: 5 sigma on each share)
        share = np.bincount(a[truth == x], minlength=3) / np.sum(truth == x)
        n = np.sum(truth == x)
        assert np.all(np.abs(share - lik[x]) < 5 * np.sqrt(lik[x] * (1 - lik[x]) / n))
    assert np.all(in_field_of_regard(S, PT, np.inf, np.pi))  # inf and pi: no limits


@pytest.mark.parametrize("nu", [[1e308, 1e308, 1e308], [5e-324, 5e-324, 5e-324], [1.0, 1.0, 1.0]])
def test_equal_error_weights_of_any_magnitude_split_the_errors_equally(nu):
    """nu is normalised per row: 1e308 (whose sum overflows) and 5e-324 (subnormal) are equal weights too."""
    from sensors.likelihood import likelihood_from_error_model

    lik = likelihood_from_error_model([0.8, 0.7, 0.6], nu)
    np.testing.assert_allclose(lik, [[0.8, 0.1, 0.1], [0.15, 0.7, 0.15], [0.2, 0.2, 0.6]], rtol=1e-15)
