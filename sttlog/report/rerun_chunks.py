"""Rerun chunks built straight from numpy arrays, many entities per call.

What the recording (:mod:`sttlog.report.recording`) sends is what ``rec.log(...,
static=True)`` and ``rec.send_columns`` would send -- the same entity paths, component
descriptors and Arrow types, one chunk per entity and kind (static, temporal) -- but
without their per-call conversion of archetypes, which dominated the recording of a
one-hour log (about a thousand calls for the legs' paths, 0.6 ms each). Each component
here is one Arrow array converted from numpy once; a chunk is made with
:meth:`rerun.chunk.Chunk.from_columns` (the columnar API ``send_columns`` uses; no
indexes: static) and they go out in few :meth:`~rerun.RecordingStream.send_chunks` calls
(:class:`Chunks`: whenever :data:`SEND_ROWS` temporal rows wait, so that Rerun's encoding
thread works while the next are made).

A series is converted and sent in pieces of :data:`MAX_ROWS` rows (no full-length copy
of a column); one of more than :data:`LONG_ROWS` rows (a 10-hour, 50 Hz log has 1.8 M per
column) with a blocking flush after each piece, so that Rerun's queue of chunks waiting
for the file holds no more than a piece: the file sink encodes about 12 M rows/s in one
thread, slower than they are made, and without the flushes the queue grew by 40 MB per
series of the 10-hour log.

Values: 1-D arrays are Rerun scalars (float64); (n, 2) arrays are 2D vectors (positions,
arrow vectors), float32 as Rerun stores them; strings stay strings.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from functools import cache

import numpy as np
import pyarrow as pa
import rerun as rr
from rerun.chunk import Chunk

#: Rows per chunk of a series: bounds the memory a piece needs while Rerun encodes it.
MAX_ROWS = 50_000
#: A series of more rows is flushed after each piece (a 10-hour log's 1.8 M rows would
#: otherwise wait in Rerun's queue); a shorter one is encoded while we convert the next.
LONG_ROWS = 400_000

#: Temporal rows that, once made, are sent at once.
SEND_ROWS = 20_000

#: A component of one entity: its descriptor and its values (numpy or Arrow).
Component = tuple[rr.ComponentDescriptor, np.ndarray | pa.Array]


#: Rows of a series: slice -> (times s, [(descriptor, values)]) of the rows kept.
Piece = Callable[[slice], tuple[np.ndarray, Sequence[Component]]]


@cache
def _vec2_type() -> pa.DataType:
    """Rerun's 2D vector (Position2D, Vector2D): two non-null float32."""
    return rr.components.Position2DBatch([[0.0, 0.0]]).as_arrow_array().type


@cache
def _strip_type() -> pa.DataType:
    """Rerun's LineStrip2D: a list of non-null 2D vectors."""
    return rr.components.LineStrip2DBatch([[[0.0, 0.0], [1.0, 1.0]]]).as_arrow_array().type


def vec2(xy: np.ndarray) -> pa.Array:
    """(n, 2) array -> n Arrow 2D vectors (float32, Rerun's Vec2D)."""
    flat = np.ascontiguousarray(xy, dtype=np.float32).reshape(-1)
    return pa.FixedSizeListArray.from_arrays(pa.array(flat), type=_vec2_type())


def line_strips(strips: Sequence[np.ndarray]) -> pa.Array:
    """(n_i, 2) arrays -> Rerun LineStrip2D values, one strip each."""
    offsets = np.cumsum([0, *[len(s) for s in strips]], dtype=np.int64).astype(np.int32)
    points = vec2(strips[0] if len(strips) == 1 else np.concatenate(strips))
    return pa.ListArray.from_arrays(pa.array(offsets), points, type=_strip_type())


def _arrow(values: np.ndarray | pa.Array) -> pa.Array:
    if isinstance(values, pa.Array):
        return values
    v = np.asarray(values)
    if v.ndim == 2:
        return vec2(v)
    if v.dtype.kind in "OUS":
        return pa.array(v.tolist(), pa.string())
    return pa.array(np.asarray(v, dtype=np.float64))


