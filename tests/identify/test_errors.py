"""Not identifiable is a clear error; no wind fits a_psi alone and says so."""

from __future__ import annotations

import numpy as np
import pytest

from sttlog.errors import IdentificationError, InputError
from sttlog.identify import identify

from .logs import sim, straight_log, with_columns


def test_constant_deflection_is_refused_with_the_reason():
    with pytest.raises(IdentificationError, match="delta_r is constant"):
        identify(straight_log(3000, delta=0.02))


def test_a_log_of_a_few_samples_is_refused_as_too_few():
    with pytest.raises(IdentificationError, match="too few samples"):
        identify(straight_log(40))


def test_a_log_mostly_missing_the_deflection_is_refused_as_too_few():
    log = sim(0).flightlog()
    d = log.table["delta_r"].to_numpy().copy()
    d[60:] = np.nan
    with pytest.raises(IdentificationError, match="too few samples"):
        identify(with_columns(log, delta_r=d))


def test_no_quasi_steady_samples_is_refused_and_names_the_threshold():
    with pytest.raises(IdentificationError, match="quasi-steady"):
        identify(sim(0).flightlog(), quasi_steady_rate=1e-6)


def test_without_wind_and_ground_velocity_a_psi_is_fitted_alone_and_the_warning_says_why():
    # no wind topic and no ground velocity: neither beta nor the flight's own wind exists
    res = sim(4)
    ident = identify(with_columns(res.flightlog(), wx=np.nan, wy=np.nan, vx=np.nan, vy=np.nan))
    assert ident.flight_wind is None and ident.wind_source is None
    assert ident.a_beta is None
    assert ident.beta_hat is None
    assert ident.a_psi.value == pytest.approx(res.config.model.a_psi, rel=0.02)
    assert any("no wind" in w and "a_psi was fitted alone" in w for w in ident.warnings)
    js = ident.to_json()
    assert js["a_beta"] is None and js["a_psi"]["n"] == ident.a_psi.n


def test_invalid_delta_max_argument_is_an_input_error():
    with pytest.raises(InputError, match="delta_max"):
        identify(sim(0).flightlog(), delta_max=-1.0)


def test_strong_wind_is_warned_about():
    res = sim(2, wind=(12.0, -5.0), gust_std=0.0)
    ident = identify(res.flightlog())
    assert any("near the airspeed" in w for w in ident.warnings)


def test_low_excitation_is_warned_about():
    res = sim(6, excitation=0.0)
    log = res.flightlog()
    # keep only a straight, gently corrected stretch: small deflections only
    small = np.abs(log.table["delta_r"].to_numpy()) < 0.05
    d = np.where(small, log.table["delta_r"].to_numpy(), np.nan)
    ident = identify(with_columns(log, delta_r=d), delta_max=0.35)
    low = [w for w in ident.warnings if "low excitation" in w]
    assert any("% of delta_max" in w for w in low)
    assert any("times their noise" in w for w in low)
    assert any(w.startswith("gaps") for w in ident.warnings)


def test_saturation_is_warned_about_only_when_the_surface_sits_at_its_limit():
    hard = identify(sim(1, excitation=2.0).flightlog())
    assert any(w.startswith("saturation") for w in hard.warnings)
    normal = identify(sim(1).flightlog())
    assert not any(w.startswith("saturation") for w in normal.warnings)


def test_deflections_beyond_a_given_delta_max_are_warned_about():
    ident = identify(sim(1).flightlog(), delta_max=0.2)
    assert any("beyond delta_max = 0.2 rad (argument)" in w for w in ident.warnings)


def test_without_velocity_or_airspeed_a_psi_still_comes_and_v_is_unknown():
    res = sim(1)
    log = with_columns(res.flightlog(), vx=np.nan, vy=np.nan, airspeed=np.nan)
    ident = identify(log)
    assert ident.a_psi.value == pytest.approx(res.config.model.a_psi, rel=0.02)
    assert ident.a_beta is None
    js = ident.to_json()
    assert js["airspeed"] is None and js["rho"] is None
    assert any("V and rho are unknown" in w for w in ident.warnings)
