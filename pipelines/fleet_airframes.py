"""An airframe's history: its flights' coefficients in date order, pooled, and drift.

Grouping (:func:`airframe_of`): a log belongs to the airframe named by ``[vehicle]
airframe`` in --config (one name for every log of the run); else to the log's own vehicle
identity where its format has one (a PX4 ULog's ``sys_uuid``, an ArduPilot log's
``BRD_SERIAL_NUM``; :attr:`sttlog.io.readinfo.ReadInfo.vehicle_id`); else to the folder
that holds the log: for a rosbag2 bag (a folder, or a file beside the bag's
metadata.yaml) the folder that holds the bag's folder.

Drift (:func:`airframe_history`). The flights of an airframe with identified coefficients
are taken in date order. Each one after the first is tested against the *baseline*: the
inverse-variance (covariance-weighted) pooled estimate of the earlier flights that did not
drift themselves. With theta = (a_psi, a_beta), C its covariance (HAC standard errors and
their correlation) and P the pooled estimate's covariance::

    P = (sum C_i^-1)^-1,   theta_P = P sum C_i^-1 theta_i
    q = (theta - theta_P)' (C + P)^-1 (theta - theta_P)  ~  chi^2(k)  if nothing changed

(k = 2, or 1 with a_psi alone when a_beta is missing on the flight or the baseline). A
flight drifts when its p-value is below alpha / m: Bonferroni over the m flights tested in
the airframe, so the probability that an unchanged airframe shows any drift is at most
alpha = 1 % in all, whatever the dependence between the tests. A drifted flight stays out
of the baseline, so every flight after a jump is flagged against the airframe as it was.
The airframe's ``pooled`` estimate is that of its baseline flights.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from pipelines.fleet_row import FleetRow

#: False-alarm rate of the drift test per airframe, over all its flights.
ALPHA = 0.01
Z95 = 1.959963984540054  # two-sided 95 % normal quantile

SOURCE_CONFIG, SOURCE_LOG, SOURCE_FOLDER = "config", "log", "folder"


def airframe_of(row: FleetRow, configured: str | None = None) -> tuple[str, str]:
    """(airframe name, where it came from: "config", "log" or "folder") of a log."""
    if configured:
        return str(configured), SOURCE_CONFIG
    if row.vehicle_id:
        return row.vehicle_id, SOURCE_LOG
    p = Path(row.path)
    # a file of a rosbag2 bag (beside its metadata.yaml): the bag's folder is the log
    in_bag = not p.is_dir() and (p.parent / "metadata.yaml").is_file()
    holder = p.parent.parent if in_bag else p.parent
    return holder.name or str(holder), SOURCE_FOLDER


@dataclass(frozen=True)
class _Estimate:
    theta: np.ndarray  # (k,)
    cov: np.ndarray  # (k, k)


def _estimate(row: FleetRow, dims: int) -> _Estimate:
    """The flight's (a_psi[, a_beta]) and covariance."""
    assert row.a_psi is not None and row.a_psi_stderr is not None
    if dims == 1:
        return _Estimate(np.array([row.a_psi]), np.array([[row.a_psi_stderr**2]]))
    assert row.a_beta is not None and row.a_beta_stderr is not None
    r = row.a_psi_a_beta_corr or 0.0
    s1, s2 = row.a_psi_stderr, row.a_beta_stderr
    return _Estimate(np.array([row.a_psi, row.a_beta]),
                     np.array([[s1 * s1, r * s1 * s2], [r * s1 * s2, s2 * s2]]))


def _has_beta(row: FleetRow) -> bool:
    return row.a_beta is not None and bool(row.a_beta_stderr)


def _testable(row: FleetRow) -> bool:
    return row.ok and row.a_psi is not None and bool(row.a_psi_stderr)


def pooled(estimates: Sequence[_Estimate]) -> _Estimate:
    """The inverse-variance (covariance-weighted) mean of ``estimates``."""
    info = sum(np.linalg.inv(e.cov) for e in estimates)
    p = np.linalg.inv(info)
    return _Estimate(p @ sum(np.linalg.solve(e.cov, e.theta) for e in estimates), p)


