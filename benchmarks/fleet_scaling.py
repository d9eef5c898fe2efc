"""Fleet scaling and per-log overhead of `sttlog fleet` on N simulated logs.

Not a test. Simulates ``--logs`` flights (default mission, ~3.5 min each, seeds 1..N) into a
folder, then, ``--repeats`` times and interleaved so that drift of the machine hits all
alike:

* **serial**: a new Python process, with the workers' one-thread environment, runs the
  fleet's own task function
  (:func:`pipelines.fleet_task.run_log_task`) on every log, one after the other, without
  Dask: the logs' own analysis (imports and numba loading of the first log included, as on
  a fresh worker);
* for each worker count, the fleet pipeline on a fresh LocalCluster (1 thread per worker),
  into an empty output folder: end to end (cluster start-up included) and the tasks alone
  (submit to last row).

It prints the medians, the **per-log overhead** of Dask, ``(tasks with 1 worker - serial) /
N``, and the **scaling**, tasks with 1 worker / tasks with 2 workers. The load average before
each run is printed with it.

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


def one_run(logs: tuple[Path, ...], workers: int, out: Path, recording: bool
            ) -> dict[str, float]:
    """One fleet run on a new LocalCluster; wall-clock seconds."""
    from pipelines.fleet import FleetSpec, fleet_client, plan_tasks, run_fleet, run_meta
    from sttlog.analysis.pipeline import AnalyzeOptions

    spec = FleetSpec(out_dir=out, options=AnalyzeOptions(), recording=recording)
    t0 = time.perf_counter()
    with fleet_client(None, workers, dashboard_address=":0") as client:
        t1 = time.perf_counter()
        rows = run_fleet(client, plan_tasks(logs, spec), out, run_meta(spec, client))
        t2 = time.perf_counter()
    t3 = time.perf_counter()
    bad = [r.name for r in rows if not r.ok]
    if bad:
        raise SystemExit(f"logs failed: {bad}")
    return {"total_s": t3 - t0, "startup_s": t1 - t0, "tasks_s": t2 - t1,
            "task_sum_s": sum(r.wall_time_s or 0.0 for r in rows)}


#: Python code of the serial baseline: argv[1] = JSON list of log paths, argv[2] = out folder.
SERIAL = """
import json, sys, time
from pathlib import Path
from pipelines.fleet import FleetSpec, plan_tasks
from pipelines.fleet_task import run_log_task
logs = tuple(Path(p) for p in json.loads(sys.argv[1]))
tasks = plan_tasks(logs, FleetSpec(out_dir=Path(sys.argv[2]), recording=sys.argv[3] == "1"))
t0 = time.perf_counter()
rows = [run_log_task(t) for t in tasks]
t1 = time.perf_counter()
bad = [r.name for r in rows if not r.ok]
print(json.dumps({"serial_s": t1 - t0, "bad": bad}))
"""


def serial_run(logs: tuple[Path, ...], out: Path, recording: bool) -> float:
    """Wall-clock seconds of the logs' analyses one after the other in a new process."""
    import subprocess
    import sys

    from pipelines.fleet import ONE_THREAD_ENV
    from sttlog.bench.startup import user_env

    root = Path(__file__).resolve().parents[1]
    # the workers' environment: one thread for every numeric library (pipelines/fleet.py)
    res = subprocess.run([sys.executable, "-c", SERIAL, json.dumps([str(p) for p in logs]),
                          str(out), "1" if recording else "0"], cwd=root, check=True,
                         capture_output=True, text=True, env=user_env(**ONE_THREAD_ENV))
    r = json.loads(res.stdout.strip().splitlines()[-1])
    if r["bad"]:
        raise SystemExit(f"logs failed: {r['bad']}")
    return float(r["serial_s"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--logs", type=int, default=8)
    ap.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--folder", type=Path, default=None,
                    help="where the simulated logs are kept (default: a temporary folder)")
    ap.add_argument("--no-recording", action="store_true", help="skip recording.rrd")
    ap.add_argument("--json", type=Path, default=None, help="also write the results here")
    args = ap.parse_args()

    tmp = Path(tempfile.mkdtemp(prefix="sttlog_fleet_bench_"))
    try:
        logs = make_logs(args.folder or tmp / "logs", args.logs)
        counts = [int(w) for w in args.workers.split(",")]
        runs: dict[int, list[dict[str, float]]] = {w: [] for w in counts}
        serial: list[float] = []
        for rep in range(args.repeats):
            load = os.getloadavg()[0]
            out = tmp / f"out_serial_{rep}"
            serial.append(serial_run(logs, out, recording=not args.no_recording))
            shutil.rmtree(out)
            print(f"repeat {rep + 1}: serial (no Dask): {serial[-1]:.2f} s "
                  f"(load average before {load:.2f})", flush=True)
            for w in counts:  # interleaved, so drift of the machine hits both alike
                out = tmp / f"out_{w}_{rep}"
                load = os.getloadavg()[0]  # other work on the machine skews the figures
                r = one_run(logs, w, out, recording=not args.no_recording)
                r["loadavg_1min_before"] = load
                runs[w].append(r)
                print(f"repeat {rep + 1}: {w} worker(s): total {r['total_s']:.2f} s "
                      f"(start-up {r['startup_s']:.2f} s, tasks {r['tasks_s']:.2f} s, "
                      f"sum of task times {r['task_sum_s']:.2f} s; load average before "
                      f"{load:.2f})", flush=True)
                shutil.rmtree(out)
        med = {w: {k: statistics.median(r[k] for r in rs) for k in rs[0]}
               for w, rs in runs.items()}
        ser = statistics.median(serial)
        print(f"\n{args.logs} logs, median of {args.repeats}:")
        print(f"  serial (no Dask): {ser:.2f} s ({ser / args.logs:.2f} s per log)")
        for w in counts:
            m = med[w]
            print(f"  {w} worker(s): total {m['total_s']:.2f} s, tasks {m['tasks_s']:.2f} s")
        if 1 in med:
            over = (med[1]["tasks_s"] - ser) / args.logs
            print(f"  Dask overhead per log (1 worker tasks - serial) / N: {over:.3f} s")
        if len(counts) >= 2:
            a, b = counts[0], counts[1]
            print(f"  ratio {a}/{b} workers: total {med[a]['total_s'] / med[b]['total_s']:.2f}, "
                  f"tasks {med[a]['tasks_s'] / med[b]['tasks_s']:.2f}")
        if args.json is not None:
            args.json.write_text(json.dumps({"logs": args.logs, "runs": runs, "serial_s": serial,
                                             "median": med}, indent=2) + "\n")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
