"""Analytic arcs of the rigorous minimum-time path (paper eqs. 27-54, steps 2-7).

Frame: x north, y east, psi from x toward y (clockwise seen from above); m, s, rad.
Costates lambda_x, lambda_y in s/m, lambda_psi in s/rad.

Notation used throughout (all derived from the paper's quantities)
------------------------------------------------------------------
* Lam = sqrt(lambda_x^2 + lambda_y^2) and phi = atan2(-lambda_y, -lambda_x): the paper's
  ``tan^-1(lambda_y/lambda_x) + pi`` with the quadrant fixed by atan2 (branch (-pi, pi]).
  phi is the direction of the air velocity on the singular straight (delta_r = 0).
  Then lambda_x = -Lam cos phi, lambda_y = -Lam sin phi and, with theta = psi + a_beta delta_r,
  H = 1 + lambda.w - V Lam cos(theta - phi) + a_psi lambda_psi delta_r.
* P = a_psi lambda_psi / (V a_beta Lam) (eq. 42), e = psi - phi wrapped to (-pi, pi], and
  q = e + asin P = -a_beta delta_bar (eq. 33 rearranged; asin on [-pi/2, pi/2]).
* a = a_psi / a_beta (1/s): the rate of the unsaturated arc, P(t) = P_k exp(a t) (eq. 41).

The unsaturated arc in stable form (eqs. 38-41)
-----------------------------------------------
With E = exp(a t), s = sqrt(1 - P^2), s_k = sqrt(1 - P_k^2):

    q(t)  = [q_k + P_k (E^2 - 1)/(s + s_k)] / E          (eq. 40 minus eq. 33's asin term)
    psi   = phi + q - asin P                              (eq. 40)
    x     = x_k + (V cos phi + w_x) t + V cos phi G + V sin phi I     (eq. 38)
    y     = y_k + (V sin phi + w_y) t + V sin phi G - V cos phi I     (eq. 39)
    G     = [(s - s_k) + ln((1 + s_k)/(1 + s))] / a,  I = P_k (E - 1)/a

Eq. 38's ``[sqrt(1 - P^2 E^2) - sqrt(1 - P^2)] / P_k`` is written as the difference
quotient -P_k (E^2 - 1)/(s + s_k) (expm1), its log as log1p((s_k - s)/(1 + s)), and
lambda_psi_k / P_k = V Lam / a, so nothing divides by P_k and P_k -> 0 is exact.
On the arc q P + s = c_1 is constant (eq. 50: c_1 = s_k + P_k q_k); this is H = const.

One of q and P grows like exp(|a| t) along the arc (the (psi, lambda_psi) system is a
saddle there). A long unsaturated arc (the rigorous counterpart of the fast path's
straight S) is therefore exponentially ill-conditioned in forward time; see
``unsat_link`` and docs/rigorous.md for the two-sided form the solver uses.

Saturated arcs (eqs. 43-46) with delta_r = sigma delta_max, sigma = +1 (upper) or -1
(lower); omega = a_psi sigma delta_max, u = theta - phi:

    lambda_psi(t) = lambda_psi_k + V Lam / omega [cos(u_k + omega t) - cos u_k]   (eq. 45)

Switching (eqs. 47-54). Leaving a saturated arc for the unsaturated one happens where
dH/d delta_r (eq. 31) at the bound vanishes with d2H/d delta_r^2 > 0 (cos u > 0), i.e.
eq. 52 as a sinusoid in t (solved with atan2 for the phase). Not in the paper: where
|psi - phi| > pi/2 - |a_beta| delta_max, H is not convex in delta_r and its minimum can
jump: to the opposite bound where H(+delta_max) = H(-delta_max) (a sinusoid again), from
a bound to the interior minimum (``_interior_jump``) and back (``_bound_jump``), the last
two found by sampling and bisection. Table 1 case 1 switches this way. Leaving the
unsaturated arc: q(t) = -a_beta sigma delta_max, the quadratic of
eq. 49 in P written through c_1 - 1 = P_k (q_k - P_k / (1 + s_k)) so that the small root
is computed from the product of the roots (no cancellation), and t = ln(P/P_k)/a
(eq. 51). All switching times are searched in a signed direction (dir = +1 forward,
-1 backward in time) with the validity rule 0 < dir t <= |t_lim| (t_k < t <= t_e).

Everything is scalar code compiled with numba (cache=True); set STTLOG_NO_JIT=1 to run
it as plain Python (:mod:`sttlog.jit`). a_beta must be non-zero here (a_beta = 0 is the singular,
bang-bang problem, handled by rigorous_singular.py).
"""

