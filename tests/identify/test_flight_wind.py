"""The flight's own wind: wind, a_beta and V fitted jointly from a log without a wind topic.

Truth: the simulator's. The wind a flight "had" is the mean of the true wind (gusts and
all) over the samples the fit used; the configured constant wind is checked too, looser,
since 0.3 m/s gusts with an 8 s correlation time move a 120 s mean by ~0.1 m/s.
"""

from __future__ import annotations

import numpy as np
import pytest

from sttlog.identify import identify
from sttlog.identify.bands import fit_bands
from sttlog.identify.wind import window_spans
from sttlog.report.identification import report_sections

from .logs import sim

SEEDS = range(20)


def _flight_mean(res, fw) -> tuple[float, float]:
    rows = fw.arrays.rows[fw.arrays.fitted]
    return float(res.truth.wx[rows].mean()), float(res.truth.wy[rows].mean())


@pytest.fixture(scope="module")
def no_wind_topic():
    """(SimResult, Identification) for 20 seeds of the default flight, wind topic left out
    (the surface is logged, so no lag to scan: lag_s = 0)."""
    return [(sim(s), identify(sim(s).flightlog(wind=False), lag_s=0.0)) for s in SEEDS]


@pytest.mark.slow
def test_without_a_wind_topic_the_coefficients_and_the_wind_are_recovered(no_wind_topic):
    for res, ident in no_wind_topic:
        truth = res.config.model
        fw = ident.flight_wind
        assert fw is not None and ident.wind_source == "flight"
        assert ident.a_beta is fw.a_beta
        assert ident.a_psi.value == pytest.approx(truth.a_psi, rel=0.02)
        assert ident.a_beta.value == pytest.approx(truth.a_beta, rel=0.05)
        mean = _flight_mean(res, fw)
        assert abs(fw.wind.north - mean[0]) < 0.3 and abs(fw.wind.east - mean[1]) < 0.3
        assert abs(fw.wind.north - res.config.wind[0]) < 0.45
        assert abs(fw.wind.east - res.config.wind[1]) < 0.45


@pytest.mark.slow
def test_the_95_percent_intervals_cover_the_truth_in_at_least_17_of_20_seeds(no_wind_topic):
    covered = {"north": 0, "east": 0, "a_beta": 0}
    half_wind, half_beta = [], []
    for res, ident in no_wind_topic:
        fw = ident.flight_wind
        mean = _flight_mean(res, fw)
        (nlo, nhi), (elo, ehi) = fw.wind.ci95
        covered["north"] += nlo <= mean[0] <= nhi
        covered["east"] += elo <= mean[1] <= ehi
        lo, hi = ident.a_beta.ci95
        covered["a_beta"] += lo <= res.config.model.a_beta <= hi
        half_wind += [(nhi - nlo) / 2, (ehi - elo) / 2]
        half_beta.append((hi - lo) / 2 / abs(res.config.model.a_beta))
    assert min(covered.values()) >= 17, covered
    # honest by being tight, not huge: median half-widths under 0.25 m/s and 4%
    assert np.median(half_wind) < 0.25 and np.median(half_beta) < 0.04
    assert max(half_wind) < 0.5 and max(half_beta) < 0.1


def test_coefficients_json_carries_the_wind_estimate_with_its_intervals(no_wind_topic):
    _, ident = no_wind_topic[0]
    js = ident.to_json()["wind_estimate"]
    assert js["source"] == "flight"
    for comp, v in (("north", ident.flight_wind.wind.north),
                    ("east", ident.flight_wind.wind.east)):
        assert js[comp]["value"] == pytest.approx(v)
        lo, hi = js[comp]["ci95"]
        assert lo < v < hi
    assert js["flight"]["airspeed"]["source"] == "logged"
    assert len(js["flight"]["windows"]) == len(ident.flight_wind.windows) >= 10


def test_without_airspeed_either_the_airspeed_is_fitted_too():
    for seed in (0, 1, 2):
        res = sim(seed)
        ident = identify(res.flightlog(wind=False, airspeed=False), lag_s=0.0)
        fw = ident.flight_wind
        assert fw.airspeed_source == "fitted"
        assert ident.airspeed == fw.airspeed == pytest.approx(18.0, rel=0.01)
        lo, hi = fw.airspeed_ci95
        assert lo < fw.airspeed < hi and hi - lo < 0.5
        assert ident.a_beta.value == pytest.approx(-0.8, rel=0.06)
        mean = _flight_mean(res, fw)
        assert abs(fw.wind.north - mean[0]) < 0.3 and abs(fw.wind.east - mean[1]) < 0.3
        assert ident.rho == pytest.approx(fw.airspeed / (ident.a_psi.value * ident.delta_max))


