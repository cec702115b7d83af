"""The assembled runtime description of one simulation: grid, objects, sensors, policy.

A :class:`World` is what :func:`ssa.sim.loop.simulate` runs. It is built from a
validated scenario by :func:`build_world` (all unit conversion and random population
draws happen there), or directly by library users who want to bypass TOML.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from orbits.constants import R_EARTH
from orbits.ground import GroundSites
from orbits.population import OrbitPopulation
from ssa.core.grid import PolarGrid
from ssa.core.policy import Policy
from ssa.track.config import TrackingParams


@dataclass(frozen=True)
class SensorSet:
    """S sensors as arrays, in recording order (space sensors and ground sensors mixed).

    Positions come from ``space_orbits`` (rows ``space_index``) and ``ground_sites`` (rows
    ``ground_index``). ``occulting_radius`` is 0 for a sensor with occlusion off (the
encoding of ``sensors.geometry``).
    """

    ids: np.ndarray  # (S,) int
    kinds: tuple[str, ...]  # "space" | "ground"
    names: tuple[str, ...]
    max_range: np.ndarray  # (S,) km
    max_half_angle: np.ndarray  # (S,) rad
    comm_range: np.ndarray  # (S,) km
    comm_half_angle: np.ndarray  # (S,) rad
    occulting_radius: np.ndarray  # (S,) km, 0 = no occlusion of the field of regard
    likelihood: np.ndarray  # (S, K, K)
    space_index: np.ndarray  # (S_space,) rows of the space sensors
    ground_index: np.ndarray  # (S_ground,) rows of the ground sensors
    space_orbits: OrbitPopulation | None = None
    ground_sites: GroundSites | None = None
    link_occulting_radius: float = R_EARTH

    def __len__(self) -> int:
        return len(self.ids)

    def positions(self, t: float, theta0: float) -> tuple[np.ndarray, np.ndarray]:
        """Inertial positions (S, 2) [km] and velocities (S, 2) [km/s] at time t [s]."""
        S = len(self.ids)
        r = np.empty((S, 2))
        v = np.empty((S, 2))
        if self.space_orbits is not None and len(self.space_index):
            rs, vs = self.space_orbits.propagate(t)
            r[self.space_index] = rs
            v[self.space_index] = vs
        if self.ground_sites is not None and len(self.ground_index):
            rg, vg = self.ground_sites.propagate(t, theta0)
            r[self.ground_index] = rg
            v[self.ground_index] = vg
        return r, v


@dataclass(frozen=True)
class World:
    """Everything one run needs; times in s from the epoch, angles in rad, lengths in km."""

    grid: PolarGrid
    prior: np.ndarray  # (N, K) initial probabilities per cell
    object_ids: np.ndarray  # (No,) int
    object_labels: np.ndarray  # (No,) 1 = F, 2 = G
    objects: OrbitPopulation | None  # None when there are no objects
    sensors: SensorSet
    policy: Policy  # SequentialPolicy | FixedSamplePolicy
    theta0: float  # Earth angle at the epoch [rad]
    epoch_ns: int  # Unix epoch nanoseconds of t = 0 (UTC)
    step_s: float
    n_steps: int
    seed: int
    keyframe_every: int = 100
    flush_seconds: float = 2.0
    transition: str = "identity"  # name of the belief transition model, as recorded
    transition_model: object | None = None  # None (identity) or an object with predict(logp (S*N, K)) in place
    metadata: dict[str, str] = field(default_factory=dict)
    tracking: TrackingParams | None = None  # None (or not active): the seed's system, no budget, no tracks

    @property
    def n_states(self) -> int:
        return self.prior.shape[1]

    def times(self) -> np.ndarray:
        """Step times (n_steps,) [s]: t_k = k * step_s."""
        return np.arange(self.n_steps) * self.step_s

    def object_states(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Inertial object positions (No, 2) [km] and velocities (No, 2) [km/s] at t [s]."""
        if self.objects is None:
            return np.empty((0, 2)), np.empty((0, 2))
        return self.objects.propagate(t)


def n_steps_for(duration_s: float, step_s: float) -> int:
    """Number of steps t_k = k * step_s covering [0, duration]: the last is the first at or after the end."""
    return int(np.ceil(duration_s / step_s - 1e-9)) + 1
