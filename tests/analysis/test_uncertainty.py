"""The 95 % intervals of the optimal time and the time lost (sttlog.analysis.uncertainty).

References: the simulator's truth (its coefficients and its wind over each leg) for the
coverage; the scalar planner for the batch planner; textbook long-run variances for the
wind's covariance; a Monte Carlo of regressions for the slopes' correlation.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sttlog.analysis.pipeline import AnalyzeOptions, Coefficients, analyze
from sttlog.analysis.tables import leg_rows
from sttlog.analysis.uncertainty import solve_cases
from sttlog.identify.joint import slope_correlation
from sttlog.identify.wind import logged_mean
from sttlog.model import VehicleModel
from sttlog.planning.fast import plan_fast, solve_batch_models
from sttlog.planning.random_cases import PAPER_MODEL, eq83_cases
from sttlog.sim import SimConfig, simulate


def _mean_cov(w: np.ndarray) -> np.ndarray:
    """The HAC covariance of the mean wind that a leg's Monte Carlo draws from."""
    n = len(w)
    return np.array(logged_mean(np.zeros(n), w[:, 0], w[:, 1], np.arange(n), n).cov)


#: Short missions: 3 waypoints, 2 legs of ~320 m (~40 s flights at 25 Hz).
MISSION = ((0.0, 0.0), (300.0, 100.0), (350.0, 420.0))


def _short(seed: int) -> SimConfig:
    return SimConfig(seed=seed, waypoints=MISSION, rate_hz=25.0, sim_hz=100.0,
                     wind_rate_hz=5.0)


@pytest.mark.slow
def test_the_true_optimal_time_lies_in_the_95_percent_interval_on_90_percent_of_legs():
    inside, rel_width = [], []
    for seed in range(20):
        sim = simulate(_short(seed))
        a = analyze(sim.flightlog(), AnalyzeOptions(rigorous=False, dubins=False,
                                                    uncertainty_draws=400))
        assert a.uncertainty is not None
        assert set(a.uncertainty.varied) == {"a_psi", "a_beta", "delta_max", "wind"}
        for r, li in zip(a.results, a.uncertainty.legs, strict=True):
            rows = slice(r.leg.row_start, r.leg.row_end + 1)
            true_wind = (sim.truth.wx[rows].mean(), sim.truth.wy[rows].mean())
            truth = plan_fast(r.leg.start, r.leg.end, true_wind, sim.config.model).time_s
            assert li.optimal_time_ci95 is not None
            lo, hi = li.optimal_time_ci95
            inside.append(lo <= truth <= hi)
            rel_width.append((hi - lo) / truth)
    assert len(inside) >= 36
    assert np.mean(inside) >= 0.9
    # and not by being vague: the intervals are a few tenths of a percent of the time
    assert np.median(rel_width) < 0.02


@pytest.fixture(scope="module")
def analysed():
    sim = simulate(_short(7))
    return sim, analyze(sim.flightlog(), AnalyzeOptions(rigorous=False, dubins=False,
                                                        uncertainty_draws=300))


def test_legs_json_intervals_hold_the_point_values_and_mirror_each_other(analysed):
    _, a = analysed
    rows = leg_rows(a)
    assert rows
    for row in rows:
        lo, hi = row["optimal_time_ci95"]
        assert lo < row["fast_time_s"] < hi
        llo, lhi = row["time_lost_ci95"]
        assert llo == pytest.approx(row["flown_time_s"] - hi, abs=1e-9)
        assert lhi == pytest.approx(row["flown_time_s"] - lo, abs=1e-9)
        assert llo < row["time_lost_s"] < lhi
    u = a.uncertainty
    assert u is not None and u.time_lost_total_ci95 is not None
    total = a.leg_summary.time_lost_total_s
    assert u.time_lost_total_ci95[0] < total < u.time_lost_total_ci95[1]


def test_the_band_paths_join_the_leg_states_under_their_drawn_model(analysed):
    _, a = analysed
    u = a.uncertainty
    assert u is not None
    for k, r in enumerate(a.results):
        band = u.band(k)
        assert len(band) == 20
        times = [p.time_s for p in band]
        assert len(set(times)) == 20  # each a different draw
        for p in band:
            end = p.sample(rate_hz=50.0).iloc[-1]
            assert math.hypot(end.x - r.leg.end[0], end.y - r.leg.end[1]) < 0.05


def test_given_coefficients_are_exact_and_only_the_wind_is_drawn(analysed):
    sim, _ = analysed
    m = sim.config.model
    given = Coefficients(a_psi=m.a_psi, a_beta=m.a_beta, delta_max=m.delta_max)
    a = analyze(sim.flightlog(), AnalyzeOptions(rigorous=False, dubins=False,
                                                coefficients=given, uncertainty_draws=200))
    u = a.uncertainty
    assert u is not None and u.varied == ("wind",)
    assert np.all(u.models[:, 1:] == [m.a_psi, m.a_beta, m.delta_max])
    no_wind = analyze(sim.flightlog(), AnalyzeOptions(
        rigorous=False, dubins=False, coefficients=given, uncertainty_draws=0))
    assert no_wind.uncertainty is None
    assert all(r["optimal_time_ci95"] is None for r in leg_rows(no_wind))


