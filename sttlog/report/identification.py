"""The identification report: reusable HTML sections and one self-contained report.html.

``report_sections`` returns the pieces (HTML fragments with their figures inlined as
SVG, plus the stylesheet) so that a larger report (``sttlog analyze``) can embed
them; ``render_report`` / ``write_report`` make the stand-alone page (the shared shell of
:mod:`sttlog.report.page`, template ``identification.html.j2``). When the data are not
identifiable, ``failure_sections`` / ``write_failure_report`` say why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sttlog.distributions import Z95
from sttlog.errors import SttlogError
from sttlog.flightlog import FlightLog
from sttlog.identify.core import identify, log_regressors
from sttlog.identify.result import Identification
from sttlog.identify.windstats import WindEstimate
from sttlog.report import identification_figures as figures
from sttlog.report.page import Section, macros, render_page, report_css, write_page

REPORT_NAME = "report.html"
TEMPLATE = "identification.html.j2"

__all__ = [
    "REPORT_NAME",
    "ReportSections",
    "Section",
    "failure_sections",
    "log_source",
    "render_report",
    "report_sections",
    "write_failure_report",
    "write_report",
]


@dataclass(frozen=True)
class ReportSections:
    """What a report is made of.

    Attributes
    ----------
    title : str, page title.
    sections : tuple of Section, in display order (summary, warnings, coefficients, figures,
        sign-off); fragments are self-contained (images are data: URIs).
    figures : dict name -> the figure as inline SVG text, the same figures, for reuse
        elsewhere.
    css : str, the stylesheet the fragments expect (classes kv, coef, warn, figrow, ...).
    """

    title: str
    sections: tuple[Section, ...]
    figures: dict[str, str]
    css: str


def _f(v: float | None, fmt: str = ".4g", unit: str = "") -> str:
    if v is None or not math.isfinite(v):
        return "n/a"
    return f"{v:{fmt}}{(' ' + unit) if unit else ''}"


def _deg(v: float | None) -> str:
    if v is None or not math.isfinite(v):
        return "n/a"
    return f"{v:.4g} rad ({math.degrees(v):.2f} deg)"


def _summary_rows(log: FlightLog) -> list[tuple[str, str]]:
    tab = log.table
    t = tab["t"].to_numpy(dtype=float)
    n = len(tab)
    rows: list[tuple[str, str]] = [
        ("source", log.read.source),
        ("samples", f"{n}"),
        ("duration", _f(log.duration, ".1f", "s")),
    ]
    if log.read.window is not None:  # a part of the log (--start/--end)
        rows.append(("window", log.read.window.describe()))
    if n > 1:
        dt = float(np.median(np.diff(t)))
        rows.append(("sample rate", _f(1.0 / dt if dt > 0 else math.nan, ".1f", "Hz")))
    for col, label in (
        ("delta_r", "delta_r logged"),
        ("r", "yaw rate r logged"),
        ("wx", "wind logged"),
        ("airspeed", "airspeed logged"),
        ("vx", "ground velocity logged"),
    ):
        frac = float(np.isfinite(tab[col].to_numpy(dtype=float)).mean()) if n else 0.0
        rows.append((label, f"{100 * frac:.1f}% of samples"))
    d = tab["delta_r"].to_numpy(dtype=float)
    if np.isfinite(d).any():
        rows.append(
            ("delta_r range", f"{_deg(float(np.nanmin(d)))} .. {_deg(float(np.nanmax(d)))}")
        )
    for info in log.read.roles:
        text = f"{info.topic} ({info.type}"
        text += f", {info.rate_hz:.1f} Hz)" if info.rate_hz is not None else ")"
        rows.append((f"role {info.role}", text))
    for d in log.read.derived:
        rows.append(("derived by the reader", d.value))
    return rows


def _coef_row(name: str, unit: str, c: Any, trim_unit: str) -> list[str]:
    return [
        f"{name} ({unit})",
        _f(c.value),
        f"[{_f(c.ci95[0])}, {_f(c.ci95[1])}]",
        _f(c.stderr, ".2g"),
        f"{_f(c.trim, '.3g')} {trim_unit}",
        _f(c.r2, ".4f"),
        f"{_f(c.rmse, '.3g')} {trim_unit}",
        str(c.n),
        str(c.maxlags),
        _f(c.robust_value),
        str(c.n_outliers),
    ]


def report_sections(ident: Identification, log: FlightLog) -> ReportSections:
    """Build the identification report's sections and figures.

    Parameters
    ----------
    ident : Identification, from :func:`sttlog.identify.identify` on ``log`` (its ``data``
        holds the arrays; if absent they are recomputed from ``log``).
    log : FlightLog, the log that was identified.
    """
    if ident.data is None:
        ident = identify(
            log,
            delta_max=ident.delta_max,
            lag_s=ident.lag_s,
            lag_model=ident.lag_model,
            quasi_steady_rate=ident.selection.threshold,
        )
    data = ident.data
    assert data is not None
    reg = data.regressors
    m = macros()
    sel = ident.selection

    summary = [
        *_summary_rows(log),
        ("yaw rate used", reg.psi_dot_source),
        ("quasi-steady threshold",
         f"|d delta_eff/dt| <= {sel.threshold:.3g} rad/s ({sel.threshold_source})"),
        ("samples used", f"{sel.n_selected} quasi-steady of {sel.n_valid} valid "
                         f"({100 * sel.n_selected / max(sel.n_valid, 1):.0f}%)"),
        ("deflection noise (estimated)", _deg(ident.deflection_noise)),
    ]
    rows = [_coef_row("a_psi", "1/s", ident.a_psi, "rad/s")]
    if ident.a_beta is not None:
        rows.append(_coef_row("a_beta", "rad/rad", ident.a_beta, "rad"))
    derived = [
        ("V (median airspeed)", _f(ident.airspeed, ".3f", "m/s")),
        ("delta_max", f"{_deg(ident.delta_max)} — {ident.delta_max_source}"),
        ("rho = V / (|a_psi| delta_max)", _f(ident.rho, ".1f", "m")),
        ("beta_hat = -a_beta delta_max", _deg(ident.beta_hat) if ident.a_beta else
         "n/a (no a_beta)"),
        ("actuator lag applied", f"{ident.lag_s:.4f} s ({ident.lag_model} model)"),
        ("errors-in-variables correction", f"slopes divided by {ident.a_psi.attenuation:.5f}"),
    ]

    figs: dict[str, str] = {}
    cap: dict[str, str] = {}
    psi_samples = data.psi_samples()
    figs["psi_dot_scatter"] = figures.scatter_fit(
        data.psi_fit, psi_samples, data.delta_eff, reg.psi_dot, value=ident.a_psi.value,
        trim=ident.a_psi.trim, ci95=ident.a_psi.ci95, ylabel="psi_dot (rad/s)",
        name="a_psi", unit="1/s",
    )
    cap["psi_dot_scatter"] = (
        "Yaw rate against lag-corrected deflection (eq. 17): least-squares line and its "
        "95% band (HAC; narrower than the line when the data are good)."
    )
    res_series = [("psi_dot", reg.t[psi_samples.rows], psi_samples.residuals, "rad/s")]
    del psi_samples  # one fit's samples at a time (derived, FitData.psi_samples)
    beta = data.beta if data.beta is not None else reg.beta
    beta_samples = data.beta_samples()
    if (ident.a_beta is not None and data.beta_fit is not None and beta is not None
            and beta_samples is not None):
        figs["beta_scatter"] = figures.scatter_fit(
            data.beta_fit, beta_samples, data.delta_eff, beta, value=ident.a_beta.value,
            trim=ident.a_beta.trim, ci95=ident.a_beta.ci95, ylabel="beta (rad)",
            name="a_beta", unit="",
        )
        cap["beta_scatter"] = (f"Sideslip (formed with {data.beta_source}) against "
                               "lag-corrected deflection (eq. 18), fit and band.")
    if data.beta_fit is not None and beta_samples is not None:
        res_series.append(("beta", reg.t[beta_samples.rows], beta_samples.residuals, "rad"))
    del beta_samples
    figs["residuals"] = figures.residuals_over_time(res_series)
    del res_series
    cap["residuals"] = "Residuals over time: structure or drift means the model misses something."
    predicted = ident.a_psi.value * data.delta_eff + ident.a_psi.trim
    figs["psi_dot_time"] = figures.measured_vs_predicted(
        reg.t, reg.psi_dot, predicted, data.selected, reg.delta_r, data.delta_eff
    )
    cap["psi_dot_time"] = "Measured and predicted yaw rate; deflection with the fitted samples."
    figs["wind_airspeed"] = figures.wind_and_airspeed(reg.t, reg.wx, reg.wy, reg.airspeed)
    cap["wind_airspeed"] = "Wind and airspeed over time (m/s)."
    fw = ident.flight_wind
    if fw is not None:
        hist = [(w.t_start, w.t_end, w.north, w.east, Z95 * w.std[0], Z95 * w.std[1])
                for w in fw.windows]
        figs["wind_history"] = figures.wind_history(reg.t, reg.wx, reg.wy, hist)
        cap["wind_history"] = (
            f"Wind history: the flight's own wind per {fw.window_s:g} s window with its 95% "
            "interval (red), and the logged wind (grey) where the log has one.")
    if data.lag.curves:
        figs["lag_scan"] = figures.lag_scan(
            data.lag.grid_s, data.lag.curves, ident.lag_s, ident.lag_model
        )
        cap["lag_scan"] = "Fit quality against actuator lag; the maximum is the applied lag."

    wide = {"psi_dot_time", "residuals", "wind_airspeed", "wind_history"}

    def items(*names: str) -> list[dict[str, Any]]:
        return [
            {"svg": figs[k], "caption": cap[k], "alt": k, "wide": k in wide}
            for k in names
            if k in figs
        ]

    sections = (
        Section("summary", "Data summary", m.summary(summary)),
        Section("warnings", f"Warnings ({len(ident.warnings)})", m.warnings(list(ident.warnings))),
        Section("coefficients", "Coefficients", m.coefficients(rows, derived)),
        Section("fits", "Fits", m.figures(items("psi_dot_scatter", "beta_scatter"))),
        Section("time", "Over time", m.figures(items("psi_dot_time", "residuals"))),
        Section("wind", "Wind: the flight's own estimate and the logged one",
                wind_html(ident, m) + str(m.figures(items("wind_history")))),
        Section("conditions", "Wind, airspeed and actuator lag",
                m.figures(items("wind_airspeed", "lag_scan"))),
        Section("signoff", "Sign-off", m.signoff()),
    )
    return ReportSections(
        title="Skid-to-turn coefficient identification",
        sections=tuple(Section(s.id, s.title, str(s.html)) for s in sections),
        figures=figs,
        css=report_css(),
    )


def _ci(est: WindEstimate | None, comp: int) -> str:
    if est is None or not math.isfinite(est.value[comp]):
        return "n/a"
    lo, hi = est.ci95[comp]
    return f"{est.value[comp]:.3f} [{lo:.3f}, {hi:.3f}]"


def wind_rows(ident: Identification) -> list[list[str]]:
    """Rows of the side-by-side wind table: quantity, flight's own, logged."""
    fw, lw = ident.flight_wind, ident.logged_wind
    fwind = fw.wind if fw is not None else None
    rows = [["wind north (m/s), 95% interval", _ci(fwind, 0), _ci(lw, 0)],
            ["wind east (m/s), 95% interval", _ci(fwind, 1), _ci(lw, 1)]]
    logged_ab = ident.a_beta if lw is not None else None
    rows.append(["a_beta (rad/rad), 95% interval",
                 f"{fw.a_beta.value:.4g} [{fw.a_beta.ci95[0]:.4g}, {fw.a_beta.ci95[1]:.4g}]"
                 if fw is not None else "n/a",
                 f"{logged_ab.value:.4g} [{logged_ab.ci95[0]:.4g}, {logged_ab.ci95[1]:.4g}]"
                 if logged_ab is not None else "n/a"])
    if fw is not None:
        v = (f"{fw.airspeed:.3f} [{fw.airspeed_ci95[0]:.3f}, {fw.airspeed_ci95[1]:.3f}] "
             "(fitted)" if fw.airspeed_ci95 is not None else f"{fw.airspeed:.3f} (logged)")
    else:
        v = "n/a"
    rows.append(["airspeed V (m/s)", v, "" if lw is None else "(from the airspeed topic or "
                 "|ground velocity - wind|)"])
    return rows


