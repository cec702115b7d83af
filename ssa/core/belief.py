"""Belief maps over grid cells, kept in log space (seed 2.4.2-2.4.5, 5.3.2, 5.4).

A belief map for K states over N cells is a float64 array ``logp`` of shape (N, K)
holding natural-log state probabilities, normalised per cell (logsumexp over K is 0).
Keeping logarithms means a fused update is an addition of log-likelihoods (2.38,
5.23) and nothing saturates to exactly probability 0 or 1 unless the model says it
must (docs/decision.md, numerics): a state becomes ``-inf`` only through a zero likelihood.

Functions are pure apart from :func:`fused_update`, which updates ``logp`` in place
(filterpy's ``discrete_bayes`` in spirit: normalise / update / entropy).
"""

from __future__ import annotations

import math

import numpy as np

from sensors.likelihood import ROW_SUM_TOL, check_distribution
from ssa.core import belief_kernels as _kernels

__all__ = [
    "ImpossibleObservation",
    "log_belief",
    "to_log_likelihood",
    "fused_update",
    "fused_update_reference",
    "normalise",
    "probabilities",
    "entropy",
    "max_entropy",
    "uncertainty_cost",
]

def log_belief(prior, n_cells: int | None = None) -> np.ndarray:
    """Log belief map (N, K) float64 from a prior.

    ``prior`` is either (K,), the same distribution for every cell (then ``n_cells`` is
    required), or (N, K), one distribution per cell. Rows must be finite, >= 0 and sum
    to 1 within 1e-9; they are renormalised exactly. Zero probabilities give ``-inf``
    (the state is ruled out for good).
    """
    p = np.asarray(prior, dtype=np.float64)
    if p.ndim not in (1, 2) or p.shape[-1] < 2:
        raise ValueError(f"prior must have shape (K,) or (N, K) with K >= 2; got shape {p.shape}")
    check_distribution("prior", p)
    if p.ndim == 1:
        if n_cells is None:
            raise ValueError("n_cells is required when prior has shape (K,)")
        if isinstance(n_cells, bool) or not isinstance(n_cells, (int, np.integer)) or n_cells < 1:
            raise ValueError(f"n_cells must be a positive integer; got {n_cells!r}")
        p = np.broadcast_to(p, (int(n_cells), p.shape[0]))
    elif n_cells is not None and n_cells != p.shape[0]:
        raise ValueError(f"n_cells={n_cells!r} disagrees with prior of shape {p.shape}")
    with np.errstate(divide="ignore"):
        logp = np.log(p / p.sum(axis=-1, keepdims=True))
    return np.ascontiguousarray(logp)


def to_log_likelihood(likelihood) -> np.ndarray:
    """Natural log of a likelihood (K, K) or (S, K, K) array; zeros give ``-inf``.

    ``likelihood[..., i, j] = P(Y = j | X = i)``; rows are validated (finite, >= 0,
    sum to 1 within 1e-9).
    """
    lik = np.asarray(likelihood, dtype=np.float64)
    if lik.ndim not in (2, 3) or lik.shape[-1] != lik.shape[-2] or lik.shape[-1] < 2:
        raise ValueError(f"likelihood must have shape (K, K) or (S, K, K); got {lik.shape}")
    check_distribution("likelihood", lik)
    with np.errstate(divide="ignore"):
        return np.log(lik)


