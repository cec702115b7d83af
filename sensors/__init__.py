"""sensors: range-angle geometry, ternary likelihoods, observation sampling.

Positions are planar ``(..., 2)`` arrays in km in one common frame; angles in radians.
See ``docs/sensors.md``.
"""

from sensors.geometry import (
    LOS_RTOL,
    cells_in_field_of_regard,
    field_of_regard_csr,
    in_field_of_regard,
    in_field_of_regard_reference,
    line_of_sight,
    link_graph,
    look_angle,
)
from sensors.likelihood import (
    SEED_TERNARY_LIKELIHOOD,
    LikelihoodWarning,
    binary_likelihood,
    likelihood_from_error_model,
    validate_likelihood,
)
from sensors.observe import ObservationSampler, sample_observations

__all__ = [
    "LOS_RTOL",
    "cells_in_field_of_regard",
    "field_of_regard_csr",
    "in_field_of_regard",
    "in_field_of_regard_reference",
    "line_of_sight",
    "link_graph",
    "look_angle",
    "SEED_TERNARY_LIKELIHOOD",
    "LikelihoodWarning",
    "binary_likelihood",
    "likelihood_from_error_model",
    "validate_likelihood",
    "ObservationSampler",
    "sample_observations",
]
