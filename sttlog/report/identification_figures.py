"""Figures of the identification report, each returned as a base64 PNG.

Every function takes the arrays it plots and returns the PNG as base64 text (made with
:mod:`sttlog.report.plotting`), so the report embeds it and needs no files or network.
Units on every axis; time in s from the first sample.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from sttlog.identify.fit import LinearFit
from sttlog.report.plotting import (
    C_DATA,
    C_FIT,
    C_GREEN,
    C_OTHER,
    C_OUT,
    WIDTH_IN,
    figure,
    png_base64,
    thin,
)

FloatArray = NDArray[np.float64]


def scatter_fit(
    fit: LinearFit,
    x_all: FloatArray,
    y_all: FloatArray,
    *,
    value: float,
    trim: float,
    ci95: tuple[float, float],
    ylabel: str,
    name: str,
    unit: str,
    y_scale: float = 1.0,
) -> str:
    """Scatter of y against the lag-corrected deflection with the fit and its 95% band.

    ``x_all, y_all`` (all valid samples, grey), ``fit.x, fit.y`` (quasi-steady samples,
    blue, outliers orange); the line is ``value * x + trim`` (attenuation-corrected), the
    band is the HAC 95% band of the line; ``y_scale`` converts y for display (e.g. to deg).
    """
    with figure(WIDTH_IN / 2, 4.2) as fig:
        ax = fig.subplots()
        k = np.isfinite(x_all) & np.isfinite(y_all)
        xa, ya = x_all[k], y_all[k]
        sa = thin(xa.size)
        ax.scatter(xa[sa], ya[sa] * y_scale, s=3, c=C_OTHER, label="not quasi-steady",
                   rasterized=True)
        inl = ~fit.outliers
        xi, yi = fit.x[inl], fit.y[inl]
        si = thin(xi.size)
        shown = "" if si.step == 1 else f", every {si.step}th shown"
        ax.scatter(xi[si], yi[si] * y_scale, s=3, c=C_DATA, alpha=0.5,
                   label=f"quasi-steady (n = {fit.n}{shown})", rasterized=True)
        if fit.outliers.any():
            ax.scatter(fit.x[~inl], fit.y[~inl] * y_scale, s=10, c=C_OUT, marker="x",
                       label=f"robust-fit outliers ({int(fit.outliers.sum())})")
        xq = np.linspace(float(np.min(fit.x)), float(np.max(fit.x)), 200)
        lo, hi = fit.band(xq)
        shift = value * xq + trim - (fit.slope * xq + fit.intercept)
        ax.fill_between(xq, (lo + shift) * y_scale, (hi + shift) * y_scale, color=C_FIT,
                        alpha=0.35, lw=0, label="95% band (HAC)")
        ax.plot(xq, (value * xq + trim) * y_scale, color=C_FIT, lw=1.8,
                label=f"{name} = {value:.4g} [{ci95[0]:.4g}, {ci95[1]:.4g}] {unit}")
        ax.set_xlabel("lag-corrected delta_r (rad)")
        ax.set_ylabel(ylabel)
        ax.grid(True)
        ax.legend(loc="best", markerscale=2)
    return png_base64(fig)


def residuals_over_time(
    series: list[tuple[str, FloatArray, FloatArray, str]],
) -> str:
    """Residuals of each fit over time: ``(label, t s, residual, unit)`` per subplot."""
    with figure(WIDTH_IN, 2.4 * len(series)) as fig:
        axes = fig.subplots(len(series), 1, sharex=True, squeeze=False)
        for ax, (label, t, res, unit) in zip(axes[:, 0], series, strict=True):
            k = thin(t.size)
            ax.plot(t[k], res[k], ".", ms=2, color=C_DATA, rasterized=True)
            ax.axhline(0.0, color="k", lw=0.8)
            sd = float(np.std(res)) if res.size else 0.0
            for s in (-3 * sd, 3 * sd):
                ax.axhline(s, color=C_FIT, lw=0.8, ls="--")
            ax.set_ylabel(f"{label} ({unit})")
            ax.grid(True)
        axes[0, 0].set_title("residuals of the quasi-steady fits (dashed: +-3 std)",
                             fontsize=10)
        axes[-1, 0].set_xlabel("t (s)")
    return png_base64(fig)


def measured_vs_predicted(
    t: FloatArray,
    measured: FloatArray,
    predicted: FloatArray,
    selected: NDArray[np.bool_],
    delta_r: FloatArray,
    delta_eff: FloatArray,
) -> str:
    """psi_dot measured vs a_psi delta_eff + trim over time (deg/s), and delta_r below."""
    d = 180.0 / math.pi
    k = thin(t.size)
    t, measured, predicted = t[k], measured[k], predicted[k]
    selected, delta_r, delta_eff = selected[k], delta_r[k], delta_eff[k]
    with figure(WIDTH_IN, 5.0) as fig:
        ax, axd = fig.subplots(2, 1, sharex=True, height_ratios=[3, 2])
        ax.plot(t, measured * d, color=C_DATA, lw=0.8, label="measured psi_dot")
        ax.plot(t, predicted * d, color=C_FIT, lw=0.8,
                label="predicted a_psi delta_eff + trim")
        ax.set_ylabel("psi_dot (deg/s)")
        ax.legend(loc="upper right")
        ax.grid(True)
        axd.plot(t, delta_r * d, color=C_OTHER, lw=0.8, label="delta_r logged")
        axd.plot(t, delta_eff * d, color="k", lw=0.8, label="delta_r lag-corrected")
        ys = np.where(selected, delta_eff * d, np.nan)
        axd.plot(t, ys, ".", ms=1.5, color=C_DATA, label="quasi-steady samples",
                 rasterized=True)
        axd.set_ylabel("delta_r (deg)")
        axd.set_xlabel("t (s)")
        axd.legend(loc="upper right", markerscale=4)
        axd.grid(True)
    return png_base64(fig)


def wind_and_airspeed(t: FloatArray, wx: FloatArray, wy: FloatArray, airspeed: FloatArray) -> str:
    """Wind components and speed (m/s) with the airspeed (m/s) over time."""
    k = thin(t.size)
    t, wx, wy, airspeed = t[k], wx[k], wy[k], airspeed[k]
    with figure(WIDTH_IN, 3.2) as fig:
        ax = fig.subplots()
        ax.plot(t, airspeed, color="k", lw=0.8, label="airspeed")
        if np.isfinite(wx).any():
            ax.plot(t, np.hypot(wx, wy), color=C_FIT, lw=0.8, label="|wind|")
            ax.plot(t, wx, color=C_DATA, lw=0.6, alpha=0.7, label="wind north w_x")
            ax.plot(t, wy, color=C_GREEN, lw=0.6, alpha=0.7, label="wind east w_y")
        else:
            ax.text(0.5, 0.5, "no wind in the log", transform=ax.transAxes, ha="center",
                    color=C_FIT, fontsize=12)
        ax.set_xlabel("t (s)")
        ax.set_ylabel("m/s")
        ax.grid(True)
        vals = np.r_[airspeed, np.hypot(wx, wy)]
        vals = vals[np.isfinite(vals)]
        if vals.size:
            ax.set_ylim(top=1.3 * max(float(vals.max()), 1.0))  # room for the legend
        ax.legend(loc="upper center", ncol=4)
    return png_base64(fig)


def lag_scan(grid: FloatArray, curves: dict[str, FloatArray], lag_s: float, model: str) -> str:
    """Noise-corrected R^2 of psi_dot against each lag model and lag (s)."""
    with figure(WIDTH_IN / 2, 3.2) as fig:
        ax = fig.subplots()
        for name, vals in curves.items():
            ax.plot(grid, vals, lw=1.2, label=name)
        ax.axvline(lag_s, color=C_FIT, ls="--", lw=1, label=f"chosen: {model}, {lag_s:.3f} s")
        ax.set_xlabel("lag (s)")
        ax.set_ylabel("R^2 of psi_dot fit")
        ax.grid(True)
        ax.legend()
    return png_base64(fig)


def signals_overview(t: FloatArray, delta_r: FloatArray, psi_dot: FloatArray) -> str:
    """delta_r (deg) and psi_dot (deg/s) over time: the failure report's main figure."""
    d = 180.0 / math.pi
    k = thin(t.size)
    t, delta_r, psi_dot = t[k], delta_r[k], psi_dot[k]
    with figure(WIDTH_IN, 4.5) as fig:
        a1, a2 = fig.subplots(2, 1, sharex=True)
        a1.plot(t, delta_r * d, color="k", lw=0.8)
        a1.set_ylabel("delta_r (deg)")
        a1.grid(True)
        a2.plot(t, psi_dot * d, color=C_DATA, lw=0.8)
        a2.set_ylabel("psi_dot (deg/s)")
        a2.set_xlabel("t (s)")
        a2.grid(True)
    return png_base64(fig)