def wind_html(ident: Identification, m: Any) -> str:
    """The wind section's table and sentences (flight's own and logged, side by side)."""
    fw = ident.flight_wind
    parts = [str(m.table(["", "flight's own (fitted)", "logged (autopilot)"],
                         wind_rows(ident), "coef"))]
    kv: list[tuple[str, str]] = [("wind source of the legs", {
        "flight": "the flight's own (no wind topic)",
        "logged": "logged (the flight's own could not be fitted)",
        "both": "logged; the flight's own is shown beside it"}.get(ident.wind_source or "",
                                                                 "none"))]
    if fw is not None:
        c = fw.constancy
        kv.append(("one constant wind?", (
            f"{'yes' if c.constant else 'no'}: chi2 = {c.chi2:.1f} on {c.dof} dof over "
            f"{len(c.segments)} windows of {fw.window_s:g} s, p = {c.p_value:.2g} (level "
            f"{c.alpha}); model: {fw.model}")))
        kv.append(("intervals", "HAC (Newey-West, Bartlett) sandwich of the joint "
                                f"least-squares fit, bandwidth {fw.maxlags} samples; "
                                f"n = {fw.n}, RMS residual {fw.rmse:.3f} m/s"))
    if ident.wind_comparison is not None:
        d = ident.wind_comparison
        kv.append(("flight minus logged", (
            f"({d.difference[0]:+.3f}, {d.difference[1]:+.3f}) m/s north/east, chi2 = "
            f"{d.chi2:.2f} (2 dof), p = {d.p_value:.2g}: "
            f"{'they agree' if d.agree else 'they differ'} within their intervals")))
    if ident.airspeed_bands is not None:
        b = ident.airspeed_bands
        kv.append(("airspeed bands", b.verdict))
        for band in b.bands:
            ab = ("" if band.a_beta is None else
                  f", a_beta {band.a_beta[0]:.4g} [{band.a_beta[1]:.4g}, {band.a_beta[2]:.4g}]")
            kv.append((f"  V {band.v_lo:.1f}-{band.v_hi:.1f} m/s (n = {band.n})",
                       f"a_psi {band.a_psi[0]:.4g} [{band.a_psi[1]:.4g}, {band.a_psi[2]:.4g}] "
                       f"1/s{ab}"))
    parts.append(str(m.summary(kv)))
    return "\n".join(parts)


