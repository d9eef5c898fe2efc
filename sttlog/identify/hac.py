"""Heteroskedasticity-and-autocorrelation-consistent (HAC) sums on a time base with gaps.

The fits use only some samples of a log (the quasi-steady ones), so the samples a fit holds
are not one contiguous series. Here every series lives on the log's full row index: a row
the fit does not hold is a zero, so lag ``j`` pairs only samples ``j`` rows apart in time
(never two samples that merely follow each other in the selection).

Newey-West (Bartlett kernel) long-run sums::

    HAC(x, y) = sum_k sum_l w(|k - l|) x_k y_l^T,   w(j) = 1 - j / (L + 1) for j <= L

computed as ``x^T smooth(y)`` with ``smooth`` a convolution by the kernel, made of two
running box sums (O(N) whatever the bandwidth, no temporaries beyond the output), so that
a ten-hour log at 50 Hz with a bandwidth of hundreds of samples stays cheap. The bandwidth
``L`` follows Andrews' (1991) AR(1) plug-in rule for the Bartlett kernel, never below the
Newey-West rule of thumb (the rule :func:`sttlog.identify.fit.hac_maxlags` applies to the
line fits).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from sttlog.jit import njit

FloatArray = NDArray[np.float64]


def andrews_lags(rho: float, n: int) -> int:
    """Bartlett-kernel bandwidth (samples) for ``n`` samples whose lag-1 autocorrelation is
    ``rho``: ``max(floor(4 (n/100)^(2/9)), ceil(1.1447 (alpha n)^(1/3)))`` with
    ``alpha = 4 rho^2 / ((1 - rho)^2 (1 + rho)^2)``, rho clipped to [-0.99, 0.99], the
    result at most n/4."""
    rho = min(max(float(rho), -0.99), 0.99)
    alpha = 4.0 * rho**2 / ((1.0 - rho) ** 2 * (1.0 + rho) ** 2)
    andrews = 1.1447 * (alpha * n) ** (1.0 / 3.0)
    nw = math.floor(4.0 * (n / 100.0) ** (2.0 / 9.0))
    lags = max(nw, math.ceil(andrews))
    return int(min(lags, max(1, n // 4)))


def lag1_autocorr(full: FloatArray, present: NDArray[np.bool_]) -> float:
    """Lag-1 autocorrelation of a series on the full row index, over the pairs of adjacent
    rows that are both ``present`` (the series is demeaned over the present rows)."""
    x = np.asarray(full, dtype=float)
    ok = np.asarray(present, dtype=bool) & np.isfinite(x)
    if ok.sum() < 3:
        return 0.0
    d = np.where(ok, x - x[ok].mean(), 0.0)
    pair = ok[1:] & ok[:-1]
    den = float(d[ok] @ d[ok])
    if den <= 0.0 or not pair.any():
        return 0.0
    # scale the pair sum to the number of samples, as if no pair were missing
    num = float(d[1:][pair] @ d[:-1][pair]) * (ok.sum() - 1) / pair.sum()
    return num / den


def bartlett_weights(lags: int) -> FloatArray:
    """Kernel weights w(j), j = -L..L (length 2L + 1)."""
    j = np.arange(-lags, lags + 1, dtype=float)
    return 1.0 - np.abs(j) / (lags + 1.0)


def smooth(full: FloatArray, lags: int) -> FloatArray:
    """``H_k = sum_{|j| <= L} w(j) X_{k+j}`` for each column of ``full`` ((N,) or (N, m)),
    zeros beyond the ends, in O(N) per column (:func:`_box_smooth`)."""
    x = np.asarray(full, dtype=float)
    flat = x.ndim == 1
    x2 = x[:, None] if flat else x
    if lags <= 0:
        return x.copy()
    out = _box_smooth(np.ascontiguousarray(x2), int(lags))
    return out[:, 0] if flat else out


@njit(cache=True, nogil=True)
def _add(s: float, comp: float, x: float) -> tuple[float, float]:
    """``s + x`` with Neumaier's compensation ``comp`` carried along."""
    t = s + x
    if abs(s) >= abs(x):
        comp += (s - t) + x
    else:
        comp += (x - t) + s
    return t, comp


@njit(cache=True, nogil=True)
def _box_smooth(x: FloatArray, lags: int) -> FloatArray:
    """:func:`smooth` of the columns of ``x`` (n, m): the Bartlett kernel of width L is a
    box of L + 1 samples convolved with itself over L + 1, so the smoothing is two running
    box sums (the second over the last L + 1 values of the first, held in a ring), both
    compensated so that a long series keeps full precision, with O(L) scratch."""
    n, m = x.shape
    L = lags
    out = np.empty((n, m))
    ring = np.zeros(L + 1)
    for a in range(m):
        s1, c1 = 0.0, 0.0  # b[q] = sum x[max(q, 0) .. min(q + L, n - 1)]
        s2, c2 = 0.0, 0.0  # sum b[q - L .. q]
        for q in range(-L, n):
            if q + L <= n - 1:
                s1, c1 = _add(s1, c1, x[q + L, a])
            if q >= 1:
                s1, c1 = _add(s1, c1, -x[q - 1, a])
            bq = s1 + c1
            slot = (q + L) % (L + 1)
            if q >= 1:
                s2, c2 = _add(s2, c2, -ring[slot])  # b[q - L - 1] leaves
            ring[slot] = bq
            s2, c2 = _add(s2, c2, bq)
            if q >= 0:
                out[q, a] = (s2 + c2) / (L + 1.0)
    return out
