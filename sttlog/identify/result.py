"""Result records of the identification (frozen dataclasses) and their JSON form."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sttlog.identify.fit import LinearFit
from sttlog.identify.lag import LagEstimate
from sttlog.identify.regressors import Regressors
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
class FitData:
    """Arrays behind an identification, kept for the report (not part of the JSON).

    Attributes
    ----------
    regressors : Regressors
    delta_eff : (n,) rad, lag-corrected deflection.
    delta_rate : (n,) rad/s, its derivative.
    selected : (n,) bool, quasi-steady and finite (psi_dot fit).
    psi_fit, beta_fit : LinearFit (beta_fit None without wind).
    psi_rows, beta_rows : (n_fit,) int, row indices (into the table) of each fit's samples.
    lag : LagEstimate
    """

    regressors: Regressors
    delta_eff: NDArray[np.float64]
    delta_rate: NDArray[np.float64]
    selected: NDArray[np.bool_]
    psi_fit: LinearFit
    beta_fit: LinearFit | None
    psi_rows: NDArray[np.int64]
    beta_rows: NDArray[np.int64] | None
    lag: LagEstimate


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
    data: FitData | None = field(default=None, repr=False, compare=False)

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
            "warnings": list(self.warnings),
            "units": {
                "a_psi": "1/s",
                "a_beta": "rad/rad",
                "airspeed": "m/s",
                "delta_max": "rad",
                "rho": "m",
                "beta_hat": "rad",
                "lag_s": "s",
            },
        }
