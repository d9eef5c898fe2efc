"""The rigorous planner: Table 1, an independent solve_ivp check, random cases, the plan
object and its failure modes."""

import itertools
import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from sttlog.model import VehicleModel
from sttlog.planning.fast import plan_fast
from sttlog.planning.random_cases import PAPER_MODEL, eq83_cases
from sttlog.planning.rigorous import RigorousPlan, plan_rigorous

M = PAPER_MODEL
S0 = (0.0, 0.0, 0.0)
# Table 1, rigorous column (the paper's values, 2 decimals)
TABLE1 = [
    ((100.0, 0.0, 0.0), (0.0, -5.0), 39.78),
    ((100.0, 0.0, 0.0), (0.0, -3.0), 10.63),
    ((100.0, 100.0, math.pi / 2), (-2.0, 0.0), 17.73),
    ((100.0, -100.0, -math.pi / 4), (-2.0, -4.0), 13.67),
]


def _min_h_control(psi, lp, lx, ly, m, wind):
    """delta_r minimising H (eq. 27) over the bounds: eq. 33's stationary point clipped to
    the bounds compared with both bounds by H value. Returns (delta_r, H)."""
    v, ap, ab, dm = m.airspeed, m.a_psi, m.a_beta, m.delta_max

    def h(d):
        th = psi + ab * d
        return 1 + lx * (v * math.cos(th) + wind[0]) + ly * (v * math.sin(th) + wind[1]) + (
            lp * ap * d)

    cands = [dm, -dm]
    lam, phi = math.hypot(lx, ly), math.atan2(-ly, -lx)
    p = ap * lp / (v * ab * lam)
    if abs(p) <= 1.0:
        cands.append(min(dm, max(-dm, math.remainder(phi - math.asin(p) - psi,
                                                     2 * math.pi) / ab)))
    hs = [h(d) for d in cands]
    i = int(np.argmin(hs))
    return cands[i], hs[i]


def _independent_check(plan, goal):
    """Integrate eqs. 17, 24, 25 and 30 from the returned costates; return the position
    and heading misses at t_e and max |H| along the path."""
    m, w = plan.model, plan.wind
    lx, ly = plan.lambda_x, plan.lambda_y

    def rhs(_t, s):
        d, _h = _min_h_control(s[2], s[3], lx, ly, m, w)
        th = s[2] + m.a_beta * d
        return [m.airspeed * math.cos(th) + w[0], m.airspeed * math.sin(th) + w[1],
                m.a_psi * d, lx * m.airspeed * math.sin(th) - ly * m.airspeed * math.cos(th)]

    sol = solve_ivp(rhs, (0.0, plan.time_s), [*plan.start[:3], plan.lambda_psi0],
                    method="DOP853", rtol=1e-12, atol=1e-12, max_step=0.02, dense_output=True)
    xe, ye, pe, _l = sol.y[:, -1]
    ts = np.linspace(0.0, plan.time_s, 1500)
    ys = sol.sol(ts)
    hmax = max(abs(_min_h_control(ys[2, i], ys[3, i], lx, ly, m, w)[1]) for i in range(ts.size))
    return (math.hypot(xe - goal[0], ye - goal[1]),
            abs(math.remainder(pe - goal[2], 2 * math.pi)), hmax, sol, ts)


@pytest.mark.parametrize("goal, wind, expected", TABLE1)
def test_table1_rigorous_column_without_a_hand_given_guess(goal, wind, expected):
    plan = plan_rigorous(S0, goal, wind, M)
    assert plan.converged, plan.reason
    assert plan.time_s == pytest.approx(expected, abs=0.01)
    assert plan.residual <= 1e-8
    assert plan.time_s <= plan_fast(S0, goal, wind, M).time_s + 1e-6


@pytest.mark.parametrize("case, paper_difference", [(0, 1.67e-4), (1, 8.65e-3), (2, 1.20e-2)])
def test_table1_difference_column(case, paper_difference):
    """Fast minus rigorous time, Table 1 (case 4 is left out: the paper's fast time there
    is its implementation's bug). Case 1 needs the jumps between a bound and the interior
    minimum of H; without them the extremal is the fast path itself."""
    goal, wind, _t = TABLE1[case]
    diff = plan_fast(S0, goal, wind, M).time_s - plan_rigorous(S0, goal, wind, M).time_s
    assert diff == pytest.approx(paper_difference, rel=0.02)


