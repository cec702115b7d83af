"""Search and track in a recording: the ``/ssa/tracks`` and ``/ssa/measurements`` topics as arrays.

A run with ``[tracking] enabled = true`` writes two more topics (``ssa.io.schemas.TRACKING_SPEC``);
these functions read them through the recording's index (the one MCAP reader,
``ssa.io.mcap_reader``) and judge the tracks against ``/ssa/truth``. Docs: ``docs/replay.md``.

    from ssa.replay import open_recording
    from ssa.replay.tracking import has_tracking, tracking_data, track_errors, nees, custody_timeline, looks

    rec = open_recording("run.mcap")
    has_tracking(rec) -> bool
    tracking_data(rec) -> TrackingData: every step's tracks (long rows), looks, custody; measurement rows
    track_errors(rec) -> TrackErrors: position error of each track row against its object, 3-sigma bounds
    nees(rec) -> Nees: NEES per track row (4-state, against truth position and velocity); the mean over the
        confirmed tracks at each step with the chi-square 95 % band of a mean of that many values
    custody_timeline(rec) -> Custody: (T, No) bool and the fraction of time in custody after the first track
    looks(rec) -> Looks: search and track looks (T, S) per step and sensor, measurements associated
    summary_lines(rec) -> list[str]: the looks, tracks and custody lines of ``ssa-sim replay``

A recording without the tracking topics raises :class:`ssa.errors.InputError` naming the
file; a damaged tracking message a :class:`ssa.replay.RecordingError`. Results are cached
on the recording. Units: s, km, km/s; states inertial (x, y, vx, vy).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from google.protobuf.message import DecodeError

from ssa.core.outcomes import is_geo
from ssa.errors import InputError
from ssa.io.schemas import MESSAGES, TRACKING_TOPICS, full_name
from ssa.io.text import budget_text, tracking_lines
from ssa.replay.index import RecordingError, guarded
from ssa.replay.tracking_checks import check_values
from ssa.track.consistency import average_interval

__all__ = ["TRACKING_TOPIC_NAMES", "STATUS_NAMES", "TrackRows", "MeasurementRows", "TrackingData", "TrackErrors",
           "Nees", "Custody", "Looks", "has_tracking", "require_tracking", "tracking_data", "track_errors", "nees",
           "custody_timeline", "looks", "tracks_channel_id", "message_tracks", "summary_lines"]

TRACKING_TOPIC_NAMES = tuple(TRACKING_TOPICS)
#: track status codes of /ssa/tracks
STATUS_NAMES = {0: "tentative", 1: "confirmed", 2: "lost"}
TENTATIVE, CONFIRMED, LOST = 0, 1, 2


@dataclass(frozen=True)
class TrackRows:
    """Every track at every step, one row each (R rows, in step then sensor order)."""

    pos: np.ndarray  # (R,) int64 position of the row's step in TrackingData.steps
    t_s: np.ndarray  # (R,) [s]
    sensor_ids: np.ndarray  # (R,) int64 owner
    track_ids: np.ndarray  # (R,) int64
    object_ids: np.ndarray  # (R,) int64 true object of the last associated measurement, -1 none
    status: np.ndarray  # (R,) uint8 0 tentative, 1 confirmed, 2 lost
    state: np.ndarray  # (R, 4) inertial x, y [km], vx, vy [km/s]
    covariance: np.ndarray  # (R, 4, 4)
    cells: np.ndarray  # (R,) int64 predicted cell, -1 outside the domain

    def __len__(self) -> int:
        return len(self.track_ids)


@dataclass(frozen=True)
class MeasurementRows:
    """Every measurement of the run (M rows, in step then taker order)."""

    pos: np.ndarray  # (M,) int64 step position in TrackingData.steps
    t_s: np.ndarray  # (M,) [s]
    sensor_ids: np.ndarray  # (M,) taker
    kind: np.ndarray  # (M,) uint8 0 search look, 1 track look
    cells: np.ndarray  # (M,) looked cell
    object_ids: np.ndarray  # (M,) true object measured
    range_km: np.ndarray  # (M,) NaN for angles only
    bearing_rad: np.ndarray  # (M,) inertial bearing from the sensor
    sensor_r: np.ndarray  # (M, 2) inertial position of the taker [km]
    range_sigma_km: np.ndarray  # (M,) inf: angles only
    bearing_sigma_rad: np.ndarray  # (M,)

    def __len__(self) -> int:
        return len(self.kind)


@dataclass(frozen=True)
class TrackingData:
    """The tracking topics of a recording: steps (T,) that have a /ssa/tracks message."""

    steps: np.ndarray  # (T,) step numbers
    t_s: np.ndarray  # (T,) [s]
    truth_pos: np.ndarray  # (T,) position of each step in the recording's steps (rec.steps, truth_tracks)
    sensor_ids: np.ndarray  # (S,)
    object_ids: np.ndarray  # (No,) /ssa/config order
    tracks: TrackRows
    search_looks: np.ndarray  # (T, S) cells observed
    track_looks: np.ndarray  # (T, S) measurements pointed at own tracks
    associated: np.ndarray  # (T, S) measurements associated with the sensor's tracks (own and neighbours')
    custody: np.ndarray  # (T, No) bool: some track holds the object within 3 sigma
    measurements: MeasurementRows

    def at(self, pos: int) -> np.ndarray:
        """Row indices of the tracks at step position ``pos`` (0..T-1: an index of ``steps``,
        not a step number; InputError otherwise)."""
        if isinstance(pos, (bool, np.bool_)) or not isinstance(pos, (int, np.integer)) \
                or not 0 <= pos < len(self.steps):
            raise InputError(f"pos: {pos!r}; expected a step position 0..{len(self.steps) - 1} (an index of "
                             "steps, whose numbers are those of the /ssa/tracks messages)")
        lo, hi = np.searchsorted(self.tracks.pos, [pos, pos + 1])
        return np.arange(lo, hi)


@dataclass(frozen=True)
class TrackErrors:
    """Each track row against its object's true position (NaN where the track has no object)."""

    rows: TrackRows
    has_object: np.ndarray  # (R,) bool: the object id is one of the recording's objects
    error: np.ndarray  # (R, 2) estimate - truth, x and y [km]
    error_km: np.ndarray  # (R,) |error| [km]
    sigma_xy: np.ndarray  # (R, 2) sqrt of the covariance's x and y variances [km]
    sigma_r: np.ndarray  # (R,) radial sigma sqrt(P_xx + P_yy) [km]

    @property
    def bound_xy(self) -> np.ndarray:
        """(R, 2) 3-sigma bounds along x and y [km]."""
        return 3.0 * self.sigma_xy

    @property
    def bound_r(self) -> np.ndarray:
        """(R,) 3-sigma radial bound 3 sqrt(trace P_pos) [km]."""
        return 3.0 * self.sigma_r


