"""Airspeed dependence of the coefficients: fits per airspeed band (paper eqs. 17-21).

The paper holds a_psi and a_beta constant at one airspeed; eqs. (19)-(21) make them depend
on V. Where the airspeed varies by more than :data:`BAND_SPREAD` within a flight
((95th - 5th percentile) / median of the quasi-steady samples), the quasi-steady samples
are split into :data:`N_BANDS` bands of equal count and each band gets its own a_psi and
a_beta line (HAC intervals, :func:`sttlog.identify.fit.fit_line`). Two one-parameter
models of a_psi are compared on all the samples,

    constant:      psi_dot = a delta + c
    proportional:  psi_dot = k V delta + c           (a_psi = k V)

by their residual sums of squares, and both are tested as restrictions of
``psi_dot = (a0 + a1 (V - Vm)) delta + c`` (HAC Wald tests: a1 = 0 for the constant,
a0 - a1 Vm = 0 for the proportional model).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sttlog.distributions import chi2_sf
from sttlog.errors import IdentificationError
from sttlog.identify.fit import fit_line, hac_cov, hac_maxlags, ols
from sttlog.jsonsafe import json_num

FloatArray = NDArray[np.float64]

#: Relative airspeed spread above which bands are fitted.
BAND_SPREAD = 0.10
#: Bands of equal sample count.
N_BANDS = 3
#: Fewest samples of a band.
MIN_BAND_SAMPLES = 50


@dataclass(frozen=True)
class BandFit:
    """The coefficients over one airspeed band.

    Attributes
    ----------
    v_lo, v_hi, v_mean : m/s, the band's range and mean airspeed.
    n : samples.
    a_psi : (value, lo, hi), 1/s, 95% HAC interval.
    a_beta : (value, lo, hi) rad/rad, or None without beta.
    """

    v_lo: float
    v_hi: float
    v_mean: float
    n: int
    a_psi: tuple[float, float, float]
    a_beta: tuple[float, float, float] | None


@dataclass(frozen=True)
class AirspeedBands:
    """Per-band coefficients and the constant-vs-proportional comparison of a_psi.

    Attributes
    ----------
    spread : relative airspeed spread of the quasi-steady samples.
    bands : tuple of BandFit, slowest first.
    rss_constant, rss_proportional : residual sums of squares of the two models, rad^2/s^2.
    p_constant, p_proportional : HAC Wald p-values of each model as a restriction of the
        general one (small: the model is rejected).
    proportional_better : True when a_psi = k V has the smaller residual sum.
    k : float, 1/m, the proportional model's a_psi / V.
    verdict : one sentence for the report.
    """

    spread: float
    bands: tuple[BandFit, ...]
    rss_constant: float
    rss_proportional: float
    p_constant: float
    p_proportional: float
    proportional_better: bool
    k: float
    verdict: str

    def to_json(self) -> dict[str, Any]:
        """coefficients.json ``airspeed_bands``."""
        def trip(v: tuple[float, float, float] | None) -> dict[str, Any] | None:
            if v is None:
                return None
            return {"value": json_num(v[0]), "ci95": [json_num(v[1]), json_num(v[2])]}

        return {
            "spread": json_num(self.spread),
            "bands": [{"airspeed_min": json_num(b.v_lo), "airspeed_max": json_num(b.v_hi),
                       "airspeed_mean": json_num(b.v_mean), "n": b.n,
                       "a_psi": trip(b.a_psi), "a_beta": trip(b.a_beta)}
                      for b in self.bands],
            "rss_constant": json_num(self.rss_constant),
            "rss_proportional": json_num(self.rss_proportional),
            "p_constant": json_num(self.p_constant),
            "p_proportional": json_num(self.p_proportional),
            "proportional_better": self.proportional_better,
            "k_per_m": json_num(self.k),
            "verdict": self.verdict,
        }


def airspeed_spread(v: FloatArray) -> float:
    """(95th - 5th percentile) / median of the finite values of ``v``."""
    v = np.asarray(v, dtype=float)
    v = v[np.isfinite(v)]
    if v.size < 10:
        return 0.0
    lo, med, hi = np.percentile(v, [5.0, 50.0, 95.0])
    return float((hi - lo) / med) if med > 0 else 0.0


def _slope(x: FloatArray, y: FloatArray, lam: float) -> tuple[float, float, float]:
    f = fit_line(x, y)
    return (f.slope / lam, f.slope_ci95[0] / lam, f.slope_ci95[1] / lam)


def _rss(y: FloatArray, X: FloatArray) -> float:
    beta, *_ = np.linalg.lstsq(X, y, rcond=None)
    r = y - X @ beta
    return float(r @ r)


def fit_bands(airspeed: FloatArray, delta_eff: FloatArray, psi_dot: FloatArray,
              beta: FloatArray | None, selected: NDArray[np.bool_], *,
              attenuation: float = 1.0) -> AirspeedBands | None:
    """Per-band fits where the airspeed varies by more than :data:`BAND_SPREAD`.

    Parameters
    ----------
    airspeed : (n,) m/s, logged airspeed (NaN where not logged).
    delta_eff : (n,) rad, lag-corrected deflection.
    psi_dot : (n,) rad/s.
    beta : (n,) rad, or None.
    selected : (n,) bool, the quasi-steady samples of the fits.
    attenuation : errors-in-variables factor the slopes are divided by (as in the fits).

    Returns
    -------
    AirspeedBands, or None when the airspeed varies less (or too few samples per band).
    """
    v = np.asarray(airspeed, dtype=float)
    ok = np.asarray(selected, dtype=bool) & np.isfinite(v) & np.isfinite(delta_eff) \
        & np.isfinite(psi_dot)
    spread = airspeed_spread(v[ok])
    if spread <= BAND_SPREAD or ok.sum() < N_BANDS * MIN_BAND_SAMPLES:
        return None
    edges = np.percentile(v[ok], np.linspace(0.0, 100.0, N_BANDS + 1))
    bands = []
    for i in range(N_BANDS):
        hi_ok = v <= edges[i + 1] if i == N_BANDS - 1 else v < edges[i + 1]
        m = ok & (v >= edges[i]) & hi_ok
        if m.sum() < MIN_BAND_SAMPLES:
            return None
        try:
            ap = _slope(delta_eff[m], psi_dot[m], attenuation)
            ab = None
            if beta is not None:
                mb = m & np.isfinite(beta)
                if mb.sum() >= MIN_BAND_SAMPLES:
                    ab = _slope(delta_eff[mb], beta[mb], attenuation)
        except IdentificationError:
            return None  # a band without excitation: no per-band figures
        bands.append(BandFit(float(edges[i]), float(edges[i + 1]), float(v[m].mean()),
                             int(m.sum()), ap, ab))
    d, y, vv = delta_eff[ok], psi_dot[ok], v[ok]
    vm = float(vv.mean())
    one = np.ones_like(d)
    rss_c = _rss(y, np.column_stack([d, one]))
    rss_p = _rss(y, np.column_stack([vv * d, one]))
    X = np.column_stack([d, (vv - vm) * d, one])
    fit = ols(y, X)
    lags, _ = hac_maxlags(fit.resid)
    b, cov = fit.params, hac_cov(X, fit, lags)

    def wald(r: FloatArray) -> float:
        val = float(r @ b)
        var = float(r @ cov @ r)
        return chi2_sf(val * val / var, 1) if var > 0 else math.nan

    p_c = wald(np.array([0.0, 1.0, 0.0]))
    p_p = wald(np.array([1.0, -vm, 0.0]))
    k_fit, *_ = np.linalg.lstsq(np.column_stack([vv * d, one]), y, rcond=None)
    better = rss_p < rss_c
    which = "proportional to V (a_psi = k V)" if better else "constant"
    verdict = (
        f"airspeed varies by {100 * spread:.0f}% (5th-95th percentile over the median): "
        f"a_psi {which} fits better (residual sums {rss_p:.4g} proportional, {rss_c:.4g} "
        f"constant); as restrictions of a_psi linear in V, constant p = {p_c:.2g}, "
        f"proportional p = {p_p:.2g}"
    )
    return AirspeedBands(spread, tuple(bands), rss_c, rss_p, p_c, p_p, bool(better),
                         float(k_fit[0]) / attenuation, verdict)