class _Rows(rr.ComponentColumn):
    """A component column whose rows (an Arrow list array) are already built."""

    def __init__(self, desc: rr.ComponentDescriptor, rows: pa.Array) -> None:
        self.descriptor = desc
        self._rows = rows

    def as_arrow_array(self) -> pa.Array:
        return self._rows


def _rows(values: pa.Array, offsets: np.ndarray) -> pa.Array:
    return pa.ListArray.from_arrays(pa.array(offsets), values)


def one_row(desc: rr.ComponentDescriptor, values: np.ndarray | pa.Array) -> rr.ComponentColumn:
    """All of ``values`` in one row of component ``desc`` (a static component)."""
    arr = _arrow(values)
    return _Rows(desc, _rows(arr, np.array([0, len(arr)], dtype=np.int32)))


def components(archetype: rr.AsComponents) -> list[rr.ComponentColumn]:
    """An archetype's components (Rerun's own conversion), each in one row: static
    components, converted once and reusable for any number of entities."""
    return [_Rows(b.component_descriptor(),
                  _rows(b.as_arrow_array(), np.array([0, len(b.as_arrow_array())],
                                                     dtype=np.int32)))
            for b in archetype.as_component_batches()]


class _Times:
    """A slice of a duration timeline already in Arrow (Rerun's TimeColumnLike)."""

    def __init__(self, timeline: str, times: pa.Array) -> None:
        self._timeline = timeline
        self._times = times

    def timeline_name(self) -> str:
        return self._timeline

    def as_arrow_array(self) -> pa.Array:
        return self._times


def _durations(t_s: np.ndarray) -> pa.Array:
    # as rr.TimeColumn(duration=seconds) converts them
    return pa.array((np.asarray(t_s, dtype=np.float64) * 1e9).astype("timedelta64[ns]"),
                    pa.duration("ns"))


class Paths:
    """Many paths converted together, as slices of one Arrow array: path i's line strip
    for a static row (:meth:`strip`), its points one per row (:meth:`points`) at its
    times (:meth:`times`).

    ``xy``: (N, 2) the points of all paths one after the other, ``lengths`` points per
    path; ``t_s`` (N,) their times, s; ``groups`` (offsets into the paths): strip row j
    holds the strips of paths ``groups[j]`` to ``groups[j + 1]`` (a band; by default one
    path per row)."""

    def __init__(self, xy: np.ndarray, lengths: Sequence[int],
                 t_s: np.ndarray | None = None,
                 groups: Sequence[int] | np.ndarray | None = None) -> None:
        self.offsets = np.concatenate([[0], np.cumsum(lengths, dtype=np.int64)]).astype(
            np.int32)
        if len(xy) != self.offsets[-1] or (t_s is not None and len(t_s) != len(xy)):
            raise ValueError(f"paths of {self.offsets[-1]} points in all: {len(xy)} given")
        pts = vec2(xy)
        strips = pa.ListArray.from_arrays(pa.array(self.offsets), pts, type=_strip_type())
        g = np.arange(len(lengths) + 1) if groups is None else np.asarray(groups)
        self._strip_rows = _rows(strips, g.astype(np.int32))
        self._point_rows = _rows(pts, np.arange(len(pts) + 1, dtype=np.int32))
        self._times = None if t_s is None else _durations(t_s)

    def strip(self, desc: rr.ComponentDescriptor, j: int) -> rr.ComponentColumn:
        """Row ``j``'s strips as a static component."""
        return _Rows(desc, self._strip_rows.slice(j, 1))

    def length(self, i: int) -> int:
        """Points of path ``i``."""
        return int(self.offsets[i + 1] - self.offsets[i])

    def points(self, desc: rr.ComponentDescriptor, i: int) -> rr.ComponentColumn:
        """Path ``i``'s points, one per row."""
        a, b = int(self.offsets[i]), int(self.offsets[i + 1])
        return _Rows(desc, self._point_rows.slice(a, b - a))

    def times(self, timeline: str, i: int) -> _Times:
        """Path ``i``'s times on ``timeline``."""
        if self._times is None:
            raise ValueError("these paths were given no times")
        a, b = int(self.offsets[i]), int(self.offsets[i + 1])
        return _Times(timeline, self._times.slice(a, b - a))


