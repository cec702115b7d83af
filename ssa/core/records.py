"""Plain data records passed from the simulation loop to the recorder and to callers.

They hold arrays only (no behaviour), so the loop, the recorder and the replay code
agree on one shape. Positions are inertial [km], velocities [km/s]; cells are indices of
the Earth-fixed polar grid (``ssa.core.grid.PolarGrid``); states are 0 empty, 1 class F,
2 class G.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class SensorInfo:
    """Static description of one sensor, written once to a recording."""

    id: int
    kind: str  # "ground" or "space"
    name: str
    max_range_km: float
    max_half_angle_rad: float
    comm_range_km: float
    comm_half_angle_rad: float
    likelihood: np.ndarray  # (K, K), likelihood[i, j] = P(Y = j | X = i)
    policy: str


@dataclass(frozen=True)
class ObjectInfo:
    """Static description of one object: label (1 = F, 2 = G) and planar elements at epoch."""

    id: int
    label: int
    a_km: float
    e: float
    omega_rad: float
    mean_anomaly_rad: float


@dataclass(frozen=True)
class RunInfo:
    """Everything a recording states once, before the first step."""

    metadata: dict[str, str]  # version, seed, command line, scenario (full TOML text), ...
    epoch_ns: int  # Unix epoch nanoseconds of t = 0 (UTC)
    step_s: float
    n_steps: int
    n_states: int  # K
    keyframe_every: int
    r_inner_km: np.ndarray  # (N,) per cell, Earth-fixed
    r_outer_km: np.ndarray
    theta_start_rad: np.ndarray
    theta_end_rad: np.ndarray
    sensors: list[SensorInfo]
    objects: list[ObjectInfo]
    prior: np.ndarray  # (N, K) initial probabilities of every cell
    measurement_sigmas: np.ndarray | None = None  # (S, 2) range [km], bearing [rad] noise; set iff tracking is on


@dataclass(frozen=True)
class SensorStep:
    """What one sensor did and knows at one step (cells: integer arrays, any int dtype; the
    simulator gives the recording's int32 for changed and decided cells)."""

    field_of_regard: np.ndarray  # cells in the field of regard at this step
    observed: np.ndarray  # cells observed by this sensor at this step (own observations)
    values: np.ndarray  # (len(observed),) observed states Y
    changed_cells: np.ndarray  # cells whose belief changed at this step (own + fused)
    changed_probs: np.ndarray  # (len(changed_cells), K) their new probabilities
    decided_cells: np.ndarray  # every cell currently decided by this sensor
    decisions: np.ndarray  # (len(decided_cells),) the current decision per decided cell


@dataclass(frozen=True)
class StepMetrics:
    """Per-sensor metrics at one step; every array is (S,)."""

    J: np.ndarray  # uncertainty cost (5.17), in [0, 1]
    c_obs: np.ndarray  # observation cost gamma * J used for this step's choices
    n_obs_step: np.ndarray  # own observations taken at this step
    n_obs_total: np.ndarray  # own observations taken since the start
    n_fused_step: np.ndarray  # observations absorbed at this step (own + neighbours')
    n_decided: np.ndarray  # cells currently decided
    missed: np.ndarray  # decided empty where the truth holds an object
    false: np.ndarray  # decided an object where the truth is empty
    misclassified: np.ndarray  # decided the wrong class where the truth holds an object
    shared_cells: int = 0  # cells holding more than one object at this step (truth rule applied)


@dataclass(frozen=True)
class StepRecord:
    """One simulation step, as recorded."""

    step: int
    t_s: float
    earth_angle_rad: float
    object_ids: np.ndarray  # (No,)
    object_labels: np.ndarray  # (No,) 1 = F, 2 = G
    object_r: np.ndarray  # (No, 2) inertial km
    object_v: np.ndarray  # (No, 2) inertial km/s
    object_cells: np.ndarray  # (No,) cell of each object, -1 outside the domain
    sensor_ids: np.ndarray  # (S,)
    sensor_r: np.ndarray  # (S, 2) inertial km
    sensor_v: np.ndarray  # (S, 2) inertial km/s
    sensors: list[SensorStep] | None  # per sensor, in sensor order; None when the step was not recorded
    links: np.ndarray | None  # (P, 2) linked pairs of sensor ids, first < second; None when not recorded
    metrics: StepMetrics
    beliefs: np.ndarray | None = field(default=None)  # (S, N, K) full maps, given on keyframe steps
    tracking: object | None = field(default=None)  # ssa.track.records.TrackingStep with [tracking] on, else None


@dataclass(frozen=True)
class ObjectOutcome:
    """Per object: when it was first seen and first decided correctly (presence and class)."""

    id: int
    label: int
    first_view_s: float | None  # first time its cell was in some sensor's field of regard
    first_correct_s: float | None  # first time some sensor decided its cell correctly
    first_correct_sensor: int | None
