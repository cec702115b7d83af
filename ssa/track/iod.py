"""Initial orbit states from one measurement: a circular-orbit guess with a wide covariance.

Position: the sensor position plus range along the bearing, r = s + rho [cos b, sin b]
(rho from z, or from ``range_guess`` for angles-only rows, e.g. the range of the searched
cell's centroid along the bearing). Velocity: the prograde circular velocity at |r|,
v = sqrt(mu / |r|) [-sin theta, cos theta], theta the polar angle of r.
Covariance: position from the measurement noise linearised through the polar ->
Cartesian map, J diag(sigma_rho^2, sigma_b^2) J^T with J = [[cos b, -rho sin b],
[sin b, rho cos b]] (sigma_rho = ``range_sigma_guess`` for angles-only rows); velocity
sigma = ``velocity_sigma_frac`` v_circ in the radial and the along-track directions
(isotropic in the plane), independent of the position error.

Units: km, s, rad; frame: planar Earth-centred inertial; shapes (M, ...) for M
measurements. The velocity part is a guess, not a measurement: it covers eccentric
orbits whose velocity differs from the local circular one by up to about
``velocity_sigma_frac`` (e = 0.2 for the default 0.2, at 1 sigma).
"""

from __future__ import annotations

import numpy as np

from orbits.constants import MU_EARTH
from ssa.core.checks import check_scalar

__all__ = ["initial_state"]


def _per_row(name, a, m):
    a = np.asarray(a, dtype=np.float64)
    try:
        return np.array(np.broadcast_to(a, (m,)))
    except ValueError:
        raise ValueError(f"{name} must be a scalar or have shape ({m},); got shape {a.shape}") from None


def _fail(name, values, mask, expected):
    if mask.any():
        i = int(np.flatnonzero(mask)[0])
        raise ValueError(f"{name}[{i}] = {values[i]!r}: expected {expected}")


def initial_state(
    z, sensor_r, sigma_range, sigma_bearing, *, range_guess=None, range_sigma_guess=None,
    velocity_sigma_frac=0.2, mu=MU_EARTH,
) -> tuple[np.ndarray, np.ndarray]:
    """Initial states x0 (M, 4) [km, km/s] and covariances P0 (M, 4, 4) from z (M, 2).

    z = [range km, bearing rad] seen from sensor_r (M, 2) [km]; sigma_range (M,) or
    scalar [km] (inf: angles only, z's range ignored), sigma_bearing (M,) or scalar
    [rad]. ``range_guess``, ``range_sigma_guess`` (M,) or scalar [km]: the range and its
    sigma for the angles-only rows (required there, ignored elsewhere).
    Raises ValueError naming the argument for bad shapes or values, or a position at
    the Earth's centre.
    """
    z = np.asarray(z, dtype=np.float64)
    if z.ndim != 2 or z.shape[1] != 2:
        raise ValueError(f"z must have shape (M, 2) [km, rad]; got {z.shape}")
    m = z.shape[0]
    sensor = np.asarray(sensor_r, dtype=np.float64)
    if sensor.shape not in ((m, 2), (2,)):
        raise ValueError(f"sensor_r must have shape ({m}, 2) or (2,) [km]; got {sensor.shape}")
    frac = check_scalar("velocity_sigma_frac", velocity_sigma_frac, 0.0)
    if frac == 0.0:
        raise ValueError("velocity_sigma_frac must be > 0 (a zero velocity sigma makes P0 singular); got 0.0")
    mu = check_scalar("mu", mu, 0.0)
    sr = _per_row("sigma_range", sigma_range, m)
    sb = _per_row("sigma_bearing", sigma_bearing, m)
    _fail("sigma_range", sr, ~(sr > 0), "> 0 [km] (inf for angles only)")
    _fail("sigma_bearing", sb, ~((sb > 0) & np.isfinite(sb)), "finite and > 0 [rad]")
    ao = np.isposinf(sr)
    rho = z[:, 0].copy()
    s_rho = sr.copy()
    if ao.any():
        if range_guess is None or range_sigma_guess is None:
            raise ValueError("range_guess and range_sigma_guess are required for angles-only rows (sigma_range = inf)")
        rg = _per_row("range_guess", range_guess, m)
        rs = _per_row("range_sigma_guess", range_sigma_guess, m)
        _fail("range_guess", rg, ao & ~((rg > 0) & np.isfinite(rg)), "finite and > 0 [km] on angles-only rows")
        _fail("range_sigma_guess", rs, ao & ~((rs > 0) & np.isfinite(rs)), "finite and > 0 [km] on angles-only rows")
        rho[ao] = rg[ao]
        s_rho[ao] = rs[ao]
    _fail("z[:, 0] (range)", rho, ~((rho >= 0) & np.isfinite(rho)), "a finite range >= 0 [km]")
    _fail("z[:, 1] (bearing)", z[:, 1], ~np.isfinite(z[:, 1]), "a finite bearing [rad]")

    cb, sn = np.cos(z[:, 1]), np.sin(z[:, 1])
    r = sensor + rho[:, None] * np.column_stack([cb, sn])
    rad = np.hypot(r[:, 0], r[:, 1])
    _fail("position radius", rad, rad == 0.0, "a position away from the Earth's centre")
    vc = np.sqrt(mu / rad)
    x0 = np.empty((m, 4))
    x0[:, :2] = r
    x0[:, 2] = -vc * r[:, 1] / rad
    x0[:, 3] = vc * r[:, 0] / rad

    J = np.empty((m, 2, 2))
    J[:, 0, 0], J[:, 0, 1] = cb, -rho * sn
    J[:, 1, 0], J[:, 1, 1] = sn, rho * cb
    D = np.zeros((m, 2, 2))
    D[:, 0, 0] = s_rho**2
    D[:, 1, 1] = sb**2
    P0 = np.zeros((m, 4, 4))
    P0[:, :2, :2] = J @ D @ np.swapaxes(J, 1, 2)
    sv2 = (frac * vc) ** 2
    P0[:, 2, 2] = sv2
    P0[:, 3, 3] = sv2
    return x0, P0
