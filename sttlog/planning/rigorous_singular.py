"""The a_beta = 0 limit (bank-to-turn kinematics, eqs. 1-4): costates for a fast path.

Frame: x north, y east, psi clockwise from north; m, s, rad.

With a_beta = 0, H (eq. 27) is linear in delta_r: the control is bang-bang,
delta_r = -delta_max sign(a_psi lambda_psi), except on singular arcs where lambda_psi = 0
over an interval, which forces psi = phi (eq. 30) and delta_r = 0: the straight S. The
unsaturated arc of eqs. 38-42 degenerates (a_psi/a_beta -> inf), so the analytic shooting
of arcs.py does not apply. Instead the fast path (then the Dubins path in wind) is checked
to be an extremal:

* CSC: on S, lambda_psi = 0 and H = 0 give |lambda| = 1/(V + w.u_phi), phi = the heading of S.
* CCC: lambda_psi = 0 at both switches (bang-bang) and H = 0 there give two linear
  equations  lambda . (V u(psi_switch) + w) = -1  for (lambda_x, lambda_y).
* lambda_psi0 from H = 0 at the start; lambda_psi(t) in closed form (eq. 45 with
  a_beta = 0; linear in t on S).

The path is accepted when the minimum principle holds on every sample (a_psi lambda_psi
delta_r <= 0 on the arcs, lambda_psi = 0 on S) and H = 0.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from sttlog.planning import arcs
from sttlog.planning.plan import Plan


def singular_costates(fast: Plan) -> tuple[float, float, float] | None:
    """(lambda_x, lambda_y, lambda_psi0) making the a_beta = 0 fast path an extremal with
    H = 0, or None when its switching geometry gives no solution."""
    m, w = fast.model, fast.wind
    v = m.airspeed
    segs = fast.segments
    if len(segs) != 3:
        return None
    psi_a = fast.start[2] + m.a_psi * segs[0].delta_r * segs[0].duration
    psi_b = psi_a + m.a_psi * segs[1].delta_r * segs[1].duration
    if segs[1].kind == "S":
        lam = 1.0 / (v + w[0] * math.cos(psi_a) + w[1] * math.sin(psi_a))
        lx, ly = -lam * math.cos(psi_a), -lam * math.sin(psi_a)
    else:
        mat = np.array([[v * math.cos(psi_a) + w[0], v * math.sin(psi_a) + w[1]],
                        [v * math.cos(psi_b) + w[0], v * math.sin(psi_b) + w[1]]])
        if abs(np.linalg.det(mat)) < 1e-9 * v * v:
            return None
        lx, ly = np.linalg.solve(mat, [-1.0, -1.0])
    first = next((s for s in segs if s.duration > 0.0), segs[0])
    if first.delta_r == 0.0:
        return float(lx), float(ly), 0.0
    psi0 = fast.start[2]
    h1 = 1.0 + lx * (v * math.cos(psi0) + w[0]) + ly * (v * math.sin(psi0) + w[1])
    return float(lx), float(ly), float(-h1 / (m.a_psi * first.delta_r))


def singular_pieces(fast: Plan, lx: float, ly: float, lp0: float,
                    n_per_arc: int = 65) -> tuple[NDArray[np.float64], float] | None:
    """Arc table (as RigorousPlan.pieces) of the fast path with its costates, and the
    largest violation of the optimality conditions (max of |H| and the scaled
    lambda_psi conditions); None if the minimum principle fails."""
    m, w = fast.model, fast.wind
    v, ap, dm = m.airspeed, m.a_psi, m.delta_max
    lam = math.hypot(lx, ly)
    lps = v * lam / (abs(ap) * dm)  # lambda_psi scale: V Lam / turn rate
    x, y, psi = fast.start
    lp = lp0
    t0 = 0.0
    rows = []
    worst = 0.0
    for seg in fast.segments:
        d, dur = seg.delta_r, seg.duration
        kind = arcs.UNSAT if d == 0.0 else (arcs.UPPER if d > 0.0 else arcs.LOWER)
        for tr in np.linspace(0.0, dur, n_per_arc):
            if kind == arcs.UNSAT:
                ps = psi
                lpt = lp + tr * v * (lx * math.sin(psi) - ly * math.cos(psi))  # eq. 30
                viol = abs(lpt) / lps  # singular arc: lambda_psi = 0
            else:
                _x, _y, ps, lpt = arcs.sat_state(kind, tr, x, y, psi, lp, lx, ly, v, ap, 0.0,
                                                 dm, w[0], w[1])
                viol = max(0.0, ap * lpt * d) / (lps * abs(ap) * dm)  # H(d) <= H(-d)
            h = arcs.hamiltonian(ps, lpt, d, lx, ly, v, ap, 0.0, w[0], w[1])
            worst = max(worst, viol, abs(h))
        if kind == arcs.UNSAT:
            x1 = x + (v * math.cos(psi) + w[0]) * dur
            y1 = y + (v * math.sin(psi) + w[1]) * dur
            psi1, lp1 = psi, lp + dur * v * (lx * math.sin(psi) - ly * math.cos(psi))
        else:
            x1, y1, psi1, lp1 = arcs.sat_state(kind, dur, x, y, psi, lp, lx, ly, v, ap, 0.0,
                                               dm, w[0], w[1])
        rows.append([kind, t0, dur, x, y, psi, lp, psi1, lp1])
        x, y, psi, lp, t0 = x1, y1, psi1, lp1, t0 + dur
    if worst > 1e-7:
        return None
    return np.array(rows, dtype=float), worst
