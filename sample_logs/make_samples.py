"""Regenerate the sample logs of this folder: `.venv/bin/python sample_logs/make_samples.py`.

Each log is a ROS 2 MCAP bag written by `sttlog.sim.write_mcap` with its truth JSON beside
it. The simulator is seeded, so the files are reproducible.
"""

from __future__ import annotations

from pathlib import Path

from sttlog.model import VehicleModel
from sttlog.sim import NoiseConfig, SimConfig, simulate, write_mcap

HERE = Path(__file__).resolve().parent

SAMPLES: dict[str, SimConfig] = {
    # The `sttlog analyze` demo: the 7-waypoint mission once, moderate wind, small lag.
    "demo": SimConfig(
        model=VehicleModel(airspeed=18.0, a_psi=1.2, a_beta=-0.8, delta_max=0.35),
        wind=(3.0, -2.0), gust_std=0.3, lag_tau=0.08, seed=1,
    ),
    # Calm air, no actuator lag, half the noise: the easy case for identification.
    "calm": SimConfig(
        model=VehicleModel(airspeed=16.0, a_psi=0.9, a_beta=-0.5, delta_max=0.30),
        wind=(0.0, 0.0), gust_std=0.0, lag_tau=0.0, noise=NoiseConfig().scaled(0.5), seed=2,
    ),
    # Strong gusty wind, slow actuator, twice the noise, 5 minutes of the mission flown in a
    # loop: the hard case.
    "windy": SimConfig(
        model=VehicleModel(airspeed=20.0, a_psi=1.5, a_beta=-1.1, delta_max=0.30),
        wind=(6.0, 4.0), gust_std=0.8, gust_tau=5.0, lag_tau=0.2,
        noise=NoiseConfig().scaled(2.0), duration=300.0, seed=3,
    ),
}


def main() -> None:
    for name, cfg in SAMPLES.items():
        res = simulate(cfg)
        path = write_mcap(res, HERE / f"{name}.mcap")
        worst = max(p.distance for p in res.passes)
        print(f"{path.name}: {path.stat().st_size / 1e6:.2f} MB, {res.truth.t[-1]:.1f} s, "
              f"{len(res.passes)} waypoint passes (max miss {worst:.1f} m)")


if __name__ == "__main__":
    main()
