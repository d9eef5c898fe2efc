"""identify(): the stages composed -- regressors, lag, selection, fits, derived figures.

    psi_dot = a_psi delta_r + trim_psi        (17, with a trim offset)
    beta    = a_beta delta_r + trim_beta      (18, with a trim offset)

fitted on quasi-steady samples (assumption 4) after the actuator lag is applied.
"""

from __future__ import annotations

import math

import numpy as np
from threadpoolctl import threadpool_limits

from sttlog.angles import unwrap, wrap_pi
from sttlog.errors import IdentificationError, InputError
from sttlog.flightlog import FlightLog
from sttlog.identify.bands import fit_bands
from sttlog.identify.fit import LinearFit, fit_line
from sttlog.identify.lag import (
    LAG_MODELS,
    LagEstimate,
    apply_lag,
    estimate_lag,
    line_r2,
    noise_gain,
)
from sttlog.identify.regressors import Regressors, build_regressors, segments
from sttlog.identify.result import (
    BETA_FLIGHT,
    BETA_LOGGED,
    WIND_PER_WINDOW,
    Coefficient,
    FitData,
    FlightWind,
    Identification,
    Selection,
    WindComparison,
)
from sttlog.identify.select import (
    DEFAULT_RATE_FRACTION,
    quasi_steady,
    white_noise_std,
)
from sttlog.identify.wind import compare, fit_flight_wind, logged_mean
from sttlog.identify.windstats import WindEstimate
from sttlog.io.readinfo import Derived

#: Fewest rows a log must hold to be considered at all.
MIN_SAMPLES = 100
#: Fewest quasi-steady samples a fit needs.
MIN_FIT_SAMPLES = 50
#: Percentile of |delta_r| used as delta_max when none is given.
DELTA_MAX_PERCENTILE = 99.5
DELTA_MAX_OBSERVED = "observed 99.5th percentile of |delta_r|"


def _delta_max(
    delta_r: np.ndarray, delta_max: float | None, source: str
) -> tuple[float, str]:
    if delta_max is not None:
        d = float(delta_max)
        if not (math.isfinite(d) and d > 0.0):
            raise InputError(f"delta_max must be a finite number > 0 rad, got {delta_max!r}")
        return d, source
    return float(np.nanpercentile(np.abs(delta_r), DELTA_MAX_PERCENTILE)), DELTA_MAX_OBSERVED


def log_regressors(log: FlightLog) -> Regressors:
    """The regressors of ``log`` (eqs. 17-18): its ``r`` used only where the reader measured
    it (``log.read.yaw_rate_measured``), else the Savitzky-Golay derivative of psi.

    The one place that decides; :func:`identify` keeps what it used in
    ``Identification.data.regressors`` for the report and the recording.
    """
    return build_regressors(log.table, use_r=log.read.yaw_rate_measured)


def measured_airspeed(log: FlightLog) -> np.ndarray:
    """The log's airspeed where an airspeed topic gave it (m/s), NaN elsewhere: the table's
    column, unless the reader derived it from the logged wind."""
    air = log.table["airspeed"].to_numpy(dtype=float)
    if Derived.AIRSPEED_DERIVED in log.read.derived:
        return np.full(air.size, np.nan)
    return air


def _flight_wind(log: FlightLog, reg: Regressors, delta_eff: np.ndarray, sel: np.ndarray,
                 attenuation: float) -> tuple[FlightWind | None, str]:
    """The flight's own wind fit (:mod:`sttlog.identify.wind`), or None and why not."""
    tab = log.table
    air = measured_airspeed(log)
    logged_air = air if np.isfinite(air).mean() >= 0.5 else None
    try:
        fw = fit_flight_wind(
            reg.t, unwrap(tab["psi"].to_numpy(dtype=float)), tab["vx"].to_numpy(dtype=float),
            tab["vy"].to_numpy(dtype=float), delta_eff, sel, airspeed=logged_air,
            attenuation=attenuation)
    except IdentificationError as err:
        return None, str(err)
    return fw, ""


def flight_beta(log: FlightLog, fw: FlightWind) -> np.ndarray:
    """beta (rad) formed with the flight's own wind: the wind of each sample's window."""
    tab = log.table
    t = tab["t"].to_numpy(dtype=float)
    wx = np.full(t.size, fw.wind.north)
    wy = np.full(t.size, fw.wind.east)
    if fw.model == WIND_PER_WINDOW and fw.windows:
        starts = np.array([w.t_start for w in fw.windows])
        k = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(fw.windows) - 1)
        wx = np.array([w.north for w in fw.windows])[k]
        wy = np.array([w.east for w in fw.windows])[k]
    ax = tab["vx"].to_numpy(dtype=float) - wx
    ay = tab["vy"].to_numpy(dtype=float) - wy
    with np.errstate(invalid="ignore"):
        return np.asarray(wrap_pi(np.arctan2(ay, ax) - unwrap(tab["psi"].to_numpy(dtype=float))),
                          dtype=float)


