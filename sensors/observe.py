"""Sampling observations Y ~ likelihood[X, :] for many cells at once."""

from __future__ import annotations

import numpy as np

__all__ = ["sample_observations"]


def sample_observations(likelihood, truth, rng: np.random.Generator) -> np.ndarray:
    """Draw one observation per cell: ``Y[m] ~ likelihood[truth[m], :]``.

    ``likelihood (K, K)`` with ``likelihood[i, j] = P(Y = j | X = i)`` (rows summing to 1,
    see :func:`sensors.likelihood.validate_likelihood`); ``truth (M,)`` integer states in
    [0, K); ``rng`` a ``numpy.random.Generator``. Returns ``(M,)`` int64 observations in
    [0, K). Inverse-CDF sampling with exactly one ``rng.random(M)`` call, so the result
    is a deterministic function of the generator state and advances it the same way for
    any likelihood.
    """
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    lik = np.asarray(likelihood, dtype=np.float64)
    if lik.ndim != 2 or lik.shape[0] != lik.shape[1]:
        raise ValueError(f"likelihood must have shape (K, K), got shape {lik.shape}")
    k = lik.shape[0]
    x = np.asarray(truth)
    if x.ndim != 1 or not (np.issubdtype(x.dtype, np.integer) or x.size == 0):
        raise ValueError(f"truth must be a 1-D integer array of states, got shape {x.shape} "
                         f"and dtype {x.dtype}")
    x = x.astype(np.intp, copy=False)
    if x.size and (x.min() < 0 or x.max() >= k):
        raise ValueError(f"truth states must lie in [0, {k}), got values in "
                         f"[{x.min()}, {x.max()}]")
    u = rng.random(x.size)
    # Y = #{j < K-1 : u >= cdf[X, j]}; the last column (= 1 up to rounding) is left out,
    # so Y <= K-1 even when a row sums to slightly less than 1.
    cdf = np.cumsum(lik, axis=1)[:, :-1]
    y = np.zeros(x.size, dtype=np.int64)
    rows = cdf[x]
    for j in range(k - 1):
        y += u >= rows[:, j]
    return y
