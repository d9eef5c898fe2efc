"""fleet_report.html: one self-contained page (PNG figures embedded as base64, no links out).

Coefficient estimates over the flights with their 95 % intervals, the distribution of the
time lost per leg, and the fleet table with every failure's reason.
"""

from __future__ import annotations

import base64
import html
import io
import math
from typing import Any

from pipelines.fleet_row import FleetRow, summary_counts


def flight_order(rows: tuple[FleetRow, ...] | list[FleetRow]) -> list[FleetRow]:
    """Ok rows in flight order: by the log's start time, then by name."""
    ok = [r for r in rows if r.ok]
    return sorted(ok, key=lambda r: (r.log_start_unix_s is None, r.log_start_unix_s or 0.0,
                                     r.name))


def _png(fig: Any) -> str:
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode("ascii")


def coefficients_figure(rows: list[FleetRow]) -> str:
    """PNG (base64) of a_psi and a_beta over the flights, 95 % intervals as error bars."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(max(6.0, 0.5 * len(rows) + 3.0), 5.5), sharex=True)
    x = list(range(len(rows)))
    for ax, name, unit in ((axes[0], "a_psi", "1/s"), (axes[1], "a_beta", "rad/rad")):
        ys, lo, hi = [], [], []
        for r in rows:
            v = getattr(r, name)
            ys.append(math.nan if v is None else v)
            a, b = getattr(r, f"{name}_ci95_lo"), getattr(r, f"{name}_ci95_hi")
            lo.append(0.0 if a is None or v is None else v - a)
            hi.append(0.0 if b is None or v is None else b - v)
        ax.errorbar(x, ys, yerr=[lo, hi], fmt="o", capsize=4, color="C0" if name == "a_psi"
                    else "C1", label="estimate, 95 % interval")
        finite = sorted(y for y in ys if math.isfinite(y))
        if finite:
            med = finite[len(finite) // 2] if len(finite) % 2 else \
                0.5 * (finite[len(finite) // 2 - 1] + finite[len(finite) // 2])
            ax.axhline(med, color="0.5", lw=0.8, ls="--", label=f"fleet median {med:.4g}")
        ax.set_ylabel(f"{name} ({unit})")
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[1].set_xticks(x, [r.name for r in rows], rotation=45, ha="right", fontsize=8)
    axes[1].set_xlabel("flight (in order of the log's start time)")
    fig.suptitle("Identified coefficients over the flights")
    return _png(fig)


def time_lost_figure(rows: list[FleetRow]) -> str:
    """PNG (base64): histogram of the time lost per leg over the fleet, and per flight."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(11.0, 4.0))
    legs = [v for r in rows for v in r.time_lost_legs_s]
    if legs:
        ax0.hist(legs, bins=max(5, min(40, len(legs) // 2)), color="C2", alpha=0.8)
    ax0.set_xlabel("time lost per leg (flown - optimal), s")
    ax0.yaxis.get_major_locator().set_params(integer=True)
    ax0.set_ylabel("legs")
    ax0.set_title(f"{len(legs)} legs over {len(rows)} flights")
    ax0.grid(alpha=0.3)
    with_legs = [r for r in rows if r.time_lost_legs_s]
    if with_legs:
        ax1.boxplot([list(r.time_lost_legs_s) for r in with_legs])
        ax1.set_xticks(range(1, len(with_legs) + 1), [r.name for r in with_legs],
                       rotation=45, ha="right", fontsize=8)
    ax1.set_ylabel("time lost per leg, s")
    ax1.set_title("per flight")
    ax1.grid(alpha=0.3)
    return _png(fig)


def _cell(v: Any, fmt: str = "{:.4g}") -> str:
    if v is None:
        return "—"
    if isinstance(v, float):
        return fmt.format(v)
    return html.escape(str(v))


def _ci(lo: float | None, hi: float | None) -> str:
    return "—" if lo is None or hi is None else f"[{lo:.4g}, {hi:.4g}]"


def table_html(rows: tuple[FleetRow, ...] | list[FleetRow]) -> str:
    """The fleet table (every log, failures with their reason)."""
    head = ("log", "status", "a_psi (1/s)", "95 %", "a_beta", "95 %", "V (m/s)", "δmax (rad)",
            "legs", "lost median (s)", "lost total (s)", "rigorous ok", "wall (s)", "reason")
    out = ["<table><thead><tr>", *(f"<th>{h}</th>" for h in head), "</tr></thead><tbody>"]
    for r in rows:
        status = r.status + (" (up to date)" if r.skipped else "")
        cls = "ok" if r.ok else "failed"
        cells = (html.escape(r.name), status, _cell(r.a_psi),
                 _ci(r.a_psi_ci95_lo, r.a_psi_ci95_hi), _cell(r.a_beta),
                 _ci(r.a_beta_ci95_lo, r.a_beta_ci95_hi), _cell(r.airspeed),
                 _cell(r.delta_max), _cell(r.n_legs), _cell(r.time_lost_median_s, "{:.2f}"),
                 _cell(r.time_lost_total_s, "{:.2f}"), _cell(r.rigorous_converged),
                 _cell(r.wall_time_s, "{:.1f}"), _cell(r.reason))
        out.append(f'<tr class="{cls}">' + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
    out.append("</tbody></table>")
    return "\n".join(out)


_CSS = """body{font-family:system-ui,sans-serif;margin:2em;max-width:1200px;color:#222}
table{border-collapse:collapse;font-size:13px}td,th{border:1px solid #ccc;padding:3px 6px;
text-align:right}td:first-child,td:last-child{text-align:left}tr.failed{background:#fde8e8}
img{max-width:100%}.counts{font-size:15px}"""


def render_fleet_report(rows: tuple[FleetRow, ...] | list[FleetRow], meta: dict[str, Any]
                        ) -> str:
    """The whole fleet_report.html.

    Parameters
    ----------
    rows : sequence of FleetRow
        Every log of the run, failed ones included.
    meta : dict
        Run settings shown at the top (``created_utc``, ``out``, ...).
    """
    flights = flight_order(rows)
    c = summary_counts(rows)
    parts = [
        "<!DOCTYPE html><html><head><meta charset='utf-8'><title>sttlog fleet</title>",
        f"<style>{_CSS}</style></head><body>",
        "<h1>Fleet analysis</h1>",
        f"<p class='counts'>{c['logs']} logs: <b>{c['ok']} ok</b> ({c['skipped']} up to date, "
        f"not re-analysed), <b>{c['failed']} failed</b>. Created "
        f"{html.escape(str(meta.get('created_utc', '')))} by sttlog "
        f"{html.escape(str(meta.get('sttlog', '')))}.</p>",
    ]
    if flights:
        parts += ["<h2>Coefficients over the flights</h2>",
                  "<p>Identified a_psi (eq. 17) and a_beta (eq. 18) of each flight with the "
                  "95 % interval of its identification (no bar: the value was given).</p>",
                  f"<img alt='coefficients' src='data:image/png;base64,"
                  f"{coefficients_figure(flights)}'>",
                  "<h2>Time lost</h2>",
                  "<p>Flown time minus the optimal time of each leg, against the model "
                  "identified for that flight.</p>",
                  f"<img alt='time lost' src='data:image/png;base64,"
                  f"{time_lost_figure(flights)}'>"]
    else:
        parts.append("<p>No log was analysed: no figures.</p>")
    parts += ["<h2>Logs</h2>", table_html(rows), "</body></html>"]
    return "\n".join(parts) + "\n"