@dataclass(frozen=True)
class Nees:
    """NEES of the 4-state per track row, and the mean over the confirmed tracks at each step."""

    rows: TrackRows
    value: np.ndarray  # (R,) e^T P^-1 e, NaN for rows without an object
    t_s: np.ndarray  # (T,) [s]
    mean_confirmed: np.ndarray  # (T,) mean NEES of the confirmed tracks with an object, NaN with none
    n_confirmed: np.ndarray  # (T,) int64 how many
    band: np.ndarray  # (T, 2) chi-square 95 % interval of a mean of n_confirmed 4-dof values (NaN with none)
    dof: int = 4


@dataclass(frozen=True)
class Custody:
    """Which objects some track holds within 3 sigma, per step."""

    t_s: np.ndarray  # (T,) [s]
    object_ids: np.ndarray  # (No,)
    labels: np.ndarray  # (No,) 1 = F, 2 = G
    geo: np.ndarray  # (No,) bool: a GEO orbit
    in_custody: np.ndarray  # (T, No) bool
    tracked: np.ndarray  # (T, No) bool: some live (not lost) track is on the object
    first_track_s: np.ndarray  # (No,) time of the first live track on the object [s], NaN never
    fraction: np.ndarray  # (No,) steps in custody / steps from the first track on (inclusive), NaN never tracked


