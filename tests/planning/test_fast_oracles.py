"""The fast planner against independent oracles: a brute-force search over the six words,
OMPL's Dubins and trochoid state spaces (a_beta = 0), and the no-wind limit."""

import math

import numpy as np
import pytest

from sttlog.model import VehicleModel
from sttlog.planning.fast import plan_fast
from sttlog.planning.random_cases import PAPER_MODEL, eq83_cases

from .oracle import brute_force_time

M = PAPER_MODEL
DUBINS = VehicleModel(M.airspeed, M.a_psi, 0.0, M.delta_max)
S0 = (0.0, 0.0, 0.0)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [101, 202])
def test_returned_time_is_the_minimum_of_a_brute_force_search(seed):
    """A missed root (the paper's case 4 failure) shows up here and nowhere else."""
    cases = eq83_cases(12, seed)
    for i, c in enumerate(cases):
        p = plan_fast(S0, c[3:6], c[6:8], M)
        t_bf, word = brute_force_time(S0, tuple(c[3:6]), tuple(c[6:8]), M,
                                      starts_per_word=16, seed=i)
        # the brute force may miss solutions, never find infeasible ones: it can only be
        # slower; if it is faster the planner missed a root
        assert p.time_s <= t_bf + 1e-6, (c, p.path_type, p.time_s, word, t_bf)
        assert p.time_s == pytest.approx(t_bf, abs=1e-6), (c, p.path_type, word)


def test_brute_force_finds_the_case4_lsl_root_the_paper_missed():
    t_bf, word = brute_force_time(S0, (100, -100, -math.pi / 4), (-2, -4), M)
    assert word == "LSL" and t_bf == pytest.approx(13.68, abs=0.01)


def _ompl_pair(space, start, goal):
    """OMPL works in x east, y north, yaw counter-clockwise from east."""
    a, b = space.allocState(), space.allocState()
    for st_, (x, y, psi) in ((a, start), (b, goal)):
        st_.setX(y)
        st_.setY(x)
        st_.setYaw(math.pi / 2 - psi)
    return a, b


def _ompl_base():
    """OMPL's state spaces, for the tests that use them as oracles (skipped without it)."""
    return pytest.importorskip("ompl.base", reason="OMPL (test extra) provides the Dubins "
                               "and trochoid oracles")


def test_no_wind_bank_to_turn_lengths_equal_classic_dubins():
    ob = _ompl_base()
    space = ob.DubinsStateSpace(DUBINS.rho)
    rng = np.random.default_rng(5)
    for _ in range(400):
        start = (*tuple(rng.uniform(-200, 200, 2)), rng.uniform(-4, 4))
        goal = (*tuple(rng.uniform(-500, 500, 2)), rng.uniform(-4, 4))
        length = plan_fast(start, goal, (0, 0), DUBINS).time_s * DUBINS.airspeed
        ref = space.distance(*_ompl_pair(space, start, goal))
        assert length == pytest.approx(ref, rel=1e-6)


def test_bank_to_turn_in_wind_agrees_with_ompl_trochoids_where_they_are_right():
    ob = _ompl_base()
    rng = np.random.default_rng(9)
    agree, n = 0, 600
    for _ in range(n):
        goal = (*tuple(rng.uniform(-500, 500, 2)), rng.uniform(0, 2 * math.pi))
        ratio, ang = rng.uniform(0.05, 0.9), rng.uniform(0, 2 * math.pi)
        wind = (ratio * M.airspeed * math.cos(ang), ratio * M.airspeed * math.sin(ang))
        space = ob.TrochoidStateSpace(DUBINS.rho, ratio, math.atan2(wind[0], wind[1]))
        t_ompl = space.distance(*_ompl_pair(space, S0, goal)) / DUBINS.airspeed
        t_ours = plan_fast(S0, goal, wind, DUBINS).time_s
        # ours is the minimum over the candidate set: never slower than OMPL's answer
        assert t_ours <= t_ompl + 1e-6 * t_ompl
        agree += abs(t_ours - t_ompl) <= 1e-6 * t_ompl
    assert agree >= 0.98 * n


@pytest.mark.parametrize("model", [M, DUBINS], ids=["skid", "bank"])
def test_time_is_continuous_as_the_wind_goes_to_zero(model):
    rng = np.random.default_rng(2)
    for _ in range(50):
        goal = (*tuple(rng.uniform(-400, 400, 2)), rng.uniform(0, 2 * math.pi))
        ang = rng.uniform(0, 2 * math.pi)
        t0 = plan_fast(S0, goal, (0, 0), model).time_s
        for w in (1e-3, 1e-6, 1e-9):
            tw = plan_fast(S0, goal, (w * math.cos(ang), w * math.sin(ang)), model).time_s
            # |dT/dw| is bounded by a few (T / V) away from ties: 1e-3 m/s moves T by < 0.1 s
            assert abs(tw - t0) <= 100 * w * (1 + t0 / model.airspeed), (goal, w, tw, t0)
