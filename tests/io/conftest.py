"""One short simulated flight written in every format sttlog reads (module-scoped, ~2 s)."""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest
from fmt_helpers import SCALE, ULOG_CFG

from sttlog.io import read_flightlog
from sttlog.sim import SimConfig, simulate, write_bag, write_db3, write_mcap, write_ulog


@pytest.fixture(scope="session")
def flight():
    """The simulated flight (40 s, default model)."""
    return simulate(SimConfig(seed=11, duration=40.0))


@pytest.fixture(scope="session")
def written(flight, tmp_path_factory) -> dict[str, Path]:
    """format -> path of the same flight: mcap, bag (ROS 1), db3 (rosbag2 folder), ulg."""
    d = tmp_path_factory.mktemp("formats")
    return {
        "mcap": write_mcap(flight, d / "flight.mcap"),
        "bag": write_bag(flight, d / "flight.bag"),
        "db3": write_db3(flight, d / "flight_db3"),
        "ulg": write_ulog(flight, d / "flight.ulg", rudder_scale=SCALE),
    }


@pytest.fixture(scope="session")
def logs(written):
    """format -> FlightLog read back (no warning may be raised on these clean files)."""
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for fmt, p in written.items():
            out[fmt] = read_flightlog(p, config=ULOG_CFG if fmt == "ulg" else None)
    return out
