"""Benchmark of `sttlog analyze`: time and peak memory per stage, and as a user runs it.

Two measurements, each the median over ``repeats`` runs (outputs to a temporary folder):

* **in process**, split by stage: ``load`` (:func:`sttlog.io.read_flightlog`), the stages of
  :func:`sttlog.analysis.pipeline.analyze` (identify, legs, replan, uncertainty, mission)
  and of :func:`sttlog.analysis.outputs.write_outputs` (report, rerun). The first run also
  pays the imports and numba's cache load; the median hides it. Each stage's peak RSS is
  measured by resetting the kernel's high-water mark (``/proc/self/clear_refs``, Linux)
  when the stage starts and reading ``VmHWM`` when it ends;
* **new process**: ``sttlog analyze LOG --out TMP`` as a user runs it, so Python's
  start-up, the imports and the numba cache load count (bytecode cached, as for an
  installed package: :func:`sttlog.bench.startup.user_env`): wall and CPU time (of the
  process and its children: the recording's, :mod:`sttlog.report.recorder`), the
  process's own peak RSS (its ``VmHWM`` at exit; ``ru_maxrss`` of a child would include
  the parent's pages it was forked from), and the peaks of the process tree's memory:
  the largest process's RSS, and the sum of each process's PSS (its private pages, and
  its share of the pages it shares with the others: pages shared after a fork are
  counted once), sampled every
  10 ms from ``/proc/PID/smaps_rollup`` (Linux) in one more run of its own (the sampling
  takes CPU that the timed runs must not lose).

The load average is reported with the times: on a shared machine it moves them more than
anything else. Never run by the test suite.
"""

from __future__ import annotations

import os
import resource
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from sttlog.bench.startup import user_env
from sttlog.errors import InputError
from sttlog.memory import reset_peak, status_mb

STAGES = ("load", "identify", "legs", "replan", "uncertainty", "mission", "report", "rerun")

#: The child of the new-process run: the console script, printing its own VmHWM (kB) last.
CHILD = ("import atexit, sys\n"
         "def _hwm():\n"
         "    for line in open('/proc/self/status'):\n"
         "        if line.startswith('VmHWM'):\n"
         "            sys.stderr.write('\\nSTTLOG_VMHWM_KB ' + line.split()[1] + '\\n')\n"
         "atexit.register(_hwm)\n"
         "from sttlog.cli import main\n"
         "sys.argv[0] = 'sttlog'\n"
         "sys.exit(main())\n")


class _StagePeaks:
    """Progress callback of :func:`analyze` that records each stage's peak RSS, MB."""

    def __init__(self) -> None:
        self.peaks: dict[str, float] = {}
        self.stage: str | None = None

    def switch(self, stage: str | None) -> None:
        """Close the current stage (its peak) and start ``stage`` (reset the peak)."""
        if self.stage is not None:
            hwm = status_mb("VmHWM")
            if hwm is not None:
                self.peaks[self.stage] = max(self.peaks.get(self.stage, 0.0), hwm)
        self.stage = stage
        if stage is not None:
            reset_peak()

    def __call__(self, stage: str, done: int, total: int) -> None:
        if stage != self.stage:
            self.switch(stage)


def _in_process_once(path: Path, acceptance_radius: float) -> tuple[dict[str, float],
                                                                   dict[str, float], int, int]:
    from sttlog.analysis.outputs import write_outputs
    from sttlog.analysis.pipeline import AnalyzeOptions, analyze
    from sttlog.io import read_flightlog

    peaks = _StagePeaks()
    with tempfile.TemporaryDirectory(prefix="sttlog-bench-") as tmp:
        t_all = time.perf_counter()
        peaks.switch("load")
        t0 = time.perf_counter()
        flight = read_flightlog(path)
        t_load = time.perf_counter() - t0
        a = analyze(flight, AnalyzeOptions(acceptance_radius=acceptance_radius),
                    progress=peaks)
        peaks.switch("report")  # write_outputs: the report, then the recording
        written = write_outputs(a, tmp)
        peaks.switch(None)
        times = {"load": t_load, **a.timings, **written.timings,
                 "total": time.perf_counter() - t_all}
        # the report's and the recording's peak together (one call writes both)
        peaks.peaks["outputs"] = peaks.peaks.pop("report", 0.0)
        return times, peaks.peaks, len(flight.table), len(a.results)