def _logged_wind(reg: Regressors, sel: np.ndarray, fw: FlightWind | None
                 ) -> tuple[WindEstimate | None, WindComparison | None]:
    """Mean logged wind over the flight fit's samples (or the quasi-steady ones) and, with
    the flight's wind, their comparison."""
    if reg.beta is None:
        return None, None
    n = reg.t.size
    rows = fw.arrays.rows[fw.arrays.fitted] if fw is not None else np.flatnonzero(sel)
    logged = logged_mean(reg.t, reg.wx, reg.wy, rows, n)
    if not math.isfinite(logged.north):
        return None, None
    return logged, (compare(fw.wind, logged) if fw is not None else None)


def _signal_std(x: np.ndarray, noise_std: float) -> float:
    """Standard deviation of x once its white noise (std ``noise_std``) is removed."""
    return math.sqrt(max(float(np.nanvar(x)) - noise_std**2, 0.0))


def _coefficient(fit: LinearFit, x: np.ndarray, y: np.ndarray, noise_var: float
                 ) -> Coefficient:
    """Coefficient from an OLS fit of the samples ``x, y``, corrected for the attenuation
    by deflection noise.

    With x = s + e (e noise of variance noise_var) the OLS slope tends to
    a * var(s) / var(x); dividing by lambda = 1 - noise_var / var(x) removes that bias
    (errors-in-variables, method of moments). lambda is kept in [0.5, 1].
    """
    var_x = float(np.var(x))
    lam = 1.0 - noise_var / var_x if var_x > 0.0 else 1.0
    lam = min(1.0, max(0.5, lam))
    value = fit.slope / lam
    xm, ym = float(np.mean(x)), float(np.mean(y))
    trim = ym - value * xm
    shift = trim - fit.intercept
    return Coefficient(
        value=value,
        ci95=(fit.slope_ci95[0] / lam, fit.slope_ci95[1] / lam),
        stderr=fit.slope_se / lam,
        r2=fit.r2,
        rmse=fit.rmse,
        n=fit.n,
        trim=trim,
        trim_ci95=(fit.intercept_ci95[0] + shift, fit.intercept_ci95[1] + shift),
        maxlags=fit.maxlags,
        robust_value=fit.robust_slope / lam,
        n_outliers=int(fit.outliers.sum()),
        attenuation=lam,
    )


def _gap_warning(reg: Regressors) -> str | None:
    """Describe time steps > 1.5 dt and NaN runs > 0.5 s in delta_r / psi_dot."""
    big_steps = int(np.sum(np.diff(reg.t) > 1.5 * reg.dt))
    ok = np.isfinite(reg.delta_r) & np.isfinite(reg.psi_dot)
    runs = [(i1 - i0) * reg.dt for i0, i1 in segments(~ok)]
    long_runs = [d for d in runs if d > 0.5]
    if not big_steps and not long_runs:
        return None
    parts = []
    if long_runs:
        parts.append(
            f"{len(long_runs)} gap(s) in delta_r / yaw rate totalling {sum(long_runs):.1f} s"
        )
    if big_steps:
        parts.append(f"{big_steps} time step(s) longer than 1.5 sample intervals")
    return "gaps: " + "; ".join(parts) + " (gap samples are left out of the fits)"


def _fit_warnings(name: str, coef: Coefficient, fit: LinearFit) -> list[str]:
    out = []
    if coef.r2 < 0.9:
        out.append(
            f"{name}: R^2 = {coef.r2:.2f} is low; the linear quasi-steady model explains the "
            "data poorly (unmodelled dynamics, noise or a wrong deflection channel)"
        )
    lo, hi = coef.ci95
    if lo <= 0.0 <= hi:
        out.append(f"{name}: the 95% interval [{lo:.4g}, {hi:.4g}] contains 0")
    if coef.n_outliers > 0.01 * coef.n:
        out.append(
            f"{name}: {coef.n_outliers} of {coef.n} samples ({100 * coef.n_outliers / coef.n:.1f}%)"
            " are outliers of the robust fit"
        )
    half = 0.5 * (hi - lo)
    if abs(coef.robust_value - coef.value) > half:
        out.append(
            f"{name}: robust (Huber) slope {coef.robust_value:.4g} differs from least squares "
            f"{coef.value:.4g} by more than the interval half-width: check the outliers"
        )
    if coef.value != 0.0 and half / abs(coef.value) > 0.1:
        out.append(f"{name}: the 95% interval is wider than +-10% of the value")
    return out


