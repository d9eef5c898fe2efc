"""FlightLog: the one time-aligned flight table every later stage starts from.

Frame: the paper's (x north, y east, psi clockwise from north), SI units, radians,
time t in seconds from the first sample of the log.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

#: Columns every FlightLog.table carries (NaN where a signal is missing or in a gap).
COLUMNS: tuple[str, ...] = (
    "t",  # s, uniform time base
    "x",  # m, north
    "y",  # m, east
    "psi",  # rad, heading clockwise from north, unwrapped
    "vx",  # m/s, ground velocity north
    "vy",  # m/s, ground velocity east
    "wx",  # m/s, wind north (air mass velocity over ground)
    "wy",  # m/s, wind east
    "airspeed",  # m/s
    "delta_r",  # rad, side-force surface deflection
    "r",  # rad/s, yaw rate psi_dot (measured where logged, else derived)
)


@dataclass(frozen=True)
class FlightLog:
    """A flight on one uniform time base.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per sample with at least the columns in :data:`COLUMNS`.
    waypoints : numpy.ndarray
        (N, 2) array of waypoint positions (x north, y east), m; may be empty (0, 2).
    meta : dict
        Source topics and types, rates, time base used, frame decisions, warnings. From
        :func:`sttlog.io.read_flightlog`: ``source``, ``files``, ``engine``, ``roles`` (per
        role: ``topic``, ``type``, ``how``, ``messages``, ``rate_hz``, ``clock``, ``engine``,
        ``notes``), ``time_base`` (``t0_unix_ns``, ``rate_hz``, ``clock``), ``derived``,
        ``nan_rows``, ``decoding``, ``summary_notes``, ``warnings``, ``messages_decoded``.
        From :meth:`sttlog.sim.SimResult.flightlog`: ``source``, ``rate_hz``, ``truth``.
    """

    table: pd.DataFrame
    waypoints: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        missing = [c for c in COLUMNS if c not in self.table.columns]
        if missing:
            raise ValueError(f"FlightLog.table lacks columns {missing}")
        wp = np.asarray(self.waypoints, dtype=float).reshape(-1, 2)
        object.__setattr__(self, "waypoints", wp)

    @property
    def duration(self) -> float:
        """Time span of the table, s."""
        t = self.table["t"].to_numpy()
        return float(t[-1] - t[0]) if len(t) else 0.0