def _chi2_sf(q: float, k: int) -> float:
    """Survival function of chi^2 with k = 1 or 2 degrees of freedom."""
    return math.erfc(math.sqrt(q / 2.0)) if k == 1 else math.exp(-q / 2.0)


def _coef(value: float | None, lo: float | None, hi: float | None) -> dict[str, Any] | None:
    return None if value is None else {"value": value, "ci95": [lo, hi]}


def _utc(t: float | None) -> str | None:
    if t is None:
        return None
    return datetime.fromtimestamp(t, tz=UTC).isoformat(timespec="seconds").replace(
        "+00:00", "Z")


def _pooled_json(est: _Estimate | None, n: int) -> dict[str, Any] | None:
    if est is None:
        return None
    out: dict[str, Any] = {"flights": n}
    for k, name in enumerate(("a_psi", "a_beta")[: len(est.theta)]):
        v, se = float(est.theta[k]), math.sqrt(float(est.cov[k, k]))
        out[name] = {"value": v, "stderr": se, "ci95": [v - Z95 * se, v + Z95 * se]}
    if len(est.theta) == 1:
        out["a_beta"] = None
    return out


def flight_order(rows: Sequence[FleetRow]) -> list[FleetRow]:
    """Ok rows in date order: by the log's start time (none: last), then by name."""
    return sorted((r for r in rows if r.ok),
                  key=lambda r: (r.log_start_unix_s is None, r.log_start_unix_s or 0.0, r.name))


def airframe_history(rows: Sequence[FleetRow], alpha: float = ALPHA) -> dict[str, Any]:
    """The history of one airframe's flights (``rows``, any order): see the module doc.

    Returns
    -------
    dict
        ``{"flights": [...], "pooled": {...} or None, "alpha", "tests", "per_test_alpha"}``;
        each flight ``{"log", "path", "start_utc", "a_psi": {"value", "ci95"}, "a_beta",
        "drift", "tested", "p_value", "baseline_flights"}``.
    """
    flights = flight_order(rows)
    testable = [r for r in flights if _testable(r)]
    m = max(len(testable) - 1, 0)
    per_test = alpha / m if m else alpha
    baseline: list[FleetRow] = []
    out = []
    for r in flights:
        rec: dict[str, Any] = {
            "log": r.name, "path": r.path, "start_utc": _utc(r.log_start_unix_s),
            "a_psi": _coef(r.a_psi, r.a_psi_ci95_lo, r.a_psi_ci95_hi),
            "a_beta": _coef(r.a_beta, r.a_beta_ci95_lo, r.a_beta_ci95_hi),
            "drift": False, "tested": False, "p_value": None, "baseline_flights": 0,
        }
        out.append(rec)
        if not _testable(r):
            continue
        if baseline:
            dims = 2 if _has_beta(r) and all(_has_beta(b) for b in baseline) else 1
            base = pooled([_estimate(b, dims) for b in baseline])
            here = _estimate(r, dims)
            d = here.theta - base.theta
            q = float(d @ np.linalg.solve(here.cov + base.cov, d))
            p = _chi2_sf(q, dims)
            rec.update(tested=True, p_value=p, baseline_flights=len(baseline),
                       drift=bool(p < per_test))
            if rec["drift"]:
                continue
        baseline.append(r)
    pool = None
    if baseline:
        dims = 2 if all(_has_beta(b) for b in baseline) else 1
        pool = _pooled_json(pooled([_estimate(b, dims) for b in baseline]), len(baseline))
    return {"flights": out, "pooled": pool, "alpha": alpha, "tests": m,
            "per_test_alpha": per_test}


def airframes_json(rows: Sequence[FleetRow], configured: str | None = None,
                   alpha: float = ALPHA) -> dict[str, Any]:
    """fleet.json's ``airframes``: airframe name -> its :func:`airframe_history` and the
    ``source`` of its name; ok logs only, airframes in name order."""
    groups: dict[str, list[FleetRow]] = {}
    sources: dict[str, str] = {}
    for r in rows:
        if not r.ok:
            continue
        name, source = airframe_of(r, configured)
        groups.setdefault(name, []).append(r)
        sources[name] = source
    return {name: {"source": sources[name], **airframe_history(groups[name], alpha)}
            for name in sorted(groups)}
