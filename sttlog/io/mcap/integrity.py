"""A fast integrity scan of an MCAP file's chunks, before any decoder touches them.

The Rust MCAP reader (rerun.chunk.McapReader) is fast but can spin forever, holding the
GIL, on a chunk whose bytes were garbled (seen here on uncompressed chunks), and a
garbled chunk it does read can yield garbage messages without a word. So every chunk is
checked first: its record framing, its decompression, its CRC (when the writer stored one)
and the framing of the records inside it. A file that fails the scan is read by the
reference decoder, skipping the bad chunks, with a warning naming them.

MCAP format (https://mcap.dev/spec): magic b"\\x89MCAP0\\r\\n", then records of
opcode (u8), length (u64 LE), content. A Chunk (opcode 0x06) holds message_start_time
(u64), message_end_time (u64), uncompressed_size (u64), uncompressed_crc (u32),
compression (u32 length + string) and records (u64 length + bytes).
"""

from __future__ import annotations

import os
import struct
import zlib
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass

from sttlog.io import progress

MAGIC = b"\x89MCAP0\r\n"
OP_CHUNK = 0x06
OP_FOOTER = 0x02
_IN_CHUNK = (0x03, 0x04, 0x05)  # Schema, Channel, Message
_HDR = struct.Struct("<BQ")
_CHUNK_HEAD = struct.Struct("<QQQI")


@dataclass(frozen=True)
class BadChunk:
    """A chunk that failed the scan: file offset of its record, and why."""

    offset: int
    reason: str


@dataclass(frozen=True)
class Integrity:
    """Result of :func:`scan_mcap`.

    n_chunks : chunks seen; bad_chunks : those that failed; end_offset : where the scan
    stopped; truncated : the file ends inside a record (the recorder died mid-write);
    framing_error : the top-level record framing broke (garbled length), after which
    nothing more could be scanned.
    """

    n_chunks: int
    bad_chunks: tuple[BadChunk, ...]
    end_offset: int
    truncated: bool
    framing_error: str | None

    @property
    def clean(self) -> bool:
        """True when the Rust reader may be given the file."""
        return not self.bad_chunks and self.framing_error is None


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if compression == "":
        return data
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.decompress(data)
    raise ValueError(f"unknown compression {compression!r}")


def _check_chunk(content: bytes) -> str | None:
    """Why a chunk's content is bad, or None."""
    if len(content) < _CHUNK_HEAD.size + 4:
        return "chunk record too short"
    _t0, _t1, usize, crc = _CHUNK_HEAD.unpack_from(content, 0)
    pos = _CHUNK_HEAD.size
    (clen,) = struct.unpack_from("<I", content, pos)
    pos += 4
    if pos + clen + 8 > len(content):
        return "compression field runs past the chunk"
    try:
        compression = content[pos : pos + clen].decode("ascii")
    except UnicodeDecodeError:
        return "compression field is not text"
    pos += clen
    (rlen,) = struct.unpack_from("<Q", content, pos)
    pos += 8
    if pos + rlen != len(content):
        return "records length does not match the chunk length"
    if usize > 1 << 34:
        return f"implausible uncompressed size {usize}"
    try:
        data = _decompress(compression, content[pos:], usize)
    except Exception as err:  # any decompressor error means garbled bytes
        return f"{compression or 'uncompressed'} data does not decompress ({err})"
    if len(data) != usize:
        return f"decompressed to {len(data)} bytes, the chunk says {usize}"
    if crc != 0:
        # a matching CRC means the bytes are those written; no need to walk them
        return None if zlib.crc32(data) == crc else "CRC mismatch"
    # no CRC stored: walk the records inside; their lengths must tile the data exactly
    p, n = 0, len(data)
    while p < n:
        if p + _HDR.size > n:
            return "a record header runs past the end of the chunk"
        op, ln = _HDR.unpack_from(data, p)
        if op not in _IN_CHUNK:
            return f"record opcode 0x{op:02x} cannot be inside a chunk"
        p += _HDR.size + ln
        if p > n:
            return "a record inside the chunk runs past its end"
    return None


def scan_mcap(path: str | os.PathLike[str]) -> Integrity:
    """Scan every chunk of the MCAP file at ``path`` (read once, sequentially; the chunks
    are checked on a thread pool: decompression and CRC release the GIL)."""
    with ThreadPoolExecutor(max(1, min(4, os.cpu_count() or 1))) as pool:
        return _scan(path, pool)


def _scan(path: str | os.PathLike[str], pool: ThreadPoolExecutor) -> Integrity:
    pending: list[tuple[int, Future[str | None]]] = []
    n_chunks = 0
    size = os.path.getsize(path)
    stage = f"checking {os.path.basename(path)}"

    def done(**kw) -> Integrity:
        bad = tuple(BadChunk(o, r) for o, f in pending if (r := f.result()) is not None)
        return Integrity(n_chunks, bad, **kw)

    with open(path, "rb") as fh:
        if fh.read(len(MAGIC)) != MAGIC:
            return done(end_offset=0, truncated=False, framing_error="not an MCAP file")
        off = len(MAGIC)
        while off < size:
            head = fh.read(_HDR.size)
            if len(head) < _HDR.size:
                return done(end_offset=off, truncated=True, framing_error=None)
            op, ln = _HDR.unpack(head)
            if off + _HDR.size + ln > size:
                if op == OP_CHUNK or ln <= size:
                    return done(end_offset=off, truncated=True, framing_error=None)
                return done(end_offset=off, truncated=False,
                            framing_error=f"record at offset {off} claims {ln} bytes")
            if op == OP_CHUNK:
                n_chunks += 1
                pending.append((off, pool.submit(_check_chunk, fh.read(ln))))
                progress.report(stage, off, size)  # a bar on a terminal (sttlog.io.progress)
            else:
                if op == 0 or (op > 0x0F and op < 0x80):
                    return done(end_offset=off, truncated=False,
                                framing_error=f"invalid record opcode 0x{op:02x} at offset {off}")
                fh.seek(ln, os.SEEK_CUR)
                if op == OP_FOOTER:
                    off += _HDR.size + ln
                    break
            off += _HDR.size + ln
    return done(end_offset=off, truncated=False, framing_error=None)


def check_mcap(path: str | os.PathLike[str]) -> Integrity:
    """Scan ``path`` and raise LogError if any chunk is damaged or the framing is broken.

    A file that merely ends early (truncated) passes: its complete part is readable.
    """
    from pathlib import Path

    from sttlog.errors import LogError

    res = scan_mcap(path)
    name = Path(path).name
    if res.framing_error is not None:
        raise LogError(f"{name} is damaged: {res.framing_error}; it cannot be read past "
                       f"byte {res.end_offset}. Copy it again from the recorder's storage.")
    if res.bad_chunks:
        first = res.bad_chunks[0]
        raise LogError(
            f"{name} is damaged: {len(res.bad_chunks)} of {res.n_chunks} chunks fail their "
            f"check (first at byte {first.offset}: {first.reason}). The bytes changed after "
            "recording; copy the file again from the recorder's storage."
        )
    return res