@dataclass(frozen=True)
class Looks:
    """Looks per step and sensor."""

    t_s: np.ndarray  # (T,) [s]
    sensor_ids: np.ndarray  # (S,)
    search: np.ndarray  # (T, S) search looks (cells observed)
    track: np.ndarray  # (T, S) track looks
    associated: np.ndarray  # (T, S) measurements associated with the sensor's tracks
    measurements: np.ndarray  # (T, S) measurements taken by the sensor


def _channels(rec) -> dict[str, int]:
    """Tracking topic -> channel id of the file (only those present)."""
    out = {}
    for cid, ch in rec.channels.items():
        if ch.topic in TRACKING_TOPICS:
            if ch.topic in out:
                raise RecordingError(f"{rec.path}: two channels on topic {ch.topic}; expected one")
            want = full_name(TRACKING_TOPICS[ch.topic])
            if (ch.schema_name, ch.message_encoding) != (want, "protobuf"):
                raise RecordingError(f"{rec.path}: channel {ch.topic} has schema {ch.schema_name!r} "
                                     f"({ch.message_encoding or 'no'} encoding); expected {want} (protobuf)")
            out[ch.topic] = cid
    return out


def has_tracking(rec) -> bool:
    """True when the recording holds the tracking topics (a run with ``[tracking] enabled = true``)."""
    return set(_channels(rec)) == set(TRACKING_TOPICS)


def require_tracking(rec) -> None:
    """InputError naming the recording unless it has the tracking topics."""
    if not has_tracking(rec):
        raise InputError(f"{rec.path}: the recording has no tracking topics ({', '.join(TRACKING_TOPICS)}); "
                         "record a run with --set tracking.enabled=true")


def tracks_channel_id(rec) -> int | None:
    """The channel id of ``/ssa/tracks`` in a recording with tracking, else None."""
    return _channels(rec)["/ssa/tracks"] if has_tracking(rec) else None


def message_tracks(rec, data: bytes) -> tuple[int, list[tuple]]:
    """A ``/ssa/tracks`` payload as (step, per sensor (id, track_ids (T,), status (T,), state (T, 4),
    covariance (T, 4, 4))), checked (RecordingError naming the file if damaged)."""
    try:
        msg = MESSAGES["Tracks"].FromString(data)
    except DecodeError:
        raise RecordingError(f"{rec.path}: damaged recording: a /ssa/tracks message does not decode") from None
    out = []
    for s in msg.sensors:
        w = f"/ssa/tracks at step {msg.step}, sensor {s.id}"
        tid = _arr(rec, s, "track_ids", "<i4", None, w)
        n = tid.size
        out.append((int(s.id), tid, _arr(rec, s, "status", "u1", n, w), _arr(rec, s, "state", "<f8", n, w, 4)
                    .reshape(n, 4), _arr(rec, s, "covariance", "<f8", n, w, 16).reshape(n, 4, 4)))
    return int(msg.step), out


def _messages(rec, topic: str, cid: int, lts: np.ndarray):
    """(i, message) of ``topic`` at each log time in ``lts`` (present in its index), in file order."""
    mf = rec._f
    if not len(lts):  # no step holds the topic (a file cut before its first one)
        return
    lt, ch, off = mf.tables[cid]
    rows = np.searchsorted(lt, lts)
    order = np.lexsort((off[rows], ch[rows]))
    cls = MESSAGES[TRACKING_TOPICS[topic]]
    for i in order.tolist():
        r = int(rows[i])
        _seq, data = mf.message(int(ch[r]), int(off[r]), cid, int(lt[r]))
        yield i, cls.FromString(data)


