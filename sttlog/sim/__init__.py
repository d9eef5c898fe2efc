"""Simulated skid-to-turn flights: truth, noisy measurements, FlightLog and ROS 2 MCAP output.

>>> from sttlog.sim import SimConfig, simulate
>>> log = simulate(SimConfig(seed=1)).flightlog()
"""

from sttlog.sim.config import DEFAULT_MODEL, DEFAULT_WAYPOINTS, NoiseConfig, SimConfig
from sttlog.sim.mcap_out import TOPICS, read_truth, truth_path, write_mcap, write_truth
from sttlog.sim.result import SimResult, SimSignals, WaypointPass
from sttlog.sim.simulate import simulate

__all__ = [
    "DEFAULT_MODEL",
    "DEFAULT_WAYPOINTS",
    "TOPICS",
    "NoiseConfig",
    "SimConfig",
    "SimResult",
    "SimSignals",
    "WaypointPass",
    "read_truth",
    "simulate",
    "truth_path",
    "write_mcap",
    "write_truth",
]
