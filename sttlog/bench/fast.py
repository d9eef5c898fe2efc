"""Benchmark of the fast planner on the paper's random runs (eq. 83, Table 2).

Latency is measured per call of the public Python API :func:`plan_fast` (one thread,
garbage collector paused so that its pauses do not count as planner time), and the
throughput of the compiled batch kernel separately. Optionally OMPL's
TrochoidStateSpace (Techy-Woolsey trochoids) is timed on the same cases with a_beta = 0.
"""

from __future__ import annotations

import gc
import math
import time
from typing import Any

import numpy as np

from sttlog.model import VehicleModel
from sttlog.planning.fast import plan_fast, solve_batch
from sttlog.planning.random_cases import PAPER_MODEL, eq83_cases


def _stats_us(ns: np.ndarray) -> dict[str, float]:
    us = ns / 1e3
    return {
        "mean_us": float(us.mean()),
        "std_us": float(us.std()),
        "median_us": float(np.median(us)),
        "p99_us": float(np.percentile(us, 99)),
        "max_us": float(us.max()),
    }


def _latencies(
    cases: np.ndarray, model: VehicleModel, clock=time.perf_counter_ns
) -> tuple[np.ndarray, int]:
    """Per-call latency (ns) of plan_fast on each case, and the converged count.

    ``clock`` is the wall clock by default; time.thread_time_ns gives this thread's CPU
    time, which leaves out the time the OS gave other processes (a loaded machine).
    """
    lat = np.empty(len(cases), dtype=np.int64)
    converged = 0
    start = (0.0, 0.0, 0.0)
    rows = cases.tolist()
    for i, c in enumerate(rows):
        goal = (c[3], c[4], c[5])
        wind = (c[6], c[7])
        t0 = clock()
        p = plan_fast(start, goal, wind, model)
        lat[i] = clock() - t0
        converged += p.converged
    return lat, converged


def _retimed_worst(cases: np.ndarray, lat: np.ndarray, model: VehicleModel,
                   top: int = 1000, repeats: int = 5) -> float:
    """Worst-case latency (ns) with interference from other processes filtered out.

    The slowest ``top`` cases are re-timed ``repeats`` times each and keep their fastest
    time (a case that was slow only because the OS ran something else is fast again); the
    result is the larger of their worst such time and the fastest of the raw latencies
    that were not re-timed.
    """
    top = min(top, len(cases))
    order = np.argsort(lat)
    idx = order[-top:]
    rest_max = float(lat[order[-top - 1]]) if len(cases) > top else 0.0
    best = np.full(top, np.inf)
    for _ in range(repeats):
        again, _ = _latencies(cases[idx], model)
        best = np.minimum(best, again)
    return max(float(best.max()), rest_max)


def _ompl_latencies(cases: np.ndarray, model: VehicleModel) -> np.ndarray | None:
    """Per-path time of OMPL's TrochoidStateSpace.distance on the same cases, or None.

    OMPL's frame is x east, y north, yaw counter-clockwise from east; its distance divided
    by V is the time (checked against plan_fast in tests/planning/test_fast_oracles.py).
    """
    try:
        from ompl import base as ob
    except ImportError:
        return None
    lat = np.empty(len(cases), dtype=np.int64)
    clock = time.perf_counter_ns
    for i, c in enumerate(cases.tolist()):
        wn = math.hypot(c[6], c[7])
        space = ob.TrochoidStateSpace(model.rho, wn / model.airspeed, math.atan2(c[6], c[7]))
        a = space.allocState()
        b = space.allocState()
        a.setX(0.0)
        a.setY(0.0)
        a.setYaw(math.pi / 2)
        b.setX(c[4])
        b.setY(c[3])
        b.setYaw(math.pi / 2 - c[5])
        t0 = clock()
        space.distance(a, b)
        lat[i] = clock() - t0
    return lat


