"""Benchmark of `sttlog plan-mission`: a mission of N random waypoints, end to end.

Two times are measured, each the median of ``runs`` runs after one untimed warm-up:

* **in process**: what the command does once running (read the CSV, plan the mission,
  format the JSON: :func:`sttlog.cli.plan.plan_mission_file` and ``json.dumps``), wall
  and CPU time of the process, then split into reading, planning and writing;
* **new process**: the command as a user runs it (``python -c "from sttlog.cli import
  main; main()" plan-mission ...``), so Python's start-up, typer's option parsing and
  the import of numpy and numba count too; and, as the floor under it, a new process that
  only loads the compiled fast planner from numba's cache and plans one case
  (:data:`FLOOR`): what any command that plans with the compiled kernels pays first;
* **the fixed cost, stage by stage**: a new process (:data:`STAGES`) that does what the
  command does in order and times each step (CPU and wall): import sttlog.cli (typer),
  numpy, numba, the planner modules (creating the numba dispatchers), reading the CSV,
  loading the kernel from numba's cache (its first call), planning, the JSON.

The child processes run without ``PYTHONDONTWRITEBYTECODE``
(:func:`sttlog.bench.startup.user_env`), so the warm-up run writes sttlog's bytecode as an
installed package has it.

The mission: N waypoints from a seeded random walk with legs of 150 to 500 m (3.5 to 12
turn radii of the demo vehicle, V = 18 m/s, a_psi = 1.2, a_beta = -0.8, delta_max = 0.35)
in a 3.6 m/s wind. The load average is reported with the times: on the shared machine it
moves them more than anything else. Never run by the test suite.
"""

from __future__ import annotations

import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from sttlog.bench.startup import CONSOLE_SCRIPT, _time_once, user_env
from sttlog.errors import InputError
from sttlog.model import VehicleModel

MODEL = VehicleModel(airspeed=18.0, a_psi=1.2, a_beta=-0.8, delta_max=0.35)
WIND = (3.0, -2.0)
START = (0.0, 0.0, 0.0)
#: Python code of the floor: load the cached compiled planner and plan one case.
FLOOR = ("import numpy as np; from sttlog.planning.fast import solve_batch; "
         "solve_batch(np.array([[0, 0, 0, 100, 0, 0, 1, 0]], dtype=float), 18.0, 0.42, -0.28)")
#: Python code of the stages (argv: the CSV): what plan-mission does, timed step by step;
#: prints one JSON object {stage: [wall s, CPU s]}.
STAGES = """
import json, sys, time
rows = {}
t0, c0 = time.perf_counter(), time.process_time()
def mark(name):
    global t0, c0
    t, c = time.perf_counter(), time.process_time()
    rows[name] = [t - t0, c - c0]
    t0, c0 = t, c
import sttlog.cli
mark("import sttlog.cli (typer)")
import numpy as np
mark("import numpy")
from sttlog import jit
jit._import_numba()
mark("import numba")
from sttlog.planning.mission import plan_mission
mark("import the planners (numba dispatchers)")
from sttlog.analysis.waypoints import read_waypoints
wp = read_waypoints(sys.argv[1], xy_north_east=True)
mark("read the CSV")
from sttlog.planning.fast import solve_batch
solve_batch(np.array([[0, 0, 0, 100, 0, 0, 1, 0]], dtype=float), 18.0, 0.42, -0.28)
mark("load the kernel from numba's cache")
from sttlog.bench.mission import MODEL, START, WIND
plan = plan_mission(START, wp, WIND, MODEL)
mark("plan")
from sttlog import jsonsafe
jsonsafe.dumps(plan.to_json())
mark("JSON")
print(json.dumps(rows))
"""


def _stages(csv_path: Path) -> dict[str, list[float]]:
    proc = subprocess.run([sys.executable, "-P", "-c", STAGES, str(csv_path)],
                          capture_output=True, text=True, env=user_env(), check=False)
    if proc.returncode != 0:
        raise InputError(f"the stage probe failed: {proc.stderr.strip().splitlines()[-1:]}")
    out: dict[str, list[float]] = json.loads(proc.stdout.strip().splitlines()[-1])
    return out


def mission_csv(path: Path, n: int, seed: int) -> Path:
    """Write N random waypoints (header x,y; m north, m east) to ``path``."""
    rng = np.random.default_rng(seed)
    ang = np.cumsum(rng.uniform(-2.0, 2.0, n))  # turns of up to 115 degrees at a waypoint
    step = rng.uniform(150.0, 500.0, n)
    xy = np.cumsum(np.column_stack([step * np.cos(ang), step * np.sin(ang)]), axis=0)
    path.write_text("x,y\n" + "".join(f"{x:.3f},{y:.3f}\n" for x, y in xy))
    return path


def _argv(csv_path: Path) -> list[str]:
    m = MODEL
    return [sys.executable, "-P", "-c", CONSOLE_SCRIPT, "plan-mission", str(csv_path),
            "--start", ",".join(map(str, START)), "--wind", ",".join(map(str, WIND)),
            "--airspeed", str(m.airspeed), "--a-psi", str(m.a_psi), "--a-beta", str(m.a_beta),
            "--delta-max", str(m.delta_max), "--json"]


