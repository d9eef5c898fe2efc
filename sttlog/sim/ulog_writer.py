"""A small PX4 ULog writer, from the published format (docs.px4.io "ULog File Format").

File: 16-byte header (``ULog\\x01\\x12\\x35``, version byte 1, uint64 start timestamp us),
then messages of ``uint16 msg_size, uint8 msg_type, payload``: 'B' flag bits (8 compat +
8 incompat flag bytes, 3 uint64 appended offsets), 'F' formats (``name:type field;...``),
'I' info and 'P' parameters (``uint8 key_len, "type name", value``), then 'A' add-logged
(``uint8 multi_id, uint16 msg_id, name``) and 'D' data (``uint16 msg_id, payload``). All
little endian, fields packed without padding in the order of the format.

Used by :func:`sttlog.sim.write_ulog` and, in tests, to build damaged files byte by byte.

Why not pyulog's writer: pyulog 1.3.0 (the latest release) has ``ULog.write_ulog``, but it
writes only a ULog it has parsed; there is no public way to build one (``ULog.create``,
``add_message_format``, ``add_data_message`` are in pyulog's repository, not in a release;
tests/sim/test_ulog_writer.py::test_the_released_pyulog_cannot_build_a_log), and it packs
every field of every sample with ``struct.pack`` (6x slower than :func:`data_block` on a
10-minute flight). What it writes for the same log is byte for byte what this module
writes (tests/sim/test_ulog_writer.py::test_pyulogs_writer_writes_the_same_bytes).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

MAGIC = b"ULog\x01\x12\x35"
VERSION = 1

#: ULog field types -> numpy dtypes (little endian).
DTYPES: dict[str, str] = {
    "int8_t": "<i1", "uint8_t": "<u1", "int16_t": "<i2", "uint16_t": "<u2",
    "int32_t": "<i4", "uint32_t": "<u4", "int64_t": "<i8", "uint64_t": "<u8",
    "float": "<f4", "double": "<f8", "bool": "<u1", "char": "S1",
}


def message(kind: bytes, payload: bytes) -> bytes:
    """One ULog message: uint16 payload size, uint8 type, payload."""
    return struct.pack("<HB", len(payload), kind[0]) + payload


def header(start_us: int = 0) -> bytes:
    """The 16-byte file header."""
    return MAGIC + bytes([VERSION]) + struct.pack("<Q", start_us)


def flag_bits() -> bytes:
    """'B' message: no compat or incompat flags, no appended data."""
    return message(b"B", bytes(16) + struct.pack("<3Q", 0, 0, 0))


def _key_value(typ: str, name: str, value: float | int | str) -> bytes:
    key = f"{typ} {name}".encode()
    if typ.startswith("char["):
        data = str(value).encode()
    else:
        data = np.asarray(value, dtype=DTYPES[typ]).tobytes()
    return bytes([len(key)]) + key + data


def info(name: str, value: str) -> bytes:
    """'I' message with a string value."""
    v = value.encode()
    return message(b"I", _key_value(f"char[{len(v)}]", name, value))


def parameter(name: str, value: float | int) -> bytes:
    """'P' message: int32_t for ints, float otherwise."""
    typ = "int32_t" if isinstance(value, int) else "float"
    return message(b"P", _key_value(typ, name, value))


@dataclass(frozen=True)
class Field:
    """A format field: ULog type (``float``, ``uint64_t``, ...), name, array length (0: scalar)."""

    typ: str
    name: str
    count: int = 0

    @property
    def spec(self) -> str:
        """``type[count] name`` or ``type name``."""
        return f"{self.typ}[{self.count}] {self.name}" if self.count else f"{self.typ} {self.name}"

    @property
    def dtype(self) -> tuple:
        """This field in a numpy structured dtype."""
        return (self.name, DTYPES[self.typ], (self.count,)) if self.count else \
            (self.name, DTYPES[self.typ])


def fmt(name: str, fields: Sequence[Field]) -> bytes:
    """'F' message: ``name:type field;type field;...`` (the first field: uint64 timestamp)."""
    return message(b"F", (name + ":" + "".join(f.spec + ";" for f in fields)).encode())


def add_logged(msg_id: int, name: str, multi_id: int = 0) -> bytes:
    """'A' message subscribing ``msg_id`` to the format ``name``."""
    return message(b"A", struct.pack("<BH", multi_id, msg_id) + name.encode())


def data_block(msg_id: int, fields: Sequence[Field], columns: dict[str, np.ndarray]) -> list:
    """'D' messages of one topic, vectorised: (timestamps, message bytes) per sample.

    ``columns``: field name -> array (n,) or (n, count).
    """
    dt = np.dtype([f.dtype for f in fields])
    n = len(columns[fields[0].name])
    rec = np.zeros(n, dtype=dt)
    for f in fields:
        rec[f.name] = columns[f.name]
    head = struct.pack("<HBH", dt.itemsize + 2, ord("D"), msg_id)
    raw = rec.tobytes()
    size = dt.itemsize
    ts = np.asarray(columns["timestamp"], dtype=np.int64)
    return [(int(ts[i]), head + raw[i * size:(i + 1) * size]) for i in range(n)]
