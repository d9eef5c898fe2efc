"""The wind fit's own solver (normal equations, Newton steps) against
``scipy.optimize.least_squares`` on the same projected residuals (the solver the fit used
before), on simulated samples: both losses, one window and several, V fitted or logged."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import least_squares

from sttlog.errors import IdentificationError
from sttlog.identify import windsolve as ws

TRUTH = (-0.8, 0.01, 18.0)  # a_beta, c_beta (rad), V (m/s)


def _samples(n: int, k: int, seed: int, outliers: float = 0.0):
    """Heading sweeping through turns, deflections, the ground velocity of eqs. 22-25 with
    a wind per window, noise, and a fraction ``outliers`` of gross errors."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 0.02
    psi = 0.4 * t + 0.3 * np.sin(0.7 * t)
    d = 0.1 * np.sin(0.23 * t) + 0.01 * rng.standard_normal(n)
    labels = np.minimum((np.arange(n) * k) // n, k - 1).astype(np.int64)
    wind = rng.normal(0.0, 3.0, (k, 2))
    v_air = TRUTH[2] + 0.5 * rng.standard_normal(n)
    phi = psi + TRUTH[0] * d + TRUTH[1]
    v = np.column_stack([v_air * np.cos(phi), v_air * np.sin(phi)]) + wind[labels]
    v += 0.3 * rng.standard_normal((n, 2))
    bad = rng.random(n) < outliers
    v[bad] += rng.normal(0.0, 5.0, (int(bad.sum()), 2))
    return psi, d, v, v_air, labels


def _projected(psi, d, v, v_air, fit_v, labels, k):
    """Residuals and Jacobian of the fit as plain numpy (window means subtracted)."""
    cnt = np.bincount(labels, minlength=k)[:, None]

    def demean(x):
        flat = x.reshape(x.shape[0], -1)
        means = np.stack([np.bincount(labels, weights=flat[:, j], minlength=k)
                          for j in range(flat.shape[1])], axis=1) / cnt
        return (flat - means[labels]).reshape(x.shape)

    def parts(th):
        vv = th[2] if fit_v else v_air
        phi = psi + th[0] * d + th[1]
        c, s = np.cos(phi), np.sin(phi)
        e = v - np.column_stack([vv * c, vv * s])
        cols = [np.column_stack([vv * d * s, -vv * d * c]),
                np.column_stack([vv * s, -vv * c])]
        if fit_v:
            cols.append(np.column_stack([-c, -s]))
        return demean(e), demean(np.stack(cols, axis=2))

    def fun(th):
        return parts(th)[0].ravel()

    def jac(th):
        return parts(th)[1].reshape(-1, th.size)

    return fun, jac


def _objective(r: np.ndarray, c: float) -> float:
    a = np.abs(r)
    return float(np.where((c <= 0) | (a <= c), 0.5 * r * r, c * a - 0.5 * c * c).sum())


@pytest.mark.parametrize("fit_v", [True, False])
@pytest.mark.parametrize("k", [1, 7])
@pytest.mark.parametrize("loss", ["linear", "huber"])
def test_the_solver_finds_least_squares_minimum(fit_v, k, loss):
    psi, d, v, v_air, labels = _samples(4000, k, seed=k + 3 * fit_v,
                                        outliers=0.05 if loss == "huber" else 0.0)
    va = np.zeros(0) if fit_v else v_air
    start = np.array(TRUTH if fit_v else TRUTH[:2]) * 1.1 + 0.02
    fun, jac = _projected(psi, d, v, v_air, fit_v, labels, k)
    c = 0.0
    if loss == "huber":
        c = 1.345 * 1.4826 * float(np.median(np.abs(fun(start))))
    ref = least_squares(fun, start, jac=jac, x_scale="jac", loss=loss, f_scale=c or 1.0,
                        method="lm" if loss == "linear" else "trf")
    assert ref.success
    theta = ws.solve(psi, d, v, va, fit_v, labels, k, start, huber_c=c)
    # the same minimum, to well below the estimates' noise (and at least as low)
    assert theta == pytest.approx(ref.x, rel=1e-6, abs=1e-8)
    assert _objective(fun(theta), c) <= _objective(fun(ref.x), c) * (1 + 1e-12)
    assert abs(theta[0] - TRUTH[0]) < 0.05  # and the truth is recovered
    # the kernels' F, H, g are the numpy ones
    cost, hess, grad = ws.normal_equations(psi, d, v, va, fit_v, theta, labels, k, c)
    r, jm = fun(theta), jac(theta)
    inside = (np.abs(r) <= c) if c > 0 else np.ones(r.size, dtype=bool)
    assert cost == pytest.approx(_objective(r, c), rel=1e-10)
    assert hess == pytest.approx(jm[inside].T @ jm[inside], rel=1e-9)
    psi_r = np.clip(r, -c, c) if c > 0 else r
    assert np.abs(grad - jm.T @ psi_r).max() < 1e-8 * np.abs(jm).sum()


def test_residuals_and_influence_match_numpy():
    k = 5
    psi, d, v, v_air, labels = _samples(3000, k, seed=11)
    theta = np.array(TRUTH)
    fun, jac = _projected(psi, d, v, v_air, True, labels, k)
    r, jm = fun(theta).reshape(-1, 2), jac(theta).reshape(-1, 2, 3)
    a = np.einsum("nci,ncj->ij", jm, jm)
    rows = np.arange(3000, dtype=np.int64) * 2 + 1
    infl = np.full((6001, 3), 7.0)
    out = ws.residuals(psi, d, v, np.zeros(0), True, theta, labels, k, np.linalg.inv(a),
                       rows, infl)
    assert out == pytest.approx(r, rel=1e-9, abs=1e-12)
    want = -np.einsum("nci,nc->ni", jm, r) @ np.linalg.inv(a)
    assert infl[rows] == pytest.approx(want, rel=1e-8, abs=1e-12)
    assert np.all(infl[::2] == 7.0)  # other rows untouched
    infl2 = np.full((6001, 3), 7.0)
    a2, r2 = ws.covariance_terms(psi, d, v, np.zeros(0), True, theta, labels, k, rows, infl2)
    assert a2 == pytest.approx(a, rel=1e-10)
    assert np.array_equal(r2, out)
    assert infl2 == pytest.approx(infl, rel=1e-9, abs=1e-12)


def test_the_small_inverse_is_numpys():
    m = np.random.default_rng(4).normal(size=(3, 3))
    for a in (m @ m.T + np.eye(3), (m @ m.T)[:2, :2] + np.eye(2)):
        assert ws._inverse(a) == pytest.approx(np.linalg.inv(a), rel=1e-12, abs=1e-14)


def test_singular_equations_fail_with_an_identification_error():
    n = 200
    psi = np.zeros(n)  # the heading never swings, no deflection: a_beta and c_beta alias
    v = np.column_stack([np.full(n, 18.0), np.zeros(n)])
    with pytest.raises(IdentificationError, match="did not converge"):
        ws.solve(psi, np.zeros(n), v, np.full(n, 18.0), False, np.zeros(n, np.int64), 1,
                 np.array([-0.5, 0.0]))
