"""ROS 1 bags without a usable index (recorder died: ``index_pos`` 0 or past the end).

rosbags reads a bag through its index at the end; a bag cut short has none. Here the
records are walked front to back (ROS bag format 2.0: ``int32 header_len, header fields
"name=value", int32 data_len, data``; op 0x05 chunks holding op 0x07 connections and op 0x02
messages, compression none/bz2/lz4) up to the cut, and every complete message is kept: all
those of complete chunks, and those before the cut in the chunk it went through. Messages
are then deserialised by rosbags with the definitions from the connection records.
"""

from __future__ import annotations

import bz2
import functools
import struct
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sttlog.io.columns import FieldRequest, TopicColumns
from sttlog.io.readinfo import DecodeNote, ReadWarning, WarningKind
from sttlog.io.summary import ChannelInfo, LogSummary

MAGIC = b"#ROSBAG V2.0\n"
OP_MSG, OP_CHUNK, OP_CONN = 0x02, 0x05, 0x07
ENGINE = "rosbags (unindexed bag, read record by record)"


@dataclass(frozen=True)
class Scan:
    """What a front-to-back walk found: connections (id -> topic, type, definition),
    messages (conn id, log time ns, raw bytes), where it stopped and why."""

    connections: dict[int, tuple[str, str, str]] = field(default_factory=dict)
    messages: list[tuple[int, int, bytes]] = field(default_factory=list)
    stopped_at: int = 0
    reason: str = ""


def _fields(buf: bytes) -> dict[str, bytes]:
    out, p = {}, 0
    while p + 4 <= len(buf):
        (n,) = struct.unpack_from("<i", buf, p)
        if n < 0 or p + 4 + n > len(buf):
            raise ValueError("bad header field")
        k, _, v = buf[p + 4 : p + 4 + n].partition(b"=")
        out[k.decode("latin-1")] = v
        p += 4 + n
    return out


def _records(buf: bytes, start: int) -> Iterable[tuple[int, dict[str, bytes], bytes, bool]]:
    """(offset, header, data, complete) of the records from ``start``; the last one may be
    cut (``complete`` False, its data up to the cut); stops there."""
    p = start
    while p + 4 <= len(buf):
        (hl,) = struct.unpack_from("<i", buf, p)
        if hl <= 0 or p + 8 + hl > len(buf):
            return
        hdr = _fields(buf[p + 4 : p + 4 + hl])
        (dl,) = struct.unpack_from("<i", buf, p + 4 + hl)
        end = p + 8 + hl + dl
        yield p, hdr, buf[p + 8 + hl : min(end, len(buf))], dl >= 0 and end <= len(buf)
        if dl < 0 or end > len(buf):
            return
        p = end


def _decompress(kind: str, data: bytes) -> bytes:
    if kind == "none":
        return data
    if kind == "bz2":
        return bz2.BZ2Decompressor().decompress(data)
    if kind == "lz4":
        import lz4.frame

        return lz4.frame.LZ4FrameDecompressor().decompress(data)
    raise ValueError(f"unknown chunk compression {kind!r}")


def _take(scan: Scan, hdr: dict[str, bytes], data: bytes) -> None:
    op = hdr.get("op", b"\0")[0]
    if op == OP_CONN:
        conn = struct.unpack("<I", hdr["conn"])[0]
        d = _fields(data)
        scan.connections[conn] = (hdr["topic"].decode(), d["type"].decode(),
                                  d.get("message_definition", b"").decode())
    elif op == OP_MSG:
        sec, nsec = struct.unpack("<II", hdr["time"])
        scan.messages.append((struct.unpack("<I", hdr["conn"])[0], sec * 1_000_000_000 + nsec,
                              bytes(data)))


