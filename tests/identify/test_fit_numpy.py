"""The numpy OLS, HAC and Huber fits of sttlog.identify.fit against statsmodels itself.

statsmodels is the reference (a test dependency): sttlog writes the three fits out in numpy
so that `sttlog analyze` need not import it (about a second of start-up).
"""

from __future__ import annotations

import numpy as np
import pytest

from sttlog.identify.fit import fit_line, hac_cov, huber, ols

sm = pytest.importorskip("statsmodels.api", reason="statsmodels is the reference of these fits")


def _data(seed: int, n: int = 3000, k: int = 2) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    x = np.cumsum(rng.normal(size=(n, k - 1)), axis=0) * 0.05 + rng.normal(size=(n, k - 1))
    e = np.zeros(n)
    for i in range(1, n):  # AR(1) errors, rho 0.9: the case HAC exists for
        e[i] = 0.9 * e[i - 1] + rng.normal(scale=0.3)
    y = 0.7 + x @ np.linspace(1.5, -0.4, k - 1) + e
    y[rng.choice(n, n // 50, replace=False)] += rng.normal(scale=8.0, size=n // 50)  # outliers
    return np.column_stack([np.ones(n), x]), y


@pytest.mark.parametrize("seed,k,lags", [(1, 2, 40), (2, 3, 7), (3, 2, 300)])
def test_ols_and_hac_equal_statsmodels(seed: int, k: int, lags: int) -> None:
    X, y = _data(seed, k=k)
    ref = sm.OLS(y, X).fit(cov_type="HAC", cov_kwds={"maxlags": lags})
    fit = ols(y, X)
    np.testing.assert_allclose(fit.params, ref.params, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(fit.resid, ref.resid, rtol=1e-9, atol=1e-10)
    assert fit.df_resid == int(ref.df_resid)
    np.testing.assert_allclose(hac_cov(X, fit, lags), ref.cov_params(), rtol=1e-9, atol=1e-14)


@pytest.mark.parametrize("seed,k", [(4, 2), (5, 3)])
def test_huber_equals_statsmodels_rlm(seed: int, k: int) -> None:
    X, y = _data(seed, k=k)
    ref = sm.RLM(y, X, M=sm.robust.norms.HuberT(t=1.345)).fit()
    rob = huber(y, X)
    np.testing.assert_allclose(rob.params, ref.params, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(rob.scale, ref.scale, rtol=1e-6)
    np.testing.assert_allclose(rob.cov, ref.cov_params(), rtol=1e-5)


def test_fit_line_intervals_equal_statsmodels() -> None:
    X, y = _data(6)
    fit = fit_line(X[:, 1], y)
    ref = sm.OLS(y, X).fit(cov_type="HAC", cov_kwds={"maxlags": fit.maxlags}, use_t=True)
    ci = ref.conf_int(alpha=0.05)
    assert fit.slope_ci95 == pytest.approx(tuple(ci[1]), rel=1e-9)
    assert fit.intercept_ci95 == pytest.approx(tuple(ci[0]), rel=1e-9)
    assert fit.r2 == pytest.approx(ref.rsquared, rel=1e-12)
    rlm = sm.RLM(y, X, M=sm.robust.norms.HuberT(t=1.345)).fit()
    assert fit.robust_slope_ci95 == pytest.approx(tuple(rlm.conf_int(alpha=0.05)[1]), rel=1e-6)
    assert fit.outliers.sum() == int((np.abs(rlm.resid) > 4.0 * rlm.scale).sum())
    assert fit.outliers.sum() > 10  # the planted outliers are found


@pytest.mark.parametrize("n,window,order", [(500, 15, 3), (41, 41, 2), (200, 5, 2), (7, 5, 3)])
def test_savgol_derivative_equals_scipy(n: int, window: int, order: int) -> None:
    from scipy.signal import savgol_filter

    from sttlog.identify.regressors import savgol_derivative

    rng = np.random.default_rng(n)
    t = np.arange(n) * 0.02
    y = np.sin(3 * t) + 0.05 * rng.normal(size=n) + 4.0
    ref = savgol_filter(y, window, order, deriv=1, delta=0.02, mode="interp")
    np.testing.assert_allclose(savgol_derivative(y, window, order, 0.02), ref,
                               rtol=1e-8, atol=1e-8)


@pytest.mark.parametrize("n,lags,cols", [(1000, 30, 2), (50, 49, 3), (10, 1, 1)])
def test_hac_smooth_equals_fftconvolve(n: int, lags: int, cols: int) -> None:
    from scipy.signal import fftconvolve

    from sttlog.identify.hac import bartlett_weights, smooth

    x = np.random.default_rng(lags).normal(size=(n, cols))
    ref = fftconvolve(x, bartlett_weights(lags)[:, None], mode="same", axes=0)
    np.testing.assert_allclose(smooth(x, lags), ref, rtol=1e-10, atol=1e-10)


def test_first_order_lag_equals_scipy_lfilter() -> None:
    from scipy.signal import lfilter, lfilter_zi

    from sttlog.identify.lag import apply_lag

    u = np.random.default_rng(9).normal(size=3000).cumsum() * 0.01
    u[1200:1210] = np.nan  # two runs, each started in steady state
    dt, tau = 0.02, 0.08
    a = np.exp(-dt / tau)
    c = tau / dt * (1 - a)
    b = [1 - c, c - a]
    ref = np.full_like(u, np.nan)
    for i0, i1 in ((0, 1200), (1210, 3000)):
        ref[i0:i1] = lfilter(b, [1, -a], u[i0:i1], zi=lfilter_zi(b, [1, -a]) * u[i0])[0]
    np.testing.assert_allclose(apply_lag(u, dt, tau, "first-order"), ref, rtol=1e-13,
                               atol=1e-15)


def test_median_of_abs_with_a_guess_is_numpys_median() -> None:
    from sttlog.identify.fit import _median_abs

    rng = np.random.default_rng(5)
    for n in (1, 2, 3, 10, 1001, 20000, 20001):
        e = rng.standard_normal(n)
        ref = float(np.median(np.abs(e)))
        for guess in (0.0, ref, 1.01 * ref, 0.99 * ref, 1.5 * ref, 0.5 * ref):
            assert _median_abs(e, guess) == ref
