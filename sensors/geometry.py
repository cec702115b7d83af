"""Planar sensing geometry: look angle, line of sight, field of regard, link graph.

All positions are planar ``(..., 2)`` arrays in km, in ONE common frame (the simulator
passes Earth-fixed positions of sensors and of cell centroids); angles are in radians.

Conventions (seed 5.4.2; docs/sensors.md):

- **Look angle** psi(s, o): the angle in [0, pi] between the local vertical s/|s| at the
  sensor and the line of sight o - s; zenith = 0, horizon = pi/2, nadir = pi. (The
  printed (5.21) uses s - o and would give pi straight overhead.) psi(s, s) = 0 by
  definition; a sensor at the origin has no local vertical and gets NaN.
- **Field of regard** (5.22): |o - s| <= max_range and psi(s, o) <= max_half_angle and,
  when occlusion is on, an unblocked line of sight.
- **Line of sight**: the segment a-b must not pass through the *open* occulting disc
  |p| < R. A ray that grazes the disc (tangent) is clear. To keep endpoints that lie on
  the surface (ground sensors at altitude 0, whose |r| carries rounding error) from
  occluding themselves, the disc used is shrunk by the relative tolerance
  ``LOS_RTOL`` on R^2, i.e. its radius is R * sqrt(1 - LOS_RTOL), about 3 mm less for
  the Earth. A sensor on the surface therefore sees everything above its horizon and
  nothing more than ~6.5 arcsec below it. The test is exactly symmetric:
  ``line_of_sight(a, b) == line_of_sight(b, a)`` bit for bit.
- **Links**: i and j are linked iff j is in i's communication region, i is in j's, and
  the line of sight is clear. The link matrix is symmetric with a **True diagonal**: a
  sensor's neighbourhood G_i(t) includes itself (seed 2.38, 5.23; docs/design.md), so
  ``np.flatnonzero(links[i])`` is G_i directly.

The field-of-regard test compares dot products against cos(max_half_angle) and squared
ranges against max_range^2 (no arccos), in a numba-parallel kernel over sensors x points;
``in_field_of_regard_reference`` is the plain-numpy version using the same floating-point
expressions, and the two agree exactly (tested). Points exactly on the range or angle
boundary are classified up to rounding.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from orbits.constants import R_EARTH

__all__ = [
    "LOS_RTOL",
    "PARALLEL_MIN_PAIRS",
    "look_angle",
    "line_of_sight",
    "in_field_of_regard",
    "in_field_of_regard_reference",
    "field_of_regard_csr",
    "cells_in_field_of_regard",
    "link_graph",
    "links_from_reach",
    "FieldOfRegard",
]

LOS_RTOL = 1e-9
"""Relative shrink of the occulting disc's R^2 in the line-of-sight test (see module doc)."""


# ----------------------------------------------------------------------------- helpers


def _points(name: str, value, leading: int | None = None) -> np.ndarray:
    """Float64 array of planar points, checking the last axis (and ndim if given)."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim < 1 or arr.shape[-1] != 2:
        raise ValueError(f"{name} must have shape (..., 2) (x, y) in km, got shape {arr.shape}")
    if leading is not None and arr.ndim != leading + 1:
        raise ValueError(f"{name} must have shape ({'N, ' * leading}2), got shape {arr.shape}")
    return arr


def _per_sensor(name: str, value, n: int) -> np.ndarray:
    """Float64 (n,) array from a scalar or an (n,) array."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        return np.full(n, float(arr))
    if arr.shape != (n,):
        raise ValueError(f"{name} must be a scalar or have shape ({n},), got shape {arr.shape}")
    return np.ascontiguousarray(arr)


def _occ2(occulting_radius, n: int) -> np.ndarray:
    """Per-sensor R^2 (1 - LOS_RTOL) of the occulting disc; 0 disables occlusion."""
    if occulting_radius is None:
        return np.zeros(n)
    r = _per_sensor("occulting_radius", occulting_radius, n)
    if not np.all(np.isfinite(r)) or np.any(r < 0):
        raise ValueError(
            f"occulting_radius must be None or finite and >= 0 km, got {occulting_radius!r}"
        )
    return r * r * (1.0 - LOS_RTOL)


