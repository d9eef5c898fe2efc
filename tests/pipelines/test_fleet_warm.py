"""The workers' warm-up: imports and kernel loads before the first log, never a lost log."""

from __future__ import annotations

import asyncio
import json
import sys

import pytest

from pipelines.fleet import FleetSpec, plan_tasks, run_fleet, run_meta, warm_workers
from pipelines.fleet_inputs import expand_logs
from pipelines.fleet_task import LogTask, run_log_task
from pipelines.fleet_warm import (
    MODULES,
    RECORDING_MODULES,
    WARM_TOPIC,
    WarmReport,
    WarmUp,
    warm_worker,
)
from sttlog.analysis.pipeline import AnalyzeOptions
from sttlog.jit import compiled
from tests.fresh import run_fresh

MISSING = "sttlog_no_such_module"


def test_a_failed_import_is_reported_and_the_warm_up_goes_on():
    report = warm_worker(modules=(MISSING, "sttlog.angles"))
    assert not report.ok
    assert report.error.startswith(f"{MISSING}: ModuleNotFoundError")
    assert report.modules == 1  # the one after the failure imported all the same
    assert WarmReport.from_json(json.loads(json.dumps(report.to_json(), allow_nan=False))) \
        == report


class _Worker:
    """The little of a dask Worker that the plugin's setup uses."""

    address = "tcp://127.0.0.1:1"

    def __init__(self) -> None:
        self.events: list[tuple[str, dict]] = []

    def log_event(self, topic: str, msg: dict) -> None:
        self.events.append((topic, msg))


def test_the_plugin_setup_warms_the_process_and_logs_its_report():
    plugin, worker = WarmUp(recording=False), _Worker()
    asyncio.run(plugin.setup(worker))
    report = plugin.report
    assert report is not None and report.ok, report
    assert report.modules == len(MODULES) and report.worker == worker.address
    assert all(name in sys.modules for name in MODULES)
    assert worker.events == [(WARM_TOPIC, report.to_json())]


def test_a_failing_setup_is_a_report_not_an_exception():
    plugin, worker = WarmUp(modules=(MISSING,)), _Worker()
    asyncio.run(plugin.setup(worker))
    assert plugin.report is not None and not plugin.report.ok
    assert MISSING in plugin.report.error and worker.events[0][1]["ok"] is False


#: In a fresh interpreter: warm up, then analyse a log (argv[1], out folder argv[2]); print
#: the modules and kernel versions the analysis still had to import or load.
AFTER_WARM_UP = """
import json, sys
from pathlib import Path
from pipelines.fleet_task import LogTask, run_log_task
from pipelines.fleet_warm import warm_worker
from sttlog import jit
from sttlog.analysis.pipeline import AnalyzeOptions
report = warm_worker(recording=True)
before = set(sys.modules)
versions = lambda: sum(len(d.overloads) for d in jit._cached_kernels)
loaded = versions()
row = run_log_task(LogTask(name="w", path=sys.argv[1], out_dir=sys.argv[2],
                           options=AnalyzeOptions(rigorous=True)))
new = sorted(set(sys.modules) - before)
print(json.dumps({"warm": report.to_json(), "ok": row.ok, "loaded": loaded,
                  "new_versions": versions() - loaded,
                  "new_packages": sorted({m.split(".")[0] for m in new} - {
                      m.split(".")[0] for m in before}),
                  "new_sttlog": [m for m in new if m.split(".")[0] in ("sttlog", "pipelines")]}))
"""


@pytest.mark.slow
def test_after_the_warm_up_a_log_imports_no_package_and_loads_no_kernel(fleet_logs, tmp_path):
    log = fleet_logs.path("sortie_a")
    # in this process first: numba's cache holds every kernel version the analysis uses
    assert run_log_task(LogTask(name="c", path=str(log), out_dir=str(tmp_path / "c"),
                                options=AnalyzeOptions(rigorous=True))).ok
    code = f"import sys\nsys.argv[1:] = {[str(log), str(tmp_path / 'w')]!r}\n{AFTER_WARM_UP}"
    proc = run_fresh(code, timeout=300)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout.strip().splitlines()[-1])
    assert doc["warm"]["ok"], doc["warm"]
    assert doc["warm"]["modules"] == len(MODULES) + len(RECORDING_MODULES)
    assert doc["ok"]
    assert doc["warm"]["kernels"] >= 10 and doc["loaded"] >= doc["warm"]["kernels"]
    assert doc["new_versions"] == 0  # every kernel the log ran was loaded by the warm-up
    assert doc["new_packages"] == []
    assert doc["new_sttlog"] == []


