"""orbits: planar two-body kernels for ssa-sim (km, s, rad; components on the last axis).

Kepler solver, elements <-> state, a vectorised orbit population, Earth rotation and
frames, ground sites. See ``docs/orbits.md``.
"""

from .constants import MU_EARTH, OMEGA_EARTH, R_EARTH, R_GEO, SIDEREAL_DAY
from .earth import earth_angle, earth_angle_at_epoch, fixed_to_inertial, from_polar, inertial_to_fixed, to_polar
from .elements import (
    Elements,
    eccentric_to_mean,
    eccentric_to_true,
    elements_to_state,
    inverse_semi_major_axis,
    mean_to_eccentric,
    mean_to_true,
    state_to_elements,
    true_to_eccentric,
    true_to_mean,
)
from .ground import GroundSites
from .kepler import solve_kepler, solve_kepler_reference
from .population import OrbitPopulation

__all__ = [
    "MU_EARTH",
    "OMEGA_EARTH",
    "R_EARTH",
    "R_GEO",
    "SIDEREAL_DAY",
    "Elements",
    "GroundSites",
    "OrbitPopulation",
    "earth_angle",
    "earth_angle_at_epoch",
    "eccentric_to_mean",
    "eccentric_to_true",
    "elements_to_state",
    "fixed_to_inertial",
    "from_polar",
    "inertial_to_fixed",
    "inverse_semi_major_axis",
    "mean_to_eccentric",
    "mean_to_true",
    "solve_kepler",
    "solve_kepler_reference",
    "state_to_elements",
    "to_polar",
    "true_to_eccentric",
    "true_to_mean",
]