def unit_rows(desc: rr.ComponentDescriptor, values: Sequence[str]) -> list[rr.ComponentColumn]:
    """One static row of component ``desc`` per value (labels of many entities)."""
    rows = _rows(pa.array(list(values), pa.string()),
                 np.arange(len(values) + 1, dtype=np.int32))
    return [_Rows(desc, rows.slice(i, 1)) for i in range(len(values))]


class Chunks:
    """Chunks for one recording stream, sent in few calls: whenever :data:`SEND_ROWS`
    temporal rows are waiting (Rerun encodes them for the file while we make the next),
    and at :meth:`send`; a long series piece by piece (:meth:`columns`)."""

    def __init__(self, rec: rr.RecordingStream, max_rows: int = MAX_ROWS,
                 long_rows: int = LONG_ROWS) -> None:
        self.rec = rec
        self.max_rows = max(1, int(max_rows))
        self.long_rows = int(long_rows)
        self._pending: list[Chunk] = []
        self._rows = 0

    def static(self, path: str, columns: Iterable[rr.ComponentColumn]) -> None:
        """Static components of entity ``path`` (:func:`one_row`, :func:`style`), as
        ``rec.log(path, ..., static=True)``."""
        self._pending.append(Chunk.from_columns(path, [], columns))

    def columns(self, path: str, timeline: str, t_s: np.ndarray,
                columns: Sequence[Component]) -> None:
        """Rows at ``t_s`` (s, a duration timeline) of entity ``path``, one value of each
        component array (len(t_s) rows each) per row, as ``rec.send_columns(path,
        [rr.TimeColumn(timeline, duration=t_s)], ...)`` (:meth:`series` of arrays)."""
        t_s = np.asarray(t_s, dtype=np.float64)
        for _, v in columns:
            if len(v) != len(t_s):
                raise ValueError(f"{path}: a column of {len(v)} rows for {len(t_s)} times")
        self.series(path, timeline, len(t_s),
                    lambda sl: (t_s[sl], [(d, v[sl]) for d, v in columns]))

    def series(self, path: str, timeline: str, n: int, piece: Piece) -> None:
        """Entity ``path``'s rows made piece by piece: ``piece(rows)`` gives, for the slice
        ``rows`` of ``range(n)`` (at most ``max_rows`` long), the times (s) and component
        arrays of the rows it keeps (one value per row). Each piece is converted just
        before it is sent; a series of more than ``long_rows`` is flushed after each."""
        for a in range(0, n, self.max_rows):
            t_s, columns = piece(slice(a, min(n, a + self.max_rows)))
            k = len(t_s)
            if k:
                unit = np.arange(k + 1, dtype=np.int32)
                self._pending.append(Chunk.from_columns(
                    path, [_Times(timeline, _durations(t_s))],
                    [_Rows(d, _rows(_arrow(v), unit)) for d, v in columns]))
                self._rows += k
            if n > self.long_rows:
                self.flush()
            elif self._rows >= SEND_ROWS:
                self.send()

    def temporal(self, path: str, times: _Times, columns: Sequence[rr.ComponentColumn],
                 n: int) -> None:
        """``n`` rows of entity ``path`` at ``times`` (:meth:`Paths.times`), columns
        already in rows (:meth:`Paths.points`)."""
        self._pending.append(Chunk.from_columns(path, [times], columns))
        self._rows += n
        if self._rows >= SEND_ROWS:
            self.send()

    def send(self) -> None:
        """Send the chunks made so far, in one call."""
        if self._pending:
            self.rec.send_chunks(self._pending)
        self._pending, self._rows = [], 0

    def flush(self) -> None:
        """Send, and wait until the sinks have written everything sent."""
        self.send()
        self.rec.flush()
