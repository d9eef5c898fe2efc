"""Warm a fleet worker before it takes a log: the analysis' imports and numba kernels.

A fresh worker spends 2-3 s of CPU on its first log that later logs do not: importing
the analysis (sttlog's modules, scipy, pandas, rerun, ...) and loading numba's cached
machine code of the kernels (identification, planners, the MCAP chunk decoder). On a fleet
of short logs that fixed cost is a large part of each worker's time, and inside the tasks
it hides how the logs' own work divides between the workers. :class:`WarmUp` is a Dask
worker plugin whose setup runs :func:`warm_worker` on every worker of the cluster, all at
once, before the fleet submits its first log; a worker that joins later (a nanny's
restart, a scaled-up cluster) runs it when it registers, before it reads its first task
from the scheduler. Then every log's task is the log's own work (docs/fleet.md, Scaling).

A warm-up is only a speed-up: whatever fails in it is caught and reported
(:class:`WarmReport`, also a Dask event on :data:`WARM_TOPIC`), and the worker runs its
logs as it would have, paying the imports on its first log.
"""

from __future__ import annotations

import asyncio
import importlib
import time
from dataclasses import dataclass
from typing import Any

from distributed.diagnostics.plugin import WorkerPlugin

__all__ = ["MODULES", "RECORDING_MODULES", "WARM_TOPIC", "WarmReport", "WarmUp",
           "warm_worker", "warm_workers"]

#: Dask event topic of the workers' warm-up reports.
WARM_TOPIC = "sttlog-fleet-warm-up"

#: What a log's analysis imports on a worker (an MCAP log, the analyze pipeline, the
#: report): the leaf modules, each importing its own dependencies. Kept complete by
#: tests/pipelines/test_fleet_warm.py (a log analysed after the warm-up imports nothing new).
MODULES: tuple[str, ...] = (
    "pipelines.fleet_row",
    "pipelines.fleet_inputs",
    "sttlog.analysis.pipeline",
    "sttlog.analysis.legs",
    "sttlog.analysis.replan",
    "sttlog.analysis.uncertainty",
    "sttlog.analysis.summary",
    "sttlog.analysis.tables",
    "sttlog.analysis.outputs",
    "sttlog.identify",
    "sttlog.planning.mission",
    "sttlog.planning.rigorous",
    "sttlog.planning.rigorous_solve",
    "sttlog.planning.rigorous_singular",
    "sttlog.io",
    "sttlog.io.reader",
    "sttlog.io.mcap",
    "sttlog.io.mcap.indexed",
    "sttlog.io.mcap.fixed",
    "sttlog.io.mcap.ros2_decode",
    "sttlog.io.mcap.integrity",
    "sttlog.io.mcap.salvage",
    "sttlog.io.mcap.source",
    "sttlog.io.mcap.summary_records",
    "rosbags.typesys",
    "rosbags.serde",
    "sttlog.report.analysis",
    "sttlog.cli.options",
    "sttlog.cli.progressbar",
    "pyarrow.pandas_compat",
    "numpy.fft",
)
#: Imported too when the logs' recordings are written (rerun).
RECORDING_MODULES: tuple[str, ...] = ("sttlog.report.recording",)


@dataclass(frozen=True)
class WarmReport:
    """What one worker's warm-up did.

    Attributes
    ----------
    ok : bool, every module imported and the kernels loaded.
    wall_s, cpu_s : float, wall-clock and CPU time of the warm-up (this thread's CPU), s.
    modules : int, modules imported (of :data:`MODULES` and, with recordings,
        :data:`RECORDING_MODULES`).
    kernels : int, compiled kernel versions loaded from numba's cache.
    error : str or None, the first failure (``module: Type: message``); the others are
        skipped the same way.
    worker : str, the worker's address ('' outside Dask).
    """

    ok: bool
    wall_s: float
    cpu_s: float
    modules: int
    kernels: int
    error: str | None = None
    worker: str = ""

    def to_json(self) -> dict[str, Any]:
        """Strict-JSON record (fleet.json's ``warm_up``)."""
        return {"ok": self.ok, "wall_s": self.wall_s, "cpu_s": self.cpu_s,
                "modules": self.modules, "kernels": self.kernels, "error": self.error,
                "worker": self.worker}

    @classmethod
    def from_json(cls, doc: dict[str, Any]) -> WarmReport:
        return cls(ok=bool(doc["ok"]), wall_s=float(doc["wall_s"]),
                   cpu_s=float(doc["cpu_s"]), modules=int(doc["modules"]),
                   kernels=int(doc["kernels"]), error=doc.get("error"),
                   worker=str(doc.get("worker", "")))


