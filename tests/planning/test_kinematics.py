"""The closed-form integration (eqs. 43-46) against a numerical integration of eqs. 17, 24-25."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from sttlog.model import VehicleModel
from sttlog.planning.kinematics import integrate_schedule, propagate, sample_schedule


def _numeric(start, schedule, model, wind):
    y = np.array(start, dtype=float)
    for d, dur in schedule:
        def rhs(_t, s, d=d):
            th = s[2] + model.a_beta * d
            return [model.airspeed * math.cos(th) + wind[0],
                    model.airspeed * math.sin(th) + wind[1], model.a_psi * d]
        y = solve_ivp(rhs, (0, dur), y, rtol=1e-12, atol=1e-12).y[:, -1]
    return y


@pytest.mark.parametrize("a_psi, a_beta", [(1.0, -1.0), (-0.7, 0.4), (2.0, 0.0)])
def test_closed_form_matches_numerical_integration(a_psi, a_beta):
    model = VehicleModel(12.0, a_psi, a_beta, 0.3)
    sched = [(0.3, 2.5), (0.0, 4.0), (-0.3, 7.1), (0.12, 1e-7), (0.05, 3.0)]
    start, wind = (5.0, -3.0, 0.4), (2.0, -4.5)
    got = integrate_schedule(start, sched, model, wind)
    ref = _numeric(start, sched, model, wind)
    assert np.allclose(got, ref, atol=1e-8)


def test_straight_limit_is_continuous():
    model = VehicleModel(10.0, 1.0, -1.0, 0.2)
    a = propagate((0, 0, 0.3), 1e-12, 5.0, model)
    b = propagate((0, 0, 0.3), 0.0, 5.0, model)
    assert np.allclose(a, b, atol=1e-9)
    assert b[0] == pytest.approx(50 * math.cos(0.3))


def test_sampling_hits_the_switching_states():
    model = VehicleModel(10.0, 1.0, -1.0, 0.2)
    sched = [(0.2, 1.0), (0.0, 2.0), (-0.2, 1.5)]
    times = np.array([0.0, 1.0, 3.0, 4.5])
    states, delta = sample_schedule((0, 0, 0), sched, model, times)
    assert np.allclose(states[1], integrate_schedule((0, 0, 0), sched[:1], model))
    assert np.allclose(states[2], integrate_schedule((0, 0, 0), sched[:2], model))
    assert np.allclose(states[3], integrate_schedule((0, 0, 0), sched, model))
    assert list(delta) == [0.2, 0.0, -0.2, -0.2]
