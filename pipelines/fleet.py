"""The fleet pipeline: many logs, one Dask task each, one table of coefficients.

Stages, each a small function::

    expand_logs(patterns)                     -> log paths          (pipelines.fleet_inputs)
    plan_tasks(paths, spec)                   -> LogTask per log
    fleet_client(scheduler, workers)          -> dask.distributed Client (local or remote)
    warm_workers(client, recording)           -> every worker imports the analysis and loads
                                                 its numba kernels, all at once, before the
                                                 first log (pipelines.fleet_warm)
    run_fleet(client, tasks, out_dir)         -> FleetRow per log, as the tasks finish;
                                                 fleet.csv / fleet.json rewritten each time
    write_fleet_report(rows, out_dir, meta)   -> fleet_report.html
    exit_status(rows)                         -> 0 all ok, 1 some failed

Each task (:func:`pipelines.fleet_task.run_log_task`) writes its log's outputs into
DIR/<name>/ before it returns, so nothing finished is lost if the run dies. Every file is
written atomically.
"""

from __future__ import annotations

import contextlib
import json
import os
import threading
import time
import uuid
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from pipelines.fleet_airframes import airframes_json
from pipelines.fleet_inputs import content_hash, expand_logs, output_names
from pipelines.fleet_row import FleetRow, failed_row, fleet_csv, fleet_json
from pipelines.fleet_task import (
    PROGRESS_TOPIC,
    LogTask,
    run_log_task,
    run_tracked,
    settings_fingerprint,
    write_record,
)
from pipelines.fleet_warm import WarmReport, warm_workers
from pipelines.fleet_watch import DEFAULT_HANG_TIMEOUT_S, HangWatch, Stuck

__all__ = [
    "DEFAULT_HANG_TIMEOUT_S",
    "EXIT_OK",
    "EXIT_PARTIAL",
    "EXIT_USAGE",
    "FILES",
    "ONE_THREAD_ENV",
    "FleetSpec",
    "WarmReport",
    "default_workers",
    "exit_status",
    "expand_logs",
    "fleet_client",
    "plan_tasks",
    "run_fleet",
    "warm_workers",
    "write_fleet_report",
    "write_fleet_tables",
]

#: Exit status of `sttlog fleet`: every log ok (or up to date) / some failed / bad usage.
EXIT_OK, EXIT_PARTIAL, EXIT_USAGE = 0, 1, 2

#: The fleet's own files in DIR.
FILES = {"csv": "fleet.csv", "json": "fleet.json", "report": "fleet_report.html"}

#: Worker environment: one thread for every numeric library (1 task = 1 core).
ONE_THREAD_ENV = {k: "1" for k in ("OMP_NUM_THREADS", "MKL_NUM_THREADS",
                                   "OPENBLAS_NUM_THREADS", "VECLIB_MAXIMUM_THREADS",
                                   "NUMEXPR_NUM_THREADS", "NUMBA_NUM_THREADS")}

#: Dask's ``retries`` of each task: a task that raises (not a bad log, which is a failed
#: row, but e.g. an OSError writing its outputs) is run again this often before it fails.
TASK_RETRIES = 2

#: Least time between two rewrites of fleet.csv / fleet.json while a run goes on, s.
TABLES_INTERVAL_S = 2.0

RowCallback = Callable[[FleetRow, int, int], None]  # (row, done, total)
TaskFunction = Callable[[LogTask], FleetRow]


@dataclass(frozen=True)
class FleetSpec:
    """The settings that apply to every log of the run.

    Attributes
    ----------
    out_dir : Path, DIR.
    reader_doc : dict, the reader's part of --config.
    topics : dict, role -> topic overrides.
    options : sttlog.analysis.pipeline.AnalyzeOptions
    recording : bool, write each log's recording.rrd.
    force : bool, re-analyse logs whose outputs are up to date.
    airframe : str or None, ``[vehicle] airframe`` of --config: the airframe of every log
        (None: each log's own vehicle id, else its folder; :mod:`pipelines.fleet_airframes`).
        Not part of the fingerprint: it groups the rows, it does not change an analysis.
    """

    out_dir: Path
    reader_doc: dict[str, Any] = field(default_factory=dict)
    topics: dict[str, str | None] = field(default_factory=dict)
    options: Any = None
    recording: bool = True
    force: bool = False
    airframe: str | None = None

    def fingerprint(self) -> str:
        """The settings' fingerprint (see :func:`pipelines.fleet_task.settings_fingerprint`)."""
        from sttlog.analysis.pipeline import AnalyzeOptions

        return settings_fingerprint(self.reader_doc, self.topics,
                                    self.options or AnalyzeOptions(), self.recording)


