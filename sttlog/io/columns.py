"""Decoded topics as numpy columns: the record every decoding engine hands the role adapters.

A field is named by its path in the message, dots between levels: ``pose.pose.position.x``.
``[]`` after a segment walks into a variable-length list of structs:
``poses[].pose.position.x`` gives one value per pose of every message (a :class:`Ragged`).
A leaf that is an array (``control``, ``q``) is a :class:`Ragged` too.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sttlog.errors import LogError


@dataclass(frozen=True)
class Ragged:
    """Per-message arrays: message i holds ``values[offsets[i]:offsets[i + 1]]``."""

    values: np.ndarray
    offsets: np.ndarray

    def __len__(self) -> int:
        return len(self.offsets) - 1

    def row(self, i: int) -> np.ndarray:
        """The values of message ``i`` (negative indices count from the end)."""
        i = range(len(self))[i]
        return self.values[self.offsets[i] : self.offsets[i + 1]]

    def uniform(self, name: str = "array") -> np.ndarray:
        """The values as an (n_messages, width) array; LogError if the widths differ."""
        widths = np.diff(self.offsets)
        if len(widths) == 0:
            return self.values.reshape(0, 0)
        if np.any(widths != widths[0]):
            raise LogError(f"{name}: messages carry arrays of different lengths")
        return self.values[self.offsets[0] : self.offsets[-1]].reshape(len(widths), widths[0])

    @staticmethod
    def concat(parts: Sequence[Ragged]) -> Ragged:
        """Join the messages of several Ragged in order."""
        if not parts:
            return Ragged(np.zeros(0), np.zeros(1, dtype=np.int64))
        vals, offs, base = [], [np.zeros(1, dtype=np.int64)], 0
        for p in parts:
            o = np.asarray(p.offsets, dtype=np.int64)
            vals.append(p.values[o[0] : o[-1]])
            offs.append(o[1:] - o[0] + base)
            base += int(o[-1] - o[0])
        return Ragged(np.concatenate(vals), np.concatenate(offs))

    def take(self, order: np.ndarray) -> Ragged:
        """Messages reordered by the integer index array ``order``."""
        rows = [self.row(int(i)) for i in order]
        offs = np.concatenate([[0], np.cumsum([len(r) for r in rows])]).astype(np.int64)
        vals = np.concatenate(rows) if rows else self.values[:0]
        return Ragged(vals, offs)


Column = np.ndarray | Ragged


@dataclass(frozen=True)
class FieldRequest:
    """What to decode from one topic.

    ``arrays``: field paths wanted for every message; ``first``: field paths wanted from the
    first message only (frame ids and other strings that do not change).
    """

    arrays: tuple[str, ...]
    first: tuple[str, ...] = ()


@dataclass(frozen=True)
class TopicColumns:
    """One decoded topic, messages in log-time order.

    Attributes
    ----------
    topic, schema : str
        Topic name and ROS type (``pkg/msg/Type``).
    log_time : numpy.ndarray
        int64 MCAP log times, ns since the Unix epoch.
    arrays : Mapping[str, Column]
        The requested per-message fields.
    first : Mapping[str, Any]
        The requested first-message values (None when the topic is empty).
    engine : str
        Which decoder produced it.
    """

    topic: str
    schema: str
    log_time: np.ndarray
    arrays: Mapping[str, Column]
    first: Mapping[str, Any] = field(default_factory=dict)
    engine: str = ""

    def __len__(self) -> int:
        return len(self.log_time)

    def get(self, path: str) -> Column:
        """The column ``path``; LogError naming the fields there are if it is absent."""
        try:
            return self.arrays[path]
        except KeyError:
            raise LogError(
                f"{self.topic} ({self.schema}) has no field {path!r}; decoded: "
                f"{sorted(self.arrays)}"
            ) from None

    def has(self, path: str) -> bool:
        """Whether the field was decoded (exists in this topic's schema)."""
        return path in self.arrays

    def within(self, lo_ns: int, hi_ns: int) -> TopicColumns:
        """The messages logged from ``lo_ns`` to ``hi_ns`` (both included)."""
        keep = (self.log_time >= lo_ns) & (self.log_time <= hi_ns)
        if keep.all():
            return self
        idx = np.flatnonzero(keep)
        arrays = {k: (v.take(idx) if isinstance(v, Ragged) else v[idx])
                  for k, v in self.arrays.items()}
        return TopicColumns(self.topic, self.schema, self.log_time[idx], arrays, self.first,
                            self.engine)

    def sorted_by_time(self) -> TopicColumns:
        """The same topic with messages sorted by log time (stable)."""
        if len(self.log_time) < 2 or np.all(np.diff(self.log_time) >= 0):
            return self
        order = np.argsort(self.log_time, kind="stable")
        arrays = {k: (v.take(order) if isinstance(v, Ragged) else v[order])
                  for k, v in self.arrays.items()}
        return TopicColumns(self.topic, self.schema, self.log_time[order], arrays,
                            self.first, self.engine)


def join_parts(
    topic: str, schema: str, engine: str, times: Sequence[np.ndarray],
    parts: Sequence[Mapping[str, Column]], first: dict[str, Any],
) -> TopicColumns:
    """Concatenate per-chunk columns of one topic into one TopicColumns (time-sorted)."""
    arrays: dict[str, Column] = {}
    keys = [k for k in (parts[0] if parts else {}) if all(k in p for p in parts)]
    for k in keys:
        vals = [p[k] for p in parts]
        ragged = [v for v in vals if isinstance(v, Ragged)]
        dense = [v for v in vals if not isinstance(v, Ragged)]
        if ragged and dense:
            raise LogError(f"{topic} {k}: variable-length in some parts of the log, fixed in "
                           "others")
        if ragged:
            arrays[k] = Ragged.concat(ragged)
        else:  # one part (one file, one decode): as it is, no copy
            arrays[k] = dense[0] if len(dense) == 1 else np.concatenate(dense)
    lt = (times[0] if len(times) == 1 else np.concatenate(times)) if times else \
        np.zeros(0, dtype=np.int64)
    return TopicColumns(topic, schema, lt.astype(np.int64, copy=False), arrays, first,
                        engine).sorted_by_time()
