"""The flight's wind fit solved on its normal equations, one pass over the samples each.

The fit (:mod:`sttlog.identify.wind`, eqs. 22-25) minimises over theta = (a_beta,
c_beta[, V]), with the winds of the windows profiled out (variable projection)::

    F(theta) = sum_k sum_c rho(r_kc),   r_k = e_k(theta) - m_s(k)(theta)

with ``e_k = v_k - V_k (cos phi_k, sin phi_k)``, ``phi_k = psi_k + a_beta delta_k + c_beta``,
``m_s`` the mean of e over the sample's window s, and rho the least-squares norm
``r^2 / 2`` or Huber's (``r^2 / 2`` up to ``|r| = c``, ``c |r| - c^2 / 2`` beyond), applied
to each component (north, east) of each sample. The Jacobian of the projected residuals is
``J_k = de_k/dtheta - mean_s(de/dtheta)``, so the normal equations of a window are sums
over its samples once the window means are known::

    H = sum_k sum_c rho''(r_kc) J_kc J_kc^T,    g = sum_k sum_c rho'(r_kc) J_kc

(p x p and p, p <= 3): :func:`normal_equations` makes them in two passes over the samples
(window means, then the sums around them), never the (2n, p) Jacobian. With rho'' the
Gauss-Newton matrix of least squares, Huber's is the Newton matrix of the inliers (an
outlier's rho'' is 0, as in ``scipy.optimize.least_squares``' trust-region treatment of a
robust loss). :func:`solve` takes Newton steps ``H s = -g`` with a backtracking
(Armijo) line search on F; it stops when the step is below ``XTOL`` of theta (each
parameter scaled by the root of its diagonal of H, as ``least_squares``' ``x_scale="jac"``)
or when the predicted decrease of F is below ``FTOL`` of F, both stricter than
``least_squares``' defaults (1e-8). tests/identify/test_windsolve.py compares it with
``scipy.optimize.least_squares`` on simulated data (both losses, one and many windows).

:func:`residuals` gives the projected residuals at the fitted theta and writes the
parameters' influence ``-H^-1 J_k^T r_k`` of each sample onto the log's row index, for the
sandwich covariance, without the (n, 2, p) Jacobian either.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from sttlog.errors import IdentificationError
from sttlog.jit import njit

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Stop when the scaled step is below this fraction of the scaled theta.
XTOL = 1e-10
#: Stop when the predicted decrease of the objective is below this fraction of it.
FTOL = 1e-14
#: Newton steps at most.
MAX_STEPS = 100
#: Halvings of a step at most (line search).
MAX_HALVINGS = 40
#: Armijo constant of the line search.
ARMIJO = 1e-4


@njit(cache=True, nogil=True)
def sample_terms(c: float, s: float, d: float, v0: float, v1: float, vv: float, fit_v: bool,
                 de: FloatArray) -> tuple[float, float]:
    """e = v - V u(phi) of one sample (eqs. 22-25), ``c, s = cos phi, sin phi``, and
    de/dtheta into ``de`` (2, p): -V d u_perp, -V u_perp[, -u], u_perp = (-sin phi,
    cos phi). The one place of this arithmetic: the fit, its covariance and the segment
    means (:func:`sttlog.identify.windstats.wind_row`) all form e and de here."""
    de[0, 0] = (vv * d) * s
    de[1, 0] = -(vv * d) * c
    de[0, 1] = vv * s
    de[1, 1] = -vv * c
    if fit_v:
        de[0, 2] = -c
        de[1, 2] = -s
    return v0 - vv * c, v1 - vv * s


@njit(cache=True, nogil=True)
def _window_means(psi: FloatArray, d: FloatArray, v: FloatArray, v_air: FloatArray,
                  fit_v: bool, theta: FloatArray, labels: IntArray, k: int, cs: FloatArray
                  ) -> tuple[FloatArray, FloatArray]:
    """Means of e (k, 2) and of de/dtheta (k, 2, p) over each window (label); cos phi and
    sin phi of each sample into ``cs`` (n, 2), for the second pass."""
    p = 3 if fit_v else 2
    me = np.zeros((k, 2))
    mde = np.zeros((k, 2, p))
    cnt = np.zeros(k)
    de = np.empty((2, p))
    for i in range(psi.size):
        vv = theta[2] if fit_v else v_air[i]
        phi = psi[i] + theta[0] * d[i] + theta[1]
        c = math.cos(phi)
        s = math.sin(phi)
        cs[i, 0] = c
        cs[i, 1] = s
        e0, e1 = sample_terms(c, s, d[i], v[i, 0], v[i, 1], vv, fit_v, de)
        w = labels[i]
        cnt[w] += 1.0
        me[w, 0] += e0
        me[w, 1] += e1
        for c in range(2):
            for a in range(p):
                mde[w, c, a] += de[c, a]
    for w in range(k):
        if cnt[w] > 0.0:
            me[w, 0] /= cnt[w]
            me[w, 1] /= cnt[w]
            for c in range(2):
                for a in range(p):
                    mde[w, c, a] /= cnt[w]
    return me, mde


@njit(cache=True, nogil=True)
def normal_equations(psi: FloatArray, d: FloatArray, v: FloatArray, v_air: FloatArray,
                     fit_v: bool, theta: FloatArray, labels: IntArray, k: int,
                     huber_c: float) -> tuple[float, FloatArray, FloatArray]:
    """Objective F, Newton matrix H (p, p) and gradient g (p,) at ``theta`` (module
    docstring); ``huber_c`` > 0: Huber's norm with that threshold (m/s), else least
    squares. V = theta[2] when ``fit_v``, else ``v_air``."""
    cs = np.empty((psi.size, 2))
    me, mde = _window_means(psi, d, v, v_air, fit_v, theta, labels, k, cs)
    return _accumulate(d, v, v_air, fit_v, theta, labels, huber_c, cs, me, mde)


@njit(cache=True, nogil=True)
def _accumulate(d: FloatArray, v: FloatArray, v_air: FloatArray, fit_v: bool,
                theta: FloatArray, labels: IntArray, huber_c: float, cs: FloatArray,
                me: FloatArray, mde: FloatArray) -> tuple[float, FloatArray, FloatArray]:
    """The second pass of :func:`normal_equations` (cos, sin and the windows' means
    given)."""
    p = 3 if fit_v else 2
    # scalar accumulators (kept in registers); the third parameter's are zeros without V
    h00 = h01 = h02 = h11 = h12 = h22 = 0.0
    g0 = g1 = g2 = 0.0
    cost = 0.0
    for i in range(d.size):
        vv = theta[2] if fit_v else v_air[i]
        c = cs[i, 0]
        s = cs[i, 1]
        w = labels[i]
        vd = vv * d[i]
        for comp in range(2):
            if comp == 0:
                r = (v[i, 0] - vv * c) - me[w, 0]
                j0 = vd * s - mde[w, 0, 0]
                j1 = vv * s - mde[w, 0, 1]
                j2 = (-c - mde[w, 0, 2]) if fit_v else 0.0
            else:
                r = (v[i, 1] - vv * s) - me[w, 1]
                j0 = -vd * c - mde[w, 1, 0]
                j1 = -vv * c - mde[w, 1, 1]
                j2 = (-s - mde[w, 1, 2]) if fit_v else 0.0
            ar = abs(r)
            if huber_c > 0.0 and ar > huber_c:
                cost += huber_c * ar - 0.5 * huber_c * huber_c
                psi_r = huber_c if r > 0.0 else -huber_c
                g0 += j0 * psi_r
                g1 += j1 * psi_r
                g2 += j2 * psi_r
            else:
                cost += 0.5 * r * r
                g0 += j0 * r
                g1 += j1 * r
                g2 += j2 * r
                h00 += j0 * j0
                h01 += j0 * j1
                h02 += j0 * j2
                h11 += j1 * j1
                h12 += j1 * j2
                h22 += j2 * j2
    full_h = np.array([[h00, h01, h02], [h01, h11, h12], [h02, h12, h22]])
    full_g = np.array([g0, g1, g2])
    h = np.ascontiguousarray(full_h[:p, :p])
    g = np.ascontiguousarray(full_g[:p])
    return cost, h, g


@njit(cache=True, nogil=True)
def _inverse(a: FloatArray) -> FloatArray:
    """Inverse of a 2x2 or 3x3 matrix by its cofactors."""
    p = a.shape[0]
    out = np.empty((p, p))
    if p == 2:
        det = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
        out[0, 0] = a[1, 1] / det
        out[0, 1] = -a[0, 1] / det
        out[1, 0] = -a[1, 0] / det
        out[1, 1] = a[0, 0] / det
        return out
    for i in range(3):
        for j in range(3):
            r0, r1 = (j + 1) % 3, (j + 2) % 3
            c0, c1 = (i + 1) % 3, (i + 2) % 3
            out[i, j] = a[r0, c0] * a[r1, c1] - a[r0, c1] * a[r1, c0]
    det = a[0, 0] * out[0, 0] + a[0, 1] * out[1, 0] + a[0, 2] * out[2, 0]
    for i in range(3):
        for j in range(3):
            out[i, j] /= det
    return out


@njit(cache=True, nogil=True)
def covariance_terms(psi: FloatArray, d: FloatArray, v: FloatArray, v_air: FloatArray,
                     fit_v: bool, theta: FloatArray, labels: IntArray, k: int,
                     rows: IntArray, influence: FloatArray) -> tuple[FloatArray, FloatArray]:
    """What the sandwich covariance needs at the fitted ``theta``, in three passes with one
    cosine and sine per sample: ``A = J^T J`` (p, p), and the residuals r (n, 2); each
    sample's influence ``-A^-1 J_k^T r_k`` written at its table row ``rows[k]`` of
    ``influence`` (n_rows, p)."""
    cs = np.empty((psi.size, 2))
    me, mde = _window_means(psi, d, v, v_air, fit_v, theta, labels, k, cs)
    _, a, _ = _accumulate(d, v, v_air, fit_v, theta, labels, 0.0, cs, me, mde)
    r = _residuals(d, v, v_air, fit_v, theta, labels, _inverse(a), rows, influence, cs, me,
                   mde)
    return a, r


@njit(cache=True, nogil=True)
def residuals(psi: FloatArray, d: FloatArray, v: FloatArray, v_air: FloatArray,
              fit_v: bool, theta: FloatArray, labels: IntArray, k: int, hinv: FloatArray,
              rows: IntArray, influence: FloatArray) -> FloatArray:
    """Projected residuals r (n, 2) at ``theta``; with a non-empty ``influence``
    (n_rows, p), also writes each sample's influence ``-hinv J_k^T r_k`` at its table row
    ``rows[k]`` (``hinv``: the inverse of H; the other rows are left as they are)."""
    cs = np.empty((psi.size, 2))
    me, mde = _window_means(psi, d, v, v_air, fit_v, theta, labels, k, cs)
    return _residuals(d, v, v_air, fit_v, theta, labels, hinv, rows, influence, cs, me, mde)


@njit(cache=True, nogil=True)
def _residuals(d: FloatArray, v: FloatArray, v_air: FloatArray, fit_v: bool,
               theta: FloatArray, labels: IntArray, hinv: FloatArray, rows: IntArray,
               influence: FloatArray, cs: FloatArray, me: FloatArray, mde: FloatArray
               ) -> FloatArray:
    """The second pass of :func:`residuals` (cos, sin and the windows' means given)."""
    p = 3 if fit_v else 2
    n = d.size
    out = np.empty((n, 2))
    de = np.empty((2, p))
    score = np.empty(p)
    with_infl = influence.shape[0] > 0
    for i in range(n):
        vv = theta[2] if fit_v else v_air[i]
        e0, e1 = sample_terms(cs[i, 0], cs[i, 1], d[i], v[i, 0], v[i, 1], vv, fit_v, de)
        w = labels[i]
        r0 = e0 - me[w, 0]
        r1 = e1 - me[w, 1]
        out[i, 0] = r0
        out[i, 1] = r1
        if with_infl:
            for a in range(p):
                score[a] = (de[0, a] - mde[w, 0, a]) * r0 + (de[1, a] - mde[w, 1, a]) * r1
            row = rows[i]
            for b in range(p):
                acc = 0.0
                for a in range(p):
                    acc += score[a] * hinv[a, b]
                influence[row, b] = -acc
    return out


@njit(cache=True, nogil=True)
def start_equations(psi: FloatArray, d: FloatArray, v: FloatArray, v_air: FloatArray,
                    fit_v: bool, labels: IntArray, k: int) -> tuple[FloatArray, FloatArray]:
    """Normal equations (X^T X, X^T y) of the linearised model, window-demeaned: to first
    order in the sideslip ``v = V u(psi) + (V a_beta delta + V c_beta) u_perp(psi) + w``,
    columns (V, V a_beta, V c_beta) when ``fit_v``, else (a_beta, c_beta) on
    ``v - V u(psi)`` with the logged V."""
    q = 3 if fit_v else 2
    mx = np.zeros((k, 2, q))
    my = np.zeros((k, 2))
    cnt = np.zeros(k)
    x = np.empty((2, q))
    y = np.empty(2)
    for sweep in range(2):
        xtx = np.zeros((q, q))
        xty = np.zeros(q)
        for i in range(psi.size):
            c = math.cos(psi[i])
            s = math.sin(psi[i])
            if fit_v:
                x[0, 0], x[1, 0] = c, s
                x[0, 1], x[1, 1] = -s * d[i], c * d[i]
                x[0, 2], x[1, 2] = -s, c
                y[0], y[1] = v[i, 0], v[i, 1]
            else:
                va = v_air[i]
                x[0, 0], x[1, 0] = va * d[i] * -s, va * d[i] * c
                x[0, 1], x[1, 1] = va * -s, va * c
                y[0], y[1] = v[i, 0] - va * c, v[i, 1] - va * s
            w = labels[i]
            if sweep == 0:
                cnt[w] += 1.0
                for r in range(2):
                    my[w, r] += y[r]
                    for a in range(q):
                        mx[w, r, a] += x[r, a]
                continue
            for r in range(2):
                yr = y[r] - my[w, r]
                for a in range(q):
                    xa = x[r, a] - mx[w, r, a]
                    xty[a] += xa * yr
                    for b in range(q):
                        xtx[a, b] += xa * (x[r, b] - mx[w, r, b])
        if sweep == 0:
            for w in range(k):
                if cnt[w] > 0.0:
                    for r in range(2):
                        my[w, r] /= cnt[w]
                        for a in range(q):
                            mx[w, r, a] /= cnt[w]
    return xtx, xty


def solve(psi: FloatArray, d: FloatArray, v: FloatArray, v_air: FloatArray, fit_v: bool,
          labels: IntArray, k: int, theta0: FloatArray, huber_c: float = 0.0) -> FloatArray:
    """Minimise F (module docstring) from ``theta0`` by Newton steps with a line search.

    Parameters
    ----------
    psi, d : (n,) rad, heading and lag-corrected deflection of the fitted samples.
    v : (n, 2) m/s, ground velocity (north, east).
    v_air : (n,) m/s, logged airspeed (empty when ``fit_v``).
    fit_v : whether theta holds V.
    labels : (n,) int, window of each sample, 0 .. k - 1.
    theta0 : (p,) start.
    huber_c : Huber threshold, m/s (> 0), or 0 for least squares.

    Returns
    -------
    theta : (p,) the minimiser.

    Raises
    ------
    IdentificationError
        Singular normal equations, a step that does not decrease F, or no convergence
        within :data:`MAX_STEPS` steps.
    """
    theta = np.array(theta0, dtype=float)
    lab = np.ascontiguousarray(labels, dtype=np.int64)

    def at(th: FloatArray) -> tuple[float, FloatArray, FloatArray]:
        return normal_equations(psi, d, v, v_air, fit_v, th, lab, k, float(huber_c))

    cost, hess, grad = at(theta)
    for _ in range(MAX_STEPS):
        if not (math.isfinite(cost) and np.all(np.isfinite(hess))):
            raise IdentificationError("the flight's wind fit did not converge: the residuals "
                                      "are not finite")
        try:
            step = -np.linalg.solve(hess, grad)
        except np.linalg.LinAlgError:
            raise IdentificationError("the flight's wind fit did not converge: its normal "
                                      "equations are singular") from None
        scale = np.sqrt(np.maximum(np.diag(hess), 0.0))
        pred = -float(grad @ step) - 0.5 * float(step @ hess @ step)
        if (float(np.linalg.norm(scale * step))
                <= XTOL * (XTOL + float(np.linalg.norm(scale * theta)))
                or pred <= FTOL * cost):
            return np.asarray(theta + step, dtype=float)
        t = 1.0
        slope = float(grad @ step)  # < 0: H is positive definite
        for _ in range(MAX_HALVINGS):
            new = theta + t * step
            c_new, h_new, g_new = at(new)
            if c_new <= cost + ARMIJO * t * slope:
                break
            t *= 0.5
        else:
            raise IdentificationError("the flight's wind fit did not converge: no step "
                                      "along the Newton direction decreases the residuals")
        theta, cost, hess, grad = new, c_new, h_new, g_new
    raise IdentificationError("the flight's wind fit did not converge: the number of "
                              f"steps exceeded {MAX_STEPS}")
