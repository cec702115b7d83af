"""Ground sites: points fixed in the Earth-fixed frame (seed eq. 5.18).

A site at Earth-fixed longitude lambda [rad] and altitude h [km] above the Earth disc
has constant radius R_EARTH + h and inertial polar angle lambda + theta_E(t), so its
inertial angular rate is omega_E (r' = 0, theta' = omega_E). Same shape convention as
``OrbitPopulation.propagate``: t scalar -> (N, 2); t (T,) -> (N, T, 2).
"""

from __future__ import annotations

import numpy as np

from ._units import strip
from ._validate import as_1d as _as_1d
from ._validate import fail as _fail
from .constants import OMEGA_EARTH, R_EARTH
from .earth import earth_angle, from_polar

__all__ = ["GroundSites"]


class GroundSites:
    """N sites fixed on (or above) the Earth's surface.

    Parameters
    ----------
    longitude : Earth-fixed longitudes [rad] (Quantity accepted), (N,) or scalar
    altitude : altitudes above R_EARTH [km], >= 0 unless ``allow_below_surface``
    allow_below_surface : accept negative altitudes (radius must stay > 0)

    Raises ValueError naming the parameter, value and index for non-finite values, a
    negative altitude, or mismatched shapes.
    """

    def __init__(self, longitude, altitude=0.0, *, allow_below_surface: bool = False):
        p = _as_1d({"longitude": strip(longitude, "rad", "longitude"), "altitude": strip(altitude, "km", "altitude")})
        lon, alt = p["longitude"], p["altitude"]
        _fail("longitude", lon, ~np.isfinite(lon), "a finite angle", " rad")
        _fail("altitude", alt, ~np.isfinite(alt), "a finite altitude", " km")
        if allow_below_surface:
            _fail("altitude", alt, alt <= -R_EARTH, f"an altitude above -R_EARTH = {-R_EARTH} km", " km")
        else:
            _fail("altitude", alt, alt < 0.0, "an altitude >= 0 (pass allow_below_surface=True to allow less)", " km")
        for arr in (lon, alt):
            arr.flags.writeable = False
        self._lon, self._alt = lon, alt
        self._allow = allow_below_surface
        self._radius = R_EARTH + alt
        self._radius.flags.writeable = False

    def __len__(self) -> int:
        return self._lon.shape[0]

    def __getitem__(self, key) -> "GroundSites":
        idx = np.atleast_1d(np.arange(len(self))[key])
        return GroundSites(self._lon[idx], self._alt[idx], allow_below_surface=self._allow)

    def __repr__(self) -> str:
        return f"GroundSites(N={len(self)})"

    longitude = property(lambda self: self._lon, doc="Earth-fixed longitudes [rad], (N,)")
    altitude = property(lambda self: self._alt, doc="altitudes above R_EARTH [km], (N,)")
    radius = property(lambda self: self._radius, doc="distances from the Earth's centre [km], (N,)")

    @property
    def fixed_positions(self) -> np.ndarray:
        """Earth-fixed positions [km], (N, 2)."""
        return from_polar(self._radius, self._lon)

    def inertial_angle(self, t, theta0=0.0) -> np.ndarray:
        """Inertial polar angle lambda + theta_E(t) [rad]: (N,) or (N, T)."""
        t = strip(t, "s", "t")
        if t.ndim > 1:
            raise ValueError(f"t must be a scalar or a 1-D array of times [s], got shape {t.shape}")
        th = np.asarray(earth_angle(t, theta0))
        return self._lon + th if th.ndim == 0 else self._lon[:, None] + th[None, :]

    def propagate(self, t, theta0=0.0):
        """Inertial positions [km] and velocities [km/s] at t [s], Earth angle theta0 at t=0.

        Shapes (N, 2) for scalar t, (N, T, 2) for t (T,). |v| = omega_E * radius.
        """
        ang = self.inertial_angle(t, theta0)
        rad = self._radius if ang.ndim == 1 else self._radius[:, None]
        r = from_polar(rad, ang)
        v = OMEGA_EARTH * np.stack([-r[..., 1], r[..., 0]], axis=-1)
        return r, v
