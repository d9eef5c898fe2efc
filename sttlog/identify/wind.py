"""Wind from the flight itself: wind, a_beta and the airspeed fitted jointly (eqs. 17, 22-26).

On the quasi-steady samples k (assumption 4) the ground velocity obeys eqs. (22)-(25) with
eq. (18) and a trim offset::

    v_k = V_k (cos phi_k, sin phi_k) + w_s(k),    phi_k = psi_k + a_beta delta_k + c_beta

with v the ground velocity (north, east), psi the heading, delta the lag-corrected
deflection, V_k the logged airspeed or, where none is logged, one fitted V, and w_s the wind
of the sample's window s (one window: a constant wind). As the heading swings through the
turns, the constant wind and the rotating air velocity separate.

Fit: nonlinear least squares over theta = (a_beta, c_beta[, V]) with the winds profiled
out: for a given theta the best wind of a window is the window's mean of
``e_k = v_k - V_k u(phi_k)`` (variable projection), so a one-hour log with a hundred windows
is still a 2- or 3-parameter problem. It is solved on its normal equations by Newton steps
(:mod:`sttlog.identify.windsolve`: each evaluation two compiled passes over the samples,
never the (2n, p) Jacobian; the Huber refit the same way), to tolerances stricter than
``scipy.optimize.least_squares``' defaults, which it replaced. The start is closed-form:
to first order in the sideslip, ``v = V u(psi) + (V a_beta delta + V c_beta) u_perp(psi)
+ w`` is linear in (V, V a_beta, V c_beta, w), solved by linear least squares; the fit
with one wind per window starts from the constant-wind fit's theta.

Intervals: HAC (Newey-West, Bartlett kernel) sandwich covariance ``A^-1 Omega A^-1`` of
theta, with A = J^T J of the projected residuals and Omega the long-run sum of the scores
on the log's row index (gaps stay gaps, :mod:`sttlog.identify.hac`), bandwidth by Andrews'
AR(1) rule on the residuals. Why a sandwich rather than a block bootstrap: it costs one fit
(a bootstrap costs hundreds of nonlinear refits of a long log), it is deterministic, it is
the same estimator as the a_psi / a_beta line fits' intervals, and its one tuning constant
(the bandwidth) is chosen from the data, where a block bootstrap's block length is just as
much a choice. The winds' covariances follow by the delta method, with the segment's own
long-run variance and its cross-covariance with theta (:func:`sttlog.identify.windstats.
segment_wind`).

Wind that changes: the windows' winds (:data:`WINDOW_S`) of the constant fit are tested
against the flight's mean (:func:`sttlog.identify.windstats.constancy_test`); if one
constant wind does not fit (p < :data:`CONSTANT_ALPHA`) the fit is redone with one wind
per window.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from numpy.typing import NDArray

from sttlog.distributions import Z95, chi2_sf
from sttlog.errors import IdentificationError
from sttlog.identify.hac import (
    acf_lags,
    andrews_lags,
    lag1_autocorr,
    long_run_sum,
    scatter_rows,
    smooth,
)
from sttlog.identify.result import (
    WIND_CONSTANT,
    WIND_PER_WINDOW,
    Coefficient,
    FlightWind,
    WindComparison,
)
from sttlog.identify.windsolve import covariance_terms, residuals, solve, start_equations
from sttlog.identify.windstats import (
    MIN_SEGMENT_FITTED,
    NAN_COV,
    SOURCE_LOGGED,
    RowSpan,
    WindArrays,
    WindEstimate,
    as_cov2,
    constancy_test,
    segment_wind,
    segment_winds,
    span_of,
)
from sttlog.jit import njit

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Length of the windows of the constancy test and of the wind history, s.
WINDOW_S = 10.0
#: Level of the test "one constant wind fits the whole flight".
CONSTANT_ALPHA = 0.01
#: Fewest fitted samples of a window (shorter ones are merged into a neighbour).
MIN_WINDOW_SAMPLES = MIN_SEGMENT_FITTED
#: Fewest samples of the fit.
MIN_SAMPLES = 50
#: The heading must swing: 1 - |mean of the heading unit vectors| at least this.
MIN_HEADING_SPREAD = 0.05
#: Robust check: Huber threshold and outlier limit, in robust scale units.
HUBER_T = 1.345
OUTLIER_Z = 4.0


def window_spans(t: FloatArray, fitted: BoolArray, window_s: float) -> list[tuple[float, float]]:
    """Time windows ``[t0, t1)`` of about ``window_s`` covering ``t``, each holding at least
    :data:`MIN_WINDOW_SAMPLES` fitted samples (short ones merged into the previous)."""
    t = np.asarray(t, dtype=float)
    if t.size == 0:
        return []
    t0, t1 = float(t[0]), float(t[-1])
    k = max(1, math.floor((t1 - t0) / window_s + 0.5))
    edges = list(np.linspace(t0, t1, k + 1))
    edges[-1] = math.inf
    tf = t[np.asarray(fitted, dtype=bool)]
    spans: list[list[float]] = []
    for a, b in itertools.pairwise(edges):
        n = _count(tf, a, b)
        if spans and (n < MIN_WINDOW_SAMPLES or _count(tf, *spans[-1]) < MIN_WINDOW_SAMPLES):
            spans[-1][1] = b
        else:
            spans.append([a, b])
    if len(spans) > 1 and _count(tf, *spans[-1]) < MIN_WINDOW_SAMPLES:
        last = spans.pop()
        spans[-1][1] = last[1]
    return [(a, b) for a, b in spans]


def _count(tf: FloatArray, a: float, b: float) -> int:
    """Samples of the sorted ``tf`` in [a, b)."""
    lo, hi = np.searchsorted(tf, [a, b], side="left")
    return int(hi - lo)


def _labels(t: FloatArray, spans: list[tuple[float, float]]) -> NDArray[np.int64]:
    starts = np.array([a for a, _ in spans])
    return np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(spans) - 1)


class _Data:
    """The signals of the fit on its rows: heading, deflection, ground velocity, V."""

    def __init__(self, psi: FloatArray, d: FloatArray, vx: FloatArray, vy: FloatArray,
                 v_air: FloatArray | None) -> None:
        self.psi, self.d, self.v_air = psi, d, v_air
        self.v = np.column_stack([vx, vy])

    def _vair(self) -> FloatArray:
        return np.zeros(0) if self.v_air is None else self.v_air


class _Signals:
    """The fit's signals on all the table's rows (no copies): heading psi (rad, unwrapped),
    deflection d (rad), ground velocity vx, vy (m/s), logged V (m/s) or None."""

    def __init__(self, psi: FloatArray, d: FloatArray, vx: FloatArray, vy: FloatArray,
                 v_air: FloatArray | None) -> None:
        self.psi, self.d, self.vx, self.vy, self.v_air = psi, d, vx, vy, v_air

    def sub(self, rows: NDArray[np.int64]) -> _Data:
        return _Data(self.psi[rows], self.d[rows], self.vx[rows], self.vy[rows],
                     None if self.v_air is None else self.v_air[rows])



def _start(data: _Data, labels: NDArray[np.int64], k: int) -> FloatArray:
    """Closed-form start: to first order in the sideslip the model is linear (its normal
    equations, :func:`sttlog.identify.windsolve.start_equations`)."""
    xtx, xty = start_equations(data.psi, data.d, data.v, data._vair(), data.v_air is None,
                               labels, k)
    sol, *_ = np.linalg.lstsq(xtx, xty, rcond=None)
    if data.v_air is None:
        V = float(sol[0])
        if not (math.isfinite(V) and V > 0.0):
            raise IdentificationError(
                "the flight's wind could not be separated from the airspeed (the linearised "
                f"fit gives V = {V:.3g} m/s): the heading must swing through turns")
        return np.array([sol[1] / V, sol[2] / V, V])
    return np.asarray(sol, dtype=float)


def _solve(data: _Data, labels: NDArray[np.int64], k: int, theta0: FloatArray,
           huber_c: float = 0.0) -> FloatArray:
    """theta minimising the projected residuals (least squares, or Huber's norm with
    threshold ``huber_c`` m/s), :func:`sttlog.identify.windsolve.solve`."""
    return solve(data.psi, data.d, data.v, data._vair(), data.v_air is None, labels, k,
                 theta0, huber_c)


def _covariance(data: _Data, rows: NDArray[np.int64], n_rows: int, labels: NDArray[np.int64],
                k: int, theta: FloatArray, min_lags: int = 0
                ) -> tuple[FloatArray, FloatArray, FloatArray, int]:
    """Residuals (n, 2), smoothed influence of theta on the table's rows (n_rows, p), HAC
    sandwich cov (p, p), bandwidth."""
    fit_v = data.v_air is None
    p = theta.size
    full = np.zeros((n_rows, p))  # theta_hat - theta ~ sum_k full_k
    _, r = covariance_terms(data.psi, data.d, data.v, data._vair(), fit_v, theta, labels, k,
                            rows, full)
    present = np.zeros(n_rows, dtype=bool)
    present[rows] = True
    rho = max(lag1_autocorr(scatter_rows(r[:, c], rows, n_rows), present) for c in (0, 1))
    lags = max(andrews_lags(rho, rows.size), acf_lags(r, rows, n_rows), min_lags)
    lags = min(lags, max(1, rows.size // 2))
    h = smooth(full, lags)
    cov = full.T @ h
    del full
    n = rows.size
    cov = 0.5 * (cov + cov.T) * (2 * n) / max(2 * n - p - 2 * k, 1)
    return r, h, cov, lags


def fit_flight_wind(
    t: FloatArray, psi: FloatArray, vx: FloatArray, vy: FloatArray, delta_eff: FloatArray,
    fitted: BoolArray, *, airspeed: FloatArray | None = None, attenuation: float = 1.0,
    window_s: float = WINDOW_S, alpha: float = CONSTANT_ALPHA,
) -> FlightWind:
    """Fit the wind, a_beta and (without ``airspeed``) V from one flight.

    Parameters
    ----------
    t : (N,) s, the FlightLog's time base.
    psi : (N,) rad, heading clockwise from north, unwrapped.
    vx, vy : (N,) m/s, ground velocity north / east.
    delta_eff : (N,) rad, lag-corrected deflection.
    fitted : (N,) bool, the quasi-steady samples to fit.
    airspeed : (N,) m/s, the *logged* airspeed, or None to fit one V.
    attenuation : errors-in-variables factor a_beta is divided by (as in the line fits).
    window_s : s, windows of the constancy test and the wind history.
    alpha : level of the constancy test.

    Raises
    ------
    IdentificationError
        Too few samples, a heading that does not swing, or no convergence.
    """
    n_rows = int(np.asarray(t).size)
    v_air = None if airspeed is None else np.asarray(airspeed, dtype=float)
    valid = np.isfinite(psi) & np.isfinite(vx) & np.isfinite(vy) & np.isfinite(delta_eff)
    if v_air is not None:
        valid &= np.isfinite(v_air) & (v_air > 0.0)
    fit_mask = valid & np.asarray(fitted, dtype=bool)
    if fit_mask.sum() < MIN_SAMPLES:
        raise IdentificationError(
            f"only {int(fit_mask.sum())} quasi-steady samples have ground velocity, heading "
            f"and deflection{' and airspeed' if v_air is not None else ''}: the flight's wind "
            f"needs at least {MIN_SAMPLES}")
    spread = 1.0 - float(np.abs(np.mean(np.exp(1j * np.asarray(psi)[fit_mask]))))
    if spread < MIN_HEADING_SPREAD:
        raise IdentificationError(
            "the heading hardly changes over the quasi-steady samples (1 - |mean heading "
            f"vector| = {spread:.3f} < {MIN_HEADING_SPREAD}): the wind cannot be separated "
            "from the airspeed and the trim; fly turns (a circle, or legs in several "
            "directions)")
    rows_valid = np.flatnonzero(valid)
    rows_fit = np.flatnonzero(fit_mask)
    all_data = _Signals(np.asarray(psi, float), np.asarray(delta_eff, float),
                        np.asarray(vx, float), np.asarray(vy, float), v_air)
    data = all_data.sub(rows_fit)
    tt = np.asarray(t, dtype=float)

    spans = window_spans(tt[rows_valid], fit_mask[rows_valid], window_s)
    one = np.zeros(rows_fit.size, dtype=np.int64)
    theta = _solve(data, one, 1, _start(data, one, 1))
    r, h, cov, lags = _covariance(data, rows_fit, n_rows, one, 1, theta)
    arrays = _arrays(all_data, rows_valid, fit_mask, tt, n_rows, theta, rows_fit, h, cov, lags)
    del h  # (n_rows, p): the arrays hold it on their rows
    test = constancy_test(arrays, _span_masks(arrays, spans, fitted_only=True), alpha=alpha,
                          over="windows")
    model, labels, k = WIND_CONSTANT, one, 1
    if not test.constant:
        del arrays, r  # the constant fit's, before the per-window fit makes its own
        labels = _labels(tt[rows_fit], spans)
        k = len(spans)
        theta = _solve(data, labels, k, theta)  # from the constant fit: the same model
        win = round(window_s / float(np.median(np.diff(tt)))) if tt.size > 1 else 0
        r, h, cov, lags = _covariance(data, rows_fit, n_rows, labels, k, theta, min_lags=win)
        arrays = _arrays(all_data, rows_valid, fit_mask, tt, n_rows, theta, rows_fit, h, cov,
                         lags)
        del h
        model = WIND_PER_WINDOW
    wind = segment_wind(arrays, arrays.fitted, t_start=float(tt[rows_fit[0]]),
                        t_end=float(tt[rows_fit[-1]]))
    windows = tuple(segment_winds(arrays, _span_masks(arrays, spans, fitted_only=False)))

    a_beta = _a_beta(data, labels, k, theta, r, cov, lags, attenuation)
    fit_v = v_air is None
    if fit_v:
        V = float(theta[2])
        half = Z95 * math.sqrt(max(cov[2, 2], 0.0))
        v_ci: tuple[float, float] | None = (V - half, V + half)
    else:
        assert v_air is not None
        V = float(np.median(v_air[fit_mask]))
        v_ci = None
    return FlightWind(
        wind=wind, a_beta=a_beta, airspeed=V, airspeed_ci95=v_ci,
        airspeed_source="fitted" if fit_v else "logged", model=model, window_s=window_s,
        windows=windows, constancy=test, rmse=float(np.sqrt(np.mean(r**2))),
        n=int(rows_fit.size), maxlags=lags, arrays=arrays,
    )


def _arrays(all_data: _Signals, rows_valid: NDArray[np.int64], fit_mask: BoolArray, t: FloatArray,
            n_rows: int, theta: FloatArray, rows_fit: NDArray[np.int64], h_fit_full: FloatArray,
            cov: FloatArray, lags: int) -> WindArrays:
    sig = all_data
    return WindArrays(rows=rows_valid, t_table=t, n_rows=n_rows, psi=sig.psi, d=sig.d,
                      vx=sig.vx, vy=sig.vy,
                      v_air=np.zeros(0) if sig.v_air is None else sig.v_air,
                      theta=np.array(theta, dtype=float), h_theta=h_fit_full[rows_valid],
                      cov_theta=cov, lags=lags, fitted=fit_mask[rows_valid])


def _span_masks(arr: WindArrays, spans: list[tuple[float, float]], *, fitted_only: bool
                ) -> list[tuple[RowSpan, float, float]]:
    """The windows ``spans`` ([t0, t1), s) as row spans of ``arr`` (:func:`span_of`), with
    the times of their first and last rows."""
    out = []
    t = arr.t
    for a, b in spans:
        lo, hi = (int(i) for i in np.searchsorted(t, [a, b], side="left"))  # t sorted
        if hi <= lo:
            continue
        sp = span_of(arr, lo, hi, fitted_only=fitted_only)
        if sp.mask.any():
            pos = sp.positions
            out.append((sp, float(t[pos[0]]), float(t[pos[-1]])))
    return out


def _a_beta(data: _Data, labels: NDArray[np.int64], k: int, theta: FloatArray, r: FloatArray,
            cov: FloatArray, lags: int, lam: float) -> Coefficient:
    """a_beta of the joint fit as a Coefficient (EIV-corrected like the line fits)."""
    cross_ms = _cross_ms(data.psi, data.d, data._vair(), data.v_air is None, theta, r)
    sst = sum(float(np.sum((data.v[:, c] - data.v[:, c].mean()) ** 2)) for c in (0, 1))
    r2 = 1.0 - float(np.vdot(r, r)) / sst if sst > 0 else math.nan
    dev = np.abs(r - np.array([_median(r[:, 0].copy()), _median(r[:, 1].copy())]))
    scale = 1.4826 * _median(dev.ravel())
    del dev
    robust = theta
    n_out = 0
    if scale > 0.0:
        try:
            robust = _solve(data, labels, k, theta, huber_c=HUBER_T * scale)
        except IdentificationError:
            robust = theta
        rr = residuals(data.psi, data.d, data.v, data._vair(), data.v_air is None, robust,
                       labels, k, np.zeros((0, 0)), np.zeros(0, dtype=np.int64),
                       np.zeros((0, 0)))
        n_out = _count_outliers(rr, OUTLIER_Z * scale)
    se = math.sqrt(max(cov[0, 0], 0.0))
    se_c = math.sqrt(max(cov[1, 1], 0.0))
    value = float(theta[0]) / lam
    return Coefficient(
        value=value, ci95=(value - Z95 * se / lam, value + Z95 * se / lam), stderr=se / lam,
        r2=r2, rmse=math.sqrt(cross_ms), n=int(data.d.size),
        trim=float(theta[1]), trim_ci95=(float(theta[1]) - Z95 * se_c,
                                         float(theta[1]) + Z95 * se_c),
        maxlags=lags, robust_value=float(robust[0]) / lam, n_outliers=n_out, attenuation=lam,
    )


@njit(cache=True, nogil=True)
def _cross_ms(psi: FloatArray, d: FloatArray, v_air: FloatArray, fit_v: bool,
              theta: FloatArray, r: FloatArray) -> float:
    """Mean square of the residuals across the air velocity, divided by V (rad^2): the
    sideslip error ``(cos phi r_east - sin phi r_north) / V``."""
    acc = 0.0
    for i in range(psi.size):
        vv = theta[2] if fit_v else v_air[i]
        phi = psi[i] + theta[0] * d[i] + theta[1]
        c = (math.cos(phi) * r[i, 1] - math.sin(phi) * r[i, 0]) / vv
        acc += c * c
    return acc / max(psi.size, 1)


@njit(cache=True, nogil=True)
def _count_outliers(r: FloatArray, limit: float) -> int:
    """Rows of ``r`` (n, 2) with a component beyond ``limit`` in size."""
    out = 0
    for i in range(r.shape[0]):
        if abs(r[i, 0]) > limit or abs(r[i, 1]) > limit:
            out += 1
    return out


def _median(x: FloatArray) -> float:
    """Median of the 1-d ``x``, partitioned in place (``x`` is scratch), as
    ``np.median``."""
    m = x.size
    if m == 0:
        return math.nan
    half = m // 2
    if m % 2:
        x.partition(half)
        return float(x[half])
    x.partition((half - 1, half))
    return float(np.mean(x[half - 1:half + 1]))


def logged_mean(t: FloatArray, wx: FloatArray, wy: FloatArray, rows: NDArray[np.int64],
                n_rows: int) -> WindEstimate:
    """Mean of the logged wind over table ``rows`` with the HAC variance of that mean
    (``n_rows``: rows of the table; the HAC sums run over the span of ``rows`` only)."""
    w = np.column_stack([np.asarray(wx, float)[rows], np.asarray(wy, float)[rows]])
    ok = np.all(np.isfinite(w), axis=1)
    if not ok.all():
        rows, w = rows[ok], w[ok]
    del ok
    n = int(rows.size)
    if n < 2:
        return WindEstimate(math.nan, math.nan, NAN_COV, SOURCE_LOGGED, n)
    mean = w.mean(axis=0)
    r = w
    r -= mean  # in place: w is this function's own copy
    # the sums only pair rows within the rows' span: index that span, not the whole log
    lo = int(rows.min())
    span = int(rows.max()) - lo + 1
    local = rows - lo
    present = np.zeros(span, dtype=bool)
    present[local] = True
    rho = max(lag1_autocorr(scatter_rows(r[:, c], local, span), present) for c in (0, 1))
    lags = andrews_lags(rho, n)
    cov = long_run_sum(r, local, span, lags) / n**2
    tt = np.asarray(t, dtype=float)
    return WindEstimate(float(mean[0]), float(mean[1]), as_cov2(cov), SOURCE_LOGGED, n,
                        float(tt[rows[0]]), float(tt[rows[-1]]))


def compare(flight: WindEstimate, logged: WindEstimate) -> WindComparison:
    """Wald test of flight minus logged wind (the covariances added)."""
    d = np.array([flight.north - logged.north, flight.east - logged.east])
    cov = flight.cov_matrix + logged.cov_matrix
    chi2 = float(d @ np.linalg.pinv(cov) @ d) if np.all(np.isfinite(cov)) else math.nan
    p = chi2_sf(chi2, 2) if math.isfinite(chi2) else math.nan
    return WindComparison((float(d[0]), float(d[1])), chi2, p, bool(p >= 0.05))
