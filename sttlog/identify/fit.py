"""Straight-line fits y = slope * x + intercept with autocorrelation-aware intervals.

Ordinary least squares (statsmodels OLS) gives the coefficient; its 95% interval
uses the heteroskedasticity-and-autocorrelation-consistent (HAC, Newey-West,
Bartlett kernel) covariance, because samples of a flight log at tens of Hz are
strongly correlated and the plain OLS interval would be far too narrow.

``maxlags`` (the HAC bandwidth) is chosen from the data: Andrews' (1991) AR(1)
plug-in rule for the Bartlett kernel on the OLS residuals in time order,
``1.1447 (alpha n)^(1/3)`` with ``alpha = 4 rho^2 / ((1 - rho)^2 (1 + rho)^2)`` and
``rho`` their lag-1 autocorrelation, never below the Newey-West rule of thumb
``floor(4 (n/100)^(2/9))`` and never above n/4.

A robust variant (statsmodels RLM with Huber's T norm, t = 1.345) is fitted beside
it; samples whose residual exceeds 4 robust scale units are flagged as outliers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import statsmodels.api as sm
from numpy.typing import NDArray
from scipy import stats

from sttlog.errors import IdentificationError
from sttlog.identify.hac import andrews_lags

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Residual size, in robust scale units, above which a sample is flagged as an outlier.
OUTLIER_Z = 4.0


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
    X = sm.add_constant(x, has_constant="add")
    ols0 = sm.OLS(y, X).fit()
    lags, rho = hac_maxlags(ols0.resid) if maxlags is None else (int(maxlags), float("nan"))
    if math.isnan(rho):
        e = ols0.resid - ols0.resid.mean()
        rho = float(e[1:] @ e[:-1] / (e @ e)) if float(e @ e) > 0 else 0.0
    ols = sm.OLS(y, X).fit(cov_type="HAC", cov_kwds={"maxlags": lags}, use_t=True)
    ci = np.asarray(ols.conf_int(alpha=0.05))
    rlm = sm.RLM(y, X, M=sm.robust.norms.HuberT(t=1.345)).fit()
    rci = np.asarray(rlm.conf_int(alpha=0.05))
    scale = float(rlm.scale) if rlm.scale > 0 else float("inf")
    outliers = np.abs(rlm.resid) > OUTLIER_Z * scale
    resid = np.asarray(ols.resid, dtype=float)
    return LinearFit(
        slope=float(ols.params[1]),
        intercept=float(ols.params[0]),
        slope_ci95=(float(ci[1, 0]), float(ci[1, 1])),
        intercept_ci95=(float(ci[0, 0]), float(ci[0, 1])),
        slope_se=float(ols.bse[1]),
        r2=float(ols.rsquared),
        rmse=float(np.sqrt(np.mean(resid**2))),
        n=n,
        maxlags=lags,
        residual_rho=rho,
        robust_slope=float(rlm.params[1]),
        robust_intercept=float(rlm.params[0]),
        robust_slope_ci95=(float(rci[1, 0]), float(rci[1, 1])),
        outliers=np.asarray(outliers, dtype=bool),
        x=x,
        y=y,
        residuals=resid,
        cov=np.asarray(ols.cov_params(), dtype=float),
        t_crit=float(stats.t.ppf(0.975, ols.df_resid)),
    )
