"""Adapters for px4_msgs (the uXRCE-DDS / px4_ros_com bridge and PX4 ULog topics): NED world,
FRD body, ``timestamp_sample`` in us since boot.

- ``actuator_outputs`` (px4_msgs/msg/ActuatorOutputs): ``output[16]`` as the driver writes
  it (PWM us, or -1..1 for some drivers); ``[rudder] servo_index`` picks the channel and
  ``scale``/``offset`` give radians: delta_r = scale * output + offset (for PWM centred at
  1500 us and 0.35 rad at 2000 us: scale = 0.0007, offset = -1.05).
- ``navigator_mission_item`` (px4_msgs/msg/NavigatorMissionItem): mission waypoints, one per
  ``sequence_current`` in the order first seen; latitude/longitude projected onto the local
  NED frame of ``vehicle_local_position`` (its ``ref_lat``/``ref_lon``) by the ULog source,
  which hands them over as the fields ``north`` and ``east`` (m).
"""

from __future__ import annotations

import numpy as np

from sttlog import frames
from sttlog.errors import LogError
from sttlog.io.adapters.base import (
    Adapter,
    RoleSignal,
    f64,
    px4_time,
    scaled,
    signal,
    vec3,
)
from sttlog.io.columns import FieldRequest, Ragged, TopicColumns
from sttlog.io.config import ReadConfig

PX4ODOM, SERVOS = "px4_msgs/msg/VehicleOdometry", "px4_msgs/msg/ActuatorServos"
PX4WIND, AIRSPEED = "px4_msgs/msg/Wind", "px4_msgs/msg/AirspeedValidated"
OUTPUTS = "px4_msgs/msg/ActuatorOutputs"
MISSION_ITEM = "px4_msgs/msg/NavigatorMissionItem"