def _fast_len(n: int) -> int:
    """The smallest 5-smooth length (2^a 3^b 5^c) >= n: a real FFT's fast sizes, as
    ``scipy.fft.next_fast_len(n, real=True)`` (numpy's FFT is used: scipy.fft costs a
    fifth of a second of start-up)."""
    best = 1 << max(0, (n - 1).bit_length())
    p5 = 1
    while p5 < best:
        p35 = p5
        while p35 < best:
            m = p35
            while m < n:
                m *= 2
            best = min(best, m)
            p35 *= 3
        p5 *= 5
    return best




@njit(cache=True, nogil=True)
def _triangle_long_run_sum(full: FloatArray, lags: int) -> FloatArray:
    """``full^T smooth(full, lags)`` (m, m): each column smoothed by :func:`_box_smooth`
    in turn (one column of scratch, not the smoothed series) and summed against all."""
    n, m = full.shape
    out = np.zeros((m, m))
    col = np.empty((n, 1))
    for a in range(m):
        col[:, 0] = full[:, a]
        h = _box_smooth(col, lags) if lags > 0 else col
        for k in range(n):
            for b in range(m):
                out[b, a] += full[k, b] * h[k, 0]
    return out


def scatter_rows(values: FloatArray, rows: NDArray[np.int64], n_rows: int) -> FloatArray:
    """(n, ...) values at table ``rows`` -> (n_rows, ...) with zeros elsewhere."""
    v = np.asarray(values, dtype=float)
    out = np.zeros((n_rows, *v.shape[1:]))
    out[rows] = v
    return out


def long_run_sum(values: FloatArray, rows: NDArray[np.int64], n_rows: int,
                 lags: int) -> FloatArray:
    """``HAC(x, x)`` (m, m) of the (n, m) series ``values`` held at table ``rows``
    (the sums run over the rows' span only, by prefix sums)."""
    rows = np.asarray(rows, dtype=np.int64)
    v = np.asarray(values, dtype=float)
    if rows.size == 0:
        return np.zeros((v.shape[1], v.shape[1]))
    lo = int(rows.min())
    return long_run_sum_of_series(scatter_rows(v, rows - lo, int(rows.max()) - lo + 1), lags)


def long_run_sum_of_series(full: FloatArray, lags: int) -> FloatArray:
    """``HAC(x, x)`` (m, m) of an (n, m) series on consecutive rows (zeros for rows
    without a sample): ``full^T smooth(full, lags)``, symmetrised
    (:func:`_triangle_long_run_sum`: O(n m^2), one smoothed column held at a time)."""
    out = _triangle_long_run_sum(np.ascontiguousarray(full, dtype=float), max(int(lags), 0))
    return 0.5 * (out + out.T)


def _autocov_sum(columns: list[FloatArray], rows: NDArray[np.int64], size: int,
                 cap: int) -> FloatArray:
    """Sum over ``columns`` (each (n,) at table ``rows``, zeros elsewhere) of their
    autocovariance sums at lags 0 .. cap, by FFTs of length ``size``."""
    power: FloatArray | None = None
    for col in columns:
        buf = np.zeros(size)
        buf[rows] = col
        f = np.fft.rfft(buf)
        del buf
        pw = np.square(f.real)
        pw += np.square(f.imag)
        del f
        if power is None:
            power = pw
        else:
            power += pw
    assert power is not None
    return np.asarray(np.fft.irfft(power, size)[:cap + 1], dtype=float)


#: :func:`acf_lags`: the autocorrelation below which the residuals count as decorrelated.
ACF_THRESHOLD = 0.05


def acf_lags(values: FloatArray, rows: NDArray[np.int64], n_rows: int, *,
             threshold: float = ACF_THRESHOLD) -> int:
    """Bandwidth (samples) from the residuals' autocorrelation function: the first lag at
    which the pooled autocorrelation of the columns of ``values`` (held at table ``rows``,
    time lags on the full row index) falls below ``threshold``, at most n/4.

    Andrews' AR(1) rule reads only the lag-1 correlation: residuals made of white sensor
    noise plus a slowly varying part (gusts, which live for seconds) have a small lag-1
    correlation and a long tail, and that rule then picks a bandwidth far shorter than the
    tail. The first crossing of a small threshold follows the tail.
    """
    v = np.asarray(values, dtype=float)
    v = v[:, None] if v.ndim == 1 else v
    n = int(rows.size)
    if n < 8:
        return 1
    cap = max(1, n // 4)
    # lags up to cap only: a transform of n_rows + cap samples has no wrap-around there;
    # one column at a time (a ten-hour log's series are ~15 MB each)
    size = _fast_len(n_rows + cap + 1)
    pairs = _autocov_sum([np.ones(n)], rows, size, cap)
    acov = _autocov_sum([v[:, c] - v[:, c].mean() for c in range(v.shape[1])], rows, size,
                        cap)
    with np.errstate(invalid="ignore", divide="ignore"):
        acf = (acov / np.maximum(pairs, 1.0)) / (acov[0] / max(pairs[0], 1.0))
    below = np.flatnonzero((acf[1:cap + 1] < threshold) & (pairs[1:cap + 1] > 0.5 * n))
    return int(below[0] + 1) if below.size else cap
