"""report.html of `sttlog analyze`: the identification report plus the legs and a map.

One self-contained page in the shared shell (template ``analysis.html.j2``): figures are
base64 PNGs from :mod:`sttlog.report.plotting`, no network resources. The map is drawn
north up, east right (the paper's x north on the vertical axis, y east on the horizontal).
"""

from __future__ import annotations

import html
import math
from dataclasses import replace
from typing import Any

import numpy as np

from sttlog.analysis.pipeline import Analysis
from sttlog.analysis.tables import leg_rows
from sttlog.report.identification import (
    failure_sections,
    log_source,
    report_sections,
)
from sttlog.report.page import Section, render_page
from sttlog.report.plotting import (
    C_FAST,
    C_FLOWN,
    C_OPT,
    C_WIND,
    C_WP,
    figure,
    png_base64,
    thin,
)

TEMPLATE = "analysis.html.j2"

#: Columns of the legs table.
LEGS_HEAD = ("leg", "WP", "t start (s)", "flown (s)", "fast (s)", "type", "optimal (s)",
             "optimal 95 % (s)", "time lost (s)", "time lost 95 % (s)", "Dubins (s)",
             "max dev. (m)", "wind (m/s)", "note")


def _map_png(a: Analysis) -> str:
    tab = a.log.table
    k = thin(len(tab))
    with figure(10.0, 8.0) as fig:
        ax = fig.subplots()
        ax.plot(tab["y"].to_numpy()[k], tab["x"].to_numpy()[k], color=C_FLOWN, lw=1.0,
                label="flown")
        # all legs of one planner as one NaN-separated line: one artist, fast to draw
        for name, color, ls in (("fast", C_FAST, "--"), ("optimal", C_OPT, "-")):
            xs, ys = [], []
            for r in a.results:
                plan = r.fast if name == "fast" else r.optimal
                if plan.converged and plan.time_s > 0:
                    smp = plan.sample(rate_hz=2.0)
                    xs += [smp["x"].to_numpy(), [np.nan]]
                    ys += [smp["y"].to_numpy(), [np.nan]]
            if xs:
                ax.plot(np.concatenate(ys), np.concatenate(xs), color=color, lw=1.2, ls=ls,
                        label=name)
        wp = a.cut.waypoints
        if len(wp):
            ax.scatter(wp[:, 1], wp[:, 0], color=C_WP, zorder=5, label="waypoints")
            for i, (x, y) in enumerate(wp):
                ax.annotate(f"WP{i}", (y, x), textcoords="offset points", xytext=(5, 5))
        if a.results:
            legs = [r.leg for r in a.results]
            mid = np.array([[(lg.start[0] + lg.end[0]) / 2, (lg.start[1] + lg.end[1]) / 2]
                            for lg in legs])
            w = np.array([lg.wind for lg in legs]) * 10.0
            ax.quiver(mid[:, 1], mid[:, 0], w[:, 1], w[:, 0], angles="xy", scale_units="xy",
                      scale=1.0, color=C_WIND, width=0.003)
            if len(legs) <= 30:
                for lg, (mx, my) in zip(legs, mid, strict=True):
                    ax.annotate(f"{lg.index}", (my, mx), color=C_WIND, fontsize=9,
                                textcoords="offset points", xytext=(-12, -12))
        ax.set_xlabel("east y (m)")
        ax.set_ylabel("north x (m)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True)
        ax.legend(loc="best", fontsize=10)
        ax.set_title("Flown, fast and optimal paths (north up; blue arrows: leg wind, "
                     "10 s drift)")
    return png_base64(fig)


def _time_lost_png(rows: list[dict]) -> str:
    idx = [r["index"] for r in rows]
    lost = [r["time_lost_s"] if r["time_lost_s"] is not None else math.nan for r in rows]
    err = np.zeros((2, len(rows)))
    for k, (r, v) in enumerate(zip(rows, lost, strict=True)):
        ci = r.get("time_lost_ci95")
        if ci is not None and None not in ci and math.isfinite(v):
            err[:, k] = (max(v - ci[0], 0.0), max(ci[1] - v, 0.0))
    with figure(10.0, 3.2) as fig:
        ax = fig.subplots()
        ax.bar(idx, lost, color=C_OPT)
        if err.any():
            ax.errorbar(idx, lost, yerr=err, fmt="none", ecolor="k", capsize=3, lw=1.0,
                        label="95 % interval (Monte Carlo)")
            ax.legend(loc="best")
        from matplotlib.ticker import MaxNLocator

        ax.xaxis.set_major_locator(MaxNLocator(integer=True))  # legs are whole numbers
        ax.set_xlabel("leg")
        ax.set_ylabel("time lost (s)")
        ax.set_title("Time lost per leg = flown time - optimal time")
        ax.grid(True, axis="y")
    return png_base64(fig)


def speeds_png(a: Analysis) -> str:
    """PNG (base64): airspeed, ground speed and wind speed over time (m/s), each leg's mean
    wind speed, and the wind direction (from, deg clockwise from north)."""
    tab = a.log.table
    k = thin(len(tab))
    t = tab["t"].to_numpy(float)[k]
    air = tab["airspeed"].to_numpy(float)[k]
    ground = np.hypot(tab["vx"].to_numpy(float), tab["vy"].to_numpy(float))[k]
    wx, wy = tab["wx"].to_numpy(float)[k], tab["wy"].to_numpy(float)[k]
    wind = np.hypot(wx, wy)
    with figure(10.0, 5.0) as fig:
        ax, ax2 = fig.subplots(2, 1, sharex=True, height_ratios=(2.0, 1.0))
        ax.plot(t, air, color="k", lw=0.8, label="airspeed")
        ax.plot(t, ground, color=C_FLOWN, lw=0.8, label="ground speed")
        ax.plot(t, wind, color=C_WIND, lw=0.8, label="wind speed")
        for j, r in enumerate(a.results):
            lg = r.leg
            ax.axvspan(lg.t_start, lg.t_end, color=C_WIND, alpha=0.06 if j % 2 else 0.12,
                       lw=0)
            ax.hlines(math.hypot(*lg.wind), lg.t_start, lg.t_end, color="#0b2a6b", lw=2.5,
                      label="leg mean wind" if j == 0 else None)
        ax.set_ylabel("m/s")
        ax.set_ylim(bottom=0.0)
        ax.grid(True)
        ax.legend(loc="best", ncol=4)
        ax.set_title("Wind beside airspeed and ground speed")
        frm = np.degrees(np.arctan2(-wy, -wx)) % 360.0  # where the air comes from
        ax2.plot(t, np.where(wind > 0.0, frm, np.nan), ".", ms=1.5, color=C_WIND)
        ax2.set_ylim(0.0, 360.0)
        ax2.set_yticks([0, 90, 180, 270, 360], ["N", "E", "S", "W", "N"])
        ax2.set_ylabel("wind from")
        ax2.set_xlabel("t (s)")
        ax2.grid(True)
    return png_base64(fig)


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


def legs_context(a: Analysis) -> dict[str, Any]:
    """What the legs section of the page shows: summary text, warnings, table, figures."""
    rows = leg_rows(a)
    return {
        "summary": legs_summary_text(a),
        "warnings": list(a.warnings),
        "head": LEGS_HEAD,
        "rows": _legs_table(rows),
        "figures": [
            {"b64": _map_png(a), "alt": "map", "wide": True,
             "caption": "Map, north up: the flown path, the fast and the optimal re-planned "
                        "paths, the waypoints and each leg's mean wind."},
            {"b64": _time_lost_png(rows), "alt": "time lost", "wide": True,
             "caption": "Time lost per leg: flown time minus the optimal time, with its "
                        "95 % interval."},
            {"b64": speeds_png(a), "alt": "wind, airspeed and ground speed", "wide": True,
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