def _px4_odometry(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
    t, clock, notes = px4_time(c, cfg)
    new_gen = c.has("position")
    pos = vec3(c, "position", ("x", "y", "z"))
    qcol = c.get("q")
    q_wxyz = np.asarray(qcol.uniform("q") if isinstance(qcol, Ragged) else qcol, dtype=float)
    if pos is None:
        raise LogError(f"{c.topic}: VehicleOdometry without position or x/y/z fields")
    pframe = c.get("pose_frame" if new_gen else "local_frame")
    pframe_ned = 1 if new_gen else 0
    if len(pframe) and np.any(np.asarray(pframe) != pframe_ned):
        notes.append("pose_frame is not NED for some samples (FRD local frame): treated as NED")
    q = frames.wxyz_to_xyzw(q_wxyz)
    vals = {"x": pos[:, 0], "y": pos[:, 1], "psi": frames.quaternion_yaw(q)}
    vel = vec3(c, "velocity", ("vx", "vy", "vz"))
    if vel is not None:
        vframe = np.asarray(c.get("velocity_frame"), dtype=int)
        body = vframe == 3  # VELOCITY_FRAME_BODY_FRD (both generations)
        v_w = np.where(body[:, None], frames.body_to_world(q, vel), vel)
        vals["vx"], vals["vy"] = v_w[:, 0], v_w[:, 1]
        if np.any(body):
            notes.append("velocity in body FRD rotated into NED by q")
    rate = vec3(c, "angular_velocity", ("rollspeed", "pitchspeed", "yawspeed"))
    if rate is not None:
        vals["r"] = frames.body_to_world(q, rate)[:, 2]
    notes.append(f"px4 NED/FRD, q (w, x, y, z); field generation "
                 f"{'>= 1.14 (position[3])' if new_gen else '<= 1.13 (x, y, z)'}")
    return signal(role, c, t, clock, vals, notes)


_PX4_ODOM_FIELDS = ("timestamp", "timestamp_sample", "pose_frame", "local_frame", "position",
                    "x", "y", "z", "q", "velocity_frame", "velocity", "vx", "vy", "vz",
                    "angular_velocity", "rollspeed", "pitchspeed", "yawspeed")


def _px4_wind(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
    t, clock, notes = px4_time(c, cfg)
    vals = {"wx": f64(c, "windspeed_north"), "wy": f64(c, "windspeed_east")}
    return signal(role, c, t, clock, vals, [*notes, "px4 NED wind"])


def _servos(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
    t, clock, notes = px4_time(c, cfg)
    ctl = c.get("control")
    arr = np.asarray(ctl.uniform("control") if isinstance(ctl, Ragged) else ctl, dtype=float)
    if cfg.servo_index is None:
        raise LogError(
            f"{c.topic} (ActuatorServos) has {arr.shape[1]} channels: set [rudder] "
            "servo_index (the channel whose CA_SV_CS<i>_TYPE parameter is 4, Rudder) and "
            "scale (rad at control = 1) in the config",
            setting=("rudder.servo_index", "rudder.scale"),
        )
    if cfg.servo_index >= arr.shape[1]:
        raise LogError(f"{c.topic}: [rudder] servo_index {cfg.servo_index} out of range: this "
                       f"PX4 generation has control[{arr.shape[1]}]",
                       setting="rudder.servo_index")
    v, note = scaled(c, cfg, arr[:, cfg.servo_index], "normalised control (-1..1)", None)
    gen = "<= 1.17 (control[8])" if arr.shape[1] == 8 else f"control[{arr.shape[1]}]"
    return signal(role, c, t, clock, {"delta_r": v},
                   [*notes, f"servo {cfg.servo_index}, {gen}; NaN = disarmed", note])


def _airspeed_validated(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
    t, clock, notes = px4_time(c, cfg)
    if c.has("true_airspeed_m_s"):
        v, which = f64(c, "true_airspeed_m_s"), "true_airspeed_m_s"
    else:
        v, which = f64(c, "calibrated_airspeed_m_s"), "calibrated_airspeed_m_s"
    gen = (">= 1.17 fields" if c.has("airspeed_source") or c.has("calibraded_airspeed_synth_m_s")
           else "<= 1.16 fields")
    return signal(role, c, t, clock, {"airspeed": v}, [*notes, f"{which} ({gen})"])


def _outputs(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
    t, clock, notes = px4_time(c, cfg)
    col = c.get("output")
    arr = np.asarray(col.uniform("output") if isinstance(col, Ragged) else col, dtype=float)
    if cfg.servo_index is None:
        raise LogError(
            f"{c.topic} (ActuatorOutputs) has {arr.shape[1]} channels: set [rudder] "
            "servo_index (the output whose <DRIVER>_FUNC<n> parameter is 201 + the rudder "
            "servo; index n - 1), scale and offset (rad = scale * output + offset) in the "
            "config", setting=("rudder.servo_index", "rudder.scale", "rudder.offset"),
        )
    if cfg.servo_index >= arr.shape[1]:
        raise LogError(f"{c.topic}: [rudder] servo_index {cfg.servo_index} out of range: "
                       f"output[{arr.shape[1]}]", setting="rudder.servo_index")
    v, note = scaled(c, cfg, arr[:, cfg.servo_index], "raw output units (PWM us)", None)
    return signal(role, c, t, clock, {"delta_r": v},
                   [*notes, f"output[{cfg.servo_index}]", note])


def _mission(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
    t, clock, notes = px4_time(c, cfg)
    seq = np.asarray(c.get("sequence_current"), dtype=np.int64)
    north, east = f64(c, "north"), f64(c, "east")
    _, first = np.unique(seq, return_index=True)
    keep = np.sort(first)
    notes.append(f"{len(keep)} mission items (one per sequence_current), lat/lon projected "
                 "onto the local NED frame (vehicle_local_position ref_lat/ref_lon)")
    return signal(role, c, t[keep[-1:]] if len(keep) else t[:0], clock,
                   {"x": north[keep], "y": east[keep]}, notes)


#: (role, px4_msgs type) -> Adapter.
TABLE: dict[tuple[str, str], Adapter] = {
    ("pose", PX4ODOM): Adapter(FieldRequest(_PX4_ODOM_FIELDS), _px4_odometry),
    ("velocity", PX4ODOM): Adapter(FieldRequest(_PX4_ODOM_FIELDS), _px4_odometry),
    ("wind", PX4WIND): Adapter(FieldRequest(("timestamp", "timestamp_sample", "windspeed_north",
                                             "windspeed_east")), _px4_wind),
    ("rudder", SERVOS): Adapter(FieldRequest(("timestamp", "timestamp_sample", "control")),
                                _servos),
    ("rudder", OUTPUTS): Adapter(
        FieldRequest(("timestamp", "timestamp_sample", "output")), _outputs),
    ("airspeed", AIRSPEED): Adapter(
        FieldRequest(("timestamp", "true_airspeed_m_s", "calibrated_airspeed_m_s",
                      "airspeed_source", "calibraded_airspeed_synth_m_s")),
        _airspeed_validated),
    ("waypoints", MISSION_ITEM): Adapter(
        FieldRequest(("timestamp", "sequence_current", "north", "east")), _mission),
}
