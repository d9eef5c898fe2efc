"""MAVROS recordings (ROS 1 bag, ROS 2 Humble sqlite3 without definitions, ROS 2 MCAP) read
with no role flags: the same FlightLog from each, the simulation's truth recovered."""

from __future__ import annotations

import json
import math
import sqlite3
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from fmt_helpers import db3_file
from typer.testing import CliRunner

from sttlog.analysis.pipeline import AnalyzeOptions, analyze
from sttlog.cli import app
from sttlog.identify import identify
from sttlog.io import read_flightlog
from sttlog.io.config import ReadConfig, config_from_dict
from sttlog.sim import SimConfig, simulate
from sttlog.sim.mavros_out import (
    FULL_THROW,
    RUDDER_CONFIG,
    SERVO,
    write_mavros_bag,
    write_mavros_db3,
    write_mavros_mcap,
)

runner = CliRunner()
RC, ACT = "/mavros/rc/out", "/mavros/target_actuator_control"


def _toml(path: Path, rudder: dict) -> Path:
    path.write_text("[rudder]\n" + "".join(f"{k} = {v}\n" for k, v in rudder.items()))
    return path


def _sim(rate: float = 25.0, **kw: object):
    return simulate(SimConfig(seed=11, rate_hz=rate, sim_hz=rate * math.ceil(200 / rate),
                              wind_rate_hz=5.0, **kw))  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def flight():
    """A 40 s flight at 25 Hz (MAVROS' local position rate is 30-50 Hz; 25 keeps it quick)."""
    return _sim(duration=40.0)


@pytest.fixture(scope="module")
def mavros(flight, tmp_path_factory) -> dict[str, Path]:
    """The flight as MAVROS records it in the three formats, plus the two rudder configs."""
    d = tmp_path_factory.mktemp("mavros")
    return {
        "bag": write_mavros_bag(flight, d / "flight.bag"),
        "db3": write_mavros_db3(flight, d / "flight_db3"),
        "mcap": write_mavros_mcap(flight, d / "flight.mcap"),
        "rc": _toml(d / "rc.toml", RUDDER_CONFIG["rc/out"]),
        "act": _toml(d / "act.toml", RUDDER_CONFIG["target_actuator_control"]),
    }


def _cfg(rudder: str) -> ReadConfig:
    return config_from_dict({"rudder": RUDDER_CONFIG[rudder]})


@pytest.fixture(scope="module")
def read_rc(mavros) -> dict[str, object]:
    """fmt -> FlightLog read with the rc/out mapping (no warning may be raised)."""
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for fmt in ("bag", "db3", "mcap"):
            out[fmt] = read_flightlog(mavros[fmt], config=_cfg("rc/out"))
    return out


