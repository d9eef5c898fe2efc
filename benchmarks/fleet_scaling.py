"""Fleet scaling and per-log overhead of `sttlog fleet` on N simulated logs.

Not a test. Simulates ``--logs`` flights (default mission, ~3.5 min each, seeds 1..N) into a
folder, then, ``--repeats`` times and interleaved so that drift of the machine hits all
alike:

* **serial**: a new Python process, with the workers' one-thread environment, runs the
  fleet's own task function (:func:`pipelines.fleet_task.run_log_task`) on every log, one
  after the other, without Dask. With the warm-up (the default) the process first runs the
  workers' warm-up (:func:`pipelines.fleet_warm.warm_worker`, timed apart), as a fleet
  worker does; without it, the first log pays the imports and numba's kernel loads;
* for each worker count, the fleet pipeline on a fresh LocalCluster (1 thread per worker),
  into an empty output folder, timed in phases: **start-up** (the cluster), **warm-up**
  (:func:`pipelines.fleet.warm_workers`: every worker imports the analysis and loads its
  kernels, all at once), **tasks** (first submit to last row) and **end to end** (all of it,
  the cluster's shut-down included); and the worker processes' CPU time in each phase
  (start-up + warm-up + tasks: a busy machine stretches the wall-clock times, much less
  the CPU times).

It prints the medians, the **per-log overhead** of Dask, ``(tasks with 1 worker - serial) /
N`` and ``(tasks with 1 worker - the sum of the tasks' own times) / N`` (the time a log
spends outside its own task function: scheduling, the round trips, fetching the row; the
first figure also holds the difference between a worker and a plain process, and more of
the machine's noise), and the **scaling**, 1 worker / 2 workers, end to end and of the
tasks alone. With ``--warm-up both`` each run is made with and without the warm-up,
interleaved. The load average before each run is printed with it.

    .venv/bin/python benchmarks/fleet_scaling.py --logs 8 --workers 1,2 --repeats 3
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path


def make_logs(folder: Path, n: int) -> tuple[Path, ...]:
    """``n`` simulated flights (default mission and vehicle, seeds 1..n), reused if present."""
    from sttlog.sim import SimConfig, simulate, write_mcap

    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for seed in range(1, n + 1):
        p = folder / f"flight_{seed:02d}.mcap"
        if not p.exists():
            write_mcap(simulate(SimConfig(seed=seed)), p)
        paths.append(p.resolve())
    return tuple(paths)


def one_run(logs: tuple[Path, ...], workers: int, out: Path, recording: bool,
            warm: bool = True) -> dict[str, float]:
    """One fleet run on a new LocalCluster; wall-clock seconds of each phase, and the
    worker processes' CPU seconds."""
    from pipelines.fleet import (
        FleetSpec,
        fleet_client,
        plan_tasks,
        run_fleet,
        run_meta,
        warm_workers,
    )
    from sttlog.analysis.pipeline import AnalyzeOptions

    spec = FleetSpec(out_dir=out, options=AnalyzeOptions(), recording=recording)
    t0 = time.perf_counter()
    with fleet_client(None, workers, dashboard_address=":0") as client:
        t1 = time.perf_counter()
        cpu = [sum(client.run(time.process_time).values())]  # the workers' CPU so far
        if warm:
            reports = warm_workers(client, recording)
            failed = [r.error for r in reports if not r.ok]
            if failed:
                raise SystemExit(f"warm-up failed: {failed}")
        t2 = time.perf_counter()
        cpu.append(sum(client.run(time.process_time).values()))
        rows = run_fleet(client, plan_tasks(logs, spec), out, run_meta(spec, client))
        t3 = time.perf_counter()
        cpu.append(sum(client.run(time.process_time).values()))
    t4 = time.perf_counter()
    bad = [r.name for r in rows if not r.ok]
    if bad:
        raise SystemExit(f"logs failed: {bad}")
    return {"total_s": t4 - t0, "startup_s": t1 - t0, "warmup_s": t2 - t1,
            "tasks_s": t3 - t2, "task_sum_s": sum(r.wall_time_s or 0.0 for r in rows),
            "worker_cpu_s": cpu[2], "cpu_startup_s": cpu[0], "cpu_warmup_s": cpu[1] - cpu[0],
            "cpu_tasks_s": cpu[2] - cpu[1]}


#: Python code of the serial baseline: argv[1] = JSON list of log paths, argv[2] = out folder,
#: argv[3] = "1": recordings, argv[4] = "1": the workers' warm-up first (timed apart).
SERIAL = """
import json, sys, time
from pathlib import Path
from pipelines.fleet import FleetSpec, plan_tasks
from pipelines.fleet_task import run_log_task
from pipelines.fleet_warm import warm_worker
logs = tuple(Path(p) for p in json.loads(sys.argv[1]))
recording = sys.argv[3] == "1"
tasks = plan_tasks(logs, FleetSpec(out_dir=Path(sys.argv[2]), recording=recording))
t0 = time.perf_counter()
if sys.argv[4] == "1":
    assert warm_worker(recording).ok
t1 = time.perf_counter()
rows = [run_log_task(t) for t in tasks]
t2 = time.perf_counter()
bad = [r.name for r in rows if not r.ok]
print(json.dumps({"serial_s": t2 - t1, "warmup_s": t1 - t0, "bad": bad}))
"""


