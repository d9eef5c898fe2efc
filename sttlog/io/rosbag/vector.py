"""Vectorised decoding of bag messages whose byte layout is the same in every message.

Most flight topics have no variable-length part that changes between messages (a constant
``frame_id``, fixed arrays): every message then has the same length and every field the
same byte offset. The layout is computed from the message definition (rosbags' typestore
``fielddefs``) walking the first message (ROS 1: packed little endian; CDR: 4-byte
encapsulation header, primitives aligned to their size), and proven for all messages by
checking, vectorised, that every length prefix (strings, sequences) holds the same value in
each one: then by induction every offset is the same. The requested fields are then numpy
views of one (n_messages, length) byte array. A topic whose layout varies, a field inside a
sequence, or a big-endian message returns None: the caller deserialises message by message.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from rosbags.interfaces import Nodetype

SIZES: dict[str, int] = {"bool": 1, "byte": 1, "char": 1, "int8": 1, "uint8": 1,
                         "int16": 2, "uint16": 2, "int32": 4, "uint32": 4, "float32": 4,
                         "int64": 8, "uint64": 8, "float64": 8}
DTYPES: dict[str, str] = {"bool": "<u1", "byte": "<u1", "char": "<u1", "int8": "<i1",
                          "uint8": "<u1", "int16": "<i2", "uint16": "<u2", "int32": "<i4",
                          "uint32": "<u4", "float32": "<f4", "int64": "<i8", "uint64": "<u8",
                          "float64": "<f8"}


class _Unsupported(Exception):
    pass


class _Layout:
    """Offsets of the leaves of one message (first message's bytes), and length prefixes."""

    def __init__(self, fielddefs: Mapping[str, Any], raw: bytes, ros1: bool) -> None:
        self.defs, self.raw, self.ros1 = fielddefs, raw, ros1
        self.base = 0 if ros1 else 4
        self.leaves: dict[str, tuple[int, str, int]] = {}  # path -> (offset, type, count)
        self.prefixes: list[int] = []
        self.other: set[str] = set()  # strings and sequences: not numeric leaves

    def _align(self, pos: int, size: int) -> int:
        if self.ros1 or size <= 1:
            return pos
        rel = pos - self.base
        return pos + (-rel) % min(size, 8)

    def _u32(self, pos: int) -> int:
        if pos + 4 > len(self.raw):
            raise _Unsupported("short message")
        return int.from_bytes(self.raw[pos:pos + 4], "little")

    def _string(self, pos: int) -> int:
        pos = self._align(pos, 4)
        n = self._u32(pos)
        self.prefixes.append(pos)
        return pos + 4 + n

    def _base(self, typ: str, pos: int, path: str | None, count: int = 0) -> int:
        if typ == "string":
            if path is not None:
                self.other.add(path)
            if count:
                for _ in range(count):
                    pos = self._string(pos)
                return pos
            return self._string(pos)
        if typ not in SIZES:
            raise _Unsupported(typ)
        size = SIZES[typ]
        pos = self._align(pos, size)
        if path is not None:
            self.leaves[path] = (pos, typ, count)
        return pos + size * max(count, 1)

    def walk(self, msgtype: str, pos: int, prefix: str | None) -> int:
        """Offsets of ``msgtype`` laid out from ``pos``; ``prefix`` None: inside a sequence."""
        if msgtype not in self.defs:
            raise _Unsupported(msgtype)
        for name, (kind, desc) in self.defs[msgtype][1]:
            path = None if prefix is None else (f"{prefix}.{name}" if prefix else name)
            if kind == Nodetype.BASE:
                pos = self._base(desc[0], pos, path)
            elif kind == Nodetype.NAME:
                pos = self.walk(desc, pos, path)
            elif kind == Nodetype.ARRAY:
                (sub_kind, sub), count = desc
                pos = self._elements(sub_kind, sub, count, pos, path)
            elif kind == Nodetype.SEQUENCE:
                (sub_kind, sub), _ = desc
                if path is not None:
                    self.other.add(path)
                pos = self._align(pos, 4)
                count = self._u32(pos)
                self.prefixes.append(pos)
                pos = self._elements(sub_kind, sub, count, pos + 4, None)
            else:
                raise _Unsupported(str(kind))
        return pos

    def _elements(self, kind: Any, sub: Any, count: int, pos: int, path: str | None) -> int:
        if kind == Nodetype.BASE:
            return self._base(sub[0], pos, path, count) if count else pos
        if kind == Nodetype.NAME:
            for _ in range(count):
                pos = self.walk(sub, pos, None)
            return pos
        raise _Unsupported("nested array")


def decode_vectorised(
    fielddefs: Mapping[str, Any], msgtype: str, raws: Sequence[bytes], paths: Sequence[str],
    ros1: bool,
) -> dict[str, np.ndarray] | None:
    """The requested fields of ``raws`` (messages of one type) as numpy columns.

    Returns None when the layout is not provably the same in every message or a path
    cannot be vectorised (inside a sequence, a string): decode those message by message.
    Fields absent from the type are left out (as the other decoders do).
    """
    if not raws:
        return None
    length = len(raws[0])
    if any(len(r) != length for r in raws):
        return None
    rows = np.frombuffer(b"".join(raws), dtype=np.uint8).reshape(len(raws), length)
    return decode_rows(fielddefs, msgtype, rows, paths, ros1)


@dataclass(frozen=True)
class RowLayout:
    """Where the requested fields are in every message of one byte layout.

    ``length``: payload bytes; ``prefixes``: byte offsets of the 4-byte length prefixes
    (strings, sequences) whose values fix the layout; ``leaves``: requested path ->
    (byte offset, primitive type, array count; 0 for a scalar).
    """

    length: int
    prefixes: tuple[int, ...]
    leaves: dict[str, tuple[int, str, int]]


def row_layout(
    fielddefs: Mapping[str, Any], msgtype: str, first: bytes, paths: Sequence[str], ros1: bool,
) -> RowLayout | None:
    """The layout of the message ``first`` for the requested ``paths``, or None where it
    cannot be vectorised (see :func:`decode_vectorised`). Every other message has the same
    layout when it has the same length and the same values at ``prefixes``."""
    length = len(first)
    if not ros1 and (length < 4 or first[1] != 1):  # CDR_LE / PL_CDR_LE only
        return None
    lay = _Layout(fielddefs, first, ros1)
    try:
        end = lay.walk(msgtype, lay.base, "")
    except _Unsupported:
        return None
    if end > length:
        return None
    leaves: dict[str, tuple[int, str, int]] = {}
    for p in paths:
        if "[]" in p:
            return None
        leaf = lay.leaves.get(p)
        if leaf is None:
            if p in lay.other or any(k.startswith(p + ".") for k in lay.leaves):
                return None  # a string, sequence or struct: not a numeric leaf
            continue
        leaves[p] = leaf
    return RowLayout(length, tuple(lay.prefixes), leaves)


def column(typ: str, count: int, raw: np.ndarray, n: int) -> np.ndarray:
    """A field's column from its bytes (``raw``: n values of ``typ``, ``count`` each)."""
    vals = raw.view(DTYPES[typ])
    out = vals.reshape(n, count) if count else vals.reshape(n)
    return out.astype(bool) if typ == "bool" else out


def decode_rows(
    fielddefs: Mapping[str, Any], msgtype: str, rows: np.ndarray, paths: Sequence[str],
    ros1: bool,
) -> dict[str, np.ndarray] | None:
    """:func:`decode_vectorised` of messages of one length given as the rows of an
    (n_messages, length) uint8 array (what a reader that gathers them with numpy has)."""
    if not len(rows):
        return None
    lay = row_layout(fielddefs, msgtype, rows[0].tobytes(), paths, ros1)
    if lay is None:
        return None
    buf = rows
    for off in lay.prefixes:
        col = buf[:, off:off + 4]
        if not np.all(col == col[0]):
            return None
    out: dict[str, np.ndarray] = {}
    for p, (off, typ, count) in lay.leaves.items():
        size = SIZES[typ]
        block = np.ascontiguousarray(buf[:, off:off + size * max(count, 1)])
        out[p] = column(typ, count, block, len(rows))
    return out