def identify(
    log: FlightLog,
    *,
    delta_max: float | None = None,
    delta_max_source: str = "argument",
    lag_s: float | None = None,
    lag_model: str = "first-order",
    max_lag_s: float = 0.5,
    quasi_steady_rate: float | None = None,
) -> Identification:
    """Identify a_psi and a_beta (eqs. 17-18) and the derived constants from a flight log.

    The linear algebra here is products of tall, narrow arrays ((n, 2) and (n, 3)): it runs
    on one BLAS thread (``threadpoolctl``), since BLAS's threads cost more in waking and
    spinning than they save (on the hour-long log, 2.4 s of CPU against 1.25 s; the same
    wall time).

    Parameters
    ----------
    log : FlightLog
        Table in the paper's frame (x north, y east, psi clockwise from north), SI, rad.
    delta_max : float, optional
        delta_r_max, rad (from the vehicle config). Default: the observed 99.5th
        percentile of |delta_r|.
    delta_max_source : str
        Where a given ``delta_max`` came from, as the result names it ("argument",
        "config").
    lag_s : float, optional
        Actuator lag to apply, s; default: estimated (delay and first-order models scanned).
    lag_model : str
        Model of a given ``lag_s``: "first-order" (time constant) or "delay".
    max_lag_s : float
        Upper end of the lag scan, s.
    quasi_steady_rate : float, optional
        Quasi-steady threshold on |d delta_eff/dt|, rad/s; default 0.5 delta_max per s.

    Returns
    -------
    Identification

    Raises
    ------
    IdentificationError
        Too few samples, or delta_r constant (no excitation): the message says which.
    """
    with threadpool_limits(1, user_api="blas"):
        return _identify(log, delta_max, delta_max_source, lag_s, lag_model, max_lag_s,
                         quasi_steady_rate)