@pytest.mark.parametrize("goal, wind, expected", TABLE1)
def test_independent_solve_ivp_check(goal, wind, expected):
    plan = plan_rigorous(S0, goal, wind, M)
    miss, dpsi, hmax, sol, ts = _independent_check(plan, goal)
    assert miss <= 0.5
    assert dpsi <= 5e-3
    assert hmax <= 1e-3
    # and the plan's own sampling follows the same path
    states, _d = plan.sample_at(ts)
    assert np.max(np.hypot(*(states[:, :2] - sol.sol(ts)[:2].T).T)) <= 0.5


def test_random_eq83_cases_converge_and_are_no_slower_than_fast():
    cases = eq83_cases(200, 2024)
    n_ok = 0
    for c in cases:
        start, goal, wind = tuple(c[:3]), tuple(c[3:6]), tuple(c[6:8])
        fast = plan_fast(start, goal, wind, M)
        rig = plan_rigorous(start, goal, wind, M, init=fast)
        if not rig.converged:
            continue
        n_ok += 1
        assert rig.time_s <= fast.time_s + 1e-6
        assert rig.residual <= 1e-8
        end = rig.end_state()
        assert math.hypot(end[0] - goal[0], end[1] - goal[1]) < 1e-4
        assert abs(math.remainder(end[2] - goal[2], 2 * math.pi)) < 1e-6
    assert n_ok / len(cases) >= 0.99


@pytest.mark.parametrize("ap, ab", [(-1.0, 1.0), (1.0, 1.0), (2.0, -0.5)])
def test_other_signs_of_a_psi_and_a_beta(ap, ab):
    m = VehicleModel(10.0, ap, ab, math.pi / 18)
    for goal, wind, _t in TABLE1[1:]:
        plan = plan_rigorous(S0, goal, wind, m)
        assert plan.converged, plan.reason
        assert plan.time_s <= plan_fast(S0, goal, wind, m).time_s + 1e-6
        end = plan.end_state()
        assert math.hypot(end[0] - goal[0], end[1] - goal[1]) < 1e-4
        if abs(ap / ab) <= 1.0:
            # Forward integration amplifies errors by exp(|a_psi/a_beta| t) on unsaturated
            # arcs (docs/rigorous.md), so the forward check is only meaningful for |a| <= 1
            # on these ~10 s arcs; with a = -4 it would be e^40.
            miss, dpsi, hmax, _sol, _ts = _independent_check(plan, goal)
            assert miss <= 0.5 and dpsi <= 5e-3 and hmax <= 1e-3


def test_flipping_both_signs_is_the_same_vehicle():
    """(a_psi, a_beta, delta_r) -> (-a_psi, -a_beta, -delta_r) leaves eqs. 17, 24-25 intact."""
    m2 = VehicleModel(10.0, -1.0, 1.0, math.pi / 18)
    for goal, wind, _t in TABLE1:
        p1, p2 = plan_rigorous(S0, goal, wind, M), plan_rigorous(S0, goal, wind, m2)
        assert p2.time_s == pytest.approx(p1.time_s, abs=1e-7)


def test_mirror_symmetry():
    for goal, wind, _t in TABLE1:
        p1 = plan_rigorous(S0, goal, wind, M)
        p2 = plan_rigorous(S0, (goal[0], -goal[1], -goal[2]), (wind[0], -wind[1]), M)
        assert p2.time_s == pytest.approx(p1.time_s, abs=1e-7)


def test_sampled_control_is_continuous_on_unsaturated_arcs_and_json():
    goal, wind, _t = TABLE1[3]
    plan = plan_rigorous(S0, goal, wind, M)
    assert isinstance(plan, RigorousPlan)
    kinds = [a.kind for a in plan.arcs]
    assert "unsaturated" in kinds
    assert sum(a.duration for a in plan.arcs) == pytest.approx(plan.time_s, abs=1e-9)
    df = plan.sample(rate_hz=200.0)
    d = df["delta_r"].to_numpy()
    assert np.max(np.abs(d)) <= M.delta_max + 1e-12
    assert np.max(np.abs(np.diff(d))) < 0.02  # no bang-bang jump in this LUL path
    assert np.any(np.abs(d) < 0.5 * M.delta_max)  # it is not a saturated path
    assert (df["x"].iloc[-1], df["y"].iloc[-1]) == pytest.approx(goal[:2], abs=1e-6)
    air = plan.sample(rate_hz=10.0, frame="air")
    assert air["x"].iloc[-1] == pytest.approx(goal[0] - wind[0] * plan.time_s, abs=1e-6)
    js = json.loads(json.dumps(plan.to_json()))
    assert js["converged"] is True and js["time_s"] == pytest.approx(plan.time_s)
    assert {"lambda_x", "lambda_y", "lambda_psi0", "arcs"} <= set(js)
    assert [a["kind"] for a in js["arcs"]] == kinds