def _arr(rec, entry, field: str, dtype: str, n: int | None, where: str, width: int = 1) -> np.ndarray:
    """The packed array ``field`` of ``entry``, checked to hold ``n`` rows of ``width`` values."""
    raw = getattr(entry, field)
    size = np.dtype(dtype).itemsize * width
    if len(raw) % size or (n is not None and len(raw) != n * size):
        rows = "whole rows" if n is None else f"{n} rows"
        raise RecordingError(f"{rec.path}: damaged recording: {where}: {field} holds {len(raw)} bytes; "
                             f"expected {rows} of {size} bytes")
    return np.frombuffer(raw, dtype)


@guarded("reading the tracking topics")
def tracking_data(rec) -> TrackingData:
    """The tracking topics as arrays (cached on the recording); see :class:`TrackingData`."""
    if "tracking" in rec._cache:
        return rec._cache["tracking"]
    require_tracking(rec)
    chans = _channels(rec)
    empty = np.empty(0, np.int64)
    tab = {t: rec._f.tables.get(c, (empty,) * 3)[0] for t, c in chans.items()}
    # the recording's present steps that also hold both tracking messages: the writer puts
    # both at every step, so a step without one is damage (a cut file may end between them)
    keep = np.isin(rec._lt, tab["/ssa/tracks"]) & np.isin(rec._lt, tab["/ssa/measurements"])
    lacking = np.flatnonzero(~keep)
    if rec.truncated:
        lacking = lacking[lacking != len(keep) - 1]
    if len(lacking):
        k = int(lacking[0])
        which = [t for t in ("/ssa/tracks", "/ssa/measurements") if not np.isin(rec._lt[k], tab[t])]
        raise rec._bad(f"step {int(rec.steps[k])} has no {' and no '.join(which)} message "
                       f"({len(lacking)} step(s) lack one); a run with tracking writes both at every step")
    truth_pos = np.flatnonzero(keep)
    lts = rec._lt[truth_pos]
    T, S, No = len(lts), len(rec.sensor_ids), len(rec.object_ids)
    sids = rec.sensor_ids.tolist()
    looks_arr = np.zeros((3, T, S), dtype=np.int64)
    custody = np.zeros((T, No), dtype=bool)
    tparts: list[list] = [[] for _ in range(T)]
    mparts: list[list] = [[] for _ in range(T)]
    steps = rec.steps[truth_pos]
    for i, msg in _messages(rec, "/ssa/tracks", chans["/ssa/tracks"], lts):
        if msg.step != steps[i]:
            raise rec._bad(f"/ssa/tracks says step {msg.step} at the log time of step {int(steps[i])}")
        if [s.id for s in msg.sensors] != sids:
            raise rec._bad(f"/ssa/tracks at step {msg.step} lists sensors {[s.id for s in msg.sensors]}; "
                           f"expected {sids}")
        custody[i] = _arr(rec, msg, "custody", "u1", No, f"/ssa/tracks at step {msg.step}") > 0
        for j, s in enumerate(msg.sensors):
            w = f"/ssa/tracks at step {msg.step}, sensor {s.id}"
            tid = _arr(rec, s, "track_ids", "<i4", None, w)
            n = tid.size
            tparts[i].append((s.id, tid, _arr(rec, s, "object_ids", "<i4", n, w),
                              _arr(rec, s, "status", "u1", n, w),
                              _arr(rec, s, "state", "<f8", n, w, 4),
                              _arr(rec, s, "covariance", "<f8", n, w, 16),
                              _arr(rec, s, "cells", "<i4", n, w)))
            looks_arr[:, i, j] = (s.n_search_looks, s.n_track_looks, s.n_associated)
    for i, msg in _messages(rec, "/ssa/measurements", chans["/ssa/measurements"], lts):
        if msg.step != steps[i]:
            raise rec._bad(f"/ssa/measurements says step {msg.step} at the log time of step {int(steps[i])}")
        if [s.id for s in msg.sensors] != sids:
            raise rec._bad(f"/ssa/measurements at step {msg.step} lists sensors {[s.id for s in msg.sensors]}")
        for s in msg.sensors:
            w = f"/ssa/measurements at step {msg.step}, sensor {s.id}"
            kind = _arr(rec, s, "kind", "u1", None, w)
            n = kind.size
            mparts[i].append((s.id, kind, _arr(rec, s, "cells", "<i4", n, w),
                              _arr(rec, s, "object_ids", "<i4", n, w),
                              _arr(rec, s, "range_km", "<f8", n, w),
                              _arr(rec, s, "bearing_rad", "<f8", n, w),
                              (s.x_km, s.y_km), s.range_sigma_km, s.bearing_sigma_rad))
    t_s = rec.t_s[truth_pos].astype(np.float64)
    tracks = _track_rows(tparts, t_s)
    meas = _measurement_rows(mparts, t_s)
    check_values(rec, tracks, meas, steps)
    out = TrackingData(steps=steps.copy(), t_s=t_s, truth_pos=truth_pos,
                       sensor_ids=rec.sensor_ids.copy(), object_ids=rec.object_ids.copy(), tracks=tracks,
                       search_looks=looks_arr[0], track_looks=looks_arr[1], associated=looks_arr[2],
                       custody=custody, measurements=meas)
    rec._cache["tracking"] = out
    return out


