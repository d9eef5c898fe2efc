"""Benchmark of `sttlog analyze`: wall time per stage, median over repeats."""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from sttlog.analysis.outputs import write_outputs
from sttlog.analysis.pipeline import AnalyzeOptions, analyze
from sttlog.errors import InputError

STAGES = ("load", "identify", "legs", "replan", "uncertainty", "report", "rerun")


def run_analyze_bench(log: str | Path, repeats: int = 3,
                      acceptance_radius: float = 25.0) -> dict[str, Any]:
    """Run the whole analysis ``repeats`` times; per-stage and total medians (s)."""
    from sttlog.io import read_flightlog

    path = Path(log)
    if not path.exists():
        raise InputError(f"log {log} not found")
    runs = []
    n_rows = n_legs = 0
    for _ in range(repeats):
        with tempfile.TemporaryDirectory(prefix="sttlog-bench-") as tmp:
            t_all = time.perf_counter()
            t0 = time.perf_counter()
            flight = read_flightlog(path)
            t_load = time.perf_counter() - t0
            a = analyze(flight, AnalyzeOptions(acceptance_radius=acceptance_radius))
            written = write_outputs(a, tmp)
            runs.append({"load": t_load, **a.timings, **written.timings,
                         "total": time.perf_counter() - t_all})
            n_rows, n_legs = len(flight.table), len(a.results)
    med = {k: statistics.median(r.get(k, 0.0) for r in runs) for k in (*STAGES, "total")}
    return {"log": str(path), "rows": n_rows, "legs": n_legs, "repeats": repeats,
            "median_s": med, "runs_s": runs}


def format_analyze_bench(r: dict[str, Any]) -> str:
    """Readable summary of :func:`run_analyze_bench`."""
    m = r["median_s"]
    lines = [f"sttlog analyze {r['log']}: {r['rows']} samples, {r['legs']} legs, "
             f"median of {r['repeats']} run(s)"]
    lines += [f"  {k:<11} {m[k]:7.2f} s" for k in STAGES]
    lines.append(f"  {'total':<11} {m['total']:7.2f} s   (runs: "
                 + ", ".join(f"{x['total']:.2f}" for x in r["runs_s"]) + ")")
    return "\n".join(lines)