def test_hamiltonian_zero_fixes_the_costate_scale():
    goal, wind, _t = TABLE1[1]
    plan = plan_rigorous(S0, goal, wind, M)
    d, h = _min_h_control(0.0, plan.lambda_psi0, plan.lambda_x, plan.lambda_y, M, wind)
    assert abs(h) < 1e-8
    assert abs(d) <= M.delta_max


@pytest.mark.parametrize("model, wind, match", [
    (M, (12.0, 0.0), "below the airspeed"),
    (VehicleModel(10.0, 1.0, -1e-6, math.pi / 18), (0.0, 0.0), "too stiff"),
])
def test_failures_are_reported_not_raised(model, wind, match):
    plan = plan_rigorous(S0, (100.0, 50.0, 1.0), wind, model)
    assert not plan.converged
    assert match in plan.reason
    assert plan.to_json()["converged"] is False
    assert plan.sample().empty


def test_bad_input_is_reported_not_raised():
    plan = plan_rigorous(S0, (1.0, float("nan"), 0.0), (0.0, 0.0), M)
    assert not plan.converged and "finite" in plan.reason


def test_a_beta_to_zero_limit_approaches_the_fast_path():
    """As a_beta -> 0 the kinks vanish and the fast (Dubins-in-wind) path becomes optimal:
    the rigorous gain must shrink towards 0 (it scales like |a_beta|^3), including for the
    stiff a_beta = -0.01 (unsaturated time constant 0.01 s)."""
    goal, wind, _t = TABLE1[2]
    diffs = []
    for ab in (-1.0, -0.3, -0.1, -0.01):
        m = VehicleModel(10.0, 1.0, ab, math.pi / 18)
        rig = plan_rigorous(S0, goal, wind, m)
        assert rig.converged, rig.reason
        diffs.append(plan_fast(S0, goal, wind, m).time_s - rig.time_s)
    assert all(d >= -1e-9 for d in diffs)
    assert all(b < 0.2 * a for a, b in itertools.pairwise(diffs))
    assert diffs[-1] < 1e-6


@pytest.mark.parametrize("index", [1579, 5594, 7845])
def test_independent_check_on_hard_random_cases(index):
    """Eq. 83 cases (seed 0) that needed the multi-start (1579: LSL with a 1.2 s straight;
    5594: the fast LRL's last arc is 3 ms) or start on an unsaturated arc (7845)."""
    c = eq83_cases(index + 1, 0)[index]
    goal = tuple(c[3:6])
    plan = plan_rigorous(tuple(c[:3]), goal, tuple(c[6:8]), M)
    assert plan.converged, plan.reason
    assert plan.time_s <= plan_fast(tuple(c[:3]), goal, tuple(c[6:8]), M).time_s + 1e-6
    miss, dpsi, hmax, _sol, _ts = _independent_check(plan, goal)
    assert miss <= 0.5 and dpsi <= 5e-3 and hmax <= 1e-3


def test_a_beta_zero_is_the_bang_bang_singular_limit():
    """a_beta = 0: the fast (Dubins-in-wind) path, checked as an extremal, is returned;
    its time is the a_beta -> 0 limit of the shooting solutions."""
    m0 = VehicleModel(10.0, 1.0, 0.0, math.pi / 18)
    m1 = VehicleModel(10.0, 1.0, -0.01, math.pi / 18)
    for goal, wind, _t in TABLE1:
        p0 = plan_rigorous(S0, goal, wind, m0)
        assert p0.converged, p0.reason
        assert p0.time_s == pytest.approx(plan_fast(S0, goal, wind, m0).time_s, abs=1e-9)
        assert p0.residual < 1e-9
        end = p0.end_state()
        assert math.hypot(end[0] - goal[0], end[1] - goal[1]) < 1e-6
        # H = 0 at the start under the bang-bang control
        lx, ly, lp = p0.lambda_x, p0.lambda_y, p0.lambda_psi0
        d = -m0.delta_max * math.copysign(1.0, m0.a_psi * lp) if lp != 0.0 else 0.0
        h = 1 + lx * (10.0 + wind[0]) + ly * wind[1] + lp * m0.a_psi * d
        assert abs(h) < 1e-9
        p1 = plan_rigorous(S0, goal, wind, m1)
        assert p1.time_s == pytest.approx(p0.time_s, abs=0.02)