from __future__ import annotations

import math

import numpy as np

from sttlog.angles import wrap_pi_scalar
from sttlog.jit import njit

_jit = njit(cache=True)


UNSAT = 0
UPPER = 1
LOWER = -1
_SELECT = 2  # "choose the next arc by minimum H" (after |P| reaches 1)

#: Arc record columns written by ``propagate``.
REC_KIND, REC_T0, REC_DT, REC_X, REC_Y, REC_PSI, REC_LPSI = range(7)
REC_COLS = 7

_EPS_T = 1e-10  # s: a switching root closer than this to the arc start is the start itself
_EXP_MAX = 700.0  # largest exp argument used (exp(709) overflows)


@_jit
def wrap_pi(a: float) -> float:
    """The principal value of the angle a in (-pi, pi] (sttlog.angles does the wrapping)."""
    return -wrap_pi_scalar(-a)


@_jit
def costate_polar(lx: float, ly: float) -> tuple[float, float]:
    """(Lam, phi): |lambda| (s/m) and phi = atan2(-lambda_y, -lambda_x) (rad)."""
    return math.hypot(lx, ly), math.atan2(-ly, -lx)


@_jit
def hamiltonian(psi: float, lpsi: float, delta: float, lx: float, ly: float, v: float,
                ap: float, ab: float, wx: float, wy: float) -> float:
    """H of eq. 27 (dimensionless)."""
    th = psi + ab * delta
    return (1.0 + lx * (v * math.cos(th) + wx) + ly * (v * math.sin(th) + wy)
            + lpsi * ap * delta)


@_jit
def p_of(lpsi: float, lam: float, v: float, ap: float, ab: float) -> float:
    """P = a_psi lambda_psi / (V a_beta Lam) (eq. 42)."""
    return ap * lpsi / (v * ab * lam)


@_jit
def delta_bar(psi: float, lpsi: float, lx: float, ly: float, v: float, ap: float,
              ab: float) -> tuple[bool, float]:
    """Stationary control of eq. 33: (exists, delta_bar in rad).

    exists is False when |P| > 1 (no solution of eq. 31). The arctangent branch is the one
    putting theta - phi = -asin P within pi of psi - phi (wrap_pi), i.e. the local minimum
    of H nearest to delta_r = 0 (eq. 32: cos(theta - phi) = sqrt(1 - P^2) >= 0).
    """
    lam, phi = costate_polar(lx, ly)
    p = p_of(lpsi, lam, v, ap, ab)
    if abs(p) > 1.0:
        return False, 0.0
    return True, wrap_pi(phi - math.asin(p) - psi) / ab


@_jit
def select_control(psi: float, lpsi: float, lx: float, ly: float, v: float, ap: float,
                   ab: float, dm: float, wx: float, wy: float,
                   allow_unsat: bool) -> tuple[int, float]:
    """The control minimising H over |delta_r| <= delta_max (minimum principle).

    Compares H at the stationary point of eq. 33 (if it exists and is inside the bounds)
    with H at both bounds. Returns (kind, delta_r): kind UNSAT, UPPER or LOWER.
    """
    hu = hamiltonian(psi, lpsi, dm, lx, ly, v, ap, ab, wx, wy)
    hl = hamiltonian(psi, lpsi, -dm, lx, ly, v, ap, ab, wx, wy)
    kind = UPPER
    best = hu
    dbest = dm
    if hl < best:
        kind = LOWER
        best = hl
        dbest = -dm
    if allow_unsat:
        ok, db = delta_bar(psi, lpsi, lx, ly, v, ap, ab)
        if ok and abs(db) < dm:
            hb = hamiltonian(psi, lpsi, db, lx, ly, v, ap, ab, wx, wy)
            if hb <= best:
                kind = UNSAT
                dbest = db
    return kind, dbest


# ----------------------------------------------------------------------------------------
# state along an arc
# ----------------------------------------------------------------------------------------


@_jit
def sat_state(sigma: int, t: float, x: float, y: float, psi: float, lpsi: float,
              lx: float, ly: float, v: float, ap: float, ab: float, dm: float,
              wx: float, wy: float) -> tuple[float, float, float, float]:
    """State after signed time t (s) on a saturated arc delta_r = sigma delta_max.

    Eqs. 43-46 with the differences of sines/cosines written as products
    (sin(a + b) - sin a = 2 cos(a + b/2) sin(b/2)) so that short arcs do not cancel.
    """
    lam, phi = costate_polar(lx, ly)
    om = ap * sigma * dm
    th = psi + ab * sigma * dm
    half = 0.5 * om * t
    sh = math.sin(half)
    mid = th + half
    x1 = x + 2.0 * v / om * math.cos(mid) * sh + wx * t  # eq. 43
    y1 = y + 2.0 * v / om * math.sin(mid) * sh + wy * t  # eq. 44
    l1 = lpsi - 2.0 * v * lam / om * math.sin(mid - phi) * sh  # eq. 45
    return x1, y1, psi + om * t, l1  # eq. 46


