"""A Kalman filter vectorised over many linear Gaussian processes (seed 6.3.3, (6.9)-(6.12)).

Shapes: ``x`` (P, n) state estimates of P processes, ``cov`` (P, n, n) their error
covariances, ``y`` (P, m) measurements. Model matrices may be shared by all processes
(``F`` (n, n), ``Q`` (n, n), ``H`` (m, n), ``R`` (m, m)) or given per process
(``F`` (P, n, n), ``Q`` (P, n, n), ``H`` (P, m, n), ``R`` (P, m, m)). Any n >= 1, m >= 1.

Model (6.3.1): x_{t+1} = F x_t + v_t, v_t ~ N(0, Q); y_t = H x_t + w_t, w_t ~ N(0, R).

The covariance update is written in Joseph form,
P_hat = (I - K H) P_bar (I - K H)^T + K R K^T, which equals (6.11) (I - K H) P_bar for
the optimal gain K (6.12) but stays symmetric positive definite under rounding; the
result is symmetrised once more ((A + A^T) / 2).
"""

from __future__ import annotations

import numpy as np

from ssa.core.checks import check_psd

__all__ = ["as_batch", "kf_covariance_step", "kf_gain", "kf_predict", "kf_update", "symmetrise"]


def as_batch(name: str, a, p: int, shape: tuple[int, int], *, psd: bool = False) -> np.ndarray:
    """(P, r, c) float64 view of a shared (r, c) or per-process (P, r, c) matrix; ``psd``: a
    covariance, checked to be symmetric positive semi-definite (ValueError naming it)."""
    a = np.asarray(a, dtype=np.float64)
    if a.ndim == 0 and shape == (1, 1):
        a = a.reshape(1, 1)
    if psd and a.shape in (shape, (p,) + shape):
        check_psd(name, a)
    if a.shape == shape:
        return np.broadcast_to(a, (p,) + shape)
    if a.shape == (p,) + shape:
        return a
    raise ValueError(f"{name} must have shape {shape} or {(p,) + shape}; got {a.shape}")


def _state(x, cov) -> tuple[np.ndarray, np.ndarray]:
    x = np.asarray(x, dtype=np.float64)
    cov = np.asarray(cov, dtype=np.float64)
    if x.ndim != 2:
        raise ValueError(f"x must have shape (P, n); got {x.shape}")
    if cov.shape != x.shape + (x.shape[1],):
        raise ValueError(f"cov must have shape {x.shape + (x.shape[1],)} for x of shape {x.shape}; got {cov.shape}")
    return x, cov


def symmetrise(cov: np.ndarray) -> np.ndarray:
    """(A + A^T) / 2 over the last two axes."""
    return 0.5 * (cov + np.swapaxes(cov, -1, -2))


def kf_predict(x, cov, F, Q) -> tuple[np.ndarray, np.ndarray]:
    """Prediction (6.9): x_bar = F x_hat (P, n), P_bar = F P_hat F^T + Q (P, n, n)."""
    x, cov = _state(x, cov)
    p, n = x.shape
    F = as_batch("F", F, p, (n, n))
    Q = as_batch("Q", Q, p, (n, n), psd=True)
    x_bar = np.einsum("pij,pj->pi", F, x)
    cov_bar = symmetrise(F @ cov @ np.swapaxes(F, -1, -2) + Q)
    return x_bar, cov_bar


def measurement_batch(name: str, cov, H, R):
    """Checked (cov (P, n, n), H (P, m, n), R (P, m, m), P, n, m) of a measurement model;
    ``name`` is the covariance's name in errors. H and R may be shared by all processes."""
    cov = np.asarray(cov, dtype=np.float64)
    if cov.ndim != 3 or cov.shape[1] != cov.shape[2]:
        raise ValueError(f"{name} must have shape (P, n, n); got {cov.shape}")
    p, n = cov.shape[:2]
    Hm = np.asarray(H, dtype=np.float64)
    m = 1 if Hm.ndim == 0 else Hm.shape[-2]
    return cov, as_batch("H", H, p, (m, n)), as_batch("R", R, p, (m, m), psd=True), p, n, m


def kf_gain(cov_bar, H, R) -> tuple[np.ndarray, np.ndarray]:
    """Kalman gain (6.12) K = P_bar H^T (H P_bar H^T + R)^-1 (P, n, m), and the innovation
    covariance S = H P_bar H^T + R (P, m, m)."""
    cov_bar, H, R, p, n, m = measurement_batch("cov", cov_bar, H, R)
    HP = H @ cov_bar  # (P, m, n)
    S = symmetrise(HP @ np.swapaxes(H, -1, -2) + R)
    # K^T = S^-1 H P_bar (S and P_bar symmetric)
    K = np.swapaxes(np.linalg.solve(S, HP), -1, -2)
    return K, S


def kf_covariance_step(cov_bar, H, R) -> np.ndarray:
    """Updated covariance (6.11) from the predicted one, no measurement needed (P, n, n)."""
    cov_bar = np.asarray(cov_bar, dtype=np.float64)
    K, _ = kf_gain(cov_bar, H, R)
    p, n = cov_bar.shape[:2]
    m = K.shape[2]
    H = as_batch("H", H, p, (m, n))
    R = as_batch("R", R, p, (m, m), psd=True)
    A = np.eye(n) - K @ H
    return symmetrise(A @ cov_bar @ np.swapaxes(A, -1, -2) + K @ R @ np.swapaxes(K, -1, -2))


def kf_update(x_bar, cov_bar, y, H, R) -> tuple[np.ndarray, np.ndarray]:
    """Update (6.10)-(6.12): x_hat = x_bar + K (y - H x_bar) (P, n) and P_hat (P, n, n).

    ``y`` (P, m). Processes not measured at this step are simply not passed (index the
    arrays); their updated values equal the predicted ones.
    """
    x_bar, cov_bar = _state(x_bar, cov_bar)
    p, n = x_bar.shape
    y = np.asarray(y, dtype=np.float64)
    if y.shape == (p,):  # scalar measurements
        y = y[:, None]
    if y.ndim != 2 or y.shape[0] != p:
        raise ValueError(f"y must have shape (P, m) with P = {p}; got {y.shape}")
    m = y.shape[1]
    H = as_batch("H", H, p, (m, n))
    R = as_batch("R", R, p, (m, m), psd=True)
    K, _ = kf_gain(cov_bar, H, R)
    innov = y - np.einsum("pij,pj->pi", H, x_bar)
    x_hat = x_bar + np.einsum("pij,pj->pi", K, innov)
    A = np.eye(n) - K @ H
    cov_hat = symmetrise(A @ cov_bar @ np.swapaxes(A, -1, -2) + K @ R @ np.swapaxes(K, -1, -2))
    return x_hat, cov_hat
