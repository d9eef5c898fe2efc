"""Known stacks from the topic set (MAVROS, px4_ros_com, REP-105), their preferred topics,
and the errors and problems that name the fix."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from sttlog.cli import app
from sttlog.errors import LogError
from sttlog.io.config import ReadConfig
from sttlog.io.roles import choose_roles, role_problems
from sttlog.io.ros.stacks import recognize, stack_defaults
from sttlog.io.summary import ChannelInfo, LogSummary
from sttlog.sim import SimConfig, simulate
from sttlog.sim.mavros_out import TOPICS, topic_name, write_mavros_bag

runner = CliRunner()


def _summary(topics: dict[str, str], fmt: str = "db3") -> LogSummary:
    chans = tuple(ChannelInfo(t, typ, 10, 1.0) for t, typ in sorted(topics.items()))
    return LogSummary(files=(Path("x"),), channels=chans, start_ns=0, end_ns=10**9,
                      compression=("none",), truncated=(), notes=(), fmt=fmt)


def _mavros(ns: str = "/mavros", skip: tuple[str, ...] = ()) -> dict[str, str]:
    return {topic_name(k, ns): typ for k, (_, typ) in TOPICS.items() if k not in skip}


def test_mavros_is_recognized_with_its_namespace_and_preferences():
    s = _summary(_mavros("/uav1/mavros"))
    st = recognize(s)
    assert st is not None and st.name == "MAVROS" and st.namespace == "/uav1/mavros"
    assert st.preferred["pose"] == "/uav1/mavros/local_position/odom"
    assert "velocity" not in st.preferred and "yaw_rate" not in st.preferred  # odom has both
    assert st.preferred["rudder"] == "/uav1/mavros/target_actuator_control"
    assert "global" not in st.preferred  # home is there
    pwm = recognize(s, ReadConfig(pwm_min=1100, pwm_max=1900, pwm_trim=1500))
    assert pwm is not None and pwm.preferred["rudder"] == "/uav1/mavros/rc/out"


def test_without_odom_mavros_takes_pose_velocity_local_and_the_imu():
    s = _summary(_mavros(skip=("odom", "home")))
    cfg, _, st = stack_defaults(s, ReadConfig())
    assert st is not None
    assert cfg.topics["pose"] == "/mavros/local_position/pose"
    assert cfg.topics["velocity"] == "/mavros/local_position/velocity_local"
    assert cfg.topics["yaw_rate"] == "/mavros/imu/data"
    assert cfg.topics["global"] == "/mavros/global_position/global"
    roles = choose_roles(s, cfg)
    assert {r: c.topic for r, c in roles.items()}["yaw_rate"] == "/mavros/imu/data"
    assert "home" not in roles


def test_a_flag_keeps_its_topic_over_the_stack():
    s = _summary(_mavros())
    cfg, done, _ = stack_defaults(s, ReadConfig(topics={"pose": "/mavros/local_position/pose"}))
    assert cfg.topics["pose"] == "/mavros/local_position/pose" and "pose" not in done
    # the flagged pose has no twist: the stack adds the velocity and yaw rate topics
    assert cfg.topics["velocity"] == "/mavros/local_position/velocity_local"


def test_two_mavros_vehicles_prefer_nothing():
    s = _summary({**_mavros("/uav1/mavros"), **_mavros("/uav2/mavros")})
    st = recognize(s)
    assert st is not None and st.preferred == {} and "several MAVROS namespaces" in st.why
    with pytest.raises(LogError, match="candidate topics for the pose role"):
        choose_roles(s, stack_defaults(s, ReadConfig())[0])


def test_px4_ros_com_both_generations_and_rep105():
    s = _summary({"/fmu/out/vehicle_odometry": "px4_msgs/msg/VehicleOdometry",
                  "/fmu/out/wind": "px4_msgs/msg/Wind",
                  "/fmu/out/actuator_servos_v1": "px4_msgs/msg/ActuatorServos",
                  "/fmu/out/vehicle_status_v1": "px4_msgs/msg/VehicleStatus"})
    st = recognize(s)
    assert st is not None and st.name == "px4_ros_com / uXRCE-DDS"
    assert st.preferred == {"pose": "/fmu/out/vehicle_odometry", "wind": "/fmu/out/wind",
                            "rudder": "/fmu/out/actuator_servos_v1"}
    old = recognize(_summary({"/fmu/vehicle_odometry/out": "px4_msgs/msg/VehicleOdometry"}))
    assert old is not None and old.preferred["pose"] == "/fmu/vehicle_odometry/out"
    rep = recognize(_summary({"/odom": "nav_msgs/msg/Odometry",
                              "/odometry/filtered": "nav_msgs/msg/Odometry",
                              "/tf": "tf2_msgs/msg/TFMessage"}))
    assert rep is not None and rep.name.startswith("REP-105")
    assert rep.preferred == {"pose": "/odometry/filtered"}
    assert recognize(_summary({"/odom": "nav_msgs/msg/Odometry"})) is None


def test_an_unsupported_rudder_type_lists_types_and_the_array_setting():
    s = _summary(_mavros())
    with pytest.raises(LogError, match=r"\[topics\] rudder = \"/mavros/vfr_hud\" is "
                                       r"mavros_msgs/msg/VfrHud, which cannot give the rudder "
                                       r"role; supported: "
                                       r".*RCOut.*array type.*\[rudder\] servo_index"):
        choose_roles(s, stack_defaults(s, ReadConfig(topics={"rudder": "/mavros/vfr_hud"}))[0])


def test_problems_before_reading():
    s = _summary(_mavros(skip=("wind", "vfr", "mission", "home", "global")))
    roles = choose_roles(s, stack_defaults(s, ReadConfig())[0])
    probs = role_problems(s, roles, ReadConfig(servo_index=2))
    text = "\n".join(probs)
    assert "set [rudder] full_throw" in text  # a normalized command without its mapping
    assert "no wind topic" in text and "[topics] wind" in text
    assert "no airspeed topic and no wind topic" in text and "airspeed coefficient" in text
    assert "--" not in text  # the library names settings, not the command line's flags
    assert "no waypoints topic" in text
    assert role_problems(s, roles, ReadConfig(servo_index=2, full_throw=0.4))[0].startswith(
        "analyze: no wind")


def test_info_on_a_mavros_bag_without_wind_or_airspeed(tmp_path):
    sim = simulate(SimConfig(seed=1, duration=4.0))
    bag = write_mavros_bag(sim, tmp_path / "a.bag", only=("odom", "rc_out", "state"))
    conf = tmp_path / "c.toml"
    conf.write_text("[rudder]\nservo_index = 3\nfull_throw = 0.4\n")
    res = runner.invoke(app, ["info", str(bag), "--config", str(conf), "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.output)
    assert doc["stack"]["name"] == "MAVROS" and doc["types"]["store"] is None
    probs = doc["problems"]
    assert any("pwm_min, pwm_max and pwm_trim" in p for p in probs)  # rc/out is PWM
    assert any("no airspeed topic and no wind topic" in p for p in probs)
