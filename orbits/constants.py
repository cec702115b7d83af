"""Physical constants used throughout ssa-sim (km, s, rad)."""

import math

MU_EARTH = 398600.4418
"""Earth's gravitational parameter [km^3/s^2] (the seed prints 398,600)."""

R_EARTH = 6378.137
"""Earth's equatorial radius [km] (WGS-84); the planar model's Earth disc."""

OMEGA_EARTH = 7.2921150e-5
"""Earth's sidereal rotation rate [rad/s]."""

SIDEREAL_DAY = 2.0 * math.pi / OMEGA_EARTH
"""One sidereal day [s] (about 86,164.1 s)."""

R_GEO = (MU_EARTH / OMEGA_EARTH**2) ** (1.0 / 3.0)
"""Radius of the geosynchronous circular orbit [km] (about 42,164.17 km; the seed prints 42,157 km)."""
