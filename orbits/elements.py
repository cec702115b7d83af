"""Planar Keplerian elements <-> inertial state, and the anomaly conversions.

Planar two-body model (seed 5.4.2, eqs. 5.19-5.20): an orbit is (a, e, omega) with the
semi-major axis a [km], eccentricity 0 <= e < 1 and the argument of perigee omega [rad]
measured counter-clockwise from the inertial x axis; the position on it is the true
anomaly nu, so the polar angle is theta = omega + nu. Motion is prograde
(counter-clockwise, angular momentum h > 0), as in the seed.

Near-circular orbits: when e < ``E_CIRCULAR`` (1e-11) ``state_to_elements`` sets
e = 0, omega = 0 and returns the argument of latitude (the polar angle) as nu = E = M.

All functions are numpy, vectorised, broadcast their inputs, and put vector components on
the last axis. Angles from ``state_to_elements`` are in [0, 2 pi); the anomaly
conversions keep the revolution of their input (nu = 7 rad gives M near 7 rad).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ._kernels import TWO_PI_HI, TWO_PI_LO
from ._units import strip
from .constants import MU_EARTH
from .kepler import kepler_residual, solve_kepler

__all__ = [
    "E_CIRCULAR",
    "Elements",
    "elements_to_state",
    "inverse_semi_major_axis",
    "state_to_elements",
    "true_to_eccentric",
    "eccentric_to_true",
    "eccentric_to_mean",
    "mean_to_eccentric",
    "true_to_mean",
    "mean_to_true",
]

E_CIRCULAR = 1e-11
"""Eccentricity below which ``state_to_elements`` treats an orbit as circular."""

_TWO_PI = 2.0 * np.pi


class Elements(NamedTuple):
    """Planar elements; each field a float or an array of the state's leading shape."""

    a: np.ndarray
    """semi-major axis [km] (negative for hyperbolic states, inf for parabolic)"""
    e: np.ndarray
    """eccentricity"""
    omega: np.ndarray
    """argument of perigee from the inertial x axis [rad, 0..2pi)"""
    nu: np.ndarray
    """true anomaly [rad, 0..2pi)"""
    M: np.ndarray
    """mean anomaly [rad, 0..2pi); NaN unless 0 <= e < 1"""


def _split_revolution(x):
    k = np.floor(x / _TWO_PI + 0.5)
    return (x - k * TWO_PI_HI) - k * TWO_PI_LO, k


def _join_revolution(x, k):
    return (x + k * TWO_PI_HI) + k * TWO_PI_LO


def _wrap(x):
    """x reduced to [0, 2 pi) (np.mod alone can return 2 pi for tiny negative x)."""
    y = np.mod(x, _TWO_PI)
    return np.where(y >= _TWO_PI, 0.0, y)


def _scalar_or_array(x):
    x = np.asarray(x)
    return x[()] if x.ndim == 0 else x


def true_to_eccentric(nu, e):
    """Eccentric anomaly E [rad] from true anomaly nu [rad], same revolution as nu.

    tan(E/2) = sqrt((1 - e)/(1 + e)) tan(nu/2), evaluated with atan2 on the reduced
    angle (no singularity at nu = pi).
    """
    nu = strip(nu, "rad", "nu")
    e = strip(e, "", "e")
    r, k = _split_revolution(nu)
    half = 0.5 * r
    E = 2.0 * np.arctan2(np.sqrt(1.0 - e) * np.sin(half), np.sqrt(1.0 + e) * np.cos(half))
    return _scalar_or_array(_join_revolution(E, k))


def eccentric_to_true(E, e):
    """True anomaly nu [rad] from eccentric anomaly E [rad], same revolution as E."""
    E = strip(E, "rad", "E")
    e = strip(e, "", "e")
    r, k = _split_revolution(E)
    half = 0.5 * r
    nu = 2.0 * np.arctan2(np.sqrt(1.0 + e) * np.sin(half), np.sqrt(1.0 - e) * np.cos(half))
    return _scalar_or_array(_join_revolution(nu, k))


def eccentric_to_mean(E, e):
    """Mean anomaly M = E - e sin E [rad] (Kepler's equation), same revolution as E.

    Evaluated on the reduced angle with the cancellation-free residual, so M keeps full
    relative precision for e -> 1, E -> 0.
    """
    E = strip(E, "rad", "E")
    e = strip(e, "", "e")
    r, k = _split_revolution(E)
    return _scalar_or_array(_join_revolution(kepler_residual(r, e, 0.0), k))


def mean_to_eccentric(M, e):
    """Eccentric anomaly from mean anomaly; :func:`orbits.kepler.solve_kepler`."""
    return solve_kepler(M, e)


