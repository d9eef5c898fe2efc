"""The cluster: one thread per worker, and a worker that dies is a failed row, not a dead run."""

from __future__ import annotations

import json
import os
import threading

import cloudpickle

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


def test_local_cluster_workers_run_one_thread_each(cluster_client):
    workers = cluster_client.scheduler_info()["workers"]
    assert len(workers) == 2
    assert [w["nthreads"] for w in workers.values()] == [1, 1]
    env = cluster_client.run(lambda: (os.environ.get("OMP_NUM_THREADS"),
                                      os.environ.get("NUMBA_NUM_THREADS")))
    assert list(env.values()) == [("1", "1"), ("1", "1")]


def test_a_worker_crash_is_a_failed_row_and_the_other_logs_finish(cluster_client, fleet_logs,
                                                                  tmp_path):
    cloudpickle.register_pickle_by_value(crashing)
    logs = expand_logs([str(fleet_logs.path("sortie_a")), str(fleet_logs.path("sortie_b"))])
    spec = FleetSpec(out_dir=tmp_path, options=AnalyzeOptions(rigorous=False),
                     recording=False)
    rows = run_fleet(cluster_client, plan_tasks(logs, spec), tmp_path,
                     run_meta(spec, cluster_client), task_function=crashing.crash_or_analyse)
    by_name = {r.name: r for r in rows}
    assert [r.name for r in rows] == ["sortie_a", "sortie_b"]
    assert by_name["sortie_a"].ok and by_name["sortie_a"].a_psi is not None
    crashed = by_name["sortie_b"]
    assert crashed.status == "failed"
    assert crashed.reason.startswith("worker crashed: KilledWorker")
    assert crashed.sha256 is not None and len(crashed.sha256) == 64
    assert exit_status(rows) == 1
    record = json.loads((tmp_path / "sortie_b" / "fleet_task.json").read_text())
    assert record["status"] == "failed" and record["row"]["reason"] == crashed.reason
    table = json.loads((tmp_path / "fleet.json").read_text())
    assert table["counts"] == {"logs": 2, "ok": 1, "failed": 1, "skipped": 0}
    # the nanny restarts the dead worker: the cluster is whole again for the next run
    cluster_client.wait_for_workers(2, timeout=60)


def test_a_log_that_hangs_its_worker_is_failed_after_the_hang_timeout(fleet_logs, tmp_path):
    cloudpickle.register_pickle_by_value(crashing)
    logs = expand_logs([str(fleet_logs.path("sortie_a")), str(fleet_logs.path("sortie_c"))])
    spec = FleetSpec(out_dir=tmp_path, options=AnalyzeOptions(rigorous=False),
                     recording=False)
    rows: list = []
    with fleet_client(None, 2, dashboard_address=":0", allowed_failures=0,
                      hang_timeout_s=20) as client:  # margin for a busy machine
        def run() -> None:
            rows.extend(run_fleet(client, plan_tasks(logs, spec), tmp_path,
                                  run_meta(spec, client),
                                  task_function=crashing.hang_or_analyse))

        worker = threading.Thread(target=run, daemon=True)
        worker.start()
        worker.join(120)  # a guard against a hung test, not a timing assertion
        assert not worker.is_alive(), "the hung log was never failed"
    by_name = {r.name: r for r in rows}
    assert by_name["sortie_a"].ok
    hung = by_name["sortie_c"]
    assert hung.status == "failed" and hung.reason.startswith("worker crashed: KilledWorker")
    assert "hang timeout" in hung.reason and "\n" not in hung.reason
