"""Opening an ssa-sim recording and its index: the base of :class:`ssa.replay.Recording`.

Opening reads the MCAP summary section (or, for a killed run's file, the top-level record
headers), the message index of every chunk, the metadata and the two static topics
(``/ssa/domain``, ``/ssa/config``); nothing else is decoded. :class:`RecordingIndex`
holds the static facts, the per-topic index tables, the steps present, the argument
checks and the bounded message access (``_fetch``, ``_scan``) that the belief rebuilding
(:mod:`ssa.replay.rebuild`), the queries (:mod:`ssa.replay.queries`) and the summaries
(:mod:`ssa.replay.summaries`) build on. See :mod:`ssa.replay` for the API.
"""

from __future__ import annotations

import functools
import math
import struct
import warnings
from pathlib import Path

import numpy as np
from google.protobuf.message import DecodeError
from mcap.exceptions import McapError

from ssa.errors import InputError
from ssa.core.records import ObjectInfo, SensorInfo
from ssa.io.mcap_reader import McapFile, McapFormatError
from ssa.io.schemas import MESSAGES, TOPICS, full_name

#: Topics written at every step; a step is present when all of them hold its message.
PER_STEP_TOPICS = ("/ssa/truth", "/ssa/sensors", "/ssa/links", "/ssa/belief", "/ssa/decisions", "/ssa/metrics")
SUPPORTED_FORMATS = ("1",)
STATUSES = ("completed", "interrupted", "failed", "truncated", "unknown")
_METADATA_NAME = "ssa-sim"
_RESULT_NAME = "ssa-sim-result"
_MAX_STEP_NS = 1 << 62


