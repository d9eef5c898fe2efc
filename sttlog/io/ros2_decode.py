"""The reference decoder: mcap + mcap_ros2, one Python object per message.

Slow (tens of thousands of messages per second) but independent of the Rust reader: used
where that reader cannot decode a topic or a file, and in tests to prove both engines give
the same FlightLog.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from mcap.reader import NonSeekingReader, make_reader
from mcap.records import Channel, Schema
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory

from sttlog.io.columns import Column, FieldRequest, Ragged, TopicColumns, join_parts
from sttlog.io.salvage import Salvage
from sttlog.io.source import ends_with_magic

ENGINE = "mcap_ros2"

_MISSING = object()


def _get(obj: Any, names: list[str]) -> Any:
    for n in names:
        obj = getattr(obj, n, _MISSING)
        if obj is _MISSING:
            return _MISSING
    return obj


class _FieldCollector:
    """Gathers one field path over messages into a numpy column."""

    def __init__(self, path: str) -> None:
        head, _, tail = path.partition("[]")
        self.head = head.split(".")
        self.tail = [s for s in tail.split(".") if s]
        self.is_list = "[]" in path
        self.values: list[Any] = []
        self.lengths: list[int] = []
        self.missing = False
        self.ragged_leaf = False

    def add(self, msg: Any) -> None:
        obj = _get(msg, self.head)
        if obj is _MISSING:
            self.missing = True
            return
        if self.is_list:
            items = [_get(o, self.tail) for o in obj]
            if any(i is _MISSING for i in items):
                self.missing = True
                return
            self.values.extend(items)
            self.lengths.append(len(items))
        elif isinstance(obj, (list, tuple, np.ndarray, bytes)):
            self.ragged_leaf = True
            self.values.extend(list(obj))
            self.lengths.append(len(obj))
        else:
            self.values.append(obj)

    def column(self) -> Column | None:
        if self.missing:
            return None
        vals = np.asarray(self.values) if self.values else np.zeros(0)
        if vals.dtype.kind == "U":
            vals = vals.astype(object)
        if self.is_list or self.ragged_leaf:
            offs = np.concatenate([[0], np.cumsum(self.lengths)]).astype(np.int64)
            return Ragged(vals, offs)
        return vals


def collect(
    messages: Iterable[tuple[str, str, int, Any]], requests: Mapping[str, FieldRequest],
    schemas: Mapping[str, str], engine: str,
) -> dict[str, TopicColumns]:
    """Deserialised messages ``(topic, type, log time ns, message)`` -> TopicColumns.

    Iteration errors are the caller's: whatever was yielded before one is kept.
    """
    collectors = {t: [_FieldCollector(p) for p in r.arrays] for t, r in requests.items()}
    times: dict[str, list[int]] = {t: [] for t in requests}
    firsts: dict[str, dict[str, Any]] = {}
    found: dict[str, str] = {}
    for topic, typ, log_time, msg in messages:
        found.setdefault(topic, typ)
        times[topic].append(log_time)
        for c in collectors[topic]:
            c.add(msg)
        if topic not in firsts:
            firsts[topic] = {}
            for f in requests[topic].first:
                v = _get(msg, f.split("."))
                firsts[topic][f] = None if v is _MISSING else v
    out: dict[str, TopicColumns] = {}
    for t, lt in times.items():
        if lt:
            cols = {p: col for p, c in zip(requests[t].arrays, collectors[t], strict=True)
                    if (col := c.column()) is not None}
            out[t] = join_parts(t, schemas.get(t) or found.get(t, ""), engine,
                                [np.asarray(lt, dtype=np.int64)], [cols], firsts.get(t, {}))
    return out


def decode(
    path: str | os.PathLike[str], requests: Mapping[str, FieldRequest],
    schemas: Mapping[str, str] | None = None,
) -> tuple[dict[str, TopicColumns], list[str]]:
    """Decode the requested fields of the requested topics of one .mcap file with mcap_ros2.

    Returns the topics (those with at least one message) and warnings; a file cut short
    yields every message decoded before the cut, with a warning.
    """
    warnings: list[str] = []

    def messages(reader: Any) -> Iterator[tuple[str, str, int, Any]]:
        try:
            for schema, channel, message, ros in reader.iter_decoded_messages(
                topics=list(requests), log_time_order=False  # sorted by join_parts
            ):
                yield (channel.topic, schema.name if schema is not None else "",
                       message.log_time, ros)
        except Exception as err:  # truncated or corrupt: keep what was decoded
            warnings.append(f"{os.fspath(path)}: mcap_ros2 stopped at {type(err).__name__}: "
                            f"{err}; kept the messages decoded before it")

    with open(path, "rb") as fh:
        factories = [DecoderFactory()]
        # a file cut short has no summary to seek with: read it front to back
        reader = (make_reader(fh, decoder_factories=factories) if ends_with_magic(Path(path))
                  else NonSeekingReader(fh, decoder_factories=factories))
        out = collect(messages(reader), requests, schemas or {}, ENGINE)
    return out, warnings


def decode_salvaged(
    path: str | os.PathLike[str], salvage: Salvage, requests: Mapping[str, FieldRequest],
    schemas: Mapping[str, str] | None = None,
) -> dict[str, TopicColumns]:
    """Decode the messages salvaged from a cut chunk (:mod:`sttlog.io.salvage`).

    Channel and schema definitions come from the complete part of the file (read front to
    back) and from the partial chunk itself.
    """
    chans: dict[int, tuple[str, int, str]] = {}
    defs: dict[int, Schema] = {}
    with open(path, "rb") as fh:
        try:
            for rec in StreamReader(fh).records:
                if isinstance(rec, Channel):
                    chans[rec.id] = (rec.topic, rec.schema_id, rec.message_encoding)
                elif isinstance(rec, Schema):
                    defs[rec.id] = rec
        except Exception:  # the cut: everything before it has been seen
            pass
    chans.update(salvage.channels)
    for sid, (name, enc, data) in salvage.schemas.items():
        defs[sid] = Schema(id=sid, name=name, encoding=enc, data=data)
    factory = DecoderFactory()
    decoders: dict[int, Any] = {}

    def messages() -> Iterator[tuple[str, str, int, Any]]:
        for cid, log_time, data in salvage.messages:
            topic, sid, enc = chans.get(cid, ("", 0, ""))
            if topic not in requests or sid not in defs:
                continue
            if cid not in decoders:
                decoders[cid] = factory.decoder_for(enc, defs[sid])
            if decoders[cid] is not None:
                yield topic, defs[sid].name, log_time, decoders[cid](data)

    return collect(messages(), requests, schemas or {}, ENGINE + " (salvaged)")
