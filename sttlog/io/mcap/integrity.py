"""A fast integrity scan of an MCAP file's chunks, before any decoder touches them.

The Rust MCAP reader (rerun.chunk.McapReader) is fast but can spin forever, holding the
GIL, on a chunk whose bytes were garbled (seen here on uncompressed chunks), and a
garbled chunk it does read can yield garbage messages without a word. So every chunk is
checked first: its record framing, its decompression, its CRC (when the writer stored one)
and, without a CRC, the framing of the records inside it. A file that fails is refused
with an error naming the first bad chunk's byte offset (:func:`check_mcap`).

The ``mcap`` package does the reading: its ``StreamReader`` walks the top-level records
(``emit_chunks=True``, ``record_size_limit``) and parses each Chunk record, and
``get_chunk_data_stream`` (the first half of ``breakup_chunk(chunk, validate_crc=True)``)
decompresses a chunk and checks its CRC. What it does not do, and :class:`RecordWalk`
adds through StreamReader's one per-record hook (``_read_record``):

- say where a record starts (the error must name the byte offset);
- keep a record's fields inside the record's length: StreamReader trusts the inner length
  fields, so a garbled chunk ``records`` length reads on into the next records and
  misaligns the rest of the walk, and a huge one asks the OS for that many bytes
  (tests/io/test_integrity.py::test_a_chunk_whose_records_length_is_garbled_is_named and
  ::test_a_length_field_of_2_63_is_an_error_not_an_allocation);
- tell a file cut short (no end magic, and the last record runs past the end: readable up
  to it) from garbled framing (an opcode no MCAP writer writes, a length past
  ``record_size_limit``, or past the end of a file that does end with the magic);
- skip the records the scan does not need unparsed: the library parses every Message
  Index entry in Python, which alone would take longer than the whole scan.

A chunk without a CRC has its inner records walked by hand (:func:`_records_tile`): the
library's ``breakup_chunk`` takes their lengths as given (a Message whose length runs past
the chunk comes back holding the rest of it; Schema and Channel lengths are not read at
all), so a garbled length passes it
(tests/io/test_integrity.py::test_records_are_walked_when_no_crc_was_stored), and it
builds a Python object per message, far too slow to run before every read.

MCAP format (https://mcap.dev/spec): magic, then records of opcode (u8), length (u64 LE),
content; a Chunk holds start/end time, uncompressed size and CRC, compression and records.
"""

from __future__ import annotations

import os
import struct
from collections.abc import Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from typing import IO, Any

from mcap.exceptions import InvalidMagic, McapError, RecordLengthLimitExceeded
from mcap.opcode import Opcode
from mcap.records import Chunk
from mcap.stream_reader import CRCValidationError, StreamReader, get_chunk_data_stream

from sttlog.io import progress
from sttlog.io.mcap.files import MCAP_MAGIC
from sttlog.jit import available_workers

MAGIC = MCAP_MAGIC
OP_CHUNK = int(Opcode.CHUNK)
#: Longest record (and largest uncompressed chunk) believed: the mcap package's own default
#: ``record_size_limit``. A length field beyond it is garbled, not a file cut short.
MAX_RECORD = 4 << 30
_KNOWN = frozenset(int(o) for o in Opcode)
_IN_CHUNK = (int(Opcode.SCHEMA), int(Opcode.CHANNEL), int(Opcode.MESSAGE))
_HDR = struct.Struct("<BQ")
#: What mcap's readers raise on bytes that are not a valid record.
READ_ERRORS = (McapError, struct.error, ValueError, EOFError, MemoryError, OverflowError)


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


class _Bounded:
    """A file read through, whose reads stop at ``end`` (the current record's last byte)."""

    def __init__(self, fh: IO[bytes]) -> None:
        self.fh, self.pos, self.end, self.overrun = fh, 0, -1, False

    def read(self, n: int = -1) -> bytes:
        if self.end >= 0 and (n < 0 or self.pos + n > self.end):
            self.overrun, n = True, self.end - self.pos
        data = self.fh.read(n)
        self.pos += len(data)
        return data


