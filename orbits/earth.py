"""Earth rotation and the inertial <-> Earth-fixed planar frames.

theta_E(t) = theta0 + omega_E t is the angle of the Earth-fixed x axis (longitude 0) from
the inertial x axis; a fixed-frame polar angle is the inertial one minus theta_E
(design.md, SEED-GUIDE note 2: cells live in the fixed frame). Vectors are (..., 2) with
components on the last axis; ``theta_E`` broadcasts against ``r[..., 0]``, so a scalar,
a (T,) array for r of shape (N, T, 2), or an (N, T) array all work.

Velocities transform with the transport term of the rotating frame:
v_fixed = R(-theta_E) (v - omega_E z x r) and v = R(theta_E) v_fixed + omega_E z x r,
where z x (x, y) = (-y, x).
"""

from __future__ import annotations

import numpy as np

from ._units import strip
from .constants import OMEGA_EARTH

__all__ = [
    "earth_angle",
    "earth_angle_at_epoch",
    "inertial_to_fixed",
    "fixed_to_inertial",
    "rotate",
    "to_polar",
    "from_polar",
]

_TWO_PI = 2.0 * np.pi


def earth_angle(t, theta0=0.0, omega=OMEGA_EARTH):
    """theta_E = theta0 + omega t [rad], reduced to [0, 2 pi); t [s] any shape."""
    t = strip(t, "s", "t")
    theta0 = strip(theta0, "rad", "theta0")
    th = np.mod(theta0 + omega * t, _TWO_PI)
    th = np.where(th >= _TWO_PI, 0.0, th)
    return th[()] if th.ndim == 0 else th


def earth_angle_at_epoch(epoch) -> float:
    """Earth rotation angle [rad, 0..2 pi) at an astropy ``Time`` (IAU 2000 ERA).

    Uses ``Time.earth_rotation_angle('tio')`` (ERFA era00 of UT1): the angle of the
    terrestrial intermediate origin from the celestial one, i.e. theta0 for a planar
    inertial x axis at the CIO. A non-UT1 ``Time`` is converted by astropy, which needs
    its IERS tables (set ``astropy.utils.iers.conf.auto_download = False`` offline).
    Array-valued ``Time`` gives an array.
    """
    if not hasattr(epoch, "earth_rotation_angle"):
        raise ValueError(f"epoch = {epoch!r}: expected an astropy.time.Time")
    era = np.asarray(epoch.earth_rotation_angle("tio").to_value("rad"), dtype=float)
    era = np.mod(era, _TWO_PI)
    era = np.where(era >= _TWO_PI, 0.0, era)
    return float(era) if era.ndim == 0 else era


def rotate(r, angle):
    """Rotate (..., 2) vectors counter-clockwise by ``angle`` [rad] (broadcasting)."""
    r = np.asarray(r, dtype=float)
    c, s = np.cos(angle), np.sin(angle)
    x, y = r[..., 0], r[..., 1]
    return np.stack([c * x - s * y, s * x + c * y], axis=-1)


def _check_vec(name, r):
    r = strip(r, "km" if name == "r" else "km / s", name)
    if r.shape[-1:] != (2,):
        raise ValueError(f"{name} must have shape (..., 2), got {r.shape}")
    return r


def inertial_to_fixed(r, theta_E, v=None, omega=OMEGA_EARTH):
    """Inertial r [km] (and v [km/s]) to the Earth-fixed frame at Earth angle theta_E.

    Returns r_fixed, or (r_fixed, v_fixed) when v is given; shapes follow broadcasting
    of r (..., 2) with theta_E. v_fixed includes the -omega x r transport term, so an
    object co-rotating with the Earth has v_fixed = 0.
    """
    r = _check_vec("r", r)
    theta_E = strip(theta_E, "rad", "theta_E")
    rf = rotate(r, -theta_E)
    if v is None:
        return rf
    v = _check_vec("v", v)
    vrel = np.stack([v[..., 0] + omega * r[..., 1], v[..., 1] - omega * r[..., 0]], axis=-1)
    return rf, rotate(vrel, -theta_E)


def fixed_to_inertial(r_fixed, theta_E, v_fixed=None, omega=OMEGA_EARTH):
    """Earth-fixed r [km] (and v [km/s]) to the inertial frame; inverse of the above."""
    rf = _check_vec("r", r_fixed)
    theta_E = strip(theta_E, "rad", "theta_E")
    r = rotate(rf, theta_E)
    if v_fixed is None:
        return r
    vf = _check_vec("v", v_fixed)
    vrot = rotate(vf, theta_E)
    return r, np.stack([vrot[..., 0] - omega * r[..., 1], vrot[..., 1] + omega * r[..., 0]], axis=-1)


def to_polar(r):
    """(radius [km], polar angle [rad, 0..2 pi)) of (..., 2) vectors; shapes (...)."""
    r = np.asarray(r, dtype=float)
    ang = np.arctan2(r[..., 1], r[..., 0])
    ang = np.where(ang < 0.0, ang + _TWO_PI, ang)
    ang = np.where(ang >= _TWO_PI, 0.0, ang)
    return np.hypot(r[..., 0], r[..., 1]), ang


def from_polar(radius, angle):
    """(..., 2) vectors from radius [km] and polar angle [rad] (broadcasting)."""
    radius = np.asarray(radius, dtype=float)
    return np.stack([radius * np.cos(angle), radius * np.sin(angle)], axis=-1)