def _track_rows(parts: list[list], t_s: np.ndarray) -> TrackRows:
    flat = [(i, *p) for i, step in enumerate(parts) for p in step]
    n = np.array([len(p[2]) for p in flat], dtype=np.int64)
    cat = (lambda k, dt: np.concatenate([np.asarray(p[k], dtype=dt) for p in flat]) if flat
           else np.empty(0, dt))
    pos = np.repeat(np.array([p[0] for p in flat], dtype=np.int64), n)
    return TrackRows(pos=pos, t_s=t_s[pos], sensor_ids=np.repeat(np.array([p[1] for p in flat], np.int64), n),
                     track_ids=cat(2, np.int64), object_ids=cat(3, np.int64), status=cat(4, np.uint8),
                     state=cat(5, np.float64).reshape(-1, 4), covariance=cat(6, np.float64).reshape(-1, 4, 4),
                     cells=cat(7, np.int64))


def _measurement_rows(parts: list[list], t_s: np.ndarray) -> MeasurementRows:
    flat = [(i, *p) for i, step in enumerate(parts) for p in step]
    n = np.array([len(p[2]) for p in flat], dtype=np.int64)
    cat = (lambda k, dt: np.concatenate([np.asarray(p[k], dtype=dt) for p in flat]) if flat
           else np.empty(0, dt))
    width = {1: 1, 7: 2, 8: 1, 9: 1}
    per = (lambda k, dt: np.repeat(np.array([p[k] for p in flat], dtype=dt).reshape(len(flat), width[k]), n,
                                   axis=0))
    pos = np.repeat(np.array([p[0] for p in flat], dtype=np.int64), n)
    return MeasurementRows(pos=pos, t_s=t_s[pos], sensor_ids=per(1, np.int64)[:, 0], kind=cat(2, np.uint8),
                           cells=cat(3, np.int64), object_ids=cat(4, np.int64), range_km=cat(5, np.float64),
                           bearing_rad=cat(6, np.float64), sensor_r=per(7, np.float64).reshape(-1, 2),
                           range_sigma_km=per(8, np.float64)[:, 0], bearing_sigma_rad=per(9, np.float64)[:, 0])


