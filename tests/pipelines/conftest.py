"""Fixtures of the fleet tests: simulated logs (one corrupted) and a local Dask cluster."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pytest

from sttlog.model import VehicleModel
from sttlog.sim import DEFAULT_WAYPOINTS, SimConfig, simulate, write_mcap

#: Three airframes of the fleet: (seed, a_psi, a_beta). 4-waypoint missions (~2 min, 3 legs).
FLIGHTS = {"sortie_a": (1, 1.2, -0.8), "sortie_b": (2, 1.0, -0.6), "sortie_c": (3, 1.4, -1.0)}
CORRUPT = "sortie_x"
MISSION = DEFAULT_WAYPOINTS[:4]


@dataclass(frozen=True)
class FleetLogs:
    """A folder of logs: ``truth[name]`` is the simulated VehicleModel of each good log."""

    folder: Path
    truth: dict[str, VehicleModel]

    def path(self, name: str) -> Path:
        return self.folder / f"{name}.mcap"


def simulate_log(path: Path, seed: int, a_psi: float = 1.2, a_beta: float = -0.8
                 ) -> VehicleModel:
    """Write a simulated 4-waypoint flight to ``path``; return its true model."""
    model = VehicleModel(airspeed=18.0, a_psi=a_psi, a_beta=a_beta, delta_max=0.35)
    write_mcap(simulate(SimConfig(seed=seed, model=model, waypoints=MISSION)), path)
    return model


def corrupt_copy(src: Path, dst: Path) -> Path:
    """A copy of ``src`` with its first 64 bytes (magic and header) zeroed."""
    data = src.read_bytes()
    dst.write_bytes(b"\0" * 64 + data[64:])
    return dst


@pytest.fixture(scope="session")
def fleet_logs(tmp_path_factory: pytest.TempPathFactory) -> FleetLogs:
    """Three good simulated logs (their .truth.json beside them) and one corrupted copy."""
    folder = tmp_path_factory.mktemp("fleet_logs")
    truth = {name: simulate_log(folder / f"{name}.mcap", seed, a_psi, a_beta)
             for name, (seed, a_psi, a_beta) in FLIGHTS.items()}
    corrupt_copy(folder / "sortie_a.mcap", folder / f"{CORRUPT}.mcap")
    return FleetLogs(folder, truth)


@pytest.fixture(scope="session")
def cluster_client():
    """A Client to the fleet's own LocalCluster: 2 worker processes, 1 thread each."""
    from pipelines.fleet import fleet_client

    with fleet_client(None, 2, dashboard_address=":0") as client:
        yield client
