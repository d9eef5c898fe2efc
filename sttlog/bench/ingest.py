"""Ingest benchmark: the whole FlightLog build vs plain decoding of the same log by its
reference library: mcap_ros2 (MCAP), pymavlink's DFReader message by message (ArduPilot
DataFlash).

Each side runs in its own Python process so that its peak memory (the process's maximum
resident set size) is its own. Wall-clock times are medians over the runs. Never run by
the test suite (timings are not asserted anywhere).
"""

from __future__ import annotations

import json
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from sttlog.errors import InputError, LogError
from sttlog.memory import status_mb


def _rss_mb() -> float:
    """Peak resident memory of this process, MB.

    VmHWM (reset by exec, unlike ru_maxrss, which a child inherits from its parent).
    """
    hwm = status_mb("VmHWM")
    return hwm if hwm is not None else resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024

def _now_mb() -> float:
    now = status_mb("VmRSS")
    return now if now is not None else _rss_mb()


def _log_mb(p: Path) -> float:
    """Size of the log (a file, or a folder's files), MB."""
    if p.is_dir():
        return sum(f.stat().st_size for f in p.rglob("*") if f.is_file()) / 1e6
    return p.stat().st_size / 1e6


def _clear_parse_caches() -> None:
    """Drop the parsed-file caches (ULog, DataFlash) so every run reads and indexes the file,
    as a fresh process does."""
    for name in ("sttlog.io.ulog.source", "sttlog.io.dataflash.records"):
        mod = sys.modules.get(name)
        if mod is not None:
            mod._load_cached.cache_clear()


def _warm_kernels() -> float:
    """Load numba and the readers' compiled loops (from numba's cache), as the first read
    would: MB of resident memory that takes (numba's JIT runtime: about 30 MB, a fixed
    cost of the process, not of the log; the analysis loads it anyway for its planners)."""
    import numpy as np

    at = _now_mb()
    from sttlog.io.mcap import fixed
    from sttlog.io.ulog import scan

    z = np.zeros(0, dtype=np.int64)
    fixed.index_entries(np.zeros(16, dtype=np.uint8), z, z, z, z)
    scan.cut_offset(np.zeros(16, dtype=np.uint8))
    return _now_mb() - at


def _ours(path: str, runs: int, config: str | None = None) -> dict[str, Any]:
    from sttlog.io import read_flightlog, summarize
    from sttlog.io.config import ReadConfig, load_config

    cfg = load_config(config) if config else ReadConfig()
    jit = _warm_kernels()
    summary = summarize(path)
    _clear_parse_caches()
    before = _now_mb()
    times, cpu, n = [], [], 0
    for _ in range(runs):
        _clear_parse_caches()
        t, c = time.perf_counter(), time.process_time()
        log = read_flightlog(path, config=cfg)
        times.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)  # all threads of the process
        n = log.read.messages_decoded
        del log
    return {"seconds": times, "cpu_seconds": cpu, "messages": n,
            "messages_in_log": summary.message_count, "rss_before_mb": before,
            "peak_rss_mb": _rss_mb(), "jit_runtime_mb": jit}


def _mcap_ros2(path: str, runs: int) -> dict[str, Any]:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    from sttlog.io.mcap.files import resolve_files

    files = resolve_files(path)
    before = _now_mb()
    times, n = [], 0
    for _ in range(runs):
        t = time.perf_counter()
        n = 0
        for f in files:
            with open(f, "rb") as fh:
                reader = make_reader(fh, decoder_factories=[DecoderFactory()])
                for _msg in reader.iter_decoded_messages():
                    n += 1
        times.append(time.perf_counter() - t)
    return {"seconds": times, "messages": n, "rss_before_mb": before, "peak_rss_mb": _rss_mb()}


def _dfreader(path: str, runs: int) -> dict[str, Any]:
    """pymavlink's DFReader: index the log, then every message by recv_msg (DFMessage)."""
    import contextlib
    import io

    from pymavlink.DFReader import DFReader_binary

    before = _now_mb()
    times, n = [], 0
    for _ in range(runs):
        t = time.perf_counter()
        n = 0
        with contextlib.redirect_stderr(io.StringIO()):
            dfr = DFReader_binary(path)
            while dfr.recv_msg() is not None:
                n += 1
            dfr.close()
        times.append(time.perf_counter() - t)
    return {"seconds": times, "messages": n, "rss_before_mb": before, "peak_rss_mb": _rss_mb()}


def _pyulog(path: str, runs: int) -> dict[str, Any]:
    """pyulog's ULog: the whole file parsed into its numpy arrays (every topic)."""
    import contextlib
    import io

    from pyulog import ULog

    before = _now_mb()
    times, n = [], 0
    for _ in range(runs):
        t = time.perf_counter()
        with contextlib.redirect_stdout(io.StringIO()):
            u = ULog(path)
        n = sum(len(d.data["timestamp"]) for d in u.data_list)
        times.append(time.perf_counter() - t)
        del u
    return {"seconds": times, "messages": n, "rss_before_mb": before, "peak_rss_mb": _rss_mb()}


#: Baseline of each format (others: mcap_ros2) -> (worker mode, what it measures).
BASELINES: dict[str, tuple[str, str]] = {
    "dataflash": ("dfreader", "pymavlink DFReader_binary + recv_msg over every message"),
    "ulog": ("pyulog", "pyulog ULog(path): every topic's arrays"),
}


