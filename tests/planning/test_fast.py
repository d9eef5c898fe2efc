"""The fast planner: Table 1, mirror symmetry, reaching the goal, sign conventions."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from sttlog.errors import InputError
from sttlog.model import VehicleModel
from sttlog.planning.fast import candidate_roots, plan_fast, solve_batch
from sttlog.planning.kinematics import integrate_schedule
from sttlog.planning.random_cases import PAPER_MODEL, eq83_cases

M = PAPER_MODEL
S0 = (0.0, 0.0, 0.0)
# Table 1: (goal, wind, expected variant, expected time). Case 4 is LSL in 13.68 s, not the
# paper's LR_xi L in 14.12 s (see docs/planner.md): that LR_xi L is only the second best.
TABLE1 = [
    ((100.0, 0.0, 0.0), (0.0, -5.0), "RL_sigma R", 39.78),
    ((100.0, 0.0, 0.0), (0.0, -3.0), "RSL", 10.64),
    ((100.0, 100.0, math.pi / 2), (-2.0, 0.0), "RSR", 17.74),
    ((100.0, -100.0, -math.pi / 4), (-2.0, -4.0), "LSL", 13.68),
]
MIRRORED = {"RL_sigma R": "LR_sigma L", "RSL": "LSR", "RSR": "LSL", "LSL": "RSR"}


def _mirror(goal, wind):
    return (goal[0], -goal[1], -goal[2]), (wind[0], -wind[1])


def _numeric_end(plan):
    """End state by numerical integration of eqs. 17, 24, 25 (independent of eqs. 43-46)."""
    y = np.array(plan.start)
    m, w = plan.model, plan.wind
    for seg in plan.segments:
        def rhs(_t, s, d=seg.delta_r):
            th = s[2] + m.a_beta * d
            return [m.airspeed * math.cos(th) + w[0], m.airspeed * math.sin(th) + w[1],
                    m.a_psi * d]
        if seg.duration > 0:
            y = solve_ivp(rhs, (0, seg.duration), y, rtol=1e-11, atol=1e-10).y[:, -1]
    return y


def _goal_error(end, goal):
    return math.hypot(end[0] - goal[0], end[1] - goal[1]), abs(
        math.remainder(end[2] - goal[2], 2 * math.pi))


@pytest.mark.parametrize("goal, wind, variant, time_s", TABLE1)
def test_table1_fast_column(goal, wind, variant, time_s):
    p = plan_fast(S0, goal, wind, M)
    assert p.converged
    assert p.detail["variant"] == variant
    assert p.time_s == pytest.approx(time_s, abs=0.01)
    pos_err, psi_err = _goal_error(_numeric_end(p), goal)
    assert pos_err < 1e-2 and psi_err < 1e-4


@pytest.mark.parametrize("goal, wind, variant, time_s", TABLE1)
def test_table1_mirrored_cases_give_mirrored_types_and_same_times(goal, wind, variant, time_s):
    g, w = _mirror(goal, wind)
    p = plan_fast(S0, g, w, M)
    assert p.detail["variant"] == MIRRORED[variant]
    assert p.time_s == pytest.approx(plan_fast(S0, goal, wind, M).time_s, abs=1e-9)


def test_case4_lsl_schedule_is_the_one_the_issue_integrates():
    p = plan_fast(S0, *TABLE1[3][:2], M)
    assert [s.kind for s in p.segments] == ["L", "S", "L"]
    assert [round(s.duration, 3) for s in p.segments] == [2.294, 9.181, 2.206]
    # the paper's LR_xi L answer exists, and is slower
    roots = candidate_roots(S0, *TABLE1[3][:2], M)
    assert min(roots["LRL+"], roots["LRL-"]) == pytest.approx(14.12, abs=0.01)
    assert roots["LSL"] < 14.12 - 0.4


def test_every_path_of_many_random_cases_reaches_the_goal():
    cases = eq83_cases(20_000, seed=11)
    out = solve_batch(cases, M.airspeed, M.turn_rate, M.kink)
    assert np.all(out[:, 0] >= 0), "every case must converge (Proposition 1)"
    worst_pos = worst_psi = 0.0
    for c, r in zip(cases[::10], out[::10], strict=True):
        p = plan_fast(c[0:3], c[3:6], c[6:8], M)
        assert p.time_s == pytest.approx(r[1], abs=1e-12)
        end = integrate_schedule(p.start, p.schedule, M, p.wind)
        e_pos, e_psi = _goal_error(end, p.goal)
        worst_pos, worst_psi = max(worst_pos, e_pos), max(worst_psi, e_psi)
    assert worst_pos < 1e-2 and worst_psi < 1e-4


models = st.builds(
    VehicleModel,
    airspeed=st.floats(5.0, 40.0),
    a_psi=st.sampled_from([1.0, -1.0]).flatmap(lambda s: st.floats(0.2, 3.0).map(lambda a: s * a)),
    a_beta=st.floats(-1.5, 1.5),
    delta_max=st.floats(0.05, 0.5),
)


@settings(max_examples=1500, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    model=models,
    start=st.tuples(st.floats(-300, 300), st.floats(-300, 300), st.floats(-7, 7)),
    goal=st.tuples(st.floats(-600, 600), st.floats(-600, 600), st.floats(-7, 7)),
    wind_ratio=st.floats(0.0, 0.95),
    wind_dir=st.floats(0, 2 * math.pi),
)
def test_any_signs_and_winds_reach_the_goal(model, start, goal, wind_ratio, wind_dir):
    w = model.airspeed * wind_ratio
    wind = (w * math.cos(wind_dir), w * math.sin(wind_dir))
    p = plan_fast(start, goal, wind, model)
    assert p.converged
    end = integrate_schedule(p.start, p.schedule, model, p.wind)
    e_pos, e_psi = _goal_error(end, goal)
    assert e_pos < 1e-2 and e_psi < 1e-4
    turn = 2 * math.pi / model.turn_rate
    assert all(0.0 <= s.duration < turn + 1e-9 for s in p.segments if s.kind != "S")
    assert p.time_s == pytest.approx(sum(s.duration for s in p.segments))


def test_sign_flip_of_a_psi_and_a_beta_together_changes_only_the_deflection_signs():
    flipped = VehicleModel(M.airspeed, -M.a_psi, -M.a_beta, M.delta_max)
    for goal, wind, *_ in TABLE1:
        a, b = plan_fast(S0, goal, wind, M), plan_fast(S0, goal, wind, flipped)
        assert b.time_s == pytest.approx(a.time_s, abs=1e-9)
        assert [s.kind for s in b.segments] == [s.kind for s in a.segments]
        assert [s.delta_r for s in b.segments] == [-s.delta_r for s in a.segments]


def test_kinks_appear_where_the_surface_moves():
    """The air velocity turns by -a_beta delta_r when an R arc ends (Fig. 4)."""
    p = plan_fast(S0, *TABLE1[2][:2], M)  # RSR
    ts = p.segments[0].duration
    h = 1e-6
    st_, _ = p.sample_at(np.array([ts - 2 * h, ts - h, ts + h, ts + 2 * h]), frame="air")
    before = math.atan2(st_[1, 1] - st_[0, 1], st_[1, 0] - st_[0, 0])
    after = math.atan2(st_[3, 1] - st_[2, 1], st_[3, 0] - st_[2, 0])
    assert after == pytest.approx(st_[2, 2], abs=1e-4)  # straight: along psi
    assert before == pytest.approx(st_[1, 2] + M.a_beta * M.delta_max, abs=1e-4)
    assert math.degrees(after - before) == pytest.approx(10.0, abs=1e-2)  # beta_hat


def test_identical_start_and_goal_is_a_zero_time_path():
    p = plan_fast((3.0, 4.0, 1.0), (3.0, 4.0, 1.0 + 2 * math.pi), (1.0, 2.0), M)
    assert p.converged and p.time_s == 0.0 and p.segments == ()


@pytest.mark.parametrize(
    "start, goal, wind, match",
    [
        (S0, (1, 2, 3), (10.0, 0.0), "below the airspeed"),
        (S0, (1, 2, 3), (8.0, 8.0), "Assumption 1"),
        (S0, (1, math.nan, 3), (0, 0), "finite"),
        (S0, (1, 2), (0, 0), "3 components"),
        ((0, 0, math.inf), (1, 2, 3), (0, 0), "finite"),
        (S0, ("a", 2, 3), (0, 0), "numbers"),
    ],
)
def test_bad_input_is_refused_with_a_reason(start, goal, wind, match):
    with pytest.raises(InputError, match=match):
        plan_fast(start, goal, wind, M)


def test_sampling_in_both_frames_differs_by_the_wind_drift():
    p = plan_fast(S0, *TABLE1[3][:2], M)
    inertial, air = p.sample(rate_hz=20), p.sample(rate_hz=20, frame="air")
    t = inertial["t"].to_numpy()
    assert np.allclose(inertial["x"] - air["x"], p.wind[0] * t)  # eq. 79
    assert np.allclose(inertial["y"] - air["y"], p.wind[1] * t)
    assert inertial.iloc[-1][["x", "y"]].to_numpy() == pytest.approx([100, -100], abs=1e-6)
    assert set(np.unique(inertial["delta_r"])) <= {-M.delta_max, 0.0, M.delta_max}
