"""Adapters for px4_msgs (the uXRCE-DDS / px4_ros_com bridge and PX4 ULog topics of every
generation since 1.10): NED world, FRD body, ``timestamp_sample`` (or ``timestamp`` where a
generation has none) in us since boot.

- Wind: ``Wind`` (``wind``, ``estimator_wind``), ``WindEstimate`` (PX4 <= 1.11) and
  ``AirspeedWind``: ``windspeed_north``/``windspeed_east`` in all of them.
- Airspeed: ``AirspeedValidated`` and the raw ``Airspeed``: ``true_airspeed_m_s`` (every
  generation of both).
- Rudder, normalized (-1..1): ``ActuatorServos`` ``control[i]`` (``[rudder] servo_index``)
  and ``ActuatorControls`` (``actuator_controls_0/1``, PX4 <= 1.13) ``control[2]``, the yaw
  command (``servo_index`` overrides); delta_r = full_throw * control (``[rudder]
  full_throw``), else scale * control + offset.
- Rudder, PWM: ``actuator_outputs`` (px4_msgs/msg/ActuatorOutputs) ``output[16]`` as the
  driver writes it; ``servo_index`` picks the channel; with ``[rudder] full_throw`` the
  log's own PWM range maps it (``ReadConfig.surface``, built by :mod:`sttlog.io.ulog.roles`
  from the parameters), else delta_r = scale * output + offset (for PWM centred at 1500 us
  and 0.35 rad at 2000 us: scale = 0.0007, offset = -1.05).
- Waypoints: ``navigator_mission_item`` (one per ``sequence_current`` in the order first
  seen) and ``position_setpoint_triplet`` (the points the ULog source picked): latitude/
  longitude projected onto the local NED frame of ``vehicle_local_position`` (its
  ``ref_lat``/``ref_lon``) by the ULog source, which hands them over as the fields
  ``north`` and ``east`` (m).
"""

from __future__ import annotations

import numpy as np

from sttlog import frames
from sttlog.errors import LogError
from sttlog.io.adapters.base import (
    Adapter,
    RoleSignal,
    body_to_world,
    f64,
    px4_time,
    signal,
    surface_rad,
    vec3,
)
from sttlog.io.columns import FieldRequest, Ragged, TopicColumns
from sttlog.io.config import ReadConfig

PX4ODOM, SERVOS = "px4_msgs/msg/VehicleOdometry", "px4_msgs/msg/ActuatorServos"
PX4WIND, AIRSPEED = "px4_msgs/msg/Wind", "px4_msgs/msg/AirspeedValidated"
OUTPUTS = "px4_msgs/msg/ActuatorOutputs"
MISSION_ITEM = "px4_msgs/msg/NavigatorMissionItem"
TRIPLET = "px4_msgs/msg/PositionSetpointTriplet"
CONTROLS = "px4_msgs/msg/ActuatorControls"
WIND_ESTIMATE, AIRSPEED_WIND = "px4_msgs/msg/WindEstimate", "px4_msgs/msg/AirspeedWind"
AIRSPEED_RAW = "px4_msgs/msg/Airspeed"
#: ActuatorControls.INDEX_YAW: the yaw command of an actuator control group.
INDEX_YAW = 2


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
        v_w = (np.where(body[:, None], body_to_world(q, vel), vel) if body.any()
               else vel)  # float already (vec3): the same values, no rotation of them all
        vals["vx"], vals["vy"] = v_w[:, 0], v_w[:, 1]
        if np.any(body):
            notes.append("velocity in body FRD rotated into NED by q")
    rate = vec3(c, "angular_velocity", ("rollspeed", "pitchspeed", "yawspeed"))
    if rate is not None:
        vals["r"] = body_to_world(q, rate)[:, 2]
    notes.append(f"px4 NED/FRD, q (w, x, y, z); field generation "
                 f"{'>= 1.14 (position[3])' if new_gen else '<= 1.13 (x, y, z)'}")
    return signal(role, c, t, clock, vals, notes)


_PX4_ODOM_FIELDS = ("timestamp", "timestamp_sample", "pose_frame", "local_frame", "position",
                    "x", "y", "z", "q", "velocity_frame", "velocity", "vx", "vy", "vz",
                    "angular_velocity", "rollspeed", "pitchspeed", "yawspeed")