def run_fast_bench(runs: int, seed: int, ompl_runs: int = 2000) -> dict[str, Any]:
    """Benchmark the fast planner; returns a JSON-ready dict of figures."""
    model = PAPER_MODEL
    cases = eq83_cases(runs, seed)
    plan_fast((0.0, 0.0, 0.0), (100.0, 0.0, 0.0), (0.0, -5.0), model)  # load compiled code
    was = gc.isenabled()
    gc.disable()
    try:
        lat, converged = _latencies(cases, model)
        cpu, _ = _latencies(cases, model, clock=time.thread_time_ns)
        worst = _retimed_worst(cases, lat, model)
        t0 = time.perf_counter()
        batch = solve_batch(cases, model.airspeed, model.turn_rate, model.kink)
        batch_s = time.perf_counter() - t0
    finally:
        if was:
            gc.enable()
    out: dict[str, Any] = {
        "runs": runs,
        "seed": seed,
        "model": {"airspeed": model.airspeed, "a_psi": model.a_psi, "a_beta": model.a_beta,
                  "delta_max": model.delta_max},
        "converged": int(converged),
        "batch_converged": int(np.sum(batch[:, 0] >= 0)),
        "latency": _stats_us(lat.astype(float)),
        "cpu_latency": _stats_us(cpu.astype(float)),
        "retimed_max_us": worst / 1e3,
        "plans_per_s": float(runs / (lat.sum() / 1e9)),
        "batch_plans_per_s": float(runs / batch_s),
    }
    n = min(ompl_runs, runs)
    out["ompl_requested"] = n > 0
    if n > 0:
        dub = VehicleModel(model.airspeed, model.a_psi, 0.0, model.delta_max)
        sub = cases[:n]
        ours, _ = _latencies(sub, dub)
        theirs = _ompl_latencies(sub, dub)
        if theirs is not None:
            o, t = _stats_us(ours.astype(float)), _stats_us(theirs.astype(float))
            out["ompl_trochoid"] = {
                "runs": n,
                "ours_a_beta0": o,
                "ompl": t,
                "speed_ratio_mean": t["mean_us"] / o["mean_us"],
                "speed_ratio_median": t["median_us"] / o["median_us"],
            }
    return out


def format_fast_bench(r: dict[str, Any]) -> str:
    """Readable summary of :func:`run_fast_bench` (Table 2 layout)."""
    lat = r["latency"]
    lines = [
        f"fast planner, {r['runs']} random runs (eq. 83, seed {r['seed']})",
        f"  converged        {r['converged']} / {r['runs']}",
        f"  latency mean     {lat['mean_us']:.2f} us   (paper: 61.9 us)",
        f"  latency std      {lat['std_us']:.2f} us   (paper: 30.1 us)",
        f"  latency max      {lat['max_us']:.2f} us   (paper: 280 us)",
        f"  latency median   {lat['median_us']:.2f} us, p99 {lat['p99_us']:.2f} us",
        f"  worst case       {r['retimed_max_us']:.2f} us (slowest 1000 cases re-timed 5 times, "
        "fastest kept: OS interference removed)",
        f"  thread CPU time  mean {r['cpu_latency']['mean_us']:.2f} us, "
        f"max {r['cpu_latency']['max_us']:.2f} us (leaves out time given to other processes)",
        f"  plans per second {r['plans_per_s']:.0f} (Python API), "
        f"{r['batch_plans_per_s']:.0f} (compiled batch)",
    ]
    o = r.get("ompl_trochoid")
    if o is not None:
        lines += [
            f"OMPL TrochoidStateSpace vs ours with a_beta = 0, {o['runs']} runs:",
            f"  OMPL mean {o['ompl']['mean_us']:.1f} us, median {o['ompl']['median_us']:.1f} us",
            f"  ours mean {o['ours_a_beta0']['mean_us']:.2f} us, "
            f"median {o['ours_a_beta0']['median_us']:.2f} us",
            f"  speed ratio (OMPL / ours): mean {o['speed_ratio_mean']:.0f}x, "
            f"median {o['speed_ratio_median']:.0f}x",
        ]
    elif r.get("ompl_requested"):
        lines.append("OMPL not installed: no side-by-side (pip install ompl)")
    return "\n".join(lines)
