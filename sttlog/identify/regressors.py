"""Regressors of the identification: yaw rate, sideslip and deflection on one time base.

Model (paper eqs. 17-18, quasi-steady regime of assumption 4)::

    psi_dot = a_psi * delta_r          (17)
    beta    = a_beta * delta_r         (18)

with beta the angle from the heading psi to the air-relative velocity
(ground velocity minus wind, eqs. 22-23). Frame: x north, y east, psi clockwise
from north; SI units, radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from sttlog.angles import unwrap, wrap_pi
from sttlog.errors import IdentificationError

FloatArray = NDArray[np.float64]

#: Savitzky-Golay window used for derivatives, s (rounded to an odd sample count >= 5).
SG_WINDOW_S = 0.3
#: Polynomial order of the Savitzky-Golay derivative filters.
SG_ORDER = 2

#: ``Regressors.psi_dot_source``: every sample the logged r, none, or r with psi's
#: derivative in its gaps.
PSI_DOT_MEASURED = "measured r"
PSI_DOT_DERIVED = "SG derivative of psi"
PSI_DOT_MIXED = "mixed: measured r, SG derivative of psi where r is missing"


@dataclass(frozen=True)
class Regressors:
    """Time series the fits use, all on the FlightLog's uniform time base.

    Attributes
    ----------
    t : (n,) s.
    delta_r : (n,) rad, side-force surface deflection as logged.
    psi_dot : (n,) rad/s, yaw rate (measured ``r`` where logged, else SG derivative of psi).
    beta : (n,) rad or None, air-relative velocity direction minus psi, wrapped to [-pi, pi);
        None when the log has no wind (beta cannot be formed).
    airspeed : (n,) m/s, logged airspeed, else |ground velocity - wind|.
    wx, wy : (n,) m/s, wind north / east (NaN where not logged).
    dt : float, s, sample interval (median of the time steps).
    psi_dot_source : str, :data:`PSI_DOT_MEASURED`, :data:`PSI_DOT_DERIVED` or
        :data:`PSI_DOT_MIXED`.
    """

    t: FloatArray
    delta_r: FloatArray
    psi_dot: FloatArray
    beta: FloatArray | None
    airspeed: FloatArray
    wx: FloatArray
    wy: FloatArray
    dt: float
    psi_dot_source: str


def segments(ok: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """Half-open index ranges [i0, i1) of the runs of True in ``ok``."""
    ok = np.asarray(ok, dtype=bool)
    if ok.size == 0:
        return []
    d = np.diff(np.concatenate(([0], ok.astype(np.int8), [0])))
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1)
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


def sg_window(dt: float, window_s: float = SG_WINDOW_S) -> int:
    """Odd Savitzky-Golay window length (samples, >= 5) spanning about ``window_s`` s."""
    n = max(5, round(window_s / dt))
    return n if n % 2 == 1 else n + 1


def savgol_derivative(y: FloatArray, window: int, order: int, dt: float) -> FloatArray:
    """First derivative of ``y`` by a Savitzky-Golay filter (units of y per s).

    ``window`` (odd, <= len(y)) samples, polynomial ``order``, sample interval ``dt`` (s).
    Inside, the least-squares polynomial's slope at the window's centre; in the first and
    last half-windows the slope of one polynomial fitted to the first (last) ``window``
    samples: ``scipy.signal.savgol_filter(y, window, order, deriv=1, delta=dt,
    mode="interp")``, written out because scipy.signal loads scipy.stats (a third of a
    second of every analysis); tests/identify/test_fit_numpy.py checks it against scipy.
    """
    y = np.asarray(y, dtype=float)
    n, half = y.size, window // 2
    pos = np.arange(-half, half + 1, dtype=float)
    # row 1 of pinv(V): the weights of the slope at 0 of the fitted polynomial
    weights = np.linalg.pinv(np.vander(pos, order + 1, increasing=True))[1] / dt
    out = np.convolve(y, weights[::-1], mode="same")
    idx = np.arange(window, dtype=float)
    P = np.polynomial.polynomial
    head = P.polyder(P.polyfit(idx, y[:window], order))
    tail = P.polyder(P.polyfit(idx, y[n - window:], order))
    out[:half] = P.polyval(idx[:half], head) / dt
    out[n - half:] = P.polyval(idx[window - half:], tail) / dt
    return out


def sg_derivative(y: FloatArray, dt: float, window_s: float = SG_WINDOW_S) -> FloatArray:
    """Savitzky-Golay first derivative of ``y`` (units of y per s), NaN-gap aware.

    Each run of finite samples is differentiated on its own; runs shorter than the
    window fall back to ``numpy.gradient`` (and runs of one sample give NaN).
    """
    y = np.asarray(y, dtype=float)
    out = np.full_like(y, np.nan)
    win = sg_window(dt, window_s)
    for i0, i1 in segments(np.isfinite(y)):
        seg = y[i0:i1]
        if seg.size >= win:
            out[i0:i1] = savgol_derivative(seg, win, SG_ORDER, dt)
        elif seg.size >= 2:
            out[i0:i1] = np.gradient(seg, dt)
    return out


def sample_interval(t: FloatArray) -> float:
    """Median time step of ``t``, s; raises IdentificationError if not increasing."""
    if t.size < 2:
        raise IdentificationError(f"too few samples: the log holds {t.size} sample(s)")
    d = np.diff(t)
    dt = float(np.median(d))
    if not math.isfinite(dt) or dt <= 0.0:
        raise IdentificationError("the log's time base is not increasing; cannot differentiate")
    return dt


def has_wind(table: pd.DataFrame) -> bool:
    """True when the table holds at least one finite wind sample (wx and wy)."""
    return bool(np.any(np.isfinite(table["wx"].to_numpy()) & np.isfinite(table["wy"].to_numpy())))


def _read_only(column: FloatArray) -> FloatArray:
    """A read-only view of a table column (the regressors share the table's memory)."""
    v = column.view()
    v.flags.writeable = False
    return v


def build_regressors(table: pd.DataFrame, *, use_r: bool = True) -> Regressors:
    """Form psi_dot, beta and airspeed from a FlightLog table (eqs. 17-18, 22-23).

    Parameters
    ----------
    table : pandas.DataFrame
        FlightLog.table: t (s), psi (rad, clockwise from north), vx, vy (m/s ground
        velocity north/east), wx, wy (m/s wind north/east), airspeed (m/s),
        delta_r (rad), r (rad/s yaw rate, NaN where not logged).
    use_r : bool
        False when the table's ``r`` was itself derived from psi by the reader (then the
        Savitzky-Golay derivative of psi is used everywhere instead).

    Returns
    -------
    Regressors
        beta = wrap(atan2(vy - wy, vx - wx) - psi); None when no wind is logged. Where
        every sample has a measured r (an airspeed), ``psi_dot`` (``airspeed``) is a
        read-only view of the table's column, not a copy.
    """
    t = table["t"].to_numpy(dtype=float)
    dt = sample_interval(t)
    psi = unwrap(table["psi"].to_numpy(dtype=float))
    r = table["r"].to_numpy(dtype=float) if use_r else np.full(t.size, np.nan)
    measured = np.isfinite(r)
    if measured.all():  # the table's own column, not a copy (read-only)
        psi_dot, source = _read_only(r), PSI_DOT_MEASURED
    elif not measured.any():
        psi_dot, source = sg_derivative(psi, dt), PSI_DOT_DERIVED
    else:
        psi_dot, source = np.where(measured, r, sg_derivative(psi, dt)), PSI_DOT_MIXED
    del measured

    vx = table["vx"].to_numpy(dtype=float)
    vy = table["vy"].to_numpy(dtype=float)
    wx = table["wx"].to_numpy(dtype=float)
    wy = table["wy"].to_numpy(dtype=float)
    ax, ay = vx - wx, vy - wy
    air = np.hypot(ax, ay)
    airspeed = table["airspeed"].to_numpy(dtype=float)
    logged = np.isfinite(airspeed)
    airspeed = _read_only(airspeed) if logged.all() else np.where(logged, airspeed, air)
    del logged

    beta: FloatArray | None = None
    if has_wind(table):
        with np.errstate(invalid="ignore"):
            beta = np.asarray(wrap_pi(np.arctan2(ay, ax) - psi), dtype=float)
        # The direction of a near-zero air velocity is noise: drop it.
        fin = np.isfinite(air)
        floor = 0.2 * float(np.median(air[fin])) if fin.any() else np.inf
        with np.errstate(invalid="ignore"):
            beta = np.where(air > floor, beta, np.nan)

    return Regressors(
        t=t,
        delta_r=table["delta_r"].to_numpy(dtype=float),
        psi_dot=psi_dot,
        beta=beta,
        airspeed=airspeed,
        wx=wx,
        wy=wy,
        dt=dt,
        psi_dot_source=source,
    )