def _truth_states(rec, data: TrackingData) -> tuple[np.ndarray, np.ndarray]:
    """(has_object (R,), truth state (R, 4) x, y, vx, vy; NaN without an object) of every track row."""
    tr = rec.truth_tracks()
    rows = data.tracks
    ids = np.asarray(rec.object_ids)
    order = np.argsort(ids, kind="stable")
    k = np.minimum(np.searchsorted(ids[order], rows.object_ids), max(len(ids) - 1, 0))
    has = (rows.object_ids >= 0) & (ids[order][k] == rows.object_ids) if len(ids) else np.zeros(len(rows), bool)
    oi = order[k] if len(ids) else np.zeros(len(rows), np.int64)
    truth = np.full((len(rows), 4), np.nan)
    if has.any():
        tp = data.truth_pos[rows.pos[has]]
        truth[has, :2] = np.asarray(tr.r)[oi[has], tp]
        truth[has, 2:] = np.asarray(tr.v)[oi[has], tp]
    return has, truth


@guarded("judging the tracks")
def track_errors(rec) -> TrackErrors:
    """Position error of every track row against its object's true position, with its sigmas."""
    data = tracking_data(rec)
    has, truth = _truth_states(rec, data)
    rows = data.tracks
    e = rows.state[:, :2] - truth[:, :2]
    var = np.stack([rows.covariance[:, 0, 0], rows.covariance[:, 1, 1]], axis=1) if len(rows) else np.zeros((0, 2))
    return TrackErrors(rows=rows, has_object=has, error=e, error_km=np.hypot(e[:, 0], e[:, 1]),
                       sigma_xy=np.sqrt(var), sigma_r=np.sqrt(var.sum(axis=1)))


def nees(rec, confidence: float = 0.95) -> Nees:
    """NEES e^T P^-1 e of every track row (e = state - truth position and velocity, 4 dof), and
    per step the mean over the confirmed tracks with an object and the chi-square
    ``confidence`` interval of a mean of that many values (``ssa.track.consistency``)."""
    if isinstance(confidence, bool) or not isinstance(confidence, (int, float, np.floating)) \
            or not 0.0 < confidence < 1.0:
        raise InputError(f"confidence: {confidence!r}; expected a probability strictly between 0 and 1")
    return _nees(rec, float(confidence))


@guarded("computing the NEES")
def _nees(rec, confidence: float) -> Nees:
    data = tracking_data(rec)
    has, truth = _truth_states(rec, data)
    rows = data.tracks
    value = np.full(len(rows), np.nan)
    if has.any():
        e = rows.state[has] - truth[has]
        value[has] = np.einsum("ij,ij->i", e, np.linalg.solve(rows.covariance[has], e[:, :, None])[:, :, 0])
    T = len(data.t_s)
    use = has & (rows.status == CONFIRMED)
    n = np.bincount(rows.pos[use], minlength=T).astype(np.int64)
    total = np.bincount(rows.pos[use], weights=value[use], minlength=T)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(n > 0, total / np.maximum(n, 1), np.nan)
    band = np.full((T, 2), np.nan)
    for c in np.unique(n[n > 0]).tolist():
        band[n == c] = average_interval(4, c, confidence)
    return Nees(rows=rows, value=value, t_s=data.t_s.copy(), mean_confirmed=mean, n_confirmed=n, band=band)


