"""The one switch between the numba-compiled planners and the same code as plain Python.

The planner kernels (:mod:`sttlog.angles`, :mod:`sttlog.planning.arcs`,
:mod:`sttlog.planning.fast`) are scalar functions compiled by numba (``cache=True``).
Importing numba and loading its cached code costs about a second of start-up, far more
than one fast plan takes as plain Python (about 10 ms). So a command that plans a single
case (``sttlog plan``) calls :func:`use_python` before it imports the planners; batches,
benchmarks, the rigorous solver and the analysis keep the compiled code. ``STTLOG_NO_JIT=1``
forces plain Python everywhere (a debugging switch). Both run the same source, with
IEEE double arithmetic (no fastmath), so they give the same plans.
"""

from __future__ import annotations

import os
from typing import Any

_python = bool(os.environ.get("STTLOG_NO_JIT"))


def use_python() -> None:
    """Run the planner kernels as plain Python (call before importing the planners)."""
    global _python
    _python = True


def compiled() -> bool:
    """Whether the planner kernels are compiled by numba."""
    return not _python


def available_workers() -> int:
    """Cores this process may run on (``os.sched_getaffinity``; ``os.cpu_count`` where
    there is no affinity), at least 1: the size of the thread pools that run the
    kernels compiled with ``nogil=True`` side by side."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def njit(**options: Any) -> Any:
    """``numba.njit(**options)``, or the identity when the kernels run as plain Python.

    Typed ``Any`` as numba's own decorator is: a compiled function's call signature is
    numba's dispatch, not the Python one.
    """
    if _python:
        return lambda f: f
    from numba import njit as numba_njit

    return numba_njit(**options)
