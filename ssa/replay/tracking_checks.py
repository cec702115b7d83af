"""Value checks of the tracking topics read by :mod:`ssa.replay.tracking`: what the writer
never records is damage (``RecordingError`` through ``rec._bad``, naming the topic)."""

from __future__ import annotations

import numpy as np

from ssa.track.records import TRACK_LOOK
from ssa.track.tracks import LOST

__all__ = ["MAX_STATE", "check_values"]

#: no recorded track state goes beyond this (km, km/s): a track is lost once its estimate
#: leaves the domain's Earth orbits (ssa.track.tracks.escaped)
MAX_STATE = 1e9


def _first(rec, topic: str, bad: np.ndarray, rows, steps: np.ndarray, what: str, value) -> None:
    """Raise naming ``topic``, the step, sensor and value of the first row where ``bad`` (R,) holds."""
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise rec._bad(f"{topic} at step {int(steps[rows.pos[i]])}, sensor {int(rows.sensor_ids[i])}: {what} "
                       f"(got {value(i)})")


def check_values(rec, tracks, meas, steps: np.ndarray) -> None:
    """Raise for what the writer never records in ``tracks`` (``TrackRows``) and ``meas``
    (``MeasurementRows``) of recording ``rec`` (``steps``: the step number of each row
    position), naming the first offending row: a track state that is not finite or beyond
    :data:`MAX_STATE`, a covariance that is not finite, not symmetric or not positive definite, a track id
    twice at one step, an object id the run does not have, a cell outside the grid, a
    status above lost (2); a measurement kind other than search (0) or track (1), a
    non-finite bearing, sensor position or measured range, a sigma that is not > 0 (a range
    sigma may be inf: angles only)."""
    known = np.append(np.asarray(rec.object_ids, dtype=np.int64), -1)
    t, m, N = tracks, meas, rec.n_cells
    if len(t):
        T = "/ssa/tracks"
        _first(rec, T, ~np.isfinite(t.state).all(axis=1) | (np.abs(t.state) > MAX_STATE).any(axis=1), t, steps,
               f"a state that is not finite or beyond {MAX_STATE:g} (km, km/s)",
               lambda i: f"track {t.track_ids[i]}: {t.state[i].tolist()}")
        _first(rec, T, ~np.isfinite(t.covariance).all(axis=(1, 2)), t, steps, "a covariance that is not finite",
               lambda i: f"track {t.track_ids[i]}")
        skew = np.abs(t.covariance - np.swapaxes(t.covariance, 1, 2)).max(axis=(1, 2))
        scale = np.abs(t.covariance).max(axis=(1, 2))
        _first(rec, T, skew > 1e-9 * scale, t, steps, "a covariance that is not symmetric (the filter writes P = P^T)",
               lambda i: f"track {t.track_ids[i]}, largest |P - P^T| {float(skew[i])!r}")
        _first(rec, T, t.status > LOST, t, steps, "a status above 2 (lost)", lambda i: int(t.status[i]))
        _first(rec, T, (t.cells < -1) | (t.cells >= N), t, steps, f"a cell outside the grid (0..{N - 1}, -1 none)",
               lambda i: int(t.cells[i]))
        _first(rec, T, ~np.isin(t.object_ids, known), t, steps, "an object id the run does not have",
               lambda i: int(t.object_ids[i]))
        key = t.pos * (1 << 32) + t.track_ids
        order = np.argsort(key, kind="stable")
        twice = np.zeros(len(t), bool)
        twice[order[1:][np.diff(key[order]) == 0]] = True
        _first(rec, T, twice, t, steps, "a track id twice at one step (ids are unique in a run)",
               lambda i: int(t.track_ids[i]))
        try:
            np.linalg.cholesky(t.covariance)  # the usual case: all positive definite, one call
        except np.linalg.LinAlgError:
            lowest = np.linalg.eigvalsh(t.covariance).min(axis=1)
            _first(rec, T, ~(lowest > 0), t, steps, "a covariance that is not positive definite",
                   lambda i: f"track {t.track_ids[i]}, smallest eigenvalue {float(lowest[i])!r}")
            raise rec._bad(f"{T}: a covariance that is not positive definite") from None
    if len(m):
        M = "/ssa/measurements"
        _first(rec, M, m.kind > TRACK_LOOK, m, steps, "a kind other than 0 (search) or 1 (track)",
               lambda i: int(m.kind[i]))
        _first(rec, M, ~np.isfinite(m.bearing_rad) | (np.isfinite(m.range_sigma_km) & ~np.isfinite(m.range_km)), m,
               steps, "a bearing, or a measured range, that is not finite",
               lambda i: f"range {m.range_km[i]!r} km, bearing {m.bearing_rad[i]!r} rad")
        _first(rec, M, ~np.isfinite(m.sensor_r).all(axis=1), m, steps, "a sensor position that is not finite",
               lambda i: m.sensor_r[i].tolist())
        _first(rec, M, ~((m.range_sigma_km > 0) | np.isposinf(m.range_sigma_km))
               | ~(np.isfinite(m.bearing_sigma_rad) & (m.bearing_sigma_rad > 0)), m, steps,
               "a sigma that is not > 0 (a range sigma may be inf: angles only)",
               lambda i: f"range sigma {m.range_sigma_km[i]!r} km, bearing sigma {m.bearing_sigma_rad[i]!r} rad")
        _first(rec, M, ~np.isin(m.object_ids, known), m, steps, "an object id the run does not have",
               lambda i: int(m.object_ids[i]))
        _first(rec, M, (m.cells < -1) | (m.cells >= N), m, steps, f"a cell outside the grid (0..{N - 1})",
               lambda i: int(m.cells[i]))