@guarded("reading custody")
def custody_timeline(rec) -> Custody:
    """Custody (T, No) per step and object and, per object, the fraction of the steps from its
    first live track on (that step included) in which it was in custody (the simulation's
    ``custody_steps / steps_since_first_track``)."""
    data = tracking_data(rec)
    rows = data.tracks
    T, No = len(data.t_s), len(data.object_ids)
    ids = np.asarray(data.object_ids)
    tracked = np.zeros((T, No), dtype=bool)
    live = (rows.status != LOST) & (rows.object_ids >= 0)
    if No and live.any():
        order = np.argsort(ids, kind="stable")
        k = np.minimum(np.searchsorted(ids[order], rows.object_ids[live]), No - 1)
        ok = ids[order][k] == rows.object_ids[live]
        tracked[rows.pos[live][ok], order[k][ok]] = True
    ever = tracked.any(axis=0)
    first = np.where(ever, tracked.argmax(axis=0), T)
    since = np.arange(T)[:, None] >= first[None, :]
    n_since = since.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        frac = np.where(ever, (data.custody & since).sum(axis=0) / np.maximum(n_since, 1), np.nan)
    first_s = np.where(ever, data.t_s[np.minimum(first, max(T - 1, 0))] if T else np.nan, np.nan)
    geo = (is_geo([o.a_km for o in rec.objects], [o.e for o in rec.objects]) if No else np.zeros(0, bool))
    return Custody(t_s=data.t_s.copy(), object_ids=ids.copy(), labels=np.asarray(rec.object_labels).copy(),
                   geo=np.asarray(geo, dtype=bool), in_custody=data.custody.copy(), tracked=tracked,
                   first_track_s=first_s, fraction=frac)


@guarded("reading looks")
def looks(rec) -> Looks:
    """Search and track looks, associations and measurements taken, per step and sensor."""
    data = tracking_data(rec)
    m = data.measurements
    T, S = len(data.t_s), len(data.sensor_ids)
    col = np.searchsorted(data.sensor_ids, m.sensor_ids) if np.all(np.diff(data.sensor_ids) > 0) else \
        np.array([data.sensor_ids.tolist().index(s) for s in m.sensor_ids.tolist()], dtype=np.int64)
    taken = np.zeros((T, S), dtype=np.int64)
    np.add.at(taken, (m.pos, col), 1)
    return Looks(t_s=data.t_s.copy(), sensor_ids=data.sensor_ids.copy(), search=data.search_looks.copy(),
                 track=data.track_looks.copy(), associated=data.associated.copy(), measurements=taken)


@guarded("summarising the tracks")
def summary_lines(rec) -> list[str]:
    """The search-and-track lines of ``ssa-sim replay``'s summary, from the tracking topics:
    looks, live tracks at the last step, objects ever tracked, custody at the end and after
    the first track (mean over the tracked objects), and the median position error against
    truth over every confirmed track-step (the figures ``ssa-sim run`` prints)."""
    data = tracking_data(rec)
    if not len(data.t_s):
        return []
    cust = custody_timeline(rec)
    err = track_errors(rec)
    rows = data.tracks
    last = rows.pos == len(data.t_s) - 1
    live = int((last & (rows.status != LOST)).sum())
    tracked = np.isfinite(cust.fraction)
    conf = (rows.status == CONFIRMED) & err.has_object
    tracks = {"live": live, "sensors": len(data.sensor_ids), "tracked": int(tracked.sum()),
              "objects": len(data.object_ids), "in_custody": int(data.custody[-1].sum()),
              "custody": float(np.mean(cust.fraction[tracked])) if tracked.any() else None,
              "custody_off_geo": float(np.mean(cust.fraction[tracked & ~cust.geo])) if (tracked & ~cust.geo).any()
              else None,
              "error_km": float(np.median(err.error_km[conf])) if conf.any() else None}
    return tracking_lines(int(data.search_looks.sum()), int(data.track_looks.sum()), budget=_budget(rec),
                          tracks=tracks)


def _budget(rec) -> str | None:
    """The run's looks budget from its recorded scenario (the effective configuration), or
    None where that text cannot say it (a foreign or damaged recording)."""
    tr = rec.scenario_table("tracking")
    if tr is None:
        return None
    n, allocation = tr.get("looks_per_step"), tr.get("allocation", "risk")
    if not (n is None or (isinstance(n, int) and not isinstance(n, bool) and n >= 1)) or not isinstance(allocation, str):
        return None
    return budget_text(n, allocation)
