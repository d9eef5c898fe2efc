"""Messages of the chunk a recording was cut in the middle of.

A recorder that dies while writing a chunk leaves a partial Chunk record at the end of the
file. Readers drop it whole; the complete messages inside are still there: uncompressed,
or in the finished zstd blocks / lz4 blocks before the cut. This module finds that record,
decompresses what it can and returns the complete Message records (and any Schema and
Channel records), for the reference decoder.
"""

from __future__ import annotations

import os
import struct
from dataclasses import dataclass, field
from pathlib import Path

import lz4.frame
import zstandard

from sttlog.io.mcap.files import MCAP_MAGIC

_CHUNK, _SCHEMA, _CHANNEL, _MESSAGE = 0x06, 0x03, 0x04, 0x05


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


def _string(buf: memoryview, pos: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", buf, pos)
    return bytes(buf[pos + 4 : pos + 4 + n]).decode(), pos + 4 + n


def partial_chunk_offset(path: str | os.PathLike[str]) -> int | None:
    """Byte offset of a Chunk record cut by the end of the file, or None.

    Walks the top-level records by their length prefixes (no decompression).
    """
    size = os.path.getsize(path)
    with open(path, "rb") as fh:
        if fh.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            return None
        pos = len(MCAP_MAGIC)
        while pos + 9 <= size:
            fh.seek(pos)
            head = fh.read(9)
            op, length = head[0], struct.unpack("<Q", head[1:])[0]
            if pos + 9 + length > size:
                return pos if op == _CHUNK else None
            pos += 9 + length
    return None


def salvage_partial_chunk(path: str | os.PathLike[str]) -> Salvage | None:
    """The complete records inside a chunk cut by the end of the file (None: no such chunk)."""
    off = partial_chunk_offset(path)
    if off is None:
        return None
    with open(Path(path), "rb") as fh:
        fh.seek(off + 9)
        body = memoryview(fh.read())
    pos = 8 + 8 + 8 + 4  # start time, end time, uncompressed size, crc
    if len(body) < pos + 4:
        return Salvage(off)
    compression, pos = _string(body, pos)
    if len(body) < pos + 8:
        return Salvage(off)
    pos += 8  # records length
    data = bytes(body[pos:])
    try:
        if compression == "zstd":
            data = zstandard.ZstdDecompressor().decompressobj().decompress(data)
        elif compression == "lz4":
            data = lz4.frame.LZ4FrameDecompressor().decompress(data)
        elif compression != "":
            return Salvage(off)
    except (zstandard.ZstdError, RuntimeError):
        return Salvage(off)
    out = Salvage(off)
    buf = memoryview(data)
    p = 0
    while p + 9 <= len(buf):
        op = buf[p]
        (length,) = struct.unpack_from("<Q", buf, p + 1)
        start, end = p + 9, p + 9 + length
        if end > len(buf):
            break  # the record the cut went through
        if op == _MESSAGE:
            cid, _seq, log_time, _pub = struct.unpack_from("<HIQQ", buf, start)
            out.messages.append((cid, log_time, bytes(buf[start + 22 : end])))
        elif op == _CHANNEL:
            cid, sid = struct.unpack_from("<HH", buf, start)
            topic, q = _string(buf, start + 4)
            enc, q = _string(buf, q)
            out.channels[cid] = (topic, sid, enc)
        elif op == _SCHEMA:
            (sid,) = struct.unpack_from("<H", buf, start)
            name, q = _string(buf, start + 2)
            enc, q = _string(buf, q)
            (n,) = struct.unpack_from("<I", buf, q)
            out.schemas[sid] = (name, enc, bytes(buf[q + 4 : q + 4 + n]))
        p = end
    return out
