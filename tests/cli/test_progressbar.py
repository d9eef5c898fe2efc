"""The read progress bar: drawn only on a terminal, only for reads longer than its delay."""

from __future__ import annotations

import io

from rich.console import Console
from rich.progress import Progress

from sttlog.cli.progressbar import read_progress
from sttlog.io import progress


def test_not_a_terminal_installs_no_reporter():
    # pytest captures stderr: not a tty, as in CI logs and pipes
    with read_progress():
        assert progress._CURRENT.get() is None
        progress.report("reading x", 1, 2)  # a no-op


def test_reports_become_tasks_of_the_bar_and_leave_it_after_the_read():
    bar = Progress(console=Console(file=io.StringIO(), force_terminal=False))
    with read_progress(bar, delay_s=0.0, force=True):
        progress.report("reading big.mcap", 3, 10)
        progress.report("reading big.mcap", 7, 10)
        (task,) = bar.tasks
        assert (task.description, task.completed, task.total) == ("reading big.mcap", 7, 10)
    assert bar.tasks == []  # a command's shared bar keeps only its own stages
    assert progress._CURRENT.get() is None


def test_a_read_shorter_than_the_delay_draws_nothing():
    bar = Progress(console=Console(file=io.StringIO(), force_terminal=False))
    with read_progress(bar, delay_s=3600.0, force=True):
        progress.report("reading small.mcap", 1, 1)
        assert bar.tasks == []
