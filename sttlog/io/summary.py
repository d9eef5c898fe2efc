"""What a log holds (topics, types, counts, rates, time span), from its MCAP summary.

Uses the ``mcap`` package: the summary section where there is one; a file without (cut
short, or written without a summary) is scanned record by record, and the summary says so.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from mcap.exceptions import McapError
from mcap.reader import breakup_chunk, make_reader
from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import StreamReader

from sttlog.errors import LogError
from sttlog.io.salvage import salvage_partial_chunk
from sttlog.io.source import ends_with_magic, resolve_files


@dataclass(frozen=True)
class ChannelInfo:
    """One topic of the log: ROS type, message count, mean rate over the log span (Hz)."""

    topic: str
    schema: str
    count: int
    rate_hz: float | None


@dataclass(frozen=True)
class LogSummary:
    """Topics and extent of a log (summed over split files).

    ``notes`` say how it was obtained: a file without a summary, or cut short. ``fmt``: the
    format (:mod:`sttlog.io.detect`), ``detected``: how it was recognised; ``extra``:
    format-specific facts (PX4 ULog: parameters read, the proposed rudder channel).
    """

    files: tuple[Path, ...]
    channels: tuple[ChannelInfo, ...]
    start_ns: int
    end_ns: int
    compression: tuple[str, ...]
    truncated: tuple[Path, ...]
    notes: tuple[str, ...]
    file_counts: tuple[dict[str, int], ...] = ()
    fmt: str = "mcap"
    detected: str = ""
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def duration(self) -> float:
        """Time span of the messages, s."""
        return max(self.end_ns - self.start_ns, 0) / 1e9

    @property
    def message_count(self) -> int:
        """Messages in the log."""
        return sum(c.count for c in self.channels)

    def schema_of(self, topic: str) -> str:
        """The ROS type of ``topic`` ('' if the topic is absent)."""
        return next((c.schema for c in self.channels if c.topic == topic), "")


@dataclass(frozen=True)
class _FileSummary:
    channels: dict[str, tuple[str, int]]
    start_ns: int
    end_ns: int
    compression: set[str]
    note: str | None
    truncated: bool


def _one(path: Path) -> _FileSummary:
    summary = None
    try:
        with open(path, "rb") as fh:
            summary = make_reader(fh).get_summary()
    except (McapError, ValueError, OSError, EOFError):
        summary = None
    truncated = not ends_with_magic(path)
    if summary is not None and summary.statistics is not None:
        st = summary.statistics
        chans = {}
        for cid, ch in summary.channels.items():
            sch = summary.schemas.get(ch.schema_id)
            prev = chans.get(ch.topic, ("", 0))
            chans[ch.topic] = (sch.name if sch else "",
                               prev[1] + st.channel_message_counts.get(cid, 0))
        comp = {ci.compression or "none" for ci in summary.chunk_indexes}
        return _FileSummary(chans, st.message_start_time, st.message_end_time, comp, None,
                            truncated)
    chans, start, end, comp, complete = _scan(path)
    why = "cut short (no summary, no end magic)" if truncated or not complete \
        else "written without a summary"
    note = (f"{path.name}: {why}; scanned front to back, counting the messages of the "
            f"complete chunks ({sum(n for _, n in chans.values())})")
    cut = salvage_partial_chunk(path) if truncated or not complete else None
    if cut is not None and cut.messages:
        note += (f"; the chunk cut at byte {cut.offset} holds {len(cut.messages)} more "
                 "complete messages (read too)")
    return _FileSummary(chans, start, end, comp or {"none"}, note, truncated or not complete)


def _scan(path: Path) -> tuple[dict[str, tuple[str, int]], int, int, set[str], bool]:
    """Count messages per topic by reading every record (no summary needed, no decoding).

    Returns (topic -> (type, count), first and last log time ns, chunk compressions, whether
    the scan reached the end of the file cleanly).
    """
    schemas: dict[int, str] = {}
    topic_of: dict[int, str] = {}
    counts: dict[int, int] = {}
    comp: set[str] = set()
    start, end = 2**63 - 1, 0
    complete = True

    def take(rec: object) -> None:
        nonlocal start, end
        if isinstance(rec, Message):
            counts[rec.channel_id] = counts.get(rec.channel_id, 0) + 1
            start, end = min(start, rec.log_time), max(end, rec.log_time)
        elif isinstance(rec, Schema):
            schemas[rec.id] = rec.name
        elif isinstance(rec, Channel):
            topic_of[rec.id] = rec.topic
            schemas.setdefault(-rec.id - 1, "")
            counts.setdefault(rec.id, 0)
            chan_schema[rec.id] = rec.schema_id

    chan_schema: dict[int, int] = {}
    with open(path, "rb") as fh:
        try:
            for rec in StreamReader(fh, emit_chunks=True).records:
                if isinstance(rec, Chunk):
                    comp.add(rec.compression or "none")
                    for inner in breakup_chunk(rec):
                        take(inner)
                else:
                    take(rec)
        except Exception:  # cut short or corrupt tail: keep what was complete
            complete = False
    out: dict[str, tuple[str, int]] = {}
    for cid, topic in topic_of.items():
        prev = out.get(topic, ("", 0))
        out[topic] = (schemas.get(chan_schema.get(cid, -1), ""), prev[1] + counts.get(cid, 0))
    if end == 0:
        start = 0
    return out, start, end, comp, complete


def summarize(path: str | os.PathLike[str]) -> LogSummary:
    """Summarize a log of any supported format, detected from its content.

    MCAP file or rosbag2 MCAP folder (:func:`resolve_files`), ROS 1 bag, rosbag2 sqlite3
    (.db3 file or folder), PX4 ULog.

    Raises
    ------
    LogError
        Unsupported or unreadable format (names what was expected), damaged file.
    """
    from sttlog.io.detect import MCAP, ULOG, detect

    det = detect(path)
    if det.fmt == ULOG:
        from sttlog.io.ulog_source import summarize_ulog

        s = summarize_ulog(det.path)
    elif det.fmt != MCAP:
        from sttlog.io.rosbags_source import summarize_rosbags

        s = summarize_rosbags(det.path, det.fmt)
    else:
        s = summarize_mcap(path)
    if s.message_count == 0 and s.truncated:
        raise LogError(f"{path}: a {det.name} with no complete message (damaged or cut short "
                       f"near its start); notes: {'; '.join(s.notes) or 'none'}")
    return replace(s, fmt=det.fmt, detected=det.how)


def summarize_mcap(path: str | os.PathLike[str]) -> LogSummary:
    """Summarize a .mcap file or rosbag2 folder (see :func:`resolve_files`)."""
    files = resolve_files(path)
    parts = [_one(f) for f in files]
    counts: dict[str, list] = {}
    for p in parts:
        for topic, (schema, n) in p.channels.items():
            if topic in counts and counts[topic][0] != schema:
                raise LogError(f"topic {topic} changes type between split files: "
                               f"{counts[topic][0]} then {schema}")
            counts.setdefault(topic, [schema, 0])[1] += n
    starts = [p.start_ns for p in parts if p.end_ns > 0]
    ends = [p.end_ns for p in parts if p.end_ns > 0]
    start, end = (min(starts), max(ends)) if starts else (0, 0)
    span = (end - start) / 1e9
    channels = tuple(
        ChannelInfo(t, s, n, (n - 1) / span if span > 0 and n > 1 else None)
        for t, (s, n) in sorted(counts.items())
    )
    return LogSummary(
        files=files, channels=channels, start_ns=start, end_ns=end,
        compression=tuple(sorted(set().union(*(p.compression for p in parts)))),
        truncated=tuple(f for f, p in zip(files, parts, strict=True) if p.truncated),
        notes=tuple(p.note for p in parts if p.note),
        file_counts=tuple({t: n for t, (_, n) in p.channels.items()} for p in parts),
    )
