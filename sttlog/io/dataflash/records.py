"""A DataFlash .bin opened once: pymavlink's DFReader finds the messages and their formats,
numpy decodes each requested column of a message type in one gather.

A DataFlash log is a stream of messages ``0xA3 0x95 <type> <body>``; the FMT messages give
each type's name, length, format characters and column names, FMTU/UNIT/MULT (ArduPilot 3.9
and later) the unit and multiplier of each column. DFReader (``DFReader_binary``, its Cython
indexer) walks the stream once and lists the byte offset of every message of each type;
this module then reads a column of all messages of a type as one numpy array (a strided
window over the file's bytes at those offsets), instead of unpacking message by message.

Values (:meth:`DataFlashLog.values`): ArduPilot's rule (libraries/AP_Logger/LogStructure.h)
is that the FMTU multiplier applies to the raw value and the format character only names
the C type; where a log has no FMTU for a column, or its multiplier is ``-``/``?``, the
scale the format character implies is used as pymavlink does (``c``, ``C``, ``e``, ``E``:
x 0.01; ``L``: x 1e-7 degrees). Both agree wherever both are given (e.g. XKF1 Yaw: ``C``
and multiplier ``B`` = 1e-2, centidegrees to degrees).
"""

from __future__ import annotations

import contextlib
import functools
import io
import os
import sys
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sttlog.errors import LogError

HEAD = b"\xa3\x95"
FMT_TYPE = 0x80

#: Format character -> (numpy dtype, bytes); LogStructure.h's list (``a``: int16[32]).
DTYPES: dict[str, tuple[str, int]] = {
    "a": ("<i2", 64), "b": ("i1", 1), "B": ("u1", 1), "h": ("<i2", 2), "H": ("<u2", 2),
    "i": ("<i4", 4), "I": ("<u4", 4), "f": ("<f4", 4), "d": ("<f8", 8), "n": ("S4", 4),
    "N": ("S16", 16), "Z": ("S64", 64), "c": ("<i2", 2), "C": ("<u2", 2), "e": ("<i4", 4),
    "E": ("<u4", 4), "L": ("<i4", 4), "M": ("u1", 1), "q": ("<i8", 8), "Q": ("<u8", 8),
    "g": ("<f2", 2),
}
#: The scale a format character implies (used where FMTU gives no multiplier).
FORMAT_SCALE: dict[str, float] = {"c": 0.01, "C": 0.01, "e": 0.01, "E": 0.01, "L": 1e-7}


@dataclass(frozen=True)
class MessageFormat:
    """One message type as its FMT (and FMTU) records define it.

    ``length``: bytes including the 3-byte header; ``units``: unit name per column from
    FMTU/UNIT (empty tuple: the log has no FMTU for it); ``multipliers``: FMTU multiplier
    per column (None: ``-``, ``?`` or not given); ``instance``: the column FMTU marks ``#``
    (sensor or EKF-core instance), None if none.
    """

    type_id: int
    name: str
    length: int
    format: str
    columns: tuple[str, ...]
    units: tuple[str, ...] = ()
    multipliers: tuple[float | None, ...] = ()
    instance: str | None = None

    @property
    def dtype(self) -> np.dtype:
        """The packed body: one field per column, little-endian C types (``a``: int16[32])."""
        fields, seen = [], set()
        for i, (c, ch) in enumerate(zip(self.columns, self.format, strict=False)):
            name = c if c and c not in seen else f"{c}#{i}"  # a repeated or empty label
            seen.add(name)
            dt, _ = DTYPES[ch]
            fields.append((name, dt, (32,)) if ch == "a" else (name, dt))
        return np.dtype(fields)

    @property
    def body_bytes(self) -> int:
        """Bytes of the body the format characters describe."""
        return sum(DTYPES[ch][1] for ch in self.format)

    def scale(self, col: str) -> tuple[float, str]:
        """Multiplier from raw value to the column's unit, and where it came from."""
        i = self.columns.index(col)
        m = self.multipliers[i] if i < len(self.multipliers) else None
        if m is not None:
            return m, "FMTU"
        ch = self.format[i]
        return FORMAT_SCALE.get(ch, 1.0), f"format '{ch}'"

    def unit(self, col: str) -> str:
        """The FMTU unit of ``col`` ('' when the log does not say)."""
        i = self.columns.index(col)
        return self.units[i] if i < len(self.units) else ""


