"""run_rigorous_bench: its summary is consistent (no timing is asserted)."""

import math

from sttlog.bench.rigorous import run_rigorous_bench


def test_bench_summary_is_consistent():
    r = run_rigorous_bench(30, 5)
    assert r["runs"] == 30 and r["seed"] == 5
    assert r["converged_fraction"] == r["converged"] / 30
    assert r["converged"] >= 29
    assert r["rigorous_worse"] == 0
    assert len(r["failures"]) == 30 - r["converged"]
    assert 0.0 < r["median_ms"] <= r["p99_ms"] <= r["max_ms"]
    # the fast path is never faster than the optimum, and within a few percent of it
    assert -1e-6 <= r["excess_mean_pct"] <= r["excess_max_pct"] < 5.0
    assert math.isfinite(r["excess_max_s"])
