"""Actuator-lag estimate: the lag of delta_r that best explains the yaw rate (eq. 17).

Two lag models are scanned, each with one parameter L (s):

* ``"delay"``: pure transport delay, delta_eff(t) = delta_r(t - L), with sub-sample
  shifts by linear interpolation;
* ``"first-order"``: first-order lag with time constant L,
  tau d(delta_eff)/dt = delta_r - delta_eff, discretised exactly for a command that
  is linear between samples (first-order hold).

For each L on a grid the fit quality is the R^2 of the least-squares line
psi_dot = a_psi delta_eff + c over all finite samples; the maximum is refined by a
parabola through the three best grid points (sub-sample resolution). The model with
the larger R^2 wins; its lag is the one applied before the fits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sttlog.identify.regressors import segments
from sttlog.jit import njit

FloatArray = NDArray[np.float64]

LAG_MODELS: tuple[str, ...] = ("delay", "first-order")


@dataclass(frozen=True)
class LagEstimate:
    """Result of the lag scan.

    Attributes
    ----------
    lag_s : float, s, the applied lag (delay or time constant), >= 0.
    model : str, "delay" or "first-order".
    r2 : float, R^2 of psi_dot on the lagged delta_r at ``lag_s``.
    r2_zero : float, R^2 at zero lag (for comparison).
    grid_s : (m,) s, scanned lags.
    curves : dict model -> (m,) R^2 along ``grid_s``.
    at_bound : bool, True when the best lag lies at the top of the scanned range.
    """

    lag_s: float
    model: str
    r2: float
    r2_zero: float
    grid_s: FloatArray
    curves: dict[str, FloatArray]
    at_bound: bool


def apply_lag(delta_r: FloatArray, dt: float, lag_s: float, model: str) -> FloatArray:
    """Lagged deflection delta_eff (rad) of the logged delta_r (rad), NaN-gap aware.

    Parameters
    ----------
    delta_r : (n,) rad on a uniform time base with step ``dt`` (s).
    lag_s : s, delay (``model="delay"``) or time constant (``model="first-order"``).
    model : one of :data:`LAG_MODELS`.

    Samples within ``lag_s`` after the start of a finite run (where the lagged value
    depends on data before the run) are NaN for the delay model; the first-order
    filter starts each run in steady state.
    """
    if model not in LAG_MODELS:
        raise ValueError(f"lag model must be one of {LAG_MODELS}, got {model!r}")
    u = np.asarray(delta_r, dtype=float)
    if lag_s <= 0.0:
        return u.copy()
    out = np.full_like(u, np.nan)
    for i0, i1 in segments(np.isfinite(u)):
        seg = u[i0:i1]
        if model == "delay":
            k = np.arange(seg.size, dtype=float) - lag_s / dt
            out[i0:i1] = np.interp(k, np.arange(seg.size, dtype=float), seg, left=np.nan)
        else:
            a = math.exp(-dt / lag_s)
            c = (lag_s / dt) * (1.0 - a)
            # steady state y = u = seg[0]: the filter's state is (b1 + a) seg[0] = c seg[0]
            out[i0:i1] = _first_order(seg, 1.0 - c, c - a, a, c * seg[0])
    return out


@njit(cache=True, nogil=True)
def _first_order(u: FloatArray, b0: float, b1: float, a: float, z0: float) -> FloatArray:
    """``y[n] = b0 u[n] + b1 u[n-1] + a y[n-1]`` from the state ``z0``, in the direct form II
    transposed arithmetic of ``scipy.signal.lfilter([b0, b1], [1, -a], u, zi=[z0])`` (same
    bits; scipy.signal is not imported: it loads scipy.stats, a third of a second)."""
    y = np.empty_like(u)
    z = z0
    for n in range(u.size):
        y[n] = b0 * u[n] + z
        z = b1 * u[n] + a * y[n]
    return y


def line_r2(x: FloatArray, y: FloatArray, x_noise_var: float = 0.0) -> float:
    """R^2 of the least-squares line y = b x + c over samples finite in both.

    With ``x_noise_var`` > 0 (variance of white noise in x, units of x squared) the
    variance of x is reduced by it first: the R^2 the noise-free x would give. This keeps a
    smoothing lag filter from scoring better merely because it averages the noise of x.
    """
    ok = np.isfinite(x) & np.isfinite(y)
    m = int(ok.sum())
    if m < 3:
        return float("nan")
    xs, ys = x[ok] - x[ok].mean(), y[ok] - y[ok].mean()
    sxx, syy = float(xs @ xs) - m * x_noise_var, float(ys @ ys)
    if sxx <= 0.0 or syy <= 0.0:
        return float("nan")
    return float(min(1.0, (xs @ ys) ** 2 / (sxx * syy)))


def _parabolic_peak(grid: FloatArray, vals: FloatArray, i: int) -> tuple[float, float]:
    """Vertex (x, y) of the parabola through grid points i-1, i, i+1 (uniform grid)."""
    if i <= 0 or i >= grid.size - 1:
        return float(grid[i]), float(vals[i])
    y0, y1, y2 = vals[i - 1], vals[i], vals[i + 1]
    den = y0 - 2.0 * y1 + y2
    if not np.isfinite(den) or den >= 0.0:
        return float(grid[i]), float(y1)
    off = 0.5 * (y0 - y2) / den
    h = grid[1] - grid[0]
    return float(grid[i] + off * h), float(y1 - 0.25 * (y0 - y2) * off)


def _first_order_zi(dt: float, grid: FloatArray) -> FloatArray:
    """The steady-state state of :func:`apply_lag`'s first-order filter per unit input,
    ``c = (L / dt) (1 - exp(-dt / L))``, for each time constant L of ``grid`` (s)."""
    out = np.zeros(grid.size)
    for i, tau in enumerate(grid):
        if tau > 0.0:
            out[i] = (tau / dt) * (1.0 - math.exp(-dt / tau))
    return out


@njit(cache=True, nogil=True)
def _means(u: FloatArray, y: FloatArray) -> tuple[float, float]:
    """Means of the finite values of u and y (the centre of the one-pass sums)."""
    mu = 0.0
    my = 0.0
    cu = 0
    cy = 0
    for i in range(u.size):
        if math.isfinite(u[i]):
            mu += u[i]
            cu += 1
        if math.isfinite(y[i]):
            my += y[i]
            cy += 1
    return mu / max(cu, 1), my / max(cy, 1)


@njit(cache=True, nogil=True)
def _r2_of_sums(m: float, sx: float, sy: float, sxx: float, syy: float, sxy: float,
                noise_var: float) -> float:
    """:func:`line_r2` from the sums about fixed centres."""
    if m < 3:
        return math.nan
    vxx = sxx - sx * sx / m - m * noise_var
    vyy = syy - sy * sy / m
    vxy = sxy - sx * sy / m
    return math.nan if vxx <= 0.0 or vyy <= 0.0 else min(1.0, vxy * vxy / (vxx * vyy))


@njit(cache=True, nogil=True)
def _scan_first_order(u: FloatArray, y: FloatArray, runs: NDArray[np.int64], dt: float,
                      grid: FloatArray, zi: FloatArray, noise_var: FloatArray) -> FloatArray:
    """R^2 (:func:`line_r2`) of y on the first-order lag (:func:`apply_lag`) of u for
    every time constant of ``grid`` (s), compiled.

    One pass over the samples advances every filter at once (independent chains, a loop
    the compiler vectorises), with :func:`_first_order`'s arithmetic (scipy's direct form
    II transposed ``lfilter``) and its steady-state start ``zi`` (per unit input), summing about the
    means of u and y so that one-pass sums do not cancel. ``runs``: (start, end) rows of
    u's finite runs.
    """
    mu, my = _means(u, y)
    ng = grid.size
    a = np.zeros(ng)
    for g in range(ng):
        if grid[g] > 0.0:
            a[g] = math.exp(-dt / grid[g])
    c = grid / dt * (1.0 - a)
    b0 = 1.0 - c
    b1 = c - a
    na = -a
    m = 0.0
    sy = 0.0
    syy = 0.0
    sx = np.zeros(ng)
    sxx = np.zeros(ng)
    sxy = np.zeros(ng)
    z = np.zeros(ng)
    for r in range(runs.shape[0]):
        i0, i1 = runs[r, 0], runs[r, 1]
        for g in range(ng):
            z[g] = zi[g] * u[i0]
        for i in range(i0, i1):
            v = u[i]
            yv = y[i]
            w = 1.0 if math.isfinite(yv) else 0.0
            dy = yv - my if w > 0.0 else 0.0
            m += w
            sy += dy
            syy += dy * dy
            for g in range(ng):
                xg = v * b0[g] + z[g]
                z[g] = v * b1[g] - xg * na[g]
                dx = (xg - mu) * w
                sx[g] += dx
                sxx[g] += dx * dx
                sxy[g] += dx * dy
    out = np.empty(ng)
    for g in range(ng):
        out[g] = _r2_of_sums(m, sx[g], sy, sxx[g], syy, sxy[g], noise_var[g])
    return out


@njit(cache=True, nogil=True)
def _scan_delay(u: FloatArray, y: FloatArray, runs: NDArray[np.int64], dt: float,
                grid: FloatArray, noise_var: FloatArray) -> FloatArray:
    """R^2 (:func:`line_r2`) of y on the delayed u (:func:`apply_lag`) for every delay of
    ``grid`` (s), compiled.

    A delay ``L = (d + 1 - f) dt`` (d whole samples, 0 <= f < 1) interpolates
    ``x_i = f u[i - d] + (1 - f) u[i - d - 1]``, defined from the run's sample d + 1 on.
    So the sums of every delay follow from one pass per whole delay d: the sums of
    a = u[i - d], b = u[i - d - 1], their squares and products and with y over
    i >= d + 1 (sums about the means of u and y, so that they do not cancel). The
    interpolated value is numpy's ``interp`` (:func:`apply_lag`) to rounding (1e-13 on
    the R^2).
    """
    mu, my = _means(u, y)
    ng = grid.size
    shift = grid / dt
    whole = np.zeros(ng, dtype=np.int64)
    frac = np.zeros(ng)  # weight of the later sample u[i - d]
    for g in range(ng):
        k = math.floor(shift[g] + 1e-9)
        rest = shift[g] - k
        if rest > 1e-9:
            whole[g] = k
            frac[g] = 1.0 - rest
        else:
            whole[g] = k - 1  # x = u[i - k]: the b of d = k - 1, from sample k on
            frac[g] = 0.0
    dmax = int(whole.max()) + 1 if ng else 0
    # per whole delay d: [n, sa, sb, saa, sbb, sab, say, sby, sy, syy] over i >= d + 1
    sums = np.zeros((dmax + 1, 10))
    for r in range(runs.shape[0]):
        i0, i1 = runs[r, 0], runs[r, 1]
        for d in range(dmax + 1):
            acc = sums[d]
            for i in range(i0 + d + 1, i1):
                yv = y[i]
                if not math.isfinite(yv):
                    continue
                av = u[i - d] - mu
                bv = u[i - d - 1] - mu
                dy = yv - my
                acc[0] += 1.0
                acc[1] += av
                acc[2] += bv
                acc[3] += av * av
                acc[4] += bv * bv
                acc[5] += av * bv
                acc[6] += av * dy
                acc[7] += bv * dy
                acc[8] += dy
                acc[9] += dy * dy
    out = np.empty(ng)
    for g in range(ng):
        d = whole[g]
        f = frac[g]
        e = 1.0 - f
        if d < 0:  # zero delay: x = u from the run's first sample
            m = 0.0
            sx = 0.0
            sy = 0.0
            sxx = 0.0
            syy = 0.0
            sxy = 0.0
            for r in range(runs.shape[0]):
                for i in range(runs[r, 0], runs[r, 1]):
                    if math.isfinite(y[i]):
                        dx = u[i] - mu
                        dy = y[i] - my
                        m += 1.0
                        sx += dx
                        sy += dy
                        sxx += dx * dx
                        syy += dy * dy
                        sxy += dx * dy
            out[g] = _r2_of_sums(m, sx, sy, sxx, syy, sxy, noise_var[g])
            continue
        acc = sums[d]
        out[g] = _r2_of_sums(acc[0], f * acc[1] + e * acc[2], acc[8],
                             f * f * acc[3] + 2.0 * f * e * acc[5] + e * e * acc[4],
                             acc[9], f * acc[6] + e * acc[7], noise_var[g])
    return out


def estimate_lag(
    delta_r: FloatArray,
    psi_dot: FloatArray,
    dt: float,
    *,
    max_lag_s: float = 0.5,
    step_s: float | None = None,
    models: tuple[str, ...] = LAG_MODELS,
    noise_var: float = 0.0,
) -> LagEstimate:
    """Scan lags in [0, max_lag_s] and return the one maximising the psi_dot fit R^2.

    Parameters
    ----------
    delta_r : (n,) rad, logged deflection.
    psi_dot : (n,) rad/s, yaw rate.
    dt : s, sample interval.
    max_lag_s : s, upper end of the scan.
    step_s : s, grid step; default min(dt / 4, 0.005 s).
    models : lag models to try (see module docstring).
    noise_var : rad^2, variance of the white noise on delta_r; the score of each lag is the
        R^2 corrected for the noise left after that lag's filter (see :func:`line_r2`).
    """
    step = step_s if step_s is not None else min(dt / 4.0, 0.005)
    grid = np.arange(0.0, max_lag_s + 0.5 * step, step)
    curves: dict[str, FloatArray] = {}
    best = (-math.inf, 0.0, models[0], False)
    u = np.ascontiguousarray(delta_r, dtype=float)
    y = np.ascontiguousarray(psi_dot, dtype=float)
    runs = np.array(segments(np.isfinite(u)), dtype=np.int64).reshape(-1, 2)
    for model in models:
        if model not in LAG_MODELS:
            raise ValueError(f"lag model must be one of {LAG_MODELS}, got {model!r}")
        nvs = np.array([noise_var * noise_gain(dt, float(L), model) for L in grid])
        vals = (_scan_delay(u, y, runs, dt, grid, nvs) if model == "delay" else
                _scan_first_order(u, y, runs, dt, grid, _first_order_zi(dt, grid), nvs))
        curves[model] = vals
        if not np.isfinite(vals).any():
            continue
        i = int(np.nanargmax(vals))
        lag, r2 = _parabolic_peak(grid, vals, i)
        lag = min(max(lag, 0.0), float(grid[-1]))
        if r2 > best[0]:
            best = (r2, lag, model, i == grid.size - 1)
    r2_zero = line_r2(np.asarray(delta_r, dtype=float), psi_dot, noise_var)
    r2, lag, model, at_bound = best
    if not math.isfinite(r2):
        r2, lag, model = r2_zero, 0.0, models[0]
    # Report the R^2 actually achieved at the refined lag.
    r2 = line_r2(apply_lag(delta_r, dt, lag, model), psi_dot,
                 noise_var * noise_gain(dt, lag, model))
    return LagEstimate(
        lag_s=lag,
        model=model,
        r2=r2,
        r2_zero=r2_zero,
        grid_s=grid,
        curves=curves,
        at_bound=at_bound,
    )


def noise_gain(dt: float, lag_s: float, model: str, n: int = 4096) -> float:
    """Variance gain of the lag operator of :func:`apply_lag` on white noise (sum of h^2)."""
    if lag_s <= 0.0:
        return 1.0
    k = min(n, max(64, int(40.0 * lag_s / dt) + 64))
    impulse = np.zeros(k)
    impulse[k // 2 if model == "delay" else 1] = 1.0  # zeros before: starts at rest
    h = apply_lag(impulse, dt, lag_s, model)
    return float(np.nansum(h**2))
