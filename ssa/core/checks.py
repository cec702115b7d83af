"""Argument checks shared by the decision rules, thresholds and policies (ValueError naming the field)."""

from __future__ import annotations

import numpy as np

__all__ = ["MAX_LOOKS", "check_int", "check_looks", "check_probability", "check_psd", "check_scalar", "check_cost"]

MAX_LOOKS = 50
"""Largest look-ahead L the exact rule evaluates: its outcome tables grow as L^3 (K = 3),
and L = 100 already takes over 20 s for 1e5 cells. The scenario schema caps it lower."""


def check_int(name, value, minimum):
    """``value`` as an int, or ValueError unless it is an integer >= ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}; got {value!r}")
    return int(value)


def check_scalar(name, value, lo=0.0):
    """``value`` as a float, or ValueError unless it is finite and >= ``lo``."""
    v = float(value)
    if not np.isfinite(v) or v < lo:
        raise ValueError(f"{name} must be finite and >= {lo}; got {value!r}")
    return v


def check_probability(name, value) -> np.ndarray:
    """``value`` as a float64 array, or ValueError naming ``name`` unless every entry is in [0, 1]."""
    a = np.asarray(value, dtype=np.float64)
    bad = ~((a >= 0.0) & (a <= 1.0))  # NaN is bad too
    if np.any(bad):
        raise ValueError(f"{name} must be a probability in [0, 1]; got {float(a[bad].flat[0])!r}")
    return a


def check_cost(cost, k):
    """(k, k) float64 cost[i, j] of deciding i when the state is j; None gives 0-1 (UCA)."""
    if cost is None:
        return np.ones((k, k)) - np.eye(k)
    c = np.asarray(cost, dtype=np.float64)
    if c.shape != (k, k):
        raise ValueError(f"cost must have shape ({k}, {k}); got {c.shape}")
    if not np.all(np.isfinite(c)) or np.any(c < 0):
        raise ValueError(f"cost must be finite and >= 0; got {c.tolist()}")
    return np.ascontiguousarray(c)


def check_looks(name, value, minimum=0):
    """A number of looks as an int in [minimum, MAX_LOOKS], or ValueError naming ``name``."""
    v = check_int(name, value, minimum)
    if v > MAX_LOOKS:
        raise ValueError(f"{name} must be <= {MAX_LOOKS} (the exact rule's tables grow as L^3); got {value!r}")
    return v


def check_psd(name, a, rtol=1e-9) -> np.ndarray:
    """ValueError naming ``name`` unless every (..., n, n) matrix of ``a`` is finite, symmetric
    and positive semi-definite, both to ``rtol`` of its largest magnitude (rounding is allowed).
    Returns the eigenvalues (..., n), ascending (``numpy.linalg.eigvalsh``), for a caller that needs them."""
    a = np.asarray(a, dtype=np.float64)
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite; got non-finite entries")
    scale = np.max(np.abs(a), axis=(-2, -1), initial=0.0)
    if np.any(np.abs(a - np.swapaxes(a, -1, -2)).max(axis=(-2, -1), initial=0.0) > rtol * scale):
        raise ValueError(f"{name} must be symmetric; got {a.tolist() if a.size <= 16 else 'an asymmetric matrix'}")
    lam = np.linalg.eigvalsh(a)
    low = lam[..., 0]
    bad = low < -rtol * scale
    if np.any(bad):
        raise ValueError(f"{name} must be positive semi-definite; got an eigenvalue {float(low[bad].flat[0])!r}")
    return lam