def _tree_memory_mb(root: int) -> tuple[float, float]:
    """The sum of the PSS of process ``root`` and its descendants now, and the largest
    RSS among them, MB (0 off Linux)."""
    total_kb, largest_kb, todo, seen = 0, 0, [root], set()
    while todo:
        pid = todo.pop()
        if pid in seen:
            continue
        seen.add(pid)
        try:
            with open(f"/proc/{pid}/smaps_rollup") as fh:
                for line in fh:
                    if line.startswith("Rss:"):
                        largest_kb = max(largest_kb, int(line.split()[1]))
                    elif line.startswith("Pss:"):
                        total_kb += int(line.split()[1])
                        break
            for task in os.listdir(f"/proc/{pid}/task"):
                with open(f"/proc/{pid}/task/{task}/children") as fh:
                    todo.extend(int(c) for c in fh.read().split())
        except (OSError, ValueError):
            continue  # the process ended meanwhile
    return total_kb / 1024.0, largest_kb / 1024.0


class _TreePeak:
    """The peaks of :func:`_tree_memory_mb` of a running process, sampled by a thread:
    ``pss`` (the processes together) and ``largest`` (the largest one's RSS)."""

    def __init__(self, pid: int, every_s: float = 0.01) -> None:
        self.pss = self.largest = 0.0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(pid, every_s), daemon=True)
        self._thread.start()

    def _run(self, pid: int, every_s: float) -> None:
        while not self._stop.wait(every_s):
            pss, largest = _tree_memory_mb(pid)
            self.pss, self.largest = max(self.pss, pss), max(self.largest, largest)

    def stop(self) -> tuple[float, float]:
        self._stop.set()
        self._thread.join()
        return self.pss, self.largest


def _new_process_once(path: Path, acceptance_radius: float,
                      tree: bool = False) -> dict[str, float]:
    """Wall s, CPU s and peak RSS (MB) of one ``sttlog analyze`` in a new process; with
    ``tree`` the process tree's peak PSS (MB) too."""
    with tempfile.TemporaryDirectory(prefix="sttlog-bench-") as tmp:
        argv = [sys.executable, "-P", "-c", CHILD, "analyze", str(path), "--out",
                str(Path(tmp) / "out"), "--acceptance-radius", repr(acceptance_radius)]
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                text=True, env=user_env())
        sampler = _TreePeak(proc.pid) if tree else None
        _, stderr = proc.communicate()
        wall = time.perf_counter() - t0
        pss, largest = sampler.stop() if sampler is not None else (0.0, 0.0)
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        last = [ln for ln in stderr.strip().splitlines() if "STTLOG_VMHWM" not in ln]
        raise InputError(f"sttlog analyze {path} failed (exit {proc.returncode}): "
                         f"{last[-1] if last else ''}")
    hwm = [ln.split()[1] for ln in stderr.splitlines() if ln.startswith("STTLOG_VMHWM_KB")]
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    out = {"wall_s": wall, "cpu_s": cpu,
           "peak_rss_mb": int(hwm[-1]) / 1024.0 if hwm else float("nan")}
    if tree:
        out["peak_tree_pss_mb"] = pss if pss > 0 else float("nan")
        out["peak_largest_rss_mb"] = largest if largest > 0 else float("nan")
    return out