@dataclass(frozen=True)
class DataFlashLog:
    """A parsed DataFlash log: formats by name, offsets of the complete messages by name.

    ``data``: the file's bytes (uint8); ``cut_at``: byte offset of a message cut by the end
    of the file (None: ends cleanly); ``reader_notes``: the stretches of bytes in no
    message (damage DFReader's indexer skipped over, resyncing on the next header).
    """

    path: Path
    data: np.ndarray
    formats: dict[str, MessageFormat]
    offsets: dict[str, np.ndarray]
    cut_at: int | None
    reader_notes: tuple[str, ...]
    _cache: dict[tuple[str, str], np.ndarray] = field(default_factory=dict, repr=False,
                                                       compare=False)

    @property
    def size(self) -> int:
        """File size, bytes."""
        return len(self.data)

    def count(self, name: str) -> int:
        """Complete messages of type ``name`` (0 if the log has none)."""
        off = self.offsets.get(name)
        return 0 if off is None else len(off)

    def has(self, name: str, col: str | None = None) -> bool:
        """Whether the log defines message ``name`` (with column ``col``) and logs it."""
        f = self.formats.get(name)
        return f is not None and self.count(name) > 0 and (col is None or col in f.columns)

    def records(self, name: str) -> np.ndarray:
        """Every complete message ``name`` as one packed numpy structured array (one field per
        column, the format's C types): a single gather of the message bodies."""
        key = (name, "")
        if key not in self._cache:
            fmt = self.formats[name]
            body = fmt.length - 3
            win = np.lib.stride_tricks.sliding_window_view(self.data, body)
            rows = np.ascontiguousarray(win[self.offsets[name] + 3])
            self._cache[key] = rows.view(fmt.dtype).reshape(len(rows))
        return self._cache[key]

    def raw(self, name: str, col: str) -> np.ndarray:
        """Column ``col`` of every message ``name``, as stored (numpy's type for its C type).

        Strings (``n``, ``N``, ``Z``) come back as bytes, cut at their first NUL.
        """
        key = (name, col)
        if key in self._cache:
            return self._cache[key]
        fmt = self.formats[name]
        if col not in fmt.columns:
            raise LogError(f"DataFlash message {name} has no column {col!r}; columns: "
                           f"{', '.join(fmt.columns)}")
        out = self.records(name)[col]
        if out.dtype.kind == "S":
            out = np.array([v.split(b"\0", 1)[0] for v in out.tolist()], dtype=object)
        else:
            out = np.ascontiguousarray(out)
        self._cache[key] = out
        return out

    def values(self, name: str, col: str) -> np.ndarray:
        """Column ``col`` of message ``name`` in its unit, float64 (module docstring rule)."""
        scale, _ = self.formats[name].scale(col)
        v = self.raw(name, col).astype(np.float64)
        return v * scale if scale != 1.0 else v

    def time_us(self, name: str) -> np.ndarray:
        """``TimeUS`` (us since boot) of every message ``name``, int64 (``TimeMS`` x 1000 in
        logs older than ArduPilot 3.3; empty for types without either)."""
        cols = self.formats[name].columns
        if "TimeUS" in cols:
            return self.raw(name, "TimeUS").astype(np.int64)
        if "TimeMS" in cols:
            return self.raw(name, "TimeMS").astype(np.int64) * 1000
        return np.zeros(0, dtype=np.int64)

    def instances(self, name: str) -> np.ndarray | None:
        """The instance column of ``name`` (int64), None if the type has none."""
        inst = self.formats[name].instance
        return None if inst is None else self.raw(name, inst).astype(np.int64)

    def params(self) -> tuple[dict[str, float], dict[str, list[float]]]:
        """Parameters from the PARM messages: the first value of each, and the names whose
        value changed during the log (name -> every value logged, in order)."""
        if not self.has("PARM", "Name"):
            return {}, {}
        names = [n.decode("ascii", "replace") for n in self.raw("PARM", "Name")]
        vals = self.values("PARM", "Value").tolist()
        first: dict[str, float] = {}
        seen: dict[str, list[float]] = {}
        for n, v in zip(names, vals, strict=True):
            first.setdefault(n, v)
            seen.setdefault(n, []).append(v)
        changed = {n: v for n, v in seen.items() if len(set(v)) > 1}
        return first, changed


def _formats(dfr: object, data: np.ndarray, offsets: dict[str, np.ndarray]
             ) -> dict[str, MessageFormat]:
    """MessageFormat per name from DFReader's formats and the log's FMTU/UNIT/MULT."""
    fmts = {f.name: MessageFormat(int(f.type), str(f.name), int(f.len), str(f.format),
                                  tuple(f.columns))
            for f in dfr.formats.values()}  # type: ignore[attr-defined]
    by_id = {f.type_id: f.name for f in fmts.values()}
    if "FMTU" not in fmts or len(offsets.get("FMTU", ())) == 0:
        return fmts
    units = dict(dfr.unit_lookup)  # type: ignore[attr-defined]
    mults = dict(dfr.mult_lookup)  # type: ignore[attr-defined]
    tmp = DataFlashLog(Path(""), data, fmts, offsets, None, ())
    for ftype, uids, mids in zip(tmp.raw("FMTU", "FmtType").tolist(),
                                 tmp.raw("FMTU", "UnitIds").tolist(),
                                 tmp.raw("FMTU", "MultIds").tolist(), strict=True):
        name = by_id.get(int(ftype))
        if name is None:
            continue
        f = fmts[name]
        u, m = uids.decode("ascii", "replace"), mids.decode("ascii", "replace")
        mult: list[float | None] = []
        for ch in m[:len(f.columns)]:
            v = mults.get(ch)
            mult.append(None if ch in "-?" or v is None or v == 0 else float(v))
        fmts[name] = MessageFormat(
            f.type_id, f.name, f.length, f.format, f.columns,
            tuple(units.get(ch, "") if ch != "#" else "instance" for ch in u[:len(f.columns)]),
            tuple(mult), f.columns[u.index("#")] if "#" in u[:len(f.columns)] else None)
    return fmts


