"""Bounded, index-driven access to the records of an MCAP file: ssa-sim's one MCAP reader.

The replay (``ssa.replay``), the Foxglove export (through the replay) and the simple scans
of :mod:`ssa.io.reading` all read recordings through :class:`McapFile`.

The replay reads only what a query needs: the summary section (schemas, channels, chunk
indexes, metadata indexes) and each chunk's message index records, or, for a file
without a footer (a killed run), the same facts collected by a walk over the top-level
record headers, which reads no message data. Messages are then fetched by (chunk,
offset) from one decompressed chunk at a time (a small LRU cache of chunks).

Every length and offset read from the file is checked against the file size before
anything is allocated, every chunk's CRC is checked when it is decompressed, and every
message fetched through an index must be the record the index promised (opcode,
channel, log time). Any inconsistency raises :class:`McapFormatError`; the caller turns
it into a user-facing error. The record layouts are those of the MCAP specification
(https://mcap.dev/spec); record bodies are parsed with ``mcap.records`` over bounded
buffers.
"""

from __future__ import annotations

import os
import struct
import zlib
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np
from mcap.opcode import Opcode
from mcap.records import Channel, ChunkIndex, Metadata, MetadataIndex, Schema, Statistics

from ssa.io.mcap_records import (CHUNK_CACHE_BYTES, FOOTER_LEN, MAGIC, MAX_CHUNK_BYTES, MSG_HEADER, PARSE_ERRORS,
                                 REC_HEADER, McapFormatError, body_stream, decompress, parse_message_index_block,
                                 records)

@dataclass
class ChunkInfo:
    """Where one chunk record is and what its header says."""

    offset: int  # file offset of the chunk record (its opcode byte)
    length: int  # record body length [bytes]
    start_time: int  # message_start_time [ns]
    end_time: int  # message_end_time [ns]
    uncompressed_size: int
    compression: str
    indexed: bool  # message index records were found for this chunk
    crc: int | None = None  # uncompressed CRC32 (0: not written); None until the header was read


@dataclass
class ChannelInfo:
    id: int
    topic: str
    message_encoding: str
    schema_name: str
    schema_encoding: str
    schema_id: int = 0  # 0: no schema
    schema_data: bytes = b""
    metadata: dict = field(default_factory=dict)  # the channel record's metadata


@dataclass
class _Entries:
    """Message index entries of one channel: (M, 2) uint64 [log_time, offset] blocks and their chunk."""

    blocks: list = field(default_factory=list)
    chunk: list = field(default_factory=list)


