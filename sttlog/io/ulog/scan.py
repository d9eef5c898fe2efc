"""The data section of a PX4 ULog gathered per subscription by compiled loops.

pyulog reads a ULog's data message by message in Python (a 1-hour log: about 3 s). Here
pyulog parses the definitions only (header, flag bits, formats, info, parameters), and the
data section is walked by compiled loops over its record headers (uint16 size, uint8 type):
the 'D' records (uint16 msg_id, then the fixed-size format) are copied per msg_id into one
buffer and viewed with pyulog's own dtype of the subscription, so every array is bit for
bit what pyulog gives. The few other records (subscriptions 'A', info 'I'/'M', parameters
'P'/'Q', log lines 'L'/'C', dropouts 'O', syncs 'S') are parsed with pyulog's own classes,
in order.

Whatever pyulog would treat as damage or as a special case is left to pyulog
(:func:`gather` returns None): appended data, a record of unknown type or size 0, a data
record of an unknown msg_id, before its subscription or of a size pyulog rejects, a
msg_id subscribed twice, anything pyulog's definitions parse found corrupt. A log cut
short is read to its last whole record, as pyulog does.
"""

from __future__ import annotations

import contextlib
import io
from dataclasses import dataclass
from typing import Any

import numpy as np

from sttlog.jit import njit

#: Record types of the data section this reader handles (others: pyulog).
HANDLED = b"ADIMPQLCOS"
_D, _A = ord("D"), ord("A")
#: Status of :func:`walk`.
WHOLE, CUT, ODD = 0, 1, 2


@njit(cache=True, nogil=True)
def walk(buf: np.ndarray, start: int, handled: np.ndarray, d_count: np.ndarray,
         d_first: np.ndarray, other: np.ndarray) -> tuple[int, int, int]:
    """Walk the records from ``start``: count the 'D' records per msg_id (``d_count``), note
    the position of each msg_id's first (``d_first``, -1: none), and put the positions of
    the other records into ``other`` (as many as it holds).

    Returns
    -------
    (int, int, int)
        (status, position where the walk stopped, number of other records). Status WHOLE:
        the records end with the buffer; CUT: the last one is cut by its end (stopped at
        it); ODD: a record this reader leaves to pyulog (type not in ``handled``, size 0,
        a data record too short for its msg_id; stopped at it).
    """
    n = buf.shape[0]
    pos = start
    n_other = 0
    while pos + 3 <= n:
        size = int(buf[pos]) | (int(buf[pos + 1]) << 8)
        typ = buf[pos + 2]
        if pos + 3 + size > n:
            return 1, pos, n_other
        if size == 0 or not handled[typ]:
            return 2, pos, n_other
        if typ == 68:  # 'D'
            if size < 2:
                return 2, pos, n_other
            mid = int(buf[pos + 3]) | (int(buf[pos + 4]) << 8)
            if d_count[mid] == 0:
                d_first[mid] = pos
            d_count[mid] += 1
        else:
            if n_other < other.shape[0]:
                other[n_other] = pos
            n_other += 1
        pos += 3 + size
    return (0 if pos >= n else 1), pos, n_other


@njit(cache=True, nogil=True)
def copy_data(buf: np.ndarray, start: int, stop: int, itemsize: np.ndarray,
              maxsize: np.ndarray, at: np.ndarray, out: np.ndarray) -> int:
    """Copy the first ``itemsize[msg_id]`` bytes after the msg_id of every 'D' record from
    ``start`` to ``stop`` to ``out[at[msg_id]]`` (``at`` advances). Returns the position of
    the first record whose data size pyulog rejects (outside itemsize..maxsize), or -1."""
    pos = start
    while pos < stop:
        size = int(buf[pos]) | (int(buf[pos + 1]) << 8)
        if buf[pos + 2] == 68:
            mid = int(buf[pos + 3]) | (int(buf[pos + 4]) << 8)
            k = itemsize[mid]
            if size - 2 < k or size - 2 > maxsize[mid]:
                return pos
            a = at[mid]
            out[a : a + k] = buf[pos + 5 : pos + 5 + k]
            at[mid] = a + k
        pos += 3 + size
    return -1


@njit(cache=True, nogil=True)
def cut_offset(buf: np.ndarray) -> int:
    """:func:`sttlog.io.ulog.source.ulog_cut_offset` compiled (-1 for None)."""
    pos, n = 16, buf.shape[0]
    while pos + 3 <= n:
        size = int(buf[pos]) | (int(buf[pos + 1]) << 8)
        if pos + 3 + size > n:
            return pos
        pos += 3 + size
    return pos if pos < n else -1


@dataclass(frozen=True)
class Gathered:
    """What pyulog's ULog gives the reader: ``data_list`` as (name, multi_id, fields),
    sorted as pyulog sorts it; initial parameters; info; where a cut record starts."""

    data: list[tuple[str, int, dict[str, np.ndarray]]]
    initial_parameters: dict[str, Any]
    msg_info_dict: dict[str, Any]
    cut_at: int | None


