"""Task functions that kill or hang their worker on one log (stand-ins for a segfault, OOM, or
a reader stuck in compiled code)."""

from __future__ import annotations

import os
import re
import threading

from pipelines.fleet_task import LogTask, run_log_task

#: Logs whose name contains this kill their worker / hang it in C / block it.
CRASH_MARK = "sortie_b"
HANG_MARK = "sortie_c"
BLOCK_MARK = "sortie_b"


def crash_or_analyse(task: LogTask):
    """Kill the worker process on a marked log (no exception, no cleanup); else analyse."""
    if CRASH_MARK in task.name:
        os._exit(13)
    return run_log_task(task)


def hang_or_analyse(task: LogTask):
    """Hang in C holding the GIL on a marked log (exponential regex, hours); else analyse.

    The worker then stops answering the scheduler, as it does when the MCAP reader spins on a
    garbled chunk. A log marked BLOCK_MARK blocks instead, the GIL released (as a read of a
    FIFO or of a dead network file system does): its worker goes on answering.
    """
    if HANG_MARK in task.name:
        re.match(r"(a+)+$", "a" * 40 + "b")
    if BLOCK_MARK in task.name:
        threading.Event().wait()
    return run_log_task(task)


def quick_row(task: LogTask):
    """A failed row at once (no analysis): for tests of how the tasks are handed out."""
    from pipelines.fleet_row import failed_row

    return failed_row(task.name, task.path, None, "not analysed (test)")
