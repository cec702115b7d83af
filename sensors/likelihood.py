"""Discrete sensor likelihoods: ``likelihood[i, j] = P(Y = j | X = i)``, rows sum to 1.

K = 2 (0 empty, 1 object) or K = 3 (0 empty, 1 class F, 2 class G). The seed's ternary
error model (5.10) puts the error mass of row i on the other states in fixed proportions:
beta_ij = nu_j (1 - beta_ii) for i != j, with sum_{j != i} nu_j = 1. One weight vector
nu cannot satisfy that sum for every row at once unless the weights are renormalised per
row, and the seed's own example (5.15) needs different proportions in each row (row 0
splits 1:1, row 1 2:1, row 2 2:3), so :func:`likelihood_from_error_model` accepts either
a ``(K,)`` weight vector or a ``(K, K)`` per-row weight matrix, and in both cases
normalises row i's weights over j != i.

Convergence of the Bayes updates (seed 2.4.5.2, 5.3.1) needs "good" sensors,
beta_ii > 0.5; :func:`validate_likelihood` warns with :class:`LikelihoodWarning` when a
diagonal entry is <= 0.5.
"""

from __future__ import annotations

import numbers
import warnings

import numpy as np

__all__ = [
    "LikelihoodWarning",
    "SEED_TERNARY_LIKELIHOOD",
    "ROW_SUM_TOL",
    "check_distribution",
    "validate_likelihood",
    "likelihood_from_error_model",
    "binary_likelihood",
]

ROW_SUM_TOL = 1e-9
"""Allowed |sum_j likelihood[i, j] - 1|."""


class LikelihoodWarning(UserWarning):
    """A likelihood is valid but outside the seed's convergence conditions (beta_ii <= 0.5)."""


def check_distribution(name: str, p: np.ndarray) -> None:
    """Raise ValueError unless ``p`` (..., K) holds finite, non-negative rows summing to 1
    within ``ROW_SUM_TOL``; the message names ``name``."""
    if not np.all(np.isfinite(p)):
        raise ValueError(f"{name} must be finite; got {p!r}" if p.size < 20 else f"{name} must be finite; got non-finite entries")
    if np.any(p < 0):
        raise ValueError(f"{name} must be >= 0; got minimum {float(p.min())!r}")
    s = p.sum(axis=-1)
    bad = np.abs(s - 1.0) > ROW_SUM_TOL
    if np.any(bad):
        if s.ndim == 0:  # one distribution
            raise ValueError(f"{name} must sum to 1 within {ROW_SUM_TOL:g}; it sums to {float(s)!r}")
        first = np.unravel_index(int(np.argmax(bad)), s.shape)
        row = first[0] if len(first) == 1 else first
        raise ValueError(f"{name} rows must sum to 1 within {ROW_SUM_TOL:g}; row {row} sums to {float(s[first])!r}")


