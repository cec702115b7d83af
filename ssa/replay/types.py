"""What the replay queries return: plain arrays in frozen dataclasses, each with ``to_csv``.

Units as everywhere in ssa-sim: s, km, km/s, rad; entropies in nats. Positions are in
the planar Earth-centred inertial frame; cells index the Earth-fixed polar grid. CSV files
are long format (one row per step and sensor/object) with one header row whose column
names carry their units in brackets; floats are written with ``repr`` (round-trip exact).
``to_csv(path, overwrite=False)`` writes atomically and refuses an existing file unless
``overwrite``, and an MCAP recording always.
"""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass, field

import numpy as np

from ssa.core.outcomes import GeoOutcome
from ssa.errors import InputError

#: per-sensor metric names of :class:`Metrics` (as in ``ssa.sim.loop.METRIC_NAMES``)
METRIC_NAMES = ("J", "c_obs", "n_obs_step", "n_obs_total", "n_fused_step", "n_decided", "missed", "false",
                "misclassified")
_METRIC_UNITS = {"J": "J [1]", "c_obs": "c_obs [1]"}
STATE_NAMES = {3: ("empty", "F", "G"), 2: ("empty", "object")}


def _write_rows(path, header: list[str], columns: list[np.ndarray], overwrite: bool) -> None:
    """Write equal-length 1-D columns under ``header`` to a CSV file, atomically.

    Refused (``InputError`` naming ``path``): an empty path, a directory, a missing parent
    directory, an existing file unless ``overwrite``, and, even with ``overwrite``, a file
    that is an MCAP recording (a query's own source, most likely)."""
    from ssa.io.files import atomic_output, check_data_output

    p = check_data_output(path, "path", overwrite=overwrite)
    try:
        with atomic_output(p) as tmp, open(tmp, "x", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(header)
            w.writerows(zip(*(np.asarray(c).tolist() for c in columns)))
    except OSError as exc:
        raise InputError(f"path: {os.fspath(path)!r} cannot be written ({exc.strerror or exc})") from None


@dataclass(frozen=True)
class CellSeries:
    """One cell's belief over time, per sensor.

    ``probabilities[s, k, j]`` = sensor ``sensor_ids[s]``'s P(X = j) after step
    ``steps[k]`` (time ``t_s[k]`` [s]); ``entropy[s, k]`` = -sum_j p ln p [nats]
    (recomputed from the recorded probabilities, 0 ln 0 = 0).
    """

    cell: int
    steps: np.ndarray  # (T,) int64
    t_s: np.ndarray  # (T,) [s]
    sensor_ids: np.ndarray  # (S',) int64
    probabilities: np.ndarray  # (S', T, K) float64
    entropy: np.ndarray  # (S', T) [nats]

    def sensor(self, sensor_id: int) -> tuple[np.ndarray, np.ndarray]:
        """(probabilities (T, K), entropy (T,)) of one sensor."""
        hit = np.flatnonzero(self.sensor_ids == sensor_id)
        if not len(hit):
            raise InputError(f"sensor_id: {sensor_id!r} is not in this series; expected one of "
                             f"{self.sensor_ids.tolist()}")
        return self.probabilities[hit[0]], self.entropy[hit[0]]

    def to_csv(self, path: str | os.PathLike, *, overwrite: bool = False) -> None:
        """Rows (step, t [s], sensor_id, cell, P(X=0) .. P(X=K-1), H [nat]) for every sensor and step."""
        S, T, K = self.probabilities.shape
        cols = [np.tile(self.steps, S), np.tile(self.t_s, S), np.repeat(self.sensor_ids, T), np.full(S * T, self.cell)]
        cols += [self.probabilities[:, :, j].reshape(-1) for j in range(K)]
        cols.append(self.entropy.reshape(-1))
        _write_rows(path, ["step", "t [s]", "sensor_id", "cell", *[f"P(X={j})" for j in range(K)], "H [nat]"], cols, overwrite)


@dataclass(frozen=True)
class CellActivity:
    """What each sensor did at one cell, per step.

    ``in_view[s, k]``: the cell was in sensor ``sensor_ids[s]``'s field of regard at step
    ``steps[k]``; ``looks[s, k]``: the state its own look saw there (-1: no look);
    ``decision[s, k]``: its decision for the cell after the step (-1: undecided).
    """

    cell: int
    steps: np.ndarray  # (T,)
    t_s: np.ndarray  # (T,) [s]
    sensor_ids: np.ndarray  # (S',)
    in_view: np.ndarray  # (S', T) bool
    looks: np.ndarray  # (S', T) int8
    decision: np.ndarray  # (S', T) int8

    def to_csv(self, path: str | os.PathLike, *, overwrite: bool = False) -> None:
        """Rows (step, t [s], sensor_id, cell, in_view, look, decision), -1 for none."""
        S, T = self.looks.shape
        _write_rows(path, ["step", "t [s]", "sensor_id", "cell", "in_view", "look", "decision"],
                    [np.tile(self.steps, S), np.tile(self.t_s, S), np.repeat(self.sensor_ids, T),
                     np.full(S * T, self.cell), self.in_view.reshape(-1).astype(np.int64), self.looks.reshape(-1),
                     self.decision.reshape(-1)], overwrite)


@dataclass(frozen=True)
class Metrics:
    """Per-step, per-sensor metrics of a run.

    ``arrays[name]`` is (T, S) for every name in :data:`METRIC_NAMES`: J (5.17) in
    [0, 1]; c_obs the observation cost used at the step; n_obs_step / n_obs_total own
    observations at the step / since the start; n_fused_step observations absorbed at the
    step (own and neighbours'); n_decided cells currently decided; missed, false,
    misclassified decision errors against the truth at the step. J and c_obs are
    float64, the counts int64. ``shared_cells`` (T,): cells holding several objects.
    """

    steps: np.ndarray  # (T,)
    t_s: np.ndarray  # (T,) [s]
    sensor_ids: np.ndarray  # (S,)
    arrays: dict[str, np.ndarray]
    shared_cells: np.ndarray  # (T,)

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.arrays[name]
        except KeyError:
            raise InputError(f"metric: {name!r}; expected one of {list(METRIC_NAMES)}") from None

    def to_csv(self, path: str | os.PathLike, *, overwrite: bool = False) -> None:
        """Rows (step, t [s], sensor_id, the nine metrics, shared_cells), one per step and sensor."""
        T, S = len(self.steps), len(self.sensor_ids)
        cols = [np.repeat(self.steps, S), np.repeat(self.t_s, S), np.tile(self.sensor_ids, T)]
        cols += [self.arrays[n].reshape(-1) for n in METRIC_NAMES]
        cols.append(np.repeat(self.shared_cells, S))
        _write_rows(path, ["step", "t [s]", "sensor_id", *[_METRIC_UNITS.get(n, n) for n in METRIC_NAMES],
                           "shared_cells"], cols, overwrite)


@dataclass(frozen=True)
class Tracks:
    """Positions over time of objects (from ``/ssa/truth``) or sensors (``/ssa/sensors``).

    ``r`` and ``v`` are inertial [km], [km/s], shape (M, T, 2); ``cells`` (M, T) the
    Earth-fixed cell of each object (-1 outside the domain; None for sensors); ``labels``
    (M,) 1 = F, 2 = G for objects (None for sensors); ``kinds`` "ground"/"space" for
    sensors (None for objects).
    """

    steps: np.ndarray  # (T,)
    t_s: np.ndarray  # (T,) [s]
    ids: np.ndarray  # (M,)
    r: np.ndarray  # (M, T, 2) inertial [km]
    v: np.ndarray  # (M, T, 2) inertial [km/s]
    labels: np.ndarray | None = None
    kinds: tuple[str, ...] | None = None
    cells: np.ndarray | None = None

    def to_csv(self, path: str | os.PathLike, *, overwrite: bool = False) -> None:
        """Rows (step, t [s], id, label or kind, x, y [km], vx, vy [km/s], cell), one per step and id."""
        M, T = len(self.ids), len(self.steps)
        cols = [np.tile(self.steps, M), np.tile(self.t_s, M), np.repeat(self.ids, T)]
        tag = np.repeat(self.labels, T) if self.labels is not None else np.repeat(np.array(self.kinds, dtype=object), T)
        cols.append(tag)
        cols += [self.r[:, :, 0].reshape(-1), self.r[:, :, 1].reshape(-1), self.v[:, :, 0].reshape(-1),
                 self.v[:, :, 1].reshape(-1)]
        header = ["step", "t [s]", "id", "label" if self.labels is not None else "kind", "x [km]", "y [km]",
                  "vx [km/s]", "vy [km/s]"]
        if self.cells is not None:
            cols.append(self.cells.reshape(-1))
            header.append("cell")
        _write_rows(path, header, cols, overwrite)


@dataclass(frozen=True)
class StepView:
    """Everything recorded at one step (dicts keyed by sensor id, arrays int64 cells)."""

    step: int
    t_s: float
    earth_angle_rad: float  # theta_E: fixed-frame angle = inertial angle - theta_E
    fields_of_regard: dict[int, np.ndarray]  # cells in each sensor's field of regard
    observed: dict[int, tuple[np.ndarray, np.ndarray]]  # (cells, values Y) of each sensor's own looks
    links: np.ndarray  # (P, 2) linked sensor-id pairs, a < b
    decisions: dict[int, tuple[np.ndarray, np.ndarray]]  # (decided cells, decisions) per sensor
    changed: dict[int, tuple[np.ndarray, np.ndarray]]  # (cells, new probabilities (M, K)) per sensor
    sensor_r: np.ndarray  # (S, 2) inertial [km]
    object_ids: np.ndarray  # (No,)
    object_labels: np.ndarray  # (No,) 1 = F, 2 = G
    object_r: np.ndarray  # (No, 2) inertial [km]
    object_v: np.ndarray  # (No, 2) inertial [km/s]
    object_cells: np.ndarray  # (No,) -1 outside the domain
    shared_cells: int
    metrics: dict[str, np.ndarray]  # name -> (S,)


@dataclass(frozen=True)
class SensorRow:
    """One sensor at the last recorded step (for the run summary)."""

    id: int
    kind: str
    name: str
    policy: str
    n_obs_total: int
    J: float
    n_decided: int
    missed: int
    false: int
    misclassified: int


@dataclass(frozen=True)
class ObjectRow(GeoOutcome):
    """One object's outcome (for the run summary): ``ssa.core.outcomes.GeoOutcome``. Times [s]; None: never."""


@dataclass(frozen=True)
class RunSummary:
    """The facts ``ssa-sim replay FILE`` prints."""

    path: str
    scenario_name: str
    scenario_source: str
    version: str
    seed: int | None
    status: str
    truncated: bool
    n_steps: int
    n_steps_planned: int
    first_step: int | None
    last_step: int | None
    step_s: float
    t_start_s: float | None
    t_end_s: float | None
    n_cells: int
    n_states: int
    n_rings: int
    n_sectors: int
    outcomes_source: str  # "summary" (the /ssa/summary topic) or "recomputed"
    sensors: list[SensorRow] = field(default_factory=list)
    objects: list[ObjectRow] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