def _is_integer(value) -> bool:
    """An int, a numpy integer or an integral float; not a bool or a text (which int() takes)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer, float, np.floating)):
        return False
    return not isinstance(value, (float, np.floating)) or float(value).is_integer()


class RecordingError(InputError):
    """The file is missing, not an MCAP file, not an ssa-sim recording, or damaged.

    A subclass of :class:`ssa.errors.InputError`, so the CLI exits 2 with the message.
    """


class RecordingWarning(UserWarning):
    """The recording is readable only in part (truncated: a killed run), or was repaired."""


#: what a damaged file makes the parsing code raise
DAMAGE = (McapFormatError, McapError, DecodeError, struct.error, UnicodeDecodeError, EOFError, OverflowError,
           MemoryError, IndexError, KeyError, ValueError)


def guarded(what: str):
    """Turn any parsing failure inside a query into a RecordingError naming the file."""

    def wrap(fn):
        @functools.wraps(fn)
        def inner(self, *args, **kwargs):
            if self._f.closed:
                raise RecordingError(f"{self.path}: the recording is closed (its with-block has ended, or close() "
                                     "was called); open it again with open_recording")
            try:
                return fn(self, *args, **kwargs)
            except InputError:
                raise
            except DAMAGE as exc:
                raise RecordingError(f"{self.path}: damaged recording while {what}: {describe(exc)}") from None
            except OSError as exc:
                raise RecordingError(f"{self.path}: cannot be read while {what} ({exc.strerror or exc})") from None
        return inner
    return wrap


def describe(exc: BaseException) -> str:
    text = str(exc)
    return f"{type(exc).__name__}: {text}" if not isinstance(exc, McapFormatError) else text



class RecordingIndex:
    """An opened recording: static facts, index tables, steps, argument checks, bounded reads.

    The base of :class:`ssa.replay.Recording`; see :mod:`ssa.replay` for the attributes.
    """

    def __init__(self, path: Path, mf: McapFile):
        self.path = path
        self._f = mf
        try:
            self._open()
        except (RecordingError, InputError):
            raise
        except DAMAGE as exc:
            raise RecordingError(f"{path}: damaged recording ({describe(exc)})") from None
        if self.truncated:
            warnings.warn(RecordingWarning(self._truncation_text()), stacklevel=3)
        elif mf.index_note and mf.index_note != "no summary section":
            warnings.warn(RecordingWarning(f"{path}: {mf.index_note}"), stacklevel=3)

    # -- opening -----------------------------------------------------------------------

    def _open(self) -> None:
        mf, path = self._f, self.path
        self.truncated: bool = mf.cut_at is not None
        if _METADATA_NAME not in mf.metadata:
            if self.truncated and not mf.chunks:
                raise RecordingError(f"{path}: truncated before anything was recorded ({mf.size} bytes; "
                                     "no 'ssa-sim' metadata record): nothing to replay")
            topics = sorted({c.topic for c in mf.channels.values()})
            raise RecordingError(f"{path}: an MCAP file, but not an ssa-sim recording: no 'ssa-sim' metadata "
                                 f"record (metadata {sorted(mf.metadata)}, topics {topics[:8]})")
        self.metadata: dict[str, str] = dict(mf.metadata[_METADATA_NAME])
        self.result_metadata: dict[str, str] = dict(mf.metadata.get(_RESULT_NAME, {}))
        fmt = self.metadata.get("recording_format")
        if fmt is None:
            raise RecordingError(f"{path}: its 'ssa-sim' metadata record has no recording_format (keys "
                                 f"{sorted(self.metadata)[:8]}): damaged, or not written by ssa-sim")
        if fmt not in SUPPORTED_FORMATS:
            raise RecordingError(f"{path}: recording format {fmt!r} is not supported; this ssa-sim reads format "
                                 f"{', '.join(SUPPORTED_FORMATS)}")
        by_topic: dict[str, object] = {}
        for ch in mf.channels.values():
            if ch.topic in TOPICS and ch.topic in by_topic:
                raise RecordingError(f"{path}: two channels on topic {ch.topic}; expected one")
            by_topic[ch.topic] = ch
        self._channel: dict[str, int] = {}
        for topic, msg_name in TOPICS.items():
            ch = by_topic.get(topic)
            if ch is None:
                if self.truncated:
                    raise RecordingError(f"{path}: truncated before its channels were written "
                                         f"({mf.size} bytes): nothing to replay")
                raise RecordingError(f"{path}: not an ssa-sim recording: no channel {topic}")
            if (ch.schema_name, ch.schema_encoding, ch.message_encoding) != (full_name(msg_name), "protobuf",
                                                                            "protobuf"):
                raise RecordingError(
                    f"{path}: not an ssa-sim recording: channel {topic} has schema {ch.schema_name!r} "
                    f"({ch.schema_encoding or 'no'} schema encoding, {ch.message_encoding or 'no'} message "
                    f"encoding); expected {full_name(msg_name)} (protobuf)")
            self._channel[topic] = ch.id
        empty = (np.empty(0, np.int64),) * 3
        self._tables = {topic: mf.tables.get(cid, empty) for topic, cid in self._channel.items()}
        for topic in ("/ssa/domain", "/ssa/config"):
            if not len(self._tables[topic][0]):
                if self.truncated:
                    raise RecordingError(f"{path}: truncated before its configuration was written "
                                         f"({mf.size} bytes): nothing to replay")
                raise RecordingError(f"{path}: damaged recording: no {topic} message")
        self._read_static()
        self._read_steps()
        self._cache: dict[str, object] = {}

    def _decode(self, topic: str, data: bytes):
        try:
            return MESSAGES[TOPICS[topic]].FromString(data)
        except DecodeError:
            raise RecordingError(f"{self.path}: damaged recording: a {topic} message does not decode") from None

    def _fetch(self, topic: str, row: int):
        lt, ch, off = self._tables[topic]
        _seq, data = self._f.message(int(ch[row]), int(off[row]), self._channel[topic], int(lt[row]))
        return self._decode(topic, data)

    def _iter(self, topic: str, rows):
        """(i, message) for the i-th of ``rows`` of ``topic``, in file order."""
        for _topic, i, msg in self._scan({topic: rows}):
            yield i, msg

    def _scan(self, topic_rows: dict[str, np.ndarray]):
        """(topic, i, message) for the i-th row of each topic, in file order (each chunk decompressed once)."""
        items = []
        for t, (topic, rows) in enumerate(topic_rows.items()):
            lt, ch, off = self._tables[topic]
            rows = np.asarray(rows, dtype=np.int64)
            items.append(np.stack([ch[rows], off[rows], np.full(len(rows), t), np.arange(len(rows)), lt[rows]], 1)
                         if len(rows) else np.empty((0, 5), np.int64))
        topics = list(topic_rows)
        allit = np.concatenate(items) if items else np.empty((0, 5), np.int64)
        allit = allit[np.lexsort((allit[:, 1], allit[:, 0]))]
        message = self._f.message
        for ch, off, t, i, lt in allit.tolist():
            topic = topics[t]
            _seq, data = message(ch, off, self._channel[topic], lt)
            yield topic, i, self._decode(topic, data)

    def _bad(self, what: str) -> RecordingError:
        return RecordingError(f"{self.path}: damaged recording: {what}")

    def _read_static(self) -> None:
        dom = self._fetch("/ssa/domain", 0)
        cfg = self._fetch("/ssa/config", 0)
        N, K = int(dom.n_cells), int(dom.n_states)
        if K not in (2, 3) or N < 1:
            raise self._bad(f"/ssa/domain says N = {N}, K = {K}; expected N >= 1 and K in (2, 3)")
        if (int(cfg.n_cells), int(cfg.n_states)) != (N, K):
            raise self._bad(f"/ssa/config (N = {cfg.n_cells}, K = {cfg.n_states}) disagrees with /ssa/domain")
        self.n_cells, self.n_states = N, K
        self.n_rings, self.n_sectors = int(dom.n_rings), int(dom.n_sectors)
        for name in ("r_inner_km", "r_outer_km", "theta_start_rad", "theta_end_rad"):
            a = np.frombuffer(getattr(dom, name), "<f8")
            if a.shape != (N,):
                raise self._bad(f"/ssa/domain {name} has {a.size} values; expected {N}")
            setattr(self, name, a)
        prior = np.frombuffer(dom.prior, "<f8")
        if prior.size != N * K:
            raise self._bad(f"/ssa/domain prior has {prior.size} values; expected N * K = {N * K}")
        self.prior: np.ndarray = prior.reshape(N, K)
        step_s = float(cfg.step_s)
        if not (step_s > 0 and math.isfinite(step_s)) or cfg.keyframe_every < 1:
            raise self._bad(f"/ssa/config step_s = {step_s!r}, keyframe_every = {cfg.keyframe_every}")
        self.step_s: float = step_s
        self.epoch_ns: int = int(cfg.epoch_ns)
        self.keyframe_every: int = int(cfg.keyframe_every)
        self.n_steps_planned: int = int(cfg.n_steps)
        sensors = []
        for s in cfg.sensors:
            lik = np.frombuffer(s.likelihood, "<f8")
            if lik.size != K * K:
                raise self._bad(f"/ssa/config sensor {s.id}: likelihood has {lik.size} values; expected {K * K}")
            sensors.append(SensorInfo(id=int(s.id), kind=s.kind, name=s.name, max_range_km=s.max_range_km,
                                      max_half_angle_rad=s.max_half_angle_rad, comm_range_km=s.comm_range_km,
                                      comm_half_angle_rad=s.comm_half_angle_rad, likelihood=lik.reshape(K, K),
                                      policy=s.policy))
        self.sensors: list[SensorInfo] = sensors
        self.sensor_ids: np.ndarray = np.array([s.id for s in sensors], dtype=np.int64)
        if len(set(self.sensor_ids.tolist())) != len(sensors):
            raise self._bad(f"/ssa/config sensor ids {self.sensor_ids.tolist()} are not distinct")
        self.objects: list[ObjectInfo] = [
            ObjectInfo(id=int(o.id), label=int(o.label), a_km=o.a_km, e=o.e, omega_rad=o.omega_rad,
                       mean_anomaly_rad=o.mean_anomaly_rad) for o in cfg.objects]
        self.object_ids: np.ndarray = np.array([o.id for o in self.objects], dtype=np.int64)
        self.object_labels: np.ndarray = np.array([o.label for o in self.objects], dtype=np.int64)
        self._sid_list = self.sensor_ids.tolist()
        self._oid_list = self.object_ids.tolist()

    def _read_steps(self) -> None:
        """Steps present (every per-step topic has them), their numbers and times; keyframes."""
        lts = []
        for topic in PER_STEP_TOPICS:
            lt = self._tables[topic][0]
            if len(lt) > 1 and np.any(np.diff(lt) == 0):
                raise RecordingError(f"{self.path}: two {topic} messages share a log time; ssa-sim recordings "
                                     "have one per step")
            lts.append(lt)
        common = functools.reduce(intersect_sorted, lts)
        self._lt = common
        self._rows = {topic: np.searchsorted(self._tables[topic][0], common) for topic in PER_STEP_TOPICS}
        rel = common - self.epoch_ns
        step_ns = self.step_s * 1e9
        with np.errstate(all="ignore"):
            k = np.rint(rel / step_ns)
            exact = (np.abs(k) < _MAX_STEP_NS / step_ns) & (np.rint(k * self.step_s * 1e9) == rel) & (rel >= 0)
        if len(k) and exact.all() and np.all(np.diff(k) > 0):
            self.steps = k.astype(np.int64)
            self.t_s = self.steps * self.step_s
        else:  # times off the k * step_s grid: take the step numbers from the records' sequence fields
            lt, ch, off = self._tables["/ssa/metrics"]
            rows = self._rows["/ssa/metrics"]
            seq = np.array([self._f.message(int(ch[r]), int(off[r]), self._channel["/ssa/metrics"], int(lt[r]))[0]
                            for r in rows], dtype=np.int64)
            if len(seq) > 1 and np.any(np.diff(seq) <= 0):
                raise self._bad("step numbers (message sequences) do not increase")
            self.steps = seq
            self.t_s = rel * 1e-9
        self.n_steps: int = len(self.steps)
        self._pos = {s: i for i, s in enumerate(self.steps.tolist())}
        kf_lt = self._tables["/ssa/belief_keyframe"][0]
        if len(kf_lt) > 1 and np.any(np.diff(kf_lt) == 0):
            raise self._bad("two belief keyframes share a log time")
        rr = self.result_metadata.get("status")
        self.status: str = ("truncated" if self.truncated else rr if rr in ("completed", "interrupted", "failed")
                            else "unknown")

    def _truncation_text(self) -> str:
        mf = self._f
        where = f"cut at byte {mf.cut_at} of {mf.size}" if mf.cut_at is not None else f"{mf.size} bytes"
        if self.n_steps:
            what = (f"steps {self.steps[0]}..{self.steps[-1]} readable ({self.n_steps} of "
                    f"{self.n_steps_planned} planned; t = {self.t_s[0]:g}..{self.t_s[-1]:g} s)")
        else:
            what = f"no complete step is readable (0 of {self.n_steps_planned} planned)"
        return f"{self.path}: truncated recording (no summary or footer: a killed run? {where}); {what}"

    @property
    def n_chunks(self) -> int:
        """Chunks found in the file (its index, or the walk of a truncated file)."""
        return len(self._f.chunks)

    @guarded("checking the file")
    def verify(self) -> int:
        """Read every chunk (CRC checked) and every indexed message record; return the bytes checked.

        Queries check only what they read; this checks the whole file, raising
        :class:`RecordingError` at the first damage.
        """
        mf = self._f
        total = 0
        for i in range(len(mf.chunks)):
            total += len(mf.chunk_data(i))
        for topic, (lt, ch, off) in self._tables.items():
            cid = self._channel[topic]
            for l_, c_, o_ in zip(lt.tolist(), ch.tolist(), off.tolist()):
                mf.message(c_, o_, cid, l_)
        return total

    def iter_records(self, decode=()):
        """Every indexed message of the file, in file order, as (channel, log_time, publish_time, sequence,
        data, message).

        ``channel`` is a :class:`ssa.io.mcap_reader.ChannelInfo` (any channel of the file,
        also one that is no ssa-sim topic); ``data`` the raw payload; ``message`` the decoded
        protobuf for the ssa-sim topics named in ``decode``, else None. Every record read is
        checked (chunk CRCs, index against record): damage raises :class:`RecordingError`.
        """
        decode = set(decode)
        unknown = decode - set(TOPICS)
        if unknown:
            raise InputError(f"decode: {sorted(unknown)} are not ssa-sim topics; expected some of {sorted(TOPICS)}")
        return self._records(decode)

    def _records(self, decode: set[str]):
        mf = self._f
        try:
            for cid, lt, chunk, offset in mf.file_order().tolist():
                channel = mf.channels[cid]
                seq, pub, data = mf.record(chunk, offset, cid, lt)
                wanted = channel.topic in decode and self._channel.get(channel.topic) == cid
                yield channel, lt, pub, seq, data, self._decode(channel.topic, data) if wanted else None
        except InputError:
            raise
        except DAMAGE as exc:
            raise RecordingError(f"{self.path}: damaged recording while reading its messages: {describe(exc)}") \
                from None
        except OSError as exc:
            raise RecordingError(f"{self.path}: cannot be read while reading its messages "
                                 f"({exc.strerror or exc})") from None

    @property
    def channels(self) -> dict:
        """Every channel of the file: id -> :class:`ssa.io.mcap_reader.ChannelInfo`."""
        return dict(self._f.channels)

    @property
    def metadata_records(self) -> dict[str, dict[str, str]]:
        """Every metadata record of the file by name (``ssa-sim``, ``ssa-sim-result``, others), in file order."""
        return {name: dict(values) for name, values in self._f.metadata.items()}

    # -- static facts ------------------------------------------------------------------

    @property
    def scenario_text(self) -> str:
        """The full scenario TOML the run was made from."""
        return self.metadata.get("scenario", "")

    def scenario_table(self, name: str) -> dict | None:
        """One top-level table of the recorded scenario (e.g. ``"tracking"``), parsed from its TOML;
        None where the run's scenario has no such table or its text cannot be read (a foreign recording)."""
        import tomllib

        try:
            table = tomllib.loads(self.scenario_text).get(name)
        except (ValueError, RecursionError):  # TOMLDecodeError is a ValueError
            return None
        return table if isinstance(table, dict) else None

    @property
    def scenario_name(self) -> str:
        return self.metadata.get("scenario_name", "")

    @property
    def version(self) -> str:
        """ssa-sim version that wrote the recording."""
        return self.metadata.get("version", "")

    @property
    def seed(self) -> int | None:
        try:
            return int(self.metadata.get("seed", ""))
        except ValueError:
            return None

    @property
    def time_span_s(self) -> float:
        """t of the last present step minus t of the first [s] (0 with fewer than two steps)."""
        return float(self.t_s[-1] - self.t_s[0]) if self.n_steps else 0.0

    @property
    def keyframe_steps(self) -> np.ndarray:
        """Step numbers of the full-map keyframes (those at present steps)."""
        kf = self._tables["/ssa/belief_keyframe"][0]
        return self.steps[np.isin(self._lt, kf)]

    def close(self) -> None:
        self._f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        return (f"<Recording {str(self.path)!r}: {self.scenario_name or '?'}, {self.status}, {self.n_steps} steps, "
                f"{self.n_cells} cells, {len(self.sensors)} sensors, {len(self.objects)} objects>")

    # -- argument checks ---------------------------------------------------------------

    def _sensor_row(self, sensor_id) -> int:
        try:
            sid = int(sensor_id)
            ok = _is_integer(sensor_id) and sid == sensor_id and sid in self._sid_list
        except (ValueError, TypeError, OverflowError):
            ok = False
        if not ok:
            raise InputError(f"sensor_id {sensor_id!r} is not in the recording; its sensors are {self._sid_list}")
        return self._sid_list.index(sid)

    def _sensor_rows(self, sensor_id) -> list[int]:
        if sensor_id is None:
            return list(range(len(self._sid_list)))
        ids = [sensor_id] if np.ndim(sensor_id) == 0 else list(sensor_id)
        rows = [self._sensor_row(s) for s in ids]
        if len(set(rows)) != len(rows):
            twice = next(s for k, s in enumerate(ids) if rows[k] in rows[:k])
            raise InputError(f"sensor_id: {twice!r} given twice in {ids!r}; expected distinct sensor ids")
        return rows

    def _step_pos(self, step) -> int:
        try:
            pos = self._pos.get(int(step)) if _is_integer(step) else None
        except (ValueError, TypeError, OverflowError):
            pos = None
        if pos is None:
            span = f"steps {self.steps[0]}..{self.steps[-1]}" if self.n_steps else "no steps"
            what = "is not in the recording" if _is_integer(step) else "is not an integer step number"
            raise InputError(f"step {step!r} {what}; it has {span}")
        return pos

    def _check_cell(self, cell) -> int:
        try:
            ok = _is_integer(cell) and 0 <= int(cell) < self.n_cells
        except (ValueError, TypeError, OverflowError):
            ok = False
        if not ok:
            what = "is out of range" if _is_integer(cell) else "is not an integer cell index"
            raise InputError(f"cell {cell!r} {what}: the recording has {self.n_cells} cells "
                             f"(0..{self.n_cells - 1})")
        return int(cell)

    def _need_steps(self) -> None:
        if not self.n_steps:
            raise InputError(f"{self.path}: the recording holds no complete step")

    def _check_ids(self, msg, topic: str, ids_list: list[int] | None = None) -> None:
        ids = [s.id for s in msg.sensors]
        if ids != (self._sid_list if ids_list is None else ids_list):
            raise self._bad(f"{topic} at step {msg.step} lists sensors {ids}; expected {self._sid_list}")


    def _cells(self, msg, field: str, topic: str) -> np.ndarray:
        """A packed int32 cell array, checked to lie in 0..N-1 (read-only view of the message bytes)."""
        a = np.frombuffer(getattr(msg, field), "<i4")
        if a.size and a.view("<u4").max() >= self.n_cells:  # negative cells wrap to huge unsigned values
            raise self._bad(f"{topic}: {field} holds cells outside 0..{self.n_cells - 1}")
        return a

    def _states(self, data: bytes, n: int, what: str) -> np.ndarray:
        """A packed uint8 state array of length ``n``, checked to lie in 0..K-1."""
        v = np.frombuffer(data, "u1")
        if v.size != n or (v.size and v.max() >= self.n_states):
            raise self._bad(f"{what}: {v.size} states for {n} cells (or states >= K)")
        return v


def intersect_sorted(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Values in both sorted, duplicate-free arrays (np.intersect1d without its sorts)."""
    if not len(a) or not len(b):
        return a[:0]
    j = np.minimum(np.searchsorted(b, a), len(b) - 1)
    return a[b[j] == a]