def serial_run(logs: tuple[Path, ...], out: Path, recording: bool, warm: bool = True
               ) -> float:
    """Wall-clock seconds of the logs' analyses one after the other in a new process
    (after the workers' warm-up, with ``warm``)."""
    import subprocess
    import sys

    from pipelines.fleet import ONE_THREAD_ENV
    from sttlog.bench.startup import user_env

    root = Path(__file__).resolve().parents[1]
    # the workers' environment: one thread for every numeric library (pipelines/fleet.py)
    res = subprocess.run([sys.executable, "-c", SERIAL, json.dumps([str(p) for p in logs]),
                          str(out), "1" if recording else "0", "1" if warm else "0"],
                         cwd=root, check=True, capture_output=True, text=True,
                         env=user_env(**ONE_THREAD_ENV))
    r = json.loads(res.stdout.strip().splitlines()[-1])
    if r["bad"]:
        raise SystemExit(f"logs failed: {r['bad']}")
    return float(r["serial_s"])


def _median(runs: list[dict[str, float]]) -> dict[str, float]:
    return {k: statistics.median(r[k] for r in runs) for k in runs[0]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--logs", type=int, default=8)
    ap.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--warm-up", choices=("on", "off", "both"), default="on",
                    help="warm the workers before the first log (the fleet's default), "
                    "not, or both, interleaved")
    ap.add_argument("--folder", type=Path, default=None,
                    help="where the simulated logs are kept (default: a temporary folder)")
    ap.add_argument("--no-recording", action="store_true", help="skip recording.rrd")
    ap.add_argument("--json", type=Path, default=None, help="also write the results here")
    args = ap.parse_args()

    tmp = Path(tempfile.mkdtemp(prefix="sttlog_fleet_bench_"))
    modes = {"on": (True,), "off": (False,), "both": (True, False)}[args.warm_up]
    rec = not args.no_recording
    try:
        logs = make_logs(args.folder or tmp / "logs", args.logs)
        counts = [int(w) for w in args.workers.split(",")]
        runs: dict[str, list[dict[str, float]]] = {}
        serial: dict[str, list[float]] = {}
        for rep in range(args.repeats):
            for warm in modes:
                tag = "warm" if warm else "cold"
                load = os.getloadavg()[0]
                out = tmp / f"out_serial_{rep}"
                serial.setdefault(tag, []).append(serial_run(logs, out, rec, warm))
                shutil.rmtree(out)
                print(f"repeat {rep + 1} ({tag}): serial (no Dask): {serial[tag][-1]:.2f} s "
                      f"(load average before {load:.2f})", flush=True)
                for w in counts:  # interleaved, so drift of the machine hits all alike
                    out = tmp / f"out_{w}_{rep}"
                    load = os.getloadavg()[0]  # other work on the machine skews the figures
                    r = one_run(logs, w, out, rec, warm)
                    r["loadavg_1min_before"] = load
                    runs.setdefault(f"{tag}_{w}", []).append(r)
                    print(f"repeat {rep + 1} ({tag}): {w} worker(s): total {r['total_s']:.2f} s "
                          f"(start-up {r['startup_s']:.2f} s, warm-up {r['warmup_s']:.2f} s, "
                          f"tasks {r['tasks_s']:.2f} s, sum of task times "
                          f"{r['task_sum_s']:.2f} s; workers' CPU {r['cpu_startup_s']:.2f} + "
                          f"{r['cpu_warmup_s']:.2f} + {r['cpu_tasks_s']:.2f} s; "
                          f"load average before {load:.2f})", flush=True)
                    shutil.rmtree(out)
        med = {k: _median(rs) for k, rs in runs.items()}
        print(f"\n{args.logs} logs, median of {args.repeats}:")
        for warm in modes:
            tag = "warm" if warm else "cold"
            ser = statistics.median(serial[tag])
            print(f"  {'with' if warm else 'without'} the warm-up:")
            print(f"    serial (no Dask): {ser:.2f} s ({ser / args.logs:.2f} s per log)")
            for w in counts:
                m = med[f"{tag}_{w}"]
                print(f"    {w} worker(s): end to end {m['total_s']:.2f} s (start-up "
                      f"{m['startup_s']:.2f} s, warm-up {m['warmup_s']:.2f} s, tasks "
                      f"{m['tasks_s']:.2f} s); workers' CPU {m['cpu_startup_s']:.2f} + "
                      f"{m['cpu_warmup_s']:.2f} + {m['cpu_tasks_s']:.2f} s")
            if 1 in counts:
                one = med[f"{tag}_1"]
                over = (one["tasks_s"] - ser) / args.logs
                own = (one["tasks_s"] - one["task_sum_s"]) / args.logs
                print(f"    Dask overhead per log, 1 worker: (tasks - serial) / N {over:.3f} s; "
                      f"(tasks - sum of the tasks' own times) / N {own:.3f} s")
            if len(counts) >= 2:
                a, b = med[f"{tag}_{counts[0]}"], med[f"{tag}_{counts[1]}"]
                print(f"    ratio {counts[0]}/{counts[1]} workers: end to end "
                      f"{a['total_s'] / b['total_s']:.2f}, tasks "
                      f"{a['tasks_s'] / b['tasks_s']:.2f}; workers' CPU in the tasks "
                      f"{b['cpu_tasks_s'] / a['cpu_tasks_s']:.2f} times that of "
                      f"{counts[0]} (1.00: the logs' work divides evenly)")
        if args.json is not None:
            args.json.write_text(json.dumps({"logs": args.logs, "runs": runs,
                                             "serial_s": serial, "median": med},
                                            indent=2) + "\n")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
