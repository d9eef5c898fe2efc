"""The driver's hang watch: a task is hung when its own progress stopped, not when its
machine is busy.

Each task reports its progress (:func:`pipelines.fleet_task.run_tracked`: every stage, part
of the read, import and numba compiler pass) as Dask events. :class:`HangWatch` keeps, per
running task, when it last made progress, and calls it stuck once it has gone
``timeout_s`` seconds of **its own time** without any: the wall-clock time since its last
report less the time its thread spent waiting for a CPU (the run queue wait of
``/proc/<pid>/task/<tid>/schedstat``, :class:`ThreadClock`). A task slowed down by a busy
machine spends the extra time in the run queue, which does not count; a task spinning in
compiled code (on a CPU) or blocked (asleep on a pipe, a lock, a dead file system) does.
Where the driver cannot read the worker thread's statistics (a worker on another machine,
not Linux) its own time is the wall-clock time.

Only the driver decides; it restarts a worker (through its nanny) only for a task that is
stuck, and never because a worker was late to heartbeat: the local cluster turns Dask's
heartbeat-based restarts off (``distributed.scheduler.worker-ttl``, see
:func:`pipelines.fleet.fleet_client`).
"""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pipelines.fleet_task import boot_id

#: Default --hang-timeout, s of the task's own time without progress. The longest step of
#: a healthy analysis without a report is about 3 s of CPU (imports of a fresh worker, a
#: numba compiler pass, writing the recording); reading a very large ULog is one call.
DEFAULT_HANG_TIMEOUT_S = 300.0


class ThreadClock:
    """Run-queue wait of one thread of a process on this machine, from /proc (Linux).

    ``waited()`` is the total time, s, the thread has spent runnable but waiting for a CPU
    (the second field of ``/proc/<pid>/task/<tid>/schedstat``), or None when it cannot be
    read (thread gone, no schedstat).
    """

    def __init__(self, pid: int, tid: int, proc: Path = Path("/proc")) -> None:
        self.path = proc / str(pid) / "task" / str(tid) / "schedstat"

    def waited(self) -> float | None:
        try:
            fields = self.path.read_text().split()
            return int(fields[1]) / 1e9
        except (OSError, IndexError, ValueError):
            return None


def same_machine(msg: dict[str, Any]) -> bool:
    """Whether the worker that sent ``msg`` runs on this machine (its /proc is ours)."""
    here = boot_id()
    return bool(here) and msg.get("boot") == here and msg.get("host") == socket.gethostname()


@dataclass(frozen=True)
class Stuck:
    """A task that made no progress for the timeout.

    Attributes
    ----------
    key : str, the Dask key.
    worker : str, the address of the worker that runs it.
    stage : str, its last reported stage ("start", "read", "import numba", ...).
    idle_s : float, its own time since that report, s.
    measured : bool, True when the run-queue wait was subtracted (worker on this machine).
    """

    key: str
    worker: str
    stage: str
    idle_s: float
    measured: bool

    def reason(self, timeout_s: float) -> str:
        """One line for the failed row."""
        own = "of its own time" if self.measured else "(wall clock)"
        return (f"hung: no progress for {self.idle_s:.0f} s {own} (hang timeout "
                f"{timeout_s:g} s) after stage {self.stage!r}; its worker was restarted")


@dataclass
class _Seen:
    worker: str
    attempt: str
    stage: str
    wall: float
    waited: float
    clock: ThreadClock | None


class HangWatch:
    """When each running task last made progress; which are stuck (see the module doc).

    Parameters
    ----------
    timeout_s : float
        A task is stuck after this much of its own time without progress, s.
    wall : callable
        The wall clock, s (monotonic); a parameter for the tests.
    clock_of : callable
        ``msg -> ThreadClock or None``: how the task's thread is measured (default: from
        /proc when the worker shares this machine, else None: wall-clock time).

    ``progress`` may be called from another thread (the client's event loop) than
    ``stuck`` and ``forget``.
    """

    def __init__(self, timeout_s: float, wall: Callable[[], float] = time.monotonic,
                 clock_of: Callable[[dict[str, Any]], ThreadClock | None] | None = None
                 ) -> None:
        self.timeout_s = float(timeout_s)
        self._wall = wall
        self._clock_of = clock_of or _proc_clock
        self._seen: dict[str, _Seen] = {}
        self._closed: set[str] = set()  # keys finished or given up: late reports ignored
        self._dead: set[str] = set()  # attempts whose worker was restarted
        self._lock = threading.Lock()

    def progress(self, msg: dict[str, Any]) -> None:
        """A progress message of a task (:class:`pipelines.fleet_task.Heartbeat`)."""
        key, attempt = str(msg.get("key", "")), str(msg.get("attempt", ""))
        with self._lock:
            if not key or key in self._closed or attempt in self._dead:
                return
            old = self._seen.get(key)
            clock = old.clock if old is not None and old.attempt == attempt \
                else self._clock_of(msg)
            waited = clock.waited() if clock is not None else None
            if waited is None:
                clock, waited = None, 0.0
            self._seen[key] = _Seen(str(msg.get("worker", "")), attempt,
                                    str(msg.get("stage", "")), self._wall(), waited, clock)

    def event(self, event: tuple[float, Any]) -> None:
        """A Dask event ``(timestamp, msg)`` (``Client.subscribe_topic``'s handler)."""
        _, msg = event
        if isinstance(msg, dict):
            self.progress(msg)

    def idle(self, key: str) -> float | None:
        """The task's own time since its last progress, s (None: not watched)."""
        with self._lock:
            seen = self._seen.get(key)
            return None if seen is None else self._idle(seen)

    def _idle(self, seen: _Seen) -> float:
        wall = self._wall() - seen.wall
        if seen.clock is None:
            return wall
        waited = seen.clock.waited()
        if waited is None:  # the thread is gone (its worker died): Dask reschedules it
            return 0.0
        return wall - (waited - seen.waited)

    def stuck(self) -> list[Stuck]:
        """The tasks without progress for the timeout."""
        with self._lock:
            out = []
            for key, seen in self._seen.items():
                idle = self._idle(seen)
                if idle > self.timeout_s:
                    out.append(Stuck(key, seen.worker, seen.stage, idle,
                                     seen.clock is not None))
            return out

    def restarted(self, key: str) -> None:
        """The worker of ``key`` is being restarted: forget this attempt (its late reports
        are ignored); a new attempt is watched from its own first report."""
        with self._lock:
            seen = self._seen.pop(key, None)
            if seen is not None:
                self._dead.add(seen.attempt)

    def forget(self, key: str) -> None:
        """``key`` finished (or failed for good): no longer watched."""
        with self._lock:
            self._seen.pop(key, None)
            self._closed.add(key)


def _proc_clock(msg: dict[str, Any]) -> ThreadClock | None:
    if not same_machine(msg):
        return None
    try:
        clock = ThreadClock(int(msg["pid"]), int(msg["tid"]))
    except (KeyError, TypeError, ValueError):
        return None
    return clock if clock.waited() is not None else None
