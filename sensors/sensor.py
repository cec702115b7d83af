"""Frozen sensor descriptions and their stacked array form for the vectorised kernels.

A :class:`Sensor` says what a sensor can see and say, not where it is: the simulator owns
positions (ground sites and orbits) and passes them to the geometry kernels.
:class:`SensorArray` stacks S sensors into ``(S,)`` / ``(S, K, K)`` arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Iterable, Literal

import numpy as np

from orbits.constants import R_EARTH
from sensors.geometry import field_of_regard_csr, in_field_of_regard, link_graph
from sensors.likelihood import validate_likelihood
from sensors.observe import sample_observations

__all__ = ["Sensor", "SensorArray", "MAX_HALF_ANGLE"]

MAX_HALF_ANGLE = {"ground": math.pi / 2, "space": math.pi}
"""Largest half angle [rad] per kind (seed 5.4.2): ground sensors stop at the local
horizon, space sensors may re-orient their payload to any direction."""


def _as_float(name: str, value) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None


def _positive_range(name: str, value) -> float:
    v = _as_float(name, value)
    if not (v > 0.0):  # also rejects NaN; +inf (unlimited) is allowed
        raise ValueError(f"{name} must be > 0 km (inf for unlimited), got {value!r}")
    return v


def _half_angle(name: str, value, kind: str) -> float:
    v = _as_float(name, value)
    limit = MAX_HALF_ANGLE[kind]
    if not (0.0 <= v <= limit):
        raise ValueError(f"{name} must be in [0, {limit!r}] rad for a {kind} sensor, got {value!r}")
    return v


@dataclass(frozen=True, eq=False)
class Sensor:
    """One range-angle sensor (seed 5.4.2): field of regard, communication region, likelihood.

    ``max_range_km`` Upsilon and ``comm_range_km`` [km] > 0 (inf allowed);
    ``max_half_angle_rad`` Psi and ``comm_half_angle_rad`` [rad] measured from the local
    vertical, in [0, pi/2] for ``kind='ground'`` and [0, pi] for ``kind='space'``;
    ``likelihood (K, K)`` with ``likelihood[i, j] = P(Y = j | X = i)`` (stored read-only);
    ``occulting_radius_km`` the Earth disc for line-of-sight tests, or None for none.
    """

    id: int
    kind: Literal["ground", "space"]
    max_range_km: float
    max_half_angle_rad: float
    comm_range_km: float
    comm_half_angle_rad: float
    likelihood: np.ndarray = field(repr=False)
    occulting_radius_km: float | None = R_EARTH
    name: str = ""

    def __post_init__(self) -> None:
        if isinstance(self.id, bool) or not isinstance(self.id, (int, np.integer)):
            raise ValueError(f"id must be an integer, got {self.id!r}")
        if self.kind not in MAX_HALF_ANGLE:
            raise ValueError(f"kind must be 'ground' or 'space', got {self.kind!r}")
        fix = lambda attr, value: object.__setattr__(self, attr, value)  # noqa: E731
        fix("id", int(self.id))
        fix("max_range_km", _positive_range("max_range_km", self.max_range_km))
        fix("comm_range_km", _positive_range("comm_range_km", self.comm_range_km))
        fix("max_half_angle_rad", _half_angle("max_half_angle_rad", self.max_half_angle_rad, self.kind))
        fix("comm_half_angle_rad", _half_angle("comm_half_angle_rad", self.comm_half_angle_rad, self.kind))
        if self.occulting_radius_km is not None:
            r = _as_float("occulting_radius_km", self.occulting_radius_km)
            if not (math.isfinite(r) and r >= 0.0):
                raise ValueError(f"occulting_radius_km must be None or finite and >= 0 km, "
                                 f"got {self.occulting_radius_km!r}")
            fix("occulting_radius_km", r)
        fix("likelihood", validate_likelihood(self.likelihood, name=f"likelihood of sensor {self.id}"))
        if not isinstance(self.name, str):
            raise ValueError(f"name must be a string, got {self.name!r}")

    @property
    def n_states(self) -> int:
        """K, the number of cell states the likelihood describes."""
        return self.likelihood.shape[0]

    def observe(self, truth_states_of_cells, rng: np.random.Generator) -> np.ndarray:
        """Sample one observation per given cell: ``(M,)`` int64 from ``(M,)`` true states."""
        return sample_observations(self.likelihood, truth_states_of_cells, rng)

    def field_of_regard(self, position, points) -> np.ndarray:
        """bool ``(C,)``: which ``points (C, 2)`` are in the field of regard from ``position (2,)``."""
        pos = np.asarray(position, dtype=np.float64).reshape(1, 2)
        return in_field_of_regard(pos, points, self.max_range_km, self.max_half_angle_rad,
                                  self.occulting_radius_km)[0]


class SensorArray:
    """S sensors stacked into arrays for the vectorised kernels (all read-only).

    Attributes: ``sensors`` (tuple), ``ids``, ``is_space`` (bool), ``max_range``,
    ``max_half_angle``, ``comm_range``, ``comm_half_angle`` and ``occulting_radius``
    (0 where a sensor has None) as ``(S,)``; ``likelihood`` and ``log_likelihood``
    (``-inf`` where a probability is 0) as ``(S, K, K)``. All sensors must share K.
    """

    def __init__(self, sensors: Iterable[Sensor]):
        sensors = tuple(sensors)
        if not sensors:
            raise ValueError("sensors must contain at least one Sensor, got none")
        for s in sensors:
            if not isinstance(s, Sensor):
                raise ValueError(f"sensors must all be Sensor instances, got {type(s).__name__}")
        ks = sorted({s.n_states for s in sensors})
        if len(ks) != 1:
            raise ValueError(f"sensors must share one number of states K, got K values {ks}")
        ids = [s.id for s in sensors]
        if len(set(ids)) != len(ids):
            raise ValueError(f"sensor ids must be unique, got {ids}")

        def ro(values, dtype=np.float64):
            arr = np.array(values, dtype=dtype)
            arr.setflags(write=False)
            return arr

        self.sensors = sensors
        self.ids = ro(ids, np.int64)
        self.is_space = ro([s.kind == "space" for s in sensors], np.bool_)
        self.max_range = ro([s.max_range_km for s in sensors])
        self.max_half_angle = ro([s.max_half_angle_rad for s in sensors])
        self.comm_range = ro([s.comm_range_km for s in sensors])
        self.comm_half_angle = ro([s.comm_half_angle_rad for s in sensors])
        self.occulting_radius = ro([0.0 if s.occulting_radius_km is None else s.occulting_radius_km
                                    for s in sensors])
        self.likelihood = ro(np.stack([s.likelihood for s in sensors]))
        with np.errstate(divide="ignore"):
            self.log_likelihood = ro(np.log(self.likelihood))

    def __len__(self) -> int:
        return len(self.sensors)

    def __repr__(self) -> str:
        return f"SensorArray(ids={self.ids.tolist()}, K={self.n_states})"

    @property
    def n_states(self) -> int:
        """K, the number of cell states."""
        return self.likelihood.shape[1]

    def _check_positions(self, sensor_pos) -> np.ndarray:
        pos = np.asarray(sensor_pos, dtype=np.float64)
        if pos.shape != (len(self), 2):
            raise ValueError(f"sensor_pos must have shape ({len(self)}, 2), got shape {pos.shape}")
        return pos

    def field_of_regard(self, sensor_pos, points) -> np.ndarray:
        """bool ``(S, C)`` fields of regard of all sensors at ``sensor_pos (S, 2)`` over ``points (C, 2)``."""
        return in_field_of_regard(self._check_positions(sensor_pos), points, self.max_range,
                                  self.max_half_angle, self.occulting_radius)

    def field_of_regard_csr(self, sensor_pos, points) -> tuple[np.ndarray, np.ndarray]:
        """CSR ``(indptr (S+1,), indices (nnz,))`` of the points in each field of regard."""
        return field_of_regard_csr(self._check_positions(sensor_pos), points, self.max_range,
                                   self.max_half_angle, self.occulting_radius)

    def links(self, sensor_pos) -> np.ndarray:
        """bool ``(S, S)`` link graph (symmetric, True diagonal) at ``sensor_pos (S, 2)``.

        The line of sight is tested against the largest occulting radius of the array
        (0, i.e. none, only if no sensor has one).
        """
        occ = float(self.occulting_radius.max())
        return link_graph(self._check_positions(sensor_pos), self.comm_range,
                          self.comm_half_angle, occ if occ > 0 else None)
