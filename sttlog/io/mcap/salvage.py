"""Messages of the chunk a recording was cut in the middle of.

A recorder that dies while writing a chunk leaves a partial Chunk record at the end of the
file. Readers drop it whole; the complete messages inside are still there: uncompressed,
or in the finished zstd blocks / lz4 blocks before the cut. This module finds that record,
decompresses what it can and returns the complete Message records (and any Schema and
Channel records), for the reference decoder.

The ``mcap`` package does the parsing: :class:`~sttlog.io.mcap.integrity.RecordWalk` (its
StreamReader) finds the record the file ends in, ``Chunk.read`` parses that chunk's
fields (its data is whatever was written before the cut), and a StreamReader over the
decompressed part parses the records inside, stopping at the one the cut went through.
What no mcap API does is the step between: decompress the *prefix* of a chunk (mcap
decompresses whole chunks only, and refuses a partial one), done here with the
compressors' streaming decoders
(tests/io/test_io_files.py::test_complete_messages_of_the_chunk_cut_in_the_middle_are_salvaged).
"""

from __future__ import annotations

import io
import os
from dataclasses import dataclass, field

from mcap.data_stream import ReadDataStream
from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import StreamReader

from sttlog.io.mcap.integrity import OP_CHUNK, READ_ERRORS, RecordWalk

_HEADER = 9  # opcode (u8) and length (u64) of a record


@dataclass(frozen=True)
class Salvage:
    """What the partial last chunk still holds.

    ``messages``: (channel_id, log_time ns, CDR bytes); ``channels``: id -> (topic, schema
    id, message encoding); ``schemas``: id -> (name, encoding, data), both only those
    declared inside the partial chunk.
    """

    offset: int
    messages: list[tuple[int, int, bytes]] = field(default_factory=list)
    channels: dict[int, tuple[str, int, str]] = field(default_factory=dict)
    schemas: dict[int, tuple[str, str, bytes]] = field(default_factory=dict)


def partial_chunk_offset(path: str | os.PathLike[str]) -> int | None:
    """Byte offset of a Chunk record cut by the end of the file, or None."""
    with open(path, "rb") as fh:
        walk = RecordWalk(fh, os.path.getsize(path))
        for _ in walk.chunks():
            pass
    return walk.cut[0] if walk.cut is not None and walk.cut[1] == OP_CHUNK else None


def _decompressed_prefix(compression: str, data: bytes) -> bytes | None:
    """The bytes that the complete compressed blocks of ``data`` decode to (None: unknown
    compression or garbled bytes)."""
    try:
        if compression == "zstd":
            import zstandard

            return zstandard.ZstdDecompressor().decompressobj().decompress(data)
        if compression == "lz4":
            import lz4.frame

            return lz4.frame.LZ4FrameDecompressor().decompress(data)
    except Exception:  # zstandard.ZstdError, lz4's RuntimeError: garbled bytes before the cut
        return None
    return data if compression == "" else None


def salvage_partial_chunk(path: str | os.PathLike[str]) -> Salvage | None:
    """The complete records inside a chunk cut by the end of the file (None: no such chunk)."""
    off = partial_chunk_offset(path)
    if off is None:
        return None
    with open(path, "rb") as fh:
        fh.seek(off + _HEADER)
        body = fh.read()
    out = Salvage(off)
    try:
        chunk = Chunk.read(ReadDataStream(io.BytesIO(body)))
    except READ_ERRORS:  # the cut went through the chunk's own fields
        return out
    data = _decompressed_prefix(chunk.compression, chunk.data)
    if not data:
        return out
    records = StreamReader(io.BytesIO(data), skip_magic=True, record_size_limit=len(data))
    try:
        for rec in records.records:
            if isinstance(rec, Message):
                out.messages.append((rec.channel_id, rec.log_time, rec.data))
            elif isinstance(rec, Channel):
                out.channels[rec.id] = (rec.topic, rec.schema_id, rec.message_encoding)
            elif isinstance(rec, Schema):
                out.schemas[rec.id] = (rec.name, rec.encoding, rec.data)
    except READ_ERRORS:  # the record the cut went through (or the end of the prefix)
        pass
    return out