class McapFile:
    """An MCAP file opened for indexed reads.

    Attributes after construction: ``size``, ``finished`` (footer and end magic present,
    summary read), ``index_note`` (why the summary was not used, or None), ``channels``
    (id -> :class:`ChannelInfo`), ``metadata`` (name -> dict), ``chunks``
    (:class:`ChunkInfo` list in file order), ``cut_at`` (offset where a truncated file's
    readable records end, or None).
    """

    def __init__(self, path: str | os.PathLike):
        self.path = os.fspath(path)
        self._fh = open(self.path, "rb")
        try:
            self.size = os.fstat(self._fh.fileno()).st_size
            if self.size < 8 or self._read(0, 8) != MAGIC:
                raise McapFormatError("not an MCAP file (no MCAP magic at the start)")
            self._schemas: dict[int, Schema] = {}
            self._channels: dict[int, Channel] = {}
            self.metadata: dict[str, dict[str, str]] = {}
            self.chunks: list[ChunkInfo] = []
            self._pending: dict[int, _Entries] = {}
            self.finished = False
            self.index_note: str | None = None
            self.cut_at: int | None = None
            self.statistics: Statistics | None = None
            self._cache: OrderedDict[int, bytes] = OrderedDict()
            self._cache_bytes = 0
            summary_start = self._footer()
            if summary_start:
                try:
                    self._read_summary(summary_start)
                    self.finished = True
                except McapFormatError as exc:
                    self.index_note = f"summary section unreadable ({exc}); index rebuilt from the data section"
                    self._reset()
            elif summary_start == 0:
                self.index_note = "no summary section"
            else:
                self.index_note = "no valid footer at the end of the file; index rebuilt from the data section"
            if not self.finished:
                self._walk()
            self._index_unindexed_chunks()
            self._resolve_channels()
            self._build_tables()
        except BaseException:
            self._fh.close()
            raise

    # -- low level ---------------------------------------------------------------------

    def close(self) -> None:
        self._fh.close()

    @property
    def closed(self) -> bool:
        return self._fh.closed

    def __enter__(self) -> McapFile:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _read(self, pos: int, n: int) -> bytes:
        if pos < 0 or n < 0 or pos + n > self.size:
            raise McapFormatError(f"offset {pos} + {n} bytes lies outside the file ({self.size} bytes)")
        self._fh.seek(pos)
        data = self._fh.read(n)
        if len(data) != n:
            raise McapFormatError(f"short read at offset {pos} (file changed while reading?)")
        return data

    def _reset(self) -> None:
        self._schemas.clear()
        self._channels.clear()
        self.metadata.clear()
        self.chunks.clear()
        self._pending.clear()
        self.statistics = None

    def _footer(self) -> int | None:
        """summary_start from a valid footer (0: footer without summary), None if no footer."""
        if self.size < 8 + FOOTER_LEN + 8:
            return None
        tail = self._read(self.size - FOOTER_LEN - 8, FOOTER_LEN + 8)
        if tail[-8:] != MAGIC:
            return None
        op, length = REC_HEADER.unpack_from(tail, 0)
        if op != Opcode.FOOTER or length != 20:
            return None
        summary_start, _offset_start, crc = struct.unpack_from("<QQI", tail, 9)
        self._footer_crc = (crc, tail[:9 + 16])
        return summary_start

    # -- summary path ------------------------------------------------------------------

    def _read_summary(self, start: int) -> None:
        end = self.size - FOOTER_LEN - 8
        if not 8 <= start <= end:
            raise McapFormatError(f"summary_start {start} outside the file")
        data = self._read(start, end - start)
        crc, footer_head = self._footer_crc
        if crc and zlib.crc32(footer_head, zlib.crc32(data)) != crc:
            raise McapFormatError("summary CRC mismatch")
        chunk_indexes: list[ChunkIndex] = []
        metadata_indexes: list[MetadataIndex] = []
        try:
            for op, pos, end in records(data, "summary section"):
                body = data[pos + 9:end]
                if op == Opcode.SCHEMA:
                    s = Schema.read(body_stream(body))
                    self._schemas[s.id] = s
                elif op == Opcode.CHANNEL:
                    c = Channel.read(body_stream(body))
                    self._channels[c.id] = c
                elif op == Opcode.CHUNK_INDEX:
                    chunk_indexes.append(ChunkIndex.read(body_stream(body)))
                elif op == Opcode.METADATA_INDEX:
                    metadata_indexes.append(MetadataIndex.read(body_stream(body)))
                elif op == Opcode.STATISTICS:
                    self.statistics = Statistics.read(body_stream(body))
        except PARSE_ERRORS as exc:
            raise McapFormatError(f"summary record unreadable ({type(exc).__name__})") from None
        for mi in metadata_indexes:
            self._read_metadata_at(mi.offset, mi.length)
        for ci in chunk_indexes:
            if ci.uncompressed_size > MAX_CHUNK_BYTES:
                raise McapFormatError(f"chunk at {ci.chunk_start_offset}: uncompressed size {ci.uncompressed_size}")
            if not (0 < ci.chunk_start_offset and ci.chunk_start_offset + ci.chunk_length <= self.size):
                raise McapFormatError(f"chunk index points outside the file ({ci.chunk_start_offset})")
            info = ChunkInfo(offset=ci.chunk_start_offset, length=ci.chunk_length - 9,
                             start_time=ci.message_start_time, end_time=ci.message_end_time,
                             uncompressed_size=ci.uncompressed_size, compression=ci.compression,
                             indexed=bool(ci.message_index_offsets))
            self.chunks.append(info)
            if info.indexed:
                first = min(ci.message_index_offsets.values())
                block = self._read(first, ci.message_index_length)
                self._add_index(len(self.chunks) - 1, parse_message_index_block(block, f"chunk at {info.offset}"))

    def _read_metadata_at(self, offset: int, length: int) -> None:
        head = self._read(offset, 9)
        op, body_len = REC_HEADER.unpack(head)
        if op != Opcode.METADATA or body_len + 9 != length:
            raise McapFormatError(f"metadata index points at no metadata record ({offset})")
        self._add_metadata(self._read(offset + 9, body_len))

    def _add_metadata(self, body: bytes) -> None:
        try:
            m = Metadata.read(body_stream(body))
        except PARSE_ERRORS as exc:
            raise McapFormatError(f"metadata record unreadable ({type(exc).__name__})") from None
        self.metadata[m.name] = dict(m.metadata)

    # -- walk path (no usable summary) -------------------------------------------------

    def _walk(self) -> None:
        """Collect chunks, message indexes and metadata from the top-level records.

        If the records stop short of the end (a killed run, a cut file), the last chunk's
        message index may be incomplete, so that chunk is re-indexed from its records.
        """
        pos = 8
        last_chunk: int | None = None
        while pos + 9 <= self.size:
            op, length = REC_HEADER.unpack(self._read(pos, 9))
            end = pos + 9 + length
            if end > self.size:
                break
            if op == Opcode.CHUNK:
                self.chunks.append(self._chunk_header(pos, length))
                last_chunk = len(self.chunks) - 1
            elif op == Opcode.MESSAGE_INDEX:
                if last_chunk is not None and length <= MAX_CHUNK_BYTES:
                    parsed = parse_message_index_block(self._read(pos, 9 + length), f"message index at {pos}")
                    self.chunks[last_chunk].indexed = True
                    self._add_index(last_chunk, parsed)
            else:
                last_chunk = None
                if op == Opcode.METADATA and length <= MAX_CHUNK_BYTES:
                    self._add_metadata(self._read(pos + 9, length))
                elif op in (Opcode.SCHEMA, Opcode.CHANNEL) and length <= MAX_CHUNK_BYTES:
                    self._add_schema_or_channel(op, self._read(pos + 9, length))
                elif op in (Opcode.DATA_END, Opcode.FOOTER):
                    return
            pos = end
        self.cut_at = pos
        if self.chunks and self.chunks[-1].indexed:
            # the index records of the last chunk may be cut: list its messages from the chunk itself
            i = len(self.chunks) - 1
            for e in self._pending.values():
                keep = [j for j, ch in enumerate(e.chunk) if ch != i]
                e.blocks[:] = [e.blocks[j] for j in keep]
                e.chunk[:] = [e.chunk[j] for j in keep]
            self.chunks[-1].indexed = False

    def _add_schema_or_channel(self, op: int, body: bytes) -> None:
        try:
            if op == Opcode.SCHEMA:
                s = Schema.read(body_stream(body))
                self._schemas[s.id] = s
            else:
                c = Channel.read(body_stream(body))
                self._channels[c.id] = c
        except PARSE_ERRORS as exc:
            raise McapFormatError(f"schema/channel record unreadable ({type(exc).__name__})") from None

    def _chunk_header(self, pos: int, length: int) -> ChunkInfo:
        if length < 40:
            raise McapFormatError(f"chunk at {pos}: record too short")
        start, end, usize, crc, clen = struct.unpack("<QQQII", self._read(pos + 9, 32))
        if 32 + clen + 8 > length:
            raise McapFormatError(f"chunk at {pos}: bad compression field")
        comp_bytes = self._read(pos + 41, clen)
        (data_len,) = struct.unpack("<Q", self._read(pos + 41 + clen, 8))
        if 32 + clen + 8 + data_len != length:
            raise McapFormatError(f"chunk at {pos}: data length {data_len} does not fit its record")
        if usize > MAX_CHUNK_BYTES:
            raise McapFormatError(f"chunk at {pos}: uncompressed size {usize}")
        try:
            compression = comp_bytes.decode("utf-8")
        except UnicodeDecodeError:
            raise McapFormatError(f"chunk at {pos}: bad compression name") from None
        return ChunkInfo(offset=pos, length=length, start_time=start, end_time=end, uncompressed_size=usize,
                         compression=compression, indexed=False, crc=crc)

    # -- index tables ------------------------------------------------------------------

    def _add_index(self, chunk: int, parsed: list[tuple[int, np.ndarray]]) -> None:
        for channel_id, entries in parsed:
            e = self._pending.setdefault(channel_id, _Entries())
            e.blocks.append(entries)
            e.chunk.append(chunk)

    def _index_unindexed_chunks(self) -> None:
        """Chunks without message index records: decompress and list their messages."""
        for i, c in enumerate(self.chunks):
            if c.indexed:
                continue
            found: dict[int, list[tuple[int, int]]] = {}
            for op, pos, rec in self._iter_chunkrecords(i):
                if op == Opcode.MESSAGE:
                    found.setdefault(rec[0], []).append((rec[2], pos))
            self._add_index(i, [(cid, np.array(v, dtype=np.uint64).reshape(-1, 2)) for cid, v in found.items()])
            c.indexed = True

    def _iter_chunkrecords(self, i: int):
        """(opcode, offset, parsed) for every record of chunk i; schemas/channels are registered."""
        data = self.chunk_data(i)
        for op, pos, end in records(data, f"chunk at {self.chunks[i].offset}"):
            length = end - pos - 9
            if op == Opcode.MESSAGE:
                if length < 22:
                    raise McapFormatError(f"chunk at {self.chunks[i].offset}: message record too short")
                cid, seq, log_time, _pub = struct.unpack_from("<HIQQ", data, pos + 9)
                yield op, pos, (cid, seq, log_time)
            elif op in (Opcode.SCHEMA, Opcode.CHANNEL):
                self._add_schema_or_channel(op, data[pos + 9:end])
                yield op, pos, None

    def _resolve_channels(self) -> None:
        """Make sure every indexed channel (and its schema) is known; channels may live in chunks."""
        missing = [cid for cid in self._pending if cid not in self._channels]
        i = 0
        while missing and i < len(self.chunks):
            for _ in self._iter_chunkrecords(i):
                pass
            missing = [cid for cid in missing if cid not in self._channels]
            i += 1
        self.channels: dict[int, ChannelInfo] = {}
        for cid, ch in self._channels.items():
            schema = self._schemas.get(ch.schema_id)
            self.channels[cid] = ChannelInfo(id=cid, topic=ch.topic, message_encoding=ch.message_encoding,
                                             schema_name=schema.name if schema else "",
                                             schema_encoding=schema.encoding if schema else "",
                                             schema_id=ch.schema_id if schema else 0,
                                             schema_data=bytes(schema.data) if schema else b"",
                                             metadata=dict(ch.metadata))

    def _build_tables(self) -> None:
        """Per channel: (log_time, chunk, offset) int64 arrays sorted by log time, checked against the chunks."""
        self.tables: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        usize = np.array([c.uncompressed_size for c in self.chunks], dtype=np.int64)
        for cid, e in self._pending.items():
            if cid not in self.channels:
                continue
            entries = np.concatenate(e.blocks) if e.blocks else np.empty((0, 2), np.uint64)
            ch = np.repeat(np.array(e.chunk, dtype=np.int64), [len(b) for b in e.blocks])
            if len(entries) and (int(entries[:, 0].max()) >= 1 << 63 or int(entries[:, 1].max()) >= 1 << 62):
                raise McapFormatError(f"message index of channel {cid}: bad log time or offset")
            lt = entries[:, 0].astype(np.int64)
            off = entries[:, 1].astype(np.int64)
            if np.any(off + MSG_HEADER.size > usize[ch]):
                bad = int(ch[np.argmax(off + MSG_HEADER.size > usize[ch])])
                raise McapFormatError(f"message index of chunk at {self.chunks[bad].offset} points outside it")
            order = np.lexsort((off, ch, lt))
            self.tables[cid] = (lt[order], ch[order], off[order])
        self._pending = {}

    # -- data --------------------------------------------------------------------------

    def _payload(self, i: int) -> tuple[bytes, ChunkInfo]:
        """Chunk ``i``'s compressed bytes and header, checked against its index entry (file I/O)."""
        c = self.chunks[i]
        pos = c.offset
        op, length = REC_HEADER.unpack(self._read(pos, 9))
        if op != Opcode.CHUNK:
            raise McapFormatError(f"no chunk record at offset {pos}")
        info = self._chunk_header(pos, length)
        if (info.start_time, info.end_time, info.uncompressed_size, info.compression) != \
                (c.start_time, c.end_time, c.uncompressed_size, c.compression):
            raise McapFormatError(f"chunk at {pos} does not match its index entry")
        clen = len(info.compression.encode("utf-8"))
        return self._read(pos + 9 + 32 + clen + 8, length - 32 - clen - 8), info

    @staticmethod
    def _unpack(payload: bytes, info: ChunkInfo) -> bytes:
        """Decompress and CRC-check a chunk payload."""
        data = decompress(payload, info.compression, info.uncompressed_size, info.offset)
        if info.crc and zlib.crc32(data) != info.crc:
            raise McapFormatError(f"chunk at offset {info.offset}: CRC mismatch (corrupt data)")
        return data

    def _put(self, i: int, data: bytes) -> None:
        self._cache[i] = data
        self._cache_bytes += len(data)
        while self._cache_bytes > CHUNK_CACHE_BYTES and len(self._cache) > 1:
            _, old = self._cache.popitem(last=False)
            self._cache_bytes -= len(old)

    def chunk_data(self, i: int) -> bytes:
        """Decompressed records of chunk ``i`` (CRC checked), cached."""
        data = self._cache.get(i)
        if data is not None:
            self._cache.move_to_end(i)
            return data
        data = self._unpack(*self._payload(i))
        self._put(i, data)
        return data

    def message(self, chunk: int, offset: int, channel_id: int, log_time: int) -> tuple[int, bytes]:
        """(sequence, payload) of the message record at ``offset`` in chunk ``chunk``, checked."""
        seq, _pub, payload = self.record(chunk, offset, channel_id, log_time)
        return seq, payload

    def file_order(self, channel_ids=None) -> np.ndarray:
        """(M, 4) int64 rows (channel_id, log_time, chunk, offset) of the indexed messages, in file order.

        ``channel_ids``: only these channels (None: all).
        """
        keep = self.tables if channel_ids is None else {c: self.tables[c] for c in channel_ids if c in self.tables}
        rows = [np.stack([np.full(len(lt), cid), lt, ch, off], 1) for cid, (lt, ch, off) in keep.items()]
        rows = np.concatenate(rows) if rows else np.empty((0, 4), np.int64)
        return rows[np.lexsort((rows[:, 3], rows[:, 2]))]

    def record(self, chunk: int, offset: int, channel_id: int, log_time: int) -> tuple[int, int, bytes]:
        """(sequence, publish_time, payload) of the message record at ``offset`` in chunk ``chunk``, checked."""
        data = self.chunk_data(chunk)
        if offset + MSG_HEADER.size > len(data):
            raise McapFormatError(f"message offset {offset} outside chunk at {self.chunks[chunk].offset}")
        op, length, cid, seq, lt, pub = MSG_HEADER.unpack_from(data, offset)
        if op != Opcode.MESSAGE or cid != channel_id or lt != log_time or length < 22 or \
                offset + 9 + length > len(data):
            raise McapFormatError(f"message index of chunk at {self.chunks[chunk].offset} does not match "
                                  f"the record at {offset}")
        return seq, pub, data[offset + MSG_HEADER.size:offset + 9 + length]


