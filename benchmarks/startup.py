"""Start-up time of sttlog's short commands, each in a new process (not a test).

Runs ``sttlog --help``, ``sttlog plan`` (Table 1 case 1) and ``sttlog info`` on the shipped
sample N times each and prints the medians and the load average (see sttlog.bench.startup;
the same as ``sttlog bench startup``):

    .venv/bin/python benchmarks/startup.py --runs 5
"""

from __future__ import annotations

import argparse
import json

from sttlog.bench.startup import format_startup_bench, run_startup_bench


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5, help="timed runs per command (median)")
    ap.add_argument("--log", default=None, help="log for sttlog info (default: demo.mcap)")
    ap.add_argument("--no-cold", action="store_true",
                    help="skip the run with an empty numba cache")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args()
    r = run_startup_bench(args.runs, args.log, cold=not args.no_cold)
    print(json.dumps(r, indent=2) if args.json else format_startup_bench(r))


if __name__ == "__main__":
    main()