def _worker(mode: str, path: str, runs: int, config: str | None = None) -> dict[str, Any]:
    cmd = [sys.executable, "-m", "sttlog.bench.ingest", mode, path, str(runs),
           *([config] if config else [])]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise LogError(f"bench worker {mode} failed: {proc.stderr.strip().splitlines()[-1:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def run_ingest_bench(path: str | os.PathLike[str], runs: int = 5,
                     baseline_runs: int = 3,
                     config: str | os.PathLike[str] | None = None) -> dict[str, Any]:
    """Benchmark reading ``path``: ours (median of ``runs``, read with the reader config
    file ``config``) vs the format's plain decoding (``baseline_runs``).

    Returns a JSON-ready dict: messages, median seconds, messages/s, ratio, peak memory.
    """
    if runs < 1 or baseline_runs < 1:
        raise InputError(f"runs and baseline_runs must be >= 1, got {runs} and {baseline_runs}",
                         setting=("runs", "baseline_runs"))
    p = Path(path)
    if not p.exists():
        raise InputError(f"{p}: no such file or folder")
    from sttlog.io.detect import detect

    mode, what = BASELINES.get(detect(p).fmt, (
        "mcap_ros2", "mcap + mcap_ros2 iter_decoded_messages over every message"))
    ours = _worker("ours", str(p), runs, str(config) if config else None)
    base = _worker(mode, str(p), baseline_runs)
    t_ours = statistics.median(ours["seconds"])
    t_base = statistics.median(base["seconds"])
    rate_ours = ours["messages"] / t_ours
    rate_base = base["messages"] / t_base
    return {
        "log": str(p),
        "messages_in_log": ours["messages_in_log"],
        "ours": {"what": "read_flightlog: summary, roles, decode, frames, uniform table",
                 "messages": ours["messages"], "runs": runs, "median_s": t_ours,
                 "all_s": ours["seconds"], "messages_per_s": rate_ours,
                 "median_cpu_s": statistics.median(ours["cpu_seconds"]),
                 "messages_per_cpu_s": ours["messages"] / statistics.median(
                     ours["cpu_seconds"]),
                 "peak_rss_mb": ours["peak_rss_mb"], "rss_after_import_mb": ours["rss_before_mb"],
                 "read_rss_mb": ours["peak_rss_mb"] - ours["rss_before_mb"],
                 "jit_runtime_mb": ours["jit_runtime_mb"],
                 "log_mb": _log_mb(p)},
        "baseline": mode,
        mode: {"what": what,
                      "messages": base["messages"], "runs": baseline_runs, "median_s": t_base,
                      "all_s": base["seconds"], "messages_per_s": rate_base,
                      "peak_rss_mb": base["peak_rss_mb"],
                      "rss_after_import_mb": base["rss_before_mb"]},
        "speedup": rate_ours / rate_base,
        "cpus": os.cpu_count(),
        "load_average_1min": os.getloadavg()[0],
    }


def format_ingest_bench(r: dict[str, Any]) -> str:
    """Human-readable lines of :func:`run_ingest_bench`'s result."""
    name = r.get("baseline", "mcap_ros2")
    o, b = r["ours"], r[name]
    label = {"mcap_ros2": "mcap_ros2 decoding", "dfreader": "DFReader per message",
             "pyulog": "pyulog ULog parse"}.get(name, name)
    return "\n".join([
        f"log: {r['log']} ({r['messages_in_log']} messages, {o['log_mb']:.1f} MB)",
        f"sttlog FlightLog build : {o['messages_per_s'] / 1e6:6.2f} M msg/s  "
        f"(median {o['median_s']:.3f} s of {o['runs']}, {o['messages']} messages, "
        f"peak RSS {o['peak_rss_mb']:.0f} MB, {o['rss_after_import_mb']:.0f} MB after import)",
        f"  per CPU second       : {o['messages_per_cpu_s'] / 1e6:6.2f} M msg/s  "
        f"(median {o['median_cpu_s']:.3f} s CPU, all threads); the read raises RSS by "
        f"{o['read_rss_mb']:.0f} MB = {o['read_rss_mb'] / o['log_mb']:.1f} x the log "
        f"(numba's runtime, {o['jit_runtime_mb']:.0f} MB, counted with the imports)",
        f"{label:<23}: {b['messages_per_s'] / 1e6:6.3f} M msg/s  "
        f"(median {b['median_s']:.3f} s of {b['runs']}, {b['messages']} messages, "
        f"peak RSS {b['peak_rss_mb']:.0f} MB, {b['rss_after_import_mb']:.0f} MB after import)",
        f"ratio                  : {r['speedup']:.1f}x   ({r['cpus']} CPUs, load "
        f"{r['load_average_1min']:.2f})",
    ])


if __name__ == "__main__":  # worker: python -m sttlog.bench.ingest MODE LOG RUNS [CONFIG]
    mode, log_path, n_runs = sys.argv[1], sys.argv[2], int(sys.argv[3])
    if mode == "ours":
        print(json.dumps(_ours(log_path, n_runs, sys.argv[4] if len(sys.argv) > 4 else None)))
    else:
        fn = {"mcap_ros2": _mcap_ros2, "dfreader": _dfreader, "pyulog": _pyulog}[mode]
        print(json.dumps(fn(log_path, n_runs)))