class _Stop(Exception):
    """Why the walk stops at ``offset``: ``"cut"`` (the file ends inside the record there,
    of ``opcode``), ``"footer"`` (offset: the footer's end; the walk is complete) or
    ``"garbled"`` (the framing breaks there, ``why``)."""

    def __init__(self, kind: str, offset: int, opcode: int = 0, why: str = "") -> None:
        super().__init__(kind, offset)
        self.kind, self.offset, self.opcode, self.why = kind, offset, opcode, why


class _Reader(StreamReader):
    """mcap's StreamReader, told where each record starts and kept inside its length."""

    def __init__(self, src: _Bounded, size: int, whole: bool) -> None:
        super().__init__(src, emit_chunks=True,  # type: ignore[arg-type]
                         record_size_limit=MAX_RECORD)
        self.src, self.size, self.whole = src, size, whole
        self.at, self.done = 0, len(MAGIC)

    def _read_record(self, opcode: int, length: int) -> Any:
        start = self.src.pos - _HDR.size
        if opcode not in _KNOWN and opcode < 0x80:  # 0x80-0xff: user records, skipped
            raise _Stop("garbled", start,
                        why=f"invalid record opcode 0x{opcode:02x} at offset {start}")
        if start + _HDR.size + length > self.size:
            # a file that ends with the magic was not cut short: the length is garbled;
            # one that does not was cut in this record (its length is within MAX_RECORD)
            if not self.whole:
                raise _Stop("cut", start, opcode)
            raise _Stop("garbled", start, why=f"record at offset {start} claims {length} "
                                              f"bytes, past the end of the file ({self.size} "
                                              "bytes)")
        self.at, self.done = start, start + _HDR.size + length
        if opcode == Opcode.FOOTER:
            raise _Stop("footer", start + _HDR.size + length)
        if opcode != OP_CHUNK:
            return None  # not needed: StreamReader skips it as padding, unparsed
        self.src.end, self.src.overrun = start + _HDR.size + length, False
        try:
            rec: object = super()._read_record(opcode, length)
        except READ_ERRORS as err:  # UnicodeDecodeError is a ValueError
            rec = f"chunk record does not parse ({type(err).__name__} {err})".replace(" )", ")")
        finally:
            self.src.end = -1
        if self.src.overrun:
            rec = "a length field inside the chunk record runs past its end"
        elif self.src.pos != start + _HDR.size + length and not isinstance(rec, str):
            rec = "the chunk record is longer than its fields"  # no writer pads a chunk
        return rec


class RecordWalk:
    """The top-level records of an MCAP file, front to back, by mcap's StreamReader.

    Iterating :meth:`chunks` yields ``(offset, Chunk)`` for each chunk record, or
    ``(offset, reason)`` for one that does not parse; afterwards ``end_offset``,
    ``truncated``, ``cut`` (offset and opcode of the record the file ends in) and
    ``framing_error`` say how the walk ended.
    """

    def __init__(self, fh: IO[bytes], size: int) -> None:
        self._fh, self.size = fh, size
        self.end_offset, self.truncated = 0, False
        self.framing_error: str | None = None
        self.cut: tuple[int, int] | None = None

    def chunks(self) -> Iterator[tuple[int, Chunk | str]]:
        fh = self._fh
        whole = False
        if self.size >= 2 * len(MAGIC):
            fh.seek(self.size - len(MAGIC))
            whole = fh.read(len(MAGIC)) == MAGIC
        fh.seek(0)
        src = _Bounded(fh)
        reader = _Reader(src, self.size, whole)
        try:
            for rec in reader.records:
                if reader.done == len(MAGIC):  # a record came back without the hook's check
                    raise RuntimeError("mcap's StreamReader no longer reads records through "
                                       "_read_record: update sttlog.io.mcap.integrity")
                yield reader.at, rec  # type: ignore[misc]
        except _Stop as stop:
            self.end_offset = stop.offset
            if stop.kind == "cut":
                self.cut, self.truncated = (stop.offset, stop.opcode), True
            elif stop.kind == "garbled":
                self.framing_error = stop.why
        except RecordLengthLimitExceeded as err:
            self.end_offset = src.pos - _HDR.size
            self.framing_error = f"record at offset {self.end_offset}: {err}"
        except READ_ERRORS as err:
            if isinstance(err, InvalidMagic) or src.pos < len(MAGIC):
                self.framing_error = "not an MCAP file"
            elif src.pos >= self.size:  # ended inside a record header, or between two
                self.truncated, self.end_offset = True, reader.done
            else:
                self.end_offset = reader.done
                self.framing_error = (f"the record at offset {reader.done} does not parse "
                                      f"({type(err).__name__} {err})")
        else:  # the reader stopped without a footer (it never does): treat as cut short
            self.truncated, self.end_offset = True, reader.done


