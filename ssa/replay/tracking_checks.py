"""Value checks of the tracking topics read by :mod:`ssa.replay.tracking`: what the writer
never records is damage (``RecordingError`` through ``rec._bad``, naming the topic)."""

from __future__ import annotations

import numpy as np

from ssa.track.records import TRACK_LOOK

__all__ = ["MAX_STATE", "check_values"]

#: no recorded track state goes beyond this (km, km/s): a track is lost once its estimate
#: leaves the domain's Earth orbits (ssa.track.tracks.escaped)
MAX_STATE = 1e9


def check_values(rec, tracks, meas) -> None:
    """Raise for what the writer never records in ``tracks`` (``TrackRows``) and ``meas``
    (``MeasurementRows``) of recording ``rec``: a non-finite or absurd track state, a track
    id twice at one step, a covariance that is not positive definite, an object id the run
    does not have, a measurement kind other than search (0) or track (1), a non-finite
    bearing or sensor position, a sigma that is not > 0, a range that is NaN though measured."""
    known = np.append(np.asarray(rec.object_ids, dtype=np.int64), -1)
    if len(tracks):
        if not (np.isfinite(tracks.state).all() and np.isfinite(tracks.covariance).all()):
            raise rec._bad("/ssa/tracks: a state or covariance that is not finite")
        if np.abs(tracks.state).max() > MAX_STATE:
            raise rec._bad(f"/ssa/tracks: a state component beyond {MAX_STATE:g} (km or km/s)")
        key = tracks.pos * (1 << 32) + tracks.track_ids
        if len(np.unique(key)) != len(key):
            raise rec._bad("/ssa/tracks: a track id twice at one step (ids are unique in a run)")
        try:
            np.linalg.cholesky(tracks.covariance)
        except np.linalg.LinAlgError:
            raise rec._bad("/ssa/tracks: a covariance that is not positive definite") from None
        if not np.isin(tracks.object_ids, known).all():
            raise rec._bad("/ssa/tracks: an object id the run does not have")
    if len(meas):
        ranged = np.isfinite(meas.range_sigma_km)
        sigmas_ok = (((meas.range_sigma_km > 0) | np.isposinf(meas.range_sigma_km)).all()
                     and (np.isfinite(meas.bearing_sigma_rad) & (meas.bearing_sigma_rad > 0)).all())
        if not (sigmas_ok and np.isfinite(meas.sensor_r).all()):
            raise rec._bad("/ssa/measurements: a sensor position that is not finite, or a sigma that is not > 0 "
                           "(a range sigma may be inf: angles only)")
        if (meas.kind.max() > TRACK_LOOK or not np.isfinite(meas.bearing_rad).all()
                or not np.isfinite(meas.range_km[ranged]).all()):
            raise rec._bad("/ssa/measurements: a kind other than 0 (search) or 1 (track), a bearing that is not "
                           "finite, or a measured range that is not")
        if not np.isin(meas.object_ids, known).all() or meas.cells.min() < -1 or meas.cells.max() >= rec.n_cells:
            raise rec._bad("/ssa/measurements: an object id the run does not have or a cell outside the grid")