def plan_tasks(logs: tuple[Path, ...], spec: FleetSpec, run_id: str | None = None
               ) -> tuple[LogTask, ...]:
    """One :class:`LogTask` per log, in the order of ``logs``.

    ``run_id`` (default: a new random token) tags the records this run writes.

    Raises
    ------
    InputError
        DIR is one of the logs.
    """
    from sttlog.analysis.pipeline import AnalyzeOptions
    from sttlog.errors import InputError

    out = spec.out_dir.resolve()
    if out in logs:
        raise InputError(f"the output folder {spec.out_dir} is one of the logs; choose another "
                         "folder", setting="out_dir")
    fp = spec.fingerprint()
    run = run_id or uuid.uuid4().hex[:12]
    return tuple(
        LogTask(name=n, path=str(p), out_dir=str(out / n), reader_doc=spec.reader_doc,
                topics=spec.topics, options=spec.options or AnalyzeOptions(),
                recording=spec.recording, force=spec.force, fingerprint=fp, run_id=run)
        for p, n in zip(logs, output_names(logs), strict=True))


def default_workers(n_logs: int | None = None) -> int:
    """Workers of the local cluster: one per CPU this process may use, at most one per log."""
    try:
        cpus = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cpus = os.cpu_count() or 1
    return max(1, min(cpus, n_logs)) if n_logs else max(1, cpus)


@contextlib.contextmanager
def fleet_client(scheduler: str | None = None, workers: int | None = None, *,
                 dashboard_address: str = ":8787", timeout_s: float = 20.0,
                 allowed_failures: int = 1) -> Iterator[Any]:
    """A dask.distributed Client: to ``scheduler``, else to a new LocalCluster.

    The local cluster has ``workers`` worker processes (default :func:`default_workers`),
    one thread each, and :data:`ONE_THREAD_ENV` in their environment; a task whose worker
    dies is retried ``allowed_failures`` times before its log fails (``KilledWorker``). Both
    are closed on exit; an existing cluster is left running (and keeps its own settings).

    The local cluster never restarts a worker for being late to heartbeat (the scheduler's
    ``worker-ttl`` is off): on a busy machine a healthy worker can be silent for many
    seconds. Hangs are told by the tasks' own progress instead (:func:`run_fleet`,
    :mod:`pipelines.fleet_watch`).

    Raises
    ------
    InputError
        The scheduler cannot be reached.
    """
    from distributed import Client, LocalCluster

    from sttlog.errors import InputError

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=f"{timeout_s}s")
        except (OSError, TimeoutError, ValueError) as err:
            raise InputError(f"cannot reach the Dask scheduler at {scheduler}: {err}") from err
        try:
            yield client
        finally:
            client.close()
        return
    import dask

    # saturation 1: a worker holds only the task it runs (none queued behind a long log);
    # allowed-failures: a log whose task kills its worker is retried once, then failed.
    # worker-ttl None: no restart for a missed heartbeat (a busy machine), see run_fleet.
    settings: dict[str, Any] = {"distributed.scheduler.worker-saturation": 1.0,
                                "distributed.scheduler.allowed-failures": allowed_failures,
                                "distributed.scheduler.worker-ttl": None}
    with dask.config.set(settings):
        cluster = LocalCluster(n_workers=workers or default_workers(), threads_per_worker=1,
                               processes=True, dashboard_address=dashboard_address,
                               env=dict(ONE_THREAD_ENV))
    try:
        client = Client(cluster)
        try:
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


