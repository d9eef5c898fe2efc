"""Leg cutting at waypoint passages."""

import numpy as np
import pandas as pd
import pytest

from sttlog.analysis.legs import cut_legs, find_passages
from sttlog.errors import LogError
from sttlog.flightlog import COLUMNS, FlightLog
from sttlog.sim import SimConfig, simulate


@pytest.fixture(scope="module")
def sim():
    return simulate(SimConfig(seed=3))


def test_passages_match_the_simulated_closest_approaches(sim):
    log = sim.flightlog()
    cut = cut_legs(log, acceptance_radius=sim.config.acceptance_radius)
    assert [p.waypoint for p in cut.passages] == [p.index for p in sim.passes]
    # measured positions carry 0.5 m noise: the closest approach is within a few samples
    for got, want in zip(cut.passages, sim.passes, strict=True):
        assert got.t == pytest.approx(want.t, abs=0.2)
    assert len(cut.legs) == len(sim.passes) - 1 and cut.missed == ()


def test_leg_states_winds_and_times_come_from_the_flown_data(sim):
    log = sim.flightlog(truth=True)
    cut = cut_legs(log, acceptance_radius=sim.config.acceptance_radius)
    tab = log.table
    for leg in cut.legs:
        assert leg.flown_time_s == pytest.approx(leg.t_end - leg.t_start)
        row = tab.iloc[leg.row_start]
        assert leg.start[:2] == pytest.approx((row.x, row.y))
        assert -np.pi <= leg.start[2] < np.pi
        sl = tab.iloc[leg.row_start : leg.row_end + 1]
        assert leg.wind == pytest.approx((sl.wx.mean(), sl.wy.mean()))
        # the simulated wind is 3, -2 m/s plus 0.3 m/s gusts
        assert leg.wind == pytest.approx(sim.config.wind, abs=0.6)


def _line_log(xs, ys):
    n = len(xs)
    data = {c: np.zeros(n) for c in COLUMNS}
    data["t"] = np.arange(n, dtype=float)
    data["x"], data["y"] = np.asarray(xs, float), np.asarray(ys, float)
    return FlightLog(pd.DataFrame(data))


def test_a_missed_waypoint_is_skipped_and_reported():
    x = np.linspace(0, 300, 301)
    wp = np.array([[0, 0], [100, 80], [200, 0], [300, 0]])  # WP1 is 80 m off the track
    passages, missed = find_passages(x, np.zeros_like(x), x, wp, 10.0)
    assert [p.waypoint for p in passages] == [0, 2, 3] and missed == [1]


def test_noise_at_the_rim_does_not_split_a_visit():
    t = np.arange(200.0)
    x = t.copy()
    y = np.full_like(t, 9.9) + 0.2 * np.sin(t * 3.0)  # hovers around the 10 m rim
    passages, _ = find_passages(x, y, t, np.array([[0.0, 0.0], [100.0, 0.0]]), 10.0)
    assert [p.waypoint for p in passages] == [0, 1]
    assert passages[1].t == pytest.approx(100.0, abs=1.0)


def test_no_waypoints_is_a_clear_error():
    with pytest.raises(LogError, match=r"waypoints=.*\[topics\] waypoints") as err:
        cut_legs(_line_log([0, 1], [0, 0]))
    assert err.value.settings == ("waypoints", "topics.waypoints")


def test_too_few_passages_is_a_clear_error():
    log = _line_log(np.linspace(0, 50, 51), np.zeros(51))
    with pytest.raises(LogError, match="acceptance"):
        cut_legs(log, np.array([[0, 0], [500, 500]]), 10.0)
