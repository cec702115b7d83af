"""The scene geometry of the Foxglove export (:mod:`ssa.viz.foxglove`), pure: arrays in,
arrays out. Lengths in km, angles in rad, planar (the run's plane is z = 0)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["quaternion_z", "circle_points", "cell_triangles", "grid_segments", "ellipse_axes"]


def quaternion_z(angle) -> np.ndarray:
    """Unit quaternion (x, y, z, w) of a rotation by ``angle`` [rad] about +z; (..., 4)."""
    a = 0.5 * np.asarray(angle, dtype=float)
    z = np.zeros_like(a)
    return np.stack([z, z, np.sin(a), np.cos(a)], axis=-1)


def circle_points(radius: float, n: int = 256) -> np.ndarray:
    """(n, 2) points on a circle of ``radius`` [km] (for a closed LINE_LOOP)."""
    t = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    return radius * np.stack([np.cos(t), np.sin(t)], axis=-1)


def _sweep(theta_start, theta_end):
    w = np.mod(np.asarray(theta_end) - np.asarray(theta_start), 2.0 * math.pi)
    return np.where(w <= 0.0, 2.0 * math.pi, w)


def _n_arc(sweep: np.ndarray, max_step_rad: float) -> int:
    if not max_step_rad > 0.0:
        raise ValueError(f"max_step_rad: {max_step_rad!r}; expected > 0")
    return max(1, int(math.ceil(float(np.max(sweep, initial=0.0)) / max_step_rad - 1e-9)))


def _arcs(r_inner, r_outer, theta_start, theta_end, max_step_rad: float):
    """(r_inner (C,), r_outer (C,), unit vectors (C, n + 1, 2) along each cell's arc, n): every
    arc split into n = ceil(widest sweep / max_step_rad) equal chords."""
    ri, ro = np.asarray(r_inner, dtype=float).reshape(-1), np.asarray(r_outer, dtype=float).reshape(-1)
    t0 = np.asarray(theta_start, dtype=float).reshape(-1)
    w = _sweep(t0, np.asarray(theta_end, dtype=float).reshape(-1))
    n = _n_arc(w, max_step_rad)
    ang = t0[:, None] + w[:, None] * (np.arange(n + 1) / n)[None, :]  # (C, n + 1)
    return ri, ro, np.stack([np.cos(ang), np.sin(ang)], axis=-1), n


def cell_triangles(r_inner, r_outer, theta_start, theta_end, max_step_rad: float = math.radians(5.0)) -> np.ndarray:
    """Triangles (M, 3, 2) [km] filling the annular sectors of the given cells (fixed frame).

    Every arc is split into n = ceil(widest sweep / max_step_rad) equal chords and each
    piece of the sector into two triangles, so M = 2 n C. The triangles tile the
    polygon with those chords exactly: its area is (r_out^2 - r_in^2) n sin(w / n) / 2.
    """
    ri, ro, u, n = _arcs(r_inner, r_outer, theta_start, theta_end, max_step_rad)
    inner, outer = ri[:, None, None] * u, ro[:, None, None] * u
    a, b = inner[:, :-1], inner[:, 1:]
    c, d = outer[:, :-1], outer[:, 1:]
    tris = np.stack([np.stack([a, b, d], axis=-2), np.stack([a, d, c], axis=-2)], axis=2)  # (C, n, 2, 3, 2)
    return tris.reshape(-1, 3, 2)


def grid_segments(r_inner, r_outer, theta_start, theta_end, max_step_rad: float = math.radians(3.0)) -> np.ndarray:
    """Line segments (M, 2, 2) [km] outlining every cell once (shared edges deduplicated)."""
    ri, ro, u, n = _arcs(r_inner, r_outer, theta_start, theta_end, max_step_rad)
    segs = []
    for r in (ri, ro):  # arcs
        p = r[:, None, None] * u
        segs.append(np.stack([p[:, :-1], p[:, 1:]], axis=-2).reshape(-1, 2, 2))
    for k in (0, n):  # radial edges at the start and end of each cell
        segs.append(np.stack([ri[:, None] * u[:, k], ro[:, None] * u[:, k]], axis=-2))
    s = np.concatenate(segs)
    s = s[np.hypot(*(s[:, 1] - s[:, 0]).T) > 0]  # a zero inner radius gives empty segments
    # canonical order of the two ends, then drop duplicates (edges shared by neighbours)
    first_is_min = (s[:, 0, 0] < s[:, 1, 0]) | ((s[:, 0, 0] == s[:, 1, 0]) & (s[:, 0, 1] <= s[:, 1, 1]))
    s = np.where(first_is_min[:, None, None], s, s[:, ::-1])
    key = np.round(s.reshape(-1, 4), 3)
    _, keep = np.unique(key, axis=0, return_index=True)
    return s[np.sort(keep)]


def ellipse_axes(P, k: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
    """The k-sigma ellipses of 2x2 covariances P (T, 2, 2) [km^2] as (full axis lengths
    (T, 2) [km], major first; angle of the major axis from x (T,) [rad]): what a sphere
    primitive scaled to (major, minor, minor) and turned by the angle about z draws."""
    P = np.asarray(P, dtype=float).reshape(-1, 2, 2)
    a, d = P[:, 0, 0], P[:, 1, 1]
    b = 0.5 * (P[:, 0, 1] + P[:, 1, 0])
    half = np.hypot(0.5 * (a - d), b)
    l1 = 0.5 * (a + d) + half
    l2 = np.maximum(0.5 * (a + d) - half, 0.0)
    angle = 0.5 * np.arctan2(2.0 * b, a - d)
    return 2.0 * k * np.sqrt(np.column_stack([l1, l2])), angle