@_jit
def _unsat_pq(t: float, pk: float, qk: float, a: float) -> tuple[float, float, float]:
    """(P, q, s) after signed time t on the unsaturated arc, forward form."""
    at = min(max(a * t, -_EXP_MAX), _EXP_MAX)
    e = math.exp(at)
    p = pk * e
    s = math.sqrt(max(0.0, 1.0 - p * p))
    sk = math.sqrt(max(0.0, 1.0 - pk * pk))
    q = (qk + pk * math.expm1(2.0 * at) / (s + sk)) * math.exp(-at)
    return p, q, s


@_jit
def unsat_displacement(t: float, pk: float, p: float, a: float, phi: float, v: float,
                       wx: float, wy: float) -> tuple[float, float]:
    """(dx, dy) over signed time t on the unsaturated arc from P_k to P (eqs. 38-39).

    Depends on the arc only through P at both ends, both of which are well conditioned.
    """
    sk = math.sqrt(max(0.0, 1.0 - pk * pk))
    s = math.sqrt(max(0.0, 1.0 - p * p))
    ds = (pk - p) * (pk + p) / (s + sk)  # s - s_k as a difference quotient (eq. 38)
    g = (ds + math.log1p((sk - s) / (1.0 + s))) / a  # int (s - 1) dt
    i = (p - pk) / a  # int P dt
    c = math.cos(phi)
    sn = math.sin(phi)
    return (v * c + wx) * t + v * c * g + v * sn * i, (v * sn + wy) * t + v * sn * g - v * c * i


@_jit
def unsat_state(t: float, x: float, y: float, psi: float, lpsi: float, lx: float,
                ly: float, v: float, ap: float, ab: float,
                wx: float, wy: float) -> tuple[float, float, float, float]:
    """State after signed time t (s) on the unsaturated arc (eqs. 38-41, stable form)."""
    lam, phi = costate_polar(lx, ly)
    a = ap / ab
    pk = p_of(lpsi, lam, v, ap, ab)
    ek = wrap_pi(psi - phi)
    qk = ek + math.asin(max(-1.0, min(1.0, pk)))
    p, q, _s = _unsat_pq(t, pk, qk, a)
    dx, dy = unsat_displacement(t, pk, p, a, phi, v, wx, wy)
    at = min(max(a * t, -_EXP_MAX), _EXP_MAX)
    psi1 = psi - ek + q - math.asin(max(-1.0, min(1.0, p)))  # phi on psi's branch
    return x + dx, y + dy, psi1, lpsi * math.exp(at)  # eq. 41


@_jit
def arc_state(kind: int, t: float, x: float, y: float, psi: float, lpsi: float,
              lx: float, ly: float, v: float, ap: float, ab: float, dm: float,
              wx: float, wy: float) -> tuple[float, float, float, float]:
    """State after signed time t on an arc of the given kind (UNSAT, UPPER, LOWER)."""
    if kind == UNSAT:
        return unsat_state(t, x, y, psi, lpsi, lx, ly, v, ap, ab, wx, wy)
    return sat_state(kind, t, x, y, psi, lpsi, lx, ly, v, ap, ab, dm, wx, wy)


@_jit
def arc_delta(kind: int, t: float, psi: float, lpsi: float, lx: float, ly: float,
              v: float, ap: float, ab: float, dm: float) -> float:
    """delta_r (rad) after signed time t on an arc (continuous on UNSAT: -q/a_beta)."""
    if kind != UNSAT:
        return kind * dm
    lam, phi = costate_polar(lx, ly)
    pk = p_of(lpsi, lam, v, ap, ab)
    qk = wrap_pi(psi - phi) + math.asin(max(-1.0, min(1.0, pk)))
    _p, q, _s = _unsat_pq(t, pk, qk, ap / ab)
    return max(-dm, min(dm, -q / ab))


# ----------------------------------------------------------------------------------------
# switching times
# ----------------------------------------------------------------------------------------