def _px4_wind(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
    t, clock, notes = px4_time(c, cfg)
    vals = {"wx": f64(c, "windspeed_north"), "wy": f64(c, "windspeed_east")}
    kind = {WIND_ESTIMATE: "WindEstimate, PX4 <= 1.11", AIRSPEED_WIND: "AirspeedWind, the "
            "airspeed selector's estimate"}.get(c.schema, "Wind")
    return signal(role, c, t, clock, vals, [*notes, f"px4 NED wind ({kind})"])


def _channels(c: TopicColumns, name: str) -> np.ndarray:
    col = c.get(name)
    return np.asarray(col.uniform(name) if isinstance(col, Ragged) else col, dtype=float)


def _servos(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
    t, clock, notes = px4_time(c, cfg)
    arr = _channels(c, "control")
    if cfg.servo_index is None:
        raise LogError(
            f"{c.topic} (ActuatorServos) has {arr.shape[1]} channels: set [rudder] "
            "servo_index (the channel whose CA_SV_CS<i>_TYPE parameter is 4, Rudder) and "
            "full_throw (rad at control = 1) in the config",
            setting=("rudder.servo_index", "rudder.full_throw"),
        )
    if cfg.servo_index >= arr.shape[1]:
        raise LogError(f"{c.topic}: [rudder] servo_index {cfg.servo_index} out of range: this "
                       f"PX4 generation has control[{arr.shape[1]}]",
                       setting="rudder.servo_index")
    v, note = surface_rad(c, cfg, arr[:, cfg.servo_index], "normalized",
                          "normalised control (-1..1)")
    gen = "<= 1.17 (control[8])" if arr.shape[1] == 8 else f"control[{arr.shape[1]}]"
    return signal(role, c, t, clock, {"delta_r": v},
                   [*notes, f"servo {cfg.servo_index}, {gen}; NaN = disarmed", note])


def _controls(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
    t, clock, notes = px4_time(c, cfg)
    arr = _channels(c, "control")
    i = INDEX_YAW if cfg.servo_index is None else cfg.servo_index
    if i >= arr.shape[1]:
        raise LogError(f"{c.topic}: servo_index {i} out of range: control[{arr.shape[1]}]")
    v, note = surface_rad(c, cfg, arr[:, i], "normalized", "normalised control (-1..1)")
    which = ("control[2], the yaw command (INDEX_YAW)" if i == INDEX_YAW
             else f"control[{i}] ([rudder] servo_index)")
    return signal(role, c, t, clock, {"delta_r": v},
                   [*notes, f"{which}, before the mixer (PX4 <= 1.13)", note])


def _airspeed(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
    t, clock, notes = px4_time(c, cfg)
    for which in ("true_airspeed_m_s", "calibrated_airspeed_m_s", "indicated_airspeed_m_s"):
        if c.has(which):
            v = f64(c, which)
            break
    else:
        raise LogError(f"{c.topic} ({c.schema}) has no true_airspeed_m_s, "
                       "calibrated_airspeed_m_s or indicated_airspeed_m_s field")
    if c.schema == AIRSPEED_RAW:
        gen = "the raw airspeed sensor topic"
    elif c.has("airspeed_source") or c.has("calibraded_airspeed_synth_m_s"):
        gen = ">= 1.17 fields"
    elif c.has("equivalent_airspeed_m_s"):
        gen = "<= 1.11 fields (equivalent_airspeed_m_s)"
    else:
        gen = "1.12 - 1.16 fields (<= 1.16)"
    return signal(role, c, t, clock, {"airspeed": v}, [*notes, f"{which} ({gen})"])


def _outputs(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
    t, clock, notes = px4_time(c, cfg)
    arr = _channels(c, "output")
    if cfg.servo_index is None:
        raise LogError(
            f"{c.topic} (ActuatorOutputs) has {arr.shape[1]} channels: set [rudder] "
            "servo_index (the output whose <DRIVER>_FUNC<n> parameter is 201 + the rudder "
            "servo; index n - 1; or the mixer's rudder output) and full_throw (with the "
            "log's PWM range) or scale and offset (rad = scale * output + offset) in the "
            "config", setting=("rudder.servo_index", "rudder.full_throw", "rudder.scale"),
        )
    if cfg.servo_index >= arr.shape[1]:
        raise LogError(f"{c.topic}: [rudder] servo_index {cfg.servo_index} out of range: "
                       f"output[{arr.shape[1]}]", setting="rudder.servo_index")
    v, note = surface_rad(c, cfg, arr[:, cfg.servo_index], "pwm", "raw output units (PWM us)")
    return signal(role, c, t, clock, {"delta_r": v},
                   [*notes, f"output[{cfg.servo_index}]", note])


def _mission(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
    t, clock, notes = px4_time(c, cfg)
    seq = np.asarray(c.get("sequence_current"), dtype=np.int64)
    north, east = f64(c, "north"), f64(c, "east")
    _, first = np.unique(seq, return_index=True)
    keep = np.sort(first)
    what = ("mission items (one per sequence_current)" if c.schema == MISSION_ITEM
            else "position setpoints (consecutive distinct)")
    notes.append(f"{len(keep)} {what}, lat/lon projected onto the local NED frame "
                 "(vehicle_local_position ref_lat/ref_lon)")
    return signal(role, c, t[keep[-1:]] if len(keep) else t[:0], clock,
                   {"x": north[keep], "y": east[keep]}, notes)


_WIND = Adapter(FieldRequest(("timestamp", "timestamp_sample", "windspeed_north",
                             "windspeed_east")), _px4_wind)
_AIRSPEED = Adapter(FieldRequest(("timestamp", "timestamp_sample", "true_airspeed_m_s",
                                  "calibrated_airspeed_m_s", "indicated_airspeed_m_s",
                                  "equivalent_airspeed_m_s", "airspeed_source",
                                  "calibraded_airspeed_synth_m_s")), _airspeed)
_MISSION = Adapter(FieldRequest(("timestamp", "sequence_current", "north", "east")), _mission)

#: (role, px4_msgs type) -> Adapter.
TABLE: dict[tuple[str, str], Adapter] = {
    ("pose", PX4ODOM): Adapter(FieldRequest(_PX4_ODOM_FIELDS), _px4_odometry),
    ("velocity", PX4ODOM): Adapter(FieldRequest(_PX4_ODOM_FIELDS), _px4_odometry),
    ("wind", PX4WIND): _WIND,
    ("wind", WIND_ESTIMATE): _WIND,
    ("wind", AIRSPEED_WIND): _WIND,
    ("rudder", SERVOS): Adapter(FieldRequest(("timestamp", "timestamp_sample", "control")),
                                _servos),
    ("rudder", CONTROLS): Adapter(FieldRequest(("timestamp", "timestamp_sample", "control")),
                                  _controls),
    ("rudder", OUTPUTS): Adapter(
        FieldRequest(("timestamp", "timestamp_sample", "output")), _outputs),
    ("airspeed", AIRSPEED): _AIRSPEED,
    ("airspeed", AIRSPEED_RAW): _AIRSPEED,
    ("waypoints", MISSION_ITEM): _MISSION,
    ("waypoints", TRIPLET): _MISSION,
}