def run_analyze_bench(log: str | Path, repeats: int = 3, acceptance_radius: float = 25.0,
                      new_process: bool = True) -> dict[str, Any]:
    """Time the whole analysis ``repeats`` times in process (by stage) and in a new process.

    Returns
    -------
    dict
        ``median_s`` and ``runs_s`` per stage (s), ``peak_rss_mb`` per stage (median, MB),
        ``new_process`` {wall_s, cpu_s, peak_rss_mb: medians; runs}, the log's size (MB),
        rows, legs and the load average before and after.
    """
    path = Path(log)
    if not path.exists():
        raise InputError(f"log {log} not found")
    load_before = os.getloadavg()
    runs, peak_runs = [], []
    n_rows = n_legs = 0
    for _ in range(repeats):
        times, peaks, n_rows, n_legs = _in_process_once(path, acceptance_radius)
        runs.append(times)
        peak_runs.append(peaks)
    keys = [k for k in (*STAGES, "total") if any(k in r for r in runs)]
    extra = sorted({k for r in runs for k in r} - set(keys))  # e.g. a planner's per-leg times
    med = {k: statistics.median(r.get(k, 0.0) for r in runs) for k in (*keys, *extra)}
    peak_keys = sorted({k for p in peak_runs for k in p})
    peak_med = {k: statistics.median(p.get(k, 0.0) for p in peak_runs) for k in peak_keys}
    size = (sum(f.stat().st_size for f in path.rglob("*") if f.is_file()) if path.is_dir()
            else path.stat().st_size)
    result: dict[str, Any] = {
        "log": str(path), "log_mb": size / 2**20, "rows": n_rows, "legs": n_legs,
        "repeats": repeats, "median_s": med, "runs_s": runs, "peak_rss_mb": peak_med,
        "load_average_before": list(load_before)}
    if new_process:
        procs = [_new_process_once(path, acceptance_radius) for _ in range(repeats)]
        sampled = _new_process_once(path, acceptance_radius, tree=True)
        result["new_process"] = {
            **{k: statistics.median(p[k] for p in procs)
               for k in ("wall_s", "cpu_s", "peak_rss_mb")},
            "peak_tree_pss_mb": sampled["peak_tree_pss_mb"],
            "peak_largest_rss_mb": sampled["peak_largest_rss_mb"], "runs": procs}
    result["load_average_after"] = list(os.getloadavg())
    return result


def format_analyze_bench(r: dict[str, Any]) -> str:
    """Readable summary of :func:`run_analyze_bench`."""
    m, pk = r["median_s"], r["peak_rss_mb"]
    lines = [f"sttlog analyze {r['log']} ({r['log_mb']:.1f} MB): {r['rows']} samples, "
             f"{r['legs']} legs, median of {r['repeats']} run(s)",
             "  in process       time     peak RSS"]
    for k in STAGES:
        if k not in m:
            continue
        mem = pk.get("outputs" if k in ("report", "rerun") else k)
        mem_s = f"{mem:7.0f} MB" if mem is not None and k != "rerun" else ""
        if k == "report" and mem is not None:
            mem_s += " (report + rerun)"
        lines.append(f"  {k:<13} {m[k]:7.3f} s  {mem_s}")
    lines.append(f"  {'total':<13} {m['total']:7.3f} s   (runs: "
                 + ", ".join(f"{x['total']:.2f}" for x in r["runs_s"]) + ")")
    for k in sorted(set(m) - {*STAGES, "total"}):
        lines.append(f"  {k:<13} {m[k]:7.4g}")
    if "new_process" in r:
        n = r["new_process"]
        lines.append(f"  new process   {n['wall_s']:7.3f} s wall, {n['cpu_s']:.3f} s CPU, "
                     f"peak RSS {n['peak_rss_mb']:.0f} MB; with the recording's process: "
                     f"largest {n.get('peak_largest_rss_mb', float('nan')):.0f} MB RSS, "
                     f"together {n['peak_tree_pss_mb']:.0f} MB PSS "
                     f"(target 2.5 x {r['log_mb']:.1f} MB "
                     f"+ 250 MB = {2.5 * r['log_mb'] + 250:.0f} MB); runs: "
                     + ", ".join(f"{x['wall_s']:.2f}" for x in n["runs"]))
    lines.append("  load average before {:.2f} {:.2f} {:.2f}, after {:.2f} {:.2f} {:.2f}".format(
        *r["load_average_before"], *r["load_average_after"]))
    return "\n".join(lines)