def wind_history(t: FloatArray, wx: FloatArray, wy: FloatArray,
                 windows: list[tuple[float, float, float, float, float, float]]) -> str:
    """The wind over time: the flight's own estimate per window with its 95% interval
    (bars), and the logged wind where the log has one (lines), north and east, m/s.

    ``windows``: (t_start, t_end, north, east, half95_north, half95_east) per window.
    """
    k = thin(t.size)
    t, wx, wy = t[k], wx[k], wy[k]
    with figure(WIDTH_IN, 3.4) as fig:
        axes = fig.subplots(1, 2, sharex=True)
        for ax, logged, col, name in ((axes[0], wx, 2, "north w_x"),
                                      (axes[1], wy, 3, "east w_y")):
            if np.isfinite(logged).any():
                ax.plot(t, logged, color=C_OTHER, lw=0.6, label="logged (autopilot)")
            for i, w in enumerate(windows):
                a, b, val, half = w[0], w[1], w[col], w[col + 2]
                mid = 0.5 * (a + b)
                ax.hlines(val, a, b, color=C_FIT, lw=1.6,
                          label="flight's own (per window)" if i == 0 else None)
                if math.isfinite(half):
                    ax.errorbar([mid], [val], yerr=[half], color=C_FIT, capsize=2, lw=0.8)
            ax.set_title(f"wind {name} (m/s)")
            ax.set_xlabel("t (s)")
            ax.grid(True)
            ax.legend(loc="best", fontsize=7)
    return png_base64(fig)