@contextlib.contextmanager
def _quiet_fds() -> Iterator[None]:
    """Silence the process's stdout and stderr at the file-descriptor level: DFReader's
    Cython indexer prints a line per damaged byte from C. (Process-wide for the indexing's
    milliseconds; what sttlog reports is found by :func:`_gaps` instead.)"""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 1)
            os.dup2(null.fileno(), 2)
            yield
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in saved:
            os.close(fd)


def _gaps(offsets: dict[str, np.ndarray], lengths: dict[str, int], size: int
          ) -> list[tuple[int, int]]:
    """(start, bytes) of the stretches no complete message covers, before the last one."""
    starts = np.concatenate([o for o in offsets.values()] or [np.zeros(0, np.int64)])
    ends = np.concatenate([o + lengths[n] for n, o in offsets.items()]
                          or [np.zeros(0, np.int64)])
    if len(starts) == 0:
        return [(0, size)] if size else []
    o = np.argsort(starts, kind="stable")
    starts, ends = starts[o], ends[o]
    cover = np.maximum.accumulate(ends)
    gap = np.flatnonzero(starts[1:] > cover[:-1])
    out = [(int(cover[i]), int(starts[i + 1] - cover[i])) for i in gap]
    if starts[0] > 0:
        out.insert(0, (0, int(starts[0])))
    return out


@functools.lru_cache(maxsize=4)
def _load_cached(path: str, mtime_ns: int, size: int) -> DataFlashLog:
    from pymavlink import DFReader

    class _Index(DFReader.DFReader_binary):
        """DFReader's index and formats without its clock: sttlog times messages by
        TimeUS itself (the clock search walks every message of a log without GPS)."""

        def init_clock(self) -> None:
            self.clock = None

    err_out = io.StringIO()
    try:
        with _quiet_fds(), contextlib.redirect_stderr(err_out), \
                contextlib.redirect_stdout(err_out):
            dfr = _Index(path)
    except Exception as err:  # DFReader raises bare Exceptions on bad formats
        raise LogError(f"{path}: a DataFlash log whose messages cannot be indexed "
                       f"({type(err).__name__}: {err}); expected FMT messages, then data "
                       "messages each starting 0xA3 0x95") from err
    try:
        data = np.fromfile(path, dtype=np.uint8)
        offsets: dict[str, np.ndarray] = {}
        cut_at = None
        for t, f in dfr.formats.items():
            offs = np.asarray(dfr.offsets[t], dtype=np.int64)
            whole = offs + int(f.len) <= len(data)
            if not np.all(whole):
                cut = int(offs[~whole][0])
                cut_at = cut if cut_at is None else min(cut_at, cut)
            offsets[str(f.name)] = offs[whole]
        fmts = _formats(dfr, data, offsets)
    finally:
        dfr.close()
    for f in fmts.values():
        if f.body_bytes != f.length - 3:
            raise LogError(f"{path}: DataFlash FMT of {f.name} says {f.length} bytes, but its "
                           f"format {f.format!r} is {f.body_bytes + 3}: the FMT record is "
                           "damaged")
    gaps = _gaps(offsets, {n: f.length for n, f in fmts.items()}, len(data))
    notes = tuple(f"{n} bytes at byte {at} are in no message (damaged, or of a type no FMT "
                  "defines)" for at, n in gaps[:3])
    if len(gaps) > 3:
        notes += (f"... and {len(gaps) - 3} more such stretches "
                  f"({sum(n for _, n in gaps[3:])} bytes)",)
    return DataFlashLog(Path(path), data, fmts, offsets, cut_at, notes)


def load_dataflash(path: Path) -> DataFlashLog:
    """Open and index the DataFlash log at ``path`` (cached on path, mtime and size).

    Raises
    ------
    LogError
        DFReader cannot index it, or an FMT record contradicts its own format.
    """
    st = path.stat()
    return _load_cached(str(path), st.st_mtime_ns, st.st_size)
