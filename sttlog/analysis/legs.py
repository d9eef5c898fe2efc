"""Cutting a flight into legs between waypoints.

A waypoint is *passed* at the closest approach while the vehicle is within the acceptance
radius of it; leg i runs from passage i to passage i + 1. Waypoints are taken in mission
order; after the last one the search goes on from the first (a mission flown in laps), and
stops when the next waypoint is never reached. A waypoint that is never reached while the
next one is, is reported as missed and skipped (a waypoint flown through on the way to
another does not count as that one being missed).

Frame: x north, y east (m), psi clockwise from north (rad), t in s of the FlightLog.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from sttlog.analysis import DEFAULT_ACCEPTANCE_RADIUS
from sttlog.angles import wrap_pi
from sttlog.errors import LogError
from sttlog.flightlog import FlightLog
from sttlog.identify.result import WIND_PER_WINDOW, FlightWind
from sttlog.identify.wind import CONSTANT_ALPHA, logged_mean
from sttlog.identify.windstats import NAN_COV, ConstancyTest, Cov2, WindEstimate

#: ``Leg.wind_source``: the mean of the log's wind topic over the leg; the flight's own
#: wind fitted over this leg; the flight's one constant wind (no evidence it changed).
WIND_LOGGED = "logged"
WIND_FLIGHT_LEG = "flight: this leg"
WIND_FLIGHT_CONSTANT = "flight: one constant wind"


@dataclass(frozen=True)
class Passage:
    """Closest approach to mission waypoint ``waypoint`` at sample ``row``, time ``t`` s."""

    waypoint: int
    row: int
    t: float
    distance: float


@dataclass(frozen=True)
class Leg:
    """One flown leg between two waypoint passages.

    Attributes
    ----------
    index : leg number from 0.
    waypoint_from, waypoint_to : mission indices of the waypoints it joins.
    t_start, t_end : passage times, s.
    start, end : flown states (x, y, psi) at the passages, m and rad (psi in [-pi, pi)).
    wind : the leg's wind (w_x north, w_y east), m/s, the one it is re-planned in: the
        mean of the logged wind over the leg, or the flight's own wind (``wind_source``).
    wind_std : standard deviation of each wind component over the leg, m/s (of the logged
        wind; of the flight's instantaneous wind v - V u(phi), sensor noise included).
    row_start, row_end : FlightLog rows of the passages (inclusive).
    wind_cov : ((c_nn, c_ne), (c_en, c_ee)), m^2/s^2, covariance of ``wind`` as an
        estimate of the leg's mean wind (the uncertainty to sample in Monte-Carlo studies;
        not the gusts' spread, which is ``wind_std``). For a logged wind it is the HAC
        variance of the mean of the logged series (the autopilot's own error is not in the
        log); for the flight's wind it holds the fit's parameters' uncertainty too. NaN
        where unknown (a Leg built by hand).
    wind_source : :data:`WIND_LOGGED`, :data:`WIND_FLIGHT_LEG` or
        :data:`WIND_FLIGHT_CONSTANT`.
    """

    index: int
    waypoint_from: int
    waypoint_to: int
    t_start: float
    t_end: float
    start: tuple[float, float, float]
    end: tuple[float, float, float]
    wind: tuple[float, float]
    wind_std: tuple[float, float]
    row_start: int
    row_end: int
    wind_cov: Cov2 = NAN_COV
    wind_source: str = WIND_LOGGED

    @property
    def flown_time_s(self) -> float:
        """Passage-time difference, s."""
        return self.t_end - self.t_start

    @property
    def wind_estimate(self) -> WindEstimate:
        """``wind`` and ``wind_cov`` as a :class:`~sttlog.identify.windstats.WindEstimate`
        (its ``ci95`` gives the 95% intervals)."""
        src = "logged" if self.wind_source == WIND_LOGGED else "flight"
        return WindEstimate(self.wind[0], self.wind[1], self.wind_cov, src, 0,
                            self.t_start, self.t_end)


@dataclass(frozen=True)
class LegCut:
    """The legs of a flight, the passages found and what was skipped."""

    legs: tuple[Leg, ...]
    passages: tuple[Passage, ...]
    missed: tuple[int, ...]
    acceptance_radius: float
    waypoints: np.ndarray  # (N, 2) the mission used, x north / y east, m
    #: the legs' flight winds tested against one constant wind (None: logged winds used)
    wind_test: ConstancyTest | None = None


_EXIT_FACTOR = 1.5  # hysteresis: a visit ends when the distance exceeds 1.5 x the radius


class _Distances:
    """Distances (m) of the flown positions from one waypoint, computed block by block as
    the passage search reaches them (a long log's n x waypoints distances are never held
    at once)."""

    def __init__(self, x: np.ndarray, y: np.ndarray, wx: float, wy: float) -> None:
        self.x, self.y, self.wx, self.wy = x, y, wx, wy

    def __len__(self) -> int:
        return len(self.x)

    def __getitem__(self, s: slice) -> np.ndarray:
        d: np.ndarray = np.hypot(self.x[s] - self.wx, self.y[s] - self.wy)
        return d


def _first(d: _Distances, start: int, radius: float, inside: bool) -> int | None:
    """First row >= ``start`` where ``d < radius`` (``inside``) or not (NaN counts as not),
    None if there is none. Scans forward in doubling blocks, so finding a row costs its
    distance from ``start``, not the rest of the log (a long log's passages would
    otherwise cost the log's length each: quadratic)."""
    n = len(d)
    i, step = start, 4096
    while i < n:
        j = min(i + step, n)
        below = d[i:j] < radius
        hit = np.flatnonzero(below if inside else ~below)
        if hit.size:
            return i + int(hit[0])
        i, step = j, step * 2
    return None


def _entries(d: _Distances, radius: float, from_row: int) -> tuple[int, int] | None:
    """First visit at rows >= from_row: from entering the radius until leaving 1.5 x it.

    The hysteresis keeps position noise at the rim from splitting one visit in two.
    """
    first = _first(d, from_row, radius, inside=True)
    if first is None:
        return None
    out = _first(d, first, _EXIT_FACTOR * radius, inside=False)
    last = out - 1 if out is not None else len(d) - 1
    return first, last


def find_passages(
    x: np.ndarray, y: np.ndarray, t: np.ndarray, waypoints: np.ndarray, radius: float,
    from_first_reached: bool = False,
) -> tuple[list[Passage], list[int]]:
    """Waypoint passages in mission order (laps allowed) and the waypoints missed.

    The order starts at waypoint 0, or with ``from_first_reached`` at the waypoint the
    flight comes within ``radius`` of first (a time window that starts mid-mission).
    """
    n_wp = len(waypoints)
    dists = [_Distances(x, y, float(wx), float(wy)) for wx, wy in waypoints]
    passages: list[Passage] = []
    missed: list[int] = []
    row = 0
    k = 0
    if from_first_reached:
        firsts = [(hit[0], i) for i, d in enumerate(dists)
                  if (hit := _entries(d, radius, 0)) is not None]
        k = min(firsts)[1] if firsts else 0
    misses_in_a_row = 0
    while misses_in_a_row < n_wp:
        hit = _entries(dists[k], radius, row)
        nxt = (k + 1) % n_wp
        if hit is None:
            # never reached: missed if the vehicle goes on to the next one, else the end
            if _entries(dists[nxt], radius, row) is None:
                break
            missed.append(k)
            misses_in_a_row += 1
            k = nxt
            continue
        first, last = hit
        seg = dists[k][first : last + 1]
        best = int(np.nanargmin(seg))
        passages.append(Passage(k, first + best, float(t[first + best]), float(seg[best])))
        misses_in_a_row = 0
        row = last + 1
        k = nxt
        if row >= len(t):
            break
    return passages, missed


def cut_legs(
    log: FlightLog,
    waypoints: np.ndarray | None = None,
    acceptance_radius: float = DEFAULT_ACCEPTANCE_RADIUS,
    flight_wind: FlightWind | None = None,
) -> LegCut:
    """Cut ``log`` into legs between consecutive waypoint passages, each with its wind.

    A leg over which the log has a wind topic gets the mean of it; otherwise the flight's
    own wind (``flight_wind``, from :func:`sttlog.identify.identify`): one constant wind
    when neither the identification's windows nor the legs (a test on the residuals per
    leg) show that it changed, else the leg's own wind, each with its covariance.

    Parameters
    ----------
    log : the flight.
    waypoints : (N, 2) x north, y east, m; default: ``log.waypoints``.
    acceptance_radius : m; a waypoint counts as passed only within it.
    flight_wind : the flight's own wind fit, for legs without a logged wind.

    Raises
    ------
    LogError
        No waypoints, fewer than two passages, or no wind over a leg (neither logged nor
        fitted from the flight).
    """
    wp = np.asarray(log.waypoints if waypoints is None else waypoints, dtype=float)
    wp = wp.reshape(-1, 2)
    if len(wp) < 2:
        raise LogError(
            "the log has no waypoints to cut legs at (need at least 2): give them "
            "(waypoints=, a waypoints file: CSV or TOML, x north / y east in m) or name "
            "the log's waypoints topic ([topics] waypoints in the config)",
            setting=("waypoints", "topics.waypoints"),
        )
    if not (math.isfinite(acceptance_radius) and acceptance_radius > 0):
        raise LogError(f"acceptance_radius must be > 0 m, got {acceptance_radius}",
                       setting="acceptance_radius")
    tab = log.table
    t = tab["t"].to_numpy(float)
    x = tab["x"].to_numpy(float)
    y = tab["y"].to_numpy(float)
    # a time window of the log starts mid-mission: count from the first waypoint reached
    passages, missed = find_passages(x, y, t, wp, acceptance_radius,
                                     from_first_reached=log.read.window is not None)
    if len(passages) < 2:
        raise LogError(
            f"only {len(passages)} waypoint passage(s) within {acceptance_radius:g} m: no leg "
            "to analyse; check the waypoints' frame or raise acceptance_radius",
            setting="acceptance_radius",
        )
    psi = tab["psi"].to_numpy(float)
    wx = tab["wx"].to_numpy(float)
    wy = tab["wy"].to_numpy(float)
    spans = [(a.row, b.row) for a, b in itertools.pairwise(passages)]
    wind_test = None
    own = False
    if flight_wind is not None:
        wind_test = flight_wind.test_rows(spans, alpha=CONSTANT_ALPHA, over="legs")
        own = flight_wind.model == WIND_PER_WINDOW or not wind_test.constant
    legs = []
    for i, (a, b) in enumerate(itertools.pairwise(passages)):
        sl = slice(a.row, b.row + 1)
        if np.isfinite(wx[sl]).any() and np.isfinite(wy[sl]).any():
            est = logged_mean(t, wx, wy, np.arange(a.row, b.row + 1), len(t))
            source, std = WIND_LOGGED, (float(np.nanstd(wx[sl])), float(np.nanstd(wy[sl])))
        elif flight_wind is not None:
            est, source = flight_wind.wind, WIND_FLIGHT_CONSTANT
            if own:
                leg_est = flight_wind.over_rows(a.row, b.row)
                if np.isfinite(leg_est.north):
                    est, source = leg_est, WIND_FLIGHT_LEG
            std = _flight_spread(flight_wind, a.row, b.row)
        else:
            raise LogError(
                f"no wind estimate over leg {i} (t = {a.t:.1f} to {b.t:.1f} s): the log "
                "has no wind topic and the flight's own wind could not be fitted (see the "
                "identification's warnings); record a wind topic and name it with [topics] "
                "wind in the config", setting="topics.wind",
            )
        legs.append(
            Leg(
                index=i,
                waypoint_from=a.waypoint,
                waypoint_to=b.waypoint,
                t_start=a.t,
                t_end=b.t,
                start=(float(x[a.row]), float(y[a.row]), float(wrap_pi(psi[a.row]))),
                end=(float(x[b.row]), float(y[b.row]), float(wrap_pi(psi[b.row]))),
                wind=est.value,
                wind_std=std,
                row_start=a.row,
                row_end=b.row,
                wind_cov=est.cov,
                wind_source=source,
            )
        )
    return LegCut(tuple(legs), tuple(passages), tuple(missed), float(acceptance_radius), wp,
                  wind_test)


def _flight_spread(fw: FlightWind, row_start: int, row_end: int) -> tuple[float, float]:
    """Standard deviation of the flight's instantaneous wind over the rows, m/s."""
    a = fw.arrays
    m = (a.rows >= row_start) & (a.rows <= row_end)
    if m.sum() < 2:
        return (float("nan"), float("nan"))
    sd = a.e[m].std(axis=0)
    return (float(sd[0]), float(sd[1]))
