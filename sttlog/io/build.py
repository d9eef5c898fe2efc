"""Role signals -> one FlightLog table on a uniform time base (vectorised numpy).

Time base: the pose samples' span at the pose topic's median rate (or ``rate_hz``). Each
signal is linearly interpolated onto it; angles are unwrapped first; a grid point between
two samples further apart than the signal's gap threshold (``max_gap_s`` or 2.5 sample
periods, whichever is longer), or outside the signal's span, stays NaN.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd

from sttlog.angles import unwrap
from sttlog.errors import LogError
from sttlog.flightlog import COLUMNS
from sttlog.io.adapters.base import RoleSignal
from sttlog.io.config import ReadConfig
from sttlog.io.readinfo import Derived

#: Table rows allowed per pose sample (plus 10,000): a span far longer than its samples
#: is a damaged timestamp, not a request for memory.
MAX_ROWS_PER_SAMPLE = 50


@dataclass(frozen=True)
class TableNotes:
    """What building the table decided: its rate (Hz), the columns formed without a topic
    (in table order) and the NaN rows of each column that has any."""

    rate_hz: float
    derived: tuple[Derived, ...]
    nan_rows: Mapping[str, int]


def median_period(t: np.ndarray) -> float:
    """Median spacing of sorted times (s); NaN for fewer than 2 samples."""
    d = np.diff(t)
    d = d[d > 0]
    return float(np.median(d)) if len(d) else float("nan")


def resample(t_src: np.ndarray, cols: dict[str, np.ndarray], grid: np.ndarray,
             max_gap: float) -> dict[str, np.ndarray]:
    """Linear interpolation of columns sampled at ``t_src`` (s) onto ``grid`` (s).

    Samples are sorted and duplicate times dropped (first kept). NaN where the bracketing
    samples are more than ``max_gap`` s apart or the grid point is outside the samples.
    """
    pick: slice | np.ndarray
    if len(t_src) > 1 and bool(np.all(np.diff(t_src) > 0)):
        # in order, no duplicate (the usual case): nothing to sort or drop
        ts, pick = t_src, slice(None)
    else:
        order = np.argsort(t_src, kind="stable")
        ts = t_src[order]
        keep = np.ones(len(ts), dtype=bool)
        keep[1:] = np.diff(ts) > 0
        ts = ts[keep]
        pick = order[keep]
    n = len(ts)
    if n == 0:
        return {k: np.full(len(grid), np.nan) for k in cols}
    if n == len(grid) and np.max(np.abs(ts - grid)) <= 1e-9:
        # sampled on the grid already (same clock and rate as the pose): the values as they
        # are, which is what interpolation at the samples gives
        return {k: np.array(np.asarray(v, dtype=float)[pick]) for k, v in cols.items()}
    idx = np.searchsorted(ts, grid, side="right")
    lo = np.clip(idx - 1, 0, n - 1)
    hi = np.clip(idx, 0, n - 1)
    t_lo, t_hi = ts[lo], ts[hi]
    span = t_hi - t_lo
    with np.errstate(invalid="ignore", divide="ignore"):
        w = np.where(span > 0, (grid - t_lo) / np.where(span > 0, span, 1.0), 0.0)
    tol = 1e-9
    exact = np.abs(grid - t_lo) <= tol  # on a sample: valid whatever the next gap
    ok = (grid >= ts[0] - tol) & (grid <= ts[-1] + tol) & ((span <= max_gap) | exact)
    out = {}
    for k, v in cols.items():
        s = np.asarray(v, dtype=float)[pick]
        r = s[lo] + w * (s[hi] - s[lo])
        r[~ok] = np.nan
        out[k] = r
    return out


def _threshold(t: np.ndarray, cfg: ReadConfig) -> float:
    p = median_period(t)
    return max(cfg.max_gap_s, 2.5 * p) if np.isfinite(p) else cfg.max_gap_s


def _time_sorted(signals: dict[str, RoleSignal], t_rel: dict[str, np.ndarray]
                 ) -> tuple[dict[str, np.ndarray], dict[str, RoleSignal]]:
    """Each signal's samples in time order (stable)."""
    ts, ss = {}, {}
    for role, sig in signals.items():
        t = t_rel[role]
        if len(t) > 1 and np.any(np.diff(t) < 0):
            o = np.argsort(t, kind="stable")
            t = t[o]
            sig = replace(sig, values={k: v[o] for k, v in sig.values.items()})
        ts[role], ss[role] = t, sig
    return ts, ss


