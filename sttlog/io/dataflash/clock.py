"""DataFlash time: ``TimeUS`` is microseconds since boot; UTC comes from the GPS messages.

A GPS message with a fix carries the GPS week ``GWk`` and the milliseconds into the week
``GMS`` at its ``TimeUS``: UTC = GPS epoch (1980-01-06) + GWk weeks + GMS ms - (GPS - UTC
leap seconds), so the UTC of boot is that minus TimeUS. The median over the fixes is taken;
it is good to the receiver's reporting lag (tens of ms), as every DataFlash tool's is.
"""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass

import numpy as np

from sttlog.io.dataflash.records import DataFlashLog

GPS_EPOCH_UNIX = 315_964_800  # 1980-01-06T00:00:00Z, s
WEEK_S = 604_800
#: (first UTC second it applies from, GPS - UTC in s): the leap seconds since 2012.
LEAP_SECONDS: tuple[tuple[int, int], ...] = (
    (1_341_100_800, 16),  # 2012-07-01
    (1_435_708_800, 17),  # 2015-07-01
    (1_483_228_800, 18),  # 2017-01-01
)


@dataclass(frozen=True)
class BootClock:
    """When the autopilot booted: ``boot_unix_s`` (UTC of TimeUS = 0; None if the log has
    no GPS time) and ``how`` it was found (for ``sttlog info`` and meta)."""

    boot_unix_s: float | None
    how: str

    @property
    def boot_utc(self) -> str | None:
        """The boot time as ISO 8601 UTC, ms."""
        if self.boot_unix_s is None:
            return None
        t = dt.datetime.fromtimestamp(self.boot_unix_s, tz=dt.UTC)
        return t.isoformat(timespec="milliseconds").replace("+00:00", "Z")


def gps_to_unix(week: np.ndarray, week_ms: np.ndarray) -> np.ndarray:
    """GPS week and milliseconds of week -> Unix time (UTC), s, with the leap seconds of
    :data:`LEAP_SECONDS` (GPS time before 2012-07-01 is taken with 16 s)."""
    gps = GPS_EPOCH_UNIX + np.asarray(week, float) * WEEK_S + np.asarray(week_ms, float) / 1e3
    leap = np.full(gps.shape, float(LEAP_SECONDS[0][1]))
    for start, n in LEAP_SECONDS:
        leap = np.where(gps - n >= start, float(n), leap)
    return gps - leap


def boot_clock(log: DataFlashLog) -> BootClock:
    """The UTC of boot from the log's GPS messages (``GWk`` > 0), or why there is none."""
    if not (log.has("GPS", "GWk") and log.has("GPS", "GMS")):
        return BootClock(None, "no GPS message with GWk/GMS in the log: times are since boot")
    week = log.raw("GPS", "GWk").astype(np.int64)
    ms = log.raw("GPS", "GMS").astype(np.int64)
    tus = log.time_us("GPS")
    ok = week > 0
    if not np.any(ok):
        return BootClock(None, "GPS never reported a time (GWk = 0): times are since boot")
    unix = gps_to_unix(week[ok], ms[ok])
    leap = round(float(np.median(GPS_EPOCH_UNIX + week[ok] * WEEK_S + ms[ok] / 1e3 - unix)))
    return BootClock(float(np.median(unix - tus[ok] / 1e6)),
                     f"GPS GWk/GMS at TimeUS, median over {int(ok.sum())} fixes, GPS - UTC = "
                     f"{leap} s")
