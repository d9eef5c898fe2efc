"""Straight-line fits y = slope * x + intercept with autocorrelation-aware intervals.

Ordinary least squares gives the coefficient; its 95% interval uses the
heteroskedasticity-and-autocorrelation-consistent (HAC, Newey-West, Bartlett kernel)
covariance, because samples of a flight log at tens of Hz are strongly correlated and the
plain OLS interval would be far too narrow. The estimators are statsmodels' (OLS with
``cov_type="HAC"``, no small-sample correction, t intervals; RLM with Huber's T), written
out here in closed form for a line: statsmodels forms pseudo-inverses of the (n, 2)
design at every step, which costs more than the whole fit on a one-hour log. They agree
with statsmodels to rounding (tests/identify/test_fit.py compares them).

``maxlags`` (the HAC bandwidth) is chosen from the data: Andrews' (1991) AR(1)
plug-in rule for the Bartlett kernel on the OLS residuals in time order,
``1.1447 (alpha n)^(1/3)`` with ``alpha = 4 rho^2 / ((1 - rho)^2 (1 + rho)^2)`` and
``rho`` their lag-1 autocorrelation, never below the Newey-West rule of thumb
``floor(4 (n/100)^(2/9))`` and never above n/4.

A robust variant (Huber's T norm, t = 1.345, by iteratively reweighted least squares
with the MAD scale updated each step, statsmodels RLM's defaults and its H1 covariance) is
fitted beside it; samples whose residual exceeds 4 robust scale units are flagged as
outliers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import stats

from sttlog.errors import IdentificationError
from sttlog.identify.hac import andrews_lags, long_run_sum

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Residual size, in robust scale units, above which a sample is flagged as an outlier.
OUTLIER_Z = 4.0
#: Huber's T tuning constant (robust scale units).
HUBER_T = 1.345
#: statsmodels' MAD normalisation, the normal's 3/4 quantile.
MAD_C = 0.6744897501960817
#: IRLS: at most this many iterations, until the deviance changes by less than RLM_TOL.
RLM_MAXITER = 50
RLM_TOL = 1e-8


def ols_hac(X: FloatArray, y: FloatArray, lags: int) -> tuple[FloatArray, FloatArray,
                                                               FloatArray]:
    """OLS of y on the columns of X with the Bartlett HAC covariance (Newey-West,
    bandwidth ``lags`` samples, no small-sample correction: statsmodels'
    ``OLS.fit(cov_type="HAC")``). Returns (params, residuals, cov)."""
    xtx_inv = np.linalg.inv(X.T @ X)
    params = xtx_inv @ (X.T @ y)
    resid = y - X @ params
    n = y.size
    scores = X * resid[:, None]
    omega = long_run_sum(scores, np.arange(n), n, max(int(lags), 0))
    return params, resid, xtx_inv @ omega @ xtx_inv.T


def _wls_line(x: FloatArray, y: FloatArray, w: FloatArray) -> tuple[float, float]:
    """Weighted least-squares line (intercept, slope), weights w >= 0."""
    sw = float(w.sum())
    xm = float(w @ x) / sw
    ym = float(w @ y) / sw
    dx = x - xm
    slope = float((w * dx) @ (y - ym)) / float((w * dx) @ dx)
    return ym - slope * xm, slope


def _huber_rho(z: FloatArray) -> FloatArray:
    a = np.abs(z)
    return np.where(a <= HUBER_T, 0.5 * z * z, HUBER_T * a - 0.5 * HUBER_T**2)


def huber_line(x: FloatArray, y: FloatArray) -> tuple[FloatArray, FloatArray, float,
                                                      FloatArray]:
    """Huber's T M-estimate of a line by IRLS, statsmodels ``RLM(...).fit()``'s steps:
    start from OLS, scale = MAD of the residuals about 0, weights min(1, t / |r / scale|),
    refit, update the scale, until the deviance (sum of rho of the residuals over the WLS
    scale) changes by at most :data:`RLM_TOL`. Returns (params (intercept, slope),
    residuals, scale, H1 covariance of the params)."""
    n = x.size
    ones = np.ones(n)
    b0, b1 = _wls_line(x, y, ones)

    def resid_of(c0: float, c1: float) -> FloatArray:
        return y - (c0 + c1 * x)

    def deviance(r: FloatArray, w: FloatArray) -> float:
        wscale = float(w @ (r * r)) / (n - 2)  # the WLS scale statsmodels divides by
        return float(_huber_rho(r / wscale).sum())

    r = resid_of(b0, b1)
    scale = float(np.median(np.abs(r) / MAD_C))
    crit = [math.inf, deviance(r, ones)]
    for it in range(2, RLM_MAXITER + 1):
        if scale == 0.0:
            break
        z = np.abs(r / scale)
        w = np.where(z <= HUBER_T, 1.0, HUBER_T / np.maximum(z, 1e-300))
        b0, b1 = _wls_line(x, y, w)
        r = resid_of(b0, b1)
        scale = float(np.median(np.abs(r) / MAD_C))
        crit.append(deviance(r, w))
        if abs(crit[it] - crit[it - 1]) <= RLM_TOL:
            break
    sr = r / scale if scale > 0.0 else np.zeros(n)
    psi = np.clip(sr, -HUBER_T, HUBER_T)
    dpsi = (np.abs(sr) <= HUBER_T).astype(float)
    m = float(dpsi.mean())
    k = 1.0 + 2.0 / n * float(dpsi.var()) / m**2 if m > 0.0 else math.inf
    X = np.column_stack([ones, x])
    h1 = (k**2 * (float(psi @ psi) / (n - 2) * scale**2) / m**2 if m > 0.0 else math.inf)
    return np.array([b0, b1]), r, scale, h1 * np.linalg.inv(X.T @ X)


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
    x, y, residuals : (n,) arrays of the samples used and their OLS residuals.
    cov : (2, 2) HAC covariance of (intercept, slope).
    t_crit : float, two-sided 95% t quantile used for the intervals.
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
    x: FloatArray
    y: FloatArray
    residuals: FloatArray
    cov: FloatArray
    t_crit: float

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
    X = np.column_stack([np.ones(n), x])
    _, resid0, _ = ols_hac(X, y, 0)
    lags, rho = hac_maxlags(resid0) if maxlags is None else (int(maxlags), float("nan"))
    if math.isnan(rho):
        e = resid0 - resid0.mean()
        rho = float(e[1:] @ e[:-1] / (e @ e)) if float(e @ e) > 0 else 0.0
    params, resid, cov = ols_hac(X, y, lags)
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    t_crit = float(stats.t.ppf(0.975, n - 2))
    ci = np.column_stack([params - t_crit * se, params + t_crit * se])
    rparams, rresid, rscale, rcov = huber_line(x, y)
    z95 = float(stats.norm.ppf(0.975))
    rse = np.sqrt(np.maximum(np.diag(rcov), 0.0))
    rci = np.column_stack([rparams - z95 * rse, rparams + z95 * rse])
    scale = rscale if rscale > 0 else float("inf")
    outliers = np.abs(rresid) > OUTLIER_Z * scale
    yc = y - y.mean()
    sst = float(yc @ yc)
    r2 = 1.0 - float(resid @ resid) / sst if sst > 0 else math.nan
    return LinearFit(
        slope=float(params[1]),
        intercept=float(params[0]),
        slope_ci95=(float(ci[1, 0]), float(ci[1, 1])),
        intercept_ci95=(float(ci[0, 0]), float(ci[0, 1])),
        slope_se=float(se[1]),
        r2=r2,
        rmse=float(np.sqrt(np.mean(resid**2))),
        n=n,
        maxlags=lags,
        residual_rho=rho,
        robust_slope=float(rparams[1]),
        robust_intercept=float(rparams[0]),
        robust_slope_ci95=(float(rci[1, 0]), float(rci[1, 1])),
        outliers=np.asarray(outliers, dtype=bool),
        x=x,
        y=y,
        residuals=resid,
        cov=np.asarray(cov, dtype=float),
        t_crit=t_crit,
    )
