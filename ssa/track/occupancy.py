"""What a confirmed track tells its sensor's detection map (docs/tracking.md, "Tracks and
the map"): pure kernels, arrays in, arrays out.

A confirmed track started from measurements of a real object (range-bearing
measurements come only from objects, never from empty space), so the probability that
its predicted cell is empty is at most the probability that the object lies outside the
cell. :func:`outside_cell_bound` bounds that from the track's estimate and the largest
eigenvalue of its position covariance; :func:`bound_empty` applies such a bound to a log
belief. A lost track's object is somewhere near its last estimate: :func:`search_region`
gives the cells to search again.
"""

from __future__ import annotations

import numpy as np

from orbits.earth import inertial_to_fixed
from ssa.track.ukf import UKFParams, ukf_predict
from ssa.track.values import miss_bounds

__all__ = ["inner_distance", "outside_cell_bound", "bound_empty", "search_region"]


def inner_distance(r: np.ndarray, theta: np.ndarray, r_inner: np.ndarray, r_outer: np.ndarray,
                   theta_start: np.ndarray, theta_end: np.ndarray, n_sectors: int) -> np.ndarray:
    """A lower bound (T,) [km] on the distance from points at polar (r [km], theta [rad],
    Earth-fixed) to the boundary of the annular-sector cell that holds each (its r_inner,
    r_outer [km], theta_start, theta_end [rad]): the disc of that radius around the point
    lies inside the cell. The radial sides are exact; a sector side counts as the whole
    ray from the origin (r sin of the angle to it, r beyond a right angle), never farther
    than the side itself. One sector (``n_sectors == 1``) has no sector sides. 0 for a
    point outside its cell."""
    d = np.minimum(r - r_inner, r_outer - r)
    if n_sectors > 1:
        two_pi = 2.0 * np.pi
        a_start = np.mod(theta - theta_start, two_pi)
        a_end = np.mod(theta_end - theta, two_pi)
        side = r * np.sin(np.minimum(np.minimum(a_start, a_end), 0.5 * np.pi))
        d = np.minimum(d, side)
    return np.maximum(d, 0.0)


def outside_cell_bound(distance_km: np.ndarray, P: np.ndarray) -> np.ndarray:
    """Upper bound (T,) on P(||e|| > d), e ~ N(0, P[:, :2, :2]) [km^2], d = ``distance_km``
    (T,): exp(-d^2 / (2 l)), l the largest eigenvalue of the position block (exact for a
    circular covariance; an elongated one is inside the circle of its widest axis;
    :func:`ssa.track.values.miss_bounds`). With d from :func:`inner_distance` it bounds the
    probability that the object is outside the track's cell."""
    with np.errstate(under="ignore"):
        return miss_bounds(P, np.asarray(distance_km, dtype=np.float64))[1]


def bound_empty(logp: np.ndarray, cap: np.ndarray) -> np.ndarray:
    """Log beliefs (R, K) with P(state 0, empty) <= cap (R,) in (0, 1]: where a row's P(empty)
    is above its cap it becomes the cap, and the other states share 1 - cap in the ratios
    they had (equally if they had no mass). Rows at or under their cap are returned as
    they are; the result is normalised."""
    logp = np.asarray(logp, dtype=np.float64)
    out = logp.copy()
    cap = np.clip(np.asarray(cap, dtype=np.float64), 1e-300, 1.0)
    log_cap = np.log(cap)
    over = logp[:, 0] > log_cap
    if not over.any():
        return out
    rows = logp[over]
    rest = rows[:, 1:]
    with np.errstate(divide="ignore", under="ignore", invalid="ignore"):
        m = rest.max(axis=1, keepdims=True)
        has = np.isfinite(m[:, 0])
        shifted = np.where(has[:, None], rest - np.where(has, m[:, 0], 0.0)[:, None], 0.0)
        log_share = shifted - np.log(np.exp(shifted).sum(axis=1, keepdims=True))  # ratios of the non-empty states
        log_rest = np.log1p(-cap[over])  # the mass they share, 1 - cap
    new = np.empty_like(rows)
    new[:, 0] = log_cap[over]
    new[:, 1:] = log_rest[:, None] + log_share
    out[over] = new
    return out


def search_region(x: np.ndarray, P: np.ndarray, sensor: np.ndarray, grid, n_cells: int, theta: float,
                  dt_s: float, ukf: UKFParams) -> np.ndarray:
    """Flat rows (sensor * n_cells + cell), unique, of the cells where the objects of lost
    tracks x (L, 4), P (L, 4, 4) (inertial [km, km/s]) of sensors ``sensor`` (L,) may be
    ``dt_s`` [s] later, at Earth angle ``theta`` [rad]: the cells of the predicted position
    and of the four points 2 sigma out along the principal axes of its covariance."""
    x, P = ukf_predict(x, P, dt_s, ukf)
    lam, vec = np.linalg.eigh(P[:, :2, :2])  # (L, 2), (L, 2, 2) columns = axes
    arms = 2.0 * vec * np.sqrt(np.maximum(lam, 0.0))[:, None, :]  # (L, 2, 2)
    pts = np.concatenate([x[:, None, :2], x[:, None, :2] + np.swapaxes(arms, 1, 2),
                          x[:, None, :2] - np.swapaxes(arms, 1, 2)], axis=1)  # (L, 5, 2)
    cells = grid.cell_of(inertial_to_fixed(pts.reshape(-1, 2), theta)).reshape(-1, 5)
    rows = np.asarray(sensor)[:, None] * n_cells + cells
    return np.unique(rows[cells >= 0])
