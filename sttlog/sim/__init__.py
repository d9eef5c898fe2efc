"""Simulated skid-to-turn flights: truth, noisy measurements, FlightLog and log output
(ROS 2 MCAP, ROS 1 bag, rosbag2 sqlite3, PX4 ULog, ArduPilot DataFlash; and as MAVROS
records it, :mod:`sttlog.sim.mavros_out`).

>>> from sttlog.sim import SimConfig, simulate
>>> log = simulate(SimConfig(seed=1)).flightlog()
"""

from sttlog.sim.config import DEFAULT_MODEL, DEFAULT_WAYPOINTS, NoiseConfig, SimConfig
from sttlog.sim.dataflash_out import write_dataflash
from sttlog.sim.mcap_out import TOPICS, read_truth, truth_path, write_mcap, write_truth
from sttlog.sim.result import SimResult, SimSignals, WaypointPass
from sttlog.sim.rosbag_out import write_bag, write_db3
from sttlog.sim.simulate import simulate
from sttlog.sim.ulog_out import write_ulog

#: ``sttlog simulate --format`` -> writer(result, path, airspeed=...).
WRITERS = {"mcap": write_mcap, "bag": write_bag, "db3": write_db3, "ulg": write_ulog,
           "bin": write_dataflash}

__all__ = [
    "DEFAULT_MODEL",
    "DEFAULT_WAYPOINTS",
    "TOPICS",
    "WRITERS",
    "NoiseConfig",
    "SimConfig",
    "SimResult",
    "SimSignals",
    "WaypointPass",
    "read_truth",
    "simulate",
    "truth_path",
    "write_bag",
    "write_dataflash",
    "write_db3",
    "write_mcap",
    "write_truth",
    "write_ulog",
]
