"""The hang watch tells a slow task (waiting for a busy CPU) from a stuck one, on fake clocks."""

from __future__ import annotations

import os
import threading
from pathlib import Path

from pipelines.fleet_task import PROGRESS_INTERVAL_S, Heartbeat
from pipelines.fleet_watch import HangWatch, ThreadClock, same_machine


class FakeClock:
    """A ThreadClock whose run-queue wait the test sets."""

    def __init__(self) -> None:
        self.wait: float | None = 0.0

    def waited(self) -> float | None:
        return self.wait


class Wall:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def msg(key: str = "k1", attempt: str = "a1", stage: str = "start", **kw) -> dict:
    return {"key": key, "attempt": attempt, "stage": stage, "worker": "tcp://w1", **kw}


def watch_with(clock: FakeClock | None, timeout: float = 10.0) -> tuple[HangWatch, Wall]:
    wall = Wall()
    return HangWatch(timeout, wall=wall, clock_of=lambda m: clock), wall


def test_a_task_slowed_by_a_busy_machine_is_not_stuck():
    clock = FakeClock()
    watch, wall = watch_with(clock)
    watch.progress(msg())
    wall.t += 60.0  # a minute without a report ...
    clock.wait += 55.0  # ... 55 s of it waiting for a CPU: 5 s of its own time
    assert watch.idle("k1") == 5.0
    assert watch.stuck() == []


def test_a_task_that_spins_or_blocks_is_stuck_after_the_timeout_of_its_own_time():
    clock = FakeClock()
    watch, wall = watch_with(clock)
    watch.progress(msg(stage="read"))
    wall.t += 9.0
    assert watch.stuck() == []
    wall.t += 2.0
    clock.wait += 0.5
    (stuck,) = watch.stuck()
    assert (stuck.key, stuck.worker, stuck.stage, stuck.measured) == ("k1", "tcp://w1",
                                                                      "read", True)
    assert stuck.idle_s == 10.5
    reason = stuck.reason(10.0)
    assert reason.startswith("hung: no progress for 10 s of its own time (hang timeout 10 s)")
    assert "after stage 'read'" in reason and "\n" not in reason


def test_progress_resets_the_idle_time():
    clock = FakeClock()
    watch, wall = watch_with(clock)
    watch.progress(msg(stage="start"))
    for k in range(5):
        wall.t += 8.0
        watch.progress(msg(stage=f"import m{k}"))
    assert watch.idle("k1") == 0.0 and watch.stuck() == []


def test_a_worker_on_another_machine_is_watched_on_the_wall_clock():
    watch, wall = watch_with(None)
    watch.progress(msg())
    wall.t += 10.5
    (stuck,) = watch.stuck()
    assert not stuck.measured and "(wall clock)" in stuck.reason(10.0)


def test_finished_tasks_and_restarted_attempts_are_not_watched_again():
    clock = FakeClock()
    watch, wall = watch_with(clock)
    watch.progress(msg("k1", "a1"))
    watch.progress(msg("k2", "b1"))
    watch.forget("k1")
    watch.restarted("k2")
    watch.progress(msg("k1", "a1", stage="late"))  # a report that arrives after the result
    watch.progress(msg("k2", "b1", stage="late"))  # a report of the killed attempt
    wall.t += 60.0
    assert watch.stuck() == [] and watch.idle("k1") is None and watch.idle("k2") is None
    watch.progress(msg("k2", "b2"))  # the retry is watched from its own first report
    assert watch.idle("k2") == 0.0


def test_a_task_whose_thread_is_gone_is_left_to_dask():
    clock = FakeClock()
    watch, wall = watch_with(clock)
    watch.progress(msg())
    clock.wait = None  # its worker died: Dask reschedules the task
    wall.t += 60.0
    assert watch.stuck() == []


def test_dask_events_are_progress():
    watch, wall = watch_with(FakeClock())
    watch.event((0.0, msg(stage="identify")))
    watch.event((0.0, "not a message"))
    wall.t += 11.0
    assert [s.stage for s in watch.stuck()] == ["identify"]


def test_thread_clock_reads_this_threads_run_queue_wait_from_proc():
    clock = ThreadClock(os.getpid(), threading.get_native_id())
    first = clock.waited()
    if not Path("/proc/self/schedstat").exists():  # not Linux: the watch uses the wall clock
        assert first is None
        return
    assert first is not None and first >= 0.0
    assert clock.waited() >= first  # a total: never goes back
    assert ThreadClock(os.getpid(), 2**30).waited() is None  # no such thread


def test_heartbeat_messages_name_the_task_its_thread_and_machine_and_are_throttled():
    sent: list[dict] = []
    now = [0.0]
    beat = Heartbeat(sent.append, "key-1", "tcp://w1", clock=lambda: now[0])
    beat("start")
    beat("import numpy")  # within the interval: dropped
    now[0] += PROGRESS_INTERVAL_S
    beat("read", 3, 10)
    assert [m["stage"] for m in sent] == ["start", "read"]
    assert [m["seq"] for m in sent] == [0, 1]
    m = sent[0]
    assert (m["key"], m["worker"], m["pid"], m["tid"]) == ("key-1", "tcp://w1", os.getpid(),
                                                          threading.get_native_id())
    assert m["attempt"] == sent[1]["attempt"] and len(m["attempt"]) == 32
    assert same_machine(m) == bool(m["boot"])  # this process is the worker here


def test_a_failing_send_never_fails_the_task():
    def send(msg: dict) -> None:
        raise OSError("scheduler gone")

    beat = Heartbeat(send, "k")
    beat("start")  # no exception


def test_a_lost_result_of_a_finished_log_is_taken_from_its_record(tmp_path):
    """A log's result lives on its worker; if that worker is restarted for the next, hung,
    task before the driver fetched it, the row this run recorded is used, not a failure."""
    from pipelines.fleet import _recorded_row
    from pipelines.fleet_row import FleetRow
    from pipelines.fleet_task import LogTask, write_record

    out = tmp_path / "sortie_a"
    out.mkdir()
    row = FleetRow(name="sortie_a", path="/logs/a.mcap", sha256="0" * 64, status="ok",
                   a_psi=1.2)
    write_record(out, row, "fp", [], run_id="run-1")
    task = LogTask(name="sortie_a", path="/logs/a.mcap", out_dir=str(out), run_id="run-1")
    kept = _recorded_row(task)
    assert kept is not None and kept.ok and kept.a_psi == 1.2
    other_run = LogTask(name="sortie_a", path="/logs/a.mcap", out_dir=str(out), run_id="run-2")
    assert _recorded_row(other_run) is None  # an older run's row is not this run's result
