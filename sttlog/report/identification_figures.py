"""Figures of the identification report, each returned as inline SVG text.

Every function takes the arrays it plots and returns the figure as an ``<svg>`` element
(drawn by :mod:`sttlog.report.svg`: lines decimated to the pixel columns, point clouds
painted into a bitmap), so the report embeds it and needs no files or network. Units on
every axis; time in s from the first sample.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from sttlog.identify.fit import LinearFit
from sttlog.identify.result import FitSamples
from sttlog.report.plotting import C_DATA, C_FIT, C_GREEN, C_OTHER, C_OUT
from sttlog.report.svg import Figure

FloatArray = NDArray[np.float64]

#: Width of a full-width figure, px (a half-width one is half of it).
WIDTH_PX = 1000


def scatter_fit(
    fit: LinearFit,
    samples: FitSamples,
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

    ``x_all, y_all`` (all valid samples, grey), ``samples.x, samples.y`` (the fit's
    quasi-steady samples, blue, outliers orange); the line is ``value * x + trim``
    (attenuation-corrected), the band is the HAC 95% band of the line; ``y_scale``
    converts y for display (e.g. to deg).
    Every sample is painted (no thinning).
    """
    fig = Figure(WIDTH_PX / 2, 420)
    (ax,) = fig.grid(1, 1)
    k = np.isfinite(x_all) & np.isfinite(y_all)
    ax.dots(x_all[k], y_all[k] * y_scale, C_OTHER, label="not quasi-steady")
    inl = ~fit.outliers
    sx, sy = samples.x, samples.y
    ax.dots(sx[inl], sy[inl] * y_scale, C_DATA, alpha=0.5,
            label=f"quasi-steady (n = {fit.n})")
    if fit.outliers.any():
        ax.markers(sx[~inl], sy[~inl] * y_scale, C_OUT, r=3.0, marker="x",
                   label=f"robust-fit outliers ({int(fit.outliers.sum())})")
    xq = np.linspace(float(np.min(sx)), float(np.max(sx)), 200)
    lo, hi = fit.band(xq)
    shift = value * xq + trim - (fit.slope * xq + fit.intercept)
    ax.band(xq, (lo + shift) * y_scale, (hi + shift) * y_scale, C_FIT, alpha=0.35,
            label="95% band (HAC)")
    ax.line(xq, (value * xq + trim) * y_scale, C_FIT, lw=1.8,
            label=f"{name} = {value:.4g} [{ci95[0]:.4g}, {ci95[1]:.4g}] {unit}")
    ax.labels("lag-corrected delta_r (rad)", ylabel)
    ax.legend("upper left" if value >= 0 else "upper right", size=9.5)  # off the cloud
    return fig.svg()


def residuals_over_time(
    series: list[tuple[str, FloatArray, FloatArray, str]],
) -> str:
    """Residuals of each fit over time: ``(label, t s, residual, unit)`` per subplot."""
    fig = Figure(WIDTH_PX, 240 * len(series))
    axes = fig.grid(len(series), 1, sharex=True)
    for ax, (label, t, res, unit) in zip(axes, series, strict=True):
        ax.dots(t, res, C_DATA)
        ax.axhline(0.0, "#000", lw=0.8)
        sd = float(np.std(res)) if res.size else 0.0
        for s in (-3 * sd, 3 * sd):
            ax.axhline(s, C_FIT, lw=0.8, dash="5 3")
        ax.labels("t (s)", f"{label} ({unit})")
    axes[0].title = "residuals of the quasi-steady fits (dashed: +-3 std)"
    return fig.svg()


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
    fig = Figure(WIDTH_PX, 500)
    ax, axd = fig.grid(2, 1, sharex=True, height_ratios=[3, 2])
    ax.line(t, measured * d, C_DATA, lw=0.8, label="measured psi_dot")
    ax.line(t, predicted * d, C_FIT, lw=0.8, label="predicted a_psi delta_eff + trim")
    ax.labels("", "psi_dot (deg/s)")
    ax.legend("upper right")
    axd.line(t, delta_r * d, C_OTHER, lw=0.8, label="delta_r logged")
    axd.line(t, delta_eff * d, "#000000", lw=0.8, label="delta_r lag-corrected")
    axd.dots(t[selected], delta_eff[selected] * d, C_DATA, size=1, label="quasi-steady samples")
    axd.labels("t (s)", "delta_r (deg)")
    axd.legend("upper right")
    return fig.svg()


