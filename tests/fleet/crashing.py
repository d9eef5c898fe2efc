"""A task function whose worker process dies on one log (a stand-in for a segfault or OOM)."""

from __future__ import annotations

import os

from pipelines.fleet_task import LogTask, run_log_task

#: Logs whose name contains this kill their worker.
CRASH_MARK = "sortie_b"


def crash_or_analyse(task: LogTask):
    """Kill the worker process on a marked log (no exception, no cleanup); else analyse."""
    if CRASH_MARK in task.name:
        os._exit(13)
    return run_log_task(task)