def warm_worker(recording: bool = True, modules: tuple[str, ...] | None = None,
                worker: str = "") -> WarmReport:
    """Import the analysis and load its numba kernels in this process; never raises.

    Parameters
    ----------
    recording : bool
        Also import what writing a recording needs (rerun).
    modules : tuple of str, optional
        The modules to import (default :data:`MODULES`, plus :data:`RECORDING_MODULES` with
        ``recording``).
    worker : str
        The worker's address, for the report.

    Returns
    -------
    WarmReport
    """
    t0, c0 = time.perf_counter(), time.thread_time()
    names = modules if modules is not None else MODULES + (RECORDING_MODULES if recording
                                                           else ())
    error = None
    imported = 0
    for name in names:
        try:
            importlib.import_module(name)
            imported += 1
        except Exception as err:  # a speed-up only: the log imports it, or fails, itself
            error = error or f"{name}: {type(err).__name__}: {err}"
    kernels = 0
    try:
        from sttlog.jit import load_cached

        kernels = load_cached()
    except Exception as err:
        error = error or f"sttlog.jit.load_cached: {type(err).__name__}: {err}"
    return WarmReport(ok=error is None, wall_s=time.perf_counter() - t0,
                      cpu_s=time.thread_time() - c0, modules=imported, kernels=kernels,
                      error=error, worker=worker)


class WarmUp(WorkerPlugin):
    """Dask worker plugin: :func:`warm_worker` when the plugin is registered (on every
    worker at once) and when a worker joins (before it reads its first task).

    The warm-up runs in a thread of its own, so that the worker's event loop goes on
    (heartbeats) meanwhile; its :class:`WarmReport` is kept as ``report`` (read by
    :func:`warm_workers`) and logged as a Dask event on :data:`WARM_TOPIC` (the dashboard's
    and a later worker's record). It never fails the worker.
    """

    name = "sttlog-fleet-warm-up"

    def __init__(self, recording: bool = True, modules: tuple[str, ...] | None = None
                 ) -> None:
        self.recording = recording
        self.modules = modules
        self.report: WarmReport | None = None

    async def setup(self, worker: Any) -> None:
        address = str(getattr(worker, "address", ""))
        try:
            self.report = await asyncio.get_running_loop().run_in_executor(
                None, warm_worker, self.recording, self.modules, address)
        except Exception as err:  # the thread could not run: the logs warm themselves
            self.report = _failed(f"{type(err).__name__}: {err}", address)
        try:
            worker.log_event(WARM_TOPIC, self.report.to_json())
        except Exception:  # the event is advisory
            pass


def _failed(error: str, worker: str = "") -> WarmReport:
    return WarmReport(ok=False, wall_s=0.0, cpu_s=0.0, modules=0, kernels=0, error=error,
                      worker=worker)


def _worker_report(dask_worker: Any) -> dict[str, Any] | None:
    """On a worker (``Client.run`` passes it): its warm-up's report (None: no warm-up ran
    or it is not done)."""
    plugin = dask_worker.plugins.get(WarmUp.name)
    report = getattr(plugin, "report", None)
    return None if report is None else report.to_json()


def warm_workers(client: Any, recording: bool = True, modules: tuple[str, ...] | None = None
                 ) -> tuple[WarmReport, ...]:
    """Warm every worker of ``client``'s cluster (all at once) and register the warm-up
    for the workers that join later; returns once every current worker is warm.

    Parameters
    ----------
    client : distributed.Client
    recording : bool
        The run writes recordings (also import rerun).
    modules : tuple of str, optional
        What to import (default: :data:`MODULES`, see :func:`warm_worker`).

    Returns
    -------
    tuple of WarmReport
        One per worker, sorted by worker address; a worker without a report, or a
        registration that failed, is a report with ``ok`` False and the reason. Never
        raises: a failed warm-up costs a worker's first log its imports, no more.
    """
    try:
        client.register_plugin(WarmUp(recording, modules), name=WarmUp.name)
        docs = client.run(_worker_report)
    except Exception as err:
        return (_failed(f"warm-up: {type(err).__name__}: {err}"),)
    reports = []
    for worker, doc in sorted(docs.items()):
        try:
            reports.append(WarmReport.from_json(doc) if doc else _failed(
                "no warm-up report", str(worker)))
        except (KeyError, TypeError, ValueError) as err:
            reports.append(_failed(f"unreadable warm-up report: {err}", str(worker)))
    return tuple(reports)
