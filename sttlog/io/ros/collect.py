"""Deserialised ROS messages (any decoder: mcap_ros2, rosbags) -> TopicColumns.

One field collector per requested path; ``a.b[].c`` paths gather a list field into a
:class:`~sttlog.io.columns.Ragged` column.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from sttlog.io.columns import Column, FieldRequest, Ragged, TopicColumns, join_parts

MISSING = object()


def get_path(obj: Any, names: list[str]) -> Any:
    """``obj.names[0].names[1]...``, or :data:`MISSING` where a name is absent."""
    for n in names:
        obj = getattr(obj, n, MISSING)
        if obj is MISSING:
            return MISSING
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
        obj = get_path(msg, self.head)
        if obj is MISSING:
            self.missing = True
            return
        if self.is_list:
            items = [get_path(o, self.tail) for o in obj]
            if any(i is MISSING for i in items):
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
                v = get_path(msg, f.split("."))
                firsts[topic][f] = None if v is MISSING else v
    out: dict[str, TopicColumns] = {}
    for t, lt in times.items():
        if lt:
            cols = {p: col for p, c in zip(requests[t].arrays, collectors[t], strict=True)
                    if (col := c.column()) is not None}
            out[t] = join_parts(t, schemas.get(t) or found.get(t, ""), engine,
                                [np.asarray(lt, dtype=np.int64)], [cols], firsts.get(t, {}))
    return out
