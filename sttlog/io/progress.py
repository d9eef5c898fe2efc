"""Progress of a long read, for whoever shows it (the command line's progress bar).

The decoders call :func:`report` as they go (bytes or chunks done of a total); it does
nothing unless a caller installed a reporter with :func:`reporting` around the read. The
reporter lives in a context variable, so no decoder signature carries it, and a library
user who installs none pays one lookup per call. Reports come from the reading thread only.

>>> with reporting(lambda stage, done, total: print(stage, done, total)):
...     log = read_flightlog("big.mcap")  # doctest: +SKIP
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar

#: (stage, done, total): a stage is a short phrase ("reading big.mcap"); done <= total.
Reporter = Callable[[str, int, int], None]

_CURRENT: ContextVar[Reporter | None] = ContextVar("sttlog_io_progress", default=None)


def report(stage: str, done: int, total: int) -> None:
    """Tell the installed reporter (if any) that ``done`` of ``total`` units of ``stage`` are
    done."""
    rep = _CURRENT.get()
    if rep is not None:
        rep(stage, done, total)


@contextmanager
def reporting(reporter: Reporter | None) -> Iterator[None]:
    """Install ``reporter`` for the reads inside the ``with`` block (None: none)."""
    token = _CURRENT.set(reporter)
    try:
        yield
    finally:
        _CURRENT.reset(token)
