"""Earth rotation and the inertial <-> Earth-fixed planar frames.

theta_E(t) = theta0 + omega_E t is the angle of the Earth-fixed x axis (longitude 0) from
the inertial x axis; a fixed-frame polar angle is the inertial one minus theta_E
(docs/design.md: cells live in the fixed frame, seed 5.4.2). Vectors are (..., 2) with
components on the last axis; ``theta_E`` broadcasts against ``r[..., 0]``, so a scalar,
a (T,) array for r of shape (N, T, 2), or an (N, T) array all work.

Velocities transform with the transport term of the rotating frame:
v_fixed = R(-theta_E) (v - omega_E z x r) and v = R(theta_E) v_fixed + omega_E z x r,
where z x (x, y) = (-y, x).
"""

from __future__ import annotations

import datetime as _dt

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
_J2000 = 2451545.0  # JD of 2000-01-01 12:00 (UT1 for the ERA)
_ERA0 = 0.7790572732640  # ERA at J2000 [revolutions]
_ERA_RATE = 0.00273781191135448  # ERA rate minus 1 [revolutions per UT1 day]
_UNIX0 = _dt.datetime(1970, 1, 1)
_JD_UNIX0 = 2440587.5  # JD of 1970-01-01 00:00


def earth_angle(t, theta0=0.0, omega=OMEGA_EARTH):
    """theta_E = theta0 + omega t [rad], reduced to [0, 2 pi); t [s] any shape."""
    t = strip(t, "s", "t")
    theta0 = strip(theta0, "rad", "theta0")
    th = np.mod(theta0 + omega * t, _TWO_PI)
    th = np.where(th >= _TWO_PI, 0.0, th)
    return th[()] if th.ndim == 0 else th


def _era(d1, d2):
    """IAU 2000 Earth rotation angle [rad, 0..2 pi) of the UT1 Julian date d1 + d2.

    ERFA's era00 (IERS Conventions 2010 eq. 5.15), with its split of the date so the
    fraction of a day keeps full precision:
    ERA = 2 pi (0.7790572732640 + 1.00273781191135448 (JD_UT1 - 2451545.0)).
    """
    d1 = np.asarray(d1, dtype=float)
    d2 = np.asarray(d2, dtype=float)
    a = np.where(d1 < d2, d1, d2)  # the smaller part (usually the fraction of a day)
    b = np.where(d1 < d2, d2, d1)
    t = a + (b - _J2000)
    f = np.fmod(a, 1.0) + np.fmod(b, 1.0)
    era = _TWO_PI * (f + _ERA0 + _ERA_RATE * t)
    era = np.mod(era, _TWO_PI)
    return np.where(era >= _TWO_PI, 0.0, era)


def _utc_jd(epoch):
    """(jd1, jd2) of an epoch taken as UT1: a Time's own date if UT1 or UTC, else its UTC."""
    if isinstance(epoch, _dt.datetime):
        if epoch.tzinfo is not None:
            epoch = epoch.astimezone(_dt.timezone.utc).replace(tzinfo=None)
        day = epoch.replace(hour=0, minute=0, second=0, microsecond=0)
        sec = (epoch - day).total_seconds()
        return _JD_UNIX0 + (day - _UNIX0).days, sec / 86400.0
    if not (hasattr(epoch, "earth_rotation_angle") and hasattr(epoch, "jd1") and hasattr(epoch, "scale")):
        raise ValueError(f"epoch = {epoch!r}: expected an astropy.time.Time or a datetime.datetime (UTC)")
    if epoch.scale not in ("ut1", "utc"):
        try:  # TAI, TT, TDB, TCG, TCB -> UTC: leap seconds (ERFA's table), no IERS tables
            epoch = epoch.utc
        except Exception as exc:  # e.g. scale 'local'
            raise ValueError(f"epoch = {epoch!r} (scale {epoch.scale!r}) cannot be converted to UTC: {exc}") from None
    return epoch.jd1, epoch.jd2


def earth_angle_at_epoch(epoch):
    """Earth rotation angle theta0 [rad, 0..2 pi) at an epoch (IAU 2000 ERA, no IERS tables).

    ``epoch`` is an astropy ``Time`` (any scale; array-valued gives an array) or a
    ``datetime.datetime`` (naive = UTC). The angle is that of the terrestrial intermediate
    origin from the celestial one (ERFA era00), i.e. theta0 for a planar inertial x axis
    at the CIO, evaluated on the **UTC** Julian date taken as UT1: no IERS table is read and
    nothing is downloaded, and astropy is not imported here.

    Accuracy: leap seconds keep |UT1 - UTC| < 0.9 s, so the angle differs from astropy's
    IERS-based ``Time.earth_rotation_angle('tio')`` by at most
    0.9 s * 7.292e-5 rad/s = 6.6e-5 rad (0.0038 deg; 2.8 km along the GEO ring): by
    exactly -(UT1 - UTC) * dERA/dt (tested against astropy). On a day that ends with a
    leap second astropy's UTC Julian date spreads the 86,401 s over one day, a further
    -(s / 86401) s at s seconds into it (still inside the bound); a ``datetime`` is read
    on the 86,400-s clock, so the two inputs differ by up to 1 s * dERA/dt on those days
    only. A ``Time`` in scale ``'ut1'`` (e.g. ``t.ut1`` from astropy's IERS tables) is used
    as given: astropy's value to 1e-12 rad. Other scales (TAI, TT, TDB, ...) are converted
    to UTC first, which needs only ERFA's built-in leap-second table. The bound holds
    while leap seconds are inserted (since 1972; the CGPM decided in 2022 to let
    |UT1 - UTC| grow beyond 0.9 s by 2035).
    """
    era = _era(*_utc_jd(epoch))
    return float(era) if era.ndim == 0 else era


def rotate(r, angle):
    """Rotate (..., 2) vectors counter-clockwise by ``angle`` [rad] (broadcasting)."""
    r = np.asarray(r, dtype=float)
    c, s = np.cos(angle), np.sin(angle)
    x, y = r[..., 0], r[..., 1]
    out = np.empty(r.shape if np.ndim(c) == 0 else np.broadcast_shapes(x.shape, np.shape(c)) + (2,))
    out[..., 0] = c * x - s * y
    out[..., 1] = s * x + c * y
    return out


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
