"""Identification benchmark (not a test): time and peak RSS of ``identify`` alone on a log.

Reads the log, hands the reader's freed memory back (``sttlog.memory.release``), resets the
process's peak RSS (``sttlog.memory.reset_peak``), runs :func:`sttlog.identify.identify`
``--repeats`` times and prints JSON: the RSS after the read, the identify stage's peak
(``VmHWM``) and the RSS after it, its CPU and wall times (median), and the load average.
The first run is a warm-up (numba's cached kernels load) unless ``--repeats 1``.

    .venv/bin/python benchmarks/identify_memory.py /tmp/b10/ten.mcap --repeats 1
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time

from sttlog.identify import identify
from sttlog.io.reader import read_flightlog
from sttlog.memory import release, reset_peak, status_mb


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("log")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    load_before = os.getloadavg()
    log = read_flightlog(args.log)
    release()
    after_read = status_mb("VmRSS")
    if args.repeats > 1:
        identify(log)  # warm-up: the kernels' caches
        release()
    reset_peak()
    cpu, wall = [], []
    for _ in range(max(1, args.repeats - 1) if args.repeats > 1 else 1):
        c0, w0 = time.process_time(), time.perf_counter()
        ident = identify(log)
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
        del ident
    print(json.dumps({
        "log": args.log, "rows": len(log.table),
        "rss_after_read_mb": after_read, "identify_peak_rss_mb": status_mb("VmHWM"),
        "rss_after_identify_mb": status_mb("VmRSS"),
        "identify_cpu_s": statistics.median(cpu), "identify_wall_s": statistics.median(wall),
        "load_before": list(load_before), "load_after": list(os.getloadavg()),
    }))


if __name__ == "__main__":
    main()