@_jit
def sinusoid_root(a_s: float, b_c: float, c: float, om: float, direction: int,
                  t_after: float) -> float:
    """First root of f(t) = A sin(om t) + B cos(om t) + C that crosses upward in the
    direction of travel (direction * df/dt > 0), strictly beyond |t| > t_after.

    Returns the signed time or inf. (Eqs. 52/54 in atan2 form: f = R sin(om t + alpha),
    alpha = atan2(B, A); the upward family is om t + alpha = asin(-C/R) when
    direction * om > 0, else pi - asin(-C/R); both modulo the period 2 pi/|om|.)
    """
    r = math.hypot(a_s, b_c)
    if r == 0.0 or abs(c) >= r:
        return math.inf
    alpha = math.atan2(b_c, a_s)
    b1 = math.asin(-c / r)
    beta = b1 if direction * om > 0.0 else math.pi - b1
    t0 = (beta - alpha) / om
    per = 2.0 * math.pi / abs(om)
    if direction > 0:
        return t_after + ((t0 - t_after) % per)
    return -t_after - ((-t_after - t0) % per)


@_jit
def sat_switch(sigma: int, psi: float, lpsi: float, lx: float, ly: float, v: float,
               ap: float, ab: float, dm: float, direction: int,
               t_lim: float) -> tuple[float, int]:
    """First switching time (signed, s) off the saturated arc sigma and the next arc kind.

    Returns (inf, sigma) when the arc does not end within |t| <= |t_lim|.
    """
    lam, phi = costate_polar(lx, ly)
    vl = v * lam
    om = ap * sigma * dm
    kap = ab * sigma * dm
    uk = psi + kap - phi
    cu = math.cos(uk)
    su = math.sin(uk)
    best = math.inf
    nxt = sigma
    lim = abs(t_lim)
    # (1) to the unsaturated arc: sigma dH/d delta(sigma dm) crosses 0 upward (eqs. 52-54)
    k = sigma / dm
    a1 = sigma * (vl * ab * cu - vl * k * su)
    b1 = sigma * (vl * ab * su + vl * k * cu)
    c1 = sigma * (ap * lpsi - vl * k * cu)
    t_after = _EPS_T
    for _ in range(64):
        t = sinusoid_root(a1, b1, c1, om, direction, t_after)
        if not abs(t) <= lim:
            break
        if math.cos(uk + om * t) > 0.0:  # eq. 32: a minimum of H, not a maximum
            best = t
            nxt = UNSAT
            break
        t_after = abs(t) + _EPS_T
    # (2) jump to the opposite bound: H(-sigma dm) - H(sigma dm) = -2 f crosses 0
    ek = psi - phi
    ck = math.cos(kap)
    a2 = -vl * ck * math.sin(ek)
    b2 = vl * ck * math.cos(ek)
    c2 = sigma * ap * dm * lpsi - vl * cu
    t = sinusoid_root(a2, b2, c2, om, direction, _EPS_T)
    if abs(t) <= lim and abs(t) < abs(best):
        best = t
        nxt = -sigma
    # (3) jump to an interior minimum of H that becomes lower than H at the bound
    t = _interior_jump(sigma, psi, lpsi, lx, ly, v, ap, ab, dm, direction,
                       min(abs(best), lim))
    if abs(t) < abs(best):
        best = t
        nxt = UNSAT
    return best, nxt


@_jit
def _interior_gap(sigma: int, t: float, psi: float, lpsi: float, lx: float, ly: float,
                  v: float, ap: float, ab: float, dm: float) -> float:
    """H(sigma dm) - H(delta_bar) at signed time t on the saturated arc sigma (eq. 27 with
    the wind terms cancelled); -1 where no interior stationary minimum exists."""
    lam, phi = costate_polar(lx, ly)
    om = ap * sigma * dm
    p1 = psi + om * t
    half = 0.5 * om * t
    l1 = lpsi - 2.0 * v * lam / om * math.sin(psi + ab * sigma * dm + half - phi) * math.sin(half)
    ok, db = delta_bar(p1, l1, lx, ly, v, ap, ab)
    if not ok or not abs(db) < dm:
        return -1.0
    hs = -v * lam * math.cos(p1 + ab * sigma * dm - phi) + l1 * ap * sigma * dm
    hb = -v * lam * math.cos(p1 + ab * db - phi) + l1 * ap * db
    return hs - hb


