"""A small ArduPilot DataFlash (.bin) writer, from the published format (AP_Logger
LogStructure.h): FMT records, then UNIT, MULT and FMTU, then messages in time order.

Every message is ``0xA3 0x95 <type>`` and its packed little-endian body; FMT (type 0x80,
89 bytes: Type, Length, Name[4], Format[16], Columns[64]) defines each type. Values are
given in the column's unit and stored as ``round(value / multiplier)`` for integer
columns (the FMTU multiplier, the rule ArduPilot states), ``value`` for float columns.
Columns of one type are encoded at once with a numpy structured array; all messages are
merged by TimeUS with one scatter.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

HEAD1, HEAD2, FMT_TYPE = 0xA3, 0x95, 0x80

_DT: dict[str, str] = {
    "b": "i1", "B": "u1", "h": "<i2", "H": "<u2", "i": "<i4", "I": "<u4", "f": "<f4",
    "d": "<f8", "n": "S4", "N": "S16", "Z": "S64", "c": "<i2", "C": "<u2", "e": "<i4",
    "E": "<u4", "L": "<i4", "M": "u1", "q": "<i8", "Q": "<u8",
}
#: Unit ids used here -> names (LogStructure.h log_Units).
UNITS: dict[str, str] = {
    "-": "", "#": "instance", "?": "UNKNOWN", "d": "deg", "h": "degheading",
    "D": "deglatitude", "U": "deglongitude", "m": "m", "n": "m/s", "o": "m/s/s",
    "E": "rad/s", "s": "s", "Y": "us", "P": "Pa", "O": "degC", "G": "Gauss", "S": "satellites",
    "z": "Hz", "r": "rad",
}
#: Multiplier ids used here -> values (LogStructure.h log_Multipliers).
MULTS: dict[str, float] = {"-": 0.0, "?": 1.0, "0": 1.0, "A": 1e-1, "B": 1e-2, "C": 1e-3,
                           "F": 1e-6, "G": 1e-7}


@dataclass(frozen=True)
class MsgDef:
    """One message type: id, name, format characters, columns, FMTU unit and multiplier
    ids (empty: no FMTU record is written for it)."""

    type_id: int
    name: str
    format: str
    columns: tuple[str, ...]
    units: str = ""
    mults: str = ""

    @property
    def dtype(self) -> np.dtype:
        """The packed record, header included."""
        return np.dtype([("h1", "u1"), ("h2", "u1"), ("t", "u1"),
                         *((c, _DT[f]) for c, f in zip(self.columns, self.format, strict=True))])

    @property
    def length(self) -> int:
        """Bytes of a message, header included."""
        return self.dtype.itemsize

    def multiplier(self, col: str) -> float:
        """The stored-raw -> unit multiplier of ``col`` (FMTU, else the format's)."""
        i = self.columns.index(col)
        ch = self.mults[i] if i < len(self.mults) else "-"
        if ch not in "-?" and ch in MULTS:
            return MULTS[ch]
        return {"c": 0.01, "C": 0.01, "e": 0.01, "E": 0.01, "L": 1e-7}.get(self.format[i], 1.0)


FMT = MsgDef(FMT_TYPE, "FMT", "BBnNZ", ("Type", "Length", "Name", "Format", "Columns"),
             "-b---", "-----")
UNIT = MsgDef(0x81, "UNIT", "QbZ", ("TimeUS", "Id", "Label"), "s--", "F--")
MULT = MsgDef(0x82, "MULT", "Qbd", ("TimeUS", "Id", "Mult"), "s--", "F--")
FMTU = MsgDef(0x83, "FMTU", "QBNN", ("TimeUS", "FmtType", "UnitIds", "MultIds"), "s---",
              "F---")


def encode(d: MsgDef, n: int, values: Mapping[str, object]) -> np.ndarray:
    """``n`` messages of type ``d`` as an (n, length) uint8 array.

    ``values``: column -> scalar or length-n array in the column's unit (absent: 0);
    ``TimeUS`` in us, as stored.
    """
    rec = np.zeros(n, dtype=d.dtype)
    rec["h1"], rec["h2"], rec["t"] = HEAD1, HEAD2, d.type_id
    for col, v in values.items():
        f = d.format[d.columns.index(col)]
        if f in "nNZ" or col == "TimeUS":
            rec[col] = v
        elif f in "fd":
            rec[col] = np.asarray(v, dtype=float)
        else:
            raw = np.rint(np.asarray(v, dtype=float) / d.multiplier(col))
            info = np.iinfo(np.dtype(_DT[f]))
            rec[col] = np.clip(raw, info.min, info.max)
    return rec.view(np.uint8).reshape(n, d.length)


def header_records(defs: Sequence[MsgDef], t_us: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """FMT of every type (FMT, UNIT, MULT, FMTU and ``defs``), then the UNIT, MULT and FMTU
    records, as (TimeUS keys, rows) blocks: FMT records get key -1 (first)."""
    alldefs = [FMT, UNIT, MULT, FMTU, *defs]
    fmt = encode(FMT, len(alldefs), {
        "Type": [x.type_id for x in alldefs], "Length": [x.length for x in alldefs],
        "Name": [x.name.encode() for x in alldefs], "Format": [x.format.encode() for x in alldefs],
        "Columns": [",".join(x.columns).encode() for x in alldefs]})
    uids = sorted({c for x in alldefs for c in x.units} & set(UNITS))
    mids = sorted({c for x in alldefs for c in x.mults} & set(MULTS))
    unit = encode(UNIT, len(uids), {"TimeUS": t_us, "Id": [ord(c) for c in uids],
                                    "Label": [UNITS[c].encode() for c in uids]})
    mult = encode(MULT, len(mids), {"TimeUS": t_us, "Id": [ord(c) for c in mids],
                                    "Mult": [MULTS[c] for c in mids]})
    withu = [x for x in alldefs if x.units]
    fmtu = encode(FMTU, len(withu), {"TimeUS": t_us,
                                     "FmtType": [x.type_id for x in withu],
                                     "UnitIds": [x.units.encode() for x in withu],
                                     "MultIds": [x.mults.encode() for x in withu]})
    keys = [np.full(len(fmt), -1, dtype=np.int64)] + [np.full(len(b), t_us, dtype=np.int64)
                                                     for b in (unit, mult, fmtu)]
    return list(zip(keys, [fmt, unit, mult, fmtu], strict=True))


def interleave(blocks: Sequence[tuple[np.ndarray, np.ndarray]]) -> bytes:
    """Messages of every block (TimeUS keys, (n, length) rows) merged into one byte stream
    ordered by key, then block order, then row order."""
    keys = np.concatenate([k for k, _ in blocks])
    block = np.concatenate([np.full(len(k), i) for i, (k, _) in enumerate(blocks)])
    lens = np.concatenate([np.full(len(k), r.shape[1]) for k, r in blocks])
    order = np.lexsort((np.arange(len(keys)), block, keys))
    start = np.empty(len(keys), dtype=np.int64)
    start[order] = np.concatenate([[0], np.cumsum(lens[order])[:-1]])
    out = np.empty(int(lens.sum()), dtype=np.uint8)
    base = 0
    for _, rows in blocks:
        n, width = rows.shape
        pos = start[base:base + n]
        out[(pos[:, None] + np.arange(width)).ravel()] = rows.ravel()
        base += n
    return out.tobytes()
