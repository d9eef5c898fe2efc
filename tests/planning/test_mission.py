"""The mission optimum: never slower than the legs with given headings, equal to a brute
force over a fine heading grid on small missions, and every leg, integrated from its own
controls, joins its start to its end, the next waypoint."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from sttlog.errors import InputError
from sttlog.model import VehicleModel
from sttlog.planning.fast import plan_fast, solve_batch
from sttlog.planning.kinematics import integrate_schedule
from sttlog.planning.mission import MissionPlan, auto_grid, plan_mission
from sttlog.planning.random_cases import PAPER_MODEL
from sttlog.sim.config import DEFAULT_MODEL

MODELS = {"paper": PAPER_MODEL, "demo": DEFAULT_MODEL,
          "signs": VehicleModel(airspeed=15.0, a_psi=-0.9, a_beta=0.5, delta_max=0.3)}


def _mission(seed: int, n: int, model, legs_rho=(3.0, 9.0), wind_frac=0.4):
    """Random start, n waypoints with legs of legs_rho turn radii, a wind below wind_frac V."""
    rng = np.random.default_rng(seed)
    pts = [np.zeros(2)]
    for _ in range(n):
        ang = rng.uniform(-math.pi, math.pi)
        pts.append(pts[-1] + model.rho * rng.uniform(*legs_rho) * np.array(
            [math.cos(ang), math.sin(ang)]))
    wdir = rng.uniform(-math.pi, math.pi)
    wmag = rng.uniform(0.0, wind_frac) * model.airspeed
    start = (0.0, 0.0, float(rng.uniform(-math.pi, math.pi)))
    return start, np.array(pts[1:]), (wmag * math.cos(wdir), wmag * math.sin(wdir))


def _leg_table(a, b, psi_a, psi_b, wind, model) -> np.ndarray:
    """Fast time of every (psi_a, psi_b) pair of one leg, planned case by case."""
    pa, pb = np.meshgrid(psi_a, psi_b, indexing="ij")
    cases = np.empty((pa.size, 8))
    cases[:, 0:2], cases[:, 2], cases[:, 3:5] = a, pa.ravel(), b
    cases[:, 5], cases[:, 6:8] = pb.ravel(), wind
    out = solve_batch(cases, model.airspeed, model.turn_rate, model.kink)
    assert (out[:, 0] >= 0).all()
    return out[:, 1].reshape(pa.shape)


def _brute_force(start, wp, wind, model, n_grid: int) -> float:
    """Smallest total over every combination of the n_grid headings at each waypoint."""
    grid = -math.pi + 2.0 * math.pi / n_grid * np.arange(n_grid)
    pts = np.vstack([start[:2], wp])
    total = _leg_table(pts[0], pts[1], [start[2]], grid, wind, model)[0]
    for k in range(1, len(wp)):
        leg = _leg_table(pts[k], pts[k + 1], grid, grid, wind, model)
        total = total[..., None] + leg.reshape((1,) * (total.ndim - 1) + leg.shape)
    return float(total.min())  # all n_grid ** len(wp) combinations


@pytest.mark.slow
@pytest.mark.parametrize("seed, n, model", [
    (1, 2, "demo"), (2, 2, "paper"), (4, 3, "paper"), (5, 3, "demo")])
def test_small_missions_agree_with_a_brute_force_over_a_2_degree_grid(seed, n, model):
    m = MODELS[model]
    start, wp, wind = _mission(seed, n, m)
    got = plan_mission(start, wp, wind, m)
    brute = _brute_force(start, wp, wind, m, 180)
    assert abs(got.time_s - brute) <= 1e-3 * brute
    # the grid's points are feasible headings, so the continuous optimum is not above them
    assert got.time_s <= brute * (1.0 + 1e-9)


@pytest.mark.parametrize("seed, n, model, legs_rho", [
    (10, 5, "demo", (3.0, 9.0)), (11, 8, "paper", (1.0, 6.0)), (12, 20, "demo", (0.5, 8.0)),
    (13, 6, "paper", (0.3, 2.0))])
def test_never_slower_than_the_legs_with_the_seed_headings(seed, n, model, legs_rho):
    m = MODELS[model]
    start, wp, wind = _mission(seed, n, m, legs_rho)
    rng = np.random.default_rng(seed + 100)
    seeds = rng.uniform(-math.pi, math.pi, n)
    pts = [start, *((float(x), float(y), float(s)) for (x, y), s in zip(wp, seeds, strict=True))]
    fixed = sum(plan_fast(a, b, wind, m).time_s for a, b in itertools.pairwise(pts))
    got = plan_mission(start, wp, wind, m, seed_headings=seeds)
    assert got.time_s <= fixed
    # nor slower than the headings along the chords into the waypoints (candidates too)
    chords = np.arctan2(*np.diff(np.vstack([start[:2], wp]), axis=0).T[::-1])
    pts = [start, *((float(x), float(y), float(c)) for (x, y), c in zip(wp, chords, strict=True))]
    along = sum(plan_fast(a, b, wind, m).time_s for a, b in itertools.pairwise(pts))
    assert got.time_s <= along + 1e-9


def _numeric_end(start, segments, model, wind):
    """End state by numerical integration of eqs. 17, 24, 25 (independent of eqs. 43-46)."""
    y = np.array(start, dtype=float)
    for seg in segments:
        d = seg["delta_r"]

        def rhs(_t, s, d=d):
            th = s[2] + model.a_beta * d
            return [model.airspeed * math.cos(th) + wind[0],
                    model.airspeed * math.sin(th) + wind[1], model.a_psi * d]

        if seg["duration_s"] > 0:
            y = solve_ivp(rhs, (0.0, seg["duration_s"]), y, rtol=1e-11, atol=1e-10).y[:, -1]
    return y


@pytest.mark.parametrize("seed, n, model, per_leg_wind", [
    (20, 6, "demo", False), (21, 4, "paper", True), (22, 30, "demo", True),
    (23, 5, "signs", True)])
def test_every_leg_integrated_from_its_segments_joins_its_start_to_the_next_waypoint(
        seed, n, model, per_leg_wind):
    m = MODELS[model]
    start, wp, wind = _mission(seed, n, m, (0.5, 8.0))
    rng = np.random.default_rng(seed)
    winds = (np.asarray(wind) + rng.normal(0.0, 0.5, (n, 2))) if per_leg_wind else wind
    got = plan_mission(start, wp, winds, m)
    obj = json.loads(json.dumps(got.to_json(), allow_nan=False))  # strict JSON, read back
    assert obj["mission_optimal_total_s"] == pytest.approx(sum(lg["time_s"] for lg in obj["legs"]))
    assert [lg["index"] for lg in obj["legs"]] == list(range(n))
    prev = list(start)
    for k, lg in enumerate(obj["legs"]):
        assert lg["start"] == prev  # the previous leg's end, heading included
        assert lg["end"][:2] == list(wp[k])  # each end is the next waypoint
        assert -math.pi <= lg["end"][2] < math.pi
        w = np.broadcast_to(winds, (n, 2))[k]
        assert lg["wind"] == pytest.approx(list(w), abs=0)
        assert sum(s["duration_s"] for s in lg["segments"]) == pytest.approx(lg["time_s"])
        sched = [(s["delta_r"], s["duration_s"]) for s in lg["segments"]]
        for end in (integrate_schedule(tuple(lg["start"]), sched, m, tuple(w)),
                    _numeric_end(lg["start"], lg["segments"], m, w) if k < 3 else None):
            if end is None:
                continue
            assert math.hypot(end[0] - lg["end"][0], end[1] - lg["end"][1]) < 0.01
            assert abs(math.remainder(end[2] - lg["end"][2], 2 * math.pi)) < 1e-4
        prev = lg["end"]


def test_the_result_is_a_frozen_record_with_the_chosen_headings():
    start, wp, wind = _mission(30, 3, DEFAULT_MODEL)
    got = plan_mission(start, wp, wind, DEFAULT_MODEL)
    assert isinstance(got, MissionPlan)
    with pytest.raises(AttributeError):
        got.headings = ()  # type: ignore[misc]
    assert got.headings == tuple(p.goal[2] for p in got.legs)
    assert got.grid == auto_grid(3) and got.n_plans > 3
    assert set(got.to_json()) == {"model", "planner", "mission_optimal_total_s", "legs"}


def test_auto_grid_stays_in_its_bounds_and_shrinks_with_the_mission():
    sizes = [auto_grid(n) for n in (1, 2, 10, 100, 10_000)]
    assert sizes == sorted(sizes, reverse=True)
    assert sizes[0] == 72 and sizes[-1] == 12 and all(s % 4 == 0 for s in sizes)


@pytest.mark.parametrize("kwargs, match", [
    ({"waypoints": [[0.0, 0.0], [100.0, 0.0]]}, "waypoint 0 is at the position of the start"),
    ({"waypoints": [[100.0, 0.0], [100.0, 0.0]]}, "waypoint 1 is at the position of waypoint 0"),
    ({"waypoints": [100.0, 0.0]}, r"\(N, 2\)"),
    ({"waypoints": [[100.0, math.nan]]}, "finite"),
    ({"wind": (20.0, 0.0)}, "below the airspeed"),
    ({"wind": [[1.0, 0.0]] * 3}, "one per leg"),
    ({"start": (0.0, 0.0)}, "start"),
    ({"grid": 2}, "grid"),
    ({"tol": 0.0}, "tol"),
    ({"seed_headings": [0.0]}, "seed_headings"),
])
def test_bad_input_is_an_input_error_naming_it(kwargs, match):
    args = {"start": (0.0, 0.0, 0.0), "waypoints": [[100.0, 0.0], [100.0, 100.0]],
            "wind": (1.0, 0.0)} | kwargs
    with pytest.raises(InputError, match=match):
        plan_mission(args.pop("start"), args.pop("waypoints"), args.pop("wind"),
                     DEFAULT_MODEL, **args)
