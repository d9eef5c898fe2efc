"""The reference decoder: mcap + mcap_ros2, one Python object per message.

Slow (tens of thousands of messages per second) but independent of the Rust reader: used
where that reader cannot decode a topic or a file, and in tests to prove both engines give
the same FlightLog.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from mcap.reader import NonSeekingReader, make_reader
from mcap_ros2.decoder import DecoderFactory

from sttlog.io.columns import Column, FieldRequest, Ragged, TopicColumns, join_parts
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


def decode(
    path: str | os.PathLike[str], requests: Mapping[str, FieldRequest],
    schemas: Mapping[str, str] | None = None,
) -> tuple[dict[str, TopicColumns], list[str]]:
    """Decode the requested fields of the requested topics of one .mcap file with mcap_ros2.

    Returns the topics (those with at least one message) and warnings; a file cut short
    yields every message decoded before the cut, with a warning.
    """
    collectors = {t: [_FieldCollector(p) for p in r.arrays] for t, r in requests.items()}
    times: dict[str, list[int]] = {t: [] for t in requests}
    firsts: dict[str, dict[str, Any]] = {}
    found_schema: dict[str, str] = {}
    warnings: list[str] = []
    with open(path, "rb") as fh:
        factories = [DecoderFactory()]
        # a file cut short has no summary to seek with: read it front to back
        reader = (make_reader(fh, decoder_factories=factories) if ends_with_magic(Path(path))
                  else NonSeekingReader(fh, decoder_factories=factories))
        try:
            for schema, channel, message, ros in reader.iter_decoded_messages(
                topics=list(requests), log_time_order=False  # sorted by join_parts
            ):
                t = channel.topic
                found_schema[t] = schema.name if schema is not None else ""
                times[t].append(message.log_time)
                for c in collectors[t]:
                    c.add(ros)
                if t not in firsts:
                    firsts[t] = {}
                    for f in requests[t].first:
                        v = _get(ros, f.split("."))
                        firsts[t][f] = None if v is _MISSING else v
        except Exception as err:  # truncated or corrupt: keep what was decoded
            warnings.append(f"{os.fspath(path)}: mcap_ros2 stopped at {type(err).__name__}: "
                            f"{err}; kept the messages decoded before it")
    out: dict[str, TopicColumns] = {}
    for t, lt in times.items():
        if not lt:
            continue
        cols = {c_path: col for c_path, c in zip(requests[t].arrays, collectors[t], strict=True)
                if (col := c.column()) is not None}
        out[t] = join_parts(t, (schemas or {}).get(t, found_schema.get(t, "")), ENGINE,
                            [np.asarray(lt, dtype=np.int64)], [cols], firsts.get(t, {}))
    return out, warnings