def wind_and_airspeed(t: FloatArray, wx: FloatArray, wy: FloatArray, airspeed: FloatArray) -> str:
    """Wind components and speed (m/s) with the airspeed (m/s) over time."""
    fig = Figure(WIDTH_PX, 320)
    (ax,) = fig.grid(1, 1)
    ax.line(t, airspeed, "#000000", lw=0.8, label="airspeed")
    if np.isfinite(wx).any():
        ax.line(t, np.hypot(wx, wy), C_FIT, lw=0.8, label="|wind|")
        ax.line(t, wx, C_DATA, lw=0.6, alpha=0.7, label="wind north w_x")
        ax.line(t, wy, C_GREEN, lw=0.6, alpha=0.7, label="wind east w_y")
    else:
        ax.note("no wind in the log", C_FIT)
    ax.labels("t (s)", "m/s")
    vals = np.r_[airspeed, np.hypot(wx, wy)]
    vals = vals[np.isfinite(vals)]
    if vals.size:
        ax.ylim[1] = 1.3 * max(float(vals.max()), 1.0)  # room for the legend
    ax.legend("upper center", ncol=4)
    return fig.svg()


def lag_scan(grid: FloatArray, curves: dict[str, FloatArray], lag_s: float, model: str) -> str:
    """Noise-corrected R^2 of psi_dot against each lag model and lag (s)."""
    fig = Figure(WIDTH_PX / 2, 320)
    (ax,) = fig.grid(1, 1)
    colors = (C_DATA, C_OUT, C_GREEN, "#9467bd", "#8c564b")
    for (name, vals), color in zip(curves.items(), colors, strict=False):
        ax.line(grid, vals, color, lw=1.2, label=name)
    ax.axvline(lag_s, C_FIT, lw=1.0, dash="5 3", label=f"chosen: {model}, {lag_s:.3f} s")
    ax.labels("lag (s)", "R^2 of psi_dot fit")
    ax.legend("lower right")
    return fig.svg()


def signals_overview(t: FloatArray, delta_r: FloatArray, psi_dot: FloatArray) -> str:
    """delta_r (deg) and psi_dot (deg/s) over time: the failure report's main figure."""
    d = 180.0 / math.pi
    fig = Figure(WIDTH_PX, 450)
    a1, a2 = fig.grid(2, 1, sharex=True)
    a1.line(t, delta_r * d, "#000000", lw=0.8)
    a1.labels("", "delta_r (deg)")
    a2.line(t, psi_dot * d, C_DATA, lw=0.8)
    a2.labels("t (s)", "psi_dot (deg/s)")
    return fig.svg()


def wind_history(t: FloatArray, wx: FloatArray, wy: FloatArray,
                 windows: list[tuple[float, float, float, float, float, float]]) -> str:
    """The wind over time: the flight's own estimate per window with its 95% interval
    (bars), and the logged wind where the log has one (lines), north and east, m/s.

    ``windows``: (t_start, t_end, north, east, half95_north, half95_east) per window.
    """
    w = np.array(windows, dtype=float).reshape(-1, 6)
    fig = Figure(WIDTH_PX, 340)
    axes = fig.grid(1, 2)
    for ax, logged, col, name in ((axes[0], wx, 2, "north w_x"), (axes[1], wy, 3, "east w_y")):
        if np.isfinite(logged).any():
            ax.line(t, logged, C_OTHER, lw=0.6, label="logged (autopilot)")
        val, half = w[:, col], w[:, col + 2]
        ax.hlines(val, w[:, 0], w[:, 1], C_FIT, lw=1.6, label="flight's own (per window)")
        ok = np.isfinite(half)
        ax.errorbars(0.5 * (w[ok, 0] + w[ok, 1]), val[ok] - half[ok], val[ok] + half[ok], C_FIT,
                     lw=0.8, cap=2.0)
        ax.labels("t (s)", "", f"wind {name} (m/s)")
        ax.legend("upper right", size=9.0)
    return fig.svg()
