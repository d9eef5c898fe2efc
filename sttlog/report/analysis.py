"""report.html of `sttlog analyze`: the identification report plus the legs and a map.

One self-contained page in the shared shell (template ``analysis.html.j2``): figures are
inline SVG drawn by :mod:`sttlog.report.svg` (long series decimated to the pixel columns,
point clouds and the flown track painted into bitmaps), no network resources. The map is drawn
north up, east right (the paper's x north on the vertical axis, y east on the horizontal).
"""

from __future__ import annotations

import html
import math
from dataclasses import replace
from typing import Any

import numpy as np

from sttlog.analysis.pipeline import Analysis
from sttlog.analysis.tables import leg_rows, mission_totals, mission_totals_text
from sttlog.planning.plan import sample_plans
from sttlog.report.identification import (
    failure_sections,
    log_source,
    report_sections,
)
from sttlog.report.identification_figures import WIDTH_PX
from sttlog.report.page import Section, render_page
from sttlog.report.plotting import C_FAST, C_FLOWN, C_OPT, C_WIND, C_WP
from sttlog.report.svg import Figure

TEMPLATE = "analysis.html.j2"

#: Columns of the legs table.
LEGS_HEAD = ("leg", "WP", "t start (s)", "flown (s)", "fast (s)", "type", "optimal (s)",
             "optimal 95 % (s)", "time lost (s)", "time lost 95 % (s)", "Dubins (s)",
             "max dev. (m)", "wind (m/s)", "note")


def _map_svg(a: Analysis) -> str:
    """The map, north up: flown track (every sample, painted), each leg's fast and optimal
    paths (2 Hz), the waypoints and each leg's mean wind (10 s drift)."""
    tab = a.log.table
    fig = Figure(WIDTH_PX, 800)
    (ax,) = fig.grid(1, 1)
    ax.equal = True
    ax.trace(tab["y"].to_numpy(float), tab["x"].to_numpy(float), C_FLOWN, label="flown")
    # all legs of one planner as one NaN-separated line
    for name, color, dash in (("fast", C_FAST, "6 3"), ("optimal", C_OPT, None)):
        plans = [(r.fast if name == "fast" else r.optimal) for r in a.results]
        plans = [p for p in plans if p.converged and p.time_s > 0]
        if plans:
            gap = np.full((1, 3), np.nan)
            xy = np.concatenate([q for _, st in sample_plans(plans, 2.0) for q in (st, gap)])
            ax.path(xy[:, 1], xy[:, 0], color, lw=1.3, dash=dash, label=name)
    wp = a.cut.waypoints
    if len(wp):
        ax.markers(wp[:, 1], wp[:, 0], C_WP, r=5.0, label="waypoints")
        for i, (x, y) in enumerate(wp):
            ax.text(y, x, f"WP{i}", dx=6, dy=-6)
    if a.results:
        legs = [r.leg for r in a.results]
        mid = np.array([[(lg.start[0] + lg.end[0]) / 2, (lg.start[1] + lg.end[1]) / 2]
                        for lg in legs])
        w = np.array([lg.wind for lg in legs]) * 10.0
        ax.arrows(mid[:, 1], mid[:, 0], w[:, 1], w[:, 0], C_WIND)
        if len(legs) <= 30:
            for lg, (mx, my) in zip(legs, mid, strict=True):
                ax.text(my, mx, f"{lg.index}", color=C_WIND, dx=-14, dy=14, size=10)
    ax.labels("east y (m)", "north x (m)",
              "Flown, fast and optimal paths (north up; blue arrows: leg wind, 10 s drift)")
    ax.legend("upper right")
    return fig.svg()


def _time_lost_svg(rows: list[dict]) -> str:
    idx = np.array([r["index"] for r in rows], dtype=float)
    lost = np.array([r["time_lost_s"] if r["time_lost_s"] is not None else math.nan
                     for r in rows], dtype=float)
    lo, hi = np.full(len(rows), np.nan), np.full(len(rows), np.nan)
    for k, (r, v) in enumerate(zip(rows, lost, strict=True)):
        ci = r.get("time_lost_ci95")
        if ci is not None and None not in ci and math.isfinite(v):
            lo[k], hi[k] = min(ci[0], v), max(ci[1], v)
    fig = Figure(WIDTH_PX, 320)
    (ax,) = fig.grid(1, 1)
    ax.bars(idx, lost, C_OPT)
    top = np.nanmax(np.r_[lost, hi, 0.0])
    if np.isfinite(lo).any():
        ax.errorbars(idx, lo, hi, "#000000", cap=3.0, label="95 % interval (Monte Carlo)")
        ax.legend("upper right")
        ax.ylim[1] = 1.25 * top if top > 0 else None  # room for the legend
    ax.integer_x = True  # legs are whole numbers
    ax.labels("leg", "time lost (s)", "Time lost per leg = flown time - optimal time")
    return fig.svg()


