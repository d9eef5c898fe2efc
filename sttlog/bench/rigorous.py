"""Benchmark of the rigorous planner on the paper's random cases (eq. 83).

Frame and parameters as in sttlog.planning.random_cases (paper model, start (0, 0, 0)).
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from sttlog.planning.fast import plan_fast
from sttlog.planning.random_cases import PAPER_MODEL, eq83_cases
from sttlog.planning.rigorous import FAST_MARGIN, plan_rigorous


def run_rigorous_bench(runs: int, seed: int) -> dict[str, Any]:
    """Solve ``runs`` random eq. 83 cases with the rigorous planner and summarise.

    Each case: the fast plan first (not timed), then ``plan_rigorous(..., init=fast)``
    (timed, wall clock, one thread). Times in ms; excess = (T_fast - T_rigorous)/T_rigorous
    in percent, over the cases where both converged.

    Returns
    -------
    dict with runs, seed, converged (count), converged_fraction, median_ms, p99_ms, max_ms,
    rigorous_worse (cases with T_rigorous > T_fast + 1e-6 s), excess_mean_pct,
    excess_p99_pct, excess_max_pct, excess_max_s, and failures (first 20: index, case,
    reason).
    """
    cases = eq83_cases(runs, seed)
    # warm up the compiled kernels (numba cache) outside the timing
    plan_rigorous((0.0, 0.0, 0.0), (100.0, 0.0, 0.0), (0.0, -3.0), PAPER_MODEL)
    plan_rigorous((0.0, 0.0, 0.0), (100.0, 0.0, 0.0), (0.0, -5.0), PAPER_MODEL)
    times = np.empty(runs)
    excess, excess_s = [], []
    worse = 0
    n_ok = 0
    failures: list[dict[str, Any]] = []
    for i, c in enumerate(cases):
        start, goal, wind = tuple(c[:3]), tuple(c[3:6]), tuple(c[6:8])
        fast = plan_fast(start, goal, wind, PAPER_MODEL)
        t0 = time.perf_counter()
        rig = plan_rigorous(start, goal, wind, PAPER_MODEL, init=fast if fast.converged else None)
        times[i] = time.perf_counter() - t0
        if not rig.converged:
            if len(failures) < 20:
                failures.append({"index": i, "case": [float(v) for v in c],
                                 "reason": rig.reason})
            continue
        n_ok += 1
        if fast.converged:
            if rig.time_s > fast.time_s + FAST_MARGIN:
                worse += 1
            excess.append(100.0 * (fast.time_s - rig.time_s) / rig.time_s)
            excess_s.append(fast.time_s - rig.time_s)
    ms = times * 1e3
    ex = np.array(excess) if excess else np.array([math.nan])
    return {
        "runs": runs,
        "seed": seed,
        "converged": n_ok,
        "converged_fraction": n_ok / runs if runs else math.nan,
        "median_ms": float(np.median(ms)) if runs else math.nan,
        "p99_ms": float(np.percentile(ms, 99)) if runs else math.nan,
        "max_ms": float(ms.max()) if runs else math.nan,
        "rigorous_worse": worse,
        "excess_mean_pct": float(np.mean(ex)),
        "excess_p99_pct": float(np.percentile(ex, 99)),
        "excess_max_pct": float(np.max(ex)),
        "excess_max_s": float(max(excess_s)) if excess_s else math.nan,
        "failures": failures,
    }


def format_rigorous_bench(r: dict[str, Any]) -> str:
    """Readable summary of :func:`run_rigorous_bench`."""
    lines = [
        f"rigorous planner, {r['runs']} random runs (eq. 83, seed {r['seed']}), "
        "initialised from the fast path",
        f"  converged        {r['converged']} / {r['runs']} "
        f"({100 * r['converged_fraction']:.2f} %)",
        f"  solve time       median {r['median_ms']:.2f} ms, p99 {r['p99_ms']:.2f} ms, "
        f"max {r['max_ms']:.1f} ms",
        f"  slower than fast {r['rigorous_worse']} case(s)",
        f"  fast excess      mean {r['excess_mean_pct']:.3f} %, p99 {r['excess_p99_pct']:.3f} %, "
        f"max {r['excess_max_pct']:.3f} % ({r['excess_max_s']:.3f} s)",
    ]
    for f in r["failures"]:
        lines.append(f"  not converged: case {f['index']} {f['case']}: {f['reason']}")
    return "\n".join(lines)