@_jit
def _interior_jump(sigma: int, psi: float, lpsi: float, lx: float, ly: float, v: float,
                   ap: float, ab: float, dm: float, direction: int, lim: float) -> float:
    """First signed time within |t| < lim where the interior stationary minimum of H
    (eq. 33) becomes lower than H at the bound sigma dm, or inf.

    Not in the paper (its step 3 takes delta_bar whenever |P| <= 1): with
    |psi - phi| > pi/2 - |a_beta| delta_max, H is not convex in delta_r and the minimum can
    jump from the bound to the interior. No closed form: sampled at 1/64 of a turn and
    refined by bisection on the sign change of _interior_gap.
    """
    if not lim > _EPS_T or not math.isfinite(lim):
        return math.inf
    step = 2.0 * math.pi / (64.0 * abs(ap) * dm)
    n = min(int(lim / step) + 1, 100000)
    h = lim / n
    ta = _EPS_T
    ga = _interior_gap(sigma, direction * ta, psi, lpsi, lx, ly, v, ap, ab, dm)
    for i in range(1, n + 1):
        tb = i * h
        gb = _interior_gap(sigma, direction * tb, psi, lpsi, lx, ly, v, ap, ab, dm)
        if ga <= 0.0 and gb > 1e-13:
            lo, hi = ta, tb
            for _ in range(80):
                mid = 0.5 * (lo + hi)
                if _interior_gap(sigma, direction * mid, psi, lpsi, lx, ly, v, ap, ab,
                                 dm) > 0.0:
                    hi = mid
                else:
                    lo = mid
                if hi - lo <= 1e-13 * (1.0 + hi):
                    break
            return direction * hi
        ta, ga = tb, gb
    return math.inf


@_jit
def unsat_switch(psi: float, lpsi: float, lx: float, ly: float, v: float, ap: float,
                 ab: float, dm: float, direction: int, t_lim: float) -> tuple[float, int]:
    """First time (signed, s) the unsaturated arc reaches a bound, and the next arc kind.

    Eqs. 49-51 through c_1 (eq. 50). Also ends the arc where |P| reaches 1 (the stationary
    point of eq. 33 disappears; the next arc is then chosen by minimum H).
    """
    lam, phi = costate_polar(lx, ly)
    a = ap / ab
    pk = p_of(lpsi, lam, v, ap, ab)
    pk = max(-1.0, min(1.0, pk))
    sk = math.sqrt(1.0 - pk * pk)
    qk = wrap_pi(psi - phi) + math.asin(pk)
    m = qk - pk / (1.0 + sk)  # (c_1 - 1)/P_k
    c1m1 = pk * m
    c1 = 1.0 + c1m1
    lim = abs(t_lim)
    best = math.inf
    nxt = UNSAT
    for sigma in (1, -1):
        qs = -ab * sigma * dm
        d = 1.0 + qs * qs
        disc = qs * qs - c1m1 * (2.0 + c1m1)  # 1 + q*^2 - c_1^2
        if disc < 0.0:
            continue
        sq = math.sqrt(disc)
        b = c1 * qs
        pbig = (b + math.copysign(sq, b)) / d
        for j in range(2):
            if j == 0:  # the root of larger magnitude: r = P / P_k
                if pk == 0.0:
                    continue
                r = pbig / pk
            else:  # the other root from the product of roots, divided by P_k
                if pbig == 0.0:
                    continue
                r = m * (2.0 + c1m1) / (d * pbig)
            if not r > 0.0:
                continue
            t = math.log(r) / a
            if not (direction * t > _EPS_T and abs(t) <= lim and abs(t) < abs(best)):
                continue
            p = pk * r
            if abs(p) > 1.0 or c1 - qs * p < -1e-12:  # spurious root of the squared eq.
                continue
            s = math.sqrt(max(0.0, 1.0 - p * p))
            if s == 0.0:
                continue
            dq = a * (p / s - qs)  # q' = -a q + a P / s (from eqs. 40-41)
            if direction * sigma * (-dq / ab) <= 0.0:  # must leave the bounds outward
                continue
            best = t
            nxt = sigma
    if pk != 0.0:
        t = math.log(1.0 / abs(pk)) / a
        if direction * t > _EPS_T and abs(t) <= lim and abs(t) < abs(best):
            best = t
            nxt = _SELECT
    # a bound becoming lower than the interior minimum (the reverse of _interior_jump)
    t = _bound_jump(psi, lpsi, lx, ly, v, ap, ab, dm, direction, min(abs(best), lim))
    if abs(t) < abs(best):
        best = t
        nxt = _SELECT
    return best, nxt


