"""Big-bag ingest benchmark (not a test): a flight with camera and lidar topics beside it
against the same flight alone, both through `sttlog bench ingest`.

Writes a simulated flight (default mission flown for ``--duration`` s at 50 Hz) twice with
the same writer settings (:func:`sttlog.bench.sensor_bag.add_sensor_topics`): once with a
640x480 rgb8 camera (sensor_msgs/Image) and a 30,000-point lidar (sensor_msgs/PointCloud2),
both at 10 Hz, about 14 MB per second of flight, and once with the flight topics alone.
Then runs ``sttlog bench ingest`` on each (medians of ``--runs``, peak RSS of the reading
process) and prints both, the ratio of the medians and the load average. The big file is
deleted afterwards unless ``--keep``.

    .venv/bin/python benchmarks/big_bag.py --out /tmp/bigbag --duration 150 --runs 7

Layouts (``--layout``): ``rosbag2`` (default: what ``ros2 bag record -s mcap`` writes,
uncompressed 768 KiB chunks without CRC, topics interleaved), ``zstd`` (zstd chunks with
CRCs, the mcap Python writer's default), ``separate`` (every sensor message in a chunk of
its own).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

LAYOUTS = {"rosbag2": {}, "zstd": {"compression": "zstd", "crc": True},
           "separate": {"separate_chunks": True}}


def write_bags(out: Path, duration: float, layout: str) -> tuple[Path, Path]:
    """(the flight alone, the flight with camera and lidar), written once and reused."""
    from sttlog.bench.sensor_bag import SensorSpec, add_sensor_topics
    from sttlog.sim import SimConfig, simulate, write_mcap

    out.mkdir(parents=True, exist_ok=True)
    sim_path = out / f"flight_{duration:g}s.mcap"
    if not sim_path.exists():
        write_mcap(simulate(SimConfig(seed=7, duration=duration)), sim_path, truth_json=False)
    small = out / f"flight_{duration:g}s_{layout}.mcap"
    big = out / f"flight_{duration:g}s_{layout}_camera_lidar.mcap"
    kw = LAYOUTS[layout]
    if not small.exists():
        add_sensor_topics(sim_path, small, SensorSpec(camera_hz=0.0, lidar_hz=0.0), **kw)
    if not big.exists():
        spec = SensorSpec()
        need = spec.bytes_per_second() * duration * 1.1
        free = shutil.disk_usage(out).free
        if free < need + (2 << 30):
            raise SystemExit(f"{out}: {free / 1e9:.1f} GB free, the bag needs "
                             f"{need / 1e9:.1f} GB (and 2 GB to spare)")
        t = time.perf_counter()
        add_sensor_topics(sim_path, big, spec, **kw)
        print(f"wrote {big} ({big.stat().st_size / 1e9:.2f} GB) in "
              f"{time.perf_counter() - t:.0f} s", flush=True)
    return small, big


def bench(path: Path, runs: int, baseline_runs: int) -> dict:
    """`sttlog bench ingest PATH --json` in a fresh process."""
    cmd = [sys.executable, "-c", "from sttlog.cli import main; main()", "bench", "ingest",
           str(path), "--runs", str(runs), "--baseline-runs", str(baseline_runs), "--json"]
    load = os.getloadavg()[0]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=True)
    doc = json.loads(proc.stdout)
    doc["load_before"] = load
    doc["command"] = "sttlog bench ingest " + " ".join(cmd[5:])
    return doc


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("/tmp/sttlog_big_bag"))
    ap.add_argument("--duration", type=float, default=150.0, help="flight, s")
    ap.add_argument("--layout", choices=sorted(LAYOUTS), default="rosbag2")
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--baseline-runs", type=int, default=1)
    ap.add_argument("--keep", action="store_true", help="keep the big bag")
    a = ap.parse_args()
    small, big = write_bags(a.out, a.duration, a.layout)
    try:
        rows = {}
        for name, path in (("flight only", small), ("with camera + lidar", big),
                           ("flight only (again)", small)):
            r = bench(path, a.runs, a.baseline_runs)
            rows[name] = r
            o = r["ours"]
            print(f"{name:<22} {path.stat().st_size / 1e6:9.1f} MB  median {o['median_s']:.3f} s"
                  f"  (all {', '.join(f'{t:.3f}' for t in o['all_s'])})  peak RSS "
                  f"{o['peak_rss_mb']:.0f} MB  load {r['load_before']:.2f} -> "
                  f"{r['load_average_1min']:.2f}", flush=True)
        t_small = min(rows["flight only"]["ours"]["median_s"],
                      rows["flight only (again)"]["ours"]["median_s"])
        t_big = rows["with camera + lidar"]["ours"]["median_s"]
        print(f"ratio (big / small medians): {t_big / t_small:.2f}")
        print(f"command: {rows['with camera + lidar']['command']}")
        print(json.dumps({k: {"bytes": (big if "camera" in k else small).stat().st_size,
                              "median_s": v["ours"]["median_s"], "all_s": v["ours"]["all_s"],
                              "peak_rss_mb": v["ours"]["peak_rss_mb"],
                              "messages_decoded": v["ours"]["messages"],
                              "messages_in_log": v["messages_in_log"],
                              "load": [v["load_before"], v["load_average_1min"]]}
                          for k, v in rows.items()}, indent=1))
    finally:
        if not a.keep:
            big.unlink(missing_ok=True)
            print(f"deleted {big}")


if __name__ == "__main__":
    main()
