"""Role detection: schema names, name hints, overrides, config file, clear errors."""

from __future__ import annotations

import pytest
from mcap_bags import header, odometry, pose_stamped, rudder, times, wind_vec, write_bag

from sttlog.errors import InputError, LogError
from sttlog.io import ReadConfig, load_config, read_flightlog

TS = times(20)


def test_two_pose_candidates_is_an_error_listing_them_and_the_setting(tmp_path):
    p = write_bag(tmp_path / "a.mcap", {
        "/odom": ("nav_msgs/msg/Odometry", odometry(TS)),
        "/odom_fused": ("nav_msgs/msg/Odometry", odometry(TS)),
        "/rudder": ("std_msgs/msg/Float64", rudder(TS))})
    with pytest.raises(LogError, match=r"2 candidate topics for the pose role: /odom "
                                       r"\(nav_msgs/msg/Odometry\), /odom_fused .*"
                                       r"\[topics\] pose = \"...\" in the config") as err:
        read_flightlog(p)
    assert err.value.settings == ("topics.pose",)
    log = read_flightlog(p, pose_topic="/odom_fused")
    pose = log.read.role("pose")
    assert (pose.topic, pose.how) == ("/odom_fused", "flag/config")


def test_name_hint_breaks_a_tie(tmp_path):
    p = write_bag(tmp_path / "a.mcap", {
        "/odom": ("nav_msgs/msg/Odometry", odometry(TS)),
        "/mag": ("geometry_msgs/msg/Vector3Stamped", wind_vec(TS)),
        "/wind": ("geometry_msgs/msg/Vector3Stamped", wind_vec(TS)),
        "/rudder": ("std_msgs/msg/Float64", rudder(TS))})
    assert read_flightlog(p).read.role("wind").topic == "/wind"


def test_missing_pose_names_the_role_and_lists_topics(tmp_path):
    p = write_bag(tmp_path / "a.mcap", {"/rudder": ("std_msgs/msg/Float64", rudder(TS))})
    with pytest.raises(LogError, match=r"no topic for the required pose role .*topics seen: "
                                       r"/rudder \(std_msgs/msg/Float64\).*\[topics\] pose"
                                       ) as err:
        read_flightlog(p)
    assert err.value.setting == "topics.pose"


def test_generic_float_needs_a_name_hint(tmp_path):
    p = write_bag(tmp_path / "a.mcap", {
        "/odom": ("nav_msgs/msg/Odometry", odometry(TS)),
        "/battery_voltage": ("std_msgs/msg/Float64", rudder(TS))})
    with pytest.raises(LogError, match=r"required rudder role .*name hint"):
        read_flightlog(p)
    log = read_flightlog(p, rudder_topic="/battery_voltage")
    assert log.read.role("rudder").topic == "/battery_voltage"


def test_px4_log_without_servo_outputs_says_so(tmp_path):
    us = [{"timestamp": i, "timestamp_sample": i, "windspeed_north": 0.0,
           "windspeed_east": 0.0, "variance_north": 0.0, "variance_east": 0.0,
           "tas_innov": 0.0, "tas_innov_var": 0.0, "beta_innov": 0.0, "beta_innov_var": 0.0}
          for i in range(len(TS))]
    p = write_bag(tmp_path / "px4.mcap", {
        "/pose": ("geometry_msgs/msg/PoseStamped", pose_stamped(TS)),
        "/fmu/out/wind": ("px4_msgs/msg/Wind", list(zip(TS, us, strict=True)))})
    with pytest.raises(LogError, match=r"this PX4 log has no servo outputs.*actuator_servos"):
        read_flightlog(p)


def test_bad_overrides(tmp_path):
    p = write_bag(tmp_path / "a.mcap", {
        "/odom": ("nav_msgs/msg/Odometry", odometry(TS)),
        "/rudder": ("std_msgs/msg/Float64", rudder(TS))})
    with pytest.raises(LogError, match=r"\[topics\] wind = \"/nope\": no such topic .*"
                                       r"topics: /odom") as err:
        read_flightlog(p, wind_topic="/nope")
    assert err.value.settings == ("topics.wind",)
    with pytest.raises(LogError, match=r"\[topics\] wind = \"/rudder\" is "
                                       r"std_msgs/msg/Float64, which cannot give the wind role; "
                                       r"supported: geometry_msgs"):
        read_flightlog(p, wind_topic="/rudder")


def test_body_frame_twist_is_refused_with_advice(tmp_path):
    tw = [(ns, {"header": header(ns, "base_link"),
                "twist": {"linear": {"x": 1.0, "y": 0.0, "z": 0.0},
                          "angular": {"x": 0.0, "y": 0.0, "z": 0.0}}}) for ns in TS]
    p = write_bag(tmp_path / "a.mcap", {
        "/pose": ("geometry_msgs/msg/PoseStamped", pose_stamped(TS)),
        "/velocity": ("geometry_msgs/msg/TwistStamped", tw),
        "/rudder": ("std_msgs/msg/Float64", rudder(TS))})
    with pytest.raises(LogError, match=r"body frame 'base_link'.*world frame only"):
        read_flightlog(p)


def test_config_file_picks_topics_and_scales_the_rudder(tmp_path):
    p = write_bag(tmp_path / "a.mcap", {
        "/odom": ("nav_msgs/msg/Odometry", odometry(TS)),
        "/odom2": ("nav_msgs/msg/Odometry", odometry(TS)),
        "/surface_cmd": ("std_msgs/msg/Float64", rudder(TS))})
    cfg_path = tmp_path / "sttlog.toml"
    cfg_path.write_text('[topics]\npose = "/odom2"\nrudder = "/surface_cmd"\n'
                        '[rudder]\nscale = 2.0\noffset = 0.01\n[timebase]\nrate_hz = 5.0\n')
    cfg = load_config(cfg_path)
    log = read_flightlog(p, config=cfg)
    assert log.read.role("pose").topic == "/odom2"
    assert log.read.time_base.rate_hz == pytest.approx(5.0)
    assert len(log.table) == 10  # 1.9 s at 5 Hz
    row = log.table.iloc[3]  # t = 0.6 s
    assert row["delta_r"] == pytest.approx(2.0 * 0.1 * __import__("math").sin(0.6) + 0.01)
    # a flag beats the config file
    assert read_flightlog(p, config=cfg, pose_topic="/odom").read.role("pose").topic \
        == "/odom"


@pytest.mark.parametrize(("text", "match"), [
    ("[topic]\npose = '/a'\n", r"unknown section \[topic\]"),
    ("[topics]\nheading = '/a'\n", "unknown key 'heading' in \\[topics\\]"),
    ("[frames]\nworld = 'nwu'\n", "frames.world must be auto, enu or ned"),
    ("[timebase]\nrate_hz = -1\n",
     r"timebase\.rate_hz must be a number with 0\.1 <= value <= 1000 Hz, got -1"),
    ("[topics\n", "not valid TOML"),
])
def test_config_file_errors(tmp_path, text, match):
    f = tmp_path / "c.toml"
    f.write_text(text)
    with pytest.raises(InputError, match=match):
        load_config(f)


def test_missing_config_file(tmp_path):
    with pytest.raises(InputError, match=r"config file .* does not exist"):
        load_config(tmp_path / "none.toml")
    with pytest.raises(InputError, match="unknown role"):
        ReadConfig(topics={"heading": "/x"})
