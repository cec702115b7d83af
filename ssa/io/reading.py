"""Simple scans of a recording, message by message, through the bounded reader (``ssa.io.mcap_reader``).

:func:`read_messages`, :func:`read_metadata`, :func:`array` and :func:`rebuild_belief`
serve tests, the examples of ``docs/recording.md`` and scripts; the replay library
(``ssa.replay``) seeks with the index instead. They read a finished recording and the
partial file of a killed run (the messages of its complete chunks) alike; a file that is
not MCAP, or whose structure is damaged, raises ``ValueError`` naming the path.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator

import numpy as np

from ssa.io.mcap_reader import McapFile, McapFormatError
from ssa.io.schemas import BYTES_DTYPES, MESSAGES, TOPICS, full_name

__all__ = ["array", "read_messages", "read_metadata", "rebuild_belief"]


def _open(path: str | os.PathLike) -> McapFile:
    try:
        return McapFile(path)
    except McapFormatError as exc:
        raise ValueError(f"path: {os.fspath(path)!r}: {exc}") from None


def _decoder(channel):
    """The protobuf class of ``channel``: ssa-sim's own for its topics, else built from the embedded schema."""
    name = TOPICS.get(channel.topic)
    if name is not None and channel.schema_name == full_name(name):
        return MESSAGES[name].FromString
    from mcap.records import Schema
    from mcap_protobuf.decoder import DecoderFactory

    schema = Schema(id=channel.schema_id, name=channel.schema_name, encoding=channel.schema_encoding,
                    data=channel.schema_data)
    return DecoderFactory().decoder_for(channel.message_encoding, schema)


def read_messages(path: str | os.PathLike, topics: Iterable[str] | None = None) -> Iterator[tuple[str, int, object]]:
    """Yield ``(topic, log_time_ns, decoded protobuf message)`` in file order.

    Works on a finished recording and on the partial file of a killed run (up to its
    last complete chunk). ``topics``: only these topics (None: all).
    """
    want = None if topics is None else set(topics)
    with _open(path) as mf:
        channels = {cid: ch for cid, ch in mf.channels.items() if want is None or ch.topic in want}
        decoders = {cid: _decoder(ch) for cid, ch in channels.items()}
        try:
            for cid, log_time, chunk, offset in mf.file_order(channels).tolist():
                _seq, data = mf.message(chunk, offset, cid, log_time)
                yield channels[cid].topic, log_time, decoders[cid](data)
        except McapFormatError as exc:
            raise ValueError(f"path: {os.fspath(path)!r}: {exc}") from None


def read_metadata(path: str | os.PathLike) -> dict[str, dict[str, str]]:
    """Metadata records by name (``ssa-sim``; ``ssa-sim-result`` once closed)."""
    with _open(path) as mf:
        return {name: dict(values) for name, values in mf.metadata.items()}


#: packed arrays whose rows have a fixed shape: returned as (rows, *shape)
ROW_SHAPES: dict[tuple[str, str], tuple[int, ...]] = {("SensorTracks", "state"): (4,),
                                                      ("SensorTracks", "covariance"): (4, 4)}


def array(msg, field: str) -> np.ndarray:
    """A packed-array ``bytes`` field of a decoded message as a numpy array of its documented
    dtype: flat, except a track's ``state`` (T, 4) and ``covariance`` (T, 4, 4)."""
    key = (type(msg).DESCRIPTOR.name, field)
    if key not in BYTES_DTYPES:
        raise ValueError(f"field: {key[0]}.{field} is not a packed-array field; expected one of "
                         f"{sorted(f'{m}.{f}' for m, f in BYTES_DTYPES)}")
    flat = np.frombuffer(getattr(msg, field), dtype=BYTES_DTYPES[key])
    shape = ROW_SHAPES.get(key)
    if shape is None:
        return flat
    per_row = int(np.prod(shape))
    if flat.size % per_row:
        raise ValueError(f"{key[0]}.{field}: {flat.size} values; expected a multiple of {per_row} (rows of {shape})")
    return flat.reshape(-1, *shape)


def rebuild_belief(path: str | os.PathLike, sensor_id: int, step: int) -> np.ndarray:
    """Sensor ``sensor_id``'s belief map (N, K) after ``step``: last keyframe at or before it + deltas.

    A simple scan of the file (the replay library seeks with the index).
    """
    current: np.ndarray | None = None
    kf_step = -1
    found = False
    for topic, _t, msg in read_messages(path, ["/ssa/belief_keyframe", "/ssa/belief"]):
        if msg.step > step:
            break
        entry = next((s for s in msg.sensors if s.id == sensor_id), None)
        if entry is None:
            raise ValueError(f"sensor_id: {sensor_id!r} is not in the recording; expected one of "
                             f"{[s.id for s in msg.sensors]}")
        if topic == "/ssa/belief_keyframe":
            current = array(entry, "probabilities").reshape(msg.n_cells, msg.n_states).copy()
            kf_step = msg.step
        elif msg.step > kf_step and current is not None:
            cells = array(entry, "changed_cells")
            current[cells] = array(entry, "changed_probabilities").reshape(len(cells), msg.n_states)
        found = found or msg.step == step
    if current is None:
        raise ValueError(f"step: {step!r}; the recording has no belief keyframe at or before it")
    if not found:
        raise ValueError(f"step: {step!r} is not in the recording")
    return current
