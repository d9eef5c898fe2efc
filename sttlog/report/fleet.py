"""fleet_report.html: one self-contained page in the shared report shell.

Coefficient estimates over the flights with their 95 % intervals, each airframe's history
(its coefficients over its flights in date order, the pooled baseline, drifted flights
marked; :mod:`pipelines.fleet_airframes`), the distribution of the time lost per leg, and
the fleet table with every failure's reason (template ``fleet.html.j2``, figures from
:mod:`sttlog.report.plotting`).
"""

from __future__ import annotations

import math
import os
import statistics
from pathlib import Path
from typing import Any

from pipelines.fleet_airframes import airframes_json
from pipelines.fleet_airframes import flight_order as flight_order
from pipelines.fleet_row import FleetRow, summary_counts
from sttlog.report.page import render_page, write_page
from sttlog.report.plotting import C_DATA, C_FIT, C_GREEN, C_OUT, figure, png_base64

TEMPLATE = "fleet.html.j2"

#: Columns of the fleet table.
TABLE_HEAD = ("log", "status", "a_psi (1/s)", "95 %", "a_beta", "95 %", "V (m/s)",
              "δmax (rad)", "legs", "lost median (s)", "lost total (s)", "rigorous ok",
              "wall (s)", "reason")


def coefficients_figure(rows: list[FleetRow]) -> str:
    """PNG (base64) of a_psi and a_beta over the flights, 95 % intervals as error bars."""
    with figure(max(6.0, 0.5 * len(rows) + 3.0), 5.5) as fig:
        axes = fig.subplots(2, 1, sharex=True)
        x = list(range(len(rows)))
        for ax, name, unit, color in ((axes[0], "a_psi", "1/s", C_DATA),
                                      (axes[1], "a_beta", "rad/rad", C_OUT)):
            ys, lo, hi = [], [], []
            for r in rows:
                v = getattr(r, name)
                ys.append(math.nan if v is None else v)
                a, b = getattr(r, f"{name}_ci95_lo"), getattr(r, f"{name}_ci95_hi")
                lo.append(0.0 if a is None or v is None else v - a)
                hi.append(0.0 if b is None or v is None else b - v)
            ax.errorbar(x, ys, yerr=[lo, hi], fmt="o", capsize=4, color=color,
                        label="estimate, 95 % interval")
            finite = [y for y in ys if math.isfinite(y)]
            if finite:
                med = statistics.median(finite)
                ax.axhline(med, color="0.5", lw=0.8, ls="--", label=f"fleet median {med:.4g}")
            ax.set_ylabel(f"{name} ({unit})")
            ax.grid(True)
            ax.legend(loc="best")
        axes[1].set_xticks(x, [r.name for r in rows], rotation=45, ha="right", fontsize=8)
        axes[1].set_xlabel("flight (in order of the log's start time)")
        fig.suptitle("Identified coefficients over the flights")
    return png_base64(fig)


#: At most this many airframes are drawn (all are in the table and in fleet.json).
MAX_AIRFRAMES_DRAWN = 12

#: Columns of the airframes table.
AIRFRAMES_HEAD = ("airframe", "grouped by", "flights", "pooled a_psi (1/s)", "95 %",
                  "pooled a_beta", "95 %", "baseline flights", "drifted flights")


def airframes_figure(airframes: dict[str, Any]) -> str:
    """PNG (base64): per airframe (one row each), a_psi and a_beta over its flights in
    date order with their 95 % intervals, the pooled baseline and its interval as a band,
    drifted flights marked with a red cross."""
    names = list(airframes)[:MAX_AIRFRAMES_DRAWN]
    n_max = max(len(airframes[n]["flights"]) for n in names)
    with figure(max(9.0, 0.5 * n_max + 5.0), 3.4 * len(names) + 0.8) as fig:
        fig.set_layout_engine("constrained")
        axes = fig.subplots(len(names), 2, squeeze=False)
        for row, name in zip(axes, names, strict=True):
            hist = airframes[name]
            flights = hist["flights"]
            x = list(range(len(flights)))
            for ax, coef, unit, color in ((row[0], "a_psi", "1/s", C_DATA),
                                          (row[1], "a_beta", "rad/rad", C_OUT)):
                ys: list[float] = []
                err: list[list[float]] = [[], []]
                for f in flights:
                    c = f[coef]
                    v = math.nan if c is None else c["value"]
                    lo, hi = (None, None) if c is None else c["ci95"]
                    ys.append(v)
                    err[0].append(0.0 if lo is None else v - lo)
                    err[1].append(0.0 if hi is None else hi - v)
                ax.errorbar(x, ys, yerr=err, fmt="o", ms=4, capsize=3, color=color,
                            label="flight, 95 % interval")
                drift = [i for i, f in enumerate(flights) if f["drift"]]
                if drift:
                    ax.scatter(drift, [ys[i] for i in drift], marker="x", s=80, color=C_FIT,
                               zorder=5, label="drift")
                pool = (hist["pooled"] or {}).get(coef)
                if pool is not None:
                    ax.axhspan(*pool["ci95"], color="0.5", alpha=0.25, lw=0)
                    ax.axhline(pool["value"], color="0.4", lw=0.8, ls="--",
                               label=f"pooled baseline {pool['value']:.4g}")
                ax.set_title(f"{name}: {coef}", fontsize=10)
                ax.set_ylabel(f"{coef} ({unit})")
                ax.set_xticks(x, [f"{f['log']}\n{(f['start_utc'] or '')[:10]}"
                                  for f in flights], rotation=45, ha="right", fontsize=7)
                ax.grid(True)
                ax.legend(loc="best", fontsize=7)
        fig.suptitle("Airframe history: coefficients over the flights in date order")
    return png_base64(fig)


