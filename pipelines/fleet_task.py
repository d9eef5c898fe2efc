"""One log = one Dask task: analyse it and write its outputs into DIR/<name>/.

:func:`run_log_task` is what the workers run. It reads the log, runs the analyze pipeline
(:func:`sttlog.analysis.pipeline.analyze`), writes the analysis files and then ``fleet_task.json``
(the log's content hash, the settings' fingerprint and its :class:`FleetRow`), each
atomically, before it returns; so a run that dies halfway keeps every log finished so far.
A log whose fleet_task.json says it was analysed with the same bytes and settings is not
analysed again (unless ``force``). Everything heavy is imported inside the task.

:func:`run_tracked` wraps the task on the worker: it tells the driver that the task started
and how far it got (every stage, every part of the read, every import, every numba compiler
pass), as Dask events on :data:`PROGRESS_TOPIC`; the driver's hang watch
(:mod:`pipelines.fleet_watch`) restarts a worker only when its task's own progress stopped.
"""

from __future__ import annotations

import hashlib
import json
import os
import socket
import sys
import threading
import time
import uuid
from collections.abc import Callable, Iterator
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from pipelines.fleet_row import FleetRow, failed_row

#: The per-log record of the fleet, in DIR/<name>/.
RECORD_NAME = "fleet_task.json"
RECORD_FORMAT = "sttlog-fleet-task/1"

#: Dask event topic of the tasks' progress messages (see :func:`run_tracked`).
PROGRESS_TOPIC = "sttlog-fleet-progress"
#: Least wall-clock time between two progress messages of one task, s: the watch's timeout
#: is many times longer, so a dropped report only delays its view by this much.
PROGRESS_INTERVAL_S = 0.5


@dataclass(frozen=True)
class LogTask:
    """Everything a worker needs to analyse one log (pickled to the worker).

    Attributes
    ----------
    name : str, output folder name (DIR/<name>/).
    path : str, the log (absolute; a .mcap file or a rosbag2 folder).
    out_dir : str, DIR/<name>/ (absolute).
    reader_doc : dict, the reader's part of --config.
    topics : dict, role -> topic overrides.
    options : sttlog.analysis.pipeline.AnalyzeOptions
    recording : bool, also write recording.rrd.
    force : bool, analyse even when the outputs are up to date.
    fingerprint : str, :func:`settings_fingerprint` of the settings above.
    run_id : str, the run's token, stored in the record: a task re-run within the same run
        (its worker died after it finished, and the result with it) reports its outputs as
        this run's work, not as skipped.
    """

    name: str
    path: str
    out_dir: str
    reader_doc: dict[str, Any] = field(default_factory=dict)
    topics: dict[str, str | None] = field(default_factory=dict)
    options: Any = None
    recording: bool = True
    force: bool = False
    fingerprint: str = ""
    run_id: str = ""


def settings_fingerprint(reader_doc: dict[str, Any], topics: dict[str, str | None],
                         options: Any, recording: bool) -> str:
    """sha256 of everything besides the log's bytes that the outputs depend on.

    Parameters
    ----------
    reader_doc, topics : dict
        The reader's configuration and role overrides.
    options : sttlog.analysis.pipeline.AnalyzeOptions
    recording : bool

    Returns
    -------
    str
        Hex digest; outputs made with another fingerprint are not up to date.
    """
    import sttlog

    c = options.coefficients
    wp = None if options.waypoints is None else [[float(v) for v in p] for p in options.waypoints]
    doc = {
        "sttlog": sttlog.__version__,
        "reader": reader_doc,
        "topics": {k: v for k, v in sorted(topics.items()) if v is not None},
        "acceptance_radius": float(options.acceptance_radius),
        "waypoints": wp,
        "rigorous": bool(options.rigorous),
        "dubins": bool(options.dubins),
        "coefficients": [c.a_psi, c.a_beta, c.delta_max, c.airspeed],
        "recording": bool(recording),
    }
    return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()


def read_record(out_dir: Path) -> dict[str, Any] | None:
    """DIR/<name>/fleet_task.json, or None when missing or unreadable."""
    try:
        doc = json.loads((out_dir / RECORD_NAME).read_text())
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) and doc.get("format") == RECORD_FORMAT else None


