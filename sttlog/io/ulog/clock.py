"""A ULog's clock: which samples are real, the span they cover, and UTC from the GPS.

PX4 stamps every message with ``timestamp``, us since boot (SITL with lockstep may use the
Unix time as its boot clock). A message stamped 0 was published before its module had a
time (an empty ``manual_control_setpoint``, a ``parameter_update`` at start): it is no
sample, so it counts in neither the span nor the decoded signals.

UTC: the GPS driver's ``time_utc_usec`` (``vehicle_gps_position``, and ``sensor_gps`` from
PX4 1.14) is the UTC time, us, of a fix taken at boot time ``timestamp +
timestamp_time_relative`` (the field is absent from some generations: then ``timestamp``).
Their difference, the median over the fixes with a UTC time, maps boot time onto UTC.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from datetime import UTC, datetime

import numpy as np

#: Topics with the GPS UTC time, in order of preference.
GPS_TOPICS: tuple[str, ...] = ("vehicle_gps_position", "sensor_gps")


def real(t: np.ndarray) -> np.ndarray:
    """Mask of the samples with a time (``timestamp`` > 0)."""
    return np.asarray(t) > 0


def span_us(data: Mapping[str, Mapping[str, np.ndarray]]) -> tuple[int, int] | None:
    """First and last real ``timestamp``, us, over every topic (None: no real sample)."""
    lo, hi = None, None
    for f in data.values():
        t = np.asarray(f.get("timestamp", np.zeros(0)), dtype=np.int64)
        t = t[real(t)]
        if len(t):
            lo = int(t.min()) if lo is None else min(lo, int(t.min()))
            hi = int(t.max()) if hi is None else max(hi, int(t.max()))
    return None if lo is None or hi is None else (lo, hi)


@dataclass(frozen=True)
class UtcReference:
    """Boot time -> UTC: ``utc_us = boot_us + offset_us``.

    ``topic``: where it came from; ``fixes``: the GPS messages with a UTC time;
    ``spread_us``: max - min of their offsets (a few ms: GPS latency and jitter).
    """

    topic: str
    offset_us: int
    fixes: int
    spread_us: int

    def iso(self, boot_us: int) -> str:
        """The UTC time of boot time ``boot_us`` as ISO 8601 (us, ``Z``); a time beyond the
        calendar (a damaged GPS time) as its number of us."""
        try:
            t = datetime.fromtimestamp((boot_us + self.offset_us) / 1e6, tz=UTC)
        except (OverflowError, ValueError, OSError):
            return f"{boot_us + self.offset_us} us since 1970 (beyond the calendar: damaged?)"
        return t.isoformat(timespec="microseconds").replace("+00:00", "Z")

    def describe(self, boot_us: int) -> str:
        """One line for ``sttlog info``."""
        return (f"{self.iso(boot_us)} (from {self.topic} time_utc_usec, {self.fixes} fixes, "
                f"offset spread {self.spread_us / 1000:.1f} ms)")


def utc_reference(data: Mapping[str, Mapping[str, np.ndarray]]) -> UtcReference | None:
    """Boot -> UTC offset from the first GPS topic with UTC times (None: no GPS time)."""
    for topic in GPS_TOPICS:
        f = data.get(topic)
        if f is None or "time_utc_usec" not in f:
            continue
        utc = np.asarray(f["time_utc_usec"], dtype=np.int64)
        boot = np.asarray(f["timestamp"], dtype=np.int64)
        if "timestamp_time_relative" in f:
            boot = boot + np.asarray(f["timestamp_time_relative"], dtype=np.int64)
        ok = (utc > 0) & real(f["timestamp"])
        if not np.any(ok):
            continue
        d = np.sort(utc[ok] - boot[ok])
        return UtcReference(topic, int(d[len(d) // 2]), int(ok.sum()), int(d[-1] - d[0]))
    return None
