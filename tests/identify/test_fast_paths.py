"""The compiled and closed-form paths of identification agree with the direct computations
they replace: statsmodels' OLS-HAC and Huber RLM, the lag scan's apply_lag + line_r2, the
HAC sums by FFT, the delta_max bootstrap on the full (replications x n) array."""

from __future__ import annotations

import math

import numpy as np
import pytest
import statsmodels.api as sm

from sttlog.identify import hac
from sttlog.identify.fit import fit_line
from sttlog.identify.joint import BOOT_REPS, delta_max_stderr
from sttlog.identify.lag import LAG_MODELS, apply_lag, estimate_lag, line_r2, noise_gain
from sttlog.identify.regressors import segments


def _line_data(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    x = np.repeat(rng.uniform(-0.3, 0.3, n // 40 + 1), 40)[:n]
    e = np.convolve(rng.standard_t(3, n + 30), np.ones(30) / 6.0, "valid")[:n]
    y = 1.2 * x + 0.01 + 0.05 * e
    y[::97] += 1.5  # outliers for the robust fit
    return x, y


@pytest.mark.parametrize("n", [400, 30_000])  # both HAC paths: prefix sums and FFT
def test_fit_line_is_statsmodels_ols_hac_and_huber_rlm(n):
    x, y = _line_data(n, seed=n)
    f = fit_line(x, y)
    X = sm.add_constant(x)
    ols = sm.OLS(y, X).fit(cov_type="HAC", cov_kwds={"maxlags": f.maxlags}, use_t=True)
    rlm = sm.RLM(y, X, M=sm.robust.norms.HuberT(t=1.345)).fit()
    ci, rci = np.asarray(ols.conf_int(0.05)), np.asarray(rlm.conf_int(0.05))
    assert (f.intercept, f.slope) == pytest.approx(tuple(ols.params), rel=1e-10, abs=1e-12)
    assert f.slope_ci95 == pytest.approx(tuple(ci[1]), rel=1e-9)
    assert f.intercept_ci95 == pytest.approx(tuple(ci[0]), rel=1e-9, abs=1e-12)
    assert f.slope_se == pytest.approx(float(ols.bse[1]), rel=1e-9)
    assert np.allclose(f.cov, ols.cov_params(), rtol=1e-9, atol=1e-15)
    assert f.r2 == pytest.approx(float(ols.rsquared), rel=1e-10)
    assert (f.robust_intercept, f.robust_slope) == pytest.approx(tuple(rlm.params), rel=1e-9,
                                                                 abs=1e-12)
    assert f.robust_slope_ci95 == pytest.approx(tuple(rci[1]), rel=1e-8)
    outl = np.abs(rlm.resid) > 4.0 * rlm.scale
    assert f.outliers.sum() == outl.sum() > 0


def test_lag_scan_is_line_r2_of_apply_lag_on_every_lag():
    rng = np.random.default_rng(5)
    n, dt = 6000, 0.02
    u = np.repeat(rng.uniform(-0.3, 0.3, n // 60), 60) + rng.normal(0.0, 0.003, n)
    y = 1.1 * apply_lag(u, dt, 0.12, "first-order") + rng.normal(0.0, 0.01, n)
    u[1000:1013] = np.nan  # two runs: each starts its own filter
    y[::41] = np.nan
    est = estimate_lag(u, y, dt, noise_var=0.003**2)
    assert est.model == "first-order" and est.lag_s == pytest.approx(0.12, abs=0.01)
    for model in LAG_MODELS:
        ref = np.array([line_r2(_lagged(u, dt, float(L), model), y,
                                0.003**2 * noise_gain(dt, float(L), model))
                        for L in est.grid_s])
        assert np.allclose(est.curves[model], ref, rtol=0.0, atol=1e-12)


def _lagged(u: np.ndarray, dt: float, lag_s: float, model: str) -> np.ndarray:
    """apply_lag, except that a delay of a whole number of samples (up to rounding) is that
    exact shift: numpy's interp at ``i - 13.999999999999998`` would drop a run's first
    valid sample, a rounding artefact the compiled scan does not have."""
    k = round(lag_s / dt)
    if model != "delay" or abs(lag_s / dt - k) > 1e-9 or k == 0:
        return apply_lag(u, dt, lag_s, model)
    out = np.full_like(u, np.nan)
    for i0, i1 in segments(np.isfinite(u)):
        out[i0 + k : i1] = u[i0 : i1 - k]
    return out


@pytest.mark.parametrize(("n", "lags"), [(300, 12), (300, 400), (5, 3), (50_000, 40)])
def test_long_run_sum_is_the_bartlett_smoothed_sum(n, lags):
    rng = np.random.default_rng(n + lags)
    v = rng.normal(size=(n, 2)) + 2.0
    rows = np.sort(rng.choice(2 * n, n, replace=False))
    got = hac.long_run_sum(v, rows, 2 * n, lags)
    full = hac.scatter_rows(v, rows - rows.min(), int(rows.max() - rows.min()) + 1)
    ref = full.T @ hac.smooth(full, lags)
    assert np.allclose(got, 0.5 * (ref + ref.T), rtol=1e-10, atol=1e-9)


@pytest.mark.parametrize(("n", "held"), [(300, False), (20_000, False), (20_000, True)])
def test_delta_max_bootstrap_is_the_whole_resample_percentile(n, held):
    # held: the surface at its stop for 5 % of the samples (ties at the 99th percentile,
    # which the prefilter must keep)
    rng = np.random.default_rng(n)
    d = np.clip(rng.normal(0.0, 0.2, n), -0.3, 0.3) + rng.normal(0.0, 0.003, n)
    if held:
        d = np.clip(rng.normal(0.0, 0.18, n), -0.3, 0.3)
        assert np.mean(np.abs(d) == 0.3) > 0.02
    d[::97] = np.nan
    got = delta_max_stderr(d, 0.02, 0.003, seed=4)
    a = np.abs(d)
    a = a[np.isfinite(a)]
    block = 5  # 0.1 s at 50 Hz
    n_blocks = math.ceil(a.size / block)
    draw = np.random.default_rng(4)
    reps = []
    for _ in range(BOOT_REPS):
        starts = draw.integers(0, a.size - block + 1, size=n_blocks)
        idx = (starts[:, None] + np.arange(block)).ravel()[: a.size]
        reps.append(np.percentile(a[idx], 99.5))
    ref = math.sqrt(float(np.var(reps, ddof=1)) + 0.003**2)
    assert got == pytest.approx(ref, rel=1e-12)
