"""PX4 ULogs of every generation since 1.10: simulated 1.11, 1.12 and current ULogs with
the real field names of each release (sttlog.sim.ulog_generations), the PWM range from the
log's parameters, the span over real samples, UTC from the GPS, and pyulog's own sample
logs (read from $STTLOG_REALDATA/pyulog when present)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from sttlog.analysis.legs import cut_legs
from sttlog.cli import app
from sttlog.errors import LogError
from sttlog.identify import identify
from sttlog.io import read_flightlog
from sttlog.io.config import ReadConfig
from sttlog.io.reader import summarize
from sttlog.io.surface import pwm_to_normalized
from sttlog.io.ulog.channels import output_following, servo_range
from sttlog.sim import write_ulog
from sttlog.sim.ulog_generations import UTC_AT_BOOT_US, rudder_pwm
from sttlog.sim.ulog_out import default_params, ulog_bytes, ulog_columns

runner = CliRunner()
FULL_THROW = 0.45  # rad at normalized +1, written into the logs below
CFG = ReadConfig(full_throw=FULL_THROW)
GENS = ("1.11", "1.12", "current")


@pytest.fixture(scope="module")
def gens(flight, tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("generations")
    return {g: write_ulog(flight, d / f"px4_{g}.ulg", rudder_scale=FULL_THROW, px4_generation=g)
            for g in GENS}


# ------------------------------------------------------------- hand-worked PWM ranges
def test_mixer_era_range_recovers_the_command_through_trim_and_reversal():
    # PX4 <= 1.13: pwm = 1500 + u * 500, u = +-(c + trim); c = 0.8, trim 0.1
    p = {"PWM_MIN": 1000, "PWM_MAX": 2000, "PWM_MAIN_MIN3": -1, "PWM_MAIN_MAX3": -1,
         "PWM_MAIN_TRIM3": 0.1, "PWM_MAIN_REV3": 0}
    rng = servo_range(p, "PWM_MAIN", 3)
    assert rng is not None and rng.trim_us == pytest.approx(1550.0)
    assert "PWM_MIN = 1000" in rng.source and "PWM_MAIN_TRIM3 = 0.1" in rng.source
    assert pwm_to_normalized(np.array([1950.0, 1550.0, 1150.0]), rng) == pytest.approx(
        [0.8, 0.0, -0.8])
    rev = servo_range({**p, "PWM_MAIN_REV3": 1}, "PWM_MAIN", 3)
    assert rev is not None and rev.reversed and rev.trim_us == pytest.approx(1450.0)
    assert pwm_to_normalized(np.array([1050.0]), rev) == pytest.approx([0.8])  # 1500-0.9*500
    own = servo_range({**p, "PWM_MAIN_MIN3": 1100, "PWM_MAIN_MAX3": 1900,
                       "PWM_MAIN_TRIM3": 0.0}, "PWM_MAIN", 3)
    assert own is not None and (own.min_us, own.max_us) == (1100.0, 1900.0)
    assert servo_range({"PWM_MAIN_TRIM3": 0.0}, "PWM_MAIN", 3) is None  # no min/max at all


def test_control_allocation_range_uses_the_centre_and_the_rev_bitmask():
    p = {"PWM_MAIN_FUNC2": 201, "PWM_MAIN_MIN2": 1000, "PWM_MAIN_MAX2": 2000,
         "PWM_MAIN_CENT2": 1400, "PWM_MAIN_REV": 0b10}
    rng = servo_range(p, "PWM_MAIN", 2)
    assert rng is not None and rng.reversed and rng.trim_us == 1400.0
    # piecewise: -1 -> 1000, 0 -> 1400, +1 -> 2000, then negated (bit 1 of PWM_MAIN_REV)
    assert pwm_to_normalized(np.array([1700.0, 1200.0]), rng) == pytest.approx([-0.5, 0.5])
    swapped = servo_range({**p, "PWM_MAIN_MIN2": 2000, "PWM_MAIN_MAX2": 1000,
                           "PWM_MAIN_REV": 0, "PWM_MAIN_CENT2": -1}, "PWM_MAIN", 2)
    assert swapped is not None and swapped.reversed and swapped.trim_us == 1500.0


def test_the_output_that_follows_the_yaw_control_is_found():
    t = np.arange(500) * 0.02
    yaw = 0.5 * np.sin(t)
    out = np.stack([1500 + 300 * np.cos(3 * t), rudder_pwm(yaw, 1000, 2000, 0.0, True),
                    np.full_like(t, 900.0)], axis=-1)
    k, r = output_following(out, t * 1e6, yaw, t * 1e6)
    assert k == 1 and r == pytest.approx(-1.0)
    assert output_following(out[:, [0, 2]], t * 1e6, yaw, t * 1e6) is None


# ------------------------------------------------------------ every generation, read
@pytest.mark.parametrize("gen", GENS)
@pytest.mark.parametrize("rudder", [None, "actuator_outputs"])
def test_identify_recovers_the_coefficients_with_only_full_throw(gens, flight, gen, rudder):
    cfg = ReadConfig(full_throw=FULL_THROW, topics={"rudder": rudder} if rudder else {})
    log = read_flightlog(gens[gen], config=cfg)
    want = {"1.11": "actuator_controls_0", "1.12": "actuator_controls_0",
            "current": "actuator_servos"}[gen] if rudder is None else rudder
    assert log.read.to_json()["roles"]["rudder"]["topic"] == want
    # the deflection read back is the simulator's, to float32 rounding of the PWM / control
    n = len(log.table)
    err = np.abs(log.table["delta_r"].to_numpy() - flight.measured.delta_r[:n])
    assert float(np.nanmax(err)) < 1e-6
    assert not np.isnan(log.table["delta_r"].to_numpy()).any()
    ident = identify(log)
    truth = flight.config.model
    assert ident.a_psi.value == pytest.approx(truth.a_psi, rel=0.02)
    assert ident.a_beta is not None
    assert ident.a_beta.value == pytest.approx(truth.a_beta, rel=0.05)


def test_each_generation_takes_its_own_topics(gens, flight):
    m = {g: read_flightlog(p, config=CFG).read.to_json() for g, p in gens.items()}
    assert [m[g]["roles"]["wind"]["topic"] for g in GENS] == ["wind_estimate", "wind", "wind"]
    assert m["1.12"]["roles"]["wind"]["how"].endswith("preferred over airspeed_wind)")
    assert m["1.11"]["roles"]["wind"]["type"] == "px4_msgs/msg/WindEstimate"
    assert [m[g]["roles"]["airspeed"]["topic"] for g in GENS] == [
        "airspeed", "airspeed_validated", "airspeed_validated"]
    assert any("sensor_combined.gyro_rad" in d for d in m["1.11"]["decoding"])
    assert any("vehicle_angular_velocity.xyz" in d for d in m["1.12"]["decoding"])
    assert m["1.11"]["px4"]["why"] == ("control[2]: the yaw command "
                                       "(ActuatorControls.INDEX_YAW), which the mixer sends "
                                       "to the rudder")
    assert "full_throw from [rudder] full_throw" in m["1.11"]["px4"]["surface"]
    # the measured yaw rate and airspeed of every generation are the simulator's
    for p in gens.values():
        tab = read_flightlog(p, config=CFG).table
        n = len(tab)
        assert float(np.max(np.abs(tab["r"].to_numpy() - flight.measured.r[:n]))) < 1e-5
        assert float(np.max(np.abs(tab["airspeed"].to_numpy() - flight.measured.airspeed[:n]))
                     ) < 1e-5


def test_mixer_era_pwm_is_mapped_by_the_logs_own_parameters(gens):
    px4 = read_flightlog(gens["1.11"], config=CFG.with_topics(rudder="actuator_outputs")
                         ).read.to_json()["px4"]
    assert px4["channel"] == 2 and px4["source"] == "data"
    assert "follows actuator_controls_0.control[2] (yaw) with r = -1.00000" in px4["why"]
    for name in ("PWM_MAIN_MIN3 = 1100", "PWM_MAIN_MAX3 = 1900", "PWM_MAIN_TRIM3 = 0.05",
                 "PWM_MAIN_REV3 = 1", "full_throw from [rudder] full_throw"):
        assert name in px4["surface"]
    px4 = read_flightlog(gens["1.12"], config=CFG.with_topics(rudder="actuator_outputs")
                         ).read.to_json()["px4"]
    assert "PWM_MAIN_MIN = 1000" in px4["surface"] and "PWM_MAIN_TRIM3 = -0.04" in px4["surface"]


def test_pwm_without_a_range_in_the_parameters_asks_for_scale(tmp_path, flight):
    params = {k: v for k, v in default_params().items() if "_MIN" not in k}
    p = tmp_path / "norange.ulg"
    p.write_bytes(ulog_bytes(ulog_columns(flight, FULL_THROW), params))
    with pytest.raises(LogError, match=r"raw output units \(PWM us\): set \[rudder\] "
                                       r"full_throw .* or scale and offset"):
        read_flightlog(p, config=CFG.with_topics(rudder="actuator_outputs"))
    info = runner.invoke(app, ["info", str(p), "--rudder-topic", "actuator_outputs"])
    assert "no PWM_MAIN_MIN4/MAX4" in info.output


def test_span_ignores_messages_stamped_zero_and_utc_comes_from_the_gps(gens, flight):
    for g in ("1.11", "1.12"):
        s = summarize(gens[g])
        assert s.duration == pytest.approx(flight.measured.t[-1])  # not boot + flight
        assert s.start_ns == 20_000_000_000
        assert any("parameter_update 1" in n for n in s.notes)
    utc = read_flightlog(gens["1.12"], config=CFG).read.to_json()["px4"]["utc"]
    assert utc["offset_us"] == UTC_AT_BOOT_US and utc["topic"] == "vehicle_gps_position"
    assert utc["start"] == "2021-06-15T10:00:20.000000Z"  # boot 20 s
    doc = json.loads(runner.invoke(app, ["info", str(gens["1.12"]), "--json"]).output)
    assert doc["start_utc"] == "2021-06-15T10:00:20.000000Z"
    assert doc["duration_s"] == pytest.approx(flight.measured.t[-1])
    assert read_flightlog(gens["1.11"], config=CFG).read.to_json()["px4"]["utc"] is None


def test_every_leg_from_the_log_mission_or_the_waypoints_file(gens, flight, tmp_path):
    expected = [(a.index, b.index) for a, b in zip(flight.passes[:-1], flight.passes[1:],
                                                   strict=True)]
    # 1.12: the waypoints are the position_setpoint_triplet's (start, then each target)
    log = read_flightlog(gens["1.12"], config=CFG)
    assert log.read.to_json()["roles"]["waypoints"]["topic"] == "position_setpoint_triplet"
    wp = flight.waypoints
    n = len(log.waypoints)
    assert float(np.max(np.abs(log.waypoints - wp[:n]))) < 0.01
    legs = cut_legs(log).legs
    assert [(lg.waypoint_from, lg.waypoint_to) for lg in legs] == expected
    # 1.11 logs no mission: analyze with --waypoints
    old = read_flightlog(gens["1.11"], config=CFG)
    assert old.waypoints.shape == (0, 2)
    assert [(lg.waypoint_from, lg.waypoint_to) for lg in cut_legs(old, wp).legs] == expected
    csv = tmp_path / "wp.csv"
    csv.write_text("north,east\n" + "".join(f"{a},{b}\n" for a, b in wp))
    cfg = tmp_path / "c.toml"
    cfg.write_text(f"[rudder]\nfull_throw = {FULL_THROW}\n")
    res = runner.invoke(app, ["analyze", str(gens["1.11"]), "--config", str(cfg),
                              "--waypoints", str(csv), "--out", str(tmp_path / "out"),
                              "--no-rigorous", "--no-dubins", "--no-recording"])
    assert res.exit_code == 0, res.output
    got = json.loads((tmp_path / "out" / "legs.json").read_text())
    assert [(lg["waypoint_from"], lg["waypoint_to"]) for lg in got] == expected


def test_simulate_writes_the_generation_asked_for(tmp_path):
    p = tmp_path / "old.ulg"
    res = runner.invoke(app, ["simulate", "--out", str(p), "--px4-generation", "1.11",
                              "--duration", "6"])
    assert res.exit_code == 0, res.output
    assert "PX4 1.11 topics; read it with [rudder] full_throw = 0.4375" in res.output
    doc = json.loads(runner.invoke(app, ["info", str(p), "--json"]).output)
    topics = {t["topic"] for t in doc["topics"]}
    assert {"wind_estimate", "actuator_controls_0", "actuator_outputs", "sensor_combined",
            "airspeed"} <= topics and "actuator_servos" not in topics
    bad = runner.invoke(app, ["simulate", "--out", str(tmp_path / "x.mcap"),
                              "--px4-generation", "1.11", "--duration", "2"])
    assert bad.exit_code == 2 and "applies to --format ulg only" in bad.output


# ------------------------------------------------------------- pyulog's sample logs
REALDATA = os.environ.get("STTLOG_REALDATA")
PYULOG = Path(REALDATA) / "pyulog" if REALDATA else None
SAMPLES = sorted(PYULOG.glob("*.ulg")) if PYULOG is not None and PYULOG.is_dir() else []


@pytest.mark.skipif(not SAMPLES, reason="pyulog's sample logs are not shipped: set "
                    "STTLOG_REALDATA to a folder with pyulog/*.ulg (PX4/pyulog test/*.ulg)")
@pytest.mark.parametrize("path", SAMPLES, ids=[p.name for p in SAMPLES])
def test_pyulog_samples_open_with_the_span_of_their_real_samples(path):
    from pyulog import ULog

    u = ULog(str(path))  # pyulog itself: the first and last non-zero timestamps
    lo = min(int(d.data["timestamp"][d.data["timestamp"] > 0].min()) for d in u.data_list
             if (d.data["timestamp"] > 0).any())
    hi = max(int(d.data["timestamp"].max()) for d in u.data_list)
    s = summarize(path)
    assert s.start_ns == lo * 1000 and s.end_ns == hi * 1000
    res = runner.invoke(app, ["info", str(path), "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.output)
    assert doc["duration_s"] == pytest.approx((hi - lo) / 1e6)
    assert doc["roles"]["pose"]["topic"] == "vehicle_local_position+vehicle_attitude"


@pytest.mark.skipif(PYULOG is None or not (PYULOG / "sample_log_small.ulg").is_file(),
                    reason="pyulog's sample_log_small.ulg (a PX4 1.11.2 VTOL flight) is not "
                    "shipped: set STTLOG_REALDATA to a folder with pyulog/sample_log_small.ulg")
def test_pyulog_px4_1_11_sample_gives_every_role():
    assert PYULOG is not None
    doc = json.loads(runner.invoke(app, ["info", str(PYULOG / "sample_log_small.ulg"),
                                         "--json"]).output)
    roles = {r: v["topic"] for r, v in doc["roles"].items()}
    assert roles == {"pose": "vehicle_local_position+vehicle_attitude",
                     "velocity": "vehicle_local_position+vehicle_attitude",
                     "wind": "wind_estimate", "rudder": "actuator_controls_1",
                     "airspeed": "airspeed_validated", "waypoints": "position_setpoint_triplet"}
    assert doc["start_utc"].startswith("2021-04-21T06:")
