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


def ols(y: FloatArray, X: FloatArray) -> OLS:
    """Ordinary least squares by the pseudo-inverse (statsmodels' ``OLS(y, X).fit()``)."""
    X = np.asarray(X, dtype=float)
    y = np.asarray(y, dtype=float)
    pinv = np.linalg.pinv(X)
    b = pinv @ y
    rank = int(np.linalg.matrix_rank(X))
    return OLS(b, y - X @ b, pinv @ pinv.T, int(y.size - rank))


def hac_cov(X: FloatArray, fit: OLS, maxlags: int) -> FloatArray:
    """Newey-West HAC covariance of ``fit.params`` (Bartlett kernel, bandwidth ``maxlags``
    samples, no small-sample correction): ``(X'X)^-1 S (X'X)^-1`` with
    ``S = sum_{|j| <= L} w(j) sum_t u_t u_{t-j}^T``, ``u_t = x_t e_t``."""
    u = np.asarray(X, dtype=float) * fit.resid[:, None]
    S = u.T @ smooth(u, int(maxlags))
    S = 0.5 * (S + S.T)
    return np.asarray(fit.xtx_inv @ S @ fit.xtx_inv.T, dtype=float)


def _mad(e: FloatArray) -> float:
    return float(np.median(np.abs(e))) / _MAD_C


@dataclass(frozen=True)
class Huber:
    """Huber M-estimate: ``params``, ``cov`` (H1), ``scale`` (MAD of the final residuals),
    ``resid``."""

    params: FloatArray
    cov: FloatArray
    scale: float
    resid: FloatArray


def huber(y: FloatArray, X: FloatArray, t: float = HUBER_T, tol: float = 1e-8,
          maxiter: int = 50) -> Huber:
    """Huber M-estimate by IRLS from the OLS start, MAD scale updated every step, stopped
    when the sum of the norm (the deviance) changes by less than ``tol``; H1 covariance
    (Huber 1981), as statsmodels' ``RLM(y, X, M=HuberT(t)).fit()``."""
    X = np.asarray(X, dtype=float)
    y = np.asarray(y, dtype=float)
    n = X.shape[0]
    first = ols(y, X)
    b, e = first.params, first.resid
    scale = _mad(e)

    def deviance(z: FloatArray) -> float:
        a = np.abs(z)
        return float(np.where(a <= t, 0.5 * z * z, t * a - 0.5 * t * t).sum())

    dev = [math.inf, deviance(e / scale) if scale > 0 else 0.0]
    for _ in range(maxiter - 1):
        if scale == 0.0:
            break
        a = np.abs(e / scale)
        w = np.where(a <= t, 1.0, t / np.maximum(a, 1e-300))
        # weighted normal equations: X has a few columns (a line: 2), X' W X is small and
        # well conditioned, and an (n, p) least-squares solve per step costs more than the fit
        xw = X * w[:, None]
        b = np.asarray(np.linalg.solve(xw.T @ X, xw.T @ y), dtype=float)
        e = y - X @ b
        scale = _mad(e)
        dev.append(deviance(e / scale) if scale > 0 else 0.0)
        if abs(dev[-1] - dev[-2]) <= tol:
            break
    rank = int(np.linalg.matrix_rank(X))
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
    rob = huber(y, X)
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
        x=x,
        y=y,
        residuals=resid,
        cov=cov,
        t_crit=t_crit,
    )