def normalise(logp: np.ndarray) -> np.ndarray:
    """Return ``logp`` (..., K) shifted so each row's logsumexp is 0.

    Rows whose entries are all ``-inf`` (no state possible) come back as NaN.
    """
    logp = np.asarray(logp, dtype=np.float64)
    m = logp.max(axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", under="ignore"):
        shifted = logp - m  # -inf - -inf -> NaN for impossible rows, as documented
        return shifted - np.log(np.exp(shifted).sum(axis=-1, keepdims=True))


_LL_CACHE: dict = {}  # bytes of validated log-likelihood stacks -> read-only copy


def _checked_log_likelihood(log_likelihood, k):
    """(S, K, K) float64 C-contiguous validated log-likelihood stack (cached by value)."""
    ll = np.asarray(log_likelihood, dtype=np.float64)
    if ll.ndim == 2:
        ll = ll[None]
    if ll.ndim != 3 or ll.shape[1:] != (k, k):
        raise ValueError(
            f"log_likelihood must have shape ({k}, {k}) or (S, {k}, {k}); got {np.shape(log_likelihood)}"
        )
    key = (ll.shape, ll.tobytes())
    hit = _LL_CACHE.get(key)
    if hit is not None:
        return hit
    if np.any(np.isnan(ll)) or np.any(ll > 1e-12):
        raise ValueError("log_likelihood must be log-probabilities (<= 0, -inf allowed, no NaN)")
    with np.errstate(under="ignore"):
        rows = np.exp(ll).sum(axis=-1)
    if np.any(np.abs(rows - 1.0) > ROW_SUM_TOL):
        raise ValueError(
            "log_likelihood rows must be log-distributions over Y "
            f"(exp summing to 1 within {ROW_SUM_TOL:g}); got row sums {rows.ravel()}"
        )
    ll = np.ascontiguousarray(ll).copy()
    ll.setflags(write=False)
    if len(_LL_CACHE) >= 64:
        _LL_CACHE.pop(next(iter(_LL_CACHE)))
    _LL_CACHE[key] = ll
    return ll


def _check_update_args(logp, cells, values, log_likelihood, sensor):
    if not isinstance(logp, np.ndarray) or logp.dtype != np.float64 or logp.ndim != 2:
        raise ValueError(
            "logp must be a float64 numpy array of shape (N, K); got "
            f"{type(logp).__name__} {getattr(logp, 'dtype', None)} {getattr(logp, 'shape', None)}"
        )
    if not logp.flags.writeable or not logp.flags.c_contiguous:
        raise ValueError("logp must be a writeable C-contiguous array (it is updated in place)")
    n, k = logp.shape
    ll = _checked_log_likelihood(log_likelihood, k)
    cells = np.asarray(cells)
    values = np.asarray(values)
    if cells.ndim != 1 or values.shape != cells.shape:
        raise ValueError(
            f"cells and values must be 1-d of equal length; got {cells.shape} and {values.shape}"
        )
    for name, arr in (("cells", cells), ("values", values)):
        if arr.size and arr.dtype.kind not in "iu":
            raise ValueError(f"{name} must be integers; got dtype {arr.dtype}")
    if sensor is None:
        if ll.shape[0] != 1:
            raise ValueError(
                f"sensor indices are required with a (S, K, K) log_likelihood stack (S = {ll.shape[0]})"
            )
        sensor = np.zeros(cells.shape, dtype=np.int64)
    else:
        sensor = np.asarray(sensor)
        if sensor.shape != cells.shape:
            raise ValueError(f"sensor must have shape {cells.shape}; got {sensor.shape}")
        if sensor.size and sensor.dtype.kind not in "iu":
            raise ValueError(f"sensor must be integers; got dtype {sensor.dtype}")
    if cells.size == 0:
        cells = cells.astype(np.int64)
        values = values.astype(np.int64)
        sensor = sensor.astype(np.int64)
    return n, k, np.ascontiguousarray(cells), np.ascontiguousarray(values), ll, np.ascontiguousarray(sensor)


def _range_error(name, arr, upper):
    bad = (arr < 0) | (arr >= upper)
    i = int(np.argmax(bad))
    return ValueError(f"{name} must lie in [0, {upper}); got {name}[{i}] = {arr[i]!r}")


def fused_update(logp: np.ndarray, cells, values, log_likelihood, sensor=None) -> np.ndarray:
    """Fuse the observations of one step into the log belief map, in place (2.38, 5.23).

    For every observation m: ``logp[cells[m], :] += log_likelihood[sensor[m], :, values[m]]``;
    then each touched cell is renormalised (its logsumexp subtracted). Several
    observations of the same cell all count, in any order (the result equals applying
    them one at a time). Vectorised: one kernel call for any number of sensors.

    Parameters
    ----------
    logp : (N, K) float64, C-contiguous, writeable; normalised log-probabilities.
    cells : (M,) int in [0, N). values : (M,) int in [0, K), the observed symbols.
    log_likelihood : (K, K) or (S, K, K); ``log_likelihood[s, i, j] = log P(Y=j | X=i)``
        for sensor s (see :func:`to_log_likelihood`); ``-inf`` for a zero likelihood.
    sensor : (M,) int in [0, S), required when S > 1.

    Returns
    -------
    touched : (U,) int64, the sorted unique cells that were updated.

    Zero likelihoods: a state with ``-inf`` stays ruled out for good. If an update rules
    out *every* state of a cell (the observations are impossible under the model and
    the belief), or a touched row held NaN or +inf, ``ValueError`` is raised after the
    update; the rows of those cells are then NaN, the other cells keep their (valid)
    update. A touched row need not be normalised on input: log space is shift-invariant,
    so the result is the update of the normalised row (log-weights are accepted).
    """
    n, k, cells, values, ll, sensor = _check_update_args(logp, cells, values, log_likelihood, sensor)
    if cells.size == 0:
        return np.empty(0, dtype=np.int64)
    bad = _kernels.first_out_of_range(cells, n, values, k, sensor, ll.shape[0])
    if bad >= 0:
        for name, arr, upper in (("cells", cells, n), ("values", values, k), ("sensor", sensor, ll.shape[0])):
            if arr[bad] < 0 or arr[bad] >= upper:
                raise _range_error(name, arr, upper)
    touched, n_impossible = _kernels.fused_update(logp, cells, values, ll, sensor)
    # a NaN or +inf in a touched row makes its renormalised row NaN: one gather finds it
    if n_impossible or np.isnan(logp[touched, 0]).any():
        _raise_impossible(logp, touched)
    return touched


class ImpossibleObservation(ValueError):
    """Observations that rule out every state of some belief rows: the likelihood's zeros
    exclude every state the row allowed. ``rows`` (R,) int64: those flat rows (now NaN)."""

    def __init__(self, message: str, rows: np.ndarray):
        super().__init__(message)
        self.rows = rows


def _raise_impossible(logp, touched):
    dead = touched[np.isnan(logp[touched, 0])]
    raise ImpossibleObservation(
        f"the belief rows of {dead.size} updated cell(s) are now NaN (first: {dead[:5].tolist()}): "
        "the observations rule out every state (the likelihood has zeros inconsistent with the "
        "belief), or the rows held NaN or +inf before the update", np.asarray(dead, dtype=np.int64))


def fused_update_reference(logp: np.ndarray, cells, values, log_likelihood, sensor=None) -> np.ndarray:
    """Plain-numpy reference for :func:`fused_update` (``np.add.at``); same contract."""
    n, k, cells, values, ll, sensor = _check_update_args(logp, cells, values, log_likelihood, sensor)
    if cells.size == 0:
        return np.empty(0, dtype=np.int64)
    for name, arr, upper in (("cells", cells, n), ("values", values, k), ("sensor", sensor, ll.shape[0])):
        if np.any((arr < 0) | (arr >= upper)):
            raise _range_error(name, arr, upper)
    np.add.at(logp, cells, ll[sensor, :, values])
    touched = np.unique(cells).astype(np.int64)
    logp[touched] = normalise(logp[touched])
    if np.any(np.isnan(logp[touched, 0])):
        _raise_impossible(logp, touched)
    return touched


def probabilities(logp) -> np.ndarray:
    """State probabilities (..., K) from a normalised log belief (..., K)."""
    with np.errstate(under="ignore"):  # a long-converged state underflows to 0: benign
        return np.exp(np.asarray(logp, dtype=np.float64))


def entropy(logp) -> np.ndarray:
    """Shannon entropy per cell in nats (2.35, 5.16), shape (...,); 0 ln 0 = 0.

    A row with a NaN entry (a broken map) has entropy NaN, never a reassuring 0.
    """
    logp = np.asarray(logp, dtype=np.float64)
    p = probabilities(logp)
    # p * logp is 0 where p == 0 (logp = -inf, or underflow): convention 0 ln 0 = 0;
    # NaN entries are kept, so they reach the sum.
    terms = np.multiply(p, logp, out=np.zeros_like(logp), where=(p > 0) | np.isnan(p))
    return -terms.sum(axis=-1)


def max_entropy(k: int) -> float:
    """Largest entropy of a K-state distribution, ln K nats (H_max = 1.0986 for K = 3)."""
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 1:
        raise ValueError(f"k must be a positive integer; got {k!r}")
    return math.log(int(k))


def uncertainty_cost(logp, weights=None) -> float:
    """Search-and-classification cost J in [0, 1] (2.47, 5.17).

    J = sum_c H(c) / (H_max * N): cells are counted, not weighted by area
    (docs/decision.md: J counts cells), H_max = ln K. With ``weights`` (N,) (e.g. cell areas, the
    seed's A_D), J = sum_c w_c H(c) / (H_max * sum_c w_c).
    """
    logp = np.asarray(logp, dtype=np.float64)
    if logp.ndim != 2 or logp.shape[0] < 1 or logp.shape[1] < 2:
        raise ValueError(f"logp must have shape (N, K) with N >= 1, K >= 2; got {logp.shape}")
    h = entropy(logp)
    if np.isnan(h).any():
        raise ValueError(f"logp has {int(np.isnan(h).sum())} row(s) with NaN (first: cell "
                         f"{int(np.argmax(np.isnan(h)))}); J of a broken map is undefined")
    hmax = max_entropy(logp.shape[1])
    if weights is None:
        j = h.sum() / (hmax * h.size)
    else:
        w = np.asarray(weights, dtype=np.float64)
        if w.shape != h.shape:
            raise ValueError(f"weights must have shape {h.shape}; got {w.shape}")
        if not np.all(np.isfinite(w)) or np.any(w < 0) or w.sum() <= 0:
            raise ValueError("weights must be finite, >= 0 and not all zero")
        j = float(w @ h) / (hmax * w.sum())
    # Rounding can push a uniform map a few ulp above 1; J is a fraction by definition.
    return float(min(max(j, 0.0), 1.0))
