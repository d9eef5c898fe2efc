"""Read only the role topics of a big MCAP: its chunk and message indexes say where they are.

A bag with camera and lidar topics is mostly bytes no role needs: in a 2 GB bag the flight
topics are a few MB. The Rust reader reads and parses every chunk whatever its topic filter
(measured: an 845 MB bag of a 60 s flight took 2 s where the flight alone took 0.03 s), and
so does the integrity scan before it. Here the file is read through its summary instead:

1. The summary's chunk indexes (``message_index_offsets``) say which channels each chunk
   holds; a chunk that holds no role topic is neither read nor decompressed nor checked.
2. In a chunk that does, the message index records after it give the log time and the
   offset of every message of each role topic. An uncompressed chunk without a CRC (what
   ``ros2 bag record -s mcap`` writes by default) is read only where those messages are: a
   camera frame between two odometry messages is skipped. A compressed chunk is read and
   decompressed whole (a zstd or lz4 stream cannot be entered in the middle), and so is a
   chunk with a CRC (to check it).
3. The messages are decoded from CDR with the type definitions of the file's own schema
   records (rosbags' typestore): vectorised where every message of a topic has one byte
   layout (:mod:`sttlog.io.rosbag.vector`), else message by message. Where every chunk of
   the role topics is read whole, a topic of one layout is gathered straight from each
   decompressed chunk instead, on the decompression threads (:mod:`sttlog.io.mcap.fixed`:
   only its requested fields are copied; its payloads are never compacted).

What is checked (this path stands in for :func:`sttlog.io.mcap.integrity.check_mcap`, which
would read every chunk): the summary section against the footer's CRC where the writer
stored one; every chunk read against its chunk index (record opcode, lengths, compression,
sizes), its decompression and its CRC where stored (the whole chunk is then read to check
it); the message index records read (opcode, channel, length); and every message record
read (opcode, length within the chunk, channel and log time equal to its index entry). A
chunk of a role topic that fails any of these is refused with the chunk's byte offset, as
the full scan would. Bytes that are not read (chunks of other topics; in an uncompressed
chunk without a CRC, the other topics' messages) are not checked: damage there cannot reach
the FlightLog.

Used wherever the file has a summary with message indexes (the default engine, "auto";
:func:`usable`), by ``engine="rerun"`` where the role topics are a small part of its bytes
(:func:`worthwhile`), and when asked (``engine="index"``).
"""

from __future__ import annotations

import functools
import os
import struct
import zlib
from collections import deque
from collections.abc import Mapping
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from sttlog.errors import LogError
from sttlog.io import progress
from sttlog.io.columns import FieldRequest, TopicColumns, join_parts
from sttlog.io.mcap import fixed
from sttlog.io.mcap.fixed import FixedTopic
from sttlog.jit import available_workers

ENGINE = "mcap index + rosbags CDR"

#: The index path is taken when the chunks hold more than this many uncompressed bytes per
#: message of the role topics: flight topics are 10 B (Float64) to 750 B (Odometry with
#: covariances) a message, so a file above it is mostly other topics (images, clouds).
INDEX_MIN_BYTES_PER_MESSAGE = 4096
#: Wanted messages closer than this (bytes) in an uncompressed chunk are read in one piece
#: (reading the gap costs about what another read call does).
RUN_GAP = 32 * 1024
#: Decompressed bytes of the chunks one thread task decompresses (compressed chunks).
GROUP_BYTES = 4 << 20
#: Bytes read past the last message of a piece before its length is known.
SLACK = 1024
#: Bytes of an uncompressed chunk's records read with its header, before the index says
#: where the role topics' messages are (a recorder starts a chunk with the small messages
#: that came before the frame or cloud that filled the last one).
HEAD_SLACK = 4096

_OP_CHUNK, _OP_MESSAGE_INDEX, _OP_MESSAGE, _OP_FOOTER = 0x06, 0x07, 0x05, 0x02
_MAGIC_LEN = 8
_FOOTER_LEN = 1 + 8 + 8 + 8 + 4


@dataclass(frozen=True)
class RawTopic:
    """The raw CDR messages of one topic: log times (ns), and the payloads in the same order
    as ``parts`` of (uint8 array, start of each payload in it, its length); not sorted by
    time (the columns built from them are)."""

    topic: str
    schema: str
    log_time: np.ndarray
    parts: tuple[tuple[np.ndarray, np.ndarray, np.ndarray], ...]

    def __len__(self) -> int:
        return len(self.log_time)

    def length(self) -> int | None:
        """The payload length when every message has the same (None: they differ)."""
        lens = np.concatenate([n for _a, _s, n in self.parts]) if self.parts else np.zeros(0)
        return int(lens[0]) if len(lens) and np.all(lens == lens[0]) else None

    def row_blocks(self, length: int) -> list[np.ndarray]:
        """The payloads as (k, length) uint8 blocks, one per part, in the order of
        ``log_time``: views of the compacted parts where they can be (no copy)."""
        blocks = []
        for a, s, _n in self.parts:
            if not len(s):
                continue
            if not length:
                blocks.append(np.zeros((len(s), 0), dtype=np.uint8))
            elif a.size == len(s) * length and s[0] == 0 and np.all(np.diff(s) == length):
                blocks.append(a.reshape(len(s), length))  # compacted rows: a view
            else:
                blocks.append(sliding_window_view(a, length)[s])
        return blocks

    def payload(self, i: int) -> bytes:
        """The payload of message ``i`` (in the order of ``log_time``)."""
        for a, s, n in self.parts:
            if i < len(s):
                return a[s[i] : s[i] + n[i]].tobytes()
            i -= len(s)
        raise IndexError(i)

    def payloads(self) -> list[bytes]:
        """Each payload as bytes."""
        out: list[bytes] = []
        for a, s, n in self.parts:
            mv = memoryview(a.data)
            out.extend(bytes(mv[i : i + k]) for i, k in zip(s.tolist(), n.tolist(), strict=True))
        return out


