"""Command-line interface: thin wrappers over the library (``sttlog --help``)."""

from __future__ import annotations

# Importing a command module registers its commands on ``app``.
from sttlog.cli import analyze as _analyze  # noqa: F401
from sttlog.cli import bench as _bench  # noqa: F401
from sttlog.cli import fleet as _fleet  # noqa: F401
from sttlog.cli import identify as _identify  # noqa: F401
from sttlog.cli import logs as _logs  # noqa: F401
from sttlog.cli import plan as _plan  # noqa: F401
from sttlog.cli._app import app

__all__ = ["app", "main"]


def main() -> None:
    """Console-script entry point.

    BLAS is limited to one thread: sttlog's linear algebra works on long vectors and small
    matrices, where a multi-threaded OpenBLAS only adds synchronisation, and on a busy
    2-core machine it made a 180k-element dot product 200 times slower (7.5 ms vs 0.04 ms).
    """
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        app()
