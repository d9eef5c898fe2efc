"""Straight-line fits y = slope * x + intercept with autocorrelation-aware intervals.

Ordinary least squares gives the coefficient; its 95% interval uses the
heteroskedasticity-and-autocorrelation-consistent (HAC, Newey-West, Bartlett kernel)
covariance, because samples of a flight log at tens of Hz are strongly correlated and
the plain OLS interval would be far too narrow.

``maxlags`` (the HAC bandwidth) is chosen from the data: Andrews' (1991) AR(1)
plug-in rule for the Bartlett kernel on the OLS residuals in time order,
``1.1447 (alpha n)^(1/3)`` with ``alpha = 4 rho^2 / ((1 - rho)^2 (1 + rho)^2)`` and
``rho`` their lag-1 autocorrelation, never below the Newey-West rule of thumb
``floor(4 (n/100)^(2/9))`` and never above n/4.

A robust variant (M-estimation with Huber's T norm, t = 1.345, by iteratively
reweighted least squares with the MAD scale, Huber's H1 covariance) is fitted beside
it; samples whose residual exceeds 4 robust scale units are flagged as outliers.

The three are statsmodels' ``OLS``, ``OLS.fit(cov_type="HAC")`` (no small-sample
correction) and ``RLM(M=HuberT(1.345))`` written out in numpy: importing statsmodels
costs about a second of every ``sttlog analyze`` (it pulls in scipy.stats, formulaic,
pandas' plotting and more), and these fits are a few lines. tests/identify/test_fit_numpy.py
checks them against statsmodels itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sttlog.distributions import Z95, t_quantile
from sttlog.errors import IdentificationError
from sttlog.identify.hac import andrews_lags, smooth
from sttlog.jit import njit

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Residual size, in robust scale units, above which a sample is flagged as an outlier.
OUTLIER_Z = 4.0
#: Huber's T norm threshold, robust scale units (95 % efficiency at the normal).
HUBER_T = 1.345
#: Normal quantile 0.75: MAD / this is the normal-consistent scale.
_MAD_C = 0.6744897501960817


@dataclass(frozen=True)
class OLS:
    """Least-squares fit y = X b: ``params`` (k,), ``resid`` (n,), ``xtx_inv`` (k, k)
    (pinv of X'X), ``df_resid`` = n - rank."""

    params: FloatArray
    resid: FloatArray
    xtx_inv: FloatArray
    df_resid: int


#: :func:`ols` solves the normal equations when ``cond(X'X)`` is below this (b then good to
#: ~1e-10 relative), else it takes the pseudo-inverse.
NORMAL_COND_MAX = 1e6


def ols(y: FloatArray, X: FloatArray) -> OLS:
    """Ordinary least squares (statsmodels' ``OLS(y, X).fit()``, which takes the
    pseudo-inverse): by the normal equations when X is well conditioned (a few columns:
    ``X'X`` is small, and the SVD of a tall X costs more than the rest of the fit, with two
    copies of X), by the pseudo-inverse otherwise."""
    X = np.asarray(X, dtype=float)
    y = np.asarray(y, dtype=float)
    xtx = X.T @ X
    w = np.linalg.eigvalsh(xtx) if np.all(np.isfinite(xtx)) else np.zeros(1)
    if w.size and w[0] > 0.0 and w[-1] < NORMAL_COND_MAX * w[0]:
        xtx_inv = np.asarray(np.linalg.inv(xtx), dtype=float)
        b = xtx_inv @ (X.T @ y)
        rank = X.shape[1]
    else:
        pinv = np.linalg.pinv(X)
        b = pinv @ y
        xtx_inv = pinv @ pinv.T
        rank = int(np.linalg.matrix_rank(X))
    return OLS(b, y - X @ b, xtx_inv, int(y.size - rank))


def hac_cov(X: FloatArray, fit: OLS, maxlags: int) -> FloatArray:
    """Newey-West HAC covariance of ``fit.params`` (Bartlett kernel, bandwidth ``maxlags``
    samples, no small-sample correction): ``(X'X)^-1 S (X'X)^-1`` with
    ``S = sum_{|j| <= L} w(j) sum_t u_t u_{t-j}^T``, ``u_t = x_t e_t``."""
    u = np.asarray(X, dtype=float) * fit.resid[:, None]
    S = u.T @ smooth(u, int(maxlags))
    S = 0.5 * (S + S.T)
    return np.asarray(fit.xtx_inv @ S @ fit.xtx_inv.T, dtype=float)


def _mad(e: FloatArray, guess: float = 0.0) -> float:
    return _median_abs(e, guess * _MAD_C) / _MAD_C


#: :func:`_median_abs` looks for the median within this relative band around its guess.
MEDIAN_BAND = 0.03


@njit(cache=True, nogil=True)
def _abs_band(e: FloatArray, lo: float, hi: float) -> tuple[int, FloatArray]:
    """How many ``|e|`` are below ``lo``, and those in ``[lo, hi]`` (one pass)."""
    below = 0
    inside = 0
    out = np.empty(e.size)
    for i in range(e.size):
        a = abs(e[i])
        if a < lo:
            below += 1
        elif a <= hi:
            out[inside] = a
            inside += 1
    return below, out[:inside].copy()


def _median_abs(e: FloatArray, guess: float = 0.0) -> float:
    """``np.median(np.abs(e))``, exactly. With a ``guess`` near it (the previous step's,
    in IRLS), only the values within :data:`MEDIAN_BAND` of the guess are partitioned when
    the median's ranks fall among them (one compiled pass counts the values below); else
    one scratch array of them all, partitioned in place."""
    m = e.size
    half = m // 2
    ranks = [half] if m % 2 else [half - 1, half]
    if guess > 0.0 and math.isfinite(guess):
        below, band = _abs_band(e, guess * (1.0 - MEDIAN_BAND), guess * (1.0 + MEDIAN_BAND))
        if below <= ranks[0] and ranks[-1] < below + band.size:
            local = [k - below for k in ranks]
            band.partition(local)
            return float(band[local[0]]) if m % 2 else float(np.mean(band[local]))
    a = np.abs(e)
    a.partition(ranks)
    return float(a[half]) if m % 2 else float(np.mean(a[half - 1:half + 1]))


@njit(cache=True, nogil=True, inline="always")
def _huber_weight(z: float, t: float) -> tuple[float, float]:
    """Huber's IRLS weight of the scaled residual ``z`` and its rho(z) (the deviance term),
    threshold ``t``."""
    a = abs(z)
    if a <= t:
        return 1.0, 0.5 * z * z
    return t / max(a, 1e-300), t * a - 0.5 * t * t


@njit(cache=True, nogil=True)
def _irls_equations(X: FloatArray, y: FloatArray, e: FloatArray, scale: float,
                    t: float) -> tuple[FloatArray, FloatArray, float]:
    """Weighted normal equations ``(X' W X, X' W y)``, W the Huber weights
    ``min(1, t / |e / scale|)``, and the deviance (the sum of Huber's norm of e / scale)
    in one pass, no (n, k) temporaries."""
    n, k = X.shape
    a_mat = np.zeros((k, k))
    rhs = np.zeros(k)
    dev = 0.0
    if k == 2:  # a line: the sums in scalars (registers), the same arithmetic
        a00 = a01 = a10 = a11 = r0 = r1 = 0.0
        for i in range(n):
            w, d = _huber_weight(e[i] / scale, t)
            dev += d
            x0 = X[i, 0]
            x1 = X[i, 1]
            xw0 = x0 * w
            xw1 = x1 * w
            r0 += xw0 * y[i]
            r1 += xw1 * y[i]
            a00 += xw0 * x0
            a01 += xw0 * x1
            a10 += xw1 * x0
            a11 += xw1 * x1
        a_mat[0, 0], a_mat[0, 1], a_mat[1, 0], a_mat[1, 1] = a00, a01, a10, a11
        rhs[0], rhs[1] = r0, r1
        return a_mat, rhs, dev
    for i in range(n):
        w, d = _huber_weight(e[i] / scale, t)
        dev += d
        for p in range(k):
            xw = X[i, p] * w
            rhs[p] += xw * y[i]
            for q in range(k):
                a_mat[p, q] += xw * X[i, q]
    return a_mat, rhs, dev


@njit(cache=True, nogil=True)
def _huber_residuals(X: FloatArray, y: FloatArray, b: FloatArray, e: FloatArray) -> None:
    """``e = y - X b`` in place."""
    n, k = X.shape
    for i in range(n):
        acc = 0.0
        for p in range(k):
            acc += X[i, p] * b[p]
        e[i] = y[i] - acc


@dataclass(frozen=True)
class Huber:
    """Huber M-estimate: ``params``, ``cov`` (H1), ``scale`` (MAD of the final residuals),
    ``resid``."""

    params: FloatArray
    cov: FloatArray
    scale: float
    resid: FloatArray


def huber(y: FloatArray, X: FloatArray, t: float = HUBER_T, tol: float = 1e-8,
          maxiter: int = 50, first: OLS | None = None) -> Huber:
    """Huber M-estimate by IRLS from the OLS start (``first``, if already fitted), MAD
    scale updated every step, stopped when the sum of the norm (the deviance) changes by
    less than ``tol``; H1 covariance (Huber 1981), as statsmodels'
    ``RLM(y, X, M=HuberT(t)).fit()``. Each step is one compiled pass over the samples
    (weights, the weighted normal equations and the deviance: X has a few columns, X' W X
    is small and well conditioned), the residuals and one median."""
    X = np.ascontiguousarray(X, dtype=float)
    y = np.ascontiguousarray(y, dtype=float)
    n = X.shape[0]
    first = ols(y, X) if first is None else first
    b = first.params
    e = np.array(first.resid, dtype=float)
    scale = _mad(e)
    # each pass makes the next step's equations and the deviance of the current residuals
    a_mat, rhs, dev0 = (_irls_equations(X, y, e, scale, t) if scale > 0
                        else (np.eye(X.shape[1]), np.zeros(X.shape[1]), 0.0))
    dev = [math.inf, dev0]
    for _ in range(maxiter - 1):
        if scale == 0.0:
            break
        b = np.asarray(np.linalg.solve(a_mat, rhs), dtype=float)
        _huber_residuals(X, y, b, e)
        scale = _mad(e, scale)
        if scale > 0:
            a_mat, rhs, dev_j = _irls_equations(X, y, e, scale, t)
        else:
            dev_j = 0.0
        dev.append(dev_j)
        if abs(dev[-1] - dev[-2]) <= tol:
            break
    rank = n - first.df_resid
    if scale > 0:
        z = e / scale
        inside = (np.abs(z) <= t).astype(float)
        m = float(inside.mean())
        kk = 1.0 + rank / n * float(inside.var()) / m**2 if m > 0 else math.inf
        ss_psi = float((np.clip(z, -t, t) ** 2).sum())
        h1 = kk**2 * (ss_psi * scale**2 / (n - rank)) / m**2 if m > 0 else math.inf
    else:
        h1 = 0.0
    return Huber(b, h1 * first.xtx_inv, float(scale), e)


@dataclass(frozen=True)
class LinearFit:
    """One fitted line and its diagnostics.

    Attributes
    ----------
    slope, intercept : float, least-squares estimates (units of y per unit x, units of y).
    slope_ci95, intercept_ci95 : (lo, hi), HAC 95% confidence intervals (t distribution).
    slope_se : float, HAC standard error of the slope.
    r2 : float, coefficient of determination of the OLS fit.
    rmse : float, root-mean-square residual, units of y.
    n : int, samples used.
    maxlags : int, HAC bandwidth (samples).
    residual_rho : float, lag-1 autocorrelation of the OLS residuals.
    robust_slope, robust_intercept : float, Huber RLM estimates.
    robust_slope_ci95 : (lo, hi), RLM 95% interval (not autocorrelation-corrected).
    outliers : (n,) bool, |RLM residual| > OUTLIER_Z robust scales.
    cov : (2, 2) HAC covariance of (intercept, slope).
    t_crit : float, two-sided 95% t quantile used for the intervals.

    The samples themselves are not kept (on a ten-hour log the two fits' x, y and
    residuals were 82 MB): whoever fitted them has them, and :meth:`residuals` gives
    their OLS residuals again, equal to the fit's own.
    """

    slope: float
    intercept: float
    slope_ci95: tuple[float, float]
    intercept_ci95: tuple[float, float]
    slope_se: float
    r2: float
    rmse: float
    n: int
    maxlags: int
    residual_rho: float
    robust_slope: float
    robust_intercept: float
    robust_slope_ci95: tuple[float, float]
    outliers: BoolArray
    cov: FloatArray
    t_crit: float

    def residuals(self, x: FloatArray, y: FloatArray) -> FloatArray:
        """OLS residuals ``y - (intercept + slope x)`` of the fitted samples ``x, y`` (n,),
        computed as :func:`ols` computed them (``y - X b``, ``X = [1, x]``), so equal to
        the residuals the fit was made with."""
        x = np.asarray(x, dtype=float)
        X = np.column_stack([np.ones_like(x), x])
        return np.asarray(np.asarray(y, dtype=float) - X @ np.array([self.intercept,
                                                                     self.slope]))

    def band(self, xq: FloatArray) -> tuple[FloatArray, FloatArray]:
        """95% confidence band (lo, hi) of the fitted line at ``xq``, from the HAC covariance."""
        xq = np.asarray(xq, dtype=float)
        var = self.cov[0, 0] + 2.0 * xq * self.cov[0, 1] + xq**2 * self.cov[1, 1]
        half = self.t_crit * np.sqrt(np.maximum(var, 0.0))
        mid = self.slope * xq + self.intercept
        return mid - half, mid + half


def hac_maxlags(residuals: FloatArray) -> tuple[int, float]:
    """HAC bandwidth (samples) by Andrews' AR(1) plug-in rule; also returns rho.

    Parameters
    ----------
    residuals : (n,) OLS residuals in time order.
    """
    e = np.asarray(residuals, dtype=float)
    n = e.size
    e = e - e.mean()
    den = float(e @ e)
    rho = float(e[1:] @ e[:-1] / den) if den > 0.0 and n > 2 else 0.0
    rho = min(max(rho, -0.99), 0.99)
    return andrews_lags(rho, n), rho


def fit_line(x: FloatArray, y: FloatArray, *, maxlags: int | None = None) -> LinearFit:
    """Fit y = slope x + intercept by OLS with HAC intervals, plus a Huber RLM check.

    Parameters
    ----------
    x, y : (n,) samples in time order (non-finite pairs are dropped).
    maxlags : HAC bandwidth in samples; default chosen by :func:`hac_maxlags`.

    Raises
    ------
    IdentificationError
        Fewer than 10 usable samples or x without spread.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    n = int(x.size)
    if n < 10:
        raise IdentificationError(f"too few samples for a fit: {n} usable (need at least 10)")
    if float(np.ptp(x)) <= 0.0:
        raise IdentificationError("the regressor is constant: no excitation to fit a slope")
    X = np.column_stack([np.ones_like(x), x])
    fit = ols(y, X)
    resid = fit.resid
    lags, rho = hac_maxlags(resid) if maxlags is None else (int(maxlags), float("nan"))
    if math.isnan(rho):
        e = resid - resid.mean()
        rho = float(e[1:] @ e[:-1] / (e @ e)) if float(e @ e) > 0 else 0.0
    cov = hac_cov(X, fit, lags)
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    t_crit = t_quantile(float(fit.df_resid), 0.975)
    b = fit.params
    rob = huber(y, X, first=fit)
    rse = np.sqrt(np.maximum(np.diag(rob.cov), 0.0))
    scale = rob.scale if rob.scale > 0 else float("inf")
    tss = float(((y - y.mean()) ** 2).sum())
    return LinearFit(
        slope=float(b[1]),
        intercept=float(b[0]),
        slope_ci95=(float(b[1] - t_crit * se[1]), float(b[1] + t_crit * se[1])),
        intercept_ci95=(float(b[0] - t_crit * se[0]), float(b[0] + t_crit * se[0])),
        slope_se=float(se[1]),
        r2=1.0 - float(resid @ resid) / tss if tss > 0 else float("nan"),
        rmse=float(np.sqrt(np.mean(resid**2))),
        n=n,
        maxlags=lags,
        residual_rho=rho,
        robust_slope=float(rob.params[1]),
        robust_intercept=float(rob.params[0]),
        robust_slope_ci95=(float(rob.params[1] - Z95 * rse[1]),
                           float(rob.params[1] + Z95 * rse[1])),
        outliers=np.asarray(np.abs(rob.resid) > OUTLIER_Z * scale, dtype=bool),
        cov=cov,
        t_crit=t_crit,
    )