def _records_tile(data: bytes) -> str | None:
    """Why the records of an uncompressed chunk do not tile it exactly, or None."""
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


def _check_chunk(chunk: Chunk | str) -> str | None:
    """Why a chunk is bad, or None (runs on a worker thread: zstd, lz4, crc32 free the GIL)."""
    if isinstance(chunk, str):
        return chunk
    usize = chunk.uncompressed_size
    if usize > MAX_RECORD:
        return f"implausible uncompressed size {usize}"
    if chunk.compression not in ("", "zstd", "lz4"):
        return f"unknown compression {chunk.compression!r}"
    try:
        stream, n = get_chunk_data_stream(chunk, validate_crc=True)
    except CRCValidationError:
        return "CRC mismatch"
    except Exception as err:  # any decompressor error means garbled bytes
        return f"{chunk.compression or 'uncompressed'} data does not decompress ({err})"
    if n != usize:
        return f"decompressed to {n} bytes, the chunk says {usize}"
    if chunk.uncompressed_crc != 0:
        return None  # a matching CRC means the bytes are those written
    return _records_tile(stream.read(n))


def scan_mcap(path: str | os.PathLike[str]) -> Integrity:
    """Scan every chunk of the MCAP file at ``path`` (read once, sequentially; the chunks
    are checked on a thread pool: decompression and CRC release the GIL)."""
    size = os.path.getsize(path)
    pending: list[tuple[int, Future[str | None]]] = []
    with ThreadPoolExecutor(min(4, available_workers())) as pool, \
            open(path, "rb") as fh:
        walk = RecordWalk(fh, size)
        stage = f"checking {os.path.basename(path)}"
        for off, chunk in walk.chunks():
            pending.append((off, pool.submit(_check_chunk, chunk)))
            progress.report(stage, off, size)  # a bar on a terminal (sttlog.io.progress)
        bad = tuple(BadChunk(o, r) for o, f in pending if (r := f.result()) is not None)
    return Integrity(len(pending), bad, walk.end_offset, walk.truncated, walk.framing_error)


def check_mcap(path: str | os.PathLike[str]) -> Integrity:
    """Scan ``path`` and raise LogError if any chunk is damaged or the framing is broken.

    A file that merely ends early (truncated) passes: its complete part is readable. The
    error names the first problem in the file: the first bad chunk, or where the framing
    breaks.
    """
    from pathlib import Path

    from sttlog.errors import LogError

    res = scan_mcap(path)
    name = Path(path).name
    if res.bad_chunks:
        first = res.bad_chunks[0]
        also = (f"; the record framing also breaks at byte {res.end_offset}"
                if res.framing_error is not None else "")
        raise LogError(
            f"{name} is damaged: {len(res.bad_chunks)} of {res.n_chunks} chunks fail their "
            f"check (first at byte {first.offset}: {first.reason}){also}. The bytes changed "
            "after recording; copy the file again from the recorder's storage."
        )
    if res.framing_error is not None:
        raise LogError(f"{name} is damaged: {res.framing_error}; it cannot be read past "
                       f"byte {res.end_offset}. Copy it again from the recorder's storage.")
    return res