def _identify(log: FlightLog, delta_max: float | None, delta_max_source: str,
              lag_s: float | None, lag_model: str, max_lag_s: float,
              quasi_steady_rate: float | None) -> Identification:
    table = log.table
    n_total = len(table)
    if n_total < MIN_SAMPLES:
        raise IdentificationError(
            f"too few samples: the log holds {n_total} rows, identification needs at least "
            f"{MIN_SAMPLES}; log a longer test card"
        )
    reg = log_regressors(log)
    valid = np.isfinite(reg.delta_r) & np.isfinite(reg.psi_dot)
    n_valid = int(valid.sum())
    if n_valid < MIN_SAMPLES:
        raise IdentificationError(
            f"too few samples: only {n_valid} of {n_total} rows have both delta_r and a yaw "
            f"rate; identification needs at least {MIN_SAMPLES}"
        )
    sigma = white_noise_std(reg.delta_r)
    spread = _signal_std(reg.delta_r[valid], sigma)
    if spread <= max(sigma, 1e-4):
        raise IdentificationError(
            f"delta_r is constant (signal std {spread:.2e} rad against noise {sigma:.2e} rad): the "
            "coefficients cannot be identified without excitation; fly steps or doublets of "
            "the side-force surface in both directions"
        )
    dmax, dmax_source = _delta_max(reg.delta_r, delta_max, delta_max_source)

    warnings: list[str] = [f"log reader: {w.message}" for w in log.read.warnings]
    if lag_s is None:
        lag = estimate_lag(
            reg.delta_r, reg.psi_dot, reg.dt, max_lag_s=max_lag_s, noise_var=sigma**2
        )
        if lag.at_bound:
            warnings.append(
                f"actuator lag at the top of the scanned range ({max_lag_s} s): the true lag "
                "may be larger, or delta_r is not the channel that turns the vehicle"
            )
    else:
        if lag_model not in LAG_MODELS:
            raise InputError(f"lag_model must be one of {LAG_MODELS}, got {lag_model!r}")
        lag = LagEstimate(
            lag_s=float(lag_s), model=lag_model,
            r2=line_r2(apply_lag(reg.delta_r, reg.dt, float(lag_s), lag_model), reg.psi_dot),
            r2_zero=line_r2(reg.delta_r, reg.psi_dot), grid_s=np.zeros(0), curves={},
            at_bound=False,
        )
    delta_eff = apply_lag(reg.delta_r, reg.dt, lag.lag_s, lag.model)

    if quasi_steady_rate is None:
        threshold = DEFAULT_RATE_FRACTION * dmax
        threshold_source = f"default: {DEFAULT_RATE_FRACTION} delta_max per second"
    else:
        threshold = float(quasi_steady_rate)
        threshold_source = "argument"
    steady, _ = quasi_steady(delta_eff, reg.dt, threshold)  # the rate: FitData.delta_rate
    sel = steady & np.isfinite(reg.psi_dot)
    n_sel = int(sel.sum())
    selection = Selection(threshold, threshold_source, n_total, n_valid, n_sel)
    if n_sel < MIN_FIT_SAMPLES:
        raise IdentificationError(
            f"too few quasi-steady samples: {n_sel} rows have |d delta_r/dt| <= "
            f"{threshold:.3g} rad/s (need {MIN_FIT_SAMPLES}); hold each deflection longer"
        )
    x_sel = delta_eff[sel]
    if _signal_std(x_sel, sigma) <= max(sigma, 1e-4):
        raise IdentificationError(
            "delta_r is constant over the quasi-steady samples: no excitation to identify "
            "the coefficients; fly steps of several sizes in both directions"
        )
    noise_var = sigma**2 * noise_gain(reg.dt, lag.lag_s, lag.model)

    y_sel = reg.psi_dot[sel]
    psi_fit = fit_line(x_sel, y_sel)
    a_psi = _coefficient(psi_fit, x_sel, y_sel, noise_var)
    del y_sel
    warnings += _fit_warnings("a_psi", a_psi, psi_fit)

    flight_wind, flight_note = _flight_wind(log, reg, delta_eff, sel, a_psi.attenuation)
    a_beta: Coefficient | None = None
    beta_fit: LinearFit | None = None
    beta, beta_source = reg.beta, BETA_LOGGED
    if reg.beta is None and flight_wind is not None:
        a_beta = flight_wind.a_beta
        beta, beta_source = flight_beta(log, flight_wind), BETA_FLIGHT
        free_v = " and the airspeed V" if flight_wind.airspeed_source == "fitted" else ""
        warnings.append(
            f"no wind topic in the log: the wind, a_beta{free_v} were fitted jointly from the "
            "ground velocity, heading and deflection (the wind of the flight itself, eqs. 22-26)")
    elif reg.beta is None:
        warnings.append(
            "no wind in the log and the wind could not be fitted from the flight "
            f"({flight_note}): beta (air-relative velocity direction minus heading) cannot "
            "be formed, so a_beta was not identified; a_psi was fitted alone"
        )
    elif flight_note:
        warnings.append(f"the wind was not fitted from the flight beside the logged one: "
                        f"{flight_note}")
    if beta is not None:
        bsel = sel & np.isfinite(beta)
        if int(bsel.sum()) < MIN_FIT_SAMPLES:
            warnings.append(
                f"only {int(bsel.sum())} quasi-steady samples have wind and velocity: a_beta "
                "was not identified"
            )
            a_beta = None
        else:
            x_b, y_b = delta_eff[bsel], beta[bsel]
            beta_fit = fit_line(x_b, y_b)
            if beta_source == BETA_LOGGED:
                a_beta = _coefficient(beta_fit, x_b, y_b, noise_var)
                warnings += _fit_warnings("a_beta", a_beta, beta_fit)
            else:
                assert a_beta is not None
                warnings += _fit_warnings("a_beta", a_beta, beta_fit)
            del x_b, y_b
        del bsel

    logged_wind, comparison = _logged_wind(reg, sel, flight_wind)
    if comparison is not None and not comparison.agree:
        dn, de = comparison.difference
        warnings.append(
            f"the wind fitted from the flight and the logged wind differ by ({dn:+.2f}, "
            f"{de:+.2f}) m/s north/east (p = {comparison.p_value:.2g}): the wind estimate of "
            "the autopilot (and a_beta from it) may be biased, or its estimator lags")
    if flight_wind is not None and not flight_wind.constancy.constant:
        c = flight_wind.constancy
        warnings.append(
            f"the wind changed during the flight (one constant wind rejected, p = "
            f"{c.p_value:.2g} over {len(c.segments)} windows of {flight_wind.window_s:g} s): "
            "the wind was fitted per window"
            + (", and each leg is re-planned in its own" if reg.beta is None else ""))

    fin_v = np.isfinite(reg.airspeed)
    if fin_v.any():
        V = float(np.median(reg.airspeed[fin_v]))
    elif flight_wind is not None:
        V = flight_wind.airspeed
    else:
        V = math.nan
        warnings.append(
            "no airspeed topic and no wind in the log (the airspeed is derived as |ground "
            "velocity - wind|): V and rho are unknown (null); name an airspeed topic ([topics] "
            "airspeed) or give V to the analysis (its airspeed coefficient)"
        )
    bands = fit_bands(measured_airspeed(log), delta_eff, reg.psi_dot, beta, sel,
                      attenuation=a_psi.attenuation)
    rho = V / (abs(a_psi.value) * dmax) if a_psi.value != 0.0 else math.inf
    beta_hat = -a_beta.value * dmax if a_beta is not None else None

    # --- warnings on the data ---
    lo, hi = np.percentile(x_sel, [5.0, 95.0])
    if hi - lo < 0.3 * dmax:
        warnings.append(
            f"low excitation: 90% of the quasi-steady deflections span only {hi - lo:.3g} rad "
            f"({100 * (hi - lo) / dmax:.0f}% of delta_max); extrapolation to delta_max is uncertain"
        )
    snr = _signal_std(x_sel, sigma) / sigma if sigma > 0 else math.inf
    if snr < 10.0:
        warnings.append(
            f"low excitation: the quasi-steady deflections vary only {snr:.1f} times their noise "
            f"({sigma:.2g} rad); the slopes rest on little signal"
        )
    if np.nanmin(x_sel) >= 0.0 or np.nanmax(x_sel) <= 0.0:
        warnings.append("low excitation: delta_r never changes sign; trim and slope are confounded")
    wspeed = np.hypot(reg.wx, reg.wy)
    if not np.isfinite(wspeed).any() and flight_wind is not None:
        wspeed = np.array([math.hypot(*flight_wind.wind.value)])
    if np.isfinite(wspeed).any() and math.isfinite(V) and V > 0:
        w = float(np.nanmedian(wspeed))
        if w >= V:
            warnings.append(
                f"wind {w:.1f} m/s is at or above the airspeed {V:.1f} m/s: the paper's "
                "assumption |w| < V fails"
            )
        elif w >= 0.7 * V:
            warnings.append(f"wind {w:.1f} m/s is near the airspeed {V:.1f} m/s (over 70%)")
    absd = np.abs(reg.delta_r[valid])
    peak = float(absd.max())
    level = float(np.percentile(absd, DELTA_MAX_PERCENTILE))
    sat = float(np.mean(absd >= level - 3.0 * sigma)) if level > 0 else 0.0
    if sat > 0.05:
        warnings.append(
            f"saturation: |delta_r| sits at its top level (~{level:.3g} rad, within 3 noise std) "
            f"on {100 * sat:.0f}% of samples; the surface is at its limit much of the time"
        )
    if dmax_source != DELTA_MAX_OBSERVED and peak > 1.02 * dmax:
        warnings.append(
            f"|delta_r| reaches {peak:.3g} rad, beyond delta_max = {dmax:.3g} rad ({dmax_source})"
        )
    if dmax_source == DELTA_MAX_OBSERVED:
        warnings.append(
            f"delta_max = {dmax:.3g} rad is the observed 99.5th percentile of |delta_r| "
            "(no configured value given): rho and beta_hat depend on it"
        )
    gap = _gap_warning(reg)
    if gap:
        warnings.append(gap)
    if n_sel < 0.2 * n_valid:
        warnings.append(
            f"only {n_sel} of {n_valid} samples ({100 * n_sel / n_valid:.0f}%) are quasi-steady"
        )
    if a_psi.attenuation < 0.9:
        warnings.append(
            f"deflection noise is large (std {sigma:.3g} rad): the slopes were scaled up by "
            f"{1 / a_psi.attenuation:.2f} to undo the errors-in-variables attenuation"
        )

    data = FitData(
        regressors=reg, delta_eff=delta_eff, selected=sel, psi_fit=psi_fit,
        beta_fit=beta_fit, lag=lag, beta=beta, beta_source=beta_source,
    )
    return Identification(
        a_psi=a_psi,
        a_beta=a_beta,
        airspeed=V,
        delta_max=dmax,
        delta_max_source=dmax_source,
        rho=rho,
        beta_hat=beta_hat,
        lag_s=lag.lag_s,
        lag_model=lag.model,
        trim={"psi_dot": a_psi.trim, "beta": a_beta.trim if a_beta is not None else None},
        selection=selection,
        warnings=tuple(warnings),
        psi_dot_source=reg.psi_dot_source,
        deflection_noise=sigma,
        flight_wind=flight_wind,
        logged_wind=logged_wind,
        wind_comparison=comparison,
        airspeed_bands=bands,
        data=data,
    )


