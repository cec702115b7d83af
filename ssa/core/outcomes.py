"""Outcomes: the true state of every cell, error counts, when each object was first seen
and first decided correctly; GEO orbits.

The one definition of the outcome rule, used by the simulation (``ssa.sim``) as it runs
and by the replay (``ssa.replay``) when it recomputes outcomes from a recording's
per-step truth, fields of regard and decisions (a truncated file has no summary).

After the step at time ``t`` [s], for every object inside the domain (cell >= 0):

- first view: the first ``t`` at which its cell is in some sensor's field of regard;
- first correct decision: the first ``t`` at which some sensor has decided its cell with
  the object's label (1 = F, 2 = G); the sensor credited is the lowest row (run order)
  among those correct at that step;
- per sensor: the first ``t`` at which that sensor's decision there is correct.

Times are NaN (never) until they happen; an object outside the domain (cell -1) is
neither seen nor decided. Pure functions: arrays in, new arrays out.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from orbits.constants import R_GEO
from ssa.core.outcome_kernels import error_counts_kernel, truth_of_cells_kernel
from ssa.core.records import ObjectOutcome

__all__ = ["FirstTimes", "GeoOutcome", "advance_first_times", "error_counts", "is_geo", "no_first_times",
           "outcome_records", "truth_of_cells"]


def is_geo(a_km, e, *, tol_km: float = 50.0, e_max: float = 1e-3) -> np.ndarray:
    """True for near-circular orbits within ``tol_km`` of the geosynchronous radius; (No,) bool."""
    return (np.abs(np.asarray(a_km, dtype=float) - R_GEO) <= tol_km) & (np.asarray(e, dtype=float) <= e_max)


@dataclass(frozen=True)
class GeoOutcome(ObjectOutcome):
    """An object's outcome and whether its orbit is geosynchronous (a row of the run summaries)."""

    geo: bool


class FirstTimes(NamedTuple):
    """The outcome rule's state: first times [s] (NaN: not yet) per object (No,) and sensor row (S,)."""

    first_view: np.ndarray  # (No,) float64
    first_correct: np.ndarray  # (No,) float64
    first_correct_row: np.ndarray  # (No,) int64 sensor row credited with the first correct decision, -1 none
    first_correct_by: np.ndarray  # (No, S) float64, each sensor's first correct decision


def no_first_times(n_objects: int, n_sensors: int) -> FirstTimes:
    """The state before the first step: nothing seen, nothing decided."""
    return FirstTimes(np.full(n_objects, np.nan), np.full(n_objects, np.nan), np.full(n_objects, -1, np.int64),
                      np.full((n_objects, n_sensors), np.nan))


def advance_first_times(times: FirstTimes, t: float, object_cells, labels, in_view, decided,
                        decision) -> FirstTimes:
    """``times`` after the step at ``t`` [s] (the rule of the module doc); ``times`` is not changed.

    object_cells (No,) int (-1 outside the domain); labels (No,) 1 = F, 2 = G; in_view
    (S, N) bool fields of regard at the step; decided (S, N) bool and decision (S, N)
    int states after the step.
    """
    object_cells = np.asarray(object_cells)
    if not len(object_cells):
        return times
    inside = object_cells >= 0
    c = np.where(inside, object_cells, 0)
    seen = inside & in_view[:, c].any(axis=0)
    correct = decided[:, c] & (decision[:, c] == np.asarray(labels)[None, :]) & inside[None, :]
    first_view = times.first_view.copy()
    first_view[np.isnan(first_view) & seen] = t
    by = times.first_correct_by.copy()
    by[correct.T & np.isnan(by)] = t
    first_correct, row = times.first_correct.copy(), times.first_correct_row.copy()
    new = np.isnan(first_correct) & correct.any(axis=0)
    if new.any():
        first_correct[new] = t
        row[new] = np.argmax(correct[:, new], axis=0)  # the lowest sensor row that is correct
    return FirstTimes(first_view, first_correct, row, by)


def outcome_records(object_ids, labels, times: FirstTimes, sensor_ids) -> list[ObjectOutcome]:
    """One :class:`~ssa.core.records.ObjectOutcome` per object (None where a time is NaN)."""
    sensor_ids = np.asarray(sensor_ids)
    out = []
    for i, oid in enumerate(np.asarray(object_ids).tolist()):
        fv, fc, row = times.first_view[i], times.first_correct[i], int(times.first_correct_row[i])
        out.append(ObjectOutcome(
            id=int(oid), label=int(labels[i]), first_view_s=None if np.isnan(fv) else float(fv),
            first_correct_s=None if np.isnan(fc) else float(fc),
            first_correct_sensor=None if row < 0 else int(sensor_ids[row])))
    return out


def truth_of_cells(object_cells: np.ndarray, object_ids: np.ndarray, object_labels: np.ndarray,
                   n_cells: int) -> tuple[np.ndarray, int]:
    """True state of every cell (N,) int8 and the number of cells holding several objects.

    A cell is 0 (empty) unless an object is inside; it takes the label (1 = F, 2 = G) of
    the object inside. Several objects in one cell break the seed's one-object-per-cell
    assumption; the rule is then deterministic: the object with the **smallest id**
    decides the cell's state. Objects outside the domain (cell -1) are ignored.
    """
    truth = np.zeros(n_cells, dtype=np.int8)
    cells = np.asarray(object_cells)
    if not cells.size:
        return truth, 0
    shared = truth_of_cells_kernel(cells, np.asarray(object_ids), np.asarray(object_labels), truth,
                                   np.empty(n_cells, dtype=np.int64), np.zeros(n_cells, dtype=np.int64))
    return truth, int(shared)


def error_counts(decided: np.ndarray, decision: np.ndarray, truth: np.ndarray):
    """Missed, false and misclassified counts per sensor (S,) for maps (S, N) against truth (N,)."""
    decided = np.asarray(decided)
    out = np.empty((3, decided.shape[0]), dtype=np.int64)
    error_counts_kernel(decided, np.asarray(decision), np.asarray(truth), out)
    return out[0], out[1], out[2]