def _log_size(path: str) -> int:
    p = Path(path)
    with contextlib.suppress(OSError):
        if p.is_file():
            return p.stat().st_size
        return sum(f.stat().st_size for f in p.rglob("*") if f.is_file())
    return 0


def _crashed_row(task: LogTask, err: BaseException, hung: str | None = None) -> FleetRow:
    """The row of a task that did not return (its worker died, or it could not run);
    ``hung``: the reason when the hang watch restarted its worker."""
    from distributed import KilledWorker

    try:
        sha: str | None = content_hash(Path(task.path))
    except OSError:
        sha = None
    if hung is not None and isinstance(err, KilledWorker):
        reason = hung
    elif isinstance(err, KilledWorker):  # dask's message: first sentence, one line
        first = " ".join(str(err).split()).split(". ")[0].rstrip(".")
        reason = (f"worker crashed: KilledWorker: {first} (killed by the log, out of "
                  "memory, or hung past the hang timeout)")
    else:
        reason = f"task failed: {type(err).__name__}: {err}"
    row = failed_row(task.name, task.path, sha, reason)
    with contextlib.suppress(Exception):  # best effort: the table has the row anyway
        from sttlog.analysis.outputs import FILES as ANALYSIS_FILES

        out = Path(task.out_dir)
        out.mkdir(parents=True, exist_ok=True)
        for name in ANALYSIS_FILES.values():
            (out / name).unlink(missing_ok=True)
        write_record(out, row, task.fingerprint, [], task.run_id)
    return row


def run_meta(spec: FleetSpec, client: Any | None = None, **extra: Any) -> dict[str, Any]:
    """fleet.json's header: the settings and where the run ran."""
    import sttlog

    o = spec.options
    meta: dict[str, Any] = {
        "format": "sttlog-fleet/1",
        "sttlog": sttlog.__version__,
        "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        "out": str(spec.out_dir.resolve()),
        "settings": {
            "fingerprint": spec.fingerprint(),
            "topics": {k: v for k, v in spec.topics.items() if v is not None},
            "reader_config": spec.reader_doc,
            "acceptance_radius": None if o is None else o.acceptance_radius,
            "rigorous": None if o is None else o.rigorous,
            "dubins": None if o is None else o.dubins,
            "given": {} if o is None else {k: v for k, v in vars(o.coefficients).items()
                                           if v is not None},
            "waypoints_file": o is not None and o.waypoints is not None,
            "recording": spec.recording,
            "force": spec.force,
            "airframe": spec.airframe,
        },
    }
    if client is not None:
        info = client.scheduler_info()
        workers = info.get("workers", {})
        meta["scheduler"] = info.get("address")
        meta["workers"] = len(workers)
        meta["threads"] = sum(int(w.get("nthreads", 0)) for w in workers.values())
    meta.update(extra)
    return meta


def write_fleet_tables(rows: tuple[FleetRow, ...] | list[FleetRow], out_dir: Path,
                       meta: dict[str, Any]) -> dict[str, Path]:
    """Write DIR/fleet.csv and DIR/fleet.json (with the airframes' histories of the rows,
    grouped as :func:`pipelines.fleet_airframes.airframe_of` says), each atomically."""
    from sttlog.atomic import atomic_output

    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {"csv": out_dir / FILES["csv"], "json": out_dir / FILES["json"]}
    with atomic_output(paths["csv"], "w") as fh:
        fh.write(fleet_csv(rows))
    with atomic_output(paths["json"], "w") as fh:
        airframes = airframes_json(rows, (meta.get("settings") or {}).get("airframe"))
        fh.write(json.dumps(fleet_json(rows, meta, airframes), indent=2, allow_nan=False)
                 + "\n")
    return paths


def write_fleet_report(rows: tuple[FleetRow, ...] | list[FleetRow], out_dir: Path,
                       meta: dict[str, Any]) -> Path:
    """Write DIR/fleet_report.html atomically."""
    from sttlog.report.fleet import write_fleet_page

    return write_fleet_page(rows, meta, out_dir / FILES["report"])