def speeds_svg(a: Analysis) -> str:
    """SVG: airspeed, ground speed and wind speed over time (m/s), each leg's mean wind
    speed (legs shaded), and the wind direction (from, deg clockwise from north)."""
    tab = a.log.table
    t = tab["t"].to_numpy(float)
    air = tab["airspeed"].to_numpy(float)
    ground = np.hypot(tab["vx"].to_numpy(float), tab["vy"].to_numpy(float))
    wx, wy = tab["wx"].to_numpy(float), tab["wy"].to_numpy(float)
    wind = np.hypot(wx, wy)
    fig = Figure(WIDTH_PX, 500)
    ax, ax2 = fig.grid(2, 1, sharex=True, height_ratios=(2.0, 1.0))
    if a.results:
        t0 = np.array([r.leg.t_start for r in a.results])
        t1 = np.array([r.leg.t_end for r in a.results])
        ax.vspans(t0, t1, C_WIND, np.where(np.arange(t0.size) % 2, 0.06, 0.12))
    ax.line(t, air, "#000000", lw=0.8, label="airspeed")
    ax.line(t, ground, C_FLOWN, lw=0.8, label="ground speed")
    ax.line(t, wind, C_WIND, lw=0.8, label="wind speed")
    if a.results:
        ax.hlines([math.hypot(*r.leg.wind) for r in a.results], t0, t1, "#0b2a6b", lw=2.5,
                  label="leg mean wind")
    ax.ylim[0] = 0.0
    top = np.nanmax(np.r_[air, ground, wind, 1.0])
    ax.ylim[1] = 1.25 * float(top)  # room for the legend
    ax.labels("", "m/s", "Wind beside airspeed and ground speed")
    ax.legend("upper right", ncol=4)
    frm = np.degrees(np.arctan2(-wy, -wx)) % 360.0  # where the air comes from
    ax2.dots(t, np.where(wind > 0.0, frm, np.nan), C_WIND, size=1)
    ax2.ylim[:] = [0.0, 360.0]
    ax2.yticks = ([0, 90, 180, 270, 360], ["N", "E", "S", "W", "N"])
    ax2.labels("t (s)", "wind from")
    return fig.svg()


def _fmt(v: Any, spec: str = ".2f") -> str:
    return "—" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)


def _ci(v: list[float | None] | None) -> str:
    if v is None or None in v:
        return "—"
    return f"{_fmt(v[0])} to {_fmt(v[1])}"


def _legs_table(rows: list[dict[str, Any]]) -> list[tuple[str, ...]]:
    out: list[tuple[str, ...]] = []
    for r in rows:
        opt = r["rigorous_time_s"] if r["rigorous_converged"] else r["fast_time_s"]
        note = "" if r["rigorous_converged"] in (True, None) else (
            "rigorous: " + (r["rigorous_reason"] or "not converged"))
        out.append((
            str(r["index"]), f"{r['waypoint_from']}→{r['waypoint_to']}",
            _fmt(r["t_start"], ".1f"), _fmt(r["flown_time_s"]), _fmt(r["fast_time_s"]),
            r["fast_variant"] or "—", _fmt(opt), _ci(r.get("optimal_time_ci95")),
            _fmt(r["time_lost_s"]), _ci(r.get("time_lost_ci95")),
            _fmt(r["dubins_time_s"]), _fmt(r["deviation_max_m"], ".1f"),
            f"({_fmt(r['wind'][0], '.1f')}, {_fmt(r['wind'][1], '.1f')})", note))
    return out


