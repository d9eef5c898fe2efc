"""Fleet scaling: wall-clock time of `sttlog fleet` on N simulated logs, 1 worker vs 2 workers.

Not a test. Simulates ``--logs`` flights (default mission, ~3.5 min each, seeds 1..N) into a
folder, then for each worker count runs the fleet pipeline ``--repeats`` times on a fresh
LocalCluster (1 thread per worker), each time into an empty output folder, and prints the
medians: end to end (cluster start-up included) and the tasks alone (submit to last row).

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
        for rep in range(args.repeats):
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
        print(f"\n{args.logs} logs, median of {args.repeats}:")
        for w in counts:
            m = med[w]
            print(f"  {w} worker(s): total {m['total_s']:.2f} s, tasks {m['tasks_s']:.2f} s")
        if len(counts) >= 2:
            a, b = counts[0], counts[1]
            print(f"  ratio {a}/{b} workers: total {med[a]['total_s'] / med[b]['total_s']:.2f}, "
                  f"tasks {med[a]['tasks_s'] / med[b]['tasks_s']:.2f}")
        if args.json is not None:
            args.json.write_text(json.dumps({"logs": args.logs, "runs": runs,
                                             "median": med}, indent=2) + "\n")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
