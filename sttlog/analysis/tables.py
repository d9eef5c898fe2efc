"""The contents of an analysis' data files, as plain JSON and CSV: legs.json rows
(:func:`leg_rows`), legs.csv (:func:`legs_csv`), coefficients.json
(:func:`coefficients_json`) and mission.json (:func:`mission_json`).

Below both :mod:`sttlog.report` (the pages show these rows) and
:mod:`sttlog.analysis.outputs` (which writes them), so that neither imports the other.
"""

from __future__ import annotations

import csv
import io
from typing import Any

from sttlog.analysis.pipeline import Analysis
from sttlog.jsonsafe import json_num


def _pair(v: tuple[float, float] | None) -> list[float | None] | None:
    return None if v is None else [json_num(v[0]), json_num(v[1])]


def leg_rows(analysis: Analysis) -> list[dict[str, Any]]:
    """legs.json rows (plain JSON types; null where a value does not exist).

    ``optimal_time_ci95`` and ``time_lost_ci95`` are the Monte Carlo 95 % intervals of
    :mod:`sttlog.analysis.uncertainty` (null without them).
    """
    unc = analysis.uncertainty
    intervals = {li.index: li for li in unc.legs} if unc is not None else {}
    rows = []
    for r in analysis.results:
        li = intervals.get(r.leg.index)
        lg = r.leg
        rig = r.rigorous
        rows.append({
            "index": lg.index,
            "waypoint_from": lg.waypoint_from,
            "waypoint_to": lg.waypoint_to,
            "t_start": lg.t_start,
            "t_end": lg.t_end,
            "start": list(lg.start),
            "end": list(lg.end),
            "wind": list(lg.wind),
            "wind_std": [json_num(v) for v in lg.wind_std],
            "wind_ci95": [[json_num(v) for v in ci] for ci in lg.wind_estimate.ci95],
            "wind_cov": [[json_num(v) for v in row] for row in lg.wind_cov],
            "wind_source": lg.wind_source,
            "flown_time_s": lg.flown_time_s,
            "fast_time_s": json_num(r.fast.time_s) if r.fast.converged else None,
            "fast_path_type": r.fast.path_type if r.fast.converged else None,
            "fast_variant": r.fast.detail.get("variant") if r.fast.converged else None,
            "rigorous_time_s": json_num(rig.time_s) if rig is not None and rig.converged else None,
            "rigorous_converged": bool(rig.converged) if rig is not None else None,
            "rigorous_reason": (rig.reason or None) if rig is not None and not rig.converged
            else None,
            "dubins_time_s": json_num(r.dubins.time_s) if r.dubins is not None
            and r.dubins.converged else None,
            "time_lost_s": json_num(r.time_lost_s),
            "optimal_time_ci95": _pair(li.optimal_time_ci95) if li else None,
            "time_lost_ci95": _pair(li.time_lost_ci95) if li else None,
            "optimal_source": r.optimal_source,
            "deviation_mean_m": json_num(r.deviation_mean_m),
            "deviation_max_m": json_num(r.deviation_max_m),
        })
    return rows


CSV_FIELDS = ("index", "waypoint_from", "waypoint_to", "t_start", "t_end", "start_x",
              "start_y", "start_psi", "end_x", "end_y", "end_psi", "wind_x", "wind_y",
              "flown_time_s", "fast_time_s", "fast_path_type", "rigorous_time_s",
              "rigorous_converged", "dubins_time_s", "time_lost_s", "optimal_source",
              "deviation_mean_m", "deviation_max_m", "optimal_time_ci95_lo",
              "optimal_time_ci95_hi", "time_lost_ci95_lo", "time_lost_ci95_hi")


def legs_csv(rows: list[dict[str, Any]]) -> str:
    """legs.csv text: one row per leg, states and wind split into columns."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_FIELDS, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        flat = dict(r)
        for key, names in (("start", ("start_x", "start_y", "start_psi")),
                           ("end", ("end_x", "end_y", "end_psi")),
                           ("wind", ("wind_x", "wind_y")),
                           ("optimal_time_ci95", ("optimal_time_ci95_lo",
                                                  "optimal_time_ci95_hi")),
                           ("time_lost_ci95", ("time_lost_ci95_lo", "time_lost_ci95_hi"))):
            flat.update(zip(names, r[key] or (None,) * len(names), strict=True))
        w.writerow({k: ("" if flat.get(k) is None else flat[k]) for k in CSV_FIELDS})
    return buf.getvalue()


def coefficients_json(analysis: Analysis) -> dict[str, Any]:
    """coefficients.json: the identification (when it ran) plus the model used."""
    out: dict[str, Any] = analysis.identification.to_json() if analysis.identification else {}
    m = analysis.model
    out["model_used"] = {"airspeed": m.airspeed, "a_psi": m.a_psi, "a_beta": m.a_beta,
                         "delta_max": m.delta_max, "rho": m.rho, "beta_hat": m.beta_hat,
                         "source": analysis.model_source}
    unc = analysis.uncertainty
    if unc is not None:
        out["uncertainty"] = {
            "method": "Monte Carlo through the fast planner (sttlog.analysis.uncertainty)",
            "draws": unc.n_draws, "seed": unc.seed, "varied": list(unc.varied),
            "coefficients": unc.coefficients.to_json() if unc.coefficients else None,
            "time_lost_total_ci95": _pair(unc.time_lost_total_ci95),
        }
    if analysis.identification_skipped:
        out["identification_skipped"] = analysis.identification_skipped
    if analysis.log.read.window is not None:
        out["window"] = analysis.log.read.window.to_json()
    return out


def mission_totals(analysis: Analysis) -> tuple[float, float | None, float | None]:
    """(flown, legs optimal, mission optimal) totals, s.

    flown: the sum of the legs' flown times; legs optimal: the sum of their fast times
    with the flown headings (None if a leg has none); mission optimal: the mission
    optimum's total with the headings free (None when it was not planned). Both optima
    are the fast planner's, so they compare like for like.
    """
    flown = float(sum(r.leg.flown_time_s for r in analysis.results))
    fast = [r.fast for r in analysis.results]
    legs = float(sum(p.time_s for p in fast)) if fast and all(p.converged for p in fast) \
        else None
    mission = analysis.mission.time_s if analysis.mission is not None else None
    return flown, legs, mission


def mission_totals_text(analysis: Analysis) -> str:
    """The three totals of :func:`mission_totals` as one phrase (the console, the report)."""
    flown, legs, mission = mission_totals(analysis)

    def f(v: float | None) -> str:
        return "n/a" if v is None else f"{v:.2f} s"

    return (f"flown {f(flown)}, legs optimal (flown headings) {f(legs)}, "
            f"mission optimal (headings free) {f(mission)}")


def mission_json(analysis: Analysis) -> dict[str, Any]:
    """mission.json: the model, the three totals and the mission optimum's legs."""
    m = analysis.model
    flown, legs, mission = mission_totals(analysis)
    return {
        "model": {"airspeed": m.airspeed, "a_psi": m.a_psi, "a_beta": m.a_beta,
                  "delta_max": m.delta_max},
        "planner": "fast",
        "flown_total_s": json_num(flown),
        "legs_optimal_total_s": json_num(legs),
        "mission_optimal_total_s": json_num(mission),
        "legs": analysis.mission.legs_json() if analysis.mission is not None else [],
    }
