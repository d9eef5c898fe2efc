"""Wind estimates with their covariance: records, segment means and the constancy test.

A :class:`WindEstimate` is the typed record every stage passes on (identification, legs,
reports, Monte-Carlo studies): the wind (north, east) in m/s and its 2x2 covariance in
m^2/s^2, with where it came from. Frame: the paper's, x north, y east.

The flight's fit (:mod:`sttlog.identify.wind`) leaves, for every valid row k, the
*instantaneous wind* ``e_k = v_k - V_k (cos phi_k, sin phi_k)`` at the fitted parameters
theta = (a_beta, c_beta[, V]) (eqs. 22-25), its sensitivity ``de_k/dtheta`` and the
parameters' influence; :func:`segment_wind` averages e over a segment (a leg, a window) and
propagates both the segment's own noise (HAC long-run variance) and the parameters'
uncertainty (delta method, with their cross-covariance), :func:`constancy_test` asks
whether the segments' winds differ from the flight's mean wind more than their intervals
allow.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sttlog.distributions import Z95, chi2_sf
from sttlog.identify.hac import _triangle_long_run_sum
from sttlog.identify.windsolve import sample_terms
from sttlog.jit import njit
from sttlog.jsonsafe import json_num

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
#: Covariance of a wind estimate, ((nn, ne), (en, ee)), m^2/s^2.
Cov2 = tuple[tuple[float, float], tuple[float, float]]
NAN_COV: Cov2 = ((math.nan, math.nan), (math.nan, math.nan))

#: A segment (leg, window) with at least this many fitted (quasi-steady) samples is
#: averaged over those only; with fewer, over all its valid samples.
MIN_SEGMENT_FITTED = 50
#: ``WindEstimate.source`` values.
SOURCE_LOGGED = "logged"
SOURCE_FLIGHT = "flight"


def as_cov2(m: FloatArray) -> Cov2:
    """A 2x2 array as the nested-tuple covariance of the records."""
    a = np.asarray(m, dtype=float).reshape(2, 2)
    return ((float(a[0, 0]), float(a[0, 1])), (float(a[1, 0]), float(a[1, 1])))


def _psd_many(m: FloatArray) -> FloatArray:
    """The symmetric part of each (2, 2) matrix of ``m`` (K, 2, 2) with negative
    eigenvalues clipped to 0 (non-finite ones: the symmetric part)."""
    s = 0.5 * (m + np.swapaxes(m, 1, 2))
    fin = np.all(np.isfinite(s), axis=(1, 2))
    out = s.copy()
    if fin.any():
        w, v = np.linalg.eigh(s[fin])
        out[fin] = (v * np.maximum(w, 0.0)[:, None, :]) @ np.swapaxes(v, 1, 2)
    return out


def _mahalanobis2_many(d: FloatArray, cov: FloatArray) -> FloatArray:
    """``d^T pinv(cov) d`` of each row of ``d`` (K, 2) with each symmetric PSD ``cov``
    (K, 2, 2) (eigenvalues below 1e-15 of the largest count as zero, as
    ``np.linalg.pinv``'s cutoff); NaN where cov is not finite."""
    out = np.full(d.shape[0], math.nan)
    fin = np.all(np.isfinite(cov), axis=(1, 2))
    if fin.any():
        w, v = np.linalg.eigh(cov[fin])
        top = np.max(np.abs(w), axis=1)
        keep = np.abs(w) > 1e-15 * top[:, None]
        proj = np.einsum("kji,kj->ki", v, d[fin])
        q = np.where(keep, proj**2 / np.where(keep, w, 1.0), 0.0).sum(axis=1)
        out[fin] = np.where(top > 0.0, q, 0.0)
    return out


@dataclass(frozen=True)
class RowSpan:
    """Some of the rows ``lo .. hi - 1`` of a :class:`WindArrays` (positions into its
    ``rows``): ``mask`` (length hi - lo) says which. A segment (a leg, a window) is short,
    so it is kept as its span, not as a mask over the whole flight.
    """

    lo: int
    hi: int
    mask: BoolArray

    @property
    def n(self) -> int:
        """Rows held."""
        return int(self.mask.sum())

    @property
    def positions(self) -> NDArray[np.int64]:
        """The held positions into the arrays' rows."""
        return self.lo + np.flatnonzero(self.mask)


#: A segment of the flight's wind arrays: a mask over all their rows, or a RowSpan.
Segment = BoolArray | RowSpan


def as_span(seg: Segment) -> RowSpan:
    """``seg`` as a :class:`RowSpan` (a full-length mask is cut to its first and last
    True)."""
    if isinstance(seg, RowSpan):
        return seg
    m = np.asarray(seg, dtype=bool)
    if not m.any():
        return RowSpan(0, 0, m[:0])
    lo = int(np.argmax(m))
    hi = m.size - int(np.argmax(m[::-1]))
    return RowSpan(lo, hi, m[lo:hi])


def span_of(arr: WindArrays, lo: int, hi: int, *, fitted_only: bool) -> RowSpan:
    """Positions ``lo .. hi - 1`` of ``arr``: their fitted (quasi-steady) rows when
    ``fitted_only`` or when they hold at least :data:`MIN_SEGMENT_FITTED` of them (the
    cleaner ones), else all of them."""
    fit = arr.fitted[lo:hi]
    if fitted_only or int(fit.sum()) >= MIN_SEGMENT_FITTED:
        return RowSpan(lo, hi, fit.copy())
    return RowSpan(lo, hi, np.ones(hi - lo, dtype=bool))


@dataclass(frozen=True)
class WindEstimate:
    """A wind (m/s, north and east) with its covariance.

    Attributes
    ----------
    north, east : float
        Wind, m/s (the air mass's velocity over the ground, paper frame).
    cov : ((c_nn, c_ne), (c_en, c_ee))
        Covariance of (north, east), m^2/s^2: the uncertainty of this *estimate* of the
        mean wind over its span (not the gusts' spread). NaN where unknown.
    source : str
        "logged" (mean of the log's wind topic; its covariance is the HAC variance of that
        mean, the autopilot's own estimation error is not in the log) or "flight" (fitted
        from ground velocity, heading and deflection, :mod:`sttlog.identify.wind`).
    n : int
        Samples averaged.
    t_start, t_end : float
        Span, s of the FlightLog (NaN: not tied to a span).
    """

    north: float
    east: float
    cov: Cov2
    source: str
    n: int = 0
    t_start: float = math.nan
    t_end: float = math.nan

    @property
    def value(self) -> tuple[float, float]:
        """(north, east), m/s."""
        return (self.north, self.east)

    @property
    def cov_matrix(self) -> FloatArray:
        """The covariance as a (2, 2) array, m^2/s^2."""
        return np.array(self.cov, dtype=float)

    @property
    def std(self) -> tuple[float, float]:
        """Standard errors of north and east, m/s."""
        return (math.sqrt(max(self.cov[0][0], 0.0)) if math.isfinite(self.cov[0][0])
                else math.nan,
                math.sqrt(max(self.cov[1][1], 0.0)) if math.isfinite(self.cov[1][1])
                else math.nan)

    @property
    def ci95(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """95% intervals ((lo, hi) north, (lo, hi) east), m/s (normal quantiles)."""
        sn, se = self.std
        return ((self.north - Z95 * sn, self.north + Z95 * sn),
                (self.east - Z95 * se, self.east + Z95 * se))

    def to_json(self) -> dict[str, Any]:
        """``{"north": {"value", "ci95"}, "east": {...}, "cov", "source", "n", ...}``."""
        (nlo, nhi), (elo, ehi) = self.ci95
        out: dict[str, Any] = {
            "north": {"value": json_num(self.north), "ci95": [json_num(nlo), json_num(nhi)]},
            "east": {"value": json_num(self.east), "ci95": [json_num(elo), json_num(ehi)]},
            "cov": [[json_num(v) for v in row] for row in self.cov],
            "source": self.source,
            "n": int(self.n),
        }
        if math.isfinite(self.t_start):
            out["t_start"] = json_num(self.t_start)
            out["t_end"] = json_num(self.t_end)
        return out


@njit(cache=True, nogil=True, inline="always")
def wind_row(psi: FloatArray, d: FloatArray, vx: FloatArray, vy: FloatArray,
             v_air: FloatArray, fit_v: bool, theta: FloatArray, i: int, de: FloatArray
             ) -> tuple[float, float, float, float, float]:
    """Table row ``i``'s instantaneous wind e = v - V u(phi), phi = psi + a_beta d + c_beta
    (eqs. 22-25), m/s, with ``cos phi``, ``sin phi`` and V (``theta[2]`` when ``fit_v``,
    else ``v_air[i]``): ``(e_north, e_east, cos phi, sin phi, V)``; de/dtheta (2, p) into
    ``de`` (:func:`sttlog.identify.windsolve.sample_terms`, the fit's own arithmetic)."""
    vv = theta[2] if fit_v else v_air[i]
    phi = psi[i] + theta[0] * d[i] + theta[1]
    c = math.cos(phi)
    s = math.sin(phi)
    e0, e1 = sample_terms(c, s, d[i], vx[i], vy[i], vv, fit_v, de)
    return e0, e1, c, s, vv


@njit(cache=True, nogil=True)
def wind_terms(psi: FloatArray, d: FloatArray, vx: FloatArray, vy: FloatArray,
               v_air: FloatArray, fit_v: bool, theta: FloatArray, rows: NDArray[np.int64]
               ) -> tuple[FloatArray, FloatArray]:
    """e = v - V u(phi) (n, 2) m/s and de/dtheta (n, 2, p) at the table ``rows``
    (:func:`wind_row`; one pass, each cosine and sine once)."""
    n = rows.size
    p = 3 if fit_v else 2
    e = np.empty((n, 2))
    de = np.empty((n, 2, p))
    for j in range(n):
        e0, e1, _, _, _ = wind_row(psi, d, vx, vy, v_air, fit_v, theta, rows[j], de[j])
        e[j, 0] = e0
        e[j, 1] = e1
    return e, de


@dataclass(frozen=True)
class WindArrays:
    """What segment means of the flight's wind need, on the rows where it is defined.

    The instantaneous wind e and its derivative de/dtheta are not held (on a ten-hour log
    they were 86-115 MB): every segment mean forms them again from the signals and theta
    (:func:`wind_row`, the same arithmetic as the fit's, so the same bits); the signals
    are the table's columns or the identification's own series, shared, not copied.

    Attributes
    ----------
    rows : (m,) int, table rows with a valid instantaneous wind (finite v, psi, delta, V).
    t_table : (n_rows,) s, the table's time base (``t`` gives it on ``rows``).
    n_rows : int, rows of the table (the HAC sums run on the full row index).
    psi : (n_rows,) rad, heading, unwrapped (as the fit used it).
    d : (n_rows,) rad, lag-corrected deflection.
    vx, vy : (n_rows,) m/s, ground velocity north / east.
    v_air : (n_rows,) m/s, the logged airspeed the fit used, or (0,) when V was fitted.
    theta : (p,) the fitted (a_beta, c_beta[, V]) (rad/rad, rad[, m/s]).
    h_theta : (m, p), Bartlett-smoothed influence of theta (``sum_l w(|k-l|) psi_l``, the
        fit's influence psi_l being zero off the fitted rows): gives the cross-covariance
        of a segment's noise with theta.
    cov_theta : (p, p), HAC sandwich covariance of theta.
    lags : int, HAC bandwidth, samples.
    fitted : (m,) bool, rows that entered the fit (quasi-steady).
    """

    rows: NDArray[np.int64]
    t_table: FloatArray
    n_rows: int
    psi: FloatArray
    d: FloatArray
    vx: FloatArray
    vy: FloatArray
    v_air: FloatArray
    theta: FloatArray
    h_theta: FloatArray
    cov_theta: FloatArray
    lags: int
    fitted: BoolArray

    @property
    def fit_v(self) -> bool:
        """True when V was fitted (theta has 3 entries), not logged."""
        return bool(self.theta.size == 3)

    @property
    def t(self) -> FloatArray:
        """(m,) s, the times of ``rows`` (a new array)."""
        return self.t_table[self.rows]

    def time_at(self, position: int) -> float:
        """Time (s) of the ``position``-th of ``rows``."""
        return float(self.t_table[self.rows[position]])

    def terms(self, positions: NDArray[np.int64] | None = None
              ) -> tuple[FloatArray, FloatArray]:
        """e (k, 2) m/s and de/dtheta (k, 2, p) at these positions of ``rows`` (all when
        None), formed again (:func:`wind_terms`)."""
        rows = self.rows if positions is None else self.rows[positions]
        return wind_terms(self.psi, self.d, self.vx, self.vy, self.v_air, self.fit_v,
                          self.theta, np.ascontiguousarray(rows, dtype=np.int64))

    @property
    def e(self) -> FloatArray:
        """(m, 2) m/s, instantaneous wind ``v - V (cos phi, sin phi)`` at the fitted theta
        (formed again, :meth:`terms`)."""
        return self.terms()[0]

    @property
    def de(self) -> FloatArray:
        """(m, 2, p), de/dtheta, theta = (a_beta, c_beta[, V]) (formed again)."""
        return self.terms()[1]


@njit(cache=True, nogil=True)
def _segment_moments(psi: FloatArray, d: FloatArray, vx: FloatArray, vy: FloatArray,
                     v_air: FloatArray, fit_v: bool, theta: FloatArray, h: FloatArray,
                     rows: NDArray[np.int64], lo: NDArray[np.int64], hi: NDArray[np.int64],
                     offs: NDArray[np.int64], mask: BoolArray, lags: int
                     ) -> tuple[NDArray[np.int64], FloatArray, FloatArray, FloatArray,
                                FloatArray]:
    """Of each segment s (positions ``lo[s] .. hi[s] - 1`` held by ``mask[offs[s]:]``):
    rows n, mean e (2,), ``HAC(r, r) / n^2`` (2, 2) of r = e - mean on the rows' span with
    bandwidth ``min(lags, n // 2)``, mean de (2, p) and ``r^T h / n`` (2, p); zeros where
    n < 2. e and de of each held row formed once (:func:`wind_row`): de summed at once, e
    kept on the rows' span (the one scratch array, which the long-run sum needs anyway)
    and demeaned in place; no copies of the arrays."""
    k = lo.size
    p = h.shape[1]
    cnt = np.zeros(k, dtype=np.int64)
    mean = np.zeros((k, 2))
    lrv = np.zeros((k, 2, 2))
    g = np.zeros((k, 2, p))
    c = np.zeros((k, 2, p))
    dej = np.zeros((2, p))
    for s in range(k):
        first = -1
        last = -1
        for j in range(lo[s], hi[s]):
            if mask[offs[s] + j - lo[s]]:
                if first < 0:
                    first = j
                last = j
        if first < 0:
            continue
        rmin = rows[first]
        # e of each held row at its place on the rows' span (zeros between), then r = e - mean
        full = np.zeros((rows[last] - rmin + 1, 2))
        n = 0
        m0 = 0.0
        m1 = 0.0
        for j in range(first, last + 1):
            if mask[offs[s] + j - lo[s]]:
                e0, e1, _, _, _ = wind_row(psi, d, vx, vy, v_air, fit_v, theta, rows[j], dej)
                full[rows[j] - rmin, 0] = e0
                full[rows[j] - rmin, 1] = e1
                n += 1
                m0 += e0
                m1 += e1
                for a in range(p):
                    g[s, 0, a] += dej[0, a]
                    g[s, 1, a] += dej[1, a]
        cnt[s] = n
        if n < 2:
            for a in range(p):
                g[s, 0, a] = 0.0
                g[s, 1, a] = 0.0
            continue
        m0 /= n
        m1 /= n
        mean[s, 0] = m0
        mean[s, 1] = m1
        for j in range(first, last + 1):
            if mask[offs[s] + j - lo[s]]:
                q = rows[j] - rmin
                r0 = full[q, 0] - m0
                r1 = full[q, 1] - m1
                full[q, 0] = r0
                full[q, 1] = r1
                for a in range(p):
                    c[s, 0, a] += r0 * h[j, a]
                    c[s, 1, a] += r1 * h[j, a]
        out = _triangle_long_run_sum(full, max(0, min(lags, n // 2)))
        for a in range(2):
            for b in range(2):
                lrv[s, a, b] = 0.5 * (out[a, b] + out[b, a]) / (n * n)
            for qq in range(p):
                g[s, a, qq] /= n
                c[s, a, qq] /= n
    return cnt, mean, lrv, g, c


def _moments(arr: WindArrays, spans: Sequence[RowSpan]
             ) -> tuple[NDArray[np.int64], FloatArray, FloatArray, FloatArray, FloatArray]:
    """:func:`_segment_moments` of the ``spans`` of ``arr``."""
    lo = np.array([sp.lo for sp in spans], dtype=np.int64)
    hi = np.array([sp.hi for sp in spans], dtype=np.int64)
    offs = np.concatenate([[0], np.cumsum(hi - lo)[:-1]]).astype(np.int64)
    mask = (np.concatenate([sp.mask for sp in spans]) if spans
            else np.zeros(0, dtype=bool)).astype(bool)
    return _segment_moments(arr.psi, arr.d, arr.vx, arr.vy, arr.v_air, arr.fit_v,
                            arr.theta, np.ascontiguousarray(arr.h_theta),
                            np.ascontiguousarray(arr.rows, dtype=np.int64), lo, hi, offs,
                            mask, int(arr.lags))


def segment_winds(arr: WindArrays, segments: Sequence[tuple[Segment, float, float]], *,
                  source: str = SOURCE_FLIGHT) -> list[WindEstimate]:
    """:func:`segment_wind` of each ``(segment, t_start, t_end)``, in one pass."""
    spans = [as_span(m) for m, _, _ in segments]
    if not spans:
        return []
    n, mean, lrv, g, c = _moments(arr, spans)
    gt = np.swapaxes(g, 1, 2)
    cov = _psd_many(lrv + g @ arr.cov_theta @ gt + c @ gt + g @ np.swapaxes(c, 1, 2))
    out = []
    for i, (_, a, b) in enumerate(segments):
        if n[i] < 2:
            out.append(WindEstimate(math.nan, math.nan, NAN_COV, source, int(n[i]), a, b))
        else:
            out.append(WindEstimate(float(mean[i, 0]), float(mean[i, 1]), as_cov2(cov[i]),
                                    source, int(n[i]), a, b))
    return out


def segment_wind(arr: WindArrays, mask: Segment, *, source: str = SOURCE_FLIGHT,
                 t_start: float = math.nan, t_end: float = math.nan) -> WindEstimate:
    """Mean instantaneous wind over the rows ``mask`` (of ``arr.rows``: a mask over them
    all, or a :class:`RowSpan`) and its covariance.

    cov = LRV / n^2 + G S G^T + C G^T + G C^T, with LRV the HAC long-run sum of the
    segment's demeaned e, G the mean of de/dtheta, S = cov(theta) and C the segment's
    cross-covariance with theta. NaN when the segment holds fewer than 2 rows.
    """
    return segment_winds(arr, [(mask, t_start, t_end)], source=source)[0]


@dataclass(frozen=True)
class SegmentTest:
    """One segment of the constancy test.

    Attributes
    ----------
    t_start, t_end : s.
    n : rows averaged.
    deviation : (north, east) m/s, segment wind minus the flight's mean wind.
    chi2 : its squared Mahalanobis length (2 degrees of freedom).
    p_value : chi^2(2) tail probability.
    """

    t_start: float
    t_end: float
    n: int
    deviation: tuple[float, float]
    chi2: float
    p_value: float


@dataclass(frozen=True)
class ConstancyTest:
    """Does one constant wind fit the whole flight? (a test on the segments' residuals)

    Attributes
    ----------
    segments : tuple of SegmentTest (windows or legs).
    chi2 : sum of the segments' chi2.
    dof : 2 (K - 1) for K segments.
    p_value : chi^2(dof) tail probability (1 with fewer than 2 segments).
    alpha : level of the test.
    constant : True when p_value >= alpha (no evidence that the wind changed).
    over : "windows" or "legs": what the segments are.
    """

    segments: tuple[SegmentTest, ...]
    chi2: float
    dof: int
    p_value: float
    alpha: float
    constant: bool
    over: str

    def to_json(self) -> dict[str, Any]:
        """Plain-JSON form."""
        return {
            "over": self.over, "chi2": json_num(self.chi2), "dof": self.dof,
            "p_value": json_num(self.p_value), "alpha": self.alpha, "constant": self.constant,
            "segments": [{"t_start": json_num(s.t_start), "t_end": json_num(s.t_end),
                          "n": s.n, "deviation": [json_num(v) for v in s.deviation],
                          "chi2": json_num(s.chi2), "p_value": json_num(s.p_value)}
                         for s in self.segments],
        }


def constancy_test(arr: WindArrays, segments: Sequence[tuple[Segment, float, float]], *,
                   alpha: float, over: str) -> ConstancyTest:
    """Test the segments' mean winds against the flight's mean over their union.

    Each segment's deviation d_s = w_s - w_all has covariance ~ LRV_s / n_s^2 (1 - n_s / N)
    + (G_s - G) S (G_s - G)^T; the chi2 of the deviations add up to chi^2(2 (K - 1)) when
    the wind is constant. Segments with fewer than 2 rows are left out.
    """
    segs = [(as_span(m), a, b) for m, a, b in segments]
    segs = [s for s in segs if s[0].n >= 2]
    if len(segs) < 2:
        return ConstancyTest((), 0.0, 0, 1.0, alpha, True, over)
    spans = [sp for sp, _, _ in segs]
    n, mean, lrv, g, _ = _moments(arr, spans)
    order = np.argsort([sp.lo for sp in spans], kind="stable")
    los = np.array([spans[i].lo for i in order])
    his = np.array([spans[i].hi for i in order])
    if np.all(los[1:] >= his[:-1]):  # disjoint: the union's means from the segments'
        n_all = int(n.sum())
        w_all = (n[:, None] * mean).sum(axis=0) / n_all
        g_all = (n[:, None, None] * g).sum(axis=0) / n_all
    else:
        union = np.zeros(len(arr.rows), dtype=bool)
        for sp in spans:
            union[sp.lo:sp.hi] |= sp.mask
        n_all = int(union.sum())
        e_u, de_u = arr.terms(np.flatnonzero(union))
        w_all = e_u.mean(axis=0)
        g_all = de_u.mean(axis=0)
        del e_u, de_u
    dg = g - g_all
    cov = _psd_many(lrv * (1.0 - n / n_all)[:, None, None]
                    + dg @ arr.cov_theta @ np.swapaxes(dg, 1, 2))
    d = mean - w_all
    chi2 = _mahalanobis2_many(d, cov)
    pv = [chi2_sf(float(c), 2) for c in chi2]
    out = [SegmentTest(float(a), float(b), int(n[i]), (float(d[i, 0]), float(d[i, 1])),
                       float(chi2[i]), float(pv[i])) for i, (_, a, b) in enumerate(segs)]
    total = float(np.sum(chi2))
    dof = 2 * (len(segs) - 1)
    p = chi2_sf(float(total), dof)  # dof >= 2: two segments at least
    return ConstancyTest(tuple(out), float(total), dof, p, alpha, bool(p >= alpha), over)
