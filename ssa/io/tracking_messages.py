"""Encoding of the search-and-track topics ``/ssa/measurements`` and ``/ssa/tracks``
(``ssa.io.schemas.TRACKING_SPEC``; docs/recording.md), written only with tracking on."""

from __future__ import annotations

import numpy as np

from ssa.io.schemas import MESSAGES

_Measurements, _SensorMeasurements = MESSAGES["Measurements"], MESSAGES["SensorMeasurements"]
_Tracks, _SensorTracks = MESSAGES["Tracks"], MESSAGES["SensorTracks"]


def _b(a, dtype: str) -> bytes:
    return np.ascontiguousarray(a, dtype=dtype).tobytes()


def _bounds(rows: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Stable order of ``rows`` (M,) by sensor row and the (n + 1,) start of each sensor's run."""
    order = np.argsort(rows, kind="stable")
    return order, np.searchsorted(rows[order], np.arange(n + 1))


def measurements_payload(step: int, t_s: float, tracking, sensor_ids: np.ndarray, object_ids: np.ndarray,
                         sigmas: np.ndarray) -> bytes:
    """The /ssa/measurements message of one step: each sensor's own measurements.

    ``tracking``: the step's ``ssa.track.records.TrackingStep``; ``sigmas`` (S, 2): range
    [km] and bearing [rad] noise per sensor.
    """
    m = tracking.measurements
    S = len(sensor_ids)
    order, bounds = _bounds(np.asarray(m.taker, dtype=np.int64), S)
    sensors = []
    for s in range(S):
        sel = order[bounds[s]:bounds[s + 1]]
        pos = m.sensor_r[sel[0]] if len(sel) else (np.nan, np.nan)
        sensors.append(_SensorMeasurements(
            id=int(sensor_ids[s]), x_km=float(pos[0]), y_km=float(pos[1]), range_sigma_km=float(sigmas[s, 0]),
            bearing_sigma_rad=float(sigmas[s, 1]), kind=_b(m.kind[sel], "u1"), cells=_b(m.cell[sel], "<i4"),
            object_ids=_b(object_ids[m.object_index[sel]], "<i4"), range_km=_b(m.z[sel, 0], "<f8"),
            bearing_rad=_b(m.z[sel, 1], "<f8")))
    return _Measurements(step=step, t_s=t_s, sensors=sensors).SerializeToString(deterministic=True)


def tracks_payload(step: int, t_s: float, tracking, sensor_ids: np.ndarray) -> bytes:
    """The /ssa/tracks message of one step: each sensor's tracks after the update."""
    tr = tracking.tracks
    S = len(sensor_ids)
    order, bounds = _bounds(np.asarray(tr.sensor, dtype=np.int64), S)
    sensors = []
    for s in range(S):
        sel = order[bounds[s]:bounds[s + 1]]
        sensors.append(_SensorTracks(
            id=int(sensor_ids[s]), track_ids=_b(tr.ids[sel], "<i4"), object_ids=_b(tr.object_id[sel], "<i4"),
            status=_b(tr.status[sel], "u1"), state=_b(tr.x[sel], "<f8"), covariance=_b(tr.P[sel], "<f8"),
            cells=_b(tr.cell[sel], "<i4"), n_search_looks=int(tracking.search_looks[s]),
            n_track_looks=int(tracking.track_looks[s]), n_associated=int(tracking.associated[s])))
    return _Tracks(step=step, t_s=t_s, sensors=sensors, custody=_b(tracking.custody, "u1")).SerializeToString(
        deterministic=True)