@pytest.mark.slow
def test_warm_workers_warm_each_worker_and_a_failed_warm_up_loses_no_log(
        cluster_client, fleet_logs, tmp_path):
    failed = warm_workers(cluster_client, recording=False, modules=(MISSING,))
    assert len(failed) == 2 and not any(r.ok for r in failed)
    assert all(MISSING in (r.error or "") and r.worker for r in failed)
    # the workers run their logs as without a warm-up
    logs = expand_logs([str(fleet_logs.path("sortie_b"))])
    spec = FleetSpec(out_dir=tmp_path, options=AnalyzeOptions(rigorous=False),
                     recording=False)
    rows = run_fleet(cluster_client, plan_tasks(logs, spec), tmp_path,
                     run_meta(spec, cluster_client))
    truth = fleet_logs.truth["sortie_b"]
    assert rows[0].ok and rows[0].a_psi == pytest.approx(truth.a_psi, rel=0.05)
    # the warm-up proper: every worker reports, and has the analysis imported
    reports = warm_workers(cluster_client, recording=False)
    workers = set(cluster_client.scheduler_info()["workers"])
    assert {r.worker for r in reports} == workers and all(r.ok for r in reports), reports
    assert all(r.modules == len(MODULES) for r in reports)
    imported = cluster_client.run(lambda: all(m in sys.modules for m in MODULES))
    assert list(imported.values()) == [True, True]


def _after_wrap_pi_cached(probe: str) -> list:
    """The last line (JSON) of ``probe`` run in a fresh process, after another fresh
    process has called wrap_pi_scalar (so its float64 version is in numba's cache)."""
    first = run_fresh("from sttlog.angles import wrap_pi_scalar; wrap_pi_scalar(4.0)")
    assert first.returncode == 0, first.stderr
    proc = run_fresh(probe)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.skipif(not compiled(), reason="STTLOG_NO_JIT=1: the kernels run as plain "
                    "Python, there is no numba cache to load")
def test_the_cached_kernels_load_once():
    # a fresh process compiles (or loads) wrap_pi_scalar by calling it, so its cache holds
    # the float64 version; the next fresh process loads it without calling it, once
    n1, n2, sigs = _after_wrap_pi_cached(
        "import json; import sttlog.angles as a; from sttlog.jit import load_cached\n"
        "n1 = load_cached(); n2 = load_cached()\n"
        "print(json.dumps([n1, n2, [str(s) for s in a.wrap_pi_scalar.signatures]]))")
    assert n1 >= 1 and n2 == 0
    assert "(float64,)" in sigs


@pytest.mark.skipif(not compiled(), reason="STTLOG_NO_JIT=1: the kernels run as plain "
                    "Python, there is no numba cache to load")
def test_load_cached_of_some_modules_loads_only_theirs():
    # wrap_pi_scalar's float64 version is in the cache (a fresh process called it); asked
    # for sttlog.angles only, load_cached loads it and nothing of the other modules
    # imported (the planners', whose cached versions the suite has made as well)
    n, mods, kernels = _after_wrap_pi_cached(
        "import json; import sttlog.angles as a; import sttlog.planning.rigorous\n"
        "from sttlog.jit import load_cached, _cached_kernels\n"
        "n = load_cached(('sttlog.angles',))\n"
        "mods = sorted({d.py_func.__module__ for d in _cached_kernels if d.overloads})\n"
        "print(json.dumps([n, mods, len(_cached_kernels)]))")
    assert n >= 1 and mods == ["sttlog.angles"]
    assert kernels > 5  # the planners' kernels were there to be loaded, and were not
