"""report.html of `sttlog analyze`: the identification report plus the legs and a map.

One self-contained page: figures are base64 PNGs, no network resources. The map is drawn
north up, east right (the paper's x north on the vertical axis, y east on the horizontal).
"""

from __future__ import annotations

import html
import math
from dataclasses import replace

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np

from sttlog.analysis.pipeline import Analysis, leg_rows
from sttlog.report.figures import png_base64, thin
from sttlog.report.identification import (
    ReportSections,
    Section,
    failure_sections,
    render_page,
    report_css,
    report_sections,
)

C_FLOWN, C_FAST, C_OPT, C_WP = "#7f7f7f", "#ff8c1a", "#1a9e5c", "#d4a800"


def _map_png(a: Analysis) -> str:
    tab = a.log.table
    fig, ax = plt.subplots(figsize=(10, 8))
    k = thin(len(tab))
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
                  scale=1.0, color="#3b7dd8", width=0.003)
        if len(legs) <= 30:
            for lg, (mx, my) in zip(legs, mid, strict=True):
                ax.annotate(f"{lg.index}", (my, mx), color="#3b7dd8", fontsize=9,
                            textcoords="offset points", xytext=(-12, -12))
    ax.set_xlabel("east y (m)")
    ax.set_ylabel("north x (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(loc="best")
    ax.set_title("Flown, fast and optimal paths (north up; blue arrows: leg wind, 10 s drift)")
    return png_base64(fig)


def _time_lost_png(rows: list[dict]) -> str:
    fig, ax = plt.subplots(figsize=(10, 3.2))
    idx = [r["index"] for r in rows]
    lost = [r["time_lost_s"] if r["time_lost_s"] is not None else math.nan for r in rows]
    ax.bar(idx, lost, color=C_OPT)
    ax.set_xlabel("leg")
    ax.set_ylabel("time lost (s)")
    ax.set_title("Time lost per leg = flown time - optimal time")
    ax.grid(alpha=0.3, axis="y")
    return png_base64(fig)


def _fmt(v, spec: str = ".2f") -> str:
    return "—" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)


def _legs_table(rows: list[dict]) -> str:
    head = ("leg", "WP", "t start (s)", "flown (s)", "fast (s)", "type", "optimal (s)",
            "time lost (s)", "Dubins (s)", "max dev. (m)", "wind (m/s)", "note")
    out = ["<table class='coef'><tr>" + "".join(f"<th>{h}</th>" for h in head) + "</tr>"]
    for r in rows:
        opt = r["rigorous_time_s"] if r["rigorous_converged"] else r["fast_time_s"]
        note = "" if r["rigorous_converged"] in (True, None) else (
            "rigorous: " + (r["rigorous_reason"] or "not converged"))
        cells = (
            str(r["index"]), f"{r['waypoint_from']}→{r['waypoint_to']}", _fmt(r["t_start"], ".1f"),
            _fmt(r["flown_time_s"]), _fmt(r["fast_time_s"]),
            html.escape(r["fast_variant"] or "—"), _fmt(opt), _fmt(r["time_lost_s"]),
            _fmt(r["dubins_time_s"]), _fmt(r["deviation_max_m"], ".1f"),
            f"({_fmt(r['wind'][0], '.1f')}, {_fmt(r['wind'][1], '.1f')})", html.escape(note))
        out.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
    out.append("</table>")
    return "".join(out)


def legs_section(a: Analysis) -> Section:
    """The legs: table, time lost and the map."""
    rows = leg_rows(a)
    lost = np.array([r["time_lost_s"] for r in rows if r["time_lost_s"] is not None])
    n_rig = sum(1 for r in rows if r["rigorous_converged"])
    m = a.model
    summary = (
        f"<p>{len(rows)} legs between waypoint passages (acceptance radius "
        f"{a.cut.acceptance_radius:g} m). Re-planned from the flown start to the flown end "
        f"state under each leg's mean wind with V = {m.airspeed:.2f} m/s, "
        f"a_psi = {m.a_psi:.4g} 1/s, a_beta = {m.a_beta:.4g}, delta_max = {m.delta_max:.4g} rad "
        f"({', '.join(f'{k}: {v}' for k, v in a.model_source.items())}). "
        f"Rigorous solver converged on {n_rig} of {len(rows)} legs. "
        + (f"Time lost: total {lost.sum():.2f} s, median {np.median(lost):.2f} s per leg."
           if lost.size else "") + "</p>"
    )
    warn = "".join(f"<p class='warn'>{html.escape(w)}</p>" for w in a.warnings)
    figs = (f"<img alt='map' src='data:image/png;base64,{_map_png(a)}'>"
            f"<img alt='time lost' src='data:image/png;base64,{_time_lost_png(rows)}'>")
    return Section("legs", "Legs, re-planned paths and time lost",
                   summary + warn + _legs_table(rows) + figs)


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
    parts = ReportSections(
        title="sttlog analysis",
        sections=(*parts.sections[:1], legs_section(a), *parts.sections[1:]),
        figures=parts.figures,
        css=parts.css or report_css(),
    )
    return render_page(parts, f"Log: {a.log.read.source}")