def up_to_date_row(record: dict[str, Any] | None, out_dir: Path, sha256: str,
                   fingerprint: str) -> FleetRow | None:
    """The stored row when the record shows an ok analysis of these bytes with these settings.

    Up to date means: status ok, same content hash, same settings fingerprint, and every
    output the record lists still present. Failed logs are never up to date (retried).
    """
    if record is None or record.get("status") != "ok":
        return None
    if record.get("sha256") != sha256 or record.get("fingerprint") != fingerprint:
        return None
    if not all((out_dir / n).is_file() for n in record.get("outputs", [])):
        return None
    try:
        return FleetRow.from_json(record["row"])
    except (KeyError, TypeError, ValueError):
        return None


def write_record(out_dir: Path, row: FleetRow, fingerprint: str, outputs: list[str],
                 run_id: str = "") -> Path:
    """Write DIR/<name>/fleet_task.json atomically (after the outputs it lists)."""
    from sttlog.atomic import atomic_output

    doc = {"format": RECORD_FORMAT, "name": row.name, "log": row.path, "sha256": row.sha256,
           "fingerprint": fingerprint, "run_id": run_id, "status": row.status,
           "finished_utc": datetime.now(UTC).isoformat(timespec="seconds"),
           "outputs": outputs, "row": row.to_json()}
    path = out_dir / RECORD_NAME
    with atomic_output(path, "w") as fh:
        fh.write(json.dumps(doc, indent=2, allow_nan=False) + "\n")
    return path


def _analyse(task: LogTask, sha256: str, t0: float) -> tuple[FleetRow, list[str]]:
    import warnings

    from pipelines.fleet_row import row_from_analysis
    from sttlog.analysis.outputs import write_outputs
    from sttlog.analysis.pipeline import analyze
    from sttlog.cli.options import load_log, required_roles
    from sttlog.io.progress import report

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        report("read", 0, 1)
        flight = load_log(Path(task.path), task.reader_doc, task.topics,
                          required_roles(task.options))
        result = analyze(flight, task.options, report)
        written = write_outputs(result, task.out_dir, recording=task.recording,
                                progress=report)
    row = row_from_analysis(task.name, task.path, sha256, result, time.perf_counter() - t0)
    extra = tuple(dict.fromkeys(str(w.message) for w in caught))
    if extra:
        from dataclasses import replace

        row = replace(row, warnings=row.warnings + tuple(e for e in extra
                                                         if e not in row.warnings))
    return row, sorted(p.name for p in written.paths.values())


def _remove_outputs(out_dir: Path) -> None:
    from sttlog.analysis.outputs import FILES

    for name in FILES.values():
        (out_dir / name).unlink(missing_ok=True)


def run_log_task(task: LogTask) -> FleetRow:
    """Analyse one log on a worker and write its outputs; never raises for a bad log.

    A :class:`~sttlog.errors.SttlogError` (unreadable, corrupt, not identifiable, ...)
    becomes a failed row with its message; any other exception a failed row with its type
    and message. A failed log's analysis files are removed (no stale results beside a
    failed record).

    Parameters
    ----------
    task : LogTask

    Returns
    -------
    FleetRow
        ``skipped`` when the outputs were up to date (and not ``force``); a log this run
        already finished (the task re-run after its worker died) is not analysed again.
    """
    from pipelines.fleet_inputs import content_hash
    from sttlog.errors import SttlogError
    from sttlog.io.progress import report

    t0 = time.perf_counter()
    out = Path(task.out_dir)
    report("hash", 0, 1)
    try:
        sha = content_hash(Path(task.path))
    except OSError as err:
        sha = None
        row = failed_row(task.name, task.path, None, f"cannot read the log: {err}")
    if sha is not None:
        record = read_record(out)
        kept = up_to_date_row(record, out, sha, task.fingerprint)
        same_run = bool(task.run_id) and record is not None \
            and record.get("run_id") == task.run_id
        if kept is not None and same_run:  # done by this run already (result lost since)
            return kept
        if kept is not None and not task.force:
            return kept.as_skipped()
    out.mkdir(parents=True, exist_ok=True)
    (out / RECORD_NAME).unlink(missing_ok=True)  # no record = redo, if this run dies now
    outputs: list[str] = []
    if sha is not None:
        try:
            row, outputs = _analyse(task, sha, t0)
        except SttlogError as err:
            row = failed_row(task.name, task.path, sha, str(err), time.perf_counter() - t0)
        except Exception as err:  # the task boundary: any bug is this log's failure
            row = failed_row(task.name, task.path, sha, f"{type(err).__name__}: {err}",
                             time.perf_counter() - t0)
    if not row.ok:
        _remove_outputs(out)
    write_record(out, row, task.fingerprint, outputs, task.run_id)
    return row


