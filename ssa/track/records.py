"""What one step of search and track leaves for the recorder and the caller (docs/tracking.md).

Arrays only. Positions inertial [km], velocities [km/s], ranges [km], bearings [rad]
(inertial, from the sensor, in (-pi, pi]); sensors are rows of the run's sensor table.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ssa.track.tracks import TrackTable

SEARCH_LOOK, TRACK_LOOK = 0, 1


@dataclass(frozen=True)
class Measurements:
    """The M range-bearing measurements of one step, in look order."""

    taker: np.ndarray  # (M,) int64 sensor row that took it
    kind: np.ndarray  # (M,) uint8 SEARCH_LOOK | TRACK_LOOK
    cell: np.ndarray  # (M,) int64 looked cell
    object_index: np.ndarray  # (M,) int64 row of the true object measured (evaluation only)
    z: np.ndarray  # (M, 2) range [km] (NaN for angles only), bearing [rad]
    sensor_r: np.ndarray  # (M, 2) inertial position of the taker [km]

    @classmethod
    def empty(cls) -> "Measurements":
        e = np.empty(0, np.int64)
        return cls(taker=e, kind=np.empty(0, np.uint8), cell=e, object_index=e, z=np.empty((0, 2)),
                   sensor_r=np.empty((0, 2)))

    def __len__(self) -> int:
        return len(self.taker)


@dataclass(frozen=True)
class TrackingStep:
    """One step's tracks (after the update; lost ones marked, dropped at the next step),
    measurements, looks and the evaluation against the truth."""

    tracks: TrackTable
    measurements: Measurements
    search_looks: np.ndarray  # (S,) search looks taken (cells observed)
    track_looks: np.ndarray  # (S,) track looks taken
    associated: np.ndarray  # (S,) measurements associated to the sensor's tracks (own + neighbours')
    custody: np.ndarray  # (No,) bool: some track's position holds the object within 3 sigma
    position_sq_error: np.ndarray  # (T,) |position estimate - truth|^2 [km^2] of tracks with an object, NaN else
