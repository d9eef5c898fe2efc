"""The rerun adapter: every use of rerun-sdk in sttlog is in this module.

rerun's Rust MCAP reader (``rerun.chunk.McapReader``, rerun-sdk 0.41) decodes ROS 2 CDR by
reflection on the schema records and hands back Arrow record batches: one row per message,
the message as a struct column. Fields go to numpy per chunk, without a per-message Python
loop. Its API is young (rerun-sdk is pinned to a minor version in pyproject.toml).
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
import pyarrow as pa

# The Rust reader logs its own WARN/ERROR lines (with terminal colours) for what sttlog says
# once in one line (a file cut short, a damaged chunk): silenced unless RUST_LOG is set.
os.environ.setdefault("RUST_LOG", "off")
import rerun.chunk as rrc

from sttlog.io.columns import Column, FieldRequest, Ragged, TopicColumns, join_parts
from sttlog.jit import available_workers

ENGINE = "rerun McapReader (ros2_reflection)"


class EngineError(Exception):
    """The Rust reader could not read the file; the caller falls back to mcap_ros2."""


@dataclass(frozen=True)
class RecoveredChannel:
    """A channel as the Rust reader sees it (used when a file has no summary)."""

    topic: str
    schema: str
    count: int
    rate_hz: float | None


@dataclass(frozen=True)
class RecoveredInfo:
    """File facts from the Rust reader; ``reconstructed`` when the summary had to be rebuilt."""

    channels: tuple[RecoveredChannel, ...]
    start_ns: int
    end_ns: int
    reconstructed: bool
    compression: tuple[str, ...]


def file_info(path: str | os.PathLike[str]) -> RecoveredInfo:
    """Channels, counts and time span of one .mcap file, recovering a missing summary."""
    try:
        info = rrc.McapReader(str(path), decoders=["ros2_reflection"], recover=True).info()
    except Exception as err:  # the Rust side raises ValueError/OSError/RuntimeError
        raise EngineError(str(err)) from err
    chans = tuple(
        RecoveredChannel(
            c.topic, c.schema.name if c.schema is not None else "", int(c.message_count or 0),
            float(c.frequency_hz[0]) if c.frequency_hz else None,
        )
        for c in info.channels
    )
    return RecoveredInfo(
        chans, int(info.message_start_time_ns or 0), int(info.message_end_time_ns or 0),
        info.summary_source != "embedded", tuple(c.codec for c in info.compression),
    )


def _child(arr: Any, name: str, cache: dict[str, Any], key: str) -> Any:
    """``arr.field(name)`` memoised under ``key`` (the path so far) for this chunk."""
    got = cache.get(key)
    if got is None:
        typ = arr.type
        if not pa.types.is_struct(typ) or typ.get_field_index(name) < 0:
            return None
        got = cache[key] = arr.field(name)
    return got


def _walk(msgs: Any, path: str, cache: dict[str, Any]) -> Column | None:
    """Follow ``path`` into the struct array ``msgs``; None if a field is absent.

    ``cache`` holds the child arrays already reached in this chunk (shared prefixes such as
    ``pose.pose`` are walked once).
    """
    offsets: np.ndarray | None = None
    arr = msgs
    key = ""
    for seg in path.split("."):
        is_list = seg.endswith("[]")
        name = seg[:-2] if is_list else seg
        key = f"{key}.{seg}"
        arr = _child(arr, name, cache, key)
        if arr is None:
            return None
        if is_list:
            if offsets is not None:
                raise ValueError(f"{path}: only one [] level is supported")
            o = arr.offsets.to_numpy()
            offsets = (o - o[0]).astype(np.int64)
            flat_key = key + "#flat"
            if flat_key not in cache:
                cache[flat_key] = arr.flatten()
            arr = cache[flat_key]
    typ = arr.type
    if pa.types.is_list(typ) or pa.types.is_fixed_size_list(typ) or pa.types.is_large_list(typ):
        if offsets is not None:
            raise ValueError(f"{path}: an array inside a list is not supported")
        o = arr.offsets.to_numpy()
        return Ragged(arr.flatten().to_numpy(zero_copy_only=False),
                      (o - o[0]).astype(np.int64))
    values = arr.to_numpy(zero_copy_only=False)
    return Ragged(values, offsets) if offsets is not None else values


def _entity_key(name: str) -> str:
    return re.sub(r"\\(.)", r"\1", name).lstrip("/")


def _ns(col: Any) -> np.ndarray:
    """An Arrow timestamp[ns] column as int64 ns (zero-copy where there are no nulls)."""
    if col.null_count == 0:
        return col.to_numpy().view(np.int64)
    return col.cast(pa.int64()).to_numpy(zero_copy_only=False)


def _first(arr: Any, path: str) -> Any:
    for seg in path.split("."):
        if not pa.types.is_struct(arr.type) or arr.type.get_field_index(seg) < 0:
            return None
        arr = arr.field(seg)
    return arr[0].as_py() if len(arr) else None


def decode(
    path: str | os.PathLike[str], requests: Mapping[str, FieldRequest],
    schemas: Mapping[str, str],
) -> dict[str, TopicColumns]:
    """Decode the requested fields of the requested topics of one .mcap file.

    Parameters
    ----------
    path : path-like
        One .mcap file (may be truncated or lack its summary).
    requests : mapping topic -> FieldRequest
    schemas : mapping topic -> ROS type name, for the records returned.

    Returns
    -------
    dict topic -> TopicColumns
        Only topics that produced decoded rows; a topic missing here was not decodable by
        reflection (or had no messages) and is for the caller to retry with mcap_ros2.

    Raises
    ------
    EngineError
        If the Rust reader cannot open or scan the file.
    """
    regex = ["^" + re.escape(t) + "$" for t in requests]
    # rerun names a chunk by an entity path: the topic with a leading "/" and special
    # characters backslash-escaped; map it back to the topic
    by_key = {_entity_key(t): t for t in requests}
    try:
        slices = _time_slices(path)
        if len(slices) == 1:
            results = [_scan(path, regex, by_key, requests, None)]
        else:  # the Rust reader releases the GIL while it decodes: one thread per slice
            with ThreadPoolExecutor(len(slices)) as pool:
                results = list(pool.map(
                    lambda sl: _scan(path, regex, by_key, requests, sl), slices))
    except EngineError:
        raise
    except Exception as err:
        raise EngineError(f"{type(err).__name__}: {err}") from err
    out = {}
    for t in requests:
        got = [r for r in results if t in r[0]]  # slices in time order
        if not got:
            continue
        times = [a for r in got for a in r[0][t]]
        parts = [c for r in got for c in r[1][t]]
        first = next((r[2][t] for r in got if t in r[2]), dict.fromkeys(requests[t].first))
        out[t] = join_parts(t, schemas.get(t, ""), ENGINE, times, parts, first)
    return out


#: Files at least this big (bytes) with an embedded summary are decoded in parallel slices.
PARALLEL_MIN_BYTES = 8 << 20


def _time_slices(path: str | os.PathLike[str]) -> list[tuple[int, int] | None]:
    """Half-open log-time ranges [start, end) to decode concurrently ([None]: the whole file).

    Only for large files whose summary is embedded (the chunk index makes a slice cheap).
    """
    workers = min(available_workers(), 4)
    if workers < 2 or os.path.getsize(path) < PARALLEL_MIN_BYTES:
        return [None]
    reader = rrc.McapReader(str(path), decoders=["ros2_reflection"], recover=True)
    if reader.info().summary_source != "embedded":
        return [None]
    lo, hi = reader.time_bounds()
    edges = [lo + (hi + 1 - lo) * i // workers for i in range(workers + 1)]
    return [(edges[i], edges[i + 1]) for i in range(workers)]


Scan = tuple[dict[str, list[np.ndarray]], dict[str, list[dict[str, Column]]],
             dict[str, dict[str, Any]]]


def _scan(path: str | os.PathLike[str], regex: list[str], by_key: dict[str, str],
          requests: Mapping[str, FieldRequest], window: tuple[int, int] | None) -> Scan:
    """Decode the chunks of one log-time window: per topic, log times and field columns."""
    times: dict[str, list[np.ndarray]] = {}
    parts: dict[str, list[dict[str, Column]]] = {}
    firsts: dict[str, dict[str, Any]] = {}
    kw: dict[str, Any] = ({} if window is None
                          else {"start_time_ns": window[0], "end_time_ns": window[1]})
    reader = rrc.McapReader(str(path), decoders=["ros2_reflection"],
                            include_topic_regex=regex, recover=True, **kw)
    topic_of: dict[str, str | None] = {}
    for chunk in reader.stream():
        ep = chunk.entity_path
        if ep not in topic_of:
            topic_of[ep] = by_key.get(_entity_key(ep))
        topic = topic_of[ep]
        if topic is None:
            continue
        req = requests[topic]
        rb = chunk.to_record_batch()
        names = rb.schema.names
        msg_cols = [n for n in names if n.endswith(":message")]
        if not msg_cols or "message_log_time" not in names:
            continue
        msgs = rb.column(msg_cols[0]).flatten()
        if len(msgs) != rb.num_rows:
            raise EngineError(f"{topic}: rows do not hold one message each")
        cols: dict[str, Column] = {}
        cache: dict[str, Any] = {}
        for fpath in req.arrays:
            col = _walk(msgs, fpath, cache)
            if col is not None:
                cols[fpath] = col
        times.setdefault(topic, []).append(_ns(rb.column("message_log_time")))
        parts.setdefault(topic, []).append(cols)
        if topic not in firsts and len(msgs):
            firsts[topic] = {f: _first(msgs, f) for f in req.first}
    return times, parts, firsts
