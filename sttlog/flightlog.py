"""FlightLog: the one time-aligned flight table every later stage starts from.

Frame: the paper's (x north, y east, psi clockwise from north), SI units, radians,
time t in seconds from the first sample of the log.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from sttlog.io.readinfo import ReadInfo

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
    read : sttlog.io.readinfo.ReadInfo
        How the log was read: source, files, format, decoder, the topic of each role, time
        base, frames, the columns derived where no topic gave them, NaN counts, decoding
        notes and typed warnings (:func:`sttlog.io.read_flightlog`); for a simulated flight
        also its truth (:meth:`sttlog.sim.SimResult.flightlog`). Default: a table built in
        memory (:meth:`~sttlog.io.readinfo.ReadInfo.in_memory`).
    """

    table: pd.DataFrame
    waypoints: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    read: ReadInfo = field(default_factory=ReadInfo.in_memory)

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