def _other_record(ulog: Any, core: Any, buf: bytes, pos: int, subs: dict[int, Any]) -> bool:
    """One non-data record of the data section, as pyulog's ``_read_file_data`` parses it
    (False: leave the log to pyulog)."""
    size = buf[pos] | (buf[pos + 1] << 8)
    typ = buf[pos + 2]
    data = buf[pos + 3 : pos + 3 + size]
    header = core.ULog._MessageHeader()
    header.msg_size, header.msg_type = size, typ
    if typ == ord("I"):
        info = core.ULog._MessageInfo(data, header)
        ulog._msg_info_dict[info.key] = info.value
        ulog._msg_info_dict_types[info.key] = info.type
    elif typ == ord("M"):
        ulog._add_message_info_multiple(core.ULog._MessageInfo(data, header,
                                                               is_info_multiple=True))
    elif typ == ord("P"):
        core.ULog._MessageInfo(data, header)
    elif typ == ord("Q"):
        ulog._add_parameter_default(core.ULog._MessageParameterDefault(data, header))
    elif typ == _A:
        sub = core.ULog._MessageAddLogged(data, header, ulog._message_formats)
        if sub.msg_id in subs:
            return False  # subscribed twice: pyulog replaces the first
        subs[sub.msg_id] = (sub, pos)
    elif typ == ord("L"):
        core.ULog.MessageLogging(data, header)
    elif typ == ord("C"):
        core.ULog.MessageLoggingTagged(data, header)
    elif typ == ord("O"):
        core.ULog.MessageDropout(data, header, 0)
    return True


def gather(buf: bytes, stream: Any) -> Gathered | None:
    """The ULog in ``buf`` parsed as pyulog's ``ULog`` parses it, or None where pyulog must
    (see the module docstring). ``stream``: ``buf`` as a file for pyulog's definitions
    parse, with the offset where it stopped as ``end`` once closed. pyulog's exceptions of
    the definitions parse propagate."""
    import struct

    from pyulog import core

    with contextlib.redirect_stdout(io.StringIO()):  # pyulog prints its warnings
        ulog = core.ULog(stream, parse_header_only=True)
    if ulog.file_corruption or ulog.has_data_appended:
        return None
    ends = stream
    arr = np.frombuffer(buf, dtype=np.uint8)
    handled = np.zeros(256, dtype=np.bool_)
    handled[np.frombuffer(HANDLED, dtype=np.uint8)] = True
    d_count = np.zeros(1 << 16, dtype=np.int64)
    d_first = np.full(1 << 16, -1, dtype=np.int64)
    other = np.zeros(4096, dtype=np.int64)
    status, stop, n_other = walk(arr, ends.end, handled, d_count, d_first, other)
    if status == ODD:
        return None
    if n_other > len(other):  # more than the first guess: walk again with room for all
        other = np.zeros(n_other, dtype=np.int64)
        d_count[:] = 0
        d_first[:] = -1
        status, stop, n_other = walk(arr, ends.end, handled, d_count, d_first, other)
    subs: dict[int, Any] = {}
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            for pos in other[:n_other].tolist():
                if not _other_record(ulog, core, buf, pos, subs):
                    return None
    except (IndexError, KeyError, ValueError, OverflowError, UnicodeDecodeError,
            struct.error):
        return None  # pyulog calls that corruption (or stops there)
    used = np.flatnonzero(d_count)
    for mid in used.tolist():
        if mid not in subs or subs[mid][1] > d_first[mid]:
            return None  # data of no subscription (yet): pyulog calls that corruption
    itemsize = np.zeros(1 << 16, dtype=np.int64)
    maxsize = np.zeros(1 << 16, dtype=np.int64)
    at = np.zeros(1 << 16, dtype=np.int64)
    total = 0
    for mid in used.tolist():
        sub = subs[mid][0]
        itemsize[mid], maxsize[mid] = sub.dtype.itemsize, sub.max_data_size
        at[mid] = total
        total += int(d_count[mid]) * sub.dtype.itemsize
    start = at.copy()
    out = np.empty(total, dtype=np.uint8)
    if copy_data(arr, ends.end, stop, itemsize, maxsize, at, out) >= 0:
        return None
    data = []
    # pyulog pops its subscriptions last first, then sorts (stable) by name and instance
    for mid in sorted(used.tolist(), key=lambda m: -list(subs).index(m)):
        sub = subs[mid][0]
        rows = out[start[mid] : at[mid]].view(sub.dtype)  # pyulog's frombuffer of its buffer
        data.append((sub.message_name, sub.multi_id,
                     {name: rows[name] for name in rows.dtype.names}))
    data.sort(key=lambda d: (d[0], d[1]))
    cut = int(cut_offset(arr))
    return Gathered(data, dict(ulog.initial_parameters), dict(ulog.msg_info_dict),
                    None if cut < 0 else cut)
