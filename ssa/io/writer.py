"""MCAP recording of a run: every step, self-describing, readable without ssa-sim.

Recordings are written here and read through :mod:`ssa.io.mcap_reader`. A recording holds protobuf messages whose
schemas (:mod:`ssa.io.schemas`) are embedded, so ``mcap.reader.make_reader`` with
``mcap_protobuf.decoder.DecoderFactory`` decodes everything with no ssa-sim code. The
topics, fields, units and dtypes are listed in ``docs/recording.md``.

File life: :class:`Recorder` writes to a hidden partial file next to ``path``
(``.<name>.<pid>.partial``) and renames it to ``path`` when closed, also when the run
was interrupted (the file is then finished and indexed, with status ``interrupted``).
Every ``flush_seconds`` of wall time the chunk in progress is written out and the OS
file flushed, so a killed process leaves a partial file whose content up to the last
flush is readable (``ssa.replay`` and :func:`ssa.io.reading.read_messages` handle such files).
:meth:`Recorder.abort` removes the partial file.

Log times are simulation times, ``epoch_ns + round(t_s * 1e9)`` [ns]; nothing in the file
depends on the wall clock except where chunks end, which follows the flushes
(``flush_seconds=None`` or ``0`` makes equal runs give byte-identical files).
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Iterable
from pathlib import Path

import numpy as np
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer

from ssa.errors import InputError
from ssa.version import __version__
from ssa.core.records import ObjectOutcome, RunInfo, StepRecord
from ssa.io.files import partial_path
from ssa.io.schemas import (FILE_DESCRIPTOR_SET, MESSAGES, TOPICS, TRACKING_FILE_DESCRIPTOR_SET, TRACKING_TOPICS,
                            full_name)

#: Format version of the recording layout, in the ``ssa-sim`` metadata record.
RECORDING_FORMAT = "1"
#: Name of the metadata record written when the recording starts (run.metadata).
METADATA_NAME = "ssa-sim"
#: Name of the metadata record written when the recording is closed.
RESULT_METADATA_NAME = "ssa-sim-result"

_COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}

_Truth, _ObjectState = MESSAGES["Truth"], MESSAGES["ObjectState"]
_Sensors, _SensorState = MESSAGES["Sensors"], MESSAGES["SensorState"]
_Links = MESSAGES["Links"]
_Belief, _SensorBelief = MESSAGES["Belief"], MESSAGES["SensorBelief"]
_BeliefKeyframe, _SensorMap = MESSAGES["BeliefKeyframe"], MESSAGES["SensorMap"]
_Decisions, _SensorDecisions = MESSAGES["Decisions"], MESSAGES["SensorDecisions"]
_Metrics, _SensorMetrics = MESSAGES["Metrics"], MESSAGES["SensorMetrics"]


#: targets of the recorders open in this process (a second recorder to one of them is refused)
_OPEN_TARGETS: set[Path] = set()


_I4, _U1, _F8 = np.dtype("<i4"), np.dtype("u1"), np.dtype("<f8")
_METRIC_FIELDS = ("J", "c_obs", "n_obs_step", "n_obs_total", "n_fused_step", "n_decided", "missed", "false",
                  "misclassified")


def _shape(a) -> tuple:
    """np.shape, without its call overhead for an ndarray (the writer checks many a step)."""
    return a.shape if type(a) is np.ndarray else np.shape(a)


def _i4(a) -> bytes:
    if type(a) is np.ndarray and a.dtype is _I4:  # what the loop gives: no conversion
        return a.tobytes()
    return np.asarray(a).astype(_I4, copy=False).tobytes()


def _u1(a) -> bytes:
    if type(a) is np.ndarray and a.dtype is _U1:
        return a.tobytes()
    return np.asarray(a).astype(_U1, copy=False).tobytes()


def _f8(a) -> bytes:
    if type(a) is np.ndarray and a.dtype is _F8:
        return a.tobytes()
    return np.asarray(a).astype(_F8, copy=False).tobytes()


def _grid_shape(r_inner: np.ndarray, theta_start: np.ndarray) -> tuple[int, int]:
    """(n_rings, n_sectors) if cell = ring * n_sectors + sector holds, else (0, 0)."""
    n = len(r_inner)
    if n == 0:
        return 0, 0
    n_sectors = int(np.argmax(r_inner != r_inner[0])) or n
    if n % n_sectors:
        return 0, 0
    ri = r_inner.reshape(-1, n_sectors)
    th = theta_start.reshape(-1, n_sectors)
    if np.all(ri == ri[:, :1]) and np.all(th == th[:1]) and np.all(np.diff(ri[:, 0]) > 0):
        return n // n_sectors, n_sectors
    return 0, 0


def _check_run(run: RunInfo) -> tuple[int, int]:
    """Validate the static description; return (N, K)."""
    K = run.n_states
    if K not in (2, 3):
        raise ValueError(f"run.n_states: {K!r}; expected 2 or 3")
    if not (isinstance(run.keyframe_every, (int, np.integer)) and run.keyframe_every >= 1):
        raise ValueError(f"run.keyframe_every: {run.keyframe_every!r}; expected an integer >= 1")
    if not (run.step_s > 0 and np.isfinite(run.step_s)):
        raise ValueError(f"run.step_s: {run.step_s!r}; expected a finite time step > 0 [s]")
    if not (isinstance(run.n_steps, (int, np.integer)) and run.n_steps >= 0):
        raise ValueError(f"run.n_steps: {run.n_steps!r}; expected an integer >= 0")
    if not (isinstance(run.epoch_ns, (int, np.integer)) and run.epoch_ns >= 0):
        raise ValueError(f"run.epoch_ns: {run.epoch_ns!r}; expected Unix nanoseconds >= 0")
    N = np.shape(run.r_inner_km)[0] if np.ndim(run.r_inner_km) == 1 else -1
    for name in ("r_inner_km", "r_outer_km", "theta_start_rad", "theta_end_rad"):
        if np.shape(getattr(run, name)) != (N,) or N < 1:
            raise ValueError(f"run.{name}: shape {np.shape(getattr(run, name))}; expected ({max(N, 1)},), "
                             "one value per cell, the same for the four bounds")
    if np.shape(run.prior) != (N, K):
        raise ValueError(f"run.prior: shape {np.shape(run.prior)}; expected (N, K) = ({N}, {K})")
    ids = [s.id for s in run.sensors]
    if len(set(ids)) != len(ids):
        raise ValueError(f"run.sensors: ids {ids}; expected distinct ids")
    for s in run.sensors:
        if np.shape(s.likelihood) != (K, K):
            raise ValueError(f"run.sensors[id={s.id}].likelihood: shape {np.shape(s.likelihood)}; "
                             f"expected (K, K) = ({K}, {K})")
    oids = [o.id for o in run.objects]
    if len(set(oids)) != len(oids):
        raise ValueError(f"run.objects: ids {oids}; expected distinct ids")
    for key, value in run.metadata.items():
        if not isinstance(key, str) or not isinstance(value, str):
            raise ValueError(f"run.metadata[{key!r}]: {type(value).__name__} value; expected str keys and values")
    if "recording_format" in run.metadata:
        raise ValueError("run.metadata['recording_format']: reserved for the recorder; remove it")
    return N, K


class Recorder:
    """Write a run to an MCAP file, one call per step.

    ``path``: the final file name (its directory must exist; an existing file is
    replaced on close). ``run``: the static description (:class:`ssa.core.records.RunInfo`).
    ``flush_seconds``: wall time between flushes (chunk written, OS file flushed) [s];
    0 flushes every step, None only when a chunk reaches ``chunk_size`` bytes.
    ``compression``: "zstd", "lz4" or "none" (per chunk). Foxglove scene topics are
    added afterwards, to a copy (:func:`ssa.viz.foxglove.export_foxglove`).

    Use as a context manager, or call :meth:`close` / :meth:`abort` yourself. Leaving
    the ``with`` block on KeyboardInterrupt after some step was written keeps the file
    (status ``interrupted``); on any other exception the run failed: the partial file is
    removed and an existing file at ``path`` is left untouched.
    """

    def __init__(self, path: str | os.PathLike, run: RunInfo, *, flush_seconds: float | None = 2.0,
                 compression: str = "zstd", chunk_size: int = 1 << 20):
        if compression not in _COMPRESSION:
            raise ValueError(f"compression: {compression!r}; expected one of {sorted(_COMPRESSION)}")
        if flush_seconds is not None and not (flush_seconds >= 0 and np.isfinite(flush_seconds)):
            raise ValueError(f"flush_seconds: {flush_seconds!r}; expected a finite number >= 0 [s] or None")
        if not (isinstance(chunk_size, int) and chunk_size > 0):
            raise ValueError(f"chunk_size: {chunk_size!r}; expected a positive number of bytes")
        self.path = Path(path)
        if self.path.is_dir():
            raise ValueError(f"path: {str(self.path)!r} is a directory; expected a file name")
        if not self.path.parent.is_dir():
            raise ValueError(f"path: {str(self.path)!r}: directory {str(self.path.parent)!r} does not exist")
        self.run = run
        self._N, self._K = _check_run(run)
        self._S, self._No = len(run.sensors), len(run.objects)
        self._sensor_ids = np.array([s.id for s in run.sensors], dtype=np.int64)
        self._sensor_ids_list = self._sensor_ids.tolist()
        self._kinds = [s.kind for s in run.sensors]
        self._epoch_ns = int(run.epoch_ns)
        self._keyframe_every = int(run.keyframe_every)
        self._flush_seconds = flush_seconds
        self.partial_path = partial_path(self.path)
        self._steps_written = 0
        self._steps_flushed = 0
        self._last_step: int | None = None
        self._last_t: float | None = None
        self._last_log_time = self._epoch_ns
        self._closed = False

        target = self.path.resolve()
        if target in _OPEN_TARGETS:
            raise ValueError(f"path: {str(self.path)!r}: another recording to it is open in this process")
        self.partial_path.unlink(missing_ok=True)  # stale: left by a killed process of the same id
        try:
            self._stream = open(self.partial_path, "xb")
        except OSError as exc:
            raise InputError(f"path: {str(self.path)!r}: cannot write its temporary file "
                             f"{str(self.partial_path)!r}: {exc.strerror or exc}") from None
        _OPEN_TARGETS.add(target)
        self._target = target
        try:
            self._writer = Writer(self._stream, chunk_size=chunk_size, compression=_COMPRESSION[compression],
                                  enable_data_crcs=True)
            self._writer.start(profile="", library=f"ssa-sim/{__version__} {LIBRARY_IDENTIFIER}")
            self._writer.add_metadata(METADATA_NAME, {**run.metadata, "recording_format": RECORDING_FORMAT})
            self._channels = {}
            for topic, msg_name in TOPICS.items():
                schema_id = self._writer.register_schema(name=full_name(msg_name), encoding=SchemaEncoding.Protobuf,
                                                         data=FILE_DESCRIPTOR_SET)
                self._channels[topic] = self._writer.register_channel(
                    topic=topic, message_encoding=MessageEncoding.Protobuf, schema_id=schema_id)
            self._tracking = run.measurement_sigmas is not None  # search and track: two more topics
            if self._tracking:
                for topic, msg_name in TRACKING_TOPICS.items():
                    schema_id = self._writer.register_schema(name=full_name(msg_name),
                                                             encoding=SchemaEncoding.Protobuf,
                                                             data=TRACKING_FILE_DESCRIPTOR_SET)
                    self._channels[topic] = self._writer.register_channel(
                        topic=topic, message_encoding=MessageEncoding.Protobuf, schema_id=schema_id)
            self._write_static()
            self._flush()
        except BaseException:
            self._stream.close()
            self.partial_path.unlink(missing_ok=True)
            _OPEN_TARGETS.discard(target)
            raise
        self._last_flush = time.monotonic()

    # -- static records ------------------------------------------------------------

    def _write_static(self) -> None:
        run, K = self.run, self._K
        r_inner = np.asarray(run.r_inner_km, dtype=np.float64)
        theta_start = np.asarray(run.theta_start_rad, dtype=np.float64)
        n_rings, n_sectors = _grid_shape(r_inner, theta_start)
        domain = MESSAGES["Domain"](
            n_cells=self._N, n_states=K, n_rings=n_rings, n_sectors=n_sectors,
            r_inner_km=_f8(r_inner), r_outer_km=_f8(run.r_outer_km), theta_start_rad=_f8(theta_start),
            theta_end_rad=_f8(run.theta_end_rad), prior=_f8(run.prior))
        config = MESSAGES["Config"](
            epoch_ns=self._epoch_ns, step_s=float(run.step_s), n_steps=int(run.n_steps),
            keyframe_every=self._keyframe_every, n_states=K, n_cells=self._N,
            sensors=[MESSAGES["SensorConfig"](
                id=int(s.id), kind=s.kind, name=s.name, max_range_km=float(s.max_range_km),
                max_half_angle_rad=float(s.max_half_angle_rad), comm_range_km=float(s.comm_range_km),
                comm_half_angle_rad=float(s.comm_half_angle_rad), likelihood=_f8(s.likelihood), policy=s.policy)
                for s in run.sensors],
            objects=[MESSAGES["ObjectConfig"](
                id=int(o.id), label=int(o.label), a_km=float(o.a_km), e=float(o.e), omega_rad=float(o.omega_rad),
                mean_anomaly_rad=float(o.mean_anomaly_rad)) for o in run.objects])
        for topic, msg in (("/ssa/domain", domain), ("/ssa/config", config)):
            self._add(topic, self._epoch_ns, msg.SerializeToString(deterministic=True), 0)

    # -- per step ------------------------------------------------------------------

    def keyframe_due(self, step: int) -> bool:
        """True if ``step`` needs full belief maps (``rec.beliefs``): step 0 and every ``keyframe_every``."""
        return step % self._keyframe_every == 0

    @property
    def steps_written(self) -> int:
        """Steps passed to :meth:`write_step` so far."""
        return self._steps_written

    @property
    def steps_flushed(self) -> int:
        """Steps known to be in the file (handed to the OS) so far."""
        return self._steps_flushed

    def write_step(self, rec: StepRecord) -> None:
        """Append one step to the recording (all its topics, or nothing if ``rec`` is malformed).

        Steps must increase; ``rec.beliefs`` (S, N, K) is required on keyframe steps
        (:meth:`keyframe_due`) and, if given on another step, written as an extra keyframe.
        Shapes are checked; values (cells in range, states < K) are the loop's duty.
        """
        if self._closed:
            raise RuntimeError("write_step: the recorder is closed")
        step, t_s = rec.step, float(rec.t_s)
        S, No, K = self._S, self._No, self._K
        if self._last_step is not None and not step > self._last_step:
            raise ValueError(f"rec.step: {step!r}; expected > the previous step {self._last_step}")
        if step < 0:
            raise ValueError(f"rec.step: {step!r}; expected >= 0")
        if not (t_s >= 0 and math.isfinite(t_s)):
            raise ValueError(f"rec.t_s: {rec.t_s!r}; expected a finite time >= 0 [s]")
        if self._last_t is not None and t_s < self._last_t:
            raise ValueError(f"rec.t_s: {t_s!r}; expected >= the previous step's {self._last_t}")
        ids = self._sensor_ids_list
        if len(rec.sensors) != S or np.asarray(rec.sensor_ids).tolist() != ids:
            raise ValueError(f"rec.sensor_ids: {np.asarray(rec.sensor_ids).tolist()} with {len(rec.sensors)} "
                             f"SensorStep; expected the run's sensors {ids} in that order")
        if rec.sensor_r.shape != (S, 2) or rec.sensor_v.shape != (S, 2):
            raise ValueError(f"rec.sensor_r/sensor_v: shapes {rec.sensor_r.shape}, {rec.sensor_v.shape}; "
                             f"expected ({S}, 2)")
        if (rec.object_r.shape != (No, 2) or rec.object_v.shape != (No, 2) or len(rec.object_ids) != No
                or len(rec.object_labels) != No or len(rec.object_cells) != No):
            raise ValueError(f"rec.object_*: {len(rec.object_ids)} objects, object_r {rec.object_r.shape}; "
                             f"expected the run's {No} objects, positions ({No}, 2)")
        links = np.asarray(rec.links)
        if links.ndim != 2 or links.shape[1] != 2:
            raise ValueError(f"rec.links: shape {links.shape}; expected (P, 2) pairs of sensor ids")
        mt = rec.metrics
        for name in _METRIC_FIELDS:
            if _shape(getattr(mt, name)) != (S,):
                raise ValueError(f"rec.metrics.{name}: shape {np.shape(getattr(mt, name))}; expected ({S},)")
        keyframe = rec.beliefs is not None
        if self.keyframe_due(step) and not keyframe:
            raise ValueError(f"rec.beliefs: None at keyframe step {step}; expected the full maps "
                             f"({S}, {self._N}, {K})")
        beliefs = np.asarray(rec.beliefs) if keyframe else None
        if keyframe and beliefs.shape != (S, self._N, K):
            raise ValueError(f"rec.beliefs: shape {beliefs.shape}; expected ({S}, {self._N}, {K})")

        # the three per-sensor topics in one pass over the sensors (checked as they go:
        # nothing is added to the file before every check has passed)
        sensors_msg = _Sensors(step=step, t_s=t_s)
        belief_msg = _Belief(step=step, t_s=t_s, keyframe=keyframe, n_states=K)
        decisions_msg = _Decisions(step=step, t_s=t_s)
        add_state, add_belief, add_decisions = sensors_msg.sensors.add, belief_msg.sensors.add, decisions_msg.sensors.add
        for i, (sid, kind, (x, y), (vx, vy), ss) in enumerate(zip(ids, self._kinds, rec.sensor_r.tolist(),
                                                                  rec.sensor_v.tolist(), rec.sensors)):
            m = len(ss.changed_cells)
            if len(ss.values) != len(ss.observed):
                raise ValueError(f"rec.sensors[{i}].values: length {len(ss.values)}; expected len(observed) = "
                                 f"{len(ss.observed)}")
            if _shape(ss.changed_probs) != (m, K):
                raise ValueError(f"rec.sensors[{i}].changed_probs: shape {np.shape(ss.changed_probs)}; expected "
                                 f"(len(changed_cells), K) = ({m}, {K})")
            if len(ss.decisions) != len(ss.decided_cells):
                raise ValueError(f"rec.sensors[{i}].decisions: length {len(ss.decisions)}; expected "
                                 f"len(decided_cells) = {len(ss.decided_cells)}")
            add_state(id=sid, kind=kind, x_km=x, y_km=y, vx_km_s=vx, vy_km_s=vy,
                      field_of_regard=_i4(ss.field_of_regard), observed=_i4(ss.observed), values=_u1(ss.values))
            add_belief(id=sid, changed_cells=_i4(ss.changed_cells), changed_probabilities=_f8(ss.changed_probs),
                       probabilities=_f8(beliefs[i]) if keyframe else b"")
            add_decisions(id=sid, cells=_i4(ss.decided_cells), decisions=_u1(ss.decisions))

        log_time = self._epoch_ns + round(t_s * 1e9)
        payloads = [
            ("/ssa/truth", self._truth(rec, t_s)),
            ("/ssa/sensors", sensors_msg.SerializeToString(deterministic=True)),
            ("/ssa/links", _Links(step=step, t_s=t_s, a=_i4(links[:, 0]), b=_i4(links[:, 1]))
             .SerializeToString(deterministic=True)),
            ("/ssa/belief", belief_msg.SerializeToString(deterministic=True)),
        ]
        if keyframe:
            payloads.append(("/ssa/belief_keyframe", _BeliefKeyframe(
                step=step, t_s=t_s, n_cells=self._N, n_states=K,
                sensors=[_SensorMap(id=ids[i], probabilities=_f8(beliefs[i])) for i in range(S)])
                .SerializeToString(deterministic=True)))
        payloads.append(("/ssa/decisions", decisions_msg.SerializeToString(deterministic=True)))
        payloads.append(("/ssa/metrics", self._metrics(rec, t_s, ids)))
        if self._tracking:
            from ssa.io.tracking_messages import measurements_payload, tracks_payload

            if rec.tracking is None:
                raise ValueError("rec.tracking: None in a run with tracking on; expected the step's TrackingStep")
            payloads.append(("/ssa/measurements", measurements_payload(
                step, t_s, rec.tracking, self._sensor_ids, np.asarray(rec.object_ids), self.run.measurement_sigmas)))
            payloads.append(("/ssa/tracks", tracks_payload(step, t_s, rec.tracking, self._sensor_ids)))

        for topic, data in payloads:
            self._add(topic, log_time, data, step)
        self._steps_written += 1
        self._last_step, self._last_t, self._last_log_time = step, t_s, log_time
        if self._flush_seconds is not None:
            now = time.monotonic()
            if now - self._last_flush >= self._flush_seconds:
                self._flush()
                self._last_flush = now

    def _truth(self, rec: StepRecord, t_s: float) -> bytes:
        msg = _Truth(step=rec.step, t_s=t_s, earth_angle_rad=float(rec.earth_angle_rad),
                     shared_cells=int(rec.metrics.shared_cells))
        add = msg.objects.add
        for oid, lab, (x, y), (vx, vy), cell in zip(np.asarray(rec.object_ids).tolist(),
                                                    np.asarray(rec.object_labels).tolist(),
                                                    rec.object_r.tolist(), rec.object_v.tolist(),
                                                    np.asarray(rec.object_cells).tolist()):
            add(id=oid, label=lab, x_km=x, y_km=y, vx_km_s=vx, vy_km_s=vy, cell=cell)
        return msg.SerializeToString(deterministic=True)

    def _metrics(self, rec: StepRecord, t_s: float, ids: list[int]) -> bytes:
        mt = rec.metrics
        msg = _Metrics(step=rec.step, t_s=t_s, shared_cells=int(mt.shared_cells))
        add = msg.sensors.add
        for row in zip(ids, *(np.asarray(a).tolist() for a in (
                mt.J, mt.c_obs, mt.n_obs_step, mt.n_obs_total, mt.n_fused_step, mt.n_decided, mt.missed, mt.false,
                mt.misclassified))):
            add(id=row[0], J=row[1], c_obs=row[2], n_obs_step=row[3], n_obs_total=row[4], n_fused_step=row[5],
                n_decided=row[6], missed=row[7], false_detections=row[8], misclassified=row[9])
        return msg.SerializeToString(deterministic=True)

    def _add(self, topic: str, log_time: int, data: bytes, sequence: int) -> None:
        self._writer.add_message(channel_id=self._channels[topic], log_time=log_time, data=data,
                                 publish_time=log_time, sequence=sequence)

    def _flush(self) -> None:
        self._writer.flush()  # finishes the chunk in progress, writes it, flushes the stream
        self._steps_flushed = self._steps_written

    # -- end of life ---------------------------------------------------------------

    def close(self, *, interrupted: bool = False, outcomes: Iterable[ObjectOutcome] = (),
              summary: dict | None = None, wall_time_s: float | None = None) -> Path:
        """Finish the file (summary topic, result metadata, index) and rename it to ``path``.

        ``interrupted``: the run stopped early; the file is kept, status "interrupted".
        ``outcomes``: per-object results for ``/ssa/summary``. ``summary``: a JSON-able
        dict stored as JSON in the ``ssa-sim-result`` metadata and ``/ssa/summary``; it
        must be reproducible (same scenario and seed, same summary). ``wall_time_s``: the
        run's wall-clock time [s], kept in the ``ssa-sim-result`` metadata only, so that
        every message of a recording is reproducible. Returns the final path. A second
        call does nothing.
        """
        return self._finish("interrupted" if interrupted else "completed", outcomes, summary, wall_time_s=wall_time_s)

    def _finish(self, status: str, outcomes: Iterable[ObjectOutcome] = (), summary: dict | None = None,
                error: str | None = None, wall_time_s: float | None = None) -> Path:
        if self._closed:
            return self.path
        try:
            summary_json = "" if summary is None else json.dumps(summary, sort_keys=True, allow_nan=True)
        except TypeError as exc:
            raise ValueError(f"summary: not JSON-serialisable ({exc}); expected a dict of plain values") from exc
        msg = MESSAGES["Summary"](status=status, steps_written=self._steps_written, summary_json=summary_json)
        if self._last_step is not None:
            msg.last_step = self._last_step
            msg.t_end_s = self._last_t
        for o in outcomes:
            item = msg.objects.add(id=int(o.id), label=int(o.label))
            if o.first_view_s is not None:
                item.first_view_s = float(o.first_view_s)
            if o.first_correct_s is not None:
                item.first_correct_s = float(o.first_correct_s)
            if o.first_correct_sensor is not None:
                item.first_correct_sensor = int(o.first_correct_sensor)
        self._add("/ssa/summary", self._last_log_time, msg.SerializeToString(deterministic=True),
                  self._last_step or 0)
        result = {"status": status, "steps_written": str(self._steps_written)}
        if self._last_step is not None:
            result["last_step"] = str(self._last_step)
            result["t_end_s"] = repr(self._last_t)
        if summary_json:
            result["summary"] = summary_json
        if error is not None:
            result["error"] = error
        if wall_time_s is not None:
            result["wall_time_s"] = f"{float(wall_time_s):.3f}"
        self._writer.add_metadata(RESULT_METADATA_NAME, result)
        self._writer.finish()
        self._stream.flush()
        os.fsync(self._stream.fileno())
        self._stream.close()
        os.replace(self.partial_path, self.path)
        self._closed = True
        _OPEN_TARGETS.discard(self._target)
        self._steps_flushed = self._steps_written
        return self.path

    def abort(self) -> None:
        """Stop without keeping anything: close and remove the partial file."""
        if self._closed:
            return
        self._closed = True
        _OPEN_TARGETS.discard(self._target)
        try:
            self._stream.close()  # may fail again on a full disk: the file goes all the same
        except OSError:
            pass
        self.partial_path.unlink(missing_ok=True)

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        if self._closed:
            return False
        if exc_type is None:
            self.close()
        elif issubclass(exc_type, KeyboardInterrupt) and self._steps_written:
            self.close(interrupted=True)
        else:  # a failed run: nothing kept, and an existing file at ``path`` stays as it was
            self.abort()
        return False


# ---------------------------------------------------------------------------------
# Reading: ssa.io.reading (simple scans through the one bounded reader, ssa.io.mcap_reader),
# re-exported here for the callers that import it from the writer
# ---------------------------------------------------------------------------------

from ssa.io.reading import array, read_messages, read_metadata, rebuild_belief  # noqa: E402
