"""Re-planning one leg (sttlog.analysis.replan) against checks made here: the fast plan's own
controls integrated numerically (eqs. 17, 24, 25) reach the leg's end, the rigorous time is
no worse than the fast one, the time lost is flown minus optimal by hand, and the deviation
is a distance measured by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from sttlog.analysis.legs import Leg
from sttlog.analysis.replan import replan_leg
from sttlog.model import VehicleModel

M = VehicleModel(airspeed=18.0, a_psi=1.2, a_beta=-0.8, delta_max=0.35)
WIND = (3.0, -2.0)
# a leg flown in 12 s from (0, 0) heading 0.3 rad to (150 m N, 60 m E) heading 1.0 rad
LEG = Leg(index=4, waypoint_from=4, waypoint_to=5, t_start=100.0, t_end=112.0,
          start=(0.0, 0.0, 0.3), end=(150.0, 60.0, 1.0), wind=WIND, wind_std=(0.2, 0.2),
          row_start=5000, row_end=5600)


def _integrate(start, segments, model: VehicleModel, wind, t_eval=None):
    """x, y, psi at the end of the (delta_r, duration) schedule, by numerical integration of
    psi' = a_psi delta (17), x' = V cos(psi + a_beta delta) + w_x (24),
    y' = V sin(psi + a_beta delta) + w_y (25); states at ``t_eval`` too if given."""
    state = np.array(start, float)
    t0, samples = 0.0, []
    for delta, dur in segments:
        def f(_t, s, d=delta):
            th = s[2] + model.a_beta * d
            return [model.airspeed * math.cos(th) + wind[0],
                    model.airspeed * math.sin(th) + wind[1], model.a_psi * d]
        sol = solve_ivp(f, (0.0, dur), state, method="DOP853", rtol=1e-11, atol=1e-10,
                        dense_output=t_eval is not None)
        if t_eval is not None:
            te = t_eval[(t_eval >= t0) & (t_eval < t0 + dur)] - t0
            samples.append(sol.sol(te).T)
        state = sol.y[:, -1]
        t0 += dur
    return state, (np.concatenate(samples) if samples else None)


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


@pytest.fixture(scope="module")
def result():
    flown = np.column_stack([np.linspace(0, 150, 50), np.linspace(0, 60, 50)])
    return replan_leg(LEG, M, flown, rigorous=True, dubins=True)


def test_fast_plan_flown_on_its_own_controls_reaches_the_leg_end(result):
    fast = result.fast
    assert fast.converged and fast.path_type in {"RSR", "LSL", "RSL", "LSR", "RLR", "LRL"}
    assert sum(s.duration for s in fast.segments) == pytest.approx(fast.time_s, abs=1e-9)
    for s in fast.segments:  # bang-bang on the arcs, zero on the straight
        assert abs(s.delta_r) == pytest.approx(M.delta_max if s.kind != "S" else 0.0)
    end, _ = _integrate(LEG.start, [(s.delta_r, s.duration) for s in fast.segments], M, WIND)
    assert math.hypot(end[0] - LEG.end[0], end[1] - LEG.end[1]) < 0.01
    assert abs(_wrap(end[2] - LEG.end[2])) < 1e-4


def test_rigorous_is_no_slower_and_reaches_the_end(result):
    rig = result.rigorous
    assert rig is not None and rig.converged, result.note
    assert rig.time_s <= result.fast.time_s + 1e-9
    x, y, psi = rig.end_state()
    assert math.hypot(x - LEG.end[0], y - LEG.end[1]) < 0.01
    assert abs(_wrap(psi - LEG.end[2])) < 1e-4


def test_time_lost_is_flown_minus_the_rigorous_optimum(result):
    assert result.optimal_source == "rigorous" and result.optimal is result.rigorous
    assert result.time_lost_s == pytest.approx(12.0 - result.rigorous.time_s, abs=1e-12)
    assert 0.0 < result.time_lost_s < 12.0  # 12 s is slower than the optimum
    assert result.note == ""


def test_dubins_is_the_fast_plan_of_the_bank_to_turn_model(result):
    dub = result.dubins
    assert dub is not None and dub.converged
    assert dub.model.a_beta == 0.0 and dub.model.a_psi == M.a_psi
    end, _ = _integrate(LEG.start, [(s.delta_r, s.duration) for s in dub.segments], dub.model,
                        WIND)
    assert math.hypot(end[0] - LEG.end[0], end[1] - LEG.end[1]) < 0.01


def test_deviation_is_the_distance_to_the_optimal_path():
    opt = replan_leg(LEG, M, np.zeros((0, 2)), rigorous=False, dubins=False).fast
    # the optimal path itself, by integration: no deviation beyond the sampling step
    ts = np.linspace(0.0, opt.time_s, 400, endpoint=False)
    _, on_path = _integrate(LEG.start, [(s.delta_r, s.duration) for s in opt.segments], M,
                            WIND, t_eval=ts)
    r = replan_leg(LEG, M, on_path[:, :2], rigorous=False, dubins=False)
    # the reference path is a polyline of 2 m chords: 2^2 / (8 rho) off the arcs
    assert r.deviation_max_m < 2.0**2 / (8.0 * M.rho) + 1e-3
    # one point 40 m west of the start: its distance to the densely integrated path
    far = np.array([[0.0, -40.0]])
    dense = np.linspace(0.0, opt.time_s, 20000)
    _, path = _integrate(LEG.start, [(s.delta_r, s.duration) for s in opt.segments], M, WIND,
                         t_eval=dense)
    d = np.min(np.hypot(path[:, 0] - far[0, 0], path[:, 1] - far[0, 1]))
    r = replan_leg(LEG, M, np.vstack([on_path[:, :2], far]), rigorous=False, dubins=False)
    assert r.deviation_max_m == pytest.approx(d, abs=0.02)
    assert r.deviation_mean_m < d / len(on_path) + 0.02


def test_without_rigorous_the_time_lost_is_against_the_fast_plan():
    r = replan_leg(LEG, M, np.zeros((0, 2)), rigorous=False, dubins=False)
    assert r.rigorous is None and r.dubins is None and r.optimal_source == "fast"
    assert r.time_lost_s == pytest.approx(12.0 - r.fast.time_s, abs=1e-12)
    assert math.isnan(r.deviation_mean_m)  # no flown positions given


def test_a_planner_failure_is_recorded_never_raised():
    windy = Leg(**{**LEG.__dict__, "wind": (20.0, 0.0)})  # faster than the 18 m/s airspeed
    r = replan_leg(windy, M, np.zeros((3, 2)))
    assert not r.fast.converged and "airspeed" in r.fast.reason
    assert r.rigorous is not None and not r.rigorous.converged
    assert math.isnan(r.time_lost_s) and r.optimal_source == "fast"
    assert r.note.startswith("fast: ") and "rigorous: " in r.note