def test_the_db3_is_a_humble_bag_without_definitions(mavros):
    """As Humble's rosbag2 writes it: sqlite schema 3 with ros_distro, no
    message_definitions, a version 5 metadata.yaml without ros_distro or type hashes; plain
    rosbags refuses it with its API advice (the failure sttlog had)."""
    from rosbags.highlevel import AnyReader, AnyReaderError

    folder = mavros["db3"]
    con = sqlite3.connect(db3_file(folder))
    tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type='table'")}
    assert tables == {"schema", "metadata", "topics", "messages"}
    assert con.execute("SELECT schema_version, ros_distro FROM schema").fetchall() == [
        (3, "humble")]
    con.close()
    meta = yaml.safe_load((folder / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 5 and "ros_distro" not in meta
    assert all("type_description_hash" not in t["topic_metadata"]
               for t in meta["topics_with_message_count"])
    with pytest.raises(AnyReaderError, match="no type definitions"), AnyReader([folder]):
        pass


def test_info_says_which_types_and_stack(mavros):
    res = runner.invoke(app, ["info", str(mavros["db3"]), "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.output)
    types = doc["types"]
    assert types["store"] == "ros2_humble"
    assert types["distro_from"] == "ros_distro 'humble' from the .db3 schema table"
    assert types["sources"]["mavros_msgs/msg/VfrHud"] == "sttlog's mavros_msgs 2.12.0"
    assert types["sources"]["nav_msgs/msg/Odometry"] == "typestore ros2_humble"
    assert types["unresolved"] == []
    assert doc["stack"]["name"] == "MAVROS" and doc["stack"]["namespace"] == "/mavros"
    roles = {r: v["topic"] for r, v in doc["roles"].items()}
    assert roles == {
        "pose": "/mavros/local_position/odom", "velocity": "/mavros/local_position/odom",
        "wind": "/mavros/wind_estimation", "rudder": ACT, "airspeed": "/mavros/vfr_hud",
        "waypoints": "/mavros/mission/waypoints", "home": "/mavros/home_position/home"}
    # without a rudder mapping, info says what identify would stop on
    assert len(doc["problems"]) == 1 and "[rudder] servo_index" in doc["problems"][0]
    text = runner.invoke(app, ["info", str(mavros["db3"])]).output
    assert "types     typestore ros2_humble (ros_distro 'humble' from the .db3 schema" in text
    assert "stack     MAVROS (" in text


def test_info_has_no_problem_once_the_rudder_is_mapped(mavros):
    for conf, rudder in (("act", ACT), ("rc", RC)):
        res = runner.invoke(app, ["info", str(mavros["bag"]), "--config", str(mavros[conf]),
                                  "--json"])
        doc = json.loads(res.output)
        assert doc["problems"] == [], doc["problems"]
        # a PWM range in the config makes the stack prefer rc/out
        assert doc["roles"]["rudder"]["topic"] == rudder


def test_every_format_gives_the_same_flightlog(read_rc):
    ref = read_rc["bag"]
    for fmt in ("db3", "mcap"):
        pd.testing.assert_frame_equal(read_rc[fmt].table, ref.table, check_exact=True)
        np.testing.assert_array_equal(read_rc[fmt].waypoints, ref.waypoints)
    assert read_rc["db3"].read.to_json()["stack"]["name"] == "MAVROS"
    assert read_rc["db3"].read.to_json()["roles"]["pose"]["how"] == "detected (MAVROS topic)"


def test_the_flightlog_is_the_simulated_flight(read_rc, flight):
    log, me = read_rc["db3"], flight.measured
    tab = log.table
    n = min(len(tab), len(me.t))
    np.testing.assert_allclose(tab["x"][:n], me.x[:n], atol=1e-9)
    np.testing.assert_allclose(tab["y"][:n], me.y[:n], atol=1e-9)
    np.testing.assert_allclose(tab["psi"][:n], me.psi[:n], atol=1e-9)
    np.testing.assert_allclose(tab["r"][:n], me.r[:n], atol=1e-9)  # odom twist, body FLU
    # rc/out: PWM rounded to 1 us; one us is at most FULL_THROW / 380 rad (the short side)
    step = FULL_THROW / min(SERVO.max_us - SERVO.trim_us, SERVO.trim_us - SERVO.min_us)
    assert np.max(np.abs(tab["delta_r"][:n] - me.delta_r[:n])) <= 0.5 * step + 1e-12
    every = flight.config.wind_every  # vfr_hud airspeed (float32) at the wind rate
    np.testing.assert_allclose(tab["airspeed"][:n:every], me.airspeed[:n:every], rtol=1e-6)
    np.testing.assert_allclose(tab["wx"][:n:every], me.wx[:n:every], atol=1e-9)


def test_the_mission_is_read_through_the_home_position(read_rc, flight):
    log = read_rc["bag"]
    # lat/lon about home (home is not the local origin: 7 m south, 12 m east of it)
    np.testing.assert_allclose(log.waypoints, flight.waypoints, atol=1e-6)
    notes = " ".join(log.read.to_json()["roles"]["waypoints"]["notes"])
    assert "commands [20, 22]" in notes and "home position" in notes


def test_the_mission_without_home_is_tied_by_the_fixes(flight, tmp_path):
    """No home_position topic: NavSatFix paired with the pose; the tangent planes about the
    first fix and about home differ by a few mm over the 1 km mission."""
    p = write_mavros_bag(flight, tmp_path / "nohome.bag",
                         only=("odom", "rc_out", "wind", "vfr", "mission", "global"))
    log = read_flightlog(p, config=_cfg("rc/out"))
    assert "home" not in log.read.to_json()["roles"]
    assert log.read.to_json()["roles"]["global"]["topic"] == "/mavros/global_position/global"
    np.testing.assert_allclose(log.waypoints, flight.waypoints, atol=0.02)


@pytest.mark.parametrize(("fmt", "rudder"), [("bag", "rc/out"),
                                             ("mcap", "target_actuator_control")])
def test_identify_recovers_the_coefficients(mavros, flight, tmp_path, fmt, rudder):
    """As a user runs it: the rudder topic and its [rudder] mapping, nothing else."""
    conf = mavros["rc" if rudder == "rc/out" else "act"]
    res = runner.invoke(app, ["identify", str(mavros[fmt]), "--rudder-topic",
                              f"/mavros/{rudder}", "--config", str(conf), "--out",
                              str(tmp_path)])
    assert res.exit_code == 0, res.output
    coef = json.loads((tmp_path / "coefficients.json").read_text())
    m = flight.config.model
    assert coef["a_psi"]["value"] == pytest.approx(m.a_psi, rel=0.02)
    assert coef["a_beta"]["value"] == pytest.approx(m.a_beta, rel=0.05)


@pytest.mark.parametrize(("fmt", "rudder"), [("db3", "rc/out"),
                                             ("db3", "target_actuator_control"),
                                             ("bag", "target_actuator_control")])
def test_identify_from_each_rudder_and_format(mavros, flight, fmt, rudder):
    log = read_flightlog(mavros[fmt], config=_cfg(rudder).with_topics(rudder=f"/mavros/{rudder}"))
    assert log.read.to_json()["roles"]["rudder"]["topic"] == f"/mavros/{rudder}"
    ident = identify(log)
    m = flight.config.model
    assert ident.a_psi.value == pytest.approx(m.a_psi, rel=0.02)
    assert ident.a_beta is not None
    assert ident.a_beta.value == pytest.approx(m.a_beta, rel=0.05)


def test_analyze_gives_every_leg_of_the_mission_from_the_bag(tmp_path):
    """A short square mission read with the rudder mapping only (no role flag) and analyzed
    (the library's analyze: the CLI adds the report, timed elsewhere)."""
    wp = ((0.0, 0.0), (250.0, 0.0), (250.0, 250.0), (0.0, 250.0), (0.0, 0.0))
    sim = _sim(waypoints=wp)
    bag = write_mavros_bag(sim, tmp_path / "square.bag",
                           only=("odom", "wind", "vfr", "rc_out", "mission", "home"))
    log = read_flightlog(bag, config=_cfg("rc/out"))
    assert {r: v["how"] for r, v in log.read.to_json()["roles"].items()}["rudder"] == \
        "detected (MAVROS topic)"
    result = analyze(log, AnalyzeOptions(rigorous=False, dubins=False))
    legs = [r.leg for r in result.results]
    assert [(lg.waypoint_from, lg.waypoint_to) for lg in legs] == [
        (a.index, b.index) for a, b in zip(sim.passes[:-1], sim.passes[1:], strict=True)]
    assert len(legs) == len(wp) - 1
    np.testing.assert_allclose(result.cut.waypoints, np.asarray(wp), atol=1e-6)
    assert result.model.a_psi == pytest.approx(sim.config.model.a_psi, rel=0.02)


def test_a_pose_without_twist_takes_velocity_local_and_the_imu_rate(mavros, flight):
    """--pose-topic local_position/pose: the stack adds velocity_local (ENU although its
    frame_id is base_link, as MAVROS writes it) and the IMU's yaw rate (body rates rotated
    by the orientation)."""
    log = read_flightlog(mavros["bag"], config=_cfg("target_actuator_control"),
                         pose_topic="/mavros/local_position/pose")
    roles = log.read.to_json()["roles"]
    assert roles["velocity"]["topic"] == "/mavros/local_position/velocity_local"
    assert roles["yaw_rate"]["topic"] == "/mavros/imu/data"
    assert not any(d.startswith(("r:", "vx")) for d in log.read.to_json()["derived"])
    me, tab = flight.measured, log.table
    n = min(len(tab), len(me.t))
    np.testing.assert_allclose(tab["vx"][:n], me.vx[:n], atol=1e-9)
    np.testing.assert_allclose(tab["vy"][:n], me.vy[:n], atol=1e-9)
    np.testing.assert_allclose(tab["r"][:n], me.r[:n], atol=1e-9)
