"""Shared builders of flight logs for the identification tests (in memory, no MCAP)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pandas as pd

from sttlog.flightlog import COLUMNS, FlightLog
from sttlog.sim import SimConfig, SimResult, simulate

#: Short flights keep the suite fast: 120 s at 50 Hz = 6000 samples.
DURATION_S = 120.0


def sim(seed: int, **kwargs) -> SimResult:
    """A 120 s, 50 Hz simulated flight of the default vehicle (truth in ``.config.model``).

    Cached: a SimResult is immutable and ``flightlog()`` builds a fresh table each call.
    """
    return _sim(seed, tuple(sorted(kwargs.items())))


@lru_cache(maxsize=64)
def _sim(seed: int, kwargs: tuple) -> SimResult:
    return simulate(SimConfig(duration=DURATION_S, seed=seed, **dict(kwargs)))


def commanded_log(res: SimResult, seed: int) -> FlightLog:
    """The flight as a log of the *commanded* deflection (what a servo-command topic holds).

    The surface follows the command through the simulator's first-order lag, so the
    logged delta_r leads the yaw rate by ``res.config.lag_tau``.
    """
    log = res.flightlog()
    table = log.table.copy()
    rng = np.random.default_rng(10_000 + seed)
    noise = res.config.noise.deflection
    table["delta_r"] = res.delta_cmd + noise * rng.standard_normal(len(table))
    return FlightLog(table=table, waypoints=log.waypoints, read=log.read)


def with_columns(log: FlightLog, **columns) -> FlightLog:
    """A copy of ``log`` with some table columns replaced (scalars broadcast)."""
    table = log.table.copy()
    for name, value in columns.items():
        table[name] = value
    return FlightLog(table=table, waypoints=log.waypoints, read=log.read)


def straight_log(n: int, *, delta: float = 0.0, dt: float = 0.02, seed: int = 0) -> FlightLog:
    """A hand-built log of ``n`` samples flying straight north with constant delta_r (+ noise)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt
    data = {c: np.zeros(n) for c in COLUMNS}
    data["t"] = t
    data["vx"] = 18.0 + 0.1 * rng.standard_normal(n)
    data["vy"] = 0.1 * rng.standard_normal(n)
    data["x"] = 18.0 * t
    data["psi"] = 0.01 * rng.standard_normal(n)
    data["airspeed"] = np.full(n, 18.0)
    data["delta_r"] = delta + 0.005 * rng.standard_normal(n)
    data["r"] = 0.01 * rng.standard_normal(n)
    return FlightLog(table=pd.DataFrame(data))