@pytest.mark.slow
def test_with_both_the_flight_and_the_logged_wind_agree_and_the_report_shows_both():
    agree = 0
    for seed in (3, 4, 5, 6):
        log = sim(seed).flightlog()
        ident = identify(log, lag_s=0.0)
        assert ident.wind_source == "both"
        fw, lw = ident.flight_wind.wind, ident.logged_wind
        for c in (0, 1):  # each estimate inside the other's interval, or very close
            assert lw.ci95[c][0] - 0.05 <= fw.value[c] <= lw.ci95[c][1] + 0.05 or \
                fw.ci95[c][0] <= lw.value[c] <= fw.ci95[c][1]
        agree += ident.wind_comparison.agree
        js = ident.to_json()["wind_estimate"]
        assert js["source"] == "both" and js["north"]["value"] == pytest.approx(lw.north)
        assert {"flight", "logged", "difference"} <= set(js)
    assert agree >= 3
    parts = report_sections(ident, log)
    wind = next(s for s in parts.sections if s.id == "wind")
    assert "flight&#39;s own (fitted)" in wind.html or "flight's own (fitted)" in wind.html
    assert "logged (autopilot)" in wind.html
    assert f"{fw.north:.3f}" in wind.html and f"{lw.north:.3f}" in wind.html
    assert "wind_history" in parts.figures


def test_a_straight_flight_cannot_separate_the_wind_and_says_why():
    res = sim(0)
    log = res.flightlog(wind=False)
    tab = log.table.copy()
    tab["psi"] = 0.3 + 0.001 * np.sin(tab["t"].to_numpy())  # heading that never swings
    from sttlog.flightlog import FlightLog

    ident = identify(FlightLog(tab, log.waypoints, log.read), lag_s=0.0)
    assert ident.flight_wind is None and ident.a_beta is None
    assert any("heading hardly changes" in w for w in ident.warnings)


def test_windows_hold_enough_fitted_samples():
    t = np.arange(0.0, 60.0, 0.02)
    fitted = np.ones(t.size, dtype=bool)
    fitted[(t > 20) & (t < 29.5)] = False  # a window of transients only
    spans = window_spans(t, fitted, 10.0)
    assert spans[0][0] == 0.0 and spans[-1][1] == np.inf
    for a, b in spans:
        assert int((fitted & (t >= a) & (t < b)).sum()) >= 50
    assert len(spans) == 5  # the empty window merged into its neighbour


def _band_data(proportional: bool, seed: int = 0):
    rng = np.random.default_rng(seed)
    n = 3000
    v = np.where(np.arange(n) % 1000 < 500, 15.0, 21.0) + 0.1 * rng.standard_normal(n)
    d = np.repeat(rng.uniform(-0.3, 0.3, n // 50), 50)
    a_psi = 1.2 * v / 18.0 if proportional else np.full(n, 1.2)
    psi_dot = a_psi * d + 0.01 * rng.standard_normal(n)
    return v, d, psi_dot


@pytest.mark.parametrize("proportional", [True, False])
def test_airspeed_bands_tell_a_psi_proportional_to_v_from_a_constant(proportional):
    v, d, psi_dot = _band_data(proportional)
    bands = fit_bands(v, d, psi_dot, None, np.ones(v.size, dtype=bool))
    assert bands is not None and len(bands.bands) == 3
    assert bands.proportional_better is proportional
    slow, fast = bands.bands[0], bands.bands[-1]
    if proportional:
        assert slow.a_psi[0] == pytest.approx(1.2 * 15 / 18, rel=0.02)
        assert fast.a_psi[0] == pytest.approx(1.2 * 21 / 18, rel=0.02)
        assert bands.p_constant < 0.01 and bands.k == pytest.approx(1.2 / 18, rel=0.02)
    else:
        assert slow.a_psi[0] == pytest.approx(fast.a_psi[0], rel=0.02)
        assert bands.p_proportional < 0.01
    assert "a_psi" in bands.verdict


def test_no_bands_when_the_airspeed_hardly_varies():
    v, d, psi_dot = _band_data(False)
    assert fit_bands(np.full(v.size, 18.0), d, psi_dot, None, np.ones(v.size, bool)) is None
