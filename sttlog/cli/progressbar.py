"""The progress bar of a long read: shown on stderr when it is a terminal and the read has
taken more than a second (never in tests, CI logs or pipes).

The readers report through :mod:`sttlog.io.progress`; :func:`read_progress` installs the
reporter that draws them, on a bar of its own or on a command's existing bar.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

#: A read shorter than this shows no bar.
DELAY_S = 1.0


@contextmanager
def read_progress(bar: Any = None, *, delay_s: float = DELAY_S,
                  force: bool = False) -> Iterator[None]:
    """Draw the reads inside the block as rich progress bars.

    Parameters
    ----------
    bar : rich.progress.Progress, optional
        A bar already on screen to add the read's tasks to (one live display at a time);
        default: a transient bar of its own, started once the read has taken ``delay_s``.
    delay_s : float
        Seconds before anything is drawn.
    force : bool
        Draw even when stderr is not a terminal (for tests of this module).
    """
    from sttlog.io.progress import reporting

    if not (force or sys.stderr.isatty()):
        yield
        return
    t0 = time.monotonic()
    own = bar is None
    state: dict[str, Any] = {"bar": bar, "tasks": {}}

    def report(stage: str, done: int, total: int) -> None:
        if time.monotonic() - t0 < delay_s:
            return
        if state["bar"] is None:
            from rich.console import Console
            from rich.progress import (
                BarColumn,
                Progress,
                TaskProgressColumn,
                TextColumn,
                TimeElapsedColumn,
            )

            new = Progress(TextColumn("{task.description}"), BarColumn(),
                           TaskProgressColumn(), TimeElapsedColumn(),
                           console=Console(stderr=True), transient=True)
            new.start()
            state["bar"] = new
        tasks = state["tasks"]
        if stage not in tasks:
            tasks[stage] = state["bar"].add_task(stage, total=max(total, 1))
        state["bar"].update(tasks[stage], completed=done, total=max(total, 1))

    try:
        with reporting(report):
            yield
    finally:
        if own and state["bar"] is not None:
            state["bar"].stop()
        elif state["bar"] is not None:
            for task in state["tasks"].values():  # a shared bar: the read's tasks go
                state["bar"].remove_task(task)
