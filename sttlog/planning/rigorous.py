"""The rigorous planner: analytic-arc indirect shooting (paper, section "Algorithm for
Rigorous Calculation of Optimal Path", eqs. 27-54, steps 1-8) that finds its own guess.

Frame: x north, y east, psi from x toward y (clockwise seen from above); m, s, rad.

``plan_rigorous`` takes its initial guesses from the fast planner's candidates
(sttlog.planning.fast), solves the boundary-value problem by damped Newton on the
analytic arcs (sttlog.planning.arcs) and returns a ``RigorousPlan``. Two shooting forms:

* single (the paper's): unknowns (lambda_x, lambda_y, lambda_psi0, t_e), residuals of
  eqs. 34-37 at t_e. Good while the unsaturated arcs are short.
* two-sided (ours): unknowns (lambda_x, lambda_y, lambda_psi0, lambda_psi_e, tau),
  forward from the start and backward from the goal to the one long unsaturated arc
  (the fast path's straight), linked in its well-conditioned form (arcs.unsat_link).
  Single shooting amplifies errors by exp(|a_psi/a_beta| tau) along that arc (e^40 for a
  40 s straight with the paper's parameters), which no double precision Newton survives.

a_beta = 0 (no unsaturated arcs) goes to sttlog.planning.rigorous_singular. See
docs/rigorous.md for the initialization strategy and the failure modes.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sttlog.errors import InputError
from sttlog.inputs import check_planner_case, in_planner_range
from sttlog.jit import njit
from sttlog.jsonsafe import json_num
from sttlog.model import VehicleModel
from sttlog.planning import arcs
from sttlog.planning.fast import candidate_plans
from sttlog.planning.plan import Frame, Plan
from sttlog.planning.rigorous_singular import singular_costates, singular_pieces
from sttlog.planning.rigorous_solve import TOL, Problem, newton

KIND_NAME = {arcs.UNSAT: "unsaturated", arcs.UPPER: "upper", arcs.LOWER: "lower"}

#: Largest |a_psi/a_beta| * 2 pi / (|a_psi| delta_max) (time constants of the unsaturated
#: arc per turn) accepted.
MAX_STIFFNESS = 5e3

#: A found path is accepted as no worse than the fast one within this margin (s).
FAST_MARGIN = 1e-6


@dataclass(frozen=True)
class RigorousArc:
    """One arc of the rigorous path: kind "unsaturated", "upper" or "lower"; duration s."""

    kind: str
    duration: float


@dataclass(frozen=True)
class RigorousPlan(Plan):
    """A Plan whose control is the optimal delta_r(t) of the minimum principle.

    Extra attributes
    ----------------
    lambda_x, lambda_y : constant costates, s/m (eqs. 28-29), scaled so that H = 0.
    lambda_psi0 : lambda_psi at t = 0, s/rad.
    arcs : the arc sequence with durations.
    residual : max |scaled boundary residual| at the solution.
    pieces : (n, 9) array per arc: kind, t0, duration, x, y, psi, lambda_psi at its
        start, psi and lambda_psi at its end (used for sampling; inertial frame).

    ``sample_at``/``sample`` evaluate the analytic arcs, so delta_r(t) is continuous on
    unsaturated arcs. ``segments`` is empty (the control is not piecewise constant).
    """

    lambda_x: float = math.nan
    lambda_y: float = math.nan
    lambda_psi0: float = math.nan
    arcs: tuple[RigorousArc, ...] = ()
    residual: float = math.nan
    pieces: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 9)),
                                        compare=False, repr=False)

    def sample_at(
        self, times: NDArray[np.float64], frame: Frame = "inertial"
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """States (n, 3) as x, y, psi and delta_r (n,) at ``times`` (s from the start).

        Times are clipped to [0, time_s]. frame "air" removes w t (eq. 79).
        """
        t = np.clip(np.asarray(times, dtype=float).ravel(), 0.0, self.time_s)
        states = np.zeros((t.size, 3))
        delta = np.zeros(t.size)
        if not self.converged or self.pieces.shape[0] == 0:
            states[:] = self.start
            return states, delta
        m = self.model
        wx, wy = self.wind
        lx, ly = self.lambda_x, self.lambda_y
        t0s = self.pieces[:, 1]
        idx = np.clip(np.searchsorted(t0s, t, side="right") - 1, 0, len(t0s) - 1)
        _sample_pieces(self.pieces, t, idx, m.airspeed, m.a_psi, m.a_beta, m.delta_max,
                       wx, wy, lx, ly, states, delta)
        if frame == "air":
            states[:, 0] -= wx * t
            states[:, 1] -= wy * t
        return states, delta

    def to_json(self) -> dict[str, Any]:
        """{"time_s", "converged", "lambda_x", "lambda_y", "lambda_psi0", "arcs"[, "reason"]}."""
        ok = self.converged
        out: dict[str, Any] = {
            "time_s": self.time_s if ok else None,
            "converged": ok,
            # NaN (start = goal has no costates) is null: JSON has no NaN
            "lambda_x": json_num(self.lambda_x) if ok else None,
            "lambda_y": json_num(self.lambda_y) if ok else None,
            "lambda_psi0": json_num(self.lambda_psi0) if ok else None,
            "arcs": [{"kind": a.kind, "duration_s": a.duration} for a in self.arcs],
        }
        if self.reason:
            out["reason"] = self.reason
        return out


@njit(cache=True)
def _sample_pieces(pieces: NDArray[np.float64], t: NDArray[np.float64],
                   idx: NDArray[np.intp], v: float, ap: float, ab: float, dm: float,
                   wx: float, wy: float, lx: float, ly: float,
                   states: NDArray[np.float64], delta: NDArray[np.float64]) -> None:
    """Fill ``states`` (n, 3) and ``delta`` (n,) at times ``t`` (s, inertial frame) on the
    arcs ``pieces[idx]`` (one compiled loop; the arcs' own closed forms, eqs. 43-46 and the
    unsaturated arc of :func:`sttlog.planning.arcs.unsat_sample`)."""
    for i in range(t.size):
        k = idx[i]
        kind = int(pieces[k, 0])
        t0, dur = pieces[k, 1], pieces[k, 2]
        x, y, psi, lp = pieces[k, 3], pieces[k, 4], pieces[k, 5], pieces[k, 6]
        tr = min(max(t[i] - t0, 0.0), dur)
        if kind == arcs.UNSAT and ab == 0.0:  # the singular straight
            states[i, 0] = x + (v * math.cos(psi) + wx) * tr
            states[i, 1] = y + (v * math.sin(psi) + wy) * tr
            states[i, 2] = psi
            delta[i] = 0.0
        elif kind == arcs.UNSAT:
            xs, ys, ps, _l, d = arcs.unsat_sample(tr, dur, x, y, psi, lp, pieces[k, 7],
                                                  pieces[k, 8], lx, ly, v, ap, ab, wx, wy)
            states[i, 0], states[i, 1], states[i, 2] = xs, ys, ps
            delta[i] = max(-dm, min(dm, d))
        else:
            xs, ys, ps, _l = arcs.sat_state(kind, tr, x, y, psi, lp, lx, ly, v, ap, ab, dm,
                                            wx, wy)
            states[i, 0], states[i, 1], states[i, 2] = xs, ys, ps
            delta[i] = kind * dm


# ----------------------------------------------------------------------------------------
# initial guesses from a fast-planner path (step 1)
# ----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Guess:
    """An initial guess: form "turnpike" (z = lx, ly, lpsi0, lpsi_e, tau) or "single"
    (z = lx, ly, lpsi0, t_e), with the scales of its unknowns."""

    form: str
    z: tuple[float, ...]
    scale: tuple[float, ...]
    label: str


def _lpsi_from_h0(psi: float, delta: float, lx: float, ly: float, m: VehicleModel,
                  wind: tuple[float, float]) -> float:
    """lambda_psi making H = 0 (eq. 27) at heading psi under control delta (s/rad)."""
    if delta == 0.0:
        return 0.0
    th = psi + m.a_beta * delta
    h1 = 1.0 + lx * (m.airspeed * math.cos(th) + wind[0]) + ly * (
        m.airspeed * math.sin(th) + wind[1])
    return -h1 / (m.a_psi * delta)


def guesses_from_fast(fast: Plan) -> Iterator[Guess]:
    """Initial guesses from a fast path (its three segments), best first.

    (lambda_x, lambda_y): direction phi of the straight (or the bisector of the headings
    at the two switches of a CCC path), |lambda| from H = 0 on the straight with
    delta_r = 0 (dH/d delta = 0 there needs lambda_psi = 0): |lambda| = 1/(V + w.u_phi).
    lambda_psi0 (and lambda_psi_e): H = 0 at the start (goal) under the first (last)
    segment's control. t_e: the fast time; tau: the straight's duration.
    """
    m = fast.model
    v, wind = m.airspeed, fast.wind
    segs = fast.segments
    if len(segs) != 3:
        return
    psi0 = fast.start[2]
    psi_a = psi0 + m.a_psi * segs[0].delta_r * segs[0].duration
    psi_b = psi_a + m.a_psi * segs[1].delta_r * segs[1].duration
    straight = segs[1].kind == "S"
    mid = 0.5 * (psi_a + psi_b)
    phis = (mid,) if straight else (mid + math.pi, mid)
    rho_v = m.rho / v
    for phi in phis:
        den = v * math.cos(psi_a - phi) + wind[0] * math.cos(phi) + wind[1] * math.sin(phi)
        if not den > 0.0:
            continue
        lam = 1.0 / den
        lx, ly = -lam * math.cos(phi), -lam * math.sin(phi)
        d0 = segs[0].delta_r if segs[0].duration > 1e-9 else segs[1].delta_r
        d2 = segs[2].delta_r if segs[2].duration > 1e-9 else segs[1].delta_r
        lp0 = _lpsi_from_h0(psi0, d0, lx, ly, m, wind)
        lpe = _lpsi_from_h0(fast.goal[2], d2, lx, ly, m, wind)
        lps = v * abs(m.a_beta) * lam / abs(m.a_psi)  # lambda_psi at |P| = 1 (eq. 42)
        if straight:
            yield Guess("turnpike", (lx, ly, lp0, lpe, segs[1].duration),
                        (lam, lam, lps, lps, max(rho_v, segs[1].duration)), "turnpike")
        yield Guess("single", (lx, ly, lp0, fast.time_s),
                    (lam, lam, lps, max(rho_v, fast.time_s)), "single")


# ----------------------------------------------------------------------------------------
# solving one guess and building the plan
# ----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Solution:
    time_s: float
    z: NDArray[np.float64]
    pieces: NDArray[np.float64]
    residual: float
    form: str


def _pieces_single(pb: Problem, z: NDArray[np.float64]) -> NDArray[np.float64]:
    n = arcs.residual_single(z, pb.prob, pb.rec_f, np.zeros(4))
    rec = pb.rec_f[:n]
    out = np.zeros((n, 9))
    out[:, :7] = rec
    for i in range(n):
        if i + 1 < n:
            out[i, 7:9] = rec[i + 1, arcs.REC_PSI], rec[i + 1, arcs.REC_LPSI]
        else:
            p = pb.prob
            _x, _y, ps, lp = arcs.arc_state(int(rec[i, 0]), rec[i, 2], *rec[i, 3:7], z[0], z[1],
                                            p[8], p[9], p[10], p[11], p[6], p[7])
            out[i, 7:9] = ps, lp
    return out


def _pieces_turnpike(pb: Problem, z: NDArray[np.float64]) -> NDArray[np.float64]:
    arcs.residual_turnpike(z, pb.prob, pb.rec_f, pb.rec_b, np.zeros(5), pb.ends)
    p = pb.prob
    lx, ly = z[0], z[1]
    nf, nb = int(pb.ends[0]), int(pb.ends[1])
    t1, t2 = pb.ends[2], pb.ends[3]
    tau = z[4]
    rows = []
    for i in range(nf):
        r = pb.rec_f[i]
        _x, _y, ps, lp = arcs.arc_state(int(r[0]), r[2], *r[3:7], lx, ly, p[8], p[9], p[10],
                                        p[11], p[6], p[7])
        rows.append([*r[:7], ps, lp])
    e = pb.ends
    rows.append([arcs.UNSAT, t1, tau, e[4], e[5], e[6], e[7], e[10], e[11]])
    te = t1 + tau - t2
    for i in range(nb - 1, -1, -1):
        r = pb.rec_b[i]
        kind, dt = int(r[0]), r[2]  # dt < 0: the arc runs from te + t0 + dt to te + t0
        x, y, ps, lp = arcs.arc_state(kind, dt, *r[3:7], lx, ly, p[8], p[9], p[10], p[11],
                                      p[6], p[7])
        rows.append([kind, te + r[1] + dt, -dt, x, y, ps, lp, r[5], r[6]])
    return np.array(rows, dtype=float)


def _obeys_minimum_principle(pieces: NDArray[np.float64], z: NDArray[np.float64],
                             pb: Problem, n_per_arc: int = 9) -> bool:
    """Sample every arc and check that its control minimises H over the bounds (up to
    1e-9) and that delta_bar stays inside the bounds on unsaturated arcs. This guards the
    two-sided form, whose link only matches the ends of the unsaturated arc."""
    p = pb.prob
    v, ap, ab, dm, wx, wy = p[8], p[9], p[10], p[11], p[6], p[7]
    lx, ly = z[0], z[1]
    # the link residual r_q = q_in - ... is solved to TOL (rad), and delta = -q/a_beta
    d_tol = 1e-6 * dm + 10.0 * TOL / abs(ab)
    for row in pieces:
        kind, dur = int(row[0]), row[2]
        for tr in np.linspace(0.0, dur, n_per_arc):
            if kind == arcs.UNSAT:
                _x, _y, psi, lp, d = arcs.unsat_sample(tr, dur, row[3], row[4], row[5], row[6],
                                                       row[7], row[8], lx, ly, v, ap, ab, wx, wy)
                if abs(d) > dm + d_tol:
                    return False
                d = max(-dm, min(dm, d))
            else:
                _x, _y, psi, lp = arcs.sat_state(kind, tr, *row[3:7], lx, ly, v, ap, ab, dm,
                                                 wx, wy)
                d = kind * dm
            h = arcs.hamiltonian(psi, lp, d, lx, ly, v, ap, ab, wx, wy)
            _k, dbest = arcs.select_control(psi, lp, lx, ly, v, ap, ab, dm, wx, wy, True)
            if h > arcs.hamiltonian(psi, lp, dbest, lx, ly, v, ap, ab, wx, wy) + 1e-9:
                return False
    return True


def _solve_guess(pb: Problem, g: Guess) -> tuple[_Solution | None, str]:
    fun = pb.turnpike if g.form == "turnpike" else pb.single
    res = newton(fun, np.array(g.z), np.array(g.scale))
    if not res.ok or res.r is None:
        return None, f"{g.label}: {res.message}"
    z = res.z
    pieces = _pieces_turnpike(pb, z) if g.form == "turnpike" else _pieces_single(pb, z)
    if not _obeys_minimum_principle(pieces, z, pb):
        return None, f"{g.label}: the control violates the minimum principle on an arc"
    t_end = float(pieces[-1, 1] + pieces[-1, 2])
    return _Solution(t_end, z, pieces, float(np.max(np.abs(res.r))), g.form), ""


def _failure(start: Sequence[float], goal: Sequence[float], wind: Sequence[float],
             model: VehicleModel, reason: str, detail: dict[str, Any] | None = None
             ) -> RigorousPlan:
    return RigorousPlan("rigorous", (float(start[0]), float(start[1]), float(start[2])),
                        (float(goal[0]), float(goal[1]), float(goal[2])),
                        (float(wind[0]), float(wind[1])), model, False, math.nan,
                        reason=reason, detail=detail or {})


def _build(start: tuple[float, float, float], goal: tuple[float, float, float],
           wind: tuple[float, float], model: VehicleModel, sol: _Solution,
           fast_time: float) -> RigorousPlan:
    pieces = sol.pieces
    keep = pieces[:, 2] > 0.0
    pieces = pieces[keep] if keep.any() else pieces[:1]
    merged: list[RigorousArc] = []
    for row in pieces:
        name = KIND_NAME[int(row[0])]
        if merged and merged[-1].kind == name:
            merged[-1] = RigorousArc(name, merged[-1].duration + float(row[2]))
        else:
            merged.append(RigorousArc(name, float(row[2])))
    letters = {"unsaturated": "U", "upper": "R" if model.a_psi > 0 else "L",
               "lower": "L" if model.a_psi > 0 else "R"}
    return RigorousPlan(
        "rigorous", start, goal, wind, model, True, sol.time_s,
        path_type="".join(letters[a.kind] for a in merged),
        detail={"form": sol.form, "fast_time_s": fast_time},
        lambda_x=float(sol.z[0]), lambda_y=float(sol.z[1]), lambda_psi0=float(sol.z[2]),
        arcs=tuple(merged), residual=sol.residual, pieces=pieces)


def plan_rigorous(
    start: Sequence[float], goal: Sequence[float], wind: Sequence[float],
    model: VehicleModel, *, init: Plan | None = None, max_candidates: int = 8,
) -> RigorousPlan:
    """Minimum-time path by analytic-arc indirect shooting, with automatic initial guess.

    Parameters
    ----------
    start, goal : (x, y, psi): m north, m east, rad clockwise from north.
    wind : (w_x, w_y), m/s; |w| < V.
    model : the vehicle model (any signs of a_psi and a_beta; a_beta = 0 is the
        bang-bang/singular limit, see rigorous_singular.py).
    init : a fast-planner Plan to start from (default: the fast planner's candidates).
    max_candidates : how many fast candidates (fastest first) may seed the shooting.

    Returns
    -------
    RigorousPlan; converged=False with a reason when no extremal was found, or when only
    extremals slower than the fast path were found (never raises). The returned extremal
    is the fastest one found among those seeded by fast candidates within 2 % of the best.
    """
    try:
        s = tuple(float(v) for v in start)
        g = tuple(float(v) for v in goal)
        w = tuple(float(v) for v in wind)
    except (TypeError, ValueError):
        return _failure((math.nan,) * 3, (math.nan,) * 3, (math.nan,) * 2, model,
                        "start, goal and wind must be numbers")
    if len(s) != 3 or len(g) != 3 or len(w) != 2 or not all(
            math.isfinite(v) for v in (*s, *g, *w)):
        return _failure((math.nan,) * 3, (math.nan,) * 3, (math.nan,) * 2, model,
                        "start and goal must be 3 finite numbers, wind 2")
    if not in_planner_range(s, g, w):
        try:
            check_planner_case(s, g, w)
        except InputError as err:
            return _failure(s, g, w, model, str(err))
    if math.hypot(*w) >= model.airspeed:
        return _failure(s, g, w, model, "wind speed must be below the airspeed")
    if model.a_beta == 0.0:
        return _plan_singular(s, g, w, model, init)
    stiff = abs(model.a_psi / model.a_beta) * 2.0 * math.pi / model.turn_rate
    if stiff > MAX_STIFFNESS:
        # Measured on eq. 83 cases: 100 % converge at 3.6e3 (a_beta = -0.01 with the
        # paper's other parameters), 91 % at 1.2e4 (the minimum-principle check then
        # fails on rounding of delta = -q / a_beta).
        return _failure(s, g, w, model, f"|a_psi/a_beta| is too large: {stiff:.3g} "
                        f"unsaturated-arc time constants per turn > {MAX_STIFFNESS:g}; the "
                        "arcs are too stiff for double precision (near the bang-bang limit "
                        "a_beta = 0)")
    if math.hypot(g[0] - s[0], g[1] - s[1]) < 1e-9 and abs(
            math.remainder(g[2] - s[2], 2.0 * math.pi)) < 1e-12:
        return RigorousPlan("rigorous", s, g, w, model, True, 0.0, reason="start = goal")
    cands = candidate_plans(s, g, w, model)
    if init is not None and init.converged:
        cands = [init, *[c for c in cands if c.path_type != init.path_type
                         or abs(c.time_s - init.time_s) > 1e-9]]
    if not cands:
        return _failure(s, g, w, model, "no fast-planner path to start from")
    fast_time = min(c.time_s for c in cands)
    pb = Problem(s, g, w, model.airspeed, model.a_psi, model.a_beta, model.delta_max)
    best: _Solution | None = None
    notes: list[str] = []
    solved: set[int] = set()
    for cand, guess in _attempts(cands[:max_candidates]):
        if best is not None and best.time_s <= fast_time + FAST_MARGIN and (
                guess.label.startswith("multi-start") or cand.time_s > 1.02 * best.time_s):
            break
        if id(cand) in solved:
            continue  # this candidate already gave an extremal no slower than the fast path
        sol, why = _solve_guess(pb, guess)
        if sol is None:
            if len(notes) < 8:
                notes.append(f"{cand.path_type} {why}")
            continue
        if best is None or sol.time_s < best.time_s:
            best = sol
        if sol.time_s <= fast_time + FAST_MARGIN and not guess.label.startswith("multi"):
            solved.add(id(cand))
    if best is None:
        return _failure(s, g, w, model, "shooting did not converge from any fast-path guess "
                        f"({N_MULTISTART} multi-starts included)",
                        {"attempts": notes, "fast_time_s": fast_time})
    if best.time_s > fast_time + FAST_MARGIN:
        # An extremal, but not the optimum: the fast path is a feasible path that is faster.
        return _failure(s, g, w, model, f"only a slower extremal was found ({best.time_s:.6g} s "
                        f"> fast {fast_time:.6g} s)",
                        {"extremal_time_s": best.time_s, "fast_time_s": fast_time,
                         "lambda": [float(v) for v in best.z[:3]]})
    return _build(s, g, w, model, best, fast_time)


def _plan_singular(start: tuple[float, float, float], goal: tuple[float, float, float],
                   wind: tuple[float, float], model: VehicleModel,
                   init: Plan | None) -> RigorousPlan:
    """a_beta = 0 (bang-bang/singular): the fast candidates checked as extremals
    (sttlog.planning.rigorous_singular), fastest first."""
    if math.hypot(goal[0] - start[0], goal[1] - start[1]) < 1e-9 and abs(
            math.remainder(goal[2] - start[2], 2.0 * math.pi)) < 1e-12:
        return RigorousPlan("rigorous", start, goal, wind, model, True, 0.0,
                            reason="start = goal")
    cands = candidate_plans(start, goal, wind, model)
    if init is not None and init.converged:
        cands = [init, *cands]
    if not cands:
        return _failure(start, goal, wind, model, "no fast-planner path to start from")
    fast_time = min(c.time_s for c in cands)
    for cand in cands:
        if cand.time_s > fast_time + FAST_MARGIN:
            break
        lam = singular_costates(cand)
        if lam is None:
            continue
        got = singular_pieces(cand, *lam)
        if got is None:
            continue
        pieces, worst = got
        sol = _Solution(cand.time_s, np.array(lam), pieces, worst, "singular (a_beta = 0)")
        return _build(start, goal, wind, model, sol, fast_time)
    return _failure(start, goal, wind, model, "a_beta = 0 (bang-bang/singular problem, no "
                    "unsaturated arcs): no fast path satisfies the minimum principle with "
                    "H = 0, and the analytic shooting of eqs. 38-54 needs a_beta != 0")


#: Number of perturbed restarts tried when the guesses of the fast candidates fail or
#: only reach a slower extremal.
N_MULTISTART = 200


def _attempts(cands: list[Plan]) -> Iterator[tuple[Plan, Guess]]:
    """The guesses to try, in order: each candidate's own (fastest candidate first), then
    seeded random perturbations of the three fastest candidates' guesses (deterministic).

    Perturbations: phi by N(0, 0.15) rad, |lambda| by a log-normal factor (0.1), lambda_psi
    by N(0, 0.3) of its |P| = 1 scale, tau by a log-normal factor (0.3), t_e by 5 %.
    """
    base: list[tuple[Plan, Guess]] = []
    for cand in cands:
        for guess in guesses_from_fast(cand):
            base.append((cand, guess))
            yield cand, guess
    top = [b for b in base if b[0].time_s <= cands[min(2, len(cands) - 1)].time_s]
    if not top:
        return
    rng = np.random.default_rng(0)
    for k in range(N_MULTISTART):
        cand, g = top[k % len(top)]
        z = np.array(g.z, dtype=float)
        lam = math.hypot(z[0], z[1]) * math.exp(rng.normal(0.0, 0.1))
        phi = math.atan2(-z[1], -z[0]) + rng.normal(0.0, 0.15)
        z[0], z[1] = -lam * math.cos(phi), -lam * math.sin(phi)
        z[2] += rng.normal(0.0, 0.3) * g.scale[2]
        if g.form == "turnpike":
            z[3] += rng.normal(0.0, 0.3) * g.scale[3]
            z[4] *= math.exp(rng.normal(0.0, 0.3))
        else:
            z[3] *= math.exp(rng.normal(0.0, 0.05))
        yield cand, Guess(g.form, tuple(z), g.scale, f"multi-start {k}")
