"""Every supported message type is decoded and converted right (both engines)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from mcap_bags import (
    PSI,
    T0,
    enu_quat,
    header,
    odometry,
    path_msg,
    pose_stamped,
    rudder,
    times,
    truth,
    wind_vec,
    write_bag,
)

from sttlog import frames
from sttlog.errors import LogError
from sttlog.io import ReadConfig, read_flightlog
from sttlog.io.readinfo import Derived

ENGINES = ["rerun", "mcap_ros2"]
TS = times(40)  # 10 Hz, 3.9 s
T = (np.asarray(TS) - T0) / 1e9


def check(log, cols, atol=1e-6):
    ref = truth(log.table["t"].to_numpy())
    for c in cols:
        np.testing.assert_allclose(log.table[c], ref[c], atol=atol, err_msg=c)


def base(**extra):
    topics = {"/rudder": ("std_msgs/msg/Float64", rudder(TS))}
    topics.update(extra)
    return topics


@pytest.mark.parametrize("engine", ENGINES)
def test_odometry_pose_twist_and_yaw_rate(tmp_path, engine):
    p = write_bag(tmp_path / "a.mcap", base(**{"/odom": ("nav_msgs/msg/Odometry",
                                                         odometry(TS, yaw_rate=0.2))}))
    log = read_flightlog(p, engine=engine)
    check(log, ["x", "y", "psi", "vx", "vy", "delta_r"])
    # yaw rate: ENU +z at -0.2 rad/s (clockwise) is psi_dot = +0.2, whatever the attitude
    np.testing.assert_allclose(log.table["r"], 0.2, atol=1e-9)
    assert log.read.role("velocity").topic == "/odom"
    assert np.isnan(log.table["wx"]).all()


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("typ", ["geometry_msgs/msg/PoseStamped",
                                 "geometry_msgs/msg/PoseWithCovarianceStamped"])
def test_pose_stamped_types_with_differentiated_velocity(tmp_path, engine, typ):
    msgs = pose_stamped(TS, with_cov=typ.endswith("CovarianceStamped"))
    p = write_bag(tmp_path / "b.mcap", base(**{"/pose": (typ, msgs)}))
    log = read_flightlog(p, engine=engine)
    check(log, ["x", "y", "psi", "vx", "vy"])
    np.testing.assert_allclose(log.table["r"], 0.0, atol=1e-9)
    assert Derived.VELOCITY_DIFFERENTIATED in log.read.derived
    assert Derived.YAW_RATE_DERIVED in log.read.derived


@pytest.mark.parametrize("engine", ENGINES)
def test_twist_stamped_velocity_and_wind_types(tmp_path, engine):
    tw = [(ns, {"header": header(ns), "twist": {"linear": {"x": 2.0, "y": 3.0, "z": 0.0},
                                               "angular": {"x": 0.0, "y": 0.0, "z": 0.0}}})
          for ns in TS]
    wind = [(ns, {"header": header(ns), "twist": {
        "twist": {"linear": {"x": -0.5, "y": 1.5, "z": 0.0},
                  "angular": {"x": 0.0, "y": 0.0, "z": 0.0}}, "covariance": [0.0] * 36}})
        for ns in TS]
    p = write_bag(tmp_path / "c.mcap", base(**{
        "/pose": ("geometry_msgs/msg/PoseStamped", pose_stamped(TS)),
        "/local_position/velocity": ("geometry_msgs/msg/TwistStamped", tw),
        "/wind_estimation": ("geometry_msgs/msg/TwistWithCovarianceStamped", wind),
    }))
    log = read_flightlog(p, engine=engine)
    check(log, ["vx", "vy", "wx", "wy"])
    assert log.read.role("velocity").topic == "/local_position/velocity"
    assert log.read.role("wind").topic == "/wind_estimation"
    # airspeed from |ground velocity - wind| = |(3, 2) - (1.5, -0.5)|
    np.testing.assert_allclose(log.table["airspeed"], math.hypot(1.5, 2.5), atol=1e-9)


@pytest.mark.parametrize("engine", ENGINES)
def test_wind_twist_stamped_and_vector3(tmp_path, engine):
    tw = [(ns, {"header": header(ns), "twist": {"linear": {"x": -0.5, "y": 1.5, "z": 0.0},
                                               "angular": {"x": 0.0, "y": 0.0, "z": 0.0}}})
          for ns in TS]
    p = write_bag(tmp_path / "d.mcap", base(**{
        "/odom": ("nav_msgs/msg/Odometry", odometry(TS)),
        "/mavros/wind_estimation": ("geometry_msgs/msg/TwistStamped", tw),
    }))
    check(read_flightlog(p, engine=engine), ["wx", "wy"])
    p = write_bag(tmp_path / "e.mcap", base(**{
        "/odom": ("nav_msgs/msg/Odometry", odometry(TS)),
        "/estimate": ("geometry_msgs/msg/Vector3Stamped", wind_vec(TS)),
    }))
    check(read_flightlog(p, engine=engine), ["wx", "wy"])


def px4_odom(ts, new_gen=True, body_velocity=True):
    q = [math.cos(PSI / 2), 0.0, 0.0, math.sin(PSI / 2)]  # (w, x, y, z): yaw = psi in NED
    q_xyzw = frames.wxyz_to_xyzw(q)
    v_ned = np.array([3.0, 2.0, 0.0])
    v = frames.world_to_body(q_xyzw, v_ned) if body_velocity else v_ned
    w_body = frames.world_to_body(q_xyzw, [0.0, 0.0, 0.3])  # NED +z (down) = clockwise
    for ns in ts:
        t = (ns - T0) / 1e9
        us = 5_000_000 + round(t * 1e6)  # since boot
        pos = [20 + 3 * t, 10 + 2 * t, -50.0]
        if new_gen:
            yield ns + 3_000_000, {  # logged 3 ms after the sample
                "timestamp": us, "timestamp_sample": us, "pose_frame": 1, "position": pos,
                "q": q, "velocity_frame": 3 if body_velocity else 1, "velocity": list(v),
                "angular_velocity": list(w_body), "position_variance": [0.0] * 3,
                "orientation_variance": [0.0] * 3, "velocity_variance": [0.0] * 3,
                "reset_counter": 0, "quality": 0}
        else:
            yield ns + 3_000_000, {
                "timestamp": us, "timestamp_sample": us, "local_frame": 0, "x": pos[0],
                "y": pos[1], "z": pos[2], "q": q, "q_offset": [1.0, 0, 0, 0],
                "pose_covariance": [0.0] * 21, "velocity_frame": 3 if body_velocity else 0,
                "vx": v[0], "vy": v[1], "vz": v[2], "rollspeed": w_body[0],
                "pitchspeed": w_body[1], "yawspeed": w_body[2], "velocity_covariance": [0.0] * 21}


def px4_servos(ts, width):
    for ns in ts:
        t = (ns - T0) / 1e9
        us = 5_000_000 + round(t * 1e6)
        ctl = [0.0] * width
        ctl[2] = 0.1 * math.sin(t) / 0.35  # channel 2, 0.35 rad at control = 1
        yield ns + 2_000_000, {"timestamp": us, "timestamp_sample": us, "control": ctl}


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize(("new_gen", "width", "odom_gen", "servo_gen", "air_gen"), [
    (True, 15, "px4_msgs/msg/VehicleOdometry", "px4_msgs/msg/ActuatorServos",
     "px4_msgs/msg/AirspeedValidated"),
    (False, 8, "px4_msgs/msg/VehicleOdometry@1.13", "px4_msgs/msg/ActuatorServos@1.17",
     "px4_msgs/msg/AirspeedValidated@1.16"),
])
def test_px4_types_of_both_generations(tmp_path, engine, new_gen, width, odom_gen, servo_gen,
                                       air_gen):
    air = []
    for ns in TS:
        us = 5_000_000 + round((ns - T0) / 1e3)
        m = {"timestamp": us, "indicated_airspeed_m_s": 16.0, "calibrated_airspeed_m_s": 16.5,
             "true_airspeed_m_s": 17.0, "calibrated_ground_minus_wind_m_s": 16.0}
        m.update({"airspeed_source": 1, "calibraded_airspeed_synth_m_s": 16.0,
                  "airspeed_derivative_filtered": 0.0, "throttle_filtered": 0.5,
                  "pitch_filtered": 0.0} if new_gen else
                 {"true_ground_minus_wind_m_s": 17.0, "airspeed_sensor_measurement_valid": True,
                  "selected_airspeed_index": 1})
        air.append((ns + 1_000_000, m))
    wind = [(ns + 1_000_000, {"timestamp": 5_000_000 + round((ns - T0) / 1e3),
                              "timestamp_sample": 5_000_000 + round((ns - T0) / 1e3),
                              "windspeed_north": 1.5, "windspeed_east": -0.5,
                              "variance_north": 0.0, "variance_east": 0.0, "tas_innov": 0.0,
                              "tas_innov_var": 0.0, "beta_innov": 0.0, "beta_innov_var": 0.0})
            for ns in TS]
    p = write_bag(tmp_path / "px4.mcap", {
        "/fmu/out/vehicle_odometry": (odom_gen, px4_odom(TS, new_gen)),
        "/fmu/out/actuator_servos": (servo_gen, px4_servos(TS, width)),
        "/fmu/out/airspeed_validated": (air_gen, air),
        "/fmu/out/wind": ("px4_msgs/msg/Wind", wind),
    })
    cfg = ReadConfig(servo_index=2, rudder_scale=0.35)
    log = read_flightlog(p, config=cfg, engine=engine)
    # px4 sample times are mapped onto log time by the median latency over the px4 topics
    # (1, 2 and 3 ms here): the table starts at the first sample + 2 ms
    assert log.read.time_base.t0_unix_ns == T0 + 2_000_000
    check(log, ["x", "y", "psi", "vx", "vy", "wx", "wy", "delta_r", "airspeed"], atol=2e-6)
    np.testing.assert_allclose(log.table["r"], 0.3, atol=1e-6)
    notes = " ".join(n for r in log.read.roles for n in r.notes)
    assert ("<= 1.13" in notes) != new_gen and ("<= 1.16" in notes) != new_gen
    assert f"control[{width}]" in notes or "control[8]" in notes
    assert any("px4 timestamps mapped onto log time: + " in d for d in log.read.decoding)


def test_px4_servos_need_index_and_scale(tmp_path):
    p = write_bag(tmp_path / "px4.mcap", {
        "/fmu/out/vehicle_odometry": ("px4_msgs/msg/VehicleOdometry", px4_odom(TS)),
        "/fmu/out/actuator_servos": ("px4_msgs/msg/ActuatorServos", px4_servos(TS, 15)),
    })
    with pytest.raises(LogError, match=r"servo_index .*CA_SV_CS<i>_TYPE"):
        read_flightlog(p)
    with pytest.raises(LogError, match=r"set \[rudder\] full_throw .*, or scale"):
        read_flightlog(p, config=ReadConfig(servo_index=2))
    with pytest.raises(LogError, match="out of range"):
        read_flightlog(p, config=ReadConfig(servo_index=15, rudder_scale=0.3))


@pytest.mark.parametrize("engine", ENGINES)
def test_float32_rudder_and_airspeed(tmp_path, engine):
    r32 = [(ns, {"data": 0.1 * math.sin((ns - T0) / 1e9)}) for ns in TS]
    a32 = [(ns, {"data": 17.0}) for ns in TS]
    p = write_bag(tmp_path / "f.mcap", {
        "/odom": ("nav_msgs/msg/Odometry", odometry(TS)),
        "/control/rudder_deflection": ("std_msgs/msg/Float32", r32),
        "/sensors/airspeed": ("std_msgs/msg/Float32", a32),
    })
    log = read_flightlog(p, engine=engine)
    check(log, ["delta_r", "airspeed"], atol=1e-7)  # float32 rounding


@pytest.mark.parametrize("engine", ENGINES)
def test_joint_state_rudder(tmp_path, engine):
    js = [(ns, {"header": header(ns, "base_link"), "name": ["aileron", "rudder_joint"],
                "position": [0.5, 0.1 * math.sin((ns - T0) / 1e9)], "velocity": [],
                "effort": []}) for ns in TS]
    p = write_bag(tmp_path / "j.mcap", {
        "/odom": ("nav_msgs/msg/Odometry", odometry(TS)),
        "/joint_states": ("sensor_msgs/msg/JointState", js)})
    with pytest.raises(LogError, match=r"joints \['aileron', 'rudder_joint'\]"):
        read_flightlog(p, engine=engine)
    log = read_flightlog(p, config=ReadConfig(rudder_joint="rudder_joint"), engine=engine)
    check(log, ["delta_r"])


@pytest.mark.parametrize("engine", ENGINES)
def test_waypoints_path_and_pose_array(tmp_path, engine):
    pts = [(0.0, 0.0), (400.0, 100.0), (300.0, 700.0)]
    p = write_bag(tmp_path / "w.mcap", base(**{
        "/odom": ("nav_msgs/msg/Odometry", odometry(TS)),
        "/mission": ("nav_msgs/msg/Path", path_msg(TS[0], pts))}))
    np.testing.assert_allclose(read_flightlog(p, engine=engine).waypoints, pts)
    arr = [(TS[0], {"header": header(TS[0]), "poses": [
        {"position": {"x": e, "y": n, "z": 0.0}, "orientation": enu_quat(0.0)}
        for n, e in pts]})]
    p = write_bag(tmp_path / "w2.mcap", base(**{
        "/odom": ("nav_msgs/msg/Odometry", odometry(TS)),
        "/route": ("geometry_msgs/msg/PoseArray", arr)}))
    np.testing.assert_allclose(read_flightlog(p, engine=engine).waypoints, pts)


def test_ned_world_frame_from_frame_id(tmp_path):
    msgs = []
    for ns, m in pose_stamped(TS):
        pos = m["pose"]["position"]
        # the same flight in a *_ned frame: x north, y east, yaw clockwise from north
        pos["x"], pos["y"] = pos["y"], pos["x"]
        q = frames.quaternion_from_euler(PSI, 0.0, 0.0)
        m["pose"]["orientation"] = dict(zip("xyzw", map(float, q), strict=True))
        m["header"]["frame_id"] = "map_ned"
        msgs.append((ns, m))
    p = write_bag(tmp_path / "n.mcap", base(**{"/pose": ("geometry_msgs/msg/PoseStamped", msgs)}))
    log = read_flightlog(p)
    check(log, ["x", "y", "psi"])
    assert "world NED" in " ".join(log.read.role("pose").notes)


def test_odometry_with_an_unfilled_twist_differentiates_the_pose(tmp_path):
    msgs = []
    for ns, m in odometry(TS):
        m["twist"]["twist"] = {"linear": {"x": 0.0, "y": 0.0, "z": 0.0},
                               "angular": {"x": 0.0, "y": 0.0, "z": 0.0}}
        msgs.append((ns, m))
    p = write_bag(tmp_path / "z.mcap", base(**{"/odom": ("nav_msgs/msg/Odometry", msgs)}))
    log = read_flightlog(p)
    check(log, ["vx", "vy"])  # 3 and 2 m/s from the pose, not 0 from the empty twist
    assert any("all zero" in n for n in log.read.role("pose").notes)
    assert Derived.VELOCITY_DIFFERENTIATED in log.read.derived
