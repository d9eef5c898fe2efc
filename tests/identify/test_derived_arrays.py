"""What the identification no longer holds but derives when asked equals what its fits used.

``FitData`` keeps the full-length series only (each fit's rows, x, y and residuals and the
deflection rate are formed again), ``LinearFit`` no samples, and ``WindArrays`` the signals
and theta instead of the instantaneous wind e and de/dtheta (formed again by every segment
mean). Each derivation is checked against the plain numpy computation of the same thing.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sttlog.identify import identify
from sttlog.identify.fit import fit_line, ols
from sttlog.identify.hac import long_run_sum
from sttlog.identify.select import quasi_steady
from sttlog.identify.windstats import RowSpan, _moments, span_of

from .logs import sim


def test_a_fits_residuals_are_the_ones_it_was_made_with():
    rng = np.random.default_rng(3)
    for n in (12, 1_000, 50_001):
        x = rng.normal(0.0, 0.1, n)
        y = 2.5 * x + 0.01 + 0.02 * rng.standard_normal(n)
        fit = fit_line(x, y)
        want = ols(y, np.column_stack([np.ones_like(x), x])).resid
        np.testing.assert_array_equal(fit.residuals(x, y), want)
        assert fit.rmse == math.sqrt(float(np.mean(want**2)))
        np.testing.assert_allclose(fit.residuals(x, y), y - (fit.intercept + fit.slope * x),
                                   rtol=0, atol=1e-15)


@pytest.fixture(scope="module")
def idents():
    """The default flight identified with its wind topic (beta from the logged wind) and
    without it (the flight's own wind, V logged), and without airspeed (V fitted)."""
    res = sim(0)
    return {"logged": identify(res.flightlog(), lag_s=0.0),
            "flight": identify(res.flightlog(wind=False), lag_s=0.0),
            "fitted V": identify(res.flightlog(wind=False, airspeed=False), lag_s=0.0)}


@pytest.mark.parametrize("case", ["logged", "flight"])
def test_fit_data_derives_each_fits_samples_and_the_rate(idents, case):
    ident = idents[case]
    d = ident.data
    reg = d.regressors
    ps = d.psi_samples()
    np.testing.assert_array_equal(ps.rows, np.flatnonzero(d.selected))
    np.testing.assert_array_equal(ps.x, d.delta_eff[d.selected])
    np.testing.assert_array_equal(ps.y, reg.psi_dot[d.selected])
    assert ps.rows.size == d.psi_fit.n == ident.selection.n_selected
    again = fit_line(ps.x, ps.y)  # the same samples give the same fit
    assert (again.slope, again.intercept, again.rmse) == (
        d.psi_fit.slope, d.psi_fit.intercept, d.psi_fit.rmse)
    assert math.sqrt(float(np.mean(ps.residuals**2))) == d.psi_fit.rmse
    bs = d.beta_samples()
    assert bs is not None and d.beta is not None
    bsel = d.selected & np.isfinite(d.beta)
    np.testing.assert_array_equal(bs.rows, np.flatnonzero(bsel))
    np.testing.assert_array_equal(bs.y, d.beta[bsel])
    assert bs.rows.size == d.beta_fit.n
    assert math.sqrt(float(np.mean(bs.residuals**2))) == d.beta_fit.rmse
    _, rate = quasi_steady(d.delta_eff, reg.dt, ident.selection.threshold)
    np.testing.assert_array_equal(d.delta_rate, rate)


def _numpy_terms(a, rows):
    """e = v - V u(phi) and de/dtheta in numpy (eqs. 22-25)."""
    th = a.theta
    V = np.full(rows.size, th[2]) if a.fit_v else a.v_air[rows]
    d = a.d[rows]
    phi = a.psi[rows] + th[0] * d + th[1]
    c, s = np.cos(phi), np.sin(phi)
    e = np.column_stack([a.vx[rows] - V * c, a.vy[rows] - V * s])
    cols = [np.stack([V * d * s, -V * d * c], axis=1), np.stack([V * s, -V * c], axis=1)]
    if a.fit_v:
        cols.append(np.stack([-c, -s], axis=1))
    return e, np.stack(cols, axis=2)


@pytest.mark.parametrize("case", ["flight", "fitted V"])
def test_wind_arrays_form_e_and_de_as_numpy_does(idents, case):
    a = idents[case].flight_wind.arrays
    assert a.fit_v == (case == "fitted V") and a.theta.size == (3 if a.fit_v else 2)
    e, de = a.terms()
    e_np, de_np = _numpy_terms(a, a.rows)
    np.testing.assert_allclose(e, e_np, rtol=0, atol=1e-12)
    np.testing.assert_allclose(de, de_np, rtol=0, atol=1e-12)
    # the instantaneous wind scatters about the flight's wind (the simulator's, m/s)
    fw = idents[case].flight_wind
    assert abs(float(np.median(e[:, 0])) - fw.wind.north) < 0.5
    assert abs(float(np.median(e[:, 1])) - fw.wind.east) < 0.5
    assert de.shape == (a.rows.size, 2, a.theta.size)
    np.testing.assert_array_equal(a.t, a.t_table[a.rows])
    assert a.time_at(5) == a.t_table[a.rows[5]]


@pytest.mark.parametrize("case", ["flight", "fitted V"])
def test_segment_moments_equal_the_numpy_ones(idents, case):
    a = idents[case].flight_wind.arrays
    m = a.rows.size
    spans = [span_of(a, 0, m // 3, fitted_only=True), span_of(a, m // 4, m // 2,
                                                                fitted_only=False),
             RowSpan(m // 2, m, np.random.default_rng(1).random(m - m // 2) < 0.7),
             RowSpan(10, 11, np.ones(1, dtype=bool))]  # one row: zeros
    n, mean, lrv, g, c = _moments(a, spans)
    for k, sp in enumerate(spans):
        pos = sp.positions
        assert n[k] == pos.size
        if pos.size < 2:
            assert not mean[k].any() and not lrv[k].any()
            continue
        e, de = _numpy_terms(a, a.rows[pos])
        mu = e.mean(axis=0)
        r = e - mu
        lags = max(0, min(a.lags, pos.size // 2))
        want_lrv = long_run_sum(r, a.rows[pos], a.n_rows, lags) / pos.size**2
        np.testing.assert_allclose(mean[k], mu, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(lrv[k], want_lrv, rtol=1e-9, atol=1e-15)
        np.testing.assert_allclose(g[k], de.mean(axis=0), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(c[k], r.T @ a.h_theta[pos] / pos.size, rtol=1e-9,
                                   atol=1e-15)
        assert np.all(np.diag(lrv[k]) > 0.0)
