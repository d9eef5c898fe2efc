"""An airframe's history in the fleet: grouping, pooling and the drift test.

References: the simulator's truth (which flights were flown with a changed a_psi), the
Bonferroni bound (an unchanged airframe drifts in at most 1 % of fleets), inverse-variance
pooling worked by hand, and the grouping rule of docs/fleet.md.
"""

from __future__ import annotations

import math
import random
from dataclasses import replace

import numpy as np
import pytest

from pipelines.fleet_airframes import ALPHA, airframe_history, airframe_of, airframes_json
from pipelines.fleet_row import STATUS_OK, FleetRow, row_from_analysis
from sttlog.analysis.pipeline import AnalyzeOptions, analyze
from sttlog.model import VehicleModel
from sttlog.sim import SimConfig, simulate

MISSION = ((0.0, 0.0), (300.0, 100.0), (350.0, 420.0))
DAY = 86_400.0
T0 = 1_760_000_000.0


def _flight(path: str, seed: int, a_psi: float, a_beta: float, day: int) -> FleetRow:
    """The fleet row of a short simulated flight (identified, not given)."""
    model = VehicleModel(airspeed=18.0, a_psi=a_psi, a_beta=a_beta, delta_max=0.35)
    sim = simulate(SimConfig(seed=seed, model=model, waypoints=MISSION, rate_hz=25.0,
                             sim_hz=100.0, wind_rate_hz=5.0))
    a = analyze(sim.flightlog(), AnalyzeOptions(rigorous=False, dubins=False,
                                                uncertainty_draws=0))
    name = path.rsplit("/", 1)[1].removesuffix(".mcap")
    row = row_from_analysis(name, path, "0" * 64, a, 0.1)
    return replace(row, log_start_unix_s=T0 + day * DAY)


@pytest.mark.slow
def test_a_psi_rising_20_percent_after_the_fifth_flight_is_drift_on_those_flights_only():
    rows = []
    for k in range(7):  # airframe A: a_psi 1.2, then 1.44 from its sixth flight
        rows.append(_flight(f"/fleet/A/a{k}.mcap", 100 + k, 1.2 * (1.2 if k >= 5 else 1.0),
                            -0.8, 2 * k))
    for k in range(4):  # airframe B: unchanged
        rows.append(_flight(f"/fleet/B/b{k}.mcap", 200 + k, 1.0, -0.6, 2 * k + 1))
    random.Random(3).shuffle(rows)  # the history orders them by date itself
    airframes = airframes_json(rows)
    assert sorted(airframes) == ["A", "B"]
    a, b = airframes["A"], airframes["B"]
    assert a["source"] == b["source"] == "folder"
    assert [f["log"] for f in a["flights"]] == [f"a{k}" for k in range(7)]
    assert [f["start_utc"][:10] for f in b["flights"]] == [
        f"2025-10-{10 + 2 * k:02d}" for k in range(4)]
    assert [f["drift"] for f in a["flights"]] == [False] * 5 + [True] * 2
    assert [f["drift"] for f in b["flights"]] == [False] * 4
    assert all(f["tested"] for f in a["flights"][1:]) and not a["flights"][0]["tested"]
    # the changed flights are far beyond the threshold, the others well inside it
    per_test = a["per_test_alpha"]
    assert per_test == pytest.approx(ALPHA / 6)  # 6 of A's 7 flights are tested
    assert max(f["p_value"] for f in a["flights"][5:]) < 1e-12
    assert min(f["p_value"] for f in a["flights"][1:5] + b["flights"][1:]) > per_test
    # the pooled estimate is the baseline's: the first five flights of A, all of B
    assert a["pooled"]["flights"] == 5 and b["pooled"]["flights"] == 4
    for hist, truth in ((a, (1.2, -0.8)), (b, (1.0, -0.6))):
        for name, true in zip(("a_psi", "a_beta"), truth, strict=True):
            lo, hi = hist["pooled"][name]["ci95"]
            assert lo < hist["pooled"][name]["value"] < hi
            assert hist["pooled"][name]["value"] == pytest.approx(true, rel=0.01)
    # each flight's interval is the one the identification gave it
    first = next(r for r in rows if r.name == "a0")
    assert a["flights"][0]["a_psi"] == {"value": first.a_psi,
                                        "ci95": [first.a_psi_ci95_lo, first.a_psi_ci95_hi]}


def _synthetic(name: str, theta: tuple[float, float], se: tuple[float, float], corr: float,
               rng: np.random.Generator, day: int) -> FleetRow:
    cov = [[se[0] ** 2, corr * se[0] * se[1]], [corr * se[0] * se[1], se[1] ** 2]]
    v = rng.multivariate_normal(theta, cov)
    return FleetRow(name=name, path=f"/fleet/X/{name}.mcap", sha256=None, status=STATUS_OK,
                    a_psi=float(v[0]), a_psi_stderr=se[0], a_beta=float(v[1]),
                    a_beta_stderr=se[1], a_psi_a_beta_corr=corr,
                    a_psi_ci95_lo=float(v[0]) - 2 * se[0], a_psi_ci95_hi=float(v[0]) + 2 * se[0],
                    log_start_unix_s=T0 + day * DAY)