@_jit
def _bound_gap(t: float, psi: float, lpsi: float, lx: float, ly: float, v: float,
               ap: float, ab: float, dm: float) -> float:
    """H(delta_bar) - min H(+-dm) at signed time t on the unsaturated arc (wind cancels)."""
    lam, phi = costate_polar(lx, ly)
    _x, _y, p1, l1 = unsat_state(t, 0.0, 0.0, psi, lpsi, lx, ly, v, ap, ab, 0.0, 0.0)
    ok, db = delta_bar(p1, l1, lx, ly, v, ap, ab)
    if not ok:
        return 1.0
    db = max(-dm, min(dm, db))
    hb = -v * lam * math.cos(p1 + ab * db - phi) + l1 * ap * db
    hu = -v * lam * math.cos(p1 + ab * dm - phi) + l1 * ap * dm
    hl = -v * lam * math.cos(p1 - ab * dm - phi) - l1 * ap * dm
    return hb - min(hu, hl)


@_jit
def _bound_jump(psi: float, lpsi: float, lx: float, ly: float, v: float, ap: float,
                ab: float, dm: float, direction: int, lim: float) -> float:
    """First signed time within |t| < lim where a bound gives a lower H than the interior
    minimum followed by the unsaturated arc (a jump off the arc; not in the paper), or inf.
    Sampled at 1/64 of a turn and refined by bisection, as ``_interior_jump``."""
    if not lim > _EPS_T or not math.isfinite(lim):
        return math.inf
    step = 2.0 * math.pi / (64.0 * abs(ap) * dm)
    n = min(int(lim / step) + 1, 100000)
    h = lim / n
    ta = _EPS_T
    ga = _bound_gap(direction * ta, psi, lpsi, lx, ly, v, ap, ab, dm)
    for i in range(1, n + 1):
        tb = i * h
        gb = _bound_gap(direction * tb, psi, lpsi, lx, ly, v, ap, ab, dm)
        if ga <= 0.0 and gb > 1e-13:
            lo, hi = ta, tb
            for _ in range(80):
                mid = 0.5 * (lo + hi)
                if _bound_gap(direction * mid, psi, lpsi, lx, ly, v, ap, ab, dm) > 0.0:
                    hi = mid
                else:
                    lo = mid
                if hi - lo <= 1e-13 * (1.0 + hi):
                    break
            return direction * hi
        ta, ga = tb, gb
    return math.inf


# ----------------------------------------------------------------------------------------
# propagation loop (steps 2-7)
# ----------------------------------------------------------------------------------------


@_jit
def propagate(x: float, y: float, psi: float, lpsi: float, t_total: float, stop_unsat: bool,
              lx: float, ly: float, v: float, ap: float, ab: float, dm: float, wx: float,
              wy: float, rec: np.ndarray) -> tuple[int, int, float, float, float, float, float]:
    """Steps 2-7: follow the optimal arcs from a state for signed time t_total (s).

    Parameters
    ----------
    x, y, psi, lpsi : state and lambda_psi at the start (m, rad, s/rad).
    t_total : signed duration; negative integrates backward in time (from the goal).
    stop_unsat : stop as soon as an unsaturated arc would begin.
    rec : (max_arcs, REC_COLS) array receiving the arcs (kind, t0, dt, x, y, psi, lpsi).

    Returns
    -------
    (status, n_arcs, x, y, psi, lpsi, t): status 0 = t_total reached, 1 = stopped at the
    start of an unsaturated arc, -1 = too many arcs; t is the signed time reached.
    """
    direction = 1 if t_total >= 0.0 else -1
    kind, _d = select_control(psi, lpsi, lx, ly, v, ap, ab, dm, wx, wy, True)
    t = 0.0
    n = 0
    nmax = rec.shape[0]
    while True:
        if stop_unsat and kind == UNSAT:
            return 1, n, x, y, psi, lpsi, t
        rem = t_total - t
        if kind == UNSAT:
            tsw, nk = unsat_switch(psi, lpsi, lx, ly, v, ap, ab, dm, direction, rem)
        else:
            tsw, nk = sat_switch(kind, psi, lpsi, lx, ly, v, ap, ab, dm, direction, rem)
        last = not abs(tsw) < abs(rem)
        dt = rem if last else tsw
        if n >= nmax:
            return -1, n, x, y, psi, lpsi, t
        rec[n, REC_KIND] = kind
        rec[n, REC_T0] = t
        rec[n, REC_DT] = dt
        rec[n, REC_X] = x
        rec[n, REC_Y] = y
        rec[n, REC_PSI] = psi
        rec[n, REC_LPSI] = lpsi
        n += 1
        x, y, psi, lpsi = arc_state(kind, dt, x, y, psi, lpsi, lx, ly, v, ap, ab, dm, wx, wy)
        t += dt
        if last:
            return 0, n, x, y, psi, lpsi, t
        if nk == _SELECT:
            kind, _d = select_control(psi, lpsi, lx, ly, v, ap, ab, dm, wx, wy, False)
        else:
            kind = nk