def _in_process(csv_path: Path) -> dict[str, float]:
    from sttlog.analysis.waypoints import read_waypoints
    from sttlog.cli.plan import plan_mission_file
    from sttlog.planning.mission import plan_mission

    t0, c0 = time.perf_counter(), time.process_time()
    obj = plan_mission_file(csv_path, START, WIND, MODEL)
    json.dumps(obj, allow_nan=False)
    total, cpu = time.perf_counter() - t0, time.process_time() - c0
    # the stages, timed apart
    t0 = time.perf_counter()
    wp = read_waypoints(csv_path, xy_north_east=True)
    t_read = time.perf_counter() - t0
    t0 = time.perf_counter()
    plan = plan_mission(START, wp, WIND, MODEL)
    t_plan = time.perf_counter() - t0
    t0 = time.perf_counter()
    json.dumps(plan.to_json(), allow_nan=False)
    t_json = time.perf_counter() - t0
    return {"total_s": total, "cpu_s": cpu, "read_s": t_read, "plan_s": t_plan, "json_s": t_json,
            "n_plans": float(plan.n_plans), "grid": float(plan.grid),
            "mission_s": plan.time_s}


def run_mission_bench(n: int = 100, runs: int = 5, seed: int = 1,
                      process: bool = True) -> dict[str, Any]:
    """Time `sttlog plan-mission` on ``n`` random waypoints.

    Returns
    -------
    dict
        JSON-ready: the in-process medians (total, read, plan, JSON; s), the plans the
        mission used, the new-process median wall and CPU times (s, when ``process``), all
        wall times, each stage of a new process (median wall and CPU s), the load average
        before and after and the CPU count.
    """
    if n < 1 or runs < 1:
        raise InputError(f"waypoints and runs must be >= 1, got {n} and {runs}",
                         setting=("waypoints", "runs"))
    load_before = os.getloadavg()
    out: dict[str, Any] = {"waypoints": n, "runs": runs, "seed": seed}
    with tempfile.TemporaryDirectory() as tmp:
        csv_path = mission_csv(Path(tmp) / "mission.csv", n, seed)
        _in_process(csv_path)  # warm-up: numba's cache, the file cache
        inproc = [_in_process(csv_path) for _ in range(runs)]
        out["in_process"] = {k: statistics.median(r[k] for r in inproc) for k in inproc[0]}
        out["in_process_all_s"] = [r["total_s"] for r in inproc]
        if process:
            env = user_env()
            argv = _argv(csv_path)
            _time_once(argv, env)
            times = [_time_once(argv, env) for _ in range(runs)]
            out["new_process"] = {"median_s": statistics.median(t for t, _ in times),
                                  "cpu_median_s": statistics.median(c for _, c in times),
                                  "all_s": [t for t, _ in times]}
            floor = [sys.executable, "-P", "-c", FLOOR]
            _time_once(floor, env)
            times = [_time_once(floor, env) for _ in range(runs)]
            out["floor_process"] = {"median_s": statistics.median(t for t, _ in times),
                                    "cpu_median_s": statistics.median(c for _, c in times),
                                    "all_s": [t for t, _ in times]}
            stages = [_stages(csv_path) for _ in range(runs)]
            out["stages"] = {k: {"median_s": statistics.median(r[k][0] for r in stages),
                                 "cpu_median_s": statistics.median(r[k][1] for r in stages)}
                             for k in stages[0]}
    out["cpus"] = os.cpu_count()
    out["load_average_before"] = list(load_before)
    out["load_average_after"] = list(os.getloadavg())
    return out


def format_mission_bench(r: dict[str, Any]) -> str:
    """Human-readable lines of :func:`run_mission_bench`'s result."""
    ip = r["in_process"]
    lines = [
        f"sttlog plan-mission, {r['waypoints']} waypoints (seed {r['seed']}), median of "
        f"{r['runs']}:",
        f"  in process: {ip['total_s']:.3f} s wall, {ip['cpu_s']:.3f} s CPU (read "
        f"{ip['read_s'] * 1e3:.1f} ms, plan {ip['plan_s']:.3f} s, JSON "
        f"{ip['json_s'] * 1e3:.1f} ms); {int(ip['n_plans'])} fast plans, grid "
        f"{int(ip['grid'])}; min {min(r['in_process_all_s']):.3f} s",
    ]
    if "new_process" in r:
        p = r["new_process"]
        lines.append(f"  new process: {p['median_s']:.3f} s wall, {p['cpu_median_s']:.3f} s "
                     f"CPU (min {min(p['all_s']):.3f} s)")
        f = r["floor_process"]
        lines.append(f"  floor (new process: load the compiled planner, plan one case): "
                     f"{f['median_s']:.3f} s wall, {f['cpu_median_s']:.3f} s CPU")
        lines.append("  a new process, stage by stage (median wall s, CPU s):")
        for name, st in r["stages"].items():
            lines.append(f"    {name:<42} {st['median_s']:.3f}  {st['cpu_median_s']:.3f}")
    b, a = r["load_average_before"], r["load_average_after"]
    lines.append(f"load average (1, 5, 15 min): before {b[0]:.2f} {b[1]:.2f} {b[2]:.2f}, "
                 f"after {a[0]:.2f} {a[1]:.2f} {a[2]:.2f}; {r['cpus']} CPUs")
    if not math.isfinite(ip["mission_s"]):
        lines.append("warning: the mission has no finite time")
    return "\n".join(lines)
