"""What a log holds (topics, types, counts, rates, time span), from its MCAP summary.

Uses the ``mcap`` package's summary section; a file without one (cut short, or written
without a summary) is scanned by the Rust reader instead, and the summary says so.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from mcap.exceptions import McapError
from mcap.reader import make_reader

from sttlog.errors import LogError
from sttlog.io import rerun_mcap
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

    ``notes`` say how it was obtained: a file without a summary, or cut short.
    """

    files: tuple[Path, ...]
    channels: tuple[ChannelInfo, ...]
    start_ns: int
    end_ns: int
    compression: tuple[str, ...]
    truncated: tuple[Path, ...]
    notes: tuple[str, ...]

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
    try:
        info = rerun_mcap.file_info(path)
    except rerun_mcap.EngineError as err:
        raise LogError(f"{path}: cannot read the MCAP file: {err}") from err
    chans = {}
    for c in info.channels:
        prev = chans.get(c.topic, ("", 0))
        chans[c.topic] = (c.schema, prev[1] + c.count)
    why = "cut short (no summary, no end magic)" if truncated else "written without a summary"
    note = (f"{path.name}: {why}; scanned front to back, counting the complete messages "
            f"({sum(n for _, n in chans.values())})")
    return _FileSummary(chans, info.start_ns, info.end_ns, set(info.compression) or {"none"},
                        note, truncated)


def summarize(path: str | os.PathLike[str]) -> LogSummary:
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
    )