def failure_sections(log: FlightLog, reason: str) -> ReportSections:
    """Sections of the report for a log that could not be identified, saying why."""
    m = macros()
    figs: dict[str, str] = {}
    try:
        reg = log_regressors(log)
        figs["signals"] = figures.signals_overview(reg.t, reg.delta_r, reg.psi_dot)
        figs["wind_airspeed"] = figures.wind_and_airspeed(reg.t, reg.wx, reg.wy, reg.airspeed)
    except (SttlogError, ValueError):
        pass  # too little data even to plot: the summary and the reason still stand
    caps = {"signals": "Deflection and yaw rate over time.",
            "wind_airspeed": "Wind and airspeed over time (m/s)."}
    items = [{"svg": v, "caption": caps[k], "alt": k, "wide": True} for k, v in figs.items()]
    sections = (
        Section("reason", "Not identifiable", str(m.failure(reason))),
        Section("summary", "Data summary", str(m.summary(_summary_rows(log)))),
        Section("signals", "Signals", str(m.figures(items))),
    )
    return ReportSections(
        title="Skid-to-turn coefficient identification: not identifiable",
        sections=sections,
        figures=figs,
        css=report_css(),
    )


def log_source(log: FlightLog) -> str:
    """The log a report is about, as the page shows it (its path when read from a file)."""
    return log.read.source


def _context(parts: ReportSections, log: FlightLog) -> dict[str, Any]:
    return {
        "title": parts.title,
        "subtitle": f"Log: {log_source(log)} — model psi_dot = a_psi delta_r, "
                    "beta = a_beta delta_r (eqs. 17-18)",
        "source": log_source(log),
        "sections": parts.sections,
    }


def render_report(ident: Identification, log: FlightLog) -> str:
    """The stand-alone report.html text for an identification."""
    return render_page(TEMPLATE, _context(report_sections(ident, log), log))


def write_report(ident: Identification, log: FlightLog, out_dir: str | Path) -> Path:
    """Write ``out_dir/report.html`` atomically (temp file + os.replace); return its path."""
    return write_page(Path(out_dir) / REPORT_NAME, TEMPLATE,
                      _context(report_sections(ident, log), log))


def write_failure_report(log: FlightLog, reason: str, out_dir: str | Path) -> Path:
    """Write ``out_dir/report.html`` explaining why the log is not identifiable."""
    return write_page(Path(out_dir) / REPORT_NAME, TEMPLATE,
                      _context(failure_sections(log, reason), log))
