"""Filter consistency statistics (Bar-Shalom, Li & Kirubarajan, "Estimation with
Applications to Tracking and Navigation", Wiley 2001, ch. 5.4).

NEES e^T P^-1 e of the estimation error e = x_est - x_true (n degrees of freedom) and
NIS nu^T S^-1 nu of the innovation; for a consistent filter both are chi-square with
n (resp. the measurement dimension) degrees of freedom, and the average of N independent
runs' values at one step is chi2(N n) / N: :func:`average_interval` gives its two-sided
interval (the "N-run average" test of section 5.4.2).
"""

from __future__ import annotations

import numpy as np
from scipy.stats import chi2

__all__ = ["average_interval", "nees", "nis", "track_errors", "CUSTODY_D2"]

#: chi-square(2) quantile of a 3-sigma (99.73 %) position ellipse: custody
CUSTODY_D2 = float(chi2.ppf(0.9973, 2))


def nees(x_est, P, x_true) -> np.ndarray:
    """Normalised estimation error squared (...,): x_est, x_true (..., n), P (..., n, n)."""
    e = np.asarray(x_est, dtype=np.float64) - np.asarray(x_true, dtype=np.float64)
    P = np.asarray(P, dtype=np.float64)
    if P.shape != e.shape + e.shape[-1:]:
        raise ValueError(f"P must have shape {e.shape + e.shape[-1:]} for states of shape {e.shape}; got {P.shape}")
    return np.einsum("...i,...i->...", e, np.linalg.solve(P, e[..., None])[..., 0])


def nis(innov, S, bearing_only=None) -> np.ndarray:
    """Normalised innovation squared (...,): innov (..., m), S (..., m, m).

    ``bearing_only`` (...,) bool: on those rows only the last component (the bearing of
    a [range, bearing] innovation) counts, nu_b^2 / S_bb (one degree of freedom). The
    masked S and innovation of ``ssa.track.ukf`` give the same value without a mask.
    """
    nu = np.asarray(innov, dtype=np.float64)
    S = np.asarray(S, dtype=np.float64)
    if S.shape != nu.shape + nu.shape[-1:]:
        raise ValueError(f"S must have shape {nu.shape + nu.shape[-1:]} for innovations of shape {nu.shape}; got {S.shape}")
    if bearing_only is None:
        return np.einsum("...i,...i->...", nu, np.linalg.solve(S, nu[..., None])[..., 0])
    mask = np.broadcast_to(np.asarray(bearing_only, dtype=bool), nu.shape[:-1])
    one = nu[..., -1] ** 2 / S[..., -1, -1]
    safe_nu = np.where(mask[..., None], 0.0, nu)
    eye = np.eye(nu.shape[-1])
    safe_S = np.where(mask[..., None, None], eye, S)
    full = np.einsum("...i,...i->...", safe_nu, np.linalg.solve(safe_S, safe_nu[..., None])[..., 0])
    return np.where(mask, one, full)


def average_interval(dof, n_runs, confidence=0.95) -> tuple[float, float]:
    """Two-sided ``confidence`` interval (lo, hi) of the average of ``n_runs`` independent
    chi2(dof) values: chi2.ppf([(1 - c) / 2, (1 + c) / 2], n_runs dof) / n_runs.

    E.g. dof 4, 100 runs, 95 %: (3.46, 4.57); dof 2: (1.63, 2.41).
    """
    if not (0.0 < confidence < 1.0):
        raise ValueError(f"confidence must be in (0, 1); got {confidence!r}")
    if dof <= 0 or n_runs <= 0:
        raise ValueError(f"dof and n_runs must be positive; got dof={dof!r}, n_runs={n_runs!r}")
    tail = 0.5 * (1.0 - confidence)
    lo, hi = chi2.ppf([tail, 1.0 - tail], n_runs * dof) / n_runs
    return float(lo), float(hi)


def track_errors(x: np.ndarray, P: np.ndarray, labelled: np.ndarray, object_index: np.ndarray,
                 object_r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Squared position errors (T,) [km^2] of tracks x (T, 4), P (T, 4, 4) (NaN where not
    ``labelled`` (T,) bool) against their objects' inertial positions ``object_r`` (No, 2)
    [km], ``object_index`` (L,) the object row of each labelled track; and custody (No,)
    bool: some labelled track has its object inside its 3-sigma position ellipse
    (Mahalanobis d^2 <= :data:`CUSTODY_D2`)."""
    sq = np.full(len(x), np.nan)
    custody = np.zeros(len(object_r), dtype=bool)
    idx = np.flatnonzero(labelled)
    if len(idx):
        e = x[idx, :2] - object_r[object_index]
        sq[idx] = np.einsum("ij,ij->i", e, e)
        d2 = np.einsum("ij,ij->i", e, np.linalg.solve(P[idx][:, :2, :2], e[:, :, None])[:, :, 0])
        custody[object_index[d2 <= CUSTODY_D2]] = True
    return sq, custody
