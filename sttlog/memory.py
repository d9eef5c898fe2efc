"""Give freed memory back to the operating system between the stages of an analysis.

glibc's allocator raises its mmap threshold each time a large block that it mapped is
freed (the "dynamic mmap threshold"), so after the reader has freed its decompressed
chunks and intermediate columns, later blocks of a few MB come from the heap, and the
heap's free pages stay resident: on a one-hour log, 167 MB of the 434 MB the process held
after the read were free memory, which ``malloc_trim(0)`` returns at once (about a
millisecond). Each stage then starts from what it really holds, and the peak of the whole
analysis is the peak of its largest stage, not the sum of the stages' leftovers.

On a C library without ``malloc_trim`` (macOS, musl) :func:`release` does nothing.

Also here, for the benchmarks: this process's memory figures (:func:`status_mb`) and the
reset of its peak (:func:`reset_peak`), both Linux.
"""

from __future__ import annotations

import ctypes
import ctypes.util
from typing import Any

_trim: Any = None


def _malloc_trim() -> Any:
    global _trim
    if _trim is None:
        _trim = False
        try:
            libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
            fn = libc.malloc_trim
            fn.argtypes = [ctypes.c_size_t]
            fn.restype = ctypes.c_int
            _trim = fn
        except (OSError, AttributeError):  # not glibc
            pass
    return _trim or None


def release() -> bool:
    """Return the allocator's free memory to the OS (glibc ``malloc_trim(0)``).

    Returns
    -------
    bool
        True when memory was given back, False when none was or the C library cannot.
    """
    fn = _malloc_trim()
    return bool(fn(0)) if fn is not None else False


def status_mb(key: str) -> float | None:
    """A memory line of /proc/self/status (``VmHWM``: peak, ``VmRSS``: now), MB; None off
    Linux."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith(key + ":"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def reset_peak() -> bool:
    """Reset this process's peak RSS (``VmHWM``) to its current RSS (Linux >= 4.0, writing 5
    to /proc/self/clear_refs); False where refused."""
    try:
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
        return True
    except OSError:
        return False
