"""Sampling a plan: the vectorised samplers give the numbers of the per-segment and
per-sample loops they replaced, and sample_arrays the numbers of sample's DataFrame."""

import math

import numpy as np
import pytest

from sttlog.planning import arcs
from sttlog.planning.fast import plan_fast
from sttlog.planning.kinematics import propagate, sample_schedule
from sttlog.planning.random_cases import PAPER_MODEL
from sttlog.planning.rigorous import plan_rigorous

M = PAPER_MODEL


def _schedule_by_masks(start, schedule, model, times, wind):
    """The former sample_schedule: one boolean mask and one propagate per segment."""
    states = np.empty((times.size, 3))
    delta = np.zeros(times.size)
    state = (float(start[0]), float(start[1]), float(start[2]))
    t0 = 0.0
    n = len(schedule)
    for i, (d, dur) in enumerate(schedule):
        t1 = t0 + float(dur)
        last = i == n - 1
        mask = (times >= t0) & (times < t1) if not last else times >= t0
        if i == 0:
            mask |= times < 0.0
        if mask.any():
            states[mask] = propagate(state, d, np.clip(times[mask] - t0, 0.0, None), model,
                                     wind)
            delta[mask] = d
        s = propagate(state, d, float(dur), model, wind)
        state = (float(s[0]), float(s[1]), float(s[2]))
        t0 = t1
    if n == 0:
        states[:] = start
    return states, delta


def _rigorous_by_loop(plan, times):
    """The former RigorousPlan.sample_at: one Python iteration per sample."""
    m = plan.model
    wx, wy = plan.wind
    t = np.clip(np.asarray(times, dtype=float).ravel(), 0.0, plan.time_s)
    states, delta = np.zeros((t.size, 3)), np.zeros(t.size)
    idx = np.clip(np.searchsorted(plan.pieces[:, 1], t, side="right") - 1, 0,
                  len(plan.pieces) - 1)
    for i, (ti, k) in enumerate(zip(t, idx, strict=True)):
        kind, t0, dur, x, y, psi, lp, psi_e, lp_e = plan.pieces[k]
        tr = min(max(ti - t0, 0.0), dur)
        if int(kind) == arcs.UNSAT:
            xs, ys, ps, _l, d = arcs.unsat_sample(
                tr, dur, x, y, psi, lp, psi_e, lp_e, plan.lambda_x, plan.lambda_y,
                m.airspeed, m.a_psi, m.a_beta, wx, wy)
            d = max(-m.delta_max, min(m.delta_max, d))
        else:
            xs, ys, ps, _l = arcs.sat_state(int(kind), tr, x, y, psi, lp, plan.lambda_x,
                                            plan.lambda_y, m.airspeed, m.a_psi, m.a_beta,
                                            m.delta_max, wx, wy)
            d = kind * m.delta_max
        states[i] = (xs, ys, ps)
        delta[i] = d
    return states, delta


def test_sample_schedule_matches_the_per_segment_masks():
    rng = np.random.default_rng(3)
    for _ in range(40):
        n = int(rng.integers(1, 6))
        sched = [(float(rng.uniform(-M.delta_max, M.delta_max)) * int(rng.integers(0, 2)),
                  float(rng.choice([0.0, rng.uniform(0.0, 20.0)]))) for _ in range(n)]
        total = sum(d for _, d in sched)
        # random times, the switching instants themselves, before the start and past the end
        switches = np.cumsum([0.0, *[d for _, d in sched]])
        times = np.concatenate([rng.uniform(-1.0, total + 2.0, 200), switches])
        start = tuple(rng.uniform(-50, 50, 3))
        wind = tuple(rng.uniform(-4, 4, 2))
        got = sample_schedule(start, sched, M, times, wind)
        want = _schedule_by_masks(start, sched, M, times, wind)
        np.testing.assert_array_equal(got[1], want[1])
        np.testing.assert_allclose(got[0], want[0], rtol=0, atol=1e-12)
    s, d = sample_schedule((1.0, 2.0, 3.0), [], M, np.array([0.0, 5.0]))
    assert s.tolist() == [[1.0, 2.0, 3.0]] * 2 and d.tolist() == [0.0, 0.0]


@pytest.mark.parametrize("goal, wind", [((100.0, 0.0, 0.0), (0.0, -3.0)),
                                        ((100.0, 100.0, math.pi / 2), (-2.0, 0.0))])
def test_rigorous_sample_at_matches_the_per_sample_loop(goal, wind):
    plan = plan_rigorous((0.0, 0.0, 0.0), goal, wind, M)
    assert plan.converged and len(plan.pieces) >= 2
    times = np.concatenate([np.linspace(-1.0, plan.time_s + 1.0, 777), plan.pieces[:, 1]])
    got, want = plan.sample_at(times), _rigorous_by_loop(plan, times)
    np.testing.assert_allclose(got[0], want[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(got[1], want[1], rtol=0, atol=1e-15)


def test_sample_arrays_are_the_sample_dataframe():
    plan = plan_fast((0.0, 0.0, 0.0), (100.0, 100.0, math.pi / 2), (-2.0, 0.0), M)
    for frame in ("inertial", "air"):
        t, states, delta = plan.sample_arrays(7.0, frame)
        df = plan.sample(rate_hz=7.0, frame=frame)
        assert t.tolist() == df["t"].tolist()
        assert states.tolist() == df[["x", "y", "psi"]].to_numpy().tolist()
        assert delta.tolist() == df["delta_r"].tolist()
    assert t[0] == 0.0 and t[-1] == plan.time_s and t.size == math.ceil(plan.time_s * 7) + 1


def test_sampling_many_plans_at_once_gives_each_plans_own_samples():
    from sttlog.planning.plan import Plan, sample_plans

    rng = np.random.default_rng(5)
    plans: list[Plan] = []
    for _ in range(30):
        goal = (float(rng.uniform(-200, 200)), float(rng.uniform(-200, 200)),
                float(rng.uniform(-3, 3)))
        plans.append(plan_fast((0.0, 0.0, 0.0), goal, tuple(rng.uniform(-3, 3, 2)), M))
    plans.append(plan_rigorous((0.0, 0.0, 0.0), (100.0, 0.0, 0.0), (0.0, -3.0), M))
    plans.append(Plan("fast", (1.0, 2.0, 0.5), (1.0, 2.0, 0.5), (1.0, 0.0), M, True, 2.0))
    got = sample_plans(plans, rate_hz=9.0)
    assert len(got) == len(plans)
    for p, (t, states) in zip(plans, got, strict=True):
        want_t, want_states, _ = p.sample_arrays(9.0)
        assert t.tolist() == want_t.tolist()
        np.testing.assert_array_equal(states, want_states)
    assert got[-1][1].tolist() == [[1.0, 2.0, 0.5]] * got[-1][1].shape[0]  # no segments