def build_table(signals: dict[str, RoleSignal], t_rel: dict[str, np.ndarray],
                cfg: ReadConfig) -> tuple[pd.DataFrame, TableNotes]:
    """The FlightLog table from the role signals.

    Parameters
    ----------
    signals : role -> RoleSignal
        Must hold "pose"; may hold velocity, wind, rudder, airspeed, yaw_rate (a yaw rate
        for a pose without one, e.g. an IMU).
    t_rel : role -> times, s, relative to the first pose sample, on one clock.
    cfg : ReadConfig

    Returns
    -------
    (DataFrame, TableNotes)
        The table (COLUMNS) and what was decided: rate, derived signals, NaN counts.
    """
    t_rel, signals = _time_sorted(signals, t_rel)
    pose = signals["pose"]
    tp = t_rel["pose"]
    if len(tp) < 2:
        raise LogError(f"pose topic {pose.topic} has {len(tp)} message(s): too few to "
                       "build a flight table")
    # the pose period to the nearest ns (log clocks tick in ns)
    mp = median_period(tp)
    if not cfg.rate_hz and not (math.isfinite(mp) and mp > 0):
        raise LogError(f"pose topic {pose.topic}: its {len(tp)} samples carry no two distinct "
                       "times; no time base can be built from them")
    period = 1.0 / cfg.rate_hz if cfg.rate_hz else max(round(mp * 1e9), 1) / 1e9
    t_end = float(np.max(tp))
    rows = t_end / period + 1e-6 if period > 0 else math.inf
    if not math.isfinite(rows) or rows + 1 > MAX_ROWS_PER_SAMPLE * len(tp) + 10_000:
        # rows follow the samples, not the span: a span this much longer than the samples
        # is a wild timestamp (damaged bytes) or a rate far above the topic's
        raise LogError(
            f"pose topic {pose.topic}: a time base at {1 / period:.6g} Hz over its "
            f"{t_end:.6g} s would need {rows:.3g} rows for {len(tp)} samples (more than "
            f"{MAX_ROWS_PER_SAMPLE} per sample): a damaged timestamp, or [timebase] rate_hz "
            "far above the topic's rate", setting="timebase.rate_hz")
    n = math.floor(rows) + 1
    # the table's one float block, allocated first: each column is written into its row as
    # it is resampled and its temporaries go at once (a dict of columns copied into a block
    # at the end would hold the table twice; pandas would consolidate a dict into a copy)
    block = np.empty((len(COLUMNS), n))
    table: dict[str, np.ndarray] = {c: block[i] for i, c in enumerate(COLUMNS)}

    def put(cols: dict[str, np.ndarray]) -> None:
        for k, v in cols.items():
            table[k][:] = v

    grid = table["t"]
    grid[:] = np.arange(n) * period
    derived: list[Derived] = []

    pv = dict(pose.values)
    pv["psi"] = unwrap(pv["psi"])  # before interpolation, in time order
    put(resample(tp, {k: pv[k] for k in ("x", "y", "psi")}, grid, _threshold(tp, cfg)))
    del pv

    vel = signals.get("velocity")
    if vel is not None and "vx" in vel.values:
        tv = t_rel["velocity"]
        put(resample(tv, {"vx": vel.values["vx"], "vy": vel.values["vy"]}, grid,
                     _threshold(tv, cfg)))
    else:
        keep = np.ones(len(tp), dtype=bool)
        keep[1:] = np.diff(tp) > 0
        ts = tp[keep]
        vx = np.gradient(pose.values["x"][keep], ts)
        vy = np.gradient(pose.values["y"][keep], ts)
        put(resample(ts, {"vx": vx, "vy": vy}, grid, _threshold(ts, cfg)))
        del keep, ts, vx, vy
        derived.append(Derived.VELOCITY_DIFFERENTIATED)

    rate_src = next((s for s in (signals.get("velocity"), pose, signals.get("yaw_rate"))
                     if s is not None and "r" in s.values), None)
    if rate_src is not None:
        tr = t_rel[rate_src.role]
        put(resample(tr, {"r": rate_src.values["r"]}, grid, _threshold(tr, cfg)))
    else:
        table["r"][:] = np.gradient(table["psi"], grid) if n > 1 else np.nan
        derived.append(Derived.YAW_RATE_DERIVED)

    wind = signals.get("wind")
    if wind is not None:
        tw = t_rel["wind"]
        put(resample(tw, {"wx": wind.values["wx"], "wy": wind.values["wy"]}, grid,
                     _threshold(tw, cfg)))
    else:
        table["wx"][:] = np.nan
        table["wy"][:] = np.nan
        derived.append(Derived.NO_WIND)

    rud = signals.get("rudder")
    if rud is not None:
        tr = t_rel["rudder"]
        put(resample(tr, {"delta_r": rud.values["delta_r"]}, grid, _threshold(tr, cfg)))
    else:
        table["delta_r"][:] = np.nan
        derived.append(Derived.NO_RUDDER)

    air = signals.get("airspeed")
    if air is not None:
        ta = t_rel["airspeed"]
        put(resample(ta, {"airspeed": air.values["airspeed"]}, grid, _threshold(ta, cfg)))
    else:
        np.hypot(table["vx"] - table["wx"], table["vy"] - table["wy"], out=table["airspeed"])
        derived.append(Derived.AIRSPEED_DERIVED if wind is not None else Derived.NO_AIRSPEED)

    df = pd.DataFrame(block.T, columns=list(COLUMNS), copy=False)
    nan_rows = {str(c): int(v) for c, v in df.isna().sum().items() if v}
    return df, TableNotes(1.0 / period, tuple(derived), nan_rows)