@dataclass(frozen=True)
class IndexRead:
    """What the index read did: chunks read of the file's, bytes read of its size."""

    chunks_read: int
    chunks_total: int
    bytes_read: int
    file_bytes: int

    def note(self, name: str) -> str:
        """One sentence for ``read.decoding``."""
        return (f"{name}: read by its chunk and message indexes: {self.chunks_read} of "
                f"{self.chunks_total} chunks hold the role topics, "
                f"{self.bytes_read / 1e6:.1f} of {self.file_bytes / 1e6:.1f} MB read; the "
                "other chunks and topics were not read")


def usable(summary: Any) -> bool:
    """Whether an ``mcap`` Summary can drive the index read: chunk indexes that list their
    message index records (a writer may leave those out)."""
    return (summary is not None and summary.statistics is not None
            and bool(summary.chunk_indexes)
            and all(ci.message_index_offsets or ci.message_index_length == 0
                    for ci in summary.chunk_indexes)
            and any(ci.message_index_offsets for ci in summary.chunk_indexes))


def wanted_channels(summary: Any, topics: Mapping[str, Any]) -> dict[int, str]:
    """Channel id -> topic, for the channels of ``topics``."""
    return {cid: ch.topic for cid, ch in summary.channels.items() if ch.topic in topics}


def worthwhile(summary: Any, topics: Mapping[str, Any]) -> bool:
    """Whether the index read pays off: the file's chunks hold more than
    :data:`INDEX_MIN_BYTES_PER_MESSAGE` uncompressed bytes per message of ``topics``."""
    if not usable(summary):
        return False
    ids = wanted_channels(summary, topics)
    n = sum(summary.statistics.channel_message_counts.get(c, 0) for c in ids)
    size = sum(ci.uncompressed_size for ci in summary.chunk_indexes)
    return size > INDEX_MIN_BYTES_PER_MESSAGE * max(n, 1)


def _damaged(name: str, offset: int, why: str) -> LogError:
    return LogError(f"{name} is damaged: the chunk at byte {offset} {why}. The bytes changed "
                    "after recording; copy the file again from the recorder's storage.")


def check_summary_crc(fh: Any, size: int, name: str) -> None:
    """Check the summary section against the footer's CRC (when the writer stored one)."""
    if size < 2 * _MAGIC_LEN + _FOOTER_LEN:
        return
    fh.seek(size - _MAGIC_LEN - _FOOTER_LEN)
    foot = fh.read(_FOOTER_LEN)
    if foot[0] != _OP_FOOTER:
        return
    start, _offsets, crc = struct.unpack_from("<QQI", foot, 9)
    if crc == 0 or start == 0:
        return
    end = size - _MAGIC_LEN - 4  # up to and including the footer's summary_offset_start
    fh.seek(start)
    if zlib.crc32(fh.read(end - start)) != crc:
        raise LogError(f"{name} is damaged: its summary section (byte {start}) fails the "
                       "footer's CRC. Copy the file again from the recorder's storage.")


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.decompress(data)
    raise ValueError(f"unknown compression {compression!r}")


def _gather(arr: np.ndarray, pos: np.ndarray, width: int, dtype: str) -> np.ndarray:
    """The little-endian integers of ``width`` bytes at the byte positions ``pos`` of the
    uint8 array ``arr`` (as int64)."""
    if not len(pos):
        return np.zeros(0, dtype=np.int64)
    raw = np.ascontiguousarray(arr[pos[:, None] + np.arange(width)])
    return raw.view(dtype).ravel().astype(np.int64)


def _heads_at(arr: np.ndarray, pos: np.ndarray, width: int) -> np.ndarray:
    """The ``width`` bytes at each position ``pos`` of ``arr``, as an (n, width) array (one
    gather of whole rows)."""
    if not len(pos) or len(arr) < width:
        return np.zeros((len(pos), width), dtype=np.uint8)  # callers checked pos + width
    return sliding_window_view(arr, width)[pos]


def _field(rows: np.ndarray, at: int, dtype: str) -> np.ndarray:
    """A little-endian integer field at byte ``at`` of each row (as int64)."""
    width = np.dtype(dtype).itemsize
    return np.ascontiguousarray(rows[:, at : at + width]).view(dtype).ravel().astype(np.int64)


