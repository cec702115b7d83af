"""A population of N planar Keplerian orbits propagated in one vectorised call.

``OrbitPopulation(a, e, omega, M0)`` holds the elements as (N,) arrays (seed 5.4.2,
eqs. 5.19-5.20: unperturbed two-body motion around a spherical Earth). ``propagate(t)``
solves Kepler's equation and computes inertial states with the fused numba kernel of
``orbits._propagate``; ``propagate_reference(t)`` is the plain-numpy path (numpy Newton
solver, true-anomaly state formulas) it is tested against.

Units: km, s, rad (astropy ``Quantity`` / ``TimeDelta`` accepted at this edge). Frame:
planar Earth-centred inertial. Shapes: t scalar -> (N, 2); t of shape (T,) -> (N, T, 2).
"""

from __future__ import annotations

import math

import numpy as np

from . import _propagate
from ._units import strip, strip_scalar
from ._validate import as_1d as _as_1d
from ._validate import fail as _fail
from ._validate import fmt as _fmt
from .constants import MU_EARTH, R_EARTH
from .elements import elements_to_state, eccentric_to_true, state_to_elements, true_to_mean
from .kepler import CHECK_TOL, solve_kepler_reference

__all__ = ["OrbitPopulation"]


class OrbitPopulation:
    """N planar elliptic orbits around the Earth, propagated together.

    Parameters
    ----------
    a : semi-major axes [km], (N,) or scalar (Quantity accepted)
    e : eccentricities, 0 <= e < 1
    omega : arguments of perigee from the inertial x axis [rad]
    M0 : mean anomalies at the epoch t0 [rad]
    t0 : epoch [s] of M0 (simulation time)
    mu : gravitational parameter [km^3/s^2]
    min_perigee_alt : perigee radius a (1 - e) must be >= R_EARTH + min_perigee_alt [km];
        ``None`` disables the check.

    Scalars broadcast against arrays. Raises ValueError naming the parameter, its value
    and (for N > 1) the index of the first offending orbit, for non-finite values,
    a <= 0, e outside [0, 1), a perigee below the limit, or mismatched shapes.
    """

    def __init__(self, a, e, omega, M0, *, t0=0.0, mu=MU_EARTH, min_perigee_alt=0.0):
        p = _as_1d(
            {
                "a": strip(a, "km", "a"),
                "e": strip(e, "", "e"),
                "omega": strip(omega, "rad", "omega"),
                "M0": strip(M0, "rad", "M0"),
            }
        )
        self._t0 = strip_scalar(t0, "s", "t0")
        self._mu = strip_scalar(mu, "km3 / s2", "mu")
        if self._mu <= 0.0:
            raise ValueError(f"mu = {self._mu} km^3/s^2: expected a positive gravitational parameter")
        if min_perigee_alt is not None:
            min_perigee_alt = strip_scalar(min_perigee_alt, "km", "min_perigee_alt")
        self._min_perigee_alt = min_perigee_alt
        for name in ("a", "e", "omega", "M0"):
            _fail(name, p[name], ~np.isfinite(p[name]), "a finite number")
        a, e = p["a"], p["e"]
        _fail("a", a, a <= 0.0, "a positive semi-major axis", " km")
        _fail("e", e, ~((e >= 0.0) & (e < 1.0)), "0 <= e < 1 (elliptic orbit)")
        if min_perigee_alt is not None:
            rp = a * (1.0 - e)
            limit = R_EARTH + min_perigee_alt
            low = rp < limit
            if np.any(low):
                idx = np.flatnonzero(low)
                i = idx[0]
                tag = f"orbit {i}: " if a.shape[0] > 1 else ""
                sub = f"[{i}]" if a.shape[0] > 1 else ""
                more = f" ({idx.size - 1} more orbit(s) too low)" if idx.size > 1 else ""
                raise ValueError(
                    f"{tag}perigee radius a(1 - e) = {rp[i]:.3f} km (a{sub} = {_fmt(a[i])} km, e{sub} = {_fmt(e[i])}) "
                    f"is below the limit R_EARTH + min_perigee_alt = {limit:.3f} km{more}"
                )
        for arr in p.values():
            arr.flags.writeable = False
        self._a, self._e, self._omega, self._M0 = a, e, p["omega"], p["M0"]
        vc = np.sqrt(self._mu / a)
        self._n = vc / a
        self._n.flags.writeable = False
        beta = np.sqrt((1.0 - e) * (1.0 + e))
        self._params = _propagate.pack(
            self._M0, self._n, a, e, beta, vc, np.cos(self._omega), np.sin(self._omega)
        )

    # ----------------------------------------------------------------- builders
    @classmethod
    def from_true_anomaly(cls, a, e, omega, nu0, *, t0=0.0, mu=MU_EARTH, min_perigee_alt=0.0):
        """Population from true anomalies nu0 [rad] at t0 instead of mean anomalies."""
        e_ = strip(e, "", "e")
        bad = ~((e_ >= 0.0) & (e_ < 1.0))
        if np.any(bad):  # let the constructor word the error (true_to_mean would give NaN)
            return cls(a, e, omega, 0.0, t0=t0, mu=mu, min_perigee_alt=min_perigee_alt)
        nu0_ = strip(nu0, "rad", "nu0")
        flat = np.atleast_1d(nu0_)
        _fail("nu0", flat, ~np.isfinite(flat), "a finite number")
        M0 = true_to_mean(nu0_, e_)
        return cls(a, e_, omega, M0, t0=t0, mu=mu, min_perigee_alt=min_perigee_alt)

    @classmethod
    def from_state(cls, r, v, *, t0=0.0, mu=MU_EARTH, min_perigee_alt=0.0):
        """Population from inertial states r [km], v [km/s] of shape (N, 2) or (2,) at t0.

        Raises ValueError for non-finite states, retrograde or radial motion (angular
        momentum h <= 0; the planar model is prograde) and unbound states (e >= 1).
        """
        r = np.atleast_2d(strip(r, "km", "r"))
        v = np.atleast_2d(strip(v, "km / s", "v"))
        if r.ndim != 2 or r.shape[1] != 2 or r.shape != v.shape:
            raise ValueError(f"r and v must both have shape (N, 2), got {r.shape} and {v.shape}")
        for name, arr in (("r", r), ("v", v)):
            _fail(name, arr, ~np.isfinite(arr).all(axis=1), "a finite state vector", " (km, km/s)")
        h = r[:, 0] * v[:, 1] - r[:, 1] * v[:, 0]
        _fail(
            "h",
            h,
            h <= 0.0,
            "positive angular momentum x*vy - y*vx (prograde motion; retrograde or radial states are not supported)",
            " km^2/s",
        )
        mu_ = strip_scalar(mu, "km3 / s2", "mu")
        el = state_to_elements(r, v, mu_)
        energy = 0.5 * np.einsum("ij,ij->i", v, v) - mu_ / np.hypot(r[:, 0], r[:, 1])
        _fail("specific energy", energy, energy >= 0.0, "a bound state (negative energy, e < 1)", " km^2/s^2")
        return cls(el.a, el.e, el.omega, el.M, t0=t0, mu=mu_, min_perigee_alt=min_perigee_alt)

    # --------------------------------------------------------------- accessors
    def __len__(self) -> int:
        return self._a.shape[0]

    def __getitem__(self, key) -> "OrbitPopulation":
        """Sub-population (int, slice, boolean mask or index array); always 1-D."""
        idx = np.atleast_1d(np.arange(len(self))[key])
        return OrbitPopulation(
            self._a[idx],
            self._e[idx],
            self._omega[idx],
            self._M0[idx],
            t0=self._t0,
            mu=self._mu,
            min_perigee_alt=self._min_perigee_alt,
        )

    def __repr__(self) -> str:
        return f"OrbitPopulation(N={len(self)}, t0={self._t0} s, mu={self._mu} km^3/s^2)"

    a = property(lambda self: self._a, doc="semi-major axes [km], (N,)")
    e = property(lambda self: self._e, doc="eccentricities, (N,)")
    omega = property(lambda self: self._omega, doc="arguments of perigee [rad], (N,)")
    M0 = property(lambda self: self._M0, doc="mean anomalies at t0 [rad], (N,)")
    t0 = property(lambda self: self._t0, doc="epoch of M0 [s]")
    mu = property(lambda self: self._mu, doc="gravitational parameter [km^3/s^2]")
    min_perigee_alt = property(lambda self: self._min_perigee_alt, doc="perigee altitude limit [km] or None")

    @property
    def mean_motion(self) -> np.ndarray:
        """n = sqrt(mu / a^3) [rad/s], (N,)."""
        return self._n

    @property
    def period(self) -> np.ndarray:
        """Orbital period 2 pi / n [s], (N,)."""
        return 2.0 * np.pi / self._n

    @property
    def perigee_radius(self) -> np.ndarray:
        """a (1 - e) [km], (N,)."""
        return self._a * (1.0 - self._e)

    @property
    def apogee_radius(self) -> np.ndarray:
        """a (1 + e) [km], (N,)."""
        return self._a * (1.0 + self._e)

    # ------------------------------------------------------------- propagation
    def _dt(self, t):
        if type(t) is float or type(t) is int:  # fast path for the simulation loop
            if not math.isfinite(t):
                raise ValueError(f"t = {t}: expected finite times [s]")
            return np.float64(t - self._t0)
        t = strip(t, "s", "t")
        if t.ndim > 1:
            raise ValueError(f"t must be a scalar or a 1-D array of times [s], got shape {t.shape}")
        if not np.all(np.isfinite(t)):
            raise ValueError(f"t = {_fmt(t)}: expected finite times [s]")
        return t - self._t0

    def mean_anomaly(self, t) -> np.ndarray:
        """M0 + n (t - t0) [rad], not reduced: (N,) for scalar t, (N, T) for t (T,)."""
        dt = self._dt(t)
        return self._M0 + self._n * dt if dt.ndim == 0 else self._M0[:, None] + self._n[:, None] * dt

    def propagate(self, t, *, out=None, check_tol: float = CHECK_TOL):
        """Inertial positions r [km] and velocities v [km/s] at time(s) t [s].

        t scalar -> r, v of shape (N, 2); t of shape (T,) -> (N, T, 2). The arrays are
        views of component-major buffers (not C-contiguous; ``np.ascontiguousarray``
        if that matters). ``out``: the (r, v) pair of an earlier call with the same
        shapes, overwritten in place and returned (for loops: no fresh allocation).
        ``check_tol`` as in :func:`orbits.kepler.solve_kepler`.
        """
        dt = self._dt(t)
        return _propagate.propagate(self._params, dt[()] if dt.ndim == 0 else dt, float(check_tol), out)

    def propagate_reference(self, t):
        """Plain-numpy propagation (same contract as :meth:`propagate`, C-contiguous)."""
        M = self.mean_anomaly(t)
        E = solve_kepler_reference(M, self._e if M.ndim == 1 else self._e[:, None])
        ex = (lambda x: x) if M.ndim == 1 else (lambda x: x[:, None])
        nu = eccentric_to_true(E, ex(self._e))
        return elements_to_state(ex(self._a), ex(self._e), ex(self._omega), nu, self._mu)

    def elements(self):
        """(a, e, omega, M0) as a tuple of (N,) arrays (read-only)."""
        return self._a, self._e, self._omega, self._M0