def run_fleet(
    client: Any,
    tasks: tuple[LogTask, ...],
    out_dir: Path,
    meta: dict[str, Any],
    *,
    on_row: RowCallback | None = None,
    task_function: TaskFunction = run_log_task,
    hang_timeout_s: float | None = DEFAULT_HANG_TIMEOUT_S,
    retries: int = TASK_RETRIES,
) -> tuple[FleetRow, ...]:
    """Run one task per log on ``client``; gather the rows as they finish.

    The driver hands the cluster one task per thread of its workers and the next as one
    finishes, largest log first (shorter tail; no log queued on a worker behind a long or a
    hung one: Dask queues a small fleet's tasks on the workers at once, worker-saturation
    holding back only groups of more than twice the threads). While the run goes on, DIR/fleet.csv
    and DIR/fleet.json are rewritten with the rows so far after a finished task, at most
    every :data:`TABLES_INTERVAL_S` (or ten times a rewrite's own time: a rewrite costs
    O(rows), so a fleet of thousands would otherwise spend O(rows^2) on them), and always
    after the last one; each log's own record (DIR/<name>/fleet_task.json) is written as it
    finishes. A task that does
    not return (worker killed: ``KilledWorker``, or any other error) is a failed row.

    Hangs: each task reports its progress (:func:`pipelines.fleet_task.run_tracked`); a task
    that goes ``hang_timeout_s`` of its own time without progress (busy-machine waits do not
    count, :mod:`pipelines.fleet_watch`) has its worker restarted, which Dask counts as a
    worker death: the log is retried (``allowed-failures`` of the cluster) and then failed,
    its reason saying that it hung and after which stage.

    Parameters
    ----------
    client : distributed.Client
    tasks : tuple of LogTask
    out_dir : Path
        DIR.
    meta : dict
        fleet.json's header (see :func:`run_meta`).
    on_row : callable, optional
        Called with (row, done, total) after each log.
    task_function : callable
        What each task runs (default :func:`run_log_task`), inside
        :func:`pipelines.fleet_task.run_tracked`.
    hang_timeout_s : float or None
        s of a task's own time without progress before its worker is restarted (None: never).
    retries : int
        Dask's ``retries`` of each task (a task that raises is run again).

    Returns
    -------
    tuple of FleetRow
        In the order of ``tasks``.
    """
    from distributed import wait

    out_dir.mkdir(parents=True, exist_ok=True)
    watch = HangWatch(hang_timeout_s) if hang_timeout_s else None
    if watch is not None:
        client.subscribe_topic(PROGRESS_TOPIC, watch.event)
    token = uuid.uuid4().hex[:8]
    by_key: dict[str, int] = {}
    sizes = [_log_size(t.path) for t in tasks]
    # largest first, so that the run ends on short logs; the driver hands the cluster one
    # task per free thread (below): Dask queues small fleets' tasks on the workers at once
    # (only groups of more than twice the threads are held back by worker-saturation), and
    # a log queued on a worker waits there behind a long log, or dies with a hung one
    queue = sorted(range(len(tasks)), key=lambda j: -sizes[j])
    queue.reverse()  # popped from the end

    def submit() -> Any:
        i = queue.pop()
        t = tasks[i]
        fut = client.submit(run_tracked, task_function, t,
                            key=f"sttlog-fleet-{token}-{i}-{t.name}", pure=False,
                            priority=sizes[i], retries=retries)
        by_key[fut.key] = i
        return fut

    rows: list[FleetRow | None] = [None] * len(tasks)
    hung: dict[str, str] = {}
    poll = 1.0 if watch is None else min(1.0, max(0.05, watch.timeout_s / 10))
    stop = threading.Event()
    monitor = None
    if watch is not None:  # its own thread: the main loop may wait on a hung worker (below)
        monitor = threading.Thread(target=_watch_loop, args=(client, watch, hung, stop, poll),
                                   name="sttlog-fleet-hang-watch", daemon=True)
        monitor.start()
    t0 = time.perf_counter()
    next_write = t0  # the first finished log is written at once
    done = 0
    pending = {submit() for _ in range(min(len(queue), _threads(client)))}
    try:
        while pending or queue:
            if pending:
                try:
                    finished, pending = wait(pending, timeout=poll,
                                             return_when="FIRST_COMPLETED")
                except TimeoutError:
                    finished = set()
            else:
                finished = set()
            if queue and (finished or not pending):
                # the threads now (workers join and leave); one task each
                free = _threads(client) - len(pending)
                pending |= {submit() for _ in range(min(len(queue), max(free,
                                                                        int(not pending))))}
            for fut in sorted(finished, key=lambda f: by_key[f.key]):
                i = by_key[fut.key]
                if watch is not None:
                    watch.forget(fut.key)
                try:
                    # the result lives on the worker, which may run a hung task by now:
                    # this waits until the watch restarts it (Dask then redoes the task,
                    # which finds its own record: pipelines.fleet_task.run_log_task)
                    row = fut.result()
                except Exception as err:  # the task boundary: a worker crash is this log's
                    row = _recorded_row(tasks[i]) or _crashed_row(  # failure
                        tasks[i], err, hung.get(fut.key))
                fut.release()
                rows[i] = row
                done += 1
                now = time.perf_counter()
                if done == len(tasks) or now >= next_write:
                    finished_rows = [r for r in rows if r is not None]
                    write_fleet_tables(finished_rows, out_dir,
                                       {**meta, "complete": done == len(tasks),
                                        "wall_time_s": now - t0})
                    spent = time.perf_counter() - now
                    # a rewrite costs O(rows): at most ~10 % of the driver's time on it
                    next_write = time.perf_counter() + max(TABLES_INTERVAL_S, 10.0 * spent)
                if on_row is not None:
                    on_row(row, done, len(tasks))
    finally:
        stop.set()
        if monitor is not None:
            monitor.join(60)
        if watch is not None:
            with contextlib.suppress(Exception):
                client.unsubscribe_topic(PROGRESS_TOPIC)
    return tuple(r for r in rows if r is not None)