def legs_summary_text(a: Analysis) -> str:
    """The sentence over the legs table: legs, model, rigorous convergence, time lost."""
    s = a.leg_summary
    m = a.model
    text = (
        f"{s.n_legs} legs between waypoint passages (acceptance radius "
        f"{a.cut.acceptance_radius:g} m). Re-planned from the flown start to the flown end "
        f"state under each leg's mean wind with V = {m.airspeed:.2f} m/s, "
        f"a_psi = {m.a_psi:.4g} 1/s, a_beta = {m.a_beta:.4g}, delta_max = {m.delta_max:.4g} rad "
        f"({', '.join(f'{k}: {v}' for k, v in a.model_source.items())}). "
    )
    if s.n_rigorous:
        text += f"Rigorous solver converged on {s.n_rigorous_converged} of {s.n_legs} legs."
    else:
        text += "Rigorous solver not run: the optimal time is the fast planner's."
    if s.time_lost_total_s is not None and s.time_lost_median_s is not None:
        text += (f" Time lost: total {s.time_lost_total_s:.2f} s, median "
                 f"{s.time_lost_median_s:.2f} s per leg.")
    return text + uncertainty_text(a)


def uncertainty_text(a: Analysis) -> str:
    """The sentence on the 95 % intervals: what was drawn, how often, the total's interval."""
    u = a.uncertainty
    if u is None:
        return ""
    varied = ", ".join(u.varied) if u.varied else "nothing (every input exact)"
    text = (f" 95 % intervals: {u.n_draws} Monte Carlo draws of {varied} through the fast "
            "planner (the coefficients jointly, with the correlation of a_psi and a_beta")
    c = u.coefficients
    if c is not None and c.corr_psi_beta is not None:
        text += f" = {c.corr_psi_beta:+.2f}"
    text += "; each leg's mean wind with its covariance)."
    if u.time_lost_total_ci95 is not None:
        lo, hi = u.time_lost_total_ci95
        text += f" Total time lost 95 %: {lo:.2f} to {hi:.2f} s."
    return text


def mission_text(a: Analysis) -> str:
    """The mission's three totals (mission.json) and what they mean, one paragraph."""
    text = ("Mission through the same waypoints, from the flown start state: "
            + mission_totals_text(a) + ".")
    _, legs, mission = mission_totals(a)
    if legs is not None and mission is not None:
        text += (f" Freeing the headings at the waypoints saves {legs - mission:.2f} s more "
                 "than re-planning each leg with its flown headings (mission.json).")
    return text


def legs_context(a: Analysis) -> dict[str, Any]:
    """What the legs section of the page shows: summary text, warnings, table, figures."""
    rows = leg_rows(a)
    return {
        "summary": legs_summary_text(a),
        "mission": mission_text(a),
        "warnings": list(a.warnings),
        "head": LEGS_HEAD,
        "rows": _legs_table(rows),
        "figures": [
            {"svg": _map_svg(a), "alt": "map", "wide": True,
             "caption": "Map, north up: the flown path, the fast and the optimal re-planned "
                        "paths, the waypoints and each leg's mean wind."},
            {"svg": _time_lost_svg(rows), "alt": "time lost", "wide": True,
             "caption": "Time lost per leg: flown time minus the optimal time, with its "
                        "95 % interval."},
            {"svg": speeds_svg(a), "alt": "wind, airspeed and ground speed", "wide": True,
             "caption": "Wind beside airspeed and ground speed over the flight (legs "
                        "shaded, with each leg's mean wind speed) and the direction the "
                        "wind blows from."},
        ],
    }


def render_analysis_report(a: Analysis) -> str:
    """The whole report.html text."""
    if a.identification is not None:
        parts = report_sections(a.identification, a.log)
    elif a.identification_skipped:
        parts = failure_sections(a.log, a.identification_skipped)
        skipped = Section("reason", "Identification skipped",
                          f"<p>{html.escape(a.identification_skipped)}; the legs were "
                          "re-planned with the given coefficients.</p>")
        parts = replace(parts, title="sttlog analysis", sections=(skipped, *parts.sections[1:]))
    else:
        parts = failure_sections(a.log, "identification failed; the given coefficients "
                                 "were used: " + "; ".join(a.warnings))
    src = log_source(a.log)
    return render_page(TEMPLATE, {
        "title": "sttlog analysis",
        "subtitle": f"Log: {src}",
        "source": src,
        "head": parts.sections[:1],
        "tail": parts.sections[1:],
        "legs": legs_context(a),
    })
