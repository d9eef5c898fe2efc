"""`analyze()` on a short simulated flight, in memory: every leg the simulator flew is
there, at the simulator's passage times and states, and the Analysis agrees with the
legs.json, legs.csv and coefficients.json its outputs write."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from sttlog.analysis.outputs import write_outputs
from sttlog.analysis.pipeline import AnalyzeOptions, analyze, replan_legs
from sttlog.planning.kinematics import integrate_schedule
from sttlog.sim import SimConfig, simulate

# 3 legs of 250-280 m: identification and both planners in a few seconds
CONFIG = SimConfig(seed=3, waypoints=((0.0, 0.0), (250.0, 60.0), (300.0, 330.0), (60.0, 380.0)))


@pytest.fixture(scope="module")
def sim():
    return simulate(CONFIG)


@pytest.fixture(scope="module")
def analysis(sim):
    stages = []
    a = analyze(sim.flightlog(), AnalyzeOptions(acceptance_radius=15.0),
                progress=lambda stage, done, total: stages.append((stage, done, total)))
    return a, stages


@pytest.fixture(scope="module")
def written(analysis, tmp_path_factory):
    out = tmp_path_factory.mktemp("analysis")
    paths = write_outputs(analysis[0], out, recording=False)
    return out, paths


def test_every_flown_leg_is_there_at_the_simulators_passages(sim, analysis):
    a, _ = analysis
    passes = sim.passes
    assert len(passes) == 4 and len(a.results) == len(passes) - 1
    truth = sim.truth
    for k, r in enumerate(a.results):
        lg = r.leg
        assert (lg.index, lg.waypoint_from, lg.waypoint_to) == (k, passes[k].index,
                                                                passes[k + 1].index)
        # closest approach on noisy (0.5 m) positions: within a few samples of the truth
        assert lg.t_start == pytest.approx(passes[k].t, abs=0.2)
        assert lg.t_end == pytest.approx(passes[k + 1].t, abs=0.2)
        i = int(np.argmin(np.abs(truth.t - lg.t_start)))
        assert math.hypot(lg.start[0] - truth.x[i], lg.start[1] - truth.y[i]) < 5.0
        assert abs(math.remainder(lg.start[2] - truth.psi[i], 2 * math.pi)) < 0.05
        # the simulated wind is (3, -2) m/s with 0.3 m/s gusts
        assert lg.wind == pytest.approx(CONFIG.wind, abs=0.6)
    assert a.cut.missed == () and a.warnings == ()


def test_both_planners_ran_and_the_time_lost_is_flown_minus_optimal(analysis):
    a, stages = analysis
    for r in a.results:
        assert r.fast.converged and r.rigorous is not None and r.rigorous.converged, r.note
        assert r.rigorous.time_s <= r.fast.time_s + 1e-9
        assert r.optimal_source == "rigorous"
        assert r.time_lost_s == pytest.approx(r.leg.flown_time_s - r.rigorous.time_s, abs=1e-12)
        assert r.dubins is not None and r.dubins.model.a_beta == 0.0
        # the vehicle flew its own model: within a few % of the optimum
        assert r.rigorous.time_s <= r.leg.flown_time_s * 1.03
    assert a.model_source == {"a_psi": "identified", "a_beta": "identified",
                              "delta_max": "identified", "airspeed": "identified (median)"}
    true = CONFIG.model
    assert a.model.a_psi == pytest.approx(true.a_psi, rel=0.05)
    assert a.model.a_beta == pytest.approx(true.a_beta, rel=0.05)
    assert set(a.timings) >= {"identify", "legs", "replan", "mission"}
    assert all(v >= 0 for v in a.timings.values())
    assert ("replan", 3, 3) in stages and stages[0] == ("identify", 0, 1)


def _num(v):
    return math.nan if v is None else v


def test_legs_json_holds_the_analysis(analysis, written):
    a, _ = analysis
    out, paths = written
    assert {p.name for p in out.iterdir()} == {"coefficients.json", "legs.json", "legs.csv",
                                              "mission.json", "report.html"}
    assert {k: p.name for k, p in paths.paths.items()}["legs_json"] == "legs.json"
    rows = json.loads((out / "legs.json").read_text())
    assert len(rows) == len(a.results)
    for row, r in zip(rows, a.results, strict=True):
        lg = r.leg
        assert (row["index"], row["waypoint_from"], row["waypoint_to"]) == (
            lg.index, lg.waypoint_from, lg.waypoint_to)
        assert row["t_start"] == lg.t_start and row["t_end"] == lg.t_end
        assert row["start"] == list(lg.start) and row["end"] == list(lg.end)
        assert row["wind"] == list(lg.wind)
        assert row["flown_time_s"] == lg.flown_time_s
        assert row["fast_time_s"] == r.fast.time_s and row["fast_path_type"] == r.fast.path_type
        assert row["rigorous_time_s"] == r.rigorous.time_s
        assert row["rigorous_converged"] is True
        assert row["dubins_time_s"] == r.dubins.time_s
        assert row["time_lost_s"] == pytest.approx(row["flown_time_s"] - row["rigorous_time_s"],
                                                   abs=1e-12)
        assert row["optimal_source"] == r.optimal_source
        assert _num(row["deviation_mean_m"]) == pytest.approx(r.deviation_mean_m, nan_ok=True)
        assert _num(row["deviation_max_m"]) == pytest.approx(r.deviation_max_m, nan_ok=True)


def test_legs_csv_and_coefficients_json_agree(analysis, written):
    a, _ = analysis
    out, _ = written
    with (out / "legs.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [int(r["index"]) for r in rows] == [r.leg.index for r in a.results]
    for row, r in zip(rows, a.results, strict=True):
        assert float(row["time_lost_s"]) == pytest.approx(r.time_lost_s, rel=1e-12)
        assert float(row["start_psi"]) == pytest.approx(r.leg.start[2], rel=1e-12)
        assert float(row["wind_y"]) == pytest.approx(r.leg.wind[1], rel=1e-12)
    coef = json.loads((out / "coefficients.json").read_text())
    used = coef["model_used"]
    assert (used["airspeed"], used["a_psi"], used["a_beta"], used["delta_max"]) == (
        a.model.airspeed, a.model.a_psi, a.model.a_beta, a.model.delta_max)
    assert used["source"] == a.model_source
    assert coef["a_psi"]["value"] == a.model.a_psi


def test_mission_json_is_never_slower_than_the_legs_and_its_legs_join_the_passages(
        analysis, written):
    a, stages = analysis
    out, _ = written
    obj = json.loads((out / "mission.json").read_text())
    m = a.model
    assert obj["model"] == {"airspeed": m.airspeed, "a_psi": m.a_psi, "a_beta": m.a_beta,
                            "delta_max": m.delta_max}
    assert obj["flown_total_s"] == pytest.approx(sum(r.leg.flown_time_s for r in a.results))
    assert obj["legs_optimal_total_s"] == pytest.approx(sum(r.fast.time_s for r in a.results))
    # the flown headings are one choice of the mission optimum, which frees them
    assert obj["mission_optimal_total_s"] <= obj["legs_optimal_total_s"]
    assert obj["mission_optimal_total_s"] == pytest.approx(sum(lg["time_s"] for lg in obj["legs"]))
    assert ("mission", 1, 1) in stages
    assert [lg["index"] for lg in obj["legs"]] == [r.leg.index for r in a.results]
    prev = list(a.results[0].leg.start)
    for lg, r in zip(obj["legs"], a.results, strict=True):
        assert lg["start"] == prev
        assert lg["end"][:2] == list(r.leg.end[:2])  # the next passage
        assert lg["wind"] == list(r.leg.wind)
        end = integrate_schedule(tuple(lg["start"]),
                                 [(s["delta_r"], s["duration_s"]) for s in lg["segments"]],
                                 m, tuple(lg["wind"]))
        assert math.hypot(end[0] - lg["end"][0], end[1] - lg["end"][1]) < 0.01
        assert abs(math.remainder(end[2] - lg["end"][2], 2 * math.pi)) < 1e-4
        prev = lg["end"]


def test_the_legs_replan_alike_on_any_number_of_threads(sim, analysis):
    a, _ = analysis
    xy = np.column_stack([a.log.table["x"].to_numpy(float), a.log.table["y"].to_numpy(float)])
    for workers in (1, 3):
        again = replan_legs(a.cut, a.model, xy, AnalyzeOptions(workers=workers))
        assert [(r.fast.time_s, r.rigorous.time_s, r.dubins.time_s, r.deviation_mean_m,
                 r.deviation_max_m, r.time_lost_s) for r in again] == [
            (r.fast.time_s, r.rigorous.time_s, r.dubins.time_s, r.deviation_mean_m,
             r.deviation_max_m, r.time_lost_s) for r in a.results]
    # the per-leg rigorous times reach the timings
    assert 0.0 < a.timings["rigorous_leg_median_s"] <= a.timings["rigorous_leg_p90_s"]
    assert all(0.0 < r.rigorous_s < a.timings["replan"] for r in a.results)
