"""Fixed-layout topics of an MCAP decoded straight from each decompressed chunk.

A topic whose CDR messages all have one byte layout (:mod:`sttlog.io.rosbag.vector`: the
same length and the same values in every length prefix) has each requested field at one
byte offset of every payload. Its fields are copied, chunk by chunk, by one compiled loop
(:func:`gather_records`) from the message records at the offsets its message index gives
into one buffer per topic (each field a contiguous run of it): no payload is copied whole,
and a chunk's bytes are dropped as soon as its records are gathered. The same loop checks
each record as :func:`sttlog.io.mcap.indexed._records` does (opcode, length inside its
chunk, channel and log time equal to the index entry) and that its layout is the
reference's (its length, its encapsulation header and its length prefixes equal the first
message's): a record of another layout stops the gather of its topic (the caller reads it
again the general way), a damaged one names its chunk.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sttlog.io.rosbag.vector import DTYPES, SIZES, RowLayout, row_layout
from sttlog.jit import njit

#: Status codes of :func:`gather_records`.
OK, CUT, GARBLED, OTHER_LAYOUT = 0, 1, 2, 3
#: Bytes of a message record before its payload: opcode, length, channel, sequence, log
#: time, publish time.
RECORD_HEAD = 31


@njit(cache=True, nogil=True)
def _u64(buf: np.ndarray, p: int) -> int:
    v = np.uint64(0)
    for b in range(8):
        v |= np.uint64(buf[p + b]) << np.uint64(8 * b)
    if v >= np.uint64(1) << np.uint64(63):
        return -1  # no length or log time (ns) of a record is that big
    out: int = np.int64(v)  # type: ignore[assignment]  # int(v) would go through a float
    return out


@njit(cache=True, nogil=True)
def gather_records(buf: np.ndarray, pos: np.ndarray, room: np.ndarray, chan: int,
                   time: np.ndarray, length: int, checks: np.ndarray, ref: np.ndarray,
                   src: np.ndarray, width: np.ndarray, dst: np.ndarray, out: np.ndarray,
                   n_total: int, row0: int) -> tuple[int, int]:
    """Check the message records at ``pos`` of the chunk ``buf`` and copy their fields.

    Parameters
    ----------
    buf : uint8 array
        A chunk's records, decompressed.
    pos, room, time : int64 arrays
        Per record: its position in ``buf``, the bytes from it to the chunk's end, the log
        time its index entry gives (ns).
    chan, length : int
        The channel every record must have, the payload length of the layout.
    checks, ref : int64 array, uint8 array
        Offsets (in the payload) of the 4-byte runs that fix the layout, and the reference
        payload they must equal.
    src, width, dst : int64 arrays
        Per field: its offset in the payload, its bytes, where its run starts in a row
        (field ``j`` of row ``r`` goes to ``out[dst[j] * n_total + r * width[j]]``).
    out : uint8 array
        The topic's fields, ``n_total`` rows.
    row0 : int
        The row of the first record.

    Returns
    -------
    (int, int)
        (-1, OK), or the index of the first bad record and CUT, GARBLED or OTHER_LAYOUT.
    """
    nb = buf.shape[0]
    for i in range(pos.shape[0]):
        p = pos[i]
        if p < 0 or p + 31 > nb or room[i] < 31:
            return i, 1
        ln = _u64(buf, p + 1)
        if (buf[p] != 5 or ln < 22 or ln + 9 > room[i] or p + 9 + ln > nb
                or (np.int64(buf[p + 9]) | (np.int64(buf[p + 10]) << 8)) != chan
                or _u64(buf, p + 15) != time[i]):
            return i, 2
        if ln - 22 != length:
            return i, 3
        q = p + 31
        for c in range(checks.shape[0]):
            o = checks[c]
            for b in range(4):
                if buf[q + o + b] != ref[o + b]:
                    return i, 3
        r = row0 + i
        for s in range(src.shape[0]):
            w = width[s]
            at = dst[s] * n_total + r * w
            a = q + src[s]
            out[at : at + w] = buf[a : a + w]
    return -1, 0


@njit(cache=True, nogil=True)
def index_entries(buf: np.ndarray, at: np.ndarray, count: np.ndarray, time: np.ndarray,
                  offset: np.ndarray) -> None:
    """The (log time, offset) pairs of message index records: ``count[j]`` 16-byte entries
    from position ``at[j]`` of ``buf``, one after the other into ``time`` and ``offset``."""
    k = 0
    for j in range(at.shape[0]):
        p = at[j]
        for _ in range(count[j]):
            time[k] = _u64(buf, p)
            offset[k] = _u64(buf, p + 8)
            p += 16
            k += 1


@dataclass
class FixedTopic:
    """The gather of one channel's fields: its layout (from its first record seen), its
    buffer, how many rows are filled, the earliest message (for the first-message fields).

    ``failed``: a record of another layout was met (the topic is read again the general
    way); ``layout`` None after :meth:`start`: the topic cannot be vectorised.
    """

    channel: int
    schema: str
    paths: tuple[str, ...]
    n_total: int = 0
    layout: RowLayout | None = None
    started: bool = False
    failed: bool = False
    rows: int = 0
    first_time: int = 0
    first_payload: bytes = b""
    times: list[np.ndarray] = field(default_factory=list)
    _arrays: dict[str, Any] = field(default_factory=dict)

    def start(self, fielddefs: Any, payload: bytes) -> None:
        """Fix the layout from the payload of the topic's first record."""
        self.started = True
        self.layout = row_layout(fielddefs, self.schema, payload, self.paths, False)
        if self.layout is None:
            return
        lay = self.layout
        self._arrays["ref"] = np.frombuffer(payload, dtype=np.uint8)
        # the encapsulation header (byte order) and every length prefix
        self._arrays["checks"] = np.array([0, *lay.prefixes], dtype=np.int64)
        # the fields in runs of adjacent bytes (x, y, z; a quaternion; a twist): one copy per
        # run and record, each run a (rows, width) block of the buffer
        runs: list[list[int]] = []
        for lo, hi in sorted((o, o + SIZES[typ] * max(count, 1))
                             for o, typ, count in lay.leaves.values()):
            if runs and lo <= runs[-1][1]:
                runs[-1][1] = max(runs[-1][1], hi)
            else:
                runs.append([lo, hi])
        widths = [hi - lo for lo, hi in runs]
        self._arrays["src"] = np.array([lo for lo, _hi in runs], dtype=np.int64)
        self._arrays["width"] = np.array(widths, dtype=np.int64)
        self._arrays["dst"] = np.cumsum([0, *widths])[:-1].astype(np.int64)
        self._arrays["out"] = np.empty(self.n_total * sum(widths), dtype=np.uint8)

    def take(self, buf: np.ndarray, pos: np.ndarray, room: np.ndarray, time: np.ndarray,
             row0: int) -> tuple[int, int, tuple[int, bytes] | None]:
        """Gather the records at ``pos`` of the chunk ``buf`` into rows from ``row0`` (see
        :func:`gather_records`; thread-safe for disjoint rows): (bad record, status, the
        earliest message's (log time, payload) where OK)."""
        a = self._arrays
        assert self.layout is not None
        bad, code = gather_records(buf, pos, room, self.channel, time, self.layout.length,
                                   a["checks"], a["ref"], a["src"], a["width"], a["dst"],
                                   a["out"], self.n_total, row0)
        if code != OK:
            return int(bad), int(code), None
        j = int(np.argmin(time))
        p = int(pos[j]) + RECORD_HEAD
        return -1, OK, (int(time[j]), buf[p : p + self.layout.length].tobytes())

    def accept(self, time: np.ndarray, first: tuple[int, bytes]) -> None:
        """Count a chunk's gathered rows (in file order): their log times, and its earliest
        message where it is the earliest yet."""
        if self.rows == 0 or first[0] < self.first_time:
            self.first_time, self.first_payload = first
        self.rows += len(time)
        self.times.append(time)

    def columns(self) -> dict[str, np.ndarray]:
        """The gathered fields as numpy columns (views of their runs' blocks: strided where
        a run holds several fields)."""
        assert self.layout is not None
        a, n = self._arrays, self.rows
        runs = list(zip(a["src"].tolist(), a["width"].tolist(), a["dst"].tolist(),
                        strict=True))
        out: dict[str, np.ndarray] = {}
        for path, (o, typ, count) in self.layout.leaves.items():
            lo, w, d = next(r for r in runs if r[0] <= o < r[0] + r[1])
            block = a["out"][d * self.n_total : d * self.n_total + n * w].reshape(n, w)
            raw = block[:, o - lo : o - lo + SIZES[typ] * max(count, 1)]
            vals = raw.view(DTYPES[typ])
            col = vals.reshape(n, count) if count else vals.reshape(n)
            out[path] = col.astype(bool) if typ == "bool" else col
        return out