@_jit
def unsat_link(t: float, psi_in: float, lpsi_in: float, psi_out: float, lpsi_out: float,
               lx: float, ly: float, v: float, ap: float, ab: float, wx: float,
               wy: float) -> tuple[float, float, float, float]:
    """Residuals linking the two ends of one unsaturated arc of duration t >= 0 (s).

    The ends come from integrating forward from the start and backward from the goal.
    Each relation is written in the direction in which it is well conditioned: with
    E = exp(a t) <= 1 (a < 0), P decays forward and q decays backward, so

        r_P = P_out - P_in E                                   (eq. 41)
        r_q = q_in - q_out E - P_in (1 - E^2)/(s_out + s_in)   (eq. 40, solved for q_in)

    and with a > 0 the roles swap (P_in - P_out/E, q_out - q_in/E - ...). Both residuals
    are O(1)-sensitive to the unknowns however long the arc; the forward map (q_out from
    q_in) would amplify errors by exp(|a| t). Returns (dx, dy, r_q, r_P): the arc's
    displacement (m, eqs. 38-39, matched by the caller) and the two residuals.
    """
    lam, phi = costate_polar(lx, ly)
    a = ap / ab
    p_in = max(-1.0, min(1.0, p_of(lpsi_in, lam, v, ap, ab)))
    p_out = max(-1.0, min(1.0, p_of(lpsi_out, lam, v, ap, ab)))
    s_in = math.sqrt(1.0 - p_in * p_in)
    s_out = math.sqrt(1.0 - p_out * p_out)
    q_in = wrap_pi(psi_in - phi) + math.asin(p_in)
    q_out = wrap_pi(psi_out - phi) + math.asin(p_out)
    e = math.exp(-abs(a) * t)
    if a < 0.0:
        r_p = p_out - p_in * e
        r_q = q_in - q_out * e - p_in * (1.0 - e * e) / (s_out + s_in)
    else:
        r_p = p_in - p_out * e
        r_q = q_out - q_in * e - p_out * (1.0 - e * e) / (s_out + s_in)
    dx, dy = unsat_displacement(t, p_in, p_out, a, phi, v, wx, wy)
    return dx, dy, r_q, r_p


# ----------------------------------------------------------------------------------------
# boundary residuals (eqs. 34-37)
# ----------------------------------------------------------------------------------------
#: prob vector layout used by the residuals (all SI):
#: x0, y0, psi0, xf, yf, psif, wx, wy, V, a_psi, a_beta, delta_max, length scale (m),
#: time cap (s) of the saturated parts searched by the two-sided residual.
PROB_LEN = 14


@_jit
def residual_single(z: np.ndarray, prob: np.ndarray, rec: np.ndarray,
                    out: np.ndarray) -> int:
    """The paper's single shooting (steps 2-7): z = (lambda_x, lambda_y, lambda_psi0, t_e).

    out = ((x_e - x_f)/L, (y_e - y_f)/L, sin((psi_e - psi_f)/2), H_e) (eqs. 34-37), L the
    length scale. Returns the number of arcs, or -1 if the path cannot be evaluated.
    """
    lx, ly, lp0, te = z[0], z[1], z[2], z[3]
    if not te > 0.0 or not math.hypot(lx, ly) > 0.0:
        return -1
    v, ap, ab, dm, wx, wy = prob[8], prob[9], prob[10], prob[11], prob[6], prob[7]
    st, n, xe, ye, pe, le, _t = propagate(prob[0], prob[1], prob[2], lp0, te, False,
                                          lx, ly, v, ap, ab, dm, wx, wy, rec)
    if st < 0:
        return -1
    _k, de = select_control(pe, le, lx, ly, v, ap, ab, dm, wx, wy, True)
    out[0] = (xe - prob[3]) / prob[12]
    out[1] = (ye - prob[4]) / prob[12]
    out[2] = math.sin(0.5 * (pe - prob[5]))
    out[3] = hamiltonian(pe, le, de, lx, ly, v, ap, ab, wx, wy)  # eq. 37
    return n


