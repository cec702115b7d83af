"""Per-run tracking series for ``SimulationResult.extra["tracking"]`` (docs/tracking.md):
looks, tracks, measurements, RMSE and custody per step, and the confirmed tracks'
position errors pooled over the run, summed from the loop's
``TrackingStep`` records (``ssa.sim.tracking``)."""

from __future__ import annotations

import numpy as np

from ssa.track.records import TrackingStep
from ssa.track.tracks import CONFIRMED, LOST


def custody_shares(totals: dict) -> tuple[np.ndarray, np.ndarray]:
    """Per object (No,) of a run's tracking totals (``SimulationResult.extra["tracking"]``): the
    share of the steps from its first track on in which it was in custody (0 without a first
    track), and whether it had a first track (bool)."""
    since = np.asarray(totals["steps_since_first_track"], dtype=float)
    return np.asarray(totals["custody_steps"], dtype=float) / np.maximum(since, 1.0), since > 0


class TrackingTotals:
    """Per-step tracking series (T, S) and per-object custody counts of one run, for
    ``SimulationResult.extra`` (flat in memory per object)."""

    def __init__(self, n_steps: int, n_sensors: int, object_ids: np.ndarray):
        No = len(object_ids)
        self.object_ids = object_ids
        self.track_looks = np.zeros((n_steps, n_sensors), dtype=np.int64)
        self.search_looks = np.zeros((n_steps, n_sensors), dtype=np.int64)
        self.n_tracks = np.zeros((n_steps, n_sensors), dtype=np.int64)
        self.n_measurements = np.zeros(n_steps, dtype=np.int64)
        self.rmse_km = np.full(n_steps, np.nan)
        self._errors: list[np.ndarray] = []  # [km] confirmed tracks with an object, one array per step
        self.in_custody = np.zeros(n_steps, dtype=np.int64)
        self.first_track_s = np.full(No, np.nan)
        self.custody_steps = np.zeros(No, dtype=np.int64)
        self.steps_since_first = np.zeros(No, dtype=np.int64)
        self._n = 0

    def add(self, k: int, t_s: float, step: TrackingStep) -> None:
        tr = step.tracks
        self.track_looks[k] = step.track_looks
        self.search_looks[k] = step.search_looks
        live = tr.status != LOST
        self.n_tracks[k] = np.bincount(tr.sensor[live], minlength=self.n_tracks.shape[1])
        self.n_measurements[k] = len(step.measurements)
        ok = np.isfinite(step.position_sq_error) & (tr.status == CONFIRMED)
        if ok.any():
            self.rmse_km[k] = float(np.sqrt(step.position_sq_error[ok].mean()))
            self._errors.append(np.sqrt(step.position_sq_error[ok]))
        tracked = np.isin(self.object_ids, tr.object_id[live & (tr.object_id >= 0)])
        first = tracked & np.isnan(self.first_track_s)
        self.first_track_s[first] = t_s
        since = ~np.isnan(self.first_track_s)
        self.steps_since_first += since
        self.custody_steps += step.custody & since
        self.in_custody[k] = int(step.custody.sum())
        self._n = k + 1

    def as_dict(self) -> dict:
        """The series (T, ...) and per-object counts; ``error_median_km``: the median position
        error [km] over every confirmed track-step with an object (None without one), which a
        few wild tracks cannot move the way they move a step's RMSE."""
        n = self._n
        errors = np.concatenate(self._errors) if self._errors else np.empty(0)
        return {
            "track_looks": self.track_looks[:n], "search_looks": self.search_looks[:n],
            "n_tracks": self.n_tracks[:n], "n_measurements": self.n_measurements[:n], "rmse_km": self.rmse_km[:n],
            "in_custody": self.in_custody[:n], "first_track_s": self.first_track_s,
            "custody_steps": self.custody_steps, "steps_since_first_track": self.steps_since_first,
            "error_median_km": float(np.median(errors)) if len(errors) else None,
        }