def test_the_batch_planner_with_a_model_per_case_matches_the_scalar_planner():
    rng = np.random.default_rng(5)
    n = 60
    cases = np.column_stack([
        rng.uniform(-50, 50, n), rng.uniform(-50, 50, n), rng.uniform(-3, 3, n),
        rng.uniform(100, 400, n), rng.uniform(-300, 300, n), rng.uniform(-3, 3, n),
        rng.uniform(-4, 4, n), rng.uniform(-4, 4, n)])
    models = [VehicleModel(rng.uniform(15, 22), rng.uniform(0.8, 1.6) * rng.choice([-1, 1]),
                           rng.uniform(-1.0, 0.0), rng.uniform(0.25, 0.4)) for _ in range(n)]
    full = np.column_stack([cases, [[m.airspeed, m.turn_rate, m.kink] for m in models]])
    full = np.vstack([full, [*cases[0, :6], 30.0, 0.0, 18.0, 0.4, 0.0]])  # |w| > V
    out = solve_batch_models(full)
    for i, m in enumerate(models):
        c = cases[i]
        want = plan_fast(c[:3], c[3:6], c[6:8], m).time_s
        assert out[i, 1] == pytest.approx(want, rel=1e-12)
    assert out[-1, 0] == -1 and math.isinf(out[-1, 1])


def test_the_mean_winds_covariance_is_the_long_run_variance_over_n():
    rng = np.random.default_rng(1)
    n, sd = 4000, 0.3
    white = rng.normal(0.0, sd, (n, 2))
    c = _mean_cov(white)
    assert c[0, 0] == pytest.approx(sd**2 / n, rel=0.2)
    assert abs(c[0, 1]) < 0.2 * sd**2 / n
    # AR(1), phi = 0.9: the long-run variance is sd^2 (1 + phi) / (1 - phi) = 19 sd^2
    phi = 0.9
    e = rng.normal(0.0, sd * math.sqrt(1 - phi**2), (n, 2))
    ar = np.zeros((n, 2))
    for k in range(1, n):
        ar[k] = phi * ar[k - 1] + e[k]
    c = _mean_cov(ar)
    assert c[0, 0] == pytest.approx(19.0 * sd**2 / n, rel=0.3)
    assert c[0, 0] > 10.0 * np.var(ar[:, 0]) / n  # far more than the naive std^2 / n


def test_the_stacked_hac_correlation_of_two_slopes_matches_a_monte_carlo():
    rng = np.random.default_rng(2)
    rho, n = -0.6, 400
    est, s1, s2 = [], [], []
    cov = [[1.0, rho], [rho, 1.0]]
    for _ in range(400):
        x = rng.normal(0.0, 1.0, n)
        e = rng.multivariate_normal([0.0, 0.0], cov, n)
        y1, y2 = 1.2 * x + 0.1 * e[:, 0], -0.8 * x + 0.05 * e[:, 1]
        s1.append(np.polyfit(x, y1, 1)[0])
        s2.append(np.polyfit(x, y2, 1)[0])
        if len(est) < 20:
            est.append(slope_correlation(x, y1, y2, lags=4))
    empirical = np.corrcoef(s1, s2)[0, 1]
    assert empirical == pytest.approx(rho, abs=0.1)
    assert np.mean(est) == pytest.approx(empirical, abs=0.1)


def test_the_report_shows_the_intervals_and_the_wind_beside_the_speeds(analysed):
    import base64
    import re

    from sttlog.report.analysis import LEGS_HEAD, _legs_table, speeds_svg, uncertainty_text

    _, a = analysed
    rows = leg_rows(a)
    cells = _legs_table(rows)
    i_opt, i_lost = LEGS_HEAD.index("optimal 95 % (s)"), LEGS_HEAD.index("time lost 95 % (s)")
    for row, line in zip(rows, cells, strict=True):
        assert line[i_opt] == "{:.2f} to {:.2f}".format(*row["optimal_time_ci95"])
        assert line[i_lost] == "{:.2f} to {:.2f}".format(*row["time_lost_ci95"])
    u = a.uncertainty
    text = uncertainty_text(a)
    assert f"{u.n_draws} Monte Carlo draws of a_psi, a_beta, delta_max, wind" in text
    assert f"= {u.coefficients.corr_psi_beta:+.2f}" in text
    assert "Total time lost 95 %: {:.2f} to {:.2f} s.".format(*u.time_lost_total_ci95) in text
    svg = speeds_svg(a)
    assert svg.startswith("<svg") and svg.count("leg mean wind") == 1
    png = re.search(r'href="data:image/png;base64,([^"]+)"', svg).group(1)  # wind direction
    assert base64.b64decode(png).startswith(b"\x89PNG")


def test_the_threaded_batch_planner_gives_the_same_plans_for_any_number_of_threads():
    m = PAPER_MODEL
    cases = eq83_cases(7000, seed=9)
    full = np.column_stack([cases, np.tile([m.airspeed, m.turn_rate, m.kink],
                                           (len(cases), 1))])
    one = solve_cases(full, workers=1)
    assert np.array_equal(one, solve_batch_models(full))
    assert np.array_equal(solve_cases(full, workers=3), one)  # 3 chunks of ~2333 cases