class _Pieces:
    """Byte ranges of one file, read with one ``read`` per run of ranges closer than a gap.

    ``buf`` holds the runs one after the other; :meth:`at` maps file offsets of the ranges
    to positions in ``buf``.
    """

    def __init__(self, fh: Any, lo: np.ndarray, hi: np.ndarray, gap: int) -> None:
        self.buf = bytearray()
        self.starts = self.ends = self.at_buf = np.zeros(0, dtype=np.int64)
        if not len(lo):
            return
        order = np.argsort(lo, kind="stable")
        lo_s, hi_s = lo[order], np.maximum.accumulate(hi[order])
        new = np.concatenate([[True], lo_s[1:] > hi_s[:-1] + gap])
        first = np.flatnonzero(new)
        last = np.concatenate([first[1:], [len(lo_s)]]) - 1
        self.starts, self.ends = lo_s[first], hi_s[last]
        sizes = self.ends - self.starts
        self.at_buf = np.cumsum(sizes) - sizes
        # read straight into one buffer (no join, no second copy)
        buf = bytearray(int(sizes.sum()))
        view = memoryview(buf)
        fd, preadv = fh.fileno(), os.preadv
        for k, (a, n, at) in enumerate(zip(self.starts.tolist(), sizes.tolist(),
                                           self.at_buf.tolist(), strict=True)):
            got = preadv(fd, [view[at : at + n]], a)
            if got < n:  # the file ends early: what is there
                self.ends[k] = a + got
        self.buf = buf

    def at(self, off: np.ndarray) -> np.ndarray:
        """Positions in ``buf`` of the file offsets ``off`` (each inside a range read)."""
        k = np.searchsorted(self.starts, off, side="right") - 1
        return off - self.starts[k] + self.at_buf[k]

    def holds(self, off: np.ndarray, n: np.ndarray) -> np.ndarray:
        """Whether ``n`` bytes from each file offset ``off`` were read."""
        k = np.searchsorted(self.starts, off, side="right") - 1
        return (k >= 0) & (off + n <= self.ends[np.clip(k, 0, None)])


def _damaged_at(name: str, offsets: np.ndarray, bad: np.ndarray, why: str) -> LogError:
    return _damaged(name, int(offsets[np.flatnonzero(bad)[0]]), why)


def _head_ranges(chunks: list[Any]) -> tuple[np.ndarray, np.ndarray]:
    """File ranges of the chunk headers (record opcode to the records length field)."""
    cs = np.array([ci.chunk_start_offset for ci in chunks], dtype=np.int64)
    clen = np.array([len(ci.compression) for ci in chunks], dtype=np.int64)
    return cs, cs + 9 + 32 + clen + 8


def _index_ranges(chunks: list[Any]) -> tuple[np.ndarray, np.ndarray]:
    """File ranges of the message index records after each chunk."""
    lo = np.array([ci.chunk_start_offset + ci.chunk_length for ci in chunks], dtype=np.int64)
    return lo, lo + np.array([ci.message_index_length for ci in chunks], dtype=np.int64)


def _heads(pc: _Pieces, name: str, chunks: list[Any]) -> tuple[np.ndarray, np.ndarray]:
    """Each chunk's header (read into ``pc``) checked against its chunk index: (file offset
    of its records, its stored CRC)."""
    cs, hi = _head_ranges(chunks)
    head = hi - cs
    clen = head - 49
    arr = np.frombuffer(pc.buf, dtype=np.uint8)
    ok = pc.holds(cs, head)
    if not ok.all():
        raise _damaged_at(name, cs, ~ok, "is not a chunk record where its index says")
    at = pc.at(cs)
    length = np.array([ci.chunk_length for ci in chunks], dtype=np.int64)
    usize = np.array([ci.uncompressed_size for ci in chunks], dtype=np.int64)
    csize = np.array([ci.compressed_size for ci in chunks], dtype=np.int64)
    bad = ((arr[at] != _OP_CHUNK) | (_gather(arr, at + 1, 8, "<u8") + 9 != length)
           | (_gather(arr, at + 25, 8, "<u8") != usize)
           | (_gather(arr, at + 37, 4, "<u4") != clen)
           | (_gather(arr, at + 41 + clen, 8, "<u8") != csize) | (head + csize != length))
    for comp in {ci.compression for ci in chunks} - {""}:
        sel = np.flatnonzero(clen == len(comp))
        got = arr[at[sel, None] + 41 + np.arange(len(comp))]
        bad[sel] |= ~np.all(got == np.frombuffer(comp.encode(), np.uint8), axis=1)
    if bad.any():
        raise _damaged_at(name, cs, bad, "does not match its chunk index (lengths, "
                                         "compression)")
    return hi, _gather(arr, at + 33, 4, "<u4")


