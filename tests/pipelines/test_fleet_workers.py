"""The cluster: one thread per worker, and a worker that dies is a failed row, not a dead run."""

from __future__ import annotations

import json
import os
import threading

import cloudpickle
import pytest

from pipelines.fleet import (
    FleetSpec,
    exit_status,
    fleet_client,
    plan_tasks,
    run_fleet,
    run_meta,
)
from pipelines.fleet_inputs import expand_logs
from sttlog.analysis.pipeline import AnalyzeOptions

from . import crashing

#: The hang test's timeout, s of a task's own time without progress: several times the
#: longest step of a healthy analysis without a report (about 1 s of CPU, cold caches).
HANG_S = 5.0


def test_local_cluster_workers_run_one_thread_each(cluster_client):
    workers = cluster_client.scheduler_info()["workers"]
    assert len(workers) == 2
    assert [w["nthreads"] for w in workers.values()] == [1, 1]
    env = cluster_client.run(lambda: (os.environ.get("OMP_NUM_THREADS"),
                                      os.environ.get("NUMBA_NUM_THREADS")))
    assert list(env.values()) == [("1", "1"), ("1", "1")]


def test_a_worker_crash_is_a_failed_row_and_the_other_logs_finish(fleet_logs, tmp_path):
    # a cluster of its own: the crashed worker's restart is the nanny's business, and the
    # shared cluster of the other tests must not wait on it (a CI run once waited forever)
    cloudpickle.register_pickle_by_value(crashing)
    logs = expand_logs([str(fleet_logs.path("sortie_a")), str(fleet_logs.path("sortie_b"))])
    spec = FleetSpec(out_dir=tmp_path, options=AnalyzeOptions(rigorous=False),
                     recording=False)
    with fleet_client(None, 2, dashboard_address=":0") as client:
        rows = run_fleet(client, plan_tasks(logs, spec), tmp_path, run_meta(spec, client),
                         task_function=crashing.crash_or_analyse)
    by_name = {r.name: r for r in rows}
    assert [r.name for r in rows] == ["sortie_a", "sortie_b"]
    assert by_name["sortie_a"].ok and by_name["sortie_a"].a_psi is not None, \
        by_name["sortie_a"].reason
    crashed = by_name["sortie_b"]
    assert crashed.status == "failed"
    assert crashed.reason.startswith("worker crashed: KilledWorker")
    assert crashed.sha256 is not None and len(crashed.sha256) == 64
    assert exit_status(rows) == 1
    record = json.loads((tmp_path / "sortie_b" / "fleet_task.json").read_text())
    assert record["status"] == "failed" and record["row"]["reason"] == crashed.reason
    table = json.loads((tmp_path / "fleet.json").read_text())
    assert table["counts"] == {"logs": 2, "ok": 1, "failed": 1, "skipped": 0}


@pytest.mark.slow
def test_logs_that_hang_their_worker_are_failed_after_the_hang_timeout(fleet_logs, tmp_path):
    """One log spins in C holding the GIL, one blocks with it released; the healthy log is
    ok. The timeout counts each task's own time without progress (not the busy machine's
    run-queue waits), and the healthy task reports progress at least every ~1 s of CPU
    (imports and numba compiler passes included), so this holds with every core busy."""
    cloudpickle.register_pickle_by_value(crashing)
    logs = expand_logs([str(fleet_logs.path(n)) for n in ("sortie_a", "sortie_b", "sortie_c")])
    spec = FleetSpec(out_dir=tmp_path, options=AnalyzeOptions(rigorous=False),
                     recording=False)
    rows: list = []
    with fleet_client(None, 2, dashboard_address=":0", allowed_failures=0) as client:
        def run() -> None:
            rows.extend(run_fleet(client, plan_tasks(logs, spec), tmp_path,
                                  run_meta(spec, client), hang_timeout_s=HANG_S,
                                  task_function=crashing.hang_or_analyse))

        worker = threading.Thread(target=run, daemon=True)
        worker.start()
        worker.join(300)  # a guard against a hung test, not a timing assertion
        assert not worker.is_alive(), "the hung logs were never failed"
    by_name = {r.name: r for r in rows}
    assert by_name["sortie_a"].ok and by_name["sortie_a"].a_psi is not None, \
        by_name["sortie_a"].reason
    for name in ("sortie_b", "sortie_c"):
        hung = by_name[name]
        assert hung.status == "failed", hung
        assert hung.reason.startswith("hung: no progress for "), hung.reason
        assert f"(hang timeout {HANG_S:g} s) after stage 'start'" in hung.reason
        assert "\n" not in hung.reason
        record = json.loads((tmp_path / name / "fleet_task.json").read_text())
        assert record["row"]["reason"] == hung.reason


def test_the_local_cluster_never_restarts_a_worker_for_a_late_heartbeat(cluster_client):
    assert cluster_client.run_on_scheduler(lambda dask_scheduler: dask_scheduler.worker_ttl) \
        is None


def test_the_driver_hands_out_one_task_per_thread_largest_log_first(cluster_client,
                                                                    fleet_logs, tmp_path):
    """Dask would queue a small fleet's tasks on the workers at once (a group of fewer than
    twice the threads is not held back by worker-saturation), where a log waits behind a
    long one or dies with a hung one; the driver hands out one per free thread instead."""
    cloudpickle.register_pickle_by_value(crashing)
    names = ("sortie_a", "sortie_b", "sortie_c", "sortie_x")
    logs = expand_logs([str(fleet_logs.path(n)) for n in names])
    spec = FleetSpec(out_dir=tmp_path, recording=False)
    seen = cluster_client.run_on_scheduler(
        lambda dask_scheduler: len(dask_scheduler.transition_log))
    rows = run_fleet(cluster_client, plan_tasks(logs, spec), tmp_path,
                     run_meta(spec, cluster_client), task_function=crashing.quick_row)
    assert [r.name for r in rows] == list(names)
    log = cluster_client.run_on_scheduler(
        lambda dask_scheduler: [(str(t[0]), t[1], t[2]) for t in
                                list(dask_scheduler.transition_log)[seen:]
                                if str(t[0]).startswith("sttlog-fleet-")])
    running, most, started = 0, 0, []
    for key, start, finish in log:
        if finish == "processing":
            running += 1
            started.append(key.rsplit("-", 1)[1])
        if start == "processing":
            running -= 1
        most = max(most, running)
    assert 1 <= most <= 2  # never more than the cluster's threads
    sizes = {n: fleet_logs.path(n).stat().st_size for n in names}
    assert started == sorted(names, key=lambda n: -sizes[n])
