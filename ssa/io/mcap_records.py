"""MCAP records at the byte level (https://mcap.dev/spec), bounded: the layouts, the walk
over the records of a block, message-index parsing and chunk decompression, each
checking every length before it trusts it (:class:`McapFormatError` otherwise). The
reader (:mod:`ssa.io.mcap_reader`) builds on these."""

from __future__ import annotations

import io
import struct

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode

MAGIC = b"\x89MCAP0\r\n"
FOOTER_LEN = 9 + 20  # opcode, length, summary_start, summary_offset_start, summary_crc
#: Largest uncompressed chunk accepted [bytes] (the recorder writes ~1 MiB chunks).
MAX_CHUNK_BYTES = 1 << 30
CHUNK_CACHE_BYTES = 64 << 20
MSG_HEADER = struct.Struct("<BQHIQQ")  # opcode, length, channel_id, sequence, log_time, publish_time
REC_HEADER = struct.Struct("<BQ")
#: what the mcap record parsers raise on a malformed record body
PARSE_ERRORS = (struct.error, UnicodeDecodeError, EOFError, ValueError, McapError)


def starts_with_magic(path) -> bool:
    """Whether the file at ``path`` opens with the MCAP magic (an MCAP file, whole or not)."""
    with open(path, "rb") as fh:
        return fh.read(len(MAGIC)) == MAGIC


class McapFormatError(ValueError):
    """The file's MCAP structure is damaged or inconsistent (message says where)."""


def body_stream(data: bytes) -> ReadDataStream:
    return ReadDataStream(io.BytesIO(data))


def records(block: bytes, where: str):
    """(opcode, start, end) of each record in ``block``, the body being block[start + 9:end];
    McapFormatError (naming ``where``) for a record cut short or running past the block."""
    pos, n = 0, len(block)
    while pos < n:
        if pos + 9 > n:
            raise McapFormatError(f"{where}: record cut short")
        op, length = REC_HEADER.unpack_from(block, pos)
        end = pos + 9 + length
        if end > n:
            raise McapFormatError(f"{where}: record overruns its block")
        yield op, pos, end
        pos = end


def parse_message_index_block(block: bytes, where: str) -> list[tuple[int, np.ndarray]]:
    """MessageIndex records in ``block`` -> [(channel_id, (M, 2) uint64 [log_time, offset])]."""
    out = []
    for op, pos, end in records(block, where):
        length = end - pos - 9
        if op == Opcode.MESSAGE_INDEX:
            if length < 6:
                raise McapFormatError(f"{where}: message index record too short")
            channel_id, rec_len = struct.unpack_from("<HI", block, pos + 9)
            if rec_len % 16 or 6 + rec_len > length:
                raise McapFormatError(f"{where}: message index record of bad length")
            entries = np.frombuffer(block, dtype="<u8", count=rec_len // 8, offset=pos + 15).reshape(-1, 2)
            out.append((channel_id, entries))
    return out


def decompress(payload: bytes, compression: str, usize: int, pos: int) -> bytes:
    if compression == "":
        data = payload
    elif compression == "zstd":
        import zstandard

        try:
            size = zstandard.frame_content_size(payload)
        except zstandard.ZstdError:
            raise McapFormatError(f"chunk at {pos}: not a zstd frame") from None
        if size not in (-1, usize):
            raise McapFormatError(f"chunk at {pos}: zstd frame size {size} != chunk size {usize}")
        try:
            data = zstandard.ZstdDecompressor().decompress(payload, max_output_size=usize)
        except zstandard.ZstdError as exc:
            raise McapFormatError(f"chunk at {pos}: zstd data corrupt ({exc})") from None
    elif compression == "lz4":
        import lz4.frame

        try:
            d = lz4.frame.LZ4FrameDecompressor()
            data = d.decompress(payload, max_length=usize + 1)
        except RuntimeError as exc:
            raise McapFormatError(f"chunk at {pos}: lz4 data corrupt ({exc})") from None
    else:
        raise McapFormatError(f"chunk at {pos}: unsupported compression {compression!r}")
    if len(data) != usize:
        raise McapFormatError(f"chunk at {pos}: {len(data)} bytes decompressed, expected {usize}")
    return data