def test_an_unchanged_airframe_drifts_in_at_most_1_percent_of_fleets():
    rng = np.random.default_rng(11)
    n_fleets, alarms = 200, 0
    for _ in range(n_fleets):
        rows = [_synthetic(f"f{k}", (1.2, -0.8), (0.003, 0.004), -0.3, rng, k)
                for k in range(8)]
        alarms += any(f["drift"] for f in airframe_history(rows)["flights"])
    # Bonferroni: at most 1 % (2 expected of 200; more than 7 has odds below 1 in 1000);
    # 1 % per flight instead would give ~7 % of fleets (14)
    assert alarms <= 7


def test_the_pooled_estimate_is_the_inverse_variance_mean():
    rows = [FleetRow(name=f"f{k}", path=f"/x/f{k}.mcap", sha256=None, status=STATUS_OK,
                     a_psi=v, a_psi_stderr=se, log_start_unix_s=T0 + k)
            for k, (v, se) in enumerate([(1.0, 0.01), (1.02, 0.02)])]
    h = airframe_history(rows)
    w = np.array([1 / 0.01**2, 1 / 0.02**2])
    assert h["pooled"]["a_psi"]["value"] == pytest.approx((w @ [1.0, 1.02]) / w.sum())
    assert h["pooled"]["a_psi"]["stderr"] == pytest.approx(1 / math.sqrt(w.sum()))
    assert h["pooled"]["a_beta"] is None  # a_psi alone: no a_beta identified
    # the second flight against the first: z = 0.02 / sqrt(0.01^2 + 0.02^2)
    z = 0.02 / math.hypot(0.01, 0.02)
    assert h["flights"][1]["p_value"] == pytest.approx(math.erfc(z / math.sqrt(2)))
    assert h["tests"] == 1 and not h["flights"][1]["drift"]


def test_a_given_coefficient_is_listed_but_not_tested():
    given = FleetRow(name="g", path="/x/g.mcap", sha256=None, status=STATUS_OK, a_psi=3.0,
                     log_start_unix_s=T0)
    rows = [given, *[FleetRow(name=f"f{k}", path=f"/x/f{k}.mcap", sha256=None,
                              status=STATUS_OK, a_psi=1.0, a_psi_stderr=0.01,
                              log_start_unix_s=T0 + k + 1) for k in range(2)]]
    h = airframe_history(rows)
    assert [f["log"] for f in h["flights"]] == ["g", "f0", "f1"]
    assert [f["tested"] for f in h["flights"]] == [False, False, True]
    assert not any(f["drift"] for f in h["flights"]) and h["pooled"]["flights"] == 2


def test_the_airframe_is_the_config_then_the_vehicle_id_then_the_folder(tmp_path):
    bag = tmp_path / "airframe_7" / "sortie_3"
    bag.mkdir(parents=True)
    (tmp_path / "airframe_7" / "f.mcap").write_bytes(b"")
    row = FleetRow(name="n", path=str(bag), sha256=None, status=STATUS_OK)
    assert airframe_of(row) == ("airframe_7", "folder")  # a bag folder: its parent's name
    file_row = replace(row, path=str(tmp_path / "airframe_7" / "f.mcap"))
    assert airframe_of(file_row) == ("airframe_7", "folder")
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    in_bag = replace(row, path=str(bag / "sortie_3_0.mcap"))  # a file of the bag
    assert airframe_of(in_bag) == ("airframe_7", "folder")
    ided = replace(row, vehicle_id="px4 0001000000003533")
    assert airframe_of(ided) == ("px4 0001000000003533", "log")
    assert airframe_of(ided, "AF-07") == ("AF-07", "config")


def test_vehicle_airframe_of_the_config_names_every_log(tmp_path):
    from sttlog.cli.options import config_airframe, split_config
    from sttlog.errors import InputError

    cfg = tmp_path / "sttlog.toml"
    cfg.write_text('[vehicle]\nairframe = "AF-07"\ndelta_max = 0.3\n')
    assert config_airframe(cfg) == "AF-07"
    assert split_config(cfg) == ({}, 0.3)  # the reader never sees [vehicle]
    rows = [FleetRow(name=n, path=f"/{n}/x.mcap", sha256=None, status=STATUS_OK, a_psi=1.0,
                     a_psi_stderr=0.01, vehicle_id="px4 1" if n == "a" else None)
            for n in ("a", "b")]
    assert list(airframes_json(rows, config_airframe(cfg))) == ["AF-07"]
    assert sorted(airframes_json(rows)) == ["b", "px4 1"]
    cfg.write_text('[vehicle]\nairframes = "AF-07"\n')
    with pytest.raises(InputError, match=r"unknown key\(s\) \['airframes'\].*'airframe'"):
        config_airframe(cfg)
