"""Simulator outputs: truth and measured signals, waypoint passes, and the FlightLog view."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import pandas as pd

from sttlog.flightlog import COLUMNS, FlightLog
from sttlog.io.readinfo import SIMULATED, ReadInfo, SimInfo, TimeBase
from sttlog.sim.config import SimConfig


@dataclass(frozen=True)
class SimSignals:
    """Signals on the output time base, paper frame, SI units (arrays of one length).

    ``t`` s from the first sample; ``x, y`` m (north, east); ``psi`` rad clockwise from north,
    continuous (not wrapped); ``vx, vy`` ground velocity m/s; ``wx, wy`` wind m/s;
    ``airspeed`` m/s; ``delta_r`` rad; ``r`` yaw rate rad/s.
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    wx: np.ndarray
    wy: np.ndarray
    airspeed: np.ndarray
    delta_r: np.ndarray
    r: np.ndarray

    def table(self) -> pd.DataFrame:
        """The signals as a DataFrame with the FlightLog :data:`COLUMNS`."""
        return pd.DataFrame({c: np.asarray(getattr(self, c), dtype=float) for c in COLUMNS})


@dataclass(frozen=True)
class WaypointPass:
    """Closest approach to waypoint ``index`` (into the mission) at time ``t`` s, ``distance`` m.

    The first waypoint is the start: passed at t = 0, distance 0.
    """

    index: int
    t: float
    distance: float


@dataclass(frozen=True)
class SimResult:
    """One simulated flight.

    Attributes
    ----------
    config : SimConfig
    truth : SimSignals
        Noise-free states (wind includes the gusts).
    measured : SimSignals
        ``truth`` plus the sensor noise of ``config.noise``.
    delta_cmd : numpy.ndarray
        Commanded deflection before the actuator lag, rad.
    passes : tuple of WaypointPass
        Waypoints passed, in order.
    """

    config: SimConfig
    truth: SimSignals
    measured: SimSignals
    delta_cmd: np.ndarray
    passes: tuple[WaypointPass, ...]

    @property
    def waypoints(self) -> np.ndarray:
        """(N, 2) mission waypoints (x north, y east), m."""
        return np.asarray(self.config.waypoints, dtype=float).reshape(-1, 2)

    def flightlog(self, truth: bool = False, *, wind: bool = True,
                  airspeed: bool = True) -> FlightLog:
        """The measured (or, with ``truth=True``, the noise-free) signals as a FlightLog.

        In memory, without MCAP: what reading the written log gives, up to the wind topic
        being written at ``config.wind_rate_hz`` and float rounding. Its ``read`` record
        says source "simulated", the simulation's rate and t0, no derived column (every
        signal, the yaw rate included, is simulated) and holds the truth.

        ``wind=False`` leaves the wind topic out (wx, wy NaN: a log whose autopilot logs no
        wind estimate), ``airspeed=False`` the airspeed topic (airspeed NaN).
        """
        table = (self.truth if truth else self.measured).table()
        if not wind:
            table["wx"] = np.nan
            table["wy"] = np.nan
        if not airspeed:
            table["airspeed"] = np.nan
        c = self.config
        info = ReadInfo(
            source="simulated", format=SIMULATED, format_name="simulator (in memory)",
            decoder="none",
            time_base=TimeBase(t0_unix_ns=round(c.t0 * 1e9), rate_hz=c.rate_hz,
                               clock="simulation clock",
                               rule=f"simulation clock, samples at {c.rate_hz:g} Hz"),
            frames="paper: x north, y east, psi clockwise from north",
            nan_rows={str(k): int(v) for k, v in table.isna().sum().items() if v},
            sim=SimInfo(signals="truth" if truth else "measured", truth=self.truth_dict()),
        )
        return FlightLog(table=table, waypoints=self.waypoints, read=info)

    def truth_dict(self) -> dict[str, Any]:
        """JSON-ready description of what was simulated (coefficients, wind, noise, ...)."""
        c = self.config
        m = c.model
        return {
            "model": {
                "airspeed": m.airspeed,
                "a_psi": m.a_psi,
                "a_beta": m.a_beta,
                "delta_max": m.delta_max,
                "rho": m.rho,
                "units": "airspeed m/s, a_psi 1/s, a_beta rad/rad, delta_max rad, rho m",
            },
            "wind": {"wx": c.wind[0], "wy": c.wind[1], "gust_std": c.gust_std,
                     "gust_tau": c.gust_tau, "step": list(c.wind_step),
                     "step_t": c.wind_step_t,
                     "frame": "paper: wx north, wy east, m/s; gusts first-order Gauss-Markov"},
            "lag_tau": c.lag_tau,
            "noise": asdict(c.noise),
            "waypoints": [list(p) for p in c.waypoints],
            "passes": [asdict(p) for p in self.passes],
            "acceptance_radius": c.acceptance_radius,
            "duration": float(self.truth.t[-1]) if len(self.truth.t) else 0.0,
            "cyclic_mission": c.duration is not None,
            "rate_hz": c.rate_hz,
            "sim_hz": c.sim_hz,
            "wind_rate_hz": c.wind_rate_hz,
            "guidance_gain": c.guidance_gain,
            "excitation": c.excitation,
            "seed": c.seed,
            "t0_unix": c.t0,
            "frame": "paper: x north, y east, psi clockwise from north, SI units, radians",
        }