def airframes_table(airframes: dict[str, Any]) -> list[tuple[str, ...]]:
    """The cells of the airframes table, one tuple per airframe, as :data:`AIRFRAMES_HEAD`."""
    def value(pool: dict[str, Any], coef: str) -> tuple[str, str]:
        c = pool.get(coef)
        return ("—", "—") if c is None else (_cell(c["value"]), _ci(*c["ci95"]))

    out: list[tuple[str, ...]] = []
    for name, h in airframes.items():
        pool = h["pooled"] or {}
        drifted = [f["log"] for f in h["flights"] if f["drift"]]
        out.append((name, h["source"], str(len(h["flights"])), *value(pool, "a_psi"),
                    *value(pool, "a_beta"), _cell(pool.get("flights")),
                    ", ".join(drifted) if drifted else "none"))
    return out


def time_lost_figure(rows: list[FleetRow]) -> str:
    """PNG (base64): histogram of the time lost per leg over the fleet, and per flight."""
    with figure(11.0, 4.0) as fig:
        ax0, ax1 = fig.subplots(1, 2)
        legs = [v for r in rows for v in r.time_lost_legs_s]
        if legs:
            ax0.hist(legs, bins=max(5, min(40, len(legs) // 2)), color=C_GREEN, alpha=0.8)
        ax0.set_xlabel("time lost per leg (flown - optimal), s")
        ax0.yaxis.get_major_locator().set_params(integer=True)
        ax0.set_ylabel("legs")
        ax0.set_title(f"{len(legs)} legs over {len(rows)} flights")
        ax0.grid(True)
        with_legs = [r for r in rows if r.time_lost_legs_s]
        if with_legs:
            ax1.boxplot([list(r.time_lost_legs_s) for r in with_legs])
            ax1.set_xticks(range(1, len(with_legs) + 1), [r.name for r in with_legs],
                           rotation=45, ha="right", fontsize=8)
        ax1.set_ylabel("time lost per leg, s")
        ax1.set_title("per flight")
        ax1.grid(True)
    return png_base64(fig)


def _cell(v: Any, fmt: str = "{:.4g}") -> str:
    if v is None:
        return "—"
    if isinstance(v, float):
        return fmt.format(v)
    return str(v)


def _ci(lo: float | None, hi: float | None) -> str:
    return "—" if lo is None or hi is None else f"[{lo:.4g}, {hi:.4g}]"


def table_rows(rows: tuple[FleetRow, ...] | list[FleetRow]) -> list[tuple[str, ...]]:
    """The cells (plain text) of the fleet table, one tuple per log, as :data:`TABLE_HEAD`."""
    return [
        (r.name, r.status + (" (up to date)" if r.skipped else ""), _cell(r.a_psi),
         _ci(r.a_psi_ci95_lo, r.a_psi_ci95_hi), _cell(r.a_beta),
         _ci(r.a_beta_ci95_lo, r.a_beta_ci95_hi), _cell(r.airspeed), _cell(r.delta_max),
         _cell(r.n_legs), _cell(r.time_lost_median_s, "{:.2f}"),
         _cell(r.time_lost_total_s, "{:.2f}"), _cell(r.rigorous_converged),
         _cell(r.wall_time_s, "{:.1f}"), _cell(r.reason))
        for r in rows
    ]


def _source(rows: tuple[FleetRow, ...] | list[FleetRow]) -> str:
    folders = sorted({str(Path(r.path).parent) for r in rows})
    where = folders[0] if len(folders) == 1 else f"{len(folders)} folders"
    return f"{len(rows)} logs in {where}" if rows else "no logs"


def _context(rows: tuple[FleetRow, ...] | list[FleetRow], meta: dict[str, Any]
             ) -> dict[str, Any]:
    flights = flight_order(rows)
    figures = []
    if flights:
        figures = [
            {"b64": coefficients_figure(flights), "alt": "coefficients", "wide": True,
             "caption": "a_psi and a_beta of each flight (flights in the order of the "
                        "log's start time); dashed: the fleet median."},
            {"b64": time_lost_figure(flights), "alt": "time lost", "wide": True,
             "caption": "Time lost per leg over the fleet (left) and per flight (right)."},
        ]
    airframes = airframes_json(rows, (meta.get("settings") or {}).get("airframe"))
    return {
        "airframes": {
            "figure": airframes_figure(airframes) if airframes else None,
            "head": AIRFRAMES_HEAD, "rows": airframes_table(airframes),
            "alpha": f"{100 * airframes[next(iter(airframes))]['alpha']:g} %"
            if airframes else "",
        },
        "title": "Fleet analysis",
        "subtitle": f"Output folder: {meta.get('out', '')}" if meta.get("out") else "",
        "source": _source(rows),
        "counts": summary_counts(rows),
        "created": str(meta.get("created_utc", "")),
        "run_version": str(meta.get("sttlog", "")),
        "figures": figures,
        "head": TABLE_HEAD,
        "rows": table_rows(rows),
        "row_classes": ["ok" if r.ok else "failed" for r in rows],
    }


def render_fleet_report(rows: tuple[FleetRow, ...] | list[FleetRow], meta: dict[str, Any]
                        ) -> str:
    """The whole fleet_report.html.

    Parameters
    ----------
    rows : sequence of FleetRow
        Every log of the run, failed ones included.
    meta : dict
        Run settings shown at the top (``created_utc``, ``sttlog``, ``out``, ...).
    """
    return render_page(TEMPLATE, _context(rows, meta))


def write_fleet_page(rows: tuple[FleetRow, ...] | list[FleetRow], meta: dict[str, Any],
                     path: str | os.PathLike[str]) -> Path:
    """Write :func:`render_fleet_report` to ``path`` atomically; return the path."""
    return write_page(path, TEMPLATE, _context(rows, meta))