# -- progress of a task, for the driver's hang watch (pipelines.fleet_watch) --------------

Send = Callable[[dict[str, Any]], None]


class Heartbeat:
    """The progress reporter of one task attempt: ``(stage, done, total)`` calls become
    messages (at most one per :data:`PROGRESS_INTERVAL_S`) passed to ``send``.

    Every message names the task (``key``), this attempt (``attempt``, a fresh token per
    run), a sequence number, the stage, the worker, and the process and thread that run the
    task (``pid``, ``tid``, ``host``, ``boot``), so that a driver on the same machine can
    read the thread's scheduler statistics (:class:`pipelines.fleet_watch.ThreadClock`).
    A failing ``send`` never fails the task: progress is advisory.
    """

    def __init__(self, send: Send, key: str, worker: str = "",
                 clock: Callable[[], float] = time.monotonic) -> None:
        self._send = send
        self._clock = clock
        self._last = -float("inf")
        self._seq = 0
        self._base = {"key": key, "attempt": uuid.uuid4().hex, "worker": worker,
                      "pid": os.getpid(), "tid": threading.get_native_id(),
                      "host": socket.gethostname(), "boot": boot_id()}

    def __call__(self, stage: str, done: int = 0, total: int = 0) -> None:
        now = self._clock()
        if now - self._last < PROGRESS_INTERVAL_S and self._seq:
            return
        self._last = now
        msg = {**self._base, "seq": self._seq, "stage": str(stage)}
        self._seq += 1
        try:
            self._send(msg)
        except Exception: # the scheduler busy or gone: the task goes on
            pass


def boot_id() -> str:
    """This machine's boot id (Linux), '' elsewhere: with the host name, it tells whether a
    driver shares the worker's machine (and its /proc)."""
    try:
        return Path("/proc/sys/kernel/random/boot_id").read_text().strip()
    except OSError:
        return ""


class _ImportReporter:
    """A meta path finder that finds nothing and reports every import (imports of the
    analysis take seconds in a fresh worker)."""

    def __init__(self, beat: Heartbeat) -> None:
        self.beat = beat

    def find_spec(self, name: str, path: Any = None, target: Any = None) -> None:
        self.beat(f"import {name}")


def _numba_listener(beat: Heartbeat) -> Any:
    """A context that makes every numba compiler pass progress (compiling the planners takes
    seconds in a fresh worker with an empty cache)."""
    from numba.core import event

    class CompilerPasses(event.Listener):
        def on_start(self, ev: Any) -> None:
            beat("numba compile")

        def on_end(self, ev: Any) -> None:
            beat("numba compile")

    return event.install_listener("numba:run_pass", CompilerPasses())


@contextmanager
def reporting_progress(beat: Heartbeat) -> Iterator[None]:
    """Send ``beat`` every stage of the analysis, part of the read, import and numba
    compiler pass inside the block."""
    from sttlog.io.progress import reporting

    finder = _ImportReporter(beat)
    sys.meta_path.insert(0, finder)
    try:
        try:
            listen: Any = _numba_listener(beat)
        except ImportError:  # pragma: no cover - numba is a dependency
            listen = nullcontext()
        with listen, reporting(beat):
            yield
    finally:
        sys.meta_path.remove(finder)


def dask_sender() -> tuple[Send, str, str]:
    """``(send, key, worker)`` on a Dask worker: ``send`` logs an event on
    :data:`PROGRESS_TOPIC` through the worker's client and returns once the scheduler has it
    (so the last report before a hang that holds the GIL is not stuck in a buffer)."""
    from distributed import get_client, get_worker

    worker = get_worker()
    client = get_client()
    key = str(worker.get_current_task())

    def send(msg: dict[str, Any]) -> None:
        client.log_event(PROGRESS_TOPIC, msg)

    return send, key, str(worker.address)


def run_tracked(task_function: Callable[[LogTask], FleetRow], task: LogTask) -> FleetRow:
    """Run ``task_function(task)`` on a Dask worker, reporting its progress to the driver.

    The first message ("start") is sent before anything else runs; then every stage of the
    task (:func:`run_log_task`: hash, read, identify, replan, report, ...), every part of
    the read, every import and every numba compiler pass is progress (throttled, see
    :class:`Heartbeat`). Outside a worker it just runs the task.
    """
    try:
        send, key, worker = dask_sender()
    except (ImportError, ValueError):  # not on a Dask worker
        return task_function(task)
    beat = Heartbeat(send, key, worker)
    beat("start")
    with reporting_progress(beat):
        return task_function(task)