def _cos_half_angle(max_half_angle: np.ndarray) -> np.ndarray:
    """cos(half angle), with -2 for half angles >= pi (every direction allowed).

    -2 rather than cos(pi) = -1 so that rounding in u . d never excludes the nadir, and
    rather than -inf so that -inf * 0 does not give NaN at the sensor's own position.
    """
    c = np.cos(max_half_angle)
    return np.where(max_half_angle >= math.pi, -2.0, c)


def _unit_vertical(sensor_pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Components of s/|s| (NaN for a sensor at the origin)."""
    norm = np.hypot(sensor_pos[:, 0], sensor_pos[:, 1])
    if norm.min(initial=np.inf) > 0 and norm.max(initial=0.0) < np.inf:  # the usual case: no 0/0, no inf/inf
        return sensor_pos[:, 0] / norm, sensor_pos[:, 1] / norm
    with np.errstate(invalid="ignore", divide="ignore"):
        ux = np.where(norm > 0, sensor_pos[:, 0] / norm, np.nan)
        uy = np.where(norm > 0, sensor_pos[:, 1] / norm, np.nan)
    return ux, uy


# ----------------------------------------------------------------------------- look angle / LOS


def look_angle(sensor_pos, target_pos) -> np.ndarray:
    """Angle [rad] in [0, pi] between the local vertical at the sensor and the line of sight.

    ``sensor_pos (..., 2)``, ``target_pos (..., 2)`` [km], broadcast together; returns the
    broadcast shape without the last axis. Computed as atan2(|s x d|, s . d) with
    d = target - sensor (accurate near 0 and pi). Defined as 0 when target == sensor;
    NaN when the sensor is at the origin (no local vertical).
    """
    s = _points("sensor_pos", sensor_pos)
    t = _points("target_pos", target_pos)
    s, t = np.broadcast_arrays(s, t)
    dx = t[..., 0] - s[..., 0]
    dy = t[..., 1] - s[..., 1]
    dot = s[..., 0] * dx + s[..., 1] * dy
    cross = s[..., 0] * dy - s[..., 1] * dx
    psi = np.arctan2(np.abs(cross), dot)
    at_origin = (s[..., 0] == 0) & (s[..., 1] == 0)
    return np.where(at_origin, np.nan, psi)


def _blocked_numpy(ax, ay, bx, by, a2, b2, occ2):
    """Segment a-b meets the disc |p|^2 < occ2 (elementwise; same expressions as the kernel)."""
    dx = bx - ax
    dy = by - ay
    d2 = dx * dx + dy * dy
    ad = ax * dx + ay * dy
    bd = bx * dx + by * dy
    cr = ax * by - ay * bx
    return (a2 < occ2) | (b2 < occ2) | ((ad < 0.0) & (bd > 0.0) & (cr * cr < occ2 * d2))


def line_of_sight(a, b, occulting_radius: float | None = R_EARTH) -> np.ndarray:
    """True iff the segment a-b does not pass through the open occulting disc.

    ``a (..., 2)``, ``b (..., 2)`` [km], broadcast together; returns bool of the broadcast
    shape without the last axis. ``occulting_radius`` [km] (None: always True). Tangent
    rays are clear; the disc is shrunk by ``LOS_RTOL`` (see module doc) so endpoints on
    the surface see upward. Exactly symmetric in (a, b). An endpoint inside the disc is
    blocked.
    """
    a = _points("a", a)
    b = _points("b", b)
    a, b = np.broadcast_arrays(a, b)
    occ2 = float(_occ2(occulting_radius, 1)[0])
    ax, ay, bx, by = a[..., 0], a[..., 1], b[..., 0], b[..., 1]
    blocked = _blocked_numpy(ax, ay, bx, by, ax * ax + ay * ay, bx * bx + by * by, occ2)
    return ~blocked


# ----------------------------------------------------------------------------- field of regard


def _limits(n_s: int, max_range, max_half_angle, occulting_radius,
            names: tuple[str, str] = ("max_range", "max_half_angle")) -> tuple:
    """Validated per-sensor limits (S,) each: (max_range^2, cos(half angle), occulting R^2).

    A range must be >= 0 km (inf: no limit), a half angle >= 0 rad (>= pi: every
    direction); NaN is neither. ``names``: the caller's names of the two limits."""
    rmax = _per_sensor(names[0], max_range, n_s)
    half = _per_sensor(names[1], max_half_angle, n_s)
    for name, v, unit in ((names[0], rmax, "km (inf: no limit)"), (names[1], half, "rad (>= pi: every direction)")):
        if not np.all(v >= 0.0):  # NaN fails too
            bad = v[~(v >= 0.0)][0]
            raise ValueError(f"{name} must be >= 0 {unit}; got {float(bad)!r}")
    return rmax * rmax, _cos_half_angle(half), _occ2(occulting_radius, n_s)


def _sensor_layout(s: np.ndarray) -> tuple:
    """(sx, sy, |s|^2, ux, uy) of sensor positions s (S, 2), contiguous float64 (S,) each."""
    sx = np.ascontiguousarray(s[:, 0])
    sy = np.ascontiguousarray(s[:, 1])
    ux, uy = _unit_vertical(s)
    return sx, sy, sx * sx + sy * sy, ux, uy


def _point_layout(p: np.ndarray) -> tuple:
    """(px, py, |p|^2) of points p (C, 2), contiguous float64 (C,) each."""
    px = np.ascontiguousarray(p[:, 0])
    py = np.ascontiguousarray(p[:, 1])
    return px, py, px * px + py * py


def _prepare(sensor_pos, points, max_range, max_half_angle, occulting_radius,
             names: tuple[str, str] = ("max_range", "max_half_angle")):
    """Validate and lay out the inputs of the field-of-regard kernels (SoA, float64)."""
    s = _points("sensor_pos", sensor_pos, leading=1)
    p = _points("points", points, leading=1)
    return (_sensor_layout(s) + _limits(s.shape[0], max_range, max_half_angle, occulting_radius, names)
            + _point_layout(p))


@numba.njit(cache=True)
def _for_row(i, sx, sy, s2, ux, uy, rmax2, cosh, occ2, px, py, p2, out):
    """Row i of the field-of-regard mask into out[i]; returns its count."""
    six = sx[i]
    siy = sy[i]
    si2 = s2[i]
    uix = ux[i]
    uiy = uy[i]
    r2 = rmax2[i]
    ci = cosh[i]
    o2 = occ2[i]
    row = out[i]
    cnt = 0
    for c in range(px.size):
        cx = px[c]
        cy = py[c]
        dx = cx - six
        dy = cy - siy
        d2 = dx * dx + dy * dy
        ud = uix * dx + uiy * dy
        ad = six * dx + siy * dy
        bd = cx * dx + cy * dy
        cr = six * cy - siy * cx
        blocked = (si2 < o2) | (p2[c] < o2) | ((ad < 0.0) & (bd > 0.0) & (cr * cr < o2 * d2))
        v = (d2 <= r2) & (ud >= ci * np.sqrt(d2)) & (not blocked)
        row[c] = v
        cnt += v
    return cnt


@numba.njit(parallel=True, cache=True)
def _for_mask_parallel(sx, sy, s2, ux, uy, rmax2, cosh, occ2, px, py, p2, out, counts):
    """out[i, c] = point c in sensor i's field of regard; counts[i] = row sum (threads over i)."""
    for i in numba.prange(sx.size):
        counts[i] = _for_row(i, sx, sy, s2, ux, uy, rmax2, cosh, occ2, px, py, p2, out)


@numba.njit(cache=True)
def _for_mask_serial(sx, sy, s2, ux, uy, rmax2, cosh, occ2, px, py, p2, out, counts):
    """Single-threaded :func:`_for_mask_parallel` (no thread start-up for small problems)."""
    for i in range(sx.size):
        counts[i] = _for_row(i, sx, sy, s2, ux, uy, rmax2, cosh, occ2, px, py, p2, out)


@numba.njit(cache=True)
def _csr_row(i, mask, indptr, indices):
    k = indptr[i]
    row = mask[i]
    for c in range(row.size):
        if row[c]:
            indices[k] = c
            k += 1


@numba.njit(parallel=True, cache=True)
def _mask_to_csr_parallel(mask, indptr, indices):
    """Fill CSR column indices from a boolean mask and its row pointer (threads over rows)."""
    for i in numba.prange(mask.shape[0]):
        _csr_row(i, mask, indptr, indices)


@numba.njit(cache=True)
def _mask_to_csr_serial(mask, indptr, indices):
    for i in range(mask.shape[0]):
        _csr_row(i, mask, indptr, indices)


PARALLEL_MIN_PAIRS = 100_000
"""Sensor-point pairs from which the kernels run multi-threaded (results are identical)."""


def _for_mask(args, parallel: bool | None = None):
    """Run the mask kernel on prepared args; returns (mask (S, C), counts (S,))."""
    n_s, n_c = args[0].size, args[8].size
    out = np.empty((n_s, n_c), dtype=np.bool_)
    counts = np.empty(n_s, dtype=np.int64)
    if parallel is None:
        parallel = n_s * n_c >= PARALLEL_MIN_PAIRS
    (_for_mask_parallel if parallel else _for_mask_serial)(*args, out, counts)
    return out, counts


def in_field_of_regard(sensor_pos, points, max_range, max_half_angle,
                       occulting_radius: float | np.ndarray | None = R_EARTH) -> np.ndarray:
    """Which points lie in each sensor's field of regard (5.22): bool ``(S, C)``.

    ``sensor_pos (S, 2)`` and ``points (C, 2)`` [km, common frame]; ``max_range`` Upsilon
    [km] and ``max_half_angle`` Psi [rad], each a scalar or ``(S,)`` (Psi >= pi allows
    every direction); ``occulting_radius`` [km]: scalar, ``(S,)`` (0 = no occlusion for
    that sensor) or None (no occlusion). A point is in iff range <= Upsilon, look angle <=
    Psi and (occlusion on) the line of sight is clear. NaN positions give False.
    Numba-parallel over sensors; equals ``in_field_of_regard_reference`` exactly.
    """
    args = _prepare(sensor_pos, points, max_range, max_half_angle, occulting_radius)
    return _for_mask(args)[0]


class FieldOfRegard:
    """:func:`in_field_of_regard` for S sensors whose limits do not change, validated once
    (the simulator's per-step test): ``FieldOfRegard(n_sensors, max_range, max_half_angle,
    occulting_radius, points=None)``, then ``fov(sensor_pos)`` (S, C) bool each step.

    ``points`` (C, 2) [km], when given, are fixed (cell centroids in the Earth-fixed frame)
    and laid out once; ``fov(sensor_pos, points)`` tests other points (e.g. the sensors
    themselves, for links). The same kernel and expressions as :func:`in_field_of_regard`,
    so the masks are equal bit for bit.
    """

    def __init__(self, n_sensors: int, max_range, max_half_angle,
                 occulting_radius: float | np.ndarray | None = R_EARTH, points=None):
        self.n_sensors = int(n_sensors)
        self._limits = _limits(self.n_sensors, max_range, max_half_angle, occulting_radius)
        self._points = None if points is None else _point_layout(_points("points", points, leading=1))

    def __call__(self, sensor_pos, points=None) -> np.ndarray:
        s = _points("sensor_pos", sensor_pos, leading=1)
        if s.shape[0] != self.n_sensors:
            raise ValueError(f"sensor_pos must have shape ({self.n_sensors}, 2), got shape {s.shape}")
        if points is None:
            if self._points is None:
                raise ValueError("points are required: this FieldOfRegard was built without fixed points")
            layout = self._points
        else:
            layout = _point_layout(_points("points", points, leading=1))
        return _for_mask(_sensor_layout(s) + self._limits + layout)[0]


def in_field_of_regard_reference(sensor_pos, points, max_range, max_half_angle,
                                 occulting_radius: float | np.ndarray | None = R_EARTH
                                 ) -> np.ndarray:
    """Plain-numpy (S, C) broadcast version of :func:`in_field_of_regard` (same results)."""
    sx, sy, s2, ux, uy, rmax2, cosh, occ2, px, py, p2 = _prepare(
        sensor_pos, points, max_range, max_half_angle, occulting_radius)
    col = (slice(None), None)
    sx, sy, s2, ux, uy, rmax2, cosh, occ2 = (v[col] for v in (sx, sy, s2, ux, uy, rmax2, cosh, occ2))
    dx = px - sx
    dy = py - sy
    d2 = dx * dx + dy * dy
    ud = ux * dx + uy * dy
    with np.errstate(invalid="ignore"):
        visible = (d2 <= rmax2) & (ud >= cosh * np.sqrt(d2))
    blocked = _blocked_numpy(sx, sy, px, py, s2, p2, occ2)
    return visible & ~blocked


def field_of_regard_csr(sensor_pos, points, max_range, max_half_angle,
                        occulting_radius: float | np.ndarray | None = R_EARTH
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Field-of-regard index sets in CSR form: ``(indptr (S+1,), indices (nnz,))``, int64.

    Sensor i's points are ``indices[indptr[i]:indptr[i+1]]``, increasing. Arguments as in
    :func:`in_field_of_regard`.
    """
    args = _prepare(sensor_pos, points, max_range, max_half_angle, occulting_radius)
    parallel = args[0].size * args[8].size >= PARALLEL_MIN_PAIRS
    mask, counts = _for_mask(args, parallel)
    indptr = np.zeros(counts.size + 1, dtype=np.int64)
    np.cumsum(counts, out=indptr[1:])
    indices = np.empty(indptr[-1], dtype=np.int64)
    (_mask_to_csr_parallel if parallel else _mask_to_csr_serial)(mask, indptr, indices)
    return indptr, indices


def cells_in_field_of_regard(sensor_pos, points, max_range, max_half_angle,
                             occulting_radius: float | np.ndarray | None = R_EARTH
                             ) -> list[np.ndarray]:
    """Per-sensor int64 arrays of the point (cell) indices in each field of regard.

    A list of S increasing index arrays (views into one CSR ``indices`` buffer); arguments
    as in :func:`in_field_of_regard`.
    """
    indptr, indices = field_of_regard_csr(sensor_pos, points, max_range, max_half_angle,
                                          occulting_radius)
    return [indices[indptr[i]:indptr[i + 1]] for i in range(indptr.size - 1)]


# ----------------------------------------------------------------------------- links


def link_graph(sensor_pos, comm_range, comm_half_angle,
               occulting_radius: float | None = R_EARTH) -> np.ndarray:
    """Communication links between sensors: bool ``(S, S)``, symmetric, diagonal True.

    ``sensor_pos (S, 2)`` [km]; ``comm_range`` [km] and ``comm_half_angle`` [rad], scalar
    or ``(S,)``, define each sensor's communication region like a field of regard.
    links[i, j] iff j is in i's region, i is in j's region and the segment i-j clears the
    occulting disc (``occulting_radius`` [km], None: no occlusion). The diagonal is True
    so that row i is the neighbourhood G_i(t) including sensor i itself.
    """
    if occulting_radius is not None and np.ndim(occulting_radius) != 0:
        raise ValueError(
            f"occulting_radius must be a scalar or None for link_graph, got {occulting_radius!r}"
        )
    args = _prepare(sensor_pos, sensor_pos, comm_range, comm_half_angle, occulting_radius,
                    names=("comm_range", "comm_half_angle"))
    return links_from_reach(_for_mask(args)[0])


def links_from_reach(reach: np.ndarray) -> np.ndarray:
    """The link graph (S, S) bool from communication reach (S, S) (reach[i, j]: j is in i's
    region with a clear line of sight): i-j linked iff each reaches the other; diagonal True."""
    links = reach & reach.T
    np.fill_diagonal(links, True)
    return links
