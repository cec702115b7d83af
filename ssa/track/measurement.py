"""Range-bearing measurements of objects in the orbital plane.

z = [range, bearing]: range = |r_obj - r_sensor| [km], bearing = atan2(dy, dx) of
r_obj - r_sensor [rad], measured from the inertial x axis and wrapped to (-pi, pi].
Frame: planar Earth-centred inertial (as ``orbits``). An angles-only sensor has
sigma_range = inf: its range is not measured (NaN in a sampled z) and filters use the
bearing row alone (one degree of freedom).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["OPTICAL", "RADAR", "NoiseModel", "bearing_only", "range_bearing", "measurement_positions", "sample_measurements",
           "wrap_angle"]


class NoiseModel(NamedTuple):
    """Standard deviations of the white Gaussian measurement noise."""

    sigma_range_km: float
    """Range noise [km]; inf for an angles-only sensor."""
    sigma_bearing_rad: float
    """Bearing noise [rad]."""


RADAR = NoiseModel(sigma_range_km=0.05, sigma_bearing_rad=5e-4)
"""A radar-like ground sensor: 50 m in range, 0.5 mrad in bearing."""

OPTICAL = NoiseModel(sigma_range_km=np.inf, sigma_bearing_rad=2e-5)
"""An optical-like space sensor: angles only (infinite range sigma), 20 microrad in bearing."""


def wrap_angle(a):
    """Angles [rad] wrapped to (-pi, pi] (any shape; a float for a scalar)."""
    a = np.asarray(a, dtype=np.float64)
    w = np.pi - np.mod(np.pi - a, 2.0 * np.pi)
    return w[()] if w.ndim == 0 else w


def range_bearing(x, sensor_r) -> np.ndarray:
    """z = [range km, bearing rad] (..., 2) of objects seen from sensors.

    ``x``: object states (..., 4) [x, y, vx, vy] or positions (..., 2) [km];
    ``sensor_r``: sensor positions (..., 2) [km], broadcast against x's positions.
    """
    x = np.asarray(x, dtype=np.float64)
    if x.shape[-1] not in (2, 4):
        raise ValueError(f"x must have shape (..., 4) (states) or (..., 2) (positions); got {x.shape}")
    d = x[..., :2] - np.asarray(sensor_r, dtype=np.float64)
    return np.stack([np.hypot(d[..., 0], d[..., 1]), np.arctan2(d[..., 1], d[..., 0])], axis=-1)


def bearing_only(sigma_range) -> np.ndarray:
    """Boolean mask of angles-only rows: sigma_range = +inf."""
    return np.isposinf(np.asarray(sigma_range, dtype=np.float64))


def _check_sigma(name, s, m, allow_inf):
    s = np.broadcast_to(np.asarray(s, dtype=np.float64), (m,))
    ok = (s > 0.0) & (np.isfinite(s) | (allow_inf & np.isposinf(s)))
    if not ok.all():
        i = int(np.flatnonzero(~ok)[0])
        what = "positive (inf for angles only)" if allow_inf else "positive and finite"
        raise ValueError(f"{name}[{i}] = {s[i]!r}: expected {what}")
    return s


def sample_measurements(obj_r, sensor_r, sigma_range, sigma_bearing, rng) -> np.ndarray:
    """Noisy z (M, 2) of M objects at obj_r (M, 2) [km] from sensors at sensor_r (M, 2) [km].

    sigma_range (M,) or scalar [km] (inf: angles only, range NaN in z), sigma_bearing
    (M,) or scalar [rad]; ``rng`` a numpy Generator. Bearings are wrapped to (-pi, pi].
    """
    obj_r = np.asarray(obj_r, dtype=np.float64)
    if obj_r.ndim != 2 or obj_r.shape[1] != 2:
        raise ValueError(f"obj_r must have shape (M, 2); got {obj_r.shape}")
    m = obj_r.shape[0]
    sr = _check_sigma("sigma_range", sigma_range, m, True)
    sb = _check_sigma("sigma_bearing", sigma_bearing, m, False)
    z = range_bearing(obj_r, sensor_r)
    noise = rng.standard_normal((m, 2))
    inf = np.isposinf(sr)
    z[:, 0] = np.where(inf, np.nan, z[:, 0] + noise[:, 0] * np.where(inf, 0.0, sr))
    z[:, 1] = wrap_angle(z[:, 1] + noise[:, 1] * sb)
    return z


def measurement_positions(z: np.ndarray, sensor_r: np.ndarray, centroid: np.ndarray, sigma_range: np.ndarray,
                          sigma_bearing: np.ndarray, cell_depth: np.ndarray, cell_arc: np.ndarray):
    """Inertial positions (M, 2) [km] of measurements z (M, 2) taken from ``sensor_r`` (M, 2)
    in looked cells of inertial centroids ``centroid`` (M, 2), radial depths ``cell_depth``
    and outer arcs ``cell_arc`` (M,) [km], and their spreads (M,) [km]: 3 sigma of range
    and bearing. An angles-only one (``sigma_range`` inf) is placed where its bearing ray
    passes closest to the centroid (the ray crosses that cell: the object was seen in it),
    its spread the cell's depth plus its arc."""
    u = np.stack([np.cos(z[:, 1]), np.sin(z[:, 1])], axis=1)
    d = np.maximum(np.einsum("ij,ij->i", centroid - sensor_r, u), 1.0)
    angles = ~np.isfinite(sigma_range)
    rng_ = np.where(angles, d, z[:, 0])
    spread = np.where(angles, cell_depth + cell_arc, 3.0 * np.where(angles, 0.0, sigma_range) + 3.0 * sigma_bearing * rng_)
    return sensor_r + rng_[:, None] * u, spread
