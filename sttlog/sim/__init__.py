"""Simulated skid-to-turn flights: truth, noisy measurements, FlightLog and ROS 2 MCAP output.

>>> from sttlog.sim import SimConfig, simulate
>>> log = simulate(SimConfig(seed=1)).flightlog()
"""

from sttlog.sim.config import DEFAULT_MODEL, DEFAULT_WAYPOINTS, NoiseConfig, SimConfig
from sttlog.sim.result import SimResult, SimSignals, WaypointPass
from sttlog.sim.simulate import simulate

__all__ = [
    "DEFAULT_MODEL",
    "DEFAULT_WAYPOINTS",
    "NoiseConfig",
    "SimConfig",
    "SimResult",
    "SimSignals",
    "WaypointPass",
    "simulate",
]
