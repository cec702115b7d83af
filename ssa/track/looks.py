"""Looks and what they see: visibility of points, objects inside looked cells, the Renyi
gain of one range-bearing measurement (docs/tracking.md).

A *look* is one sensor pointed at one cell at one step: a search look (the ternary
observation of the cell) or a track look (at a track's predicted cell). Either measures
every object inside the looked cell that the sensor sees (range, half angle, clear line
of sight to the object itself). Shapes: L looks, No objects, M measurements.
"""

from __future__ import annotations

import math

import numpy as np

from sensors.geometry import look_angle

__all__ = ["innovation_renyi_gain", "objects_in_looks", "visible"]


def visible(sensor_r, target_r, max_range, max_half_angle, occulting_radius) -> np.ndarray:
    """(M,) bool: target m is within ``max_range`` [km] and ``max_half_angle`` [rad] of the
    local vertical at sensor m and the segment between them misses the disc of
    ``occulting_radius`` [km] (0: no occlusion). Elementwise over (M, 2) positions and
    (M,) limits, any common frame; the rule of ``sensors.geometry.in_field_of_regard``."""
    s = np.asarray(sensor_r, dtype=np.float64).reshape(-1, 2)
    t = np.asarray(target_r, dtype=np.float64).reshape(-1, 2)
    d = t - s
    rng2 = np.einsum("ij,ij->i", d, d)
    ok = rng2 <= np.asarray(max_range, dtype=np.float64) ** 2
    ok &= look_angle(s, t) <= np.asarray(max_half_angle, dtype=np.float64)
    occ2 = np.asarray(occulting_radius, dtype=np.float64) ** 2
    a2 = np.einsum("ij,ij->i", s, s)
    b2 = np.einsum("ij,ij->i", t, t)
    ad = np.einsum("ij,ij->i", s, d)
    bd = np.einsum("ij,ij->i", t, d)
    cr = s[:, 0] * t[:, 1] - s[:, 1] * t[:, 0]
    blocked = (a2 < occ2) | (b2 < occ2) | ((ad < 0.0) & (bd > 0.0) & (cr * cr < occ2 * rng2))
    return ok & ~(blocked & (occ2 > 0))


def objects_in_looks(look_cell: np.ndarray, obj_cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every (look, object) pair with the object inside the looked cell.

    ``look_cell`` (L,) int, ``obj_cells`` (No,) int (-1 outside the domain: never looked
    at). Returns (look index (M,), object index (M,)), looks in order, objects of one
    look in index order.
    """
    look_cell = np.asarray(look_cell, dtype=np.int64)
    order = np.argsort(obj_cells, kind="stable")
    sorted_cells = obj_cells[order]
    lo = np.searchsorted(sorted_cells, look_cell, side="left")
    hi = np.searchsorted(sorted_cells, look_cell, side="right")
    hi = np.where(look_cell < 0, lo, hi)
    counts = hi - lo
    look_idx = np.repeat(np.arange(len(look_cell)), counts)
    start = np.repeat(lo - np.concatenate([[0], np.cumsum(counts)[:-1]]), counts)
    obj_idx = order[start + np.arange(counts.sum())] if counts.sum() else np.empty(0, np.int64)
    return look_idx, obj_idx


def innovation_renyi_gain(S: np.ndarray, sigma_range: np.ndarray, sigma_bearing: np.ndarray,
                          alpha: float = 0.5, base: float = 2.0) -> np.ndarray:
    """Expected Renyi gain (seed 6.5.4) of one range-bearing measurement, from its
    innovation covariance ``S`` (T, 2, 2) (range km, bearing rad) and noise sigmas (T,).

    For a Gaussian update the gain depends on the eigenvalues lambda of
    A = R^-1 H P H^T = R^-1 S - I (``ssa.core.information.gaussian_renyi_gain``): per
    eigenvalue 1 / (2 (1 - alpha)) ln((alpha lambda + 1) / (lambda + 1)^alpha)
    + (1 - 1 / (alpha lambda + 1)) / 2 nats. R is diagonal, so A's eigenvalues are those of
    the symmetric R^-1/2 S R^-1/2 - I, in closed form for 2 x 2. An angles-only row
    (inf range sigma) keeps the bearing eigenvalue only.
    """
    S = np.asarray(S, dtype=np.float64)
    sr = np.asarray(sigma_range, dtype=np.float64)
    sb = np.asarray(sigma_bearing, dtype=np.float64)
    angles = ~np.isfinite(sr)
    srf = np.where(angles, 1.0, sr)
    a = S[:, 0, 0] / srf**2 - 1.0
    b = S[:, 0, 1] / (srf * sb)
    d = S[:, 1, 1] / sb**2 - 1.0
    half_tr = 0.5 * (a + d)
    disc = np.sqrt(np.maximum(0.25 * (a - d) ** 2 + b * b, 0.0))
    lam1 = np.maximum(half_tr + disc, 0.0)
    lam2 = np.maximum(half_tr - disc, 0.0)
    lam1 = np.where(angles, np.maximum(d, 0.0), lam1)
    lam2 = np.where(angles, 0.0, lam2)

    def term(lam):
        return (np.log1p(alpha * lam) - alpha * np.log1p(lam)) / (2.0 * (1.0 - alpha)) \
            + 0.5 * (1.0 - 1.0 / (alpha * lam + 1.0))

    return (term(lam1) + term(lam2)) / math.log(base)
