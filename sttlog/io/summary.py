"""What a log holds (topics, types, counts, rates, time span): the records every source
family fills (:func:`sttlog.io.families.summarize` dispatches to them)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sttlog.io.readinfo import ReadWarning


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

    ``notes`` say how it was obtained: a file without a summary, or cut short; ``warnings``:
    the caveats among them the reader must raise, typed (cut short, damaged). ``fmt``: the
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
    warnings: tuple[ReadWarning, ...] = ()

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