def validate_likelihood(likelihood, name: str = "likelihood") -> np.ndarray:
    """Check a ``(K, K)`` likelihood matrix and return it as a read-only float64 copy.

    Raises ValueError (naming ``name``) unless K is 2 or 3, every entry is finite and in
    [0, 1], and every row sums to 1 within ``ROW_SUM_TOL`` (the message names the row and
    its sum). Warns :class:`LikelihoodWarning` when any diagonal entry beta_ii <= 0.5.
    """
    arr = np.array(likelihood, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1] or arr.shape[0] not in (2, 3):
        raise ValueError(f"{name} must be a square (K, K) matrix with K in (2, 3), "
                         f"got shape {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(arr < 0.0) or np.any(arr > 1.0):
        raise ValueError(f"{name} entries must be finite probabilities in [0, 1], got {arr.tolist()}")
    sums = arr.sum(axis=1)
    for i, total in enumerate(sums):
        if abs(total - 1.0) > ROW_SUM_TOL:
            raise ValueError(f"{name} row {i} must sum to 1 (P(Y = . | X = {i})), "
                             f"got sum {float(total)!r} for row {arr[i].tolist()}")
    diag = np.diag(arr)
    weak = np.flatnonzero(diag <= 0.5)
    if weak.size:
        warnings.warn(
            f"{name} has detection probabilities beta_ii <= 0.5 for states {weak.tolist()} "
            f"({diag[weak].tolist()}); the Bayes updates need beta_ii > 0.5 to converge "
            "(seed 2.4.5.2, 5.3.1)",
            LikelihoodWarning,
            stacklevel=2,
        )
    arr.setflags(write=False)
    return arr


def likelihood_from_error_model(beta_diag, nu=None) -> np.ndarray:
    """Build a likelihood from detection probabilities and error weights (seed 5.10).

    ``beta_diag (K,)``: beta_ii = P(Y = i | X = i), K in (2, 3). ``nu``: None (the error
    mass of each row split equally over the other states), a ``(K,)`` weight vector, or a
    ``(K, K)`` matrix whose row i weights the errors of state i (its diagonal is
    ignored). Weights must be >= 0; in both forms row i's weights are normalised over
    j != i, so beta_ij = (1 - beta_ii) nu_ij / sum_{k != i} nu_ik. Returns the validated
    read-only ``(K, K)`` matrix (see :func:`validate_likelihood`).
    """
    diag = np.array(beta_diag, dtype=np.float64)
    if diag.ndim != 1 or diag.size not in (2, 3):
        raise ValueError(f"beta_diag must have shape (K,) with K in (2, 3), got shape {diag.shape}")
    if not np.all(np.isfinite(diag)) or np.any(diag < 0.0) or np.any(diag > 1.0):
        raise ValueError(f"beta_diag entries must be probabilities in [0, 1], got {diag.tolist()}")
    k = diag.size
    if nu is None:
        weights = np.ones((k, k))
    else:
        w = np.array(nu, dtype=np.float64)
        if w.shape == (k,):
            weights = np.broadcast_to(w, (k, k)).copy()
        elif w.shape == (k, k):
            weights = w.copy()
        else:
            raise ValueError(f"nu must have shape ({k},) or ({k}, {k}), got shape {w.shape}")
        if not np.all(np.isfinite(weights)) or np.any(weights < 0.0):
            raise ValueError(f"nu weights must be finite and >= 0, got {w.tolist()}")
    np.fill_diagonal(weights, 0.0)
    rowmax = weights.max(axis=1)
    with np.errstate(over="ignore"):
        extreme = (rowmax > 0.0) & (~np.isfinite(weights.sum(axis=1)) | (rowmax < 1e-300))
    weights[extreme] /= rowmax[extreme, None]  # only where the sum would overflow or lose digits: 1e308, 5e-324
    totals = weights.sum(axis=1)
    for i in range(k):
        if totals[i] <= 0.0 and diag[i] < 1.0:
            raise ValueError(f"nu gives no weight to the states other than {i} "
                             f"(row {i} of the weights is {weights[i].tolist()} off the "
                             f"diagonal) while beta_diag[{i}] = {float(diag[i])!r} < 1")
    safe = np.where(totals > 0.0, totals, 1.0)
    likelihood = (1.0 - diag)[:, None] * weights / safe[:, None]
    np.fill_diagonal(likelihood, diag)
    return validate_likelihood(likelihood)


def binary_likelihood(beta: float, beta_1: float | None = None) -> np.ndarray:
    """Binary (K = 2) likelihood: P(Y=0|X=0) = beta, P(Y=1|X=1) = beta_1 (default beta).

    The seed's Bernoulli sensor (2.30-2.32) uses one detection probability for both
    states. Returns the validated read-only ``(2, 2)`` matrix.
    """
    b1 = beta if beta_1 is None else beta_1
    for label, value in (("beta", beta), ("beta_1", b1)):
        if isinstance(value, bool) or not isinstance(value, numbers.Real) or not 0.0 <= value <= 1.0:
            raise ValueError(f"{label} must be a probability in [0, 1], got {value!r}")
    return validate_likelihood([[beta, 1.0 - beta], [1.0 - b1, b1]])


SEED_TERNARY_LIKELIHOOD = validate_likelihood(
    [[0.8, 0.1, 0.1],
     [0.2, 0.7, 0.1],
     [0.1, 0.15, 0.75]]
)
"""The seed's ternary sensor example (5.15), used in its 20x20 grid study (5.3.5.1)."""