def true_to_mean(nu, e):
    """Mean anomaly M [rad] from true anomaly nu [rad], same revolution as nu."""
    return eccentric_to_mean(true_to_eccentric(nu, e), e)


def mean_to_true(M, e):
    """True anomaly nu [rad] from mean anomaly M [rad], same revolution as M."""
    return eccentric_to_true(solve_kepler(M, e), e)


def elements_to_state(a, e, omega, nu, mu=MU_EARTH):
    """Inertial position r [km] and velocity v [km/s], each of shape (..., 2).

    a [km], e, omega [rad], nu [rad] broadcast to the leading shape ``...``; mu
    [km^3/s^2]. r = p/(1 + e cos nu) (cos theta, sin theta) with theta = omega + nu,
    p = a (1 - e^2); v = sqrt(mu/p) (-(sin theta + e sin omega), cos theta + e cos omega).
    """
    a = strip(a, "km", "a")
    e = strip(e, "", "e")
    omega = strip(omega, "rad", "omega")
    nu = strip(nu, "rad", "nu")
    mu = strip(mu, "km3 / s2", "mu")
    a, e, omega, nu = np.broadcast_arrays(a, e, omega, nu)
    p = a * (1.0 - e) * (1.0 + e)
    theta = omega + nu
    ct, st = np.cos(theta), np.sin(theta)
    radius = p / (1.0 + e * np.cos(nu))
    r = np.stack([radius * ct, radius * st], axis=-1)
    k = np.sqrt(mu / p)
    v = np.stack([-k * (st + e * np.sin(omega)), k * (ct + e * np.cos(omega))], axis=-1)
    return r, v


def inverse_semi_major_axis(r, v, mu=MU_EARTH) -> np.ndarray:
    """1 / a [1/km] of planar states r [km], v [km/s] of shape (..., 2) by vis-viva,
    2 / |r| - |v|^2 / mu (mu [km^3/s^2]): > 0 bound, 0 parabolic, < 0 hyperbolic; inf at
    r = 0 and NaN for a non-finite state, without warnings. Plain arrays (no units)."""
    r = np.asarray(r, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        return 2.0 / np.hypot(r[..., 0], r[..., 1]) - (v[..., 0] ** 2 + v[..., 1] ** 2) / mu


def state_to_elements(r, v, mu=MU_EARTH) -> Elements:
    """Planar elements of inertial states r [km], v [km/s] of shape (..., 2).

    Fields have shape ``...`` (floats for a single state). Elliptic prograde states
    (h = x v_y - y v_x > 0, negative energy) give 0 <= e < 1 and angles in [0, 2 pi).
    States with h <= 0 (retrograde or radial: not representable by the prograde planar
    model) give NaN in every field; unbound states give a <= 0 or inf, their e and
    angles, and M = NaN. e < ``E_CIRCULAR`` is treated as circular (omega = 0, nu = the
    argument of latitude).
    """
    r = strip(r, "km", "r")
    v = strip(v, "km / s", "v")
    mu = float(strip(mu, "km3 / s2", "mu"))
    if r.shape[-1:] != (2,) or v.shape[-1:] != (2,):
        raise ValueError(f"r and v must have shape (..., 2), got {r.shape} and {v.shape}")
    r, v = np.broadcast_arrays(r, v)
    x, y = r[..., 0], r[..., 1]
    vx, vy = v[..., 0], v[..., 1]
    rn = np.hypot(x, y)
    h = x * vy - y * vx
    with np.errstate(divide="ignore", invalid="ignore"):
        inv_a = inverse_semi_major_axis(r, v, mu)
        a = 1.0 / inv_a
        # e vector = (v x h)/mu - r/|r|, with h along +z: v x h = (vy h, -vx h)
        ex = vy * h / mu - x / rn
        ey = -vx * h / mu - y / rn
        e = np.hypot(ex, ey)
        circular = e < E_CIRCULAR
        e = np.where(circular, 0.0, e)
        omega = np.where(circular, 0.0, _wrap(np.arctan2(ey, ex)))
        theta = np.arctan2(y, x)
        nu = _wrap(theta - omega)
        good = h > 0.0
        elliptic = good & (e < 1.0)
        M = np.full(np.shape(e), np.nan)
        if np.any(elliptic):
            M[elliptic] = _wrap(true_to_mean(nu[elliptic], e[elliptic]))
    nan = np.nan
    fields = (
        np.where(good, a, nan),
        np.where(good, e, nan),
        np.where(good, omega, nan),
        np.where(good, nu, nan),
        M,
    )
    return Elements(*(_scalar_or_array(f) for f in fields))
