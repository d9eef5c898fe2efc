"""The fast planner: eight Dubins-like candidates in the air-mass frame (paper, section
"Algorithm for Fast Calculation of Optimal Path", eqs. 55-82, steps 1-3).

Frame: x north, y east, psi from x toward y (clockwise seen from above); m, s, rad.

How it works
------------
In the air-mass frame the goal is a virtual target moving at -w (Fig. 3). We parametrise
the interception by the target's travel time T = T_vt(d) = d/|w| (eq. 55) instead of d, so
the no-wind case is the same code (the target simply stands still). For each candidate
word we solve T_p(T) - T = 0 (the paper's T_p(d) - T_vt(d) = 0) and keep the smallest
root over all candidates (steps 1-2); eq. 79 maps the path back to the inertial frame.

Candidate geometry (Fig. 4). On a clockwise arc R (psi increasing) the air velocity points
along psi + kappa, on L along psi - kappa, on S along psi, with
kappa = a_beta delta_r_max sign(a_psi) (= -beta_hat for a_psi > 0; see VehicleModel.kink).
An arc of turn direction s = +1 (R) / -1 (L) whose air velocity direction is theta has its
centre at p + s rho n(theta), n(theta) = (-sin theta, cos theta). Writing D = c_f - c_0 for
the vector between the first and last arc centres, the closed forms used are

* CSC: the straight line of direction alpha satisfies D . n(alpha) = rho cos(kappa)(s3 - s1)
  and has length l = D . u(alpha) >= 0. RSR/LSL always exist, RSL/LSR need
  |D| >= 2 rho cos(kappa) (Lemma 2; eqs. 60-66 are the same tangency in the paper's form).
* CCC: the middle centre c_m lies at 2 rho cos(kappa) from both outer centres (eqs. 57-58),
  so |D| <= 4 rho cos(kappa) (Lemma 1). Its two solutions are the sigma and xi variants;
  each is followed continuously as one candidate and labelled by its middle-arc length.

Root finding (the paper's Brent step, made safe). T_p(T) - T jumps wherever an arc angle
wraps through 0 or 2 pi (its M(.) in eqs. 67-72) and ends at the existence boundaries
(eqs. 80-82). A single bracket over the whole domain can therefore hold several sign
changes, and Brent's method may converge onto a jump or a later root; this is how the
paper's Table 1 case 4 missed the LSL path (13.68 s, not 14.12 s). Here each candidate's
domain is split at every such point, computed in closed form (a linear or quadratic
equation in T each), and the pieces are searched from T = 0 upward:

* On a piece where T_p - T is provably strictly decreasing, the end values decide.
  RSR/LSL: always (the arc sum is constant between wraps, and |dl/dT| <= |w| < V).
  RSL/LSR: where l > l* = (2 rho - e) / sqrt(V^2/|w|^2 - 1), e = 2 rho cos(kappa), since
  |grad L| = sqrt(1 + (2 rho - e)^2 / l^2) for the path length L (derived for this module).
  CCC: where h > 2 rho |w| / V, h the half-chord of the middle centre, since |grad L| = 2 rho / h.
* Elsewhere (thin regions next to a sqrt-singular existence boundary) the piece is sampled
  on Chebyshev-Lobatto points, which cluster at the ends, and the first sign change wins.

Every root is checked to be a true root (|T_p - T| tiny), not a jump.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from sttlog.angles import TWO_PI, wrap_2pi
from sttlog.errors import InputError
from sttlog.inputs import check_planner_case, in_planner_range
from sttlog.jit import njit
from sttlog.model import VehicleModel
from sttlog.planning.plan import Plan, Segment

#: Candidate words in search order: (s1, middle, s3, branch). middle 0 = straight S,
#: 1 = arc of the opposite turn; branch picks the middle-centre solution of CCC words.
CANDIDATES: tuple[tuple[int, int, int, int], ...] = (
    (1, 0, 1, 0),  # RSR
    (-1, 0, -1, 0),  # LSL
    (1, 0, -1, 0),  # RSL
    (-1, 0, 1, 0),  # LSR
    (1, 1, 1, 1),  # RLR, middle centre left of c0 -> cf
    (1, 1, 1, -1),  # RLR, middle centre right of c0 -> cf
    (-1, 1, -1, 1),  # LRL
    (-1, 1, -1, -1),  # LRL
)
_CAND = np.array(CANDIDATES, dtype=np.int64)
_N_SAMPLES = 16  # Chebyshev samples on a piece that is not provably monotone
_ROOT_TOL = 1e-7  # s: |T_p - T| accepted as a root (a jump is >= 2 pi / Omega)
#: Scratch floats of one candidate's search (16 split points, then at most 16 piece ends).
#: The caller allocates them, so the compiled kernels allocate no arrays of their own:
#: loading a kernel that calls numba's np.empty imports numba.np.arrayobj (about 50 ms).
WORK_SIZE = 32


@njit(cache=True)
def _candidate_time(
    s1: int, mid: int, branch: int, d0x: float, d0y: float, wx: float, wy: float, t: float,
    psi0: float, psif: float, ec: float, e: float, omega: float, v: float,
) -> tuple[float, float, float, float]:
    """Air-frame time T_p of a candidate to the target at time t, and its three pieces.

    Returns (T_p, phi1, middle, phi3): arc angles in rad and the middle piece as a length
    (m, straight) or an angle (rad, arc). T_p is +inf where the candidate does not exist.
    """
    dx = d0x - wx * t
    dy = d0y - wy * t
    r2 = dx * dx + dy * dy
    if mid == 0:
        s3f = float(s1) if ec == 0.0 else -float(s1)
        if ec == 0.0:
            ell = math.sqrt(r2)
            alpha = math.atan2(dy, dx)
        else:
            if r2 < ec * ec:
                return math.inf, 0.0, 0.0, 0.0
            ell = math.sqrt(r2 - ec * ec)
            alpha = math.atan2(dy, dx) - math.asin(ec / math.sqrt(r2))
        p1 = wrap_2pi(s1 * (alpha - psi0))
        p3 = wrap_2pi(s3f * (psif - alpha))
        return (p1 + p3) / omega + ell / v, p1, ell, p3
    # CCC: s2 = -s1, s3 = s1
    if r2 > 4.0 * e * e:
        return math.inf, 0.0, 0.0, 0.0
    r = math.sqrt(r2)
    h = math.sqrt(max(e * e - 0.25 * r2, 0.0))
    if r > 0.0:
        ux = dx / r
        uy = dy / r
    else:
        ux = 1.0
        uy = 0.0
    mx = 0.5 * dx - branch * h * uy  # c_m - c0
    my = 0.5 * dy + branch * h * ux
    sf = float(s1)
    # n(psi_a) = -(c_m - c0) / (s1 e); n(th) = u(th + pi/2)
    psi_a = math.atan2(-sf * my, -sf * mx) - 0.5 * math.pi
    # n(psi_b) = (c_f - c_m) / (s1 e)
    psi_b = math.atan2(sf * (dy - my), sf * (dx - mx)) - 0.5 * math.pi
    p1 = wrap_2pi(sf * (psi_a - psi0))
    p2 = wrap_2pi(-sf * (psi_b - psi_a))
    p3 = wrap_2pi(sf * (psif - psi_b))
    return (p1 + p2 + p3) / omega, p1, p2, p3


@njit(cache=True, inline="always")
def _quad_roots(a: float, b: float, c: float, out: np.ndarray, n: int) -> int:
    """Append the real roots of a T^2 + b T + c = 0 (a >= 0) to out[n:]; stable form."""
    if a == 0.0:
        if b != 0.0:
            out[n] = -c / b
            n += 1
        return n
    disc = b * b - 4.0 * a * c
    if disc < 0.0:
        return n
    sq = math.sqrt(disc)
    q = -0.5 * (b + sq) if b >= 0.0 else -0.5 * (b - sq)
    if q != 0.0:
        out[n] = q / a
        out[n + 1] = c / q
        return n + 2
    out[n] = 0.0
    return n + 1


@njit(cache=True)
def _brent(
    s1: int, mid: int, branch: int, d0x: float, d0y: float, wx: float, wy: float,
    psi0: float, psif: float, ec: float, e: float, omega: float, v: float,
    a: float, b: float, fa: float, fb: float,
) -> float:
    """Brent's method (Brent 1973, ch. 4; the paper's ref. 23) for T_p(T) - T on [a, b].

    Written here rather than called from scipy so that it runs inside the compiled kernel.
    Requires fa * fb < 0. Returns the root, s.
    """
    c = a
    fc = fa
    d = b - a
    ee = d
    for _ in range(200):
        if fb * fc > 0.0:
            c = a
            fc = fa
            d = b - a
            ee = d
        if abs(fc) < abs(fb):
            a = b
            b = c
            c = a
            fa = fb
            fb = fc
            fc = fa
        tol = 2.0e-16 * abs(b) + 0.5e-13
        xm = 0.5 * (c - b)
        if abs(xm) <= tol or fb == 0.0:
            return b
        if abs(ee) >= tol and abs(fa) > abs(fb):
            s = fb / fa
            if a == c:
                p = 2.0 * xm * s
                q = 1.0 - s
            else:
                q = fa / fc
                r = fb / fc
                p = s * (2.0 * xm * q * (q - r) - (b - a) * (r - 1.0))
                q = (q - 1.0) * (r - 1.0) * (s - 1.0)
            if p > 0.0:
                q = -q
            p = abs(p)
            if 2.0 * p < min(3.0 * xm * q - abs(tol * q), abs(ee * q)):
                ee = d
                d = p / q
            else:
                d = xm
                ee = d
        else:
            d = xm
            ee = d
        a = b
        fa = fb
        if abs(d) > tol:
            b += d
        else:
            b += tol if xm > 0.0 else -tol
        fb = _candidate_time(s1, mid, branch, d0x, d0y, wx, wy, b, psi0, psif, ec, e,
                             omega, v)[0] - b
    return b


@njit(cache=True)
def _solve_candidate(
    ci: int, x0: float, y0: float, psi0: float, xf: float, yf: float, psif: float,
    wx: float, wy: float, v: float, omega: float, kappa: float, t_cap: float,
    work: np.ndarray,
) -> tuple[float, float, float, float]:
    """Smallest root T < t_cap of T_p(T) - T for candidate ``ci`` (step 1).

    ``work``: :data:`WORK_SIZE` floats of scratch space.
    Returns (T, phi1, middle, phi3); T = inf when there is none below t_cap.
    """
    rho = v / omega
    w2 = wx * wx + wy * wy
    wn = math.sqrt(w2)
    ck = math.cos(kappa)
    e = 2.0 * rho * ck
    s1 = _CAND[ci, 0]
    mid = _CAND[ci, 1]
    s3 = _CAND[ci, 2]
    branch = _CAND[ci, 3]
    # eq. 56 / Fig. 3: centres of the first arc and (at T = 0) of the last arc
    th0 = psi0 + s1 * kappa
    c0x = x0 - s1 * rho * math.sin(th0)
    c0y = y0 + s1 * rho * math.cos(th0)
    thf = psif + s3 * kappa
    cfx = xf - s3 * rho * math.sin(thf)
    cfy = yf + s3 * rho * math.cos(thf)
    d0x = cfx - c0x
    d0y = cfy - c0y
    d0 = math.sqrt(d0x * d0x + d0y * d0y)
    ec = rho * ck * (s3 - s1) if mid == 0 else 0.0
    if w2 == 0.0:
        # no wind: the target stands still and T_p is the answer (step 1, last sentence)
        tp, p1, pm, p3 = _candidate_time(s1, mid, branch, d0x, d0y, 0.0, 0.0, 0.0,
                                         psi0, psif, ec, e, omega, v)
        if tp < t_cap:
            return tp, p1, pm, p3
        return math.inf, 0.0, 0.0, 0.0
    # f(T) = T_p(T) - T < 0 beyond t_hi: arcs are shorter than a turn each, l <= |D(T)|
    n_arcs = 2.0 if mid == 0 else 3.0
    t_hi = (n_arcs * TWO_PI / omega + d0 / v) / (1.0 - wn / v) * (1.0 + 1e-9) + 1e-9
    t_hi = min(t_hi, t_cap)
    if t_hi <= 0.0:
        return math.inf, 0.0, 0.0, 0.0
    if mid != 0:
        # CCC exists only where |D(T)| <= 2e (Lemma 1): when the closest approach of
        # D(T) = D0 - w T on [0, t_hi] is clearly farther, every evaluation of the search
        # below would be inf, so the answer is known now. Legs longer than about four
        # turn radii plus the wind's drift end here: half of the eight candidates are free.
        tc = min(max((d0x * wx + d0y * wy) / w2, 0.0), t_hi)
        cx = d0x - wx * tc
        cy = d0y - wy * tc
        if cx * cx + cy * cy > 4.0 * e * e * (1.0 + 1e-9) + 1e-12:
            return math.inf, 0.0, 0.0, 0.0
    # ---- split points of this candidate's domain, all in closed form ----
    splits = work[:16]
    n = 0
    bq = -2.0 * (d0x * wx + d0y * wy)
    cq = d0 * d0
    splits[n] = (d0x * wx + d0y * wy) / w2  # |D| minimal: alpha (CSC) or phi2 (CCC) jumps
    n += 1
    if mid == 0:
        if ec != 0.0:
            n = _quad_roots(w2, bq, cq - ec * ec, splits, n)  # existence, eqs. 80-81
            # monotone where l > l*, i.e. |D|^2 > ec^2 + l*^2 (10 % margin on l*)
            gap = 2.0 * rho - e
            lstar2 = gap * gap / (v * v / w2 - 1.0) * 1.21 + 1e-12
            n = _quad_roots(w2, bq, cq - ec * ec - lstar2, splits, n)
            mono_r2 = ec * ec + lstar2
        else:
            mono_r2 = -1.0
        # wraps of phi1 (alpha = psi0) and phi3 (alpha = psif): D(T) . n(angle) = ec
        for ang in (psi0, psif):
            nx = -math.sin(ang)
            ny = math.cos(ang)
            den = wx * nx + wy * ny
            if den != 0.0:
                splits[n] = (d0x * nx + d0y * ny - ec) / den
                n += 1
    else:
        n = _quad_roots(w2, bq, cq - 4.0 * e * e, splits, n)  # existence, eq. 82
        # monotone where the half-chord h > 2 rho |w| / V (10 % margin)
        hmin = 2.0 * rho * wn / v * 1.1
        mono_r2 = 4.0 * (e * e - hmin * hmin)  # monotone where |D|^2 < mono_r2
        if mono_r2 > 0.0:
            n = _quad_roots(w2, bq, cq - mono_r2, splits, n)
        # phi1 wraps where c_m = c0 - s1 e n(psi0): |c_f(T) - c_m| = e
        px = c0x + s1 * e * math.sin(psi0) - cfx
        py = c0y - s1 * e * math.cos(psi0) - cfy
        n = _quad_roots(w2, 2.0 * (px * wx + py * wy), px * px + py * py - e * e, splits, n)
        # phi3 wraps where c_m = c_f(T) - s1 e n(psif): |c_m - c0| = e
        qx = d0x + s1 * e * math.sin(psif)
        qy = d0y - s1 * e * math.cos(psif)
        n = _quad_roots(w2, -2.0 * (qx * wx + qy * wy), qx * qx + qy * qy - e * e,
                        splits, n)
    pts = work[16:]
    m = 0
    pts[m] = 0.0
    m += 1
    for k in range(n):
        sk = splits[k]
        if sk > 0.0 and sk < t_hi:
            pts[m] = sk
            m += 1
    pts[m] = t_hi
    m += 1
    for k in range(2, m - 1):  # insertion sort of the splits (at most 9; 0 and t_hi stay)
        sk = pts[k]
        j = k - 1
        while j >= 1 and pts[j] > sk:
            pts[j + 1] = pts[j]
            j -= 1
        pts[j + 1] = sk
    # ---- search the pieces from T = 0 upward; the first true root is the minimum ----
    for k in range(m - 1):
        a = pts[k]
        b = pts[k + 1]
        if b - a <= 1e-12 * (1.0 + b):
            continue
        eps = 1e-10 * (1.0 + b)  # stay off the jump itself
        ta = a + eps if a > 0.0 else a
        tb = b - eps
        if tb <= ta:
            continue
        tmid = 0.5 * (ta + tb)
        dxm = d0x - wx * tmid
        dym = d0y - wy * tmid
        rm2 = dxm * dxm + dym * dym
        mono = rm2 > mono_r2 if mid == 0 else rm2 < mono_r2
        nsamp = 2 if mono else _N_SAMPLES
        tprev = ta
        fprev = math.nan
        for j in range(nsamp):
            if j == 0:
                tj = ta
            elif j == nsamp - 1:
                tj = tb
            else:
                tj = ta + (tb - ta) * 0.5 * (1.0 - math.cos(math.pi * j / (nsamp - 1)))
            fj = _candidate_time(s1, mid, branch, d0x, d0y, wx, wy, tj, psi0, psif,
                                 ec, e, omega, v)[0] - tj
            if not math.isfinite(fj):
                fprev = math.nan
                tprev = tj
                continue
            if fj == 0.0:
                root = tj
            elif math.isfinite(fprev) and (fprev > 0.0) != (fj > 0.0):
                root = _brent(s1, mid, branch, d0x, d0y, wx, wy, psi0, psif, ec, e,
                              omega, v, tprev, tj, fprev, fj)
            else:
                fprev = fj
                tprev = tj
                continue
            chk = _candidate_time(s1, mid, branch, d0x, d0y, wx, wy, root, psi0, psif,
                                  ec, e, omega, v)
            if abs(chk[0] - root) <= _ROOT_TOL:
                return root, chk[1], chk[2], chk[3]
            fprev = fj
            tprev = tj
    return math.inf, 0.0, 0.0, 0.0


@njit(cache=True)
def _solve(
    x0: float, y0: float, psi0: float, xf: float, yf: float, psif: float,
    wx: float, wy: float, v: float, omega: float, kappa: float, work: np.ndarray,
) -> tuple[int, float, float, float, float]:
    """Steps 1-2: the smallest interception time over the eight candidates.

    ``work``: :data:`WORK_SIZE` floats of scratch space.

    Returns (candidate index or -1, T, phi1, middle, phi3). Each candidate is searched
    only below the best time found so far.
    """
    # Exact ties happen in symmetric cases (Table 1 case 1: RLR and LRL). Break them
    # the same way in mirrored cases: prefer the path whose first turn is into the wind.
    cross = math.cos(psi0) * wy - math.sin(psi0) * wx
    into_wind = -1 if cross > 0.0 else (1 if cross < 0.0 else 0)
    best_i = -1
    best = (math.inf, 0.0, 0.0, 0.0)
    for ci in range(8):
        cap = best[0] * (1.0 + 1e-9) + 1e-9 if math.isfinite(best[0]) else math.inf
        r = _solve_candidate(ci, x0, y0, psi0, xf, yf, psif, wx, wy, v, omega, kappa, cap,
                             work)
        if not math.isfinite(r[0]):
            continue
        tie = best_i >= 0 and abs(r[0] - best[0]) <= 1e-9 * (1.0 + best[0])
        if (r[0] < best[0] and not tie) or (
            tie and _CAND[ci, 0] == into_wind and _CAND[best_i, 0] != into_wind
        ):
            best = r
            best_i = ci
    return best_i, best[0], best[1], best[2], best[3]


def candidate_plans(
    start: Sequence[float], goal: Sequence[float], wind: Sequence[float],
    model: VehicleModel,
) -> list[Plan]:
    """The Plan of every candidate that intercepts the target (its smallest root each),
    fastest first. ``plan_fast`` returns the first of them."""
    s, g, w = _check_inputs(start, goal, wind, model)
    out = []
    for ci in range(len(CANDIDATES)):
        r = _solve_candidate(ci, *s, *g, *w, model.airspeed, model.turn_rate, model.kink,
                             math.inf, np.empty(WORK_SIZE))
        if math.isfinite(r[0]):
            out.append(plan_from_solution(s, g, w, model, ci, *r))
    out.sort(key=lambda p: p.time_s)
    return out


def candidate_roots(
    start: Sequence[float], goal: Sequence[float], wind: Sequence[float],
    model: VehicleModel,
) -> dict[str, float]:
    """Smallest interception time (s) of each of the eight candidates (inf: none).

    Keys name the candidate: RSR, LSL, RSL, LSR, RLR+, RLR-, LRL+, LRL- (the sign is the
    side of the line between the outer centres on which the middle centre lies).
    """
    s, g, w = _check_inputs(start, goal, wind, model)
    names = ("RSR", "LSL", "RSL", "LSR", "RLR+", "RLR-", "LRL+", "LRL-")
    return {
        names[ci]: _solve_candidate(ci, *s, *g, *w, model.airspeed, model.turn_rate,
                                    model.kink, math.inf, np.empty(WORK_SIZE))[0]
        for ci in range(8)
    }


def solve_batch(cases: np.ndarray, v: float, omega: float, kappa: float) -> np.ndarray:
    """Plan many cases at once (compiled loop).

    Parameters
    ----------
    cases : (n, 8) array of x0, y0, psi0, xf, yf, psif, wx, wy (m, rad, m/s).
    v, omega, kappa : airspeed (m/s), max turn rate |a_psi| delta_max (rad/s) and the
        kink angle of VehicleModel.kink (rad).

    Returns
    -------
    (n, 5) array: candidate index (-1 if none), time (s), phi1, middle, phi3.
    """
    cases = np.ascontiguousarray(cases, dtype=np.float64)
    out = np.empty((cases.shape[0], 5))
    _solve_batch(cases, float(v), float(omega), float(kappa), out, np.empty(WORK_SIZE))
    return out


@njit(cache=True)
def _solve_batch(cases: np.ndarray, v: float, omega: float, kappa: float, out: np.ndarray,
                 work: np.ndarray) -> None:
    """The loop of :func:`solve_batch`: plans ``cases`` into ``out`` ((n, 5), given), with
    ``work`` (:data:`WORK_SIZE` floats) as scratch; allocates nothing."""
    for i in range(cases.shape[0]):
        c = cases[i]
        r = _solve(c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], v, omega, kappa, work)
        out[i, 0] = r[0]
        out[i, 1] = r[1]
        out[i, 2] = r[2]
        out[i, 3] = r[3]
        out[i, 4] = r[4]


@njit(cache=True, nogil=True)
def solve_batch_models(cases: np.ndarray) -> np.ndarray:
    """Plan many cases at once, each with its own model (compiled loop, without the GIL:
    threads run it side by side): the Monte Carlo of :mod:`sttlog.analysis.uncertainty`
    draws a model and a wind per case.

    Parameters
    ----------
    cases : (n, 11) array of x0, y0, psi0, xf, yf, psif, wx, wy (m, rad, m/s), then the
        airspeed V (m/s), max turn rate omega = |a_psi| delta_max (rad/s) and kink angle
        kappa of VehicleModel.kink (rad) of each case. A case with |w| >= V, V <= 0 or
        omega <= 0 is not planned (candidate -1, time inf).

    Returns
    -------
    (n, 5) array as :func:`solve_batch`.
    """
    out = np.empty((cases.shape[0], 5))
    work = np.empty(WORK_SIZE)
    for i in range(cases.shape[0]):
        c = cases[i]
        if not (c[8] > 0.0 and c[9] > 0.0 and c[6] * c[6] + c[7] * c[7] < c[8] * c[8]):
            out[i, 0] = -1.0
            out[i, 1] = math.inf
            out[i, 2] = 0.0
            out[i, 3] = 0.0
            out[i, 4] = 0.0
            continue
        r = _solve(c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8], c[9], c[10],
                   work)
        out[i, 0] = r[0]
        out[i, 1] = r[1]
        out[i, 2] = r[2]
        out[i, 3] = r[3]
        out[i, 4] = r[4]
    return out


def _check_inputs(start: Sequence[float], goal: Sequence[float], wind: Sequence[float],
                  model: VehicleModel
                  ) -> tuple[tuple[float, float, float], tuple[float, float, float],
                             tuple[float, float]]:
    """Validate and convert the inputs; raise InputError naming what is wrong."""
    vals = []
    for name, seq, n in (("start", start, 3), ("goal", goal, 3), ("wind", wind, 2)):
        try:
            t = tuple(float(s) for s in seq)
        except (TypeError, ValueError):
            raise InputError(f"{name} must be {n} numbers, got {seq!r}") from None
        if len(t) != n:
            raise InputError(f"{name} must have {n} components, got {len(t)}")
        if not all(math.isfinite(s) for s in t):
            raise InputError(f"{name} must be finite, got {t}")
        vals.append(t)
    s, g, w = vals
    check_planner_case(s, g, w)
    wn = math.hypot(*w)
    if wn >= model.airspeed:
        raise InputError(
            f"wind speed {wn:.3g} m/s must be below the airspeed {model.airspeed:.3g} m/s "
            "(Assumption 1): the vehicle could not make headway"
        )
    return (s[0], s[1], s[2]), (g[0], g[1], g[2]), (w[0], w[1])


def _words() -> tuple[tuple[str, tuple[int, int, int], bool], ...]:
    name = {1: "R", -1: "L"}
    out = []
    for s1, mid, s3, _b in CANDIDATES:
        if mid == 0:
            out.append((name[s1] + "S" + name[s3], (s1, 0, s3), False))
        else:
            out.append((name[s1] + name[-s1] + name[s1], (s1, -s1, s1), True))
    return tuple(out)


_WORDS = _words()


def plan_from_solution(
    start: tuple[float, float, float], goal: tuple[float, float, float],
    wind: tuple[float, float], model: VehicleModel, ci: int, t: float,
    p1: float, pm: float, p3: float,
) -> Plan:
    """Build the Plan (inertial frame, eq. 79) from a kernel solution."""
    if ci < 0 or not math.isfinite(t):
        return Plan("fast", start, goal, wind, model, False, math.nan,
                    reason="no candidate intercepted the virtual target")
    word, dirs, ccc = _WORDS[ci]
    om = model.turn_rate
    durs = (p1 / om, pm / om if ccc else pm / model.airspeed, p3 / om)
    segs = tuple(
        Segment(word[k], model.delta_for_turn(dirs[k]), durs[k]) for k in range(3)
    )
    detail = {}
    if ccc:
        mid = "sigma" if pm >= math.pi else "xi"
        detail["variant"] = f"{word[0]}{word[1]}_{mid} {word[2]}"
    else:
        detail["variant"] = word
    return Plan("fast", start, goal, wind, model, True, float(sum(durs)), word, segs,
                detail=detail)


def plan_fast(
    start: Sequence[float], goal: Sequence[float], wind: Sequence[float],
    model: VehicleModel,
) -> Plan:
    """Minimum-time path of the fast algorithm (steps 1-3).

    Parameters
    ----------
    start, goal : (x, y, psi): m north, m east, rad clockwise from north.
    wind : (w_x, w_y), m/s north and east; |w| < V (Assumption 1; 0 allowed).
    model : the vehicle model.

    Returns
    -------
    Plan with method "fast": path type (RSR, LSL, RSL, LSR, RLR, LRL), the control
    schedule (delta_r, duration) from t = 0 and the total time. Identical start and goal
    give a converged zero-time plan with no segments.

    Raises
    ------
    InputError
        Non-finite or malformed input, a coordinate out of its range (positions within
        1e7 m, headings within 1e4 rad: :mod:`sttlog.inputs`), or |w| >= V.
    """
    try:  # fast path for well-formed numeric input; _check_inputs explains anything else
        s = (float(start[0]), float(start[1]), float(start[2]))
        g = (float(goal[0]), float(goal[1]), float(goal[2]))
        w = (float(wind[0]), float(wind[1]))
        ok = (len(start) == 3 and len(goal) == 3 and len(wind) == 2
              and in_planner_range(s, g, w)
              and w[0] * w[0] + w[1] * w[1] < model.airspeed * model.airspeed)
    except (TypeError, ValueError, IndexError):
        ok = False
    if not ok:
        s, g, w = _check_inputs(start, goal, wind, model)
    if math.hypot(g[0] - s[0], g[1] - s[1]) < 1e-9 and abs(
        math.remainder(g[2] - s[2], TWO_PI)
    ) < 1e-12:
        return Plan("fast", s, g, w, model, True, 0.0, "", (), detail={"variant": ""})
    ci, t, p1, pm, p3 = _solve(s[0], s[1], s[2], g[0], g[1], g[2], w[0], w[1],
                               model.airspeed, model.turn_rate, model.kink,
                               np.empty(WORK_SIZE))
    return plan_from_solution(s, g, w, model, ci, t, p1, pm, p3)