def _threads(client: Any) -> int:
    """Threads of the cluster's workers now (at least 1: a task then waits for a worker)."""
    try:
        return max(1, sum(int(n) for n in client.nthreads().values()))
    except Exception:  # the scheduler busy: one task at a time until it answers
        return 1


def _watch_loop(client: Any, watch: HangWatch, hung: dict[str, str], stop: threading.Event,
                poll: float) -> None:
    """Every ``poll`` s until ``stop``: restart the worker of each stuck task."""
    while not stop.wait(poll):
        for stuck in watch.stuck():
            _restart_stuck(client, watch, stuck, hung)


def _recorded_row(task: LogTask) -> FleetRow | None:
    """The ok row this run's task recorded for ``task`` (its result was lost after it
    finished, with a restarted worker), else None."""
    from pipelines.fleet_task import read_record

    record = read_record(Path(task.out_dir))
    if record is None or not task.run_id or record.get("run_id") != task.run_id \
            or record.get("status") != "ok":
        return None
    try:
        return FleetRow.from_json(record["row"])
    except (KeyError, TypeError, ValueError):
        return None


def _restart_stuck(client: Any, watch: HangWatch, stuck: Stuck, hung: dict[str, str]
                   ) -> None:
    """Restart the worker of a stuck task (if it still runs it), its reason in ``hung``
    first (the task's KilledWorker may come back before the restart returns)."""
    watch.restarted(stuck.key)  # this attempt is over; a retry is watched anew
    try:
        running = client.processing([stuck.worker]).get(stuck.worker, ())
    except Exception:  # the worker is gone already: Dask reschedules its task
        return
    if stuck.key not in {str(k) for k in running}:
        return  # a late report of a task that has moved on or finished
    hung[stuck.key] = stuck.reason(watch.timeout_s)
    with contextlib.suppress(Exception):  # a failed restart: the scheduler removes it
        client.restart_workers([stuck.worker], raise_for_error=False)


def exit_status(rows: tuple[FleetRow, ...] | list[FleetRow]) -> int:
    """0 when every log is ok (analysed or up to date), 1 when any failed."""
    return EXIT_OK if all(r.ok for r in rows) else EXIT_PARTIAL