@functools.lru_cache(maxsize=2)
def _scan_cached(path: str, mtime_ns: int, size: int) -> Scan:
    buf = Path(path).read_bytes()
    scan = Scan()
    if not buf.startswith(MAGIC):
        return Scan(reason="no ROS 1 bag magic")
    reason, pos = "end of file", len(MAGIC)
    try:
        for off, hdr, data, whole in _records(buf, len(MAGIC)):
            pos = off
            op = hdr.get("op", b"\0")[0]
            if op == OP_CHUNK:  # a cut chunk: its complete records before the cut
                kind = hdr.get("compression", b"none").decode()
                inner = _decompress(kind, data)
                for _, h2, d2, whole2 in _records(inner, 0):
                    if whole2:
                        _take(scan, h2, d2)
            elif whole:
                _take(scan, hdr, data)
            if not whole:
                reason = f"record at byte {off} cut by the end of the file"
    except (ValueError, KeyError, OSError, EOFError, struct.error) as err:
        reason = f"damaged record ({err})"
    return Scan(scan.connections, scan.messages, pos, reason)


def scan_bag(path: Path) -> Scan:
    """Walk the bag at ``path`` front to back (cached on path, mtime and size)."""
    st = path.stat()
    return _scan_cached(str(path), st.st_mtime_ns, st.st_size)


def _type(t: str) -> str:
    parts = t.split("/")
    return f"{parts[0]}/msg/{parts[1]}" if len(parts) == 2 else t


def summarize_unindexed(path: Path) -> LogSummary | None:
    """The summary of an unindexed bag from its records (None: no complete message)."""
    s = scan_bag(path)
    if not s.messages:
        return None
    counts: dict[str, list[Any]] = {}
    for cid, (topic, typ, _) in s.connections.items():
        counts.setdefault(topic, [_type(typ), 0])
        del cid
    for cid, _, _ in s.messages:
        if cid in s.connections:
            counts[s.connections[cid][0]][1] += 1
    times = [t for _, t, _ in s.messages]
    start, end = min(times), max(times)
    span = (end - start) / 1e9
    chans = tuple(ChannelInfo(t, ty, k, (k - 1) / span if span > 0 and k > 1 else None)
                  for t, (ty, k) in sorted(counts.items()))
    note = (f"{path.name}: cut short or unindexed (no usable index); read record by record: "
            f"{len(s.messages)} complete messages before byte {s.stopped_at} ({s.reason})")
    return LogSummary(files=(path,), channels=chans, start_ns=start, end_ns=end,
                      compression=("unknown",), truncated=(path,), notes=(note,), fmt="ros1",
                      extra={"source": str(path)},
                      warnings=(ReadWarning(WarningKind.CUT_SHORT, note),))


def decode_unindexed(
    path: Path, requests: Mapping[str, FieldRequest], schemas: Mapping[str, str],
) -> tuple[dict[str, TopicColumns], list[DecodeNote]] | None:
    """Decode the requested topics of an unindexed bag (None: no complete message)."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    from sttlog.io.ros.collect import collect

    s = scan_bag(path)
    if not s.messages:
        return None
    store = get_typestore(Stores.EMPTY)
    typs: dict[str, Any] = {}
    for _, typ, msgdef in s.connections.values():
        typs.update(get_types_from_msg(msgdef, _type(typ)))
    store.register(typs)
    want = {cid: (topic, _type(typ)) for cid, (topic, typ, _) in s.connections.items()
            if topic in requests}
    notes: list[DecodeNote] = []

    def gen() -> Iterable[tuple[str, str, int, Any]]:
        for cid, t, raw in s.messages:
            if cid in want:
                topic, typ = want[cid]
                try:
                    msg = store.deserialize_ros1(raw, typ)
                except Exception as err:  # the message the cut went through
                    notes.append(f"{path.name}: a {topic} message does not deserialise "
                                 f"({type(err).__name__}): skipped")
                    continue
                yield topic, typ, t, msg

    out = collect(gen(), requests, schemas, ENGINE)
    notes.append(f"{path.name}: no usable index; decoded the complete messages record by "
                 "record")
    return out, notes
