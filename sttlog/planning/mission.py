"""The mission optimum: the fastest path through waypoints in order, the heading at each
waypoint free (issue #15, part 2).

Frame: x north, y east (m), psi clockwise from north (rad), wind (w_x, w_y) in m/s north
and east; times in s.

Problem
-------
From a fixed start state (x_0, y_0, psi_0) the vehicle passes the waypoints P_1 ... P_N in
order; leg k (P_{k-1} -> P_k) is flown in its own constant wind w_k. The heading psi_k at
every waypoint is free, the last one included. Each leg is the fast planner's minimum-time
path (:func:`sttlog.planning.fast.plan_fast`, eqs. 55-82) between its end states, so the
mission time is

    J(psi_1, ..., psi_N) = sum_k T_fast((P_{k-1}, psi_{k-1}) -> (P_k, psi_k); w_k)

a sum of terms that each couple two neighbouring headings: a chain, which dynamic
programming minimises exactly over any finite set of candidate headings per waypoint,

    V_1(j) = T_1(psi_0 -> h_1j),   V_k(j) = min_i [V_{k-1}(i) + T_k(h_{k-1,i} -> h_kj)],

in sum_k |H_{k-1}| |H_k| plans (all of them in one call of the compiled batch kernel
:func:`~sttlog.planning.fast.solve_batch`).

How it is solved
----------------
1. **Coarse DP.** Each waypoint's candidates are a uniform grid of ``grid`` headings plus
   the directions of the chords into and out of the waypoint, their bisector and, when
   given, a seed heading (the flown one): the DP's answer is never worse than the seeds.
2. **Refinement.** A pattern search on the chain: each waypoint k gets the candidates
   {psi_k, psi_k - d_k, psi_k + d_k} and the DP picks the best joint move over all 3^N
   combinations (so moves of several headings together, which a coordinate search cannot
   make at a kink of J, are found). d_k starts at half the grid spacing and halves whenever
   psi_k stays; it stops below ``tol``. Only legs next to a waypoint whose d_k is still
   above ``tol`` are re-planned, and not between the current headings (their time is
   known from the last DP). The current headings are always a candidate, so J never
   increases.
3. The legs are planned once more between the chosen headings, in one call of the same
   kernel (so the same times as :func:`~sttlog.planning.fast.plan_fast`), and built into
   Plans by :func:`~sttlog.planning.fast.plan_from_solution`.

J is continuous but not smooth (it has kinks where a leg's best path word changes), and
it can have several local minima; the coarse grid picks the basin, so a finer ``grid``
trades time for safety. With ``grid=None`` the grid is as fine as a budget of about
:data:`COARSE_PLAN_BUDGET` plans allows (between 12 and 72 headings), and at least
:data:`GRID_SHORT` next to a leg shorter than :data:`SHORT_LEG_RHO` turn radii, where J
has narrow valleys (docs/mission.md says how often the grid misses there).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sttlog.errors import InputError
from sttlog.model import VehicleModel
from sttlog.planning.fast import plan_from_solution, solve_batch
from sttlog.planning.plan import Plan, State

#: Plans the coarse DP may use when the grid is chosen automatically.
COARSE_PLAN_BUDGET = 20_000
#: Bounds of the automatic grid (headings per waypoint).
GRID_MIN, GRID_MAX = 12, 72
#: Automatic grid next to a leg shorter than SHORT_LEG_RHO turn radii: at least this.
GRID_SHORT, SHORT_LEG_RHO = 36, 2.0
#: rad: the refinement stops when every step is below this.
DEFAULT_TOL = 1e-4
_MAX_REFINE = 80  # refinement iterations at most (each halves or moves every step)
_MIN_LEG_M = 1e-6  # m: consecutive waypoints closer than this are the same point

Array = NDArray[np.float64]


@dataclass(frozen=True)
class MissionPlan:
    """The fastest path through the waypoints, with the heading at each chosen.

    Attributes
    ----------
    start : (x, y, psi) at the start, m and rad.
    waypoints : (x, y) of the waypoints passed after the start, in order, m.
    winds : (w_x, w_y) each leg was planned in, m/s (leg k ends at ``waypoints[k]``).
    model : the vehicle model.
    headings : the heading chosen at each waypoint, rad in [-pi, pi).
    legs : the fast planner's path of each leg; leg k goes from ``legs[k].start`` to
        ``legs[k].goal`` = (waypoints[k], headings[k]).
    grid : uniform headings of the coarse DP at the waypoint that had the most.
    n_plans : fast plans evaluated in all.
    """

    start: State
    waypoints: tuple[tuple[float, float], ...]
    winds: tuple[tuple[float, float], ...]
    model: VehicleModel
    headings: tuple[float, ...]
    legs: tuple[Plan, ...]
    grid: int
    n_plans: int

    @property
    def time_s(self) -> float:
        """Total time of the mission, s."""
        return float(sum(p.time_s for p in self.legs))

    def legs_json(self) -> list[dict[str, Any]]:
        """The ``legs`` list of mission.json: index, start, end, wind, time, path type,
        segments (delta_r rad, duration s)."""
        out = []
        for k, p in enumerate(self.legs):
            out.append({
                "index": k,
                "start": list(p.start),
                "end": list(p.goal),
                "wind": list(p.wind),
                "time_s": p.time_s,
                "path_type": p.path_type,
                "segments": [{"kind": s.kind, "delta_r": s.delta_r, "duration_s": s.duration}
                             for s in p.segments],
            })
        return out

    def to_json(self) -> dict[str, Any]:
        """The mission object (`sttlog plan-mission --json`): model, total and legs."""
        m = self.model
        return {
            "model": {"airspeed": m.airspeed, "a_psi": m.a_psi, "a_beta": m.a_beta,
                      "delta_max": m.delta_max},
            "planner": "fast",
            "mission_optimal_total_s": self.time_s,
            "legs": self.legs_json(),
        }


def _wrap(a: Array) -> Array:
    """Angles to [-pi, pi); those already there are kept bit for bit (a seed heading
    stays exactly the flown one)."""
    a = np.asarray(a, dtype=float)
    inside = (a >= -math.pi) & (a < math.pi)
    return np.where(inside, a, (a + math.pi) % (2.0 * math.pi) - math.pi)


def auto_grid(n_legs: int) -> int:
    """Headings per waypoint of the coarse DP for a mission of ``n_legs`` legs: as many as
    :data:`COARSE_PLAN_BUDGET` allows, a multiple of 4 in [GRID_MIN, GRID_MAX]."""
    m = int(math.sqrt(COARSE_PLAN_BUDGET / max(n_legs, 1)))
    return int(min(GRID_MAX, max(GRID_MIN, m - m % 4)))


def _check(start: Sequence[float], waypoints: ArrayLike, wind: ArrayLike,
           model: VehicleModel, seed: ArrayLike | None
           ) -> tuple[State, Array, Array, Array | None]:
    try:
        s = tuple(float(v) for v in start)
    except (TypeError, ValueError):
        raise InputError(f"start must be 3 numbers (x, y, psi), got {start!r}") from None
    if len(s) != 3 or not all(math.isfinite(v) for v in s):
        raise InputError(f"start must be 3 finite numbers (x m, y m, psi rad), got {start!r}")
    try:
        wp = np.asarray(waypoints, dtype=float)
    except (TypeError, ValueError):
        raise InputError("waypoints must be an (N, 2) array of x, y in m") from None
    if wp.ndim != 2 or wp.shape[1] != 2 or wp.shape[0] < 1:
        raise InputError(f"waypoints must be an (N, 2) array of x, y in m, N >= 1; got shape "
                         f"{wp.shape}")
    if not np.isfinite(wp).all():
        raise InputError("waypoints must be finite numbers (m)")
    n = wp.shape[0]
    try:
        w = np.asarray(wind, dtype=float)
    except (TypeError, ValueError):
        raise InputError("wind must be (w_x, w_y) or one (w_x, w_y) per leg, m/s") from None
    if w.shape == (2,):
        w = np.broadcast_to(w, (n, 2)).copy()
    if w.shape != (n, 2):
        raise InputError(f"wind must be (w_x, w_y) or one per leg ({n}, 2), m/s; got shape "
                         f"{w.shape}")
    if not np.isfinite(w).all():
        raise InputError("wind must be finite (m/s)")
    speed = np.hypot(w[:, 0], w[:, 1])
    if (speed >= model.airspeed).any():
        k = int(np.argmax(speed >= model.airspeed))
        raise InputError(f"wind speed {speed[k]:.3g} m/s of leg {k} must be below the airspeed "
                         f"{model.airspeed:.3g} m/s (Assumption 1)", setting="wind")
    pts = np.vstack([np.array(s[:2]), wp])
    gaps = np.hypot(*np.diff(pts, axis=0).T)
    if (gaps < _MIN_LEG_M).any():
        k = int(np.argmax(gaps < _MIN_LEG_M))
        what = "the start" if k == 0 else f"waypoint {k - 1}"
        raise InputError(f"waypoint {k} is at the position of {what}: consecutive waypoints "
                         "must differ", setting="waypoints")
    sd = None
    if seed is not None:
        sd = np.asarray(seed, dtype=float).reshape(-1)
        if sd.shape != (n,) or not np.isfinite(sd).all():
            raise InputError(f"seed_headings must be {n} finite headings (rad), one per "
                             "waypoint", setting="seed_headings")
    return (s[0], s[1], s[2]), wp, w, sd


class _Chain:
    """The leg costs of one mission, planned in batches by the compiled kernel."""

    def __init__(self, start: State, wp: Array, wind: Array, model: VehicleModel) -> None:
        self.pts = np.vstack([np.array(start[:2]), wp])  # (N + 1, 2): P_0 ... P_N
        self.wind = wind
        self.model = model
        self.n_plans = 0

    def solve(self, leg: NDArray[np.int64], psi_a: Array, psi_b: Array) -> Array:
        """The kernel's (n, 5) solutions (candidate, time s, phi1, middle, phi3) of leg
        ``leg`` (P_leg -> P_leg+1) from heading psi_a to psi_b; arrays of one shape."""
        cases = np.empty((leg.size, 8))
        cases[:, 0:2] = self.pts[leg]
        cases[:, 2] = psi_a
        cases[:, 3:5] = self.pts[leg + 1]
        cases[:, 5] = psi_b
        cases[:, 6:8] = self.wind[leg]
        m = self.model
        out: Array = solve_batch(cases, m.airspeed, m.turn_rate, m.kink)  # numba: untyped
        self.n_plans += leg.size
        return out

    def times(self, leg: NDArray[np.int64], psi_a: Array, psi_b: Array) -> Array:
        """Fast time (s; inf where none) of leg ``leg`` from psi_a to psi_b."""
        out = self.solve(leg, psi_a, psi_b)
        return np.where(out[:, 0] < 0, math.inf, out[:, 1])

    def dp(self, cand: Array, count: NDArray[np.int64], known: Array | None = None
           ) -> tuple[NDArray[np.int64], Array]:
        """Exact minimum of the mission time over the candidates.

        cand : (N + 1, K) candidate headings at P_0 ... P_N (row 0: the start heading).
        count : (N + 1,) distinct candidates of each row: its first ``count[k]`` columns;
            the others repeat column 0 and are not planned.
        known : (N,) time (s) of each leg between the column-0 candidates of its ends,
            when known (the refinement's current headings), else NaN: not re-planned.

        Returns the chosen column of each row and the time of each leg between the
        chosen candidates, s (their sum is the minimum).
        """
        n1, k = cand.shape
        legs = n1 - 1
        cols = np.arange(k)
        real = cols[None, :] < count[:, None]  # (N + 1, K)
        need = real[:-1, :, None] & real[1:, None, :]
        cost = np.empty((legs, k, k))
        if known is not None:
            have = np.isfinite(known)
            need[have, 0, 0] = False
            cost[have, 0, 0] = known[have]
        leg_i, ci, cj = np.nonzero(need)
        cost[leg_i, ci, cj] = self.times(leg_i, cand[leg_i, ci], cand[leg_i + 1, cj])
        src = np.where(real, cols[None, :], 0)
        cost = cost[np.arange(legs)[:, None, None], src[:-1, :, None], src[1:, None, :]]
        value = np.zeros(k)
        back = np.empty((legs, k), dtype=np.int64)
        for leg in range(legs):
            tot = value[:, None] + cost[leg]  # (i, j)
            back[leg] = np.argmin(tot, axis=0)  # the first minimum: column 0 wins ties
            value = tot[back[leg], cols]
        choice = np.empty(n1, dtype=np.int64)
        choice[-1] = int(np.argmin(value))
        for leg in range(legs - 1, -1, -1):
            choice[leg] = back[leg, choice[leg + 1]]
        return choice, cost[np.arange(legs), choice[:-1], choice[1:]]


def waypoint_grids(pts: Array, model: VehicleModel, grid: int | None) -> NDArray[np.int64]:
    """Uniform headings of the coarse DP at P_1 ... P_N ((N,) ints).

    ``grid`` for every waypoint, or with None: :func:`auto_grid` of the mission's size,
    and at least :data:`GRID_SHORT` next to a leg shorter than :data:`SHORT_LEG_RHO`
    turn radii (there the mission time has narrow valleys in the headings).
    """
    n = pts.shape[0] - 1
    if grid is not None:
        return np.full(n, int(grid), dtype=np.int64)
    length = np.hypot(*np.diff(pts, axis=0).T)  # (N,): leg k ends at P_k
    shortest = np.minimum(length, np.append(length[1:], np.inf))
    base = auto_grid(n)
    return np.where(shortest < SHORT_LEG_RHO * model.rho, max(base, GRID_SHORT), base)


def _coarse_candidates(pts: Array, psi0: float, grids: NDArray[np.int64],
                       seed: Array | None) -> tuple[Array, NDArray[np.int64]]:
    """Candidates (N + 1, K) and their counts: row 0 the start heading; row k the chord
    into P_k, the chord out of it, their bisector, the seed (when given), then
    ``grids[k-1]`` uniform headings (the rest of the row repeats column 0)."""
    d = np.diff(pts, axis=0)
    into = np.arctan2(d[:, 1], d[:, 0])  # (N,): direction of the chord of leg k
    out = np.append(into[1:], into[-1])
    bis = np.arctan2(np.sin(into) + np.sin(out), np.cos(into) + np.cos(out))
    extra = np.column_stack([into, out, bis] if seed is None else [into, out, bis, seed])
    n_extra = extra.shape[1]
    count = np.concatenate([[1], n_extra + grids])
    cand = np.empty((pts.shape[0], int(count.max())))
    cand[0] = psi0
    cand[1:, :n_extra] = extra
    cols = np.arange(cand.shape[1] - n_extra)
    uniform = -math.pi + (2.0 * math.pi / grids[:, None]) * cols[None, :]
    cand[1:, n_extra:] = np.where(cols[None, :] < grids[:, None], uniform, into[:, None])
    return _wrap(cand), count


def plan_mission(
    start: Sequence[float],
    waypoints: ArrayLike,
    wind: ArrayLike,
    model: VehicleModel,
    *,
    grid: int | None = None,
    seed_headings: ArrayLike | None = None,
    tol: float = DEFAULT_TOL,
) -> MissionPlan:
    """The fastest path from ``start`` through ``waypoints`` in order, headings free.

    Parameters
    ----------
    start : (x, y, psi) of the start: m north, m east, rad clockwise from north.
    waypoints : (N, 2) x north, y east of the waypoints passed after the start, m, N >= 1;
        consecutive points must differ.
    wind : (w_x, w_y) for every leg, or (N, 2) one per leg (leg k ends at waypoint k),
        m/s; slower than the airspeed (Assumption 1).
    model : the vehicle model.
    grid : uniform headings per waypoint of the coarse DP (>= 4); None: automatic
        (:func:`waypoint_grids`).
    seed_headings : (N,) headings (rad) added to each waypoint's candidates, e.g. the
        flown ones; the result is then never slower than the legs between them.
    tol : rad, > 0: the refinement's final step.

    Returns
    -------
    MissionPlan

    Raises
    ------
    InputError
        Malformed or non-finite input, a wind not below the airspeed, coincident
        consecutive waypoints, a bad grid or tol.
    """
    s, wp, w, seed = _check(start, waypoints, wind, model, seed_headings)
    n = wp.shape[0]
    if grid is not None and not (isinstance(grid, int | np.integer) and grid >= 4):
        raise InputError(f"grid must be an integer >= 4 (headings per waypoint), got {grid!r}",
                         setting="grid")
    if not (math.isfinite(tol) and tol > 0.0):
        raise InputError(f"tol must be > 0 rad, got {tol}", setting="tol")
    chain = _Chain(s, wp, w, model)
    grids = waypoint_grids(chain.pts, model, grid)
    cand, count = _coarse_candidates(chain.pts, s[2], grids, seed)
    choice, leg_t = chain.dp(cand, count)
    psi = cand[np.arange(n + 1), choice]
    total = float(leg_t.sum())
    if not math.isfinite(total):
        raise InputError("no fast path joins the waypoints (a leg's planner found none)")
    # pattern search on the chain (step 2 of the module docstring)
    step = np.concatenate([[0.0], math.pi / grids])
    offsets = np.array([0.0, -1.0, 1.0])
    for _ in range(_MAX_REFINE):
        live = step >= tol
        if not live.any():
            break
        cand = _wrap(psi[:, None] + np.where(live, step, 0.0)[:, None] * offsets[None])
        choice, new_t = chain.dp(cand, np.where(live, 3, 1), known=leg_t)
        new_total = float(new_t.sum())
        if new_total <= total:
            psi = cand[np.arange(n + 1), choice]
            total, leg_t = new_total, new_t
            stay = choice == 0
        else:  # cannot happen (the current headings are column 0); kept safe
            stay = np.ones(n + 1, dtype=bool)
        step = np.where(live & stay, 0.5 * step, step)
    # step 3: the legs between the chosen headings, planned once more by the same kernel
    sol = chain.solve(np.arange(n), psi[:-1], psi[1:])
    legs = []
    for k in range(n):
        a = (float(chain.pts[k, 0]), float(chain.pts[k, 1]), float(psi[k]))
        b = (float(wp[k, 0]), float(wp[k, 1]), float(psi[k + 1]))
        r = sol[k]
        legs.append(plan_from_solution(a, b, (float(w[k, 0]), float(w[k, 1])), model,
                                       int(r[0]), float(r[1]), float(r[2]), float(r[3]),
                                       float(r[4])))
    return MissionPlan(
        start=s,
        waypoints=tuple((float(x), float(y)) for x, y in wp),
        winds=tuple((float(x), float(y)) for x, y in w),
        model=model,
        headings=tuple(float(v) for v in psi[1:]),
        legs=tuple(legs),
        grid=int(grids.max()),
        n_plans=chain.n_plans,
    )
