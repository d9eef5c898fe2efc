"""The fit and lag building blocks on signals with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sttlog.identify.fit import fit_line, hac_maxlags
from sttlog.identify.lag import apply_lag, estimate_lag, noise_gain
from sttlog.identify.select import white_noise_std


def _ar1(rng: np.random.Generator, n: int, phi: float, sigma: float) -> np.ndarray:
    e = rng.standard_normal(n) * sigma * math.sqrt(1 - phi**2)
    out = np.empty(n)
    out[0] = rng.standard_normal() * sigma
    for k in range(1, n):
        out[k] = phi * out[k - 1] + e[k]
    return out


def test_hac_intervals_cover_under_autocorrelated_noise_where_plain_ols_would_not():
    rng = np.random.default_rng(1)
    n, slope = 1500, 1.3
    covered = 0
    ratios = []
    for _ in range(60):
        # a slowly varying regressor (held levels) and AR(1) errors, as in a flight log
        x = np.repeat(rng.uniform(-0.3, 0.3, n // 50), 50)
        e = _ar1(rng, n, 0.9, 0.02)
        f = fit_line(x, slope * x + 0.01 + e)
        covered += f.slope_ci95[0] <= slope <= f.slope_ci95[1]
        naive_half = 1.96 * 0.02 / (np.std(x) * math.sqrt(n))
        ratios.append((f.slope_ci95[1] - f.slope_ci95[0]) / 2 / naive_half)
    assert covered >= 54  # 90% of 60 for a nominal 95% interval
    assert np.median(ratios) > 2.0  # HAC widens the naive interval a lot at phi = 0.9


def test_hac_bandwidth_grows_with_residual_correlation():
    rng = np.random.default_rng(2)
    white, _ = hac_maxlags(rng.standard_normal(3000))
    corr, rho = hac_maxlags(_ar1(rng, 3000, 0.95, 1.0))
    assert rho == pytest.approx(0.95, abs=0.03)
    assert corr > 3 * white


def test_delay_shifts_by_a_fraction_of_a_sample():
    dt = 0.02
    t = np.arange(200) * dt
    out = apply_lag(2.0 * t, dt, 0.013, "delay")
    assert np.allclose(out[10:], 2.0 * (t[10:] - 0.013))


def test_first_order_lag_matches_the_analytic_step_response():
    dt, tau = 0.02, 0.1
    u = np.r_[np.zeros(10), np.ones(200)]
    y = apply_lag(u, dt, tau, "first-order")
    # first-order hold: the step is a ramp over one sample from t = 9 dt to 10 dt
    t = (np.arange(u.size) - 10) * dt
    ramp_end = 1.0 - tau / dt * (1 - math.exp(-dt / tau))
    expected = np.where(t >= 0, 1.0 - (1.0 - ramp_end) * np.exp(-t / tau), 0.0)
    assert np.allclose(y[10:], expected[10:], atol=1e-12)


def test_noise_gain_is_the_variance_ratio_of_filtered_white_noise():
    rng = np.random.default_rng(3)
    e = rng.standard_normal(200_000)
    for model in ("delay", "first-order"):
        g = noise_gain(0.02, 0.05, model)
        assert np.nanvar(apply_lag(e, 0.02, 0.05, model)) == pytest.approx(g, rel=0.02)


def test_white_noise_std_ignores_steps_of_the_signal():
    rng = np.random.default_rng(4)
    x = np.repeat(rng.uniform(-0.3, 0.3, 100), 60) + 0.005 * rng.standard_normal(6000)
    assert white_noise_std(x) == pytest.approx(0.005, rel=0.1)


def test_lag_scan_finds_a_sub_sample_pure_delay():
    rng = np.random.default_rng(5)
    dt, true_lag = 0.02, 0.047
    n = 6000
    cmd = np.repeat(rng.uniform(-0.3, 0.3, n // 100), 100)
    cmd = apply_lag(cmd, dt, 0.05, "first-order")  # smooth, so a pure delay is distinct
    surface = apply_lag(cmd, dt, true_lag, "delay")
    r = 1.1 * surface + 0.005 * rng.standard_normal(n)
    est = estimate_lag(cmd, r, dt)
    assert est.model == "delay"
    assert est.lag_s == pytest.approx(true_lag, abs=0.003)
    assert est.r2 > est.r2_zero
