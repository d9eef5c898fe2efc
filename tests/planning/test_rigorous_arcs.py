"""The analytic arcs of the rigorous planner (eqs. 38-54) against numerical integration."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from sttlog.planning import arcs

V, DM = 10.0, math.pi / 18
WIND = (-2.0, 3.0)
# (a_psi, a_beta): the paper's, both mirrored signs, a > 0 and a stiff one
SIGNS = [(1.0, -1.0), (-1.0, -1.0), (1.0, 0.5), (-2.0, 0.3), (0.5, -0.1)]


def _rhs(ap, ab, lx, ly):
    def f(_t, s):
        _x, _y, psi, lp = s
        _k, d = arcs.select_control(psi, lp, lx, ly, V, ap, ab, DM, *WIND, True)
        th = psi + ab * d
        # eqs. 24, 25, 17, 30
        return [V * math.cos(th) + WIND[0], V * math.sin(th) + WIND[1], ap * d,
                lx * V * math.sin(th) - ly * V * math.cos(th)]

    return f


def _random_costates(rng, ap, ab):
    lam = rng.uniform(0.05, 0.2)
    phi = rng.uniform(-3.0, 3.0)
    lx, ly = -lam * math.cos(phi), -lam * math.sin(phi)
    psi = phi + rng.uniform(-0.6, 0.6)
    lp = rng.uniform(-0.5, 0.5) * V * abs(ab) * lam / abs(ap)  # |P| <= 0.5
    return lx, ly, psi, lp


@pytest.mark.parametrize("ap, ab", SIGNS)
def test_propagation_matches_numerical_integration(ap, ab):
    rng = np.random.default_rng(7)
    rec = np.zeros((40, arcs.REC_COLS))
    kinds = set()
    for trial in range(12):
        lx, ly, psi, lp = _random_costates(rng, ap, ab)
        t_end = rng.uniform(1.0, 6.0) * (1 if trial % 2 == 0 else -1)  # forward and backward
        st, n, x, y, ps, lpe, t = arcs.propagate(0.0, 0.0, psi, lp, t_end, False, lx, ly, V,
                                                 ap, ab, DM, *WIND, rec)
        assert st == 0 and t == pytest.approx(t_end)
        kinds.update(int(k) for k in rec[:n, 0])
        sol = solve_ivp(_rhs(ap, ab, lx, ly), (0.0, t_end), [0.0, 0.0, psi, lp],
                        method="DOP853", rtol=1e-11, atol=1e-11, max_step=0.01)
        assert np.allclose(sol.y[:, -1], [x, y, ps, lpe], rtol=0, atol=1e-6)
    assert kinds == {arcs.UNSAT, arcs.UPPER, arcs.LOWER}  # every arc type was exercised


@pytest.mark.parametrize("ap, ab", SIGNS)
def test_hamiltonian_is_constant_along_the_arcs(ap, ab):
    rng = np.random.default_rng(3)
    rec = np.zeros((40, arcs.REC_COLS))
    for _ in range(10):
        lx, ly, psi, lp = _random_costates(rng, ap, ab)
        _k, d0 = arcs.select_control(psi, lp, lx, ly, V, ap, ab, DM, *WIND, True)
        h0 = arcs.hamiltonian(psi, lp, d0, lx, ly, V, ap, ab, *WIND)
        _st, n, *_ = arcs.propagate(0.0, 0.0, psi, lp, 8.0, False, lx, ly, V, ap, ab, DM,
                                   *WIND, rec)
        for i in range(n):
            kind, _t0, dt, x, y, p, l0 = rec[i]
            for tr in np.linspace(0.0, dt, 5):
                _x, _y, p1, l1 = arcs.arc_state(int(kind), tr, x, y, p, l0, lx, ly, V, ap, ab,
                                                DM, *WIND)
                d = arcs.arc_delta(int(kind), tr, p, l0, lx, ly, V, ap, ab, DM)
                assert arcs.hamiltonian(p1, l1, d, lx, ly, V, ap, ab, *WIND) == pytest.approx(
                    h0, abs=1e-9)


@pytest.mark.parametrize("ap, ab", SIGNS)
def test_switching_times_land_on_the_switching_conditions(ap, ab):
    rng = np.random.default_rng(11)
    hits = 0
    for _ in range(100):
        lx, ly, psi, lp = _random_costates(rng, ap, ab)
        kind, _d = arcs.select_control(psi, lp, lx, ly, V, ap, ab, DM, *WIND, True)
        if kind == arcs.UNSAT:
            t, nxt = arcs.unsat_switch(psi, lp, lx, ly, V, ap, ab, DM, 1, 30.0)
            if nxt not in (arcs.UPPER, arcs.LOWER):
                continue
            _x, _y, p1, l1 = arcs.unsat_state(t, 0.0, 0.0, psi, lp, lx, ly, V, ap, ab, *WIND)
            ok, db = arcs.delta_bar(p1, l1, lx, ly, V, ap, ab)
            assert ok and db == pytest.approx(nxt * DM, abs=1e-9)  # eqs. 47-48
        else:
            t, nxt = arcs.sat_switch(kind, psi, lp, lx, ly, V, ap, ab, DM, 1, 40.0)
            if nxt != arcs.UNSAT:
                continue
            _x, _y, p1, l1 = arcs.sat_state(kind, t, 0.0, 0.0, psi, lp, lx, ly, V, ap, ab, DM,
                                            *WIND)
            lam, phi = arcs.costate_polar(lx, ly)
            dhdd = V * lam * ab * math.sin(p1 + ab * kind * DM - phi) + ap * l1  # eq. 31
            assert dhdd == pytest.approx(0.0, abs=1e-10)
        assert t > 0.0
        hits += 1
    assert hits >= 15


def test_unsaturated_arc_is_exact_as_p_tends_to_zero():
    """eqs. 38-40 divide by P_k; the stable form must be continuous at P_k = 0."""
    lx, ly = -0.1, 0.02
    _lam, phi = arcs.costate_polar(lx, ly)
    psi = phi + 0.05
    a0 = arcs.unsat_state(3.0, 1.0, 2.0, psi, 0.0, lx, ly, V, 1.0, -1.0, *WIND)
    a1 = arcs.unsat_state(3.0, 1.0, 2.0, psi, 1e-300, lx, ly, V, 1.0, -1.0, *WIND)
    a2 = arcs.unsat_state(3.0, 1.0, 2.0, psi, 1e-9, lx, ly, V, 1.0, -1.0, *WIND)
    assert all(math.isfinite(v) for v in a0)
    assert np.allclose(a0, a1, atol=1e-12)
    assert np.allclose(a0, a2, atol=1e-6)
    # with lambda_psi = 0 the arc is the straight along phi with q decaying as exp(-a t)
    q = psi - phi
    assert a0[2] - phi == pytest.approx(q * math.exp(3.0), rel=1e-12)  # a = -1


@pytest.mark.parametrize("ap, ab", [(1.0, -1.0), (1.0, 1.0)])
def test_two_sided_link_of_a_long_unsaturated_arc(ap, ab):
    """unsat_link and unsat_sample hold on a forward-propagated arc; their conditioning
    does not depend on the arc length (checked on an arc 60 time constants long)."""
    lx, ly = -0.08, 0.03
    lam, phi = arcs.costate_polar(lx, ly)
    a = ap / ab
    tau = 60.0
    # the arc on the saddle's stable manifold: q = P/(1 + s) (a < 0) / unstable one (a > 0)
    p_in = 0.3 if a < 0 else 0.3 * math.exp(-a * tau)
    q_in = p_in / (1.0 + math.sqrt(1.0 - p_in * p_in)) if a < 0 else 0.1
    psi_in = phi + q_in - math.asin(p_in)
    lp_in = p_in * V * ab * lam / ap
    out = arcs.unsat_state(tau, 0.0, 0.0, psi_in, lp_in, lx, ly, V, ap, ab, *WIND)
    dx, dy, rq, rp = arcs.unsat_link(tau, psi_in, lp_in, out[2], out[3], lx, ly, V, ap, ab,
                                     *WIND)
    assert abs(rq) < 1e-12 and abs(rp) < 1e-12
    assert (dx, dy) == pytest.approx(out[:2], abs=1e-9)
    mid = arcs.unsat_sample(25.0, tau, 0.0, 0.0, psi_in, lp_in, out[2], out[3], lx, ly, V,
                            ap, ab, *WIND)
    fwd = arcs.unsat_state(25.0, 0.0, 0.0, psi_in, lp_in, lx, ly, V, ap, ab, *WIND)
    assert np.allclose(mid[:3], fwd[:3], atol=1e-6)
