"""Sampling observations Y ~ likelihood[X, :] for many cells at once."""

from __future__ import annotations

import numpy as np

from sensors.likelihood import check_distribution

__all__ = ["ObservationSampler", "sample_observations"]


class ObservationSampler:
    """:func:`sample_observations` for one likelihood validated once (the simulator's
    per-step draw): ``ObservationSampler(likelihood)``, then ``draw(truth, rng)``. The
    states ``truth`` are trusted to be int states in [0, K) (the caller's own)."""

    def __init__(self, likelihood):
        lik = np.asarray(likelihood, dtype=np.float64)
        if lik.ndim != 2 or lik.shape[0] != lik.shape[1]:
            raise ValueError(f"likelihood must have shape (K, K), got shape {lik.shape}")
        check_distribution("likelihood", lik)
        self.k = lik.shape[0]
        # Y = #{j < K-1 : u >= cdf[X, j]}; the last column (= 1 up to rounding) is left out,
        # so Y <= K-1 even when a row sums to slightly less than 1.
        self._cdf = np.cumsum(lik, axis=1)[:, :-1]

    def draw(self, truth: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(M,) int64 observations of the cells in states ``truth`` (M,): one ``rng.random(M)`` call."""
        u = rng.random(truth.size)
        y = np.zeros(truth.size, dtype=np.int64)
        rows = self._cdf[truth]
        for j in range(self.k - 1):
            y += u >= rows[:, j]
        return y


def sample_observations(likelihood, truth, rng: np.random.Generator) -> np.ndarray:
    """Draw one observation per cell: ``Y[m] ~ likelihood[truth[m], :]``.

    ``likelihood (K, K)`` with ``likelihood[i, j] = P(Y = j | X = i)`` (finite rows >= 0
    summing to 1, else ValueError; see :func:`sensors.likelihood.validate_likelihood`);
    ``truth (M,)`` integer states in [0, K); ``rng`` a ``numpy.random.Generator``. Returns
    ``(M,)`` int64 observations in [0, K). Inverse-CDF sampling with exactly one
    ``rng.random(M)`` call, so the result is a deterministic function of the generator
    state and advances it the same way for any likelihood.
    """
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    sampler = ObservationSampler(likelihood)
    x = np.asarray(truth)
    if x.ndim != 1 or not (np.issubdtype(x.dtype, np.integer) or x.size == 0):
        raise ValueError(f"truth must be a 1-D integer array of states, got shape {x.shape} "
                         f"and dtype {x.dtype}")
    x = x.astype(np.intp, copy=False)
    if x.size and (x.min() < 0 or x.max() >= sampler.k):
        raise ValueError(f"truth states must lie in [0, {sampler.k}), got values in "
                         f"[{x.min()}, {x.max()}]")
    return sampler.draw(x, rng)
