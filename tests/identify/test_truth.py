"""Identification recovers the simulated truth, and its 95% intervals cover it honestly."""

from __future__ import annotations

import numpy as np
import pytest

from sttlog.identify import identify

from .logs import commanded_log, sim, with_columns

SEEDS = range(20)


@pytest.fixture(scope="module")
def twenty_flights():
    """(truth model, Identification) for 20 noise seeds of the default simulated flight."""
    out = []
    for seed in SEEDS:
        res = sim(seed)
        out.append((res.config.model, identify(res.flightlog())))
    return out


def test_coefficients_are_within_2_and_5_percent_on_every_seed(twenty_flights):
    for truth, ident in twenty_flights:
        assert ident.a_psi.value == pytest.approx(truth.a_psi, rel=0.02)
        assert ident.a_beta is not None
        assert ident.a_beta.value == pytest.approx(truth.a_beta, rel=0.05)


@pytest.mark.parametrize("name", ["a_psi", "a_beta"])
def test_95_percent_intervals_cover_the_truth_in_at_least_17_of_20_seeds(twenty_flights, name):
    covered = 0
    for truth, ident in twenty_flights:
        lo, hi = getattr(ident, name).ci95
        assert lo < getattr(ident, name).value < hi
        covered += lo <= getattr(truth, name) <= hi
    assert covered >= 17, f"{name}: the interval covered the truth in only {covered} of 20 seeds"


def test_intervals_are_not_made_honest_by_being_huge(twenty_flights):
    # Coverage is only meaningful if the intervals are tight: under 1% / 2% half-width here.
    for truth, ident in twenty_flights:
        lo, hi = ident.a_psi.ci95
        assert (hi - lo) / 2 < 0.01 * abs(truth.a_psi)
        lo, hi = ident.a_beta.ci95
        assert (hi - lo) / 2 < 0.02 * abs(truth.a_beta)


def test_derived_figures_follow_the_identified_coefficients(twenty_flights):
    truth, ident = twenty_flights[0]
    assert ident.airspeed == pytest.approx(truth.airspeed, rel=0.01)
    assert ident.rho == pytest.approx(
        ident.airspeed / (abs(ident.a_psi.value) * ident.delta_max), rel=1e-12
    )
    assert ident.beta_hat == pytest.approx(-ident.a_beta.value * ident.delta_max, rel=1e-12)
    # No delta_max given: the observed 99.5th percentile, which sits near the saturation limit.
    assert ident.delta_max_source.startswith("observed")
    assert ident.delta_max == pytest.approx(truth.delta_max, rel=0.05)
    assert ident.trim["psi_dot"] == pytest.approx(0.0, abs=0.005)


def test_a_given_delta_max_is_used_and_named_as_the_argument():
    res = sim(3)
    ident = identify(res.flightlog(), delta_max=0.3)
    assert ident.delta_max == 0.3
    assert ident.delta_max_source == "argument"
    assert ident.rho == pytest.approx(ident.airspeed / (ident.a_psi.value * 0.3))


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4])
def test_a_0p1_s_actuator_lag_is_found_within_0p02_s_and_the_bounds_still_hold(seed):
    res = sim(seed, lag_tau=0.1)
    ident = identify(commanded_log(res, seed))
    assert ident.lag_s == pytest.approx(0.1, abs=0.02)
    truth = res.config.model
    assert ident.a_psi.value == pytest.approx(truth.a_psi, rel=0.02)
    assert ident.a_beta.value == pytest.approx(truth.a_beta, rel=0.05)


def test_ignoring_the_lag_would_bias_the_fit_so_the_lag_matters():
    # Control for the lag test: forcing zero lag on the commanded log fits worse.
    res = sim(7, lag_tau=0.1)
    log = commanded_log(res, 7)
    lagged = identify(log)
    unlagged = identify(log, lag_s=0.0)
    assert lagged.a_psi.rmse < 0.8 * unlagged.a_psi.rmse


def test_surface_deflection_log_shows_no_lag():
    # The simulator's delta_r is the surface itself (after its lag): nothing to find.
    ident = identify(sim(5).flightlog())
    assert ident.lag_s < 0.01


def test_yaw_rate_from_the_heading_when_no_gyro_is_logged():
    res = sim(11)
    ident = identify(with_columns(res.flightlog(), r=np.nan))
    assert ident.psi_dot_source == "SG derivative of psi"
    assert ident.a_psi.value == pytest.approx(res.config.model.a_psi, rel=0.02)
    lo, hi = ident.a_psi.ci95
    assert hi - lo > 0.0


def test_robust_fit_flags_injected_outliers():
    res = sim(12)
    log = res.flightlog()
    r = log.table["r"].to_numpy().copy()
    rng = np.random.default_rng(0)
    spikes = rng.choice(len(r), size=len(r) // 50, replace=False)
    r[spikes] += rng.choice([-1.0, 1.0], size=spikes.size) * 0.5  # 0.5 rad/s glitches
    ident = identify(with_columns(log, r=r))
    # most spikes land in quasi-steady samples and must be flagged
    assert ident.a_psi.n_outliers >= 0.5 * spikes.size
    assert abs(ident.a_psi.robust_value - 1.2) < abs(ident.a_psi.value - 1.2) + 1e-3
    assert any("outliers" in w for w in ident.warnings)