def _index_entries(pc: _Pieces, name: str, chunks: list[Any], ids: Mapping[int, str]
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The message index entries of channels ``ids`` in ``chunks`` (their records read into
    ``pc``), each record checked: per entry (chunk number, channel, log time, offset in the
    chunk's records)."""
    # by chunk, then channel: a channel's entries of a chunk one run
    found = sorted((k, c, off) for k, ci in enumerate(chunks)
                   for c, off in ci.message_index_offsets.items() if c in ids)
    kk, cc, pos = np.asarray(found, dtype=np.int64).reshape(-1, 3).T
    lo, hi = _index_ranges(chunks)
    cs = np.array([ci.chunk_start_offset for ci in chunks], dtype=np.int64)
    ok = (pos >= lo[kk]) & (pos + 15 <= hi[kk])
    if not ok.all():
        raise _damaged_at(name, cs[kk], ~ok, "lists a message index record outside its "
                                             "message indexes")
    arr = np.frombuffer(pc.buf, dtype=np.uint8)
    at = pc.at(pos)
    ln = _gather(arr, at + 1, 8, "<u8")
    nb = _gather(arr, at + 11, 4, "<u4")
    bad = ((arr[at] != _OP_MESSAGE_INDEX) | (_gather(arr, at + 9, 2, "<u2") != cc)
           | (nb % 16 != 0) | (6 + nb > ln) | (pos + 9 + ln > hi[kk]))
    if bad.any():
        raise _damaged_at(name, cs[kk], bad, "has a garbled message index record")
    n = nb // 16
    total = int(n.sum())
    time, off = np.empty(total, dtype=np.int64), np.empty(total, dtype=np.int64)
    fixed.index_entries(arr, at + 15, n, time, off)
    # chunk numbers and channel ids fit 32 bits: half the memory of the per-entry arrays
    return (np.repeat(kk.astype(np.int32), n), np.repeat(cc.astype(np.int32), n), time,
            off)


def _locate(fh: Any, pos: np.ndarray, end: np.ndarray, first: _Pieces
            ) -> tuple[list[tuple[np.ndarray, np.ndarray, np.ndarray]], int]:
    """Get the message records at the sorted file offsets ``pos`` (``end``: the end of each
    one's chunk): from the bytes already read (``first``), else read in runs closer than
    :data:`RUN_GAP` with :data:`SLACK` after each run, else (records longer than that) one
    by one. Returns, per buffer, (its bytes, the records found in it (indices into ``pos``),
    their positions in it), and the bytes read; a record found in none (its length runs
    past its chunk) is given in the first at position 0, for :func:`_records` to refuse."""
    found = np.zeros(len(pos), dtype=bool)
    layers: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []

    def take(layer: _Pieces, idx: np.ndarray) -> None:
        arr = np.frombuffer(layer.buf, dtype=np.uint8)
        room = np.minimum(31, end[idx] - pos[idx])
        i = idx[layer.holds(pos[idx], room) & (room == 31)]
        a = layer.at(pos[i])
        lens = _field(_heads_at(arr, a, 9), 1, "<u8") if len(i) else a
        ok = layer.holds(pos[i], np.minimum(9 + lens, end[i] - pos[i]))
        found[i[ok]] = True
        layers.append((arr, i[ok], a[ok]))

    take(first, np.arange(len(pos)))
    nread = 0
    rest = np.flatnonzero(~found)
    if len(rest):
        runs = _Pieces(fh, pos[rest], np.minimum(pos[rest] + SLACK, end[rest]), RUN_GAP)
        nread += len(runs.buf)
        take(runs, rest)
    rest = np.flatnonzero(~found)
    if len(rest):  # longer than the slack (or garbled: then _records says so)
        lens = np.array([_len_at(fh, int(p)) for p in pos[rest]], dtype=np.int64)
        one = _Pieces(fh, pos[rest], np.minimum(pos[rest] + 9 + np.maximum(lens, 22),
                                                end[rest]), 0)
        nread += len(one.buf)
        take(one, rest)
    rest = np.flatnonzero(~found)
    if len(rest):
        arr0 = layers[0][0]
        layers.append((arr0, rest, np.zeros(len(rest), dtype=np.int64)))
    return layers, nread


def _len_at(fh: Any, off: int) -> int:
    """The length field of the record at file offset ``off``."""
    raw = os.pread(fh.fileno(), 9, off)
    return struct.unpack_from("<Q", raw, 1)[0] if len(raw) == 9 else 0


def _records(name: str, arr: np.ndarray, at: np.ndarray, room: np.ndarray, cid: np.ndarray,
             time: np.ndarray, chunk_off: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Where the payloads of the message records at positions ``at`` of ``arr`` are (start,
    length), each record checked:
    its opcode, a length that stays inside its chunk (``room``: bytes from the record to the
    chunk's end), its channel and log time equal to its index entry."""
    inside = (at >= 0) & (at + 31 <= len(arr)) & (room >= 31)
    if not inside.all():
        raise _damaged_at(name, chunk_off, ~inside, "has a message record cut by its end")
    head = _heads_at(arr, at, 31)  # opcode, length, channel, sequence, log time, publish time
    lens = _field(head, 1, "<u8")
    bad = ((head[:, 0] != _OP_MESSAGE) | (lens < 22) | (lens + 9 > room)
           | (at + 9 + lens > len(arr)) | (_field(head, 9, "<u2") != cid)
           | (_field(head, 15, "<u8") != time))
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise _damaged(name, int(chunk_off[k]), "has a garbled message record of channel "
                                                f"{int(cid[k])}")
    return at + 31, lens - 22


def _compact(arr: np.ndarray, starts: np.ndarray, lens: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The payloads copied out of ``arr`` (a whole decompressed chunk, dropped next) into
    one array of their own: (array, starts, lengths)."""
    if len(lens) and np.all(lens == lens[0]):
        # one length (a fixed-layout topic, the usual case): the rows in one gather,
        # without a per-byte index array (8 bytes of index per payload byte otherwise)
        k = int(lens[0])
        if k == 0:
            return np.zeros(0, dtype=np.uint8), np.zeros(len(lens), dtype=np.int64), lens
        rows = sliding_window_view(arr, k)[starts]
        return rows.reshape(-1), np.arange(len(lens), dtype=np.int64) * k, lens
    total = int(lens.sum())
    first = np.cumsum(lens) - lens
    idx = np.repeat(starts - first, lens) + np.arange(total)
    return arr[idx], first, lens


def read_raw(path: str | os.PathLike[str], summary: Any, topics: Mapping[str, Any],
             fixed: Mapping[int, FixedTopic] | None = None, fielddefs: Any = None,
             ) -> tuple[dict[str, RawTopic], IndexRead]:
    """The raw messages of ``topics`` of one MCAP file, read through its indexes.

    Chunks that are compressed or carry a CRC are read whole (a few at a time, on threads);
    in the others only the role topics' message records are read. Headers, index records
    and records are parsed for the whole file at once (numpy), so that the cost per chunk
    stays a read or two.

    ``fixed`` (channel -> :class:`~sttlog.io.mcap.fixed.FixedTopic`, layouts from
    ``fielddefs``): where every chunk of the role topics is read whole, the fields of these
    channels are gathered from each chunk as it is decompressed (their RawTopic is then
    empty); a channel whose first message cannot be vectorised is read raw as the others,
    one whose layout changes is marked ``failed`` (read it again without ``fixed``).

    Raises
    ------
    LogError
        A chunk of a role topic (or the summary) is damaged: names the byte offset.
    """
    p = Path(path)
    ids = wanted_channels(summary, topics)
    chunks = sorted((ci for ci in summary.chunk_indexes
                     if not ids.keys().isdisjoint(ci.message_index_offsets)),
                    key=lambda ci: ci.chunk_start_offset)
    size = p.stat().st_size
    stage = f"reading {p.name}"
    nread = 0
    by_cid: dict[int, tuple[list[np.ndarray], list[Any]]] = {c: ([], []) for c in ids}
    with open(p, "rb") as fh:
        check_summary_crc(fh, size, p.name)
        if chunks:
            # the chunk headers and the message index records in one pass: the index
            # records of a chunk and the header of the next are adjacent, one read each
            h_lo, h_hi = _head_ranges(chunks)
            i_lo, i_hi = _index_ranges(chunks)
            usize = np.array([ci.uncompressed_size for ci in chunks], dtype=np.int64)
            # and the first HEAD_SLACK bytes of an uncompressed chunk's records: where a
            # recorder's chunk starts, with the messages that came before the big one
            plain = np.array([not ci.compression for ci in chunks])
            h_hi = np.where(plain, h_hi + np.minimum(HEAD_SLACK, usize), h_hi)
            pc = _Pieces(fh, np.concatenate([h_lo, i_lo]), np.concatenate([h_hi, i_hi]), 0)
            nread += len(pc.buf)
            base, crc = _heads(pc, p.name, chunks)
            kk, cid, t, o = _index_entries(pc, p.name, chunks, ids)
            cs = np.array([ci.chunk_start_offset for ci in chunks], dtype=np.int64)
            out_of = (o < 0) | (o >= usize[kk])
            if out_of.any():
                raise _damaged_at(p.name, cs[kk], out_of, "has message index offsets "
                                                          "outside it")
            whole = np.array([bool(ci.compression) for ci in chunks]) | (crc != 0)
            n_whole = int(whole.sum())
            progress.report(stage, 0, len(chunks))
            # uncompressed chunks without a CRC: only the role topics' records are read
            sel = np.flatnonzero(~whole[kk])
            if len(sel):
                order = sel[np.argsort(base[kk[sel]] + o[sel], kind="stable")]
                k2, pos = kk[order], base[kk[order]] + o[order]
                end = base[k2] + usize[k2]
                layers, n_more = _locate(fh, pos, end, pc)
                nread += n_more
                c2, t2 = cid[order], t[order]
                for arr, i, at in layers:
                    st, ln = _records(p.name, arr, at, end[i] - pos[i], c2[i], t2[i], cs[k2[i]])
                    for c in ids:
                        m = np.flatnonzero(c2[i] == c)
                        by_cid[c][0].append(t2[i][m])
                        by_cid[c][1].append((arr, st[m], ln[m]))
            # compressed chunks, or chunks with a CRC: read, decompressed and checked whole,
            # on threads (zstd, lz4 and crc32 release the GIL), a few chunks in flight
            ks = np.flatnonzero(whole)
            gather = dict(fixed) if fixed is not None and whole[kk].all() else {}
            if not gather:
                srt = np.lexsort((o, kk))  # entries by chunk, then offset
                lo_e = np.searchsorted(kk[srt], ks, side="left")
                hi_e = np.searchsorted(kk[srt], ks, side="right")
            else:
                # entries by chunk, channel, offset: a channel's records of a chunk a slice
                # (the index lists them so: sorted only where it does not)
                cids = np.array(sorted(ids), dtype=np.int64)
                key = kk * len(cids) + np.searchsorted(cids, cid)
                dk = np.diff(key)
                by_ch: np.ndarray | None = None
                if not np.all((dk > 0) | ((dk == 0) & (np.diff(o) > 0))):
                    by_ch = np.lexsort((o, key))
                    key = key[by_ch]
                # where each (chunk, channel) run starts and ends
                seg = np.searchsorted(key, np.arange(len(chunks) * len(cids) + 1))
                del key, dk
                counts = np.bincount(np.searchsorted(cids, cid), minlength=len(cids))
                for j, c in enumerate(cids.tolist()):
                    if c in gather:
                        gather[c].n_total = int(counts[j])
            # groups of chunks (GROUP_BYTES decompressed) per task: a few hand-overs
            # between the threads, not two per chunk
            groups: list[list[int]] = [[]]
            room_g = 0
            for n in range(len(ks)):
                k = int(ks[n])
                if groups[-1] and room_g + int(usize[k]) > GROUP_BYTES:
                    groups.append([])
                    room_g = 0
                groups[-1].append(n)
                room_g += int(usize[k])
            workers = min(2, available_workers())
            if gather:
                # each fixed channel's layout from its first record, before the threads
                lens = np.diff(seg).reshape(len(chunks), len(cids))
                row0 = np.cumsum(lens, axis=0) - lens
                cache: dict[int, np.ndarray] = {}
                for j, c in enumerate(cids.tolist()):
                    hold = np.flatnonzero(lens[:, j])
                    if c not in gather or not len(hold):
                        continue
                    k0 = int(hold[0])
                    if k0 not in cache:
                        cache[k0] = np.frombuffer(_chunk_data(
                            fh, p.name, chunks[k0], int(base[k0]), int(crc[k0])), np.uint8)
                    e0 = seg[k0 * len(cids) + j]
                    m0 = np.array([e0 if by_ch is None else by_ch[e0]])
                    st, ln = _records(p.name, cache[k0], o[m0], usize[k0] - o[m0], cid[m0],
                                      t[m0], cs[k0:k0 + 1])
                    gather[c].start(fielddefs, cache[k0][int(st[0]) : int(st[0] + ln[0])
                                                         ].tobytes())
                del cache
            with ThreadPoolExecutor(workers) as pool:
                todo = iter(groups)
                flight: deque[tuple[list[int], Future[list[Any]]]] = deque()

                def chunk_jobs(k: int) -> tuple[list[Any], bool]:
                    """(the gathers of the fixed channels in chunk ``k``, whether the main
                    thread needs its bytes: a channel read raw)."""
                    jobs, raw = [], False
                    bounds = seg[k * len(cids) : (k + 1) * len(cids) + 1].tolist()
                    for j, c in enumerate(cids.tolist()):
                        if bounds[j] == bounds[j + 1]:
                            continue
                        ft = gather.get(c)
                        if ft is None or ft.layout is None:
                            raw = True
                            continue
                        # a slice where the entries are in order: views, not copies
                        m = (slice(bounds[j], bounds[j + 1]) if by_ch is None
                             else by_ch[bounds[j] : bounds[j + 1]])
                        jobs.append((ft, o[m], usize[k] - o[m], t[m], int(row0[k, j])))
                    return jobs, raw

                def submit() -> None:
                    g = next(todo, None)
                    if g:
                        jobs = []
                        for n in g:
                            k = int(ks[n])
                            fx, raw = chunk_jobs(k) if gather else ([], True)
                            jobs.append((chunks[k], int(base[k]), int(crc[k]), fx, raw))
                        flight.append((g, pool.submit(_group_data, fh, p.name, jobs)))

                for _ in range(workers + 1):
                    submit()
                while flight:
                    g, fut = flight.popleft()
                    datas = fut.result()
                    submit()
                    for i_g, n in enumerate(g[: len(datas)]):
                        got = datas[i_g]
                        datas[i_g] = None  # dropped as soon as gathered
                        if isinstance(got, LogError):
                            raise got
                        data, results = got
                        k = int(ks[n])
                        progress.report(stage, len(chunks) - n_whole + n, len(chunks))
                        nread += chunks[k].compressed_size
                        ca = np.frombuffer(data, dtype=np.uint8) if data is not None else None
                        if not gather:
                            assert ca is not None
                            arr = ca
                            m = srt[lo_e[n] : hi_e[n]]
                            st, ln = _records(p.name, arr, o[m], usize[k] - o[m], cid[m],
                                              t[m], cs[kk[m]])
                            for c in ids:
                                mm = np.flatnonzero(cid[m] == c)
                                by_cid[c][0].append(t[m][mm])
                                by_cid[c][1].append(_compact(arr, st[mm], ln[mm]))
                        else:
                            done = {id(r[0]): r for r in results}
                            bounds = seg[k * len(cids) : (k + 1) * len(cids) + 1].tolist()
                            for j, c in enumerate(cids.tolist()):
                                if bounds[j] == bounds[j + 1]:
                                    continue
                                sel_m = (slice(bounds[j], bounds[j + 1]) if by_ch is None
                                         else by_ch[bounds[j] : bounds[j + 1]])
                                ft = gather.get(c)
                                if ft is not None and ft.layout is not None:
                                    _accept(p.name, done[id(ft)], ft, t[sel_m], cs[k], c)
                                elif ft is None or not ft.failed:
                                    assert ca is not None
                                    room = usize[k] - o[sel_m]
                                    st, ln = _records(p.name, ca, o[sel_m], room, cid[sel_m],
                                                      t[sel_m], np.full(len(room), cs[k]))
                                    by_cid[c][0].append(t[sel_m])
                                    by_cid[c][1].append(_compact(ca, st, ln))
                        del ca, data, got
                    del datas
    progress.report(stage, len(chunks), len(chunks))
    out: dict[str, RawTopic] = {}
    for c, topic in ids.items():
        times_l, parts = by_cid[c]
        times = np.concatenate(times_l) if times_l else np.zeros(0, dtype=np.int64)
        sch = summary.schemas.get(summary.channels[c].schema_id)
        prev = out.get(topic)
        if prev is not None:  # one topic on several channels: joined
            times, parts = np.concatenate([prev.log_time, times]), [*prev.parts, *parts]
        out[topic] = RawTopic(topic, sch.name if sch else "", times, tuple(parts))
    return out, IndexRead(len(chunks), len(summary.chunk_indexes), nread, size)


def _accept(name: str, result: tuple[Any, ...], ft: FixedTopic, times: np.ndarray,
            chunk_off: int, c: int) -> None:
    """The outcome of a chunk's gather of channel ``c`` (on a thread, :func:`_group_data`),
    taken in file order: its rows counted, or the chunk refused (damaged), or the channel
    marked ``failed`` (another layout: read again the general way)."""
    if ft.failed:
        return
    _ft, _bad, code, first = result
    if code == fixed.CUT:
        raise _damaged(name, chunk_off, "has a message record cut by its end")
    if code == fixed.GARBLED:
        raise _damaged(name, chunk_off, f"has a garbled message record of channel {c}")
    if code == fixed.OTHER_LAYOUT:
        ft.failed = True
        return
    ft.accept(times, first)


def _group_data(fh: Any, name: str, jobs: list[tuple[Any, ...]]) -> list[Any]:
    """Per (chunk index, records offset, CRC, gathers, bytes wanted) of ``jobs``: the chunk
    decompressed and checked (:func:`_chunk_data`), its fixed channels gathered (each
    gather: (FixedTopic, record offsets, room, log times, first row); the compiled loop
    releases the GIL), and (its bytes where wanted else None, the gathers' outcomes); or
    the LogError that refuses it (raised by the reader when it gets there, in order)."""
    out: list[Any] = []
    for ci, base, crc, gathers, wanted in jobs:
        try:
            data = _chunk_data(fh, name, ci, base, crc)
        except LogError as err:
            out.append(err)
            break
        arr = np.frombuffer(data, dtype=np.uint8)
        results = [(ft, *ft.take(arr, pos, room, time, r0)) for ft, pos, room, time, r0
                   in gathers]
        out.append((data if wanted else None, results))
        del arr, data
    return out


def _chunk_data(fh: Any, name: str, ci: Any, base: int, crc: int) -> bytes:
    """A chunk's records, decompressed and checked against its CRC where stored."""
    off = ci.chunk_start_offset
    raw = os.pread(fh.fileno(), ci.compressed_size, base)  # thread-safe: no file position
    try:
        data = _decompress(ci.compression, raw, ci.uncompressed_size) if ci.compression else raw
    except Exception as err:  # any decompressor error means garbled bytes
        raise _damaged(name, off, f"does not decompress ({err})") from None
    if len(data) != ci.uncompressed_size:
        raise _damaged(name, off, f"decompresses to {len(data)} bytes, its index says "
                                  f"{ci.uncompressed_size}")
    if crc and zlib.crc32(data) != crc:
        raise _damaged(name, off, "fails its CRC")
    return data


def typestore_for(summary: Any, topics: Mapping[str, Any]) -> Any:
    """A rosbags typestore with the definitions of the schemas of ``topics`` (the file's own
    ros2msg / ros2idl schema records)."""
    key = []
    for cid in wanted_channels(summary, topics):
        sch = summary.schemas.get(summary.channels[cid].schema_id)
        if sch is not None:
            key.append((sch.name, sch.encoding, bytes(sch.data)))
    return _typestore(tuple(sorted(set(key))))


@functools.lru_cache(maxsize=16)
def _typestore(schemas: tuple[tuple[str, str, bytes], ...]) -> Any:
    """The typestore of these schema records. Cached: parsing the definitions and generating
    the deserialisers costs tens of ms, and split files and repeated reads share them."""
    from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

    types: dict[str, Any] = {}
    for name, encoding, data in schemas:
        text = data.decode()
        if encoding == "ros2msg":
            types.update(get_types_from_msg(text, name))
        elif encoding == "ros2idl":
            sep = "=" * 80 + "\n"
            parts = text.split(sep)[1:] if text.startswith(sep + "IDL: ") else ["IDL: \n" + text]
            for part in parts:
                types.update(get_types_from_idl(part.split("\n", 1)[1]))
    store = get_typestore(Stores.EMPTY)
    store.register(types)
    return store


def _decode_blocks(fielddefs: Mapping[str, Any], schema: str, blocks: list[np.ndarray],
                   paths: Any) -> dict[str, np.ndarray] | None:
    """:func:`sttlog.io.rosbag.vector.decode_rows` over row blocks of one length, block by
    block (no copy of all the payloads into one array), the columns joined.

    ``decode_rows`` checks that every row of a block has the layout of the block's first
    row; the first rows of all blocks, decoded together, check that the blocks share it.
    """
    from sttlog.io.rosbag.vector import decode_rows

    if not blocks:
        return None
    heads = np.stack([b[0] for b in blocks])
    if decode_rows(fielddefs, schema, heads, paths, False) is None:
        return None
    pieces: list[dict[str, np.ndarray]] = []
    for b in blocks:
        got = decode_rows(fielddefs, schema, b, paths, False)
        if got is None:
            return None
        pieces.append(got)
    return {k: np.concatenate([p[k] for p in pieces]) for k in pieces[0]}


def decode_raw(raw: Mapping[str, RawTopic], requests: Mapping[str, FieldRequest],
               schemas: Mapping[str, str], store: Any,
               per_message_max: int | None = None) -> dict[str, TopicColumns]:
    """CDR payloads -> TopicColumns: vectorised where a topic's byte layout is the same in
    every message (:func:`sttlog.io.rosbag.vector.decode_rows`), else deserialised message
    by message (rosbags); a topic of the latter kind with more than ``per_message_max``
    messages is left out (for a faster decoder)."""
    from sttlog.io.ros.collect import MISSING, collect, get_path

    out: dict[str, TopicColumns] = {}
    slow: list[tuple[str, str, int, Any]] = []
    for topic, rt in raw.items():
        if not len(rt):
            continue
        req = requests[topic]
        n = rt.length()
        cols = _decode_blocks(store.fielddefs, rt.schema, rt.row_blocks(n), req.arrays) \
            if n is not None else None
        if cols is None:
            if per_message_max is not None and len(rt) > per_message_max:
                continue
            slow.extend((topic, rt.schema, int(t), store.deserialize_cdr(d, rt.schema))
                        for t, d in zip(rt.log_time.tolist(), rt.payloads(), strict=True))
            continue
        msg0 = store.deserialize_cdr(rt.payload(int(np.argmin(rt.log_time))), rt.schema)
        first = {}
        for f in req.first:
            v = get_path(msg0, f.split("."))
            first[f] = None if v is MISSING else v
        out[topic] = join_parts(topic, schemas.get(topic) or rt.schema, ENGINE + " (vectorised)",
                                [rt.log_time], [cols], first)
    out.update(collect(slow, {t: requests[t] for t in {s[0] for s in slow}}, schemas, ENGINE))
    return out


def decode(path: str | os.PathLike[str], summary: Any, requests: Mapping[str, FieldRequest],
           schemas: Mapping[str, str], per_message_max: int | None = None
           ) -> tuple[dict[str, TopicColumns], IndexRead]:
    """Decode the requested fields of the requested topics of one MCAP file by its indexes.

    Topics whose definitions rosbags cannot parse are left out (for the caller to decode
    with mcap_ros2), and so are topics that cannot be vectorised with more than
    ``per_message_max`` messages (None: no limit).

    Raises
    ------
    LogError
        A chunk of a role topic (or the summary) is damaged.
    """
    from sttlog.io.ros.collect import MISSING, get_path

    ids = wanted_channels(summary, requests)
    try:
        store = typestore_for(summary, requests)
    except Exception:  # a definition rosbags cannot parse: every topic to the fallback
        return {}, read_raw(path, summary, requests)[1]
    per_topic: dict[str, list[int]] = {}
    for c, topic in ids.items():
        per_topic.setdefault(topic, []).append(c)
    gather: dict[int, FixedTopic] = {}
    for topic, cs in per_topic.items():
        sch = summary.schemas.get(summary.channels[cs[0]].schema_id)
        if len(cs) == 1 and sch is not None and sch.name in store.fielddefs:
            gather[cs[0]] = FixedTopic(cs[0], sch.name, tuple(requests[topic].arrays))
    raw, info = read_raw(path, summary, requests, gather, store.fielddefs)
    out: dict[str, TopicColumns] = {}
    again = [ids[c] for c, ft in gather.items() if ft.failed]
    if again:  # a layout that changes: those topics the general way
        more, _info = read_raw(path, summary, {t: requests[t] for t in again})
        raw.update(more)
    for c, ft in gather.items():
        if ft.failed or ft.layout is None or not ft.rows:
            continue
        topic = ids[c]
        req = requests[topic]
        msg0 = store.deserialize_cdr(ft.first_payload, ft.schema)
        first = {}
        for f in req.first:
            v = get_path(msg0, f.split("."))
            first[f] = None if v is MISSING else v
        out[topic] = join_parts(topic, schemas.get(topic) or ft.schema,
                                ENGINE + " (vectorised)", ft.times, [ft.columns()], first)
        raw.pop(topic, None)
    ok = {t: r for t, r in raw.items() if r.schema in store.fielddefs}
    out.update(decode_raw(ok, requests, schemas, store, per_message_max))
    return out, info
