"""Minimality check of the fast planner on many random eq. 83 cases (not part of the tests).

For each case the planner's time is compared with an independent brute-force search
(tests/planning/oracle.py: multi-start solves of the endpoint equations for each of the six
words). Prints the mismatches and a summary line.

    .venv/bin/python benchmarks/check_minimality.py --cases 300 --seed 7
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sttlog.model import VehicleModel
from sttlog.planning.fast import plan_fast
from sttlog.planning.random_cases import PAPER_MODEL, eq83_cases
from tests.planning.oracle import brute_force_time


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--cases", type=int, default=300)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--starts", type=int, default=30, help="starting points per word")
    ap.add_argument("--a-beta", type=float, default=PAPER_MODEL.a_beta)
    ap.add_argument("--delta-max", type=float, default=PAPER_MODEL.delta_max)
    args = ap.parse_args()
    model = VehicleModel(PAPER_MODEL.airspeed, PAPER_MODEL.a_psi, args.a_beta, args.delta_max)
    t0 = time.perf_counter()
    bad = 0
    for i, c in enumerate(eq83_cases(args.cases, args.seed)):
        p = plan_fast(c[0:3], c[3:6], c[6:8], model)
        t_bf, word = brute_force_time(tuple(c[0:3]), tuple(c[3:6]), tuple(c[6:8]),
                                      model, args.starts, seed=i)
        if abs(p.time_s - t_bf) > 1e-6:
            bad += 1
            print(f"case {i}: planner {p.path_type} {p.time_s:.6f} s, "
                  f"brute force {word} {t_bf:.6f} s, goal {c[3:6]}, wind {c[6:8]}")
    print(f"{args.cases - bad} of {args.cases} cases equal the brute-force minimum "
          f"({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