@_jit
def residual_turnpike(z: np.ndarray, prob: np.ndarray, rec_f: np.ndarray,
                      rec_b: np.ndarray, out: np.ndarray, ends: np.ndarray) -> int:
    """Two-sided shooting across one unsaturated arc (departs from the paper's step 8).

    z = (lambda_x, lambda_y, lambda_psi0, lambda_psi_e, tau). The saturated arcs are
    followed forward from the start and backward from the goal (steps 2-6 in both time
    directions) until an unsaturated arc begins; that arc, of duration tau, is linked by
    ``unsat_link``. out = (r_x/L, r_y/L, r_q, r_P, H_0): positions, the two stable forms
    of eqs. 40-41, and H = 0 (eq. 37; H is constant along the arcs so it is imposed at
    t = 0). eqs. 34-36 hold by construction (the backward pass starts at the goal).
    ends receives (n_f, n_b, t_1, t_2, x1, y1, psi1, lpsi1, x2, y2, psi2, lpsi2), t_2 <= 0.
    Returns 1, or -1 if either pass finds no unsaturated arc.
    """
    lx, ly, lp0, lpe, tau = z[0], z[1], z[2], z[3], z[4]
    if not tau >= 0.0 or not math.hypot(lx, ly) > 0.0:
        return -1
    v, ap, ab, dm, wx, wy = prob[8], prob[9], prob[10], prob[11], prob[6], prob[7]
    cap = prob[13]
    st, nf, x1, y1, p1, l1, t1 = propagate(prob[0], prob[1], prob[2], lp0, cap, True,
                                           lx, ly, v, ap, ab, dm, wx, wy, rec_f)
    if st != 1:
        return -1
    st, nb, x2, y2, p2, l2, t2 = propagate(prob[3], prob[4], prob[5], lpe, -cap, True,
                                           lx, ly, v, ap, ab, dm, wx, wy, rec_b)
    if st != 1:
        return -1
    lam, _phi = costate_polar(lx, ly)
    if abs(p_of(l1, lam, v, ap, ab)) > 1.0 or abs(p_of(l2, lam, v, ap, ab)) > 1.0:
        return -1
    dx, dy, rq, rp = unsat_link(tau, p1, l1, p2, l2, lx, ly, v, ap, ab, wx, wy)
    _k, d0 = select_control(prob[2], lp0, lx, ly, v, ap, ab, dm, wx, wy, True)
    out[0] = (x2 - x1 - dx) / prob[12]
    out[1] = (y2 - y1 - dy) / prob[12]
    out[2] = rq
    out[3] = rp
    out[4] = hamiltonian(prob[2], lp0, d0, lx, ly, v, ap, ab, wx, wy)
    ends[0] = nf
    ends[1] = nb
    ends[2] = t1
    ends[3] = t2
    ends[4] = x1
    ends[5] = y1
    ends[6] = p1
    ends[7] = l1
    ends[8] = x2
    ends[9] = y2
    ends[10] = p2
    ends[11] = l2
    return 1


@_jit
def unsat_sample(tr: float, tau: float, x_in: float, y_in: float, psi_in: float,
                 lp_in: float, psi_out: float, lp_out: float, lx: float, ly: float,
                 v: float, ap: float, ab: float,
                 wx: float, wy: float) -> tuple[float, float, float, float, float]:
    """(x, y, psi, lambda_psi, delta_r) at time tr in [0, tau] on an unsaturated arc known
    at both ends, each quantity taken from the end where it is stable: P(t) from the end
    where exp(a t) shrinks it, q(t) = q_k e^{-a t} + (P - P_k e^{-a t})/(s + s_k)
    (eq. 40 rearranged) from the other end.
    """
    lam, phi = costate_polar(lx, ly)
    a = ap / ab
    p_in = max(-1.0, min(1.0, p_of(lp_in, lam, v, ap, ab)))
    p_out = max(-1.0, min(1.0, p_of(lp_out, lam, v, ap, ab)))
    e_in = wrap_pi(psi_in - phi)
    q_in = e_in + math.asin(p_in)
    q_out = wrap_pi(psi_out - phi) + math.asin(p_out)
    if a < 0.0:
        p = p_in * math.exp(a * tr)
        tk, pk, qk = tr - tau, p_out, q_out
        lp = lp_in * math.exp(a * tr)
    else:
        p = p_out * math.exp(a * (tr - tau))
        tk, pk, qk = tr, p_in, q_in
        lp = lp_out * math.exp(a * (tr - tau))
    s = math.sqrt(max(0.0, 1.0 - p * p))
    sk = math.sqrt(max(0.0, 1.0 - pk * pk))
    em = math.exp(-a * tk)  # <= 1 by the choice of end
    q = qk * em + (p - pk * em) / (s + sk)
    dx, dy = unsat_displacement(tr, p_in, p, a, phi, v, wx, wy)
    psi = psi_in - e_in + q - math.asin(p)
    return x_in + dx, y_in + dy, psi, lp, -q / ab
