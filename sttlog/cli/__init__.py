"""Command-line interface: thin wrappers over the library (``sttlog --help``).

Start-up is kept short: the command modules import only typer at their top and the library
(numpy, pandas, numba, rerun, dask, matplotlib ...) inside each command's function, so that
``sttlog --help`` and the light commands do not pay for what they do not use
(tests/structure/test_cli_imports.py holds this; benchmarks/startup.py measures it).
"""

from __future__ import annotations

import os

# Importing a command module registers its commands on ``app``.
from sttlog.cli import analyze as _analyze  # noqa: F401
from sttlog.cli import bench as _bench  # noqa: F401
from sttlog.cli import fleet as _fleet  # noqa: F401
from sttlog.cli import identify as _identify  # noqa: F401
from sttlog.cli import logs as _logs  # noqa: F401
from sttlog.cli import plan as _plan  # noqa: F401
from sttlog.cli._app import app

__all__ = ["BLAS_THREAD_ENV", "app", "main"]

#: Environment that gives the BLAS libraries one thread, read when they load (after main()
#: starts, since the commands import numpy lazily).
BLAS_THREAD_ENV: tuple[str, ...] = ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                                    "VECLIB_MAXIMUM_THREADS", "BLIS_NUM_THREADS")


def main(prog_name: str | None = None) -> None:
    """Console-script entry point.

    BLAS is limited to one thread (unless the environment sets its thread count): sttlog's
    linear algebra works on long vectors and small matrices, where a multi-threaded
    OpenBLAS only adds synchronisation, and on a busy 2-core machine it made a 180k-element
    dot product 200 times slower (7.5 ms vs 0.04 ms). The limit is set in the environment,
    before any command imports numpy, so it needs no library loaded to apply.

    ``prog_name``: the name shown in usage lines (default: from ``sys.argv[0]``).
    """
    for key in BLAS_THREAD_ENV:
        os.environ.setdefault(key, "1")
    app(prog_name=prog_name)
