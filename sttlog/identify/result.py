"""Result records of the identification (frozen dataclasses) and their JSON form."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sttlog.identify.bands import AirspeedBands
from sttlog.identify.fit import LinearFit
from sttlog.identify.lag import LagEstimate
from sttlog.identify.regressors import Regressors, sg_derivative
from sttlog.identify.windstats import (
    SOURCE_FLIGHT,
    ConstancyTest,
    RowSpan,
    Segment,
    WindArrays,
    WindEstimate,
    constancy_test,
    segment_wind,
    span_of,
)
from sttlog.jsonsafe import json_num


@dataclass(frozen=True)
class Coefficient:
    """One identified coefficient: psi_dot = a_psi delta_r (17) or beta = a_beta delta_r (18).

    Attributes
    ----------
    value : float, estimate (a_psi in 1/s, a_beta in rad/rad), corrected for the deflection
        noise (errors-in-variables attenuation, see ``attenuation``).
    ci95 : (lo, hi), 95% interval with HAC (Newey-West) standard errors.
    stderr : float, HAC standard error of ``value``.
    r2 : float, R^2 of the OLS fit on the selected samples.
    rmse : float, RMS residual (rad/s for a_psi, rad for a_beta).
    n : int, samples in the fit.
    trim : float, intercept: psi_dot (rad/s) or beta (rad) at delta_r = 0.
    trim_ci95 : (lo, hi), HAC 95% interval of ``trim``.
    maxlags : int, HAC bandwidth, samples.
    robust_value : float, Huber RLM slope (same correction applied).
    n_outliers : int, samples flagged by the robust fit (|residual| > 4 robust scales).
    attenuation : float, reliability ratio var(true delta)/var(measured delta) the OLS slope
        was divided by (1 = no correction).
    """

    value: float
    ci95: tuple[float, float]
    stderr: float
    r2: float
    rmse: float
    n: int
    trim: float
    trim_ci95: tuple[float, float]
    maxlags: int
    robust_value: float
    n_outliers: int
    attenuation: float

    def to_json(self) -> dict[str, Any]:
        """The ``{"value", "ci95", "r2", "n", ...}`` record of coefficients.json."""
        return {
            "value": json_num(self.value),
            "ci95": [json_num(self.ci95[0]), json_num(self.ci95[1])],
            "r2": json_num(self.r2),
            "n": int(self.n),
            "rmse": json_num(self.rmse),
            "stderr": json_num(self.stderr),
            "trim": json_num(self.trim),
            "trim_ci95": [json_num(self.trim_ci95[0]), json_num(self.trim_ci95[1])],
            "hac_maxlags": int(self.maxlags),
            "robust_value": json_num(self.robust_value),
            "n_outliers": int(self.n_outliers),
            "attenuation_correction": json_num(self.attenuation),
        }


#: ``FitData.beta_source``: beta formed with the logged wind or the flight's own.
BETA_LOGGED = "logged wind"
BETA_FLIGHT = "the flight's own wind"

#: ``FlightWind.model``: one wind for the whole flight, or one per window.
WIND_CONSTANT = "constant"
WIND_PER_WINDOW = "per-window"


@dataclass(frozen=True)
class FlightWind:
    """Wind, a_beta and airspeed fitted jointly from the flight (eqs. 17, 22-26).

    On the quasi-steady samples ``v = V (cos phi, sin phi) + w``, ``phi = psi + a_beta
    delta_eff + trim``: ground velocity, heading and lag-corrected deflection give the wind
    (one constant wind, or one per window when a constant one does not fit), a_beta and,
    where no airspeed is logged, V (:func:`sttlog.identify.wind.fit_flight_wind`).

    Attributes
    ----------
    wind : WindEstimate, the flight's mean wind (source "flight"), m/s, with its HAC
        sandwich covariance.
    a_beta : Coefficient, rad/rad, from the joint fit (``rmse`` in rad: the cross-track
        residual over V; ``r2`` of the ground velocity).
    airspeed : float, V, m/s: fitted, or the median of the logged airspeed.
    airspeed_ci95 : (lo, hi) m/s, or None when V is logged (not fitted).
    airspeed_source : "fitted" or "logged".
    model : :data:`WIND_CONSTANT` or :data:`WIND_PER_WINDOW`.
    window_s : float, s, length of the windows of the test and the history.
    windows : tuple of WindEstimate, the wind of each window (the wind history).
    constancy : ConstancyTest, the windows' winds against one constant wind (from the
        constant fit); ``model`` is per-window when it rejects.
    rmse : float, m/s, RMS residual of the ground velocity (per component).
    n : int, samples fitted.
    maxlags : int, HAC bandwidth, samples.
    arrays : WindArrays, what segment means (legs) need; excluded from comparisons.
    """

    wind: WindEstimate
    a_beta: Coefficient
    airspeed: float
    airspeed_ci95: tuple[float, float] | None
    airspeed_source: str
    model: str
    window_s: float
    windows: tuple[WindEstimate, ...]
    constancy: ConstancyTest
    rmse: float
    n: int
    maxlags: int
    arrays: WindArrays = field(repr=False, compare=False)

    def over_rows(self, row_start: int, row_end: int) -> WindEstimate:
        """The mean wind over table rows ``row_start..row_end`` (inclusive), with its
        covariance (segment noise and the fit's parameters, :func:`segment_wind`)."""
        a = self.arrays
        sp = self._rows_span(row_start, row_end)
        pos = sp.positions
        t0 = a.time_at(int(pos[0])) if pos.size else math.nan
        t1 = a.time_at(int(pos[-1])) if pos.size else math.nan
        return segment_wind(a, sp, source=SOURCE_FLIGHT, t_start=t0, t_end=t1)

    def _rows_span(self, row_start: int, row_end: int) -> RowSpan:
        """Table rows row_start..row_end (inclusive) as a span of the arrays (their fitted
        rows where there are enough, :func:`span_of`)."""
        a = self.arrays
        lo = int(np.searchsorted(a.rows, row_start, side="left"))  # rows are sorted
        hi = int(np.searchsorted(a.rows, row_end, side="right"))
        return span_of(a, lo, hi, fitted_only=False)

    def test_rows(self, spans: list[tuple[int, int]], *, alpha: float,
                  over: str = "legs") -> ConstancyTest:
        """The constancy test over table-row spans (inclusive), e.g. the legs."""
        a = self.arrays
        segs: list[tuple[Segment, float, float]] = []
        for i0, i1 in spans:
            sp = self._rows_span(i0, i1)
            pos = sp.positions
            if pos.size:
                segs.append((sp, a.time_at(int(pos[0])), a.time_at(int(pos[-1]))))
        return constancy_test(a, segs, alpha=alpha, over=over)

    def to_json(self) -> dict[str, Any]:
        """The flight fit's part of coefficients.json's ``wind_estimate``."""
        lo_hi = (None if self.airspeed_ci95 is None
                 else [json_num(self.airspeed_ci95[0]), json_num(self.airspeed_ci95[1])])
        return {
            **self.wind.to_json(),
            "a_beta": self.a_beta.to_json(),
            "airspeed": {"value": json_num(self.airspeed), "ci95": lo_hi,
                         "source": self.airspeed_source},
            "model": self.model,
            "window_s": self.window_s,
            "windows": [w.to_json() for w in self.windows],
            "constancy": self.constancy.to_json(),
            "rmse_m_s": json_num(self.rmse),
            "n": self.n,
            "hac_maxlags": self.maxlags,
            "covariance": "HAC (Newey-West, Bartlett) sandwich, Andrews bandwidth",
        }


@dataclass(frozen=True)
class WindComparison:
    """The flight's wind against the logged wind over the same samples.

    Attributes
    ----------
    difference : (north, east) m/s, flight minus logged.
    chi2, p_value : Wald test of a zero difference (2 degrees of freedom), with the two
        covariances added (conservative: both estimates share the gusts of the flight).
    agree : True when p_value >= 0.05.
    """

    difference: tuple[float, float]
    chi2: float
    p_value: float
    agree: bool

    def to_json(self) -> dict[str, Any]:
        """Plain-JSON form."""
        return {"north": json_num(self.difference[0]), "east": json_num(self.difference[1]),
                "chi2": json_num(self.chi2), "p_value": json_num(self.p_value),
                "agree": self.agree}


@dataclass(frozen=True)
class Selection:
    """Which samples entered the fits.

    Attributes
    ----------
    threshold : float, rad/s, quasi-steady limit on |d delta_eff / dt|.
    threshold_source : str, "argument" or how the default was formed.
    n_total : int, rows of the log.
    n_valid : int, rows with finite delta_r and psi_dot.
    n_selected : int, valid rows that are quasi-steady.
    """

    threshold: float
    threshold_source: str
    n_total: int
    n_valid: int
    n_selected: int


@dataclass(frozen=True)
class FitSamples:
    """The samples of one line fit (``FitData.psi_samples``, ``FitData.beta_samples``).

    Attributes
    ----------
    rows : (n_fit,) int, row indices into the table, increasing.
    x : (n_fit,) rad, lag-corrected deflection at those rows.
    y : (n_fit,) psi_dot (rad/s) or beta (rad) at those rows.
    residuals : (n_fit,) OLS residuals of the fit (units of y).
    """

    rows: NDArray[np.int64]
    x: NDArray[np.float64]
    y: NDArray[np.float64]
    residuals: NDArray[np.float64]


@dataclass(frozen=True)
class FitData:
    """Arrays behind an identification, kept for the report (not part of the JSON).

    Only the full-length series the fits were made from are kept; each fit's own samples
    (rows, x, y, residuals) and the deflection rate are derived from them when asked
    (:meth:`psi_samples`, :meth:`beta_samples`, :attr:`delta_rate`), equal to what the
    fits used: on a ten-hour log that is 123 MB not held for the rest of the analysis.

    Attributes
    ----------
    regressors : Regressors
    delta_eff : (n,) rad, lag-corrected deflection.
    selected : (n,) bool, quasi-steady and finite (psi_dot fit).
    psi_fit, beta_fit : LinearFit (beta_fit None without wind).
    lag : LagEstimate
    beta : (n,) rad or None, the sideslip the beta fit used: formed with the logged wind
        (``regressors.beta``) or, without a wind topic, with the flight's own wind.
    beta_source : :data:`BETA_LOGGED` or :data:`BETA_FLIGHT`.
    """

    regressors: Regressors
    delta_eff: NDArray[np.float64]
    selected: NDArray[np.bool_]
    psi_fit: LinearFit
    beta_fit: LinearFit | None
    lag: LagEstimate
    beta: NDArray[np.float64] | None = None
    beta_source: str = "logged wind"

    @property
    def delta_rate(self) -> NDArray[np.float64]:
        """(n,) rad/s, the derivative of ``delta_eff`` the quasi-steady selection used
        (:func:`sttlog.identify.select.quasi_steady`), computed again."""
        return sg_derivative(self.delta_eff, self.regressors.dt)

    @property
    def psi_rows(self) -> NDArray[np.int64]:
        """(n_fit,) row indices of the psi_dot fit's samples: the selected rows."""
        return np.flatnonzero(self.selected)

    @property
    def beta_rows(self) -> NDArray[np.int64] | None:
        """(n_fit,) row indices of the beta fit's samples (selected, beta finite), or None
        without a beta fit."""
        if self.beta_fit is None or self.beta is None:
            return None
        return np.flatnonzero(self.selected & np.isfinite(self.beta))

    def psi_samples(self) -> FitSamples:
        """The psi_dot fit's samples (eq. 17): delta_eff and psi_dot on :attr:`psi_rows`,
        with the fit's residuals."""
        rows = self.psi_rows
        x, y = self.delta_eff[rows], self.regressors.psi_dot[rows]
        return FitSamples(rows, x, y, self.psi_fit.residuals(x, y))

    def beta_samples(self) -> FitSamples | None:
        """The beta fit's samples (eq. 18), or None without a beta fit."""
        rows = self.beta_rows
        if rows is None or self.beta is None or self.beta_fit is None:
            return None
        x, y = self.delta_eff[rows], self.beta[rows]
        return FitSamples(rows, x, y, self.beta_fit.residuals(x, y))


@dataclass(frozen=True)
class Identification:
    """Identified skid-to-turn coefficients and derived constants.

    Attributes
    ----------
    a_psi : Coefficient, 1/s (eq. 17).
    a_beta : Coefficient or None, rad/rad (eq. 18); None when no wind was logged.
    airspeed : float, V, m/s, median airspeed.
    delta_max : float, delta_r_max, rad.
    delta_max_source : str, "argument", "config" or "observed 99.5th percentile of |delta_r|".
    rho : float, minimum turn radius V / (|a_psi| delta_max), m.
    beta_hat : float or None, -a_beta delta_max, rad.
    lag_s : float, actuator lag applied before the fits, s.
    lag_model : str, "delay" or "first-order" (lag_s is then a time constant).
    trim : dict, {"psi_dot": rad/s, "beta": rad or None} intercepts of the fits.
    selection : Selection
    warnings : tuple of str, things a flight-test engineer must read before signing off.
    psi_dot_source : str, where psi_dot came from.
    deflection_noise : float, estimated white-noise std of delta_r, rad.
    flight_wind : FlightWind or None, the wind, a_beta and V fitted from the flight itself
        (None when the fit was not possible: the warnings say why).
    logged_wind : WindEstimate or None, the mean of the log's wind topic over the same
        samples (None without a wind topic).
    wind_comparison : WindComparison or None, flight against logged wind (both present).
    airspeed_bands : AirspeedBands or None, per-airspeed-band fits (airspeed varying by
        more than 10%).
    data : FitData, arrays for the report (excluded from comparisons and repr).
    """

    a_psi: Coefficient
    a_beta: Coefficient | None
    airspeed: float
    delta_max: float
    delta_max_source: str
    rho: float
    beta_hat: float | None
    lag_s: float
    lag_model: str
    trim: dict[str, float | None]
    selection: Selection
    warnings: tuple[str, ...]
    psi_dot_source: str
    deflection_noise: float
    flight_wind: FlightWind | None = None
    logged_wind: WindEstimate | None = None
    wind_comparison: WindComparison | None = None
    airspeed_bands: AirspeedBands | None = None
    data: FitData | None = field(default=None, repr=False, compare=False)

    @property
    def wind_source(self) -> str | None:
        """"flight", "logged", "both" or None: which wind estimates exist."""
        if self.flight_wind is not None and self.logged_wind is not None:
            return "both"
        if self.flight_wind is not None:
            return "flight"
        return "logged" if self.logged_wind is not None else None

    def wind_json(self) -> dict[str, Any] | None:
        """coefficients.json ``wind_estimate``: ``{"north": {"value", "ci95"}, "east": {...},
        "source"}`` (m/s) -- the wind the legs use (the logged one when the log has one),
        plus ``flight``, ``logged`` and ``difference`` where they exist."""
        src = self.wind_source
        if src is None:
            return None
        used = self.logged_wind if self.logged_wind is not None else self.flight_wind.wind \
            if self.flight_wind is not None else None
        assert used is not None
        base = used.to_json()
        out: dict[str, Any] = {"north": base["north"], "east": base["east"],
                               "cov": base["cov"], "source": src}
        if self.flight_wind is not None:
            out["flight"] = self.flight_wind.to_json()
        if self.logged_wind is not None:
            out["logged"] = self.logged_wind.to_json()
        if self.wind_comparison is not None:
            out["difference"] = self.wind_comparison.to_json()
        return out

    def to_json(self) -> dict[str, Any]:
        """coefficients.json content (JSON-serialisable dict)."""
        s = self.selection
        return {
            "a_psi": self.a_psi.to_json(),
            "a_beta": self.a_beta.to_json() if self.a_beta is not None else None,
            "airspeed": json_num(self.airspeed),
            "delta_max": json_num(self.delta_max),
            "delta_max_source": self.delta_max_source,
            "rho": json_num(self.rho),
            "beta_hat": json_num(self.beta_hat),
            "lag_s": json_num(self.lag_s),
            "lag_model": self.lag_model,
            "trim": {k: json_num(v) for k, v in self.trim.items()},
            "selection": {
                "quasi_steady_threshold_rad_s": json_num(s.threshold),
                "threshold_source": s.threshold_source,
                "n_total": s.n_total,
                "n_valid": s.n_valid,
                "n_selected": s.n_selected,
            },
            "psi_dot_source": self.psi_dot_source,
            "deflection_noise_rad": json_num(self.deflection_noise),
            "wind_estimate": self.wind_json(),
            "airspeed_bands": (self.airspeed_bands.to_json()
                               if self.airspeed_bands is not None else None),
            "warnings": list(self.warnings),
            "units": {
                "a_psi": "1/s",
                "a_beta": "rad/rad",
                "airspeed": "m/s",
                "delta_max": "rad",
                "rho": "m",
                "beta_hat": "rad",
                "lag_s": "s",
                "wind_estimate": "m/s (north, east); cov m^2/s^2",
            },
        }
