"""One adapter per (role, message type), registered in one table: fields to decode and the
conversion of the decoded columns into a role signal in the paper's frame.

Frame rules: ROS messages are ENU world (REP-103) unless their frame_id ends in ``_ned`` or
the config says ``[frames] world``; an Odometry twist is in its child (body) frame and is
rotated into the world by the attitude; px4_msgs are NED world / FRD body.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from sttlog import frames
from sttlog.errors import LogError
from sttlog.io.columns import FieldRequest, Ragged, TopicColumns
from sttlog.io.config import ReadConfig


@dataclass(frozen=True)
class RoleSignal:
    """One role's samples in the paper's frame (x north, y east, psi clockwise, SI, rad).

    ``t_ns``: sample times, ns, on ``clock``: "header" (header stamps, Unix time), "log"
    (MCAP log time) or "px4" (px4 ``timestamp_sample``, since boot: mapped onto log time
    later). ``log_ns``: the log times of the same samples. ``values``: name -> float array.
    """

    role: str
    topic: str
    schema: str
    t_ns: np.ndarray
    log_ns: np.ndarray
    clock: str
    values: dict[str, np.ndarray]
    notes: tuple[str, ...] = ()
    engine: str = ""


Convert = Callable[[TopicColumns, ReadConfig, str], RoleSignal]


@dataclass(frozen=True)
class Adapter:
    """Fields to decode and how to turn them into a RoleSignal."""

    request: FieldRequest
    convert: Convert


HDR = ("header.stamp.sec", "header.stamp.nanosec")
FRAME = ("header.frame_id",)


def _f(c: TopicColumns, path: str) -> np.ndarray:
    return np.asarray(c.get(path), dtype=float)


def _header_time(c: TopicColumns, cfg: ReadConfig) -> tuple[np.ndarray, str, list[str]]:
    if cfg.clock == "log":
        return c.log_time, "log", ["log time (config clock = log)"]
    sec = np.asarray(c.get("header.stamp.sec"), dtype=np.int64)
    nsec = np.asarray(c.get("header.stamp.nanosec"), dtype=np.int64)
    t = sec * 1_000_000_000 + nsec
    if len(t) and not np.any(t):
        return c.log_time, "log", ["header stamps are all zero: log time used"]
    return t, "header", ["header stamps"]


def _log_time(c: TopicColumns, cfg: ReadConfig) -> tuple[np.ndarray, str, list[str]]:
    return c.log_time, "log", ["log time (the type has no header)"]


def _px4_time(c: TopicColumns, cfg: ReadConfig) -> tuple[np.ndarray, str, list[str]]:
    if cfg.clock == "log":
        return c.log_time, "log", ["log time (config clock = log)"]
    name = "timestamp_sample" if c.has("timestamp_sample") else "timestamp"
    us = np.asarray(c.get(name), dtype=np.int64)
    if len(us) and not np.any(us):
        return c.log_time, "log", [f"px4 {name} all zero: log time used"]
    return us * 1000, "px4", [f"px4 {name} (us since boot), mapped onto log time"]


def _world(c: TopicColumns, cfg: ReadConfig) -> str:
    if cfg.world_frame != "auto":
        return cfg.world_frame
    fid = str(c.first.get("header.frame_id") or "")
    return "ned" if fid.lower().endswith("_ned") else "enu"


def _to_paper(world: str, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return frames.enu_to_paper(a, b) if world == "enu" else frames.ned_to_paper(a, b)


def _psi(world: str, q_xyzw: np.ndarray) -> np.ndarray:
    yaw = frames.quaternion_yaw(q_xyzw)
    return frames.yaw_enu_to_psi(yaw) if world == "enu" else frames.yaw_ned_to_psi(yaw)


def _signal(role: str, c: TopicColumns, t: np.ndarray, clock: str,
            values: dict[str, np.ndarray], notes: list[str]) -> RoleSignal:
    return RoleSignal(role, c.topic, c.schema, np.asarray(t, dtype=np.int64), c.log_time,
                      clock, values, tuple(notes), c.engine)


def _quat(c: TopicColumns, prefix: str) -> np.ndarray:
    return np.stack([_f(c, f"{prefix}.{k}") for k in "xyzw"], axis=-1)


# ----------------------------------------------------------------------------- pose
def _pose_generic(prefix: str, with_twist: bool) -> Convert:
    def convert(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
        t, clock, notes = _header_time(c, cfg)
        world = _world(c, cfg)
        q = _quat(c, f"{prefix}.orientation")
        x, y = _to_paper(world, _f(c, f"{prefix}.position.x"), _f(c, f"{prefix}.position.y"))
        vals = {"x": x, "y": y, "psi": _psi(world, q)}
        notes.append(f"world {world.upper()} (frame_id {c.first.get('header.frame_id')!r}); "
                     "psi from the quaternion's body-x heading")
        if with_twist:
            child = c.first.get("child_frame_id")
            v = np.stack([_f(c, f"twist.twist.linear.{k}") for k in "xyz"], axis=-1)
            w = np.stack([_f(c, f"twist.twist.angular.{k}") for k in "xyz"], axis=-1)
            if np.any(v != 0.0):
                v_w = frames.body_to_world(q, v)
                vals["vx"], vals["vy"] = _to_paper(world, v_w[:, 0], v_w[:, 1])
                notes.append(f"twist in child frame {child!r} rotated by the attitude into "
                             "the world (nav_msgs/Odometry definition)")
            else:
                notes.append("twist.linear all zero (not filled by the publisher): ignored")
            if np.any(w != 0.0):
                w_w = frames.body_to_world(q, w)
                vals["r"] = -w_w[:, 2] if world == "enu" else w_w[:, 2]
            else:
                notes.append("twist.angular all zero (not filled by the publisher): ignored")
        return _signal(role, c, t, clock, vals, notes)

    return convert


_ODOM_FIELDS = (*HDR, *(f"pose.pose.position.{k}" for k in "xy"),
                *(f"pose.pose.orientation.{k}" for k in "xyzw"),
                *(f"twist.twist.linear.{k}" for k in "xyz"),
                *(f"twist.twist.angular.{k}" for k in "xyz"))
_POSE_FIELDS = (*HDR, *(f"pose.position.{k}" for k in "xy"),
                *(f"pose.orientation.{k}" for k in "xyzw"))
_POSECOV_FIELDS = (*HDR, *(f"pose.pose.position.{k}" for k in "xy"),
                   *(f"pose.pose.orientation.{k}" for k in "xyzw"))


def _vec3(c: TopicColumns, new: str, old: tuple[str, str, str]) -> np.ndarray | None:
    if c.has(new):
        col = c.get(new)
        return np.asarray(col.uniform(new) if isinstance(col, Ragged) else col, dtype=float)
    if all(c.has(k) for k in old):
        return np.stack([_f(c, k) for k in old], axis=-1)
    return None


def _px4_odometry(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
    t, clock, notes = _px4_time(c, cfg)
    new_gen = c.has("position")
    pos = _vec3(c, "position", ("x", "y", "z"))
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
    vel = _vec3(c, "velocity", ("vx", "vy", "vz"))
    if vel is not None:
        vframe = np.asarray(c.get("velocity_frame"), dtype=int)
        body = vframe == 3  # VELOCITY_FRAME_BODY_FRD (both generations)
        v_w = np.where(body[:, None], frames.body_to_world(q, vel), vel)
        vals["vx"], vals["vy"] = v_w[:, 0], v_w[:, 1]
        if np.any(body):
            notes.append("velocity in body FRD rotated into NED by q")
    rate = _vec3(c, "angular_velocity", ("rollspeed", "pitchspeed", "yawspeed"))
    if rate is not None:
        vals["r"] = frames.body_to_world(q, rate)[:, 2]
    notes.append(f"px4 NED/FRD, q (w, x, y, z); field generation "
                 f"{'>= 1.14 (position[3])' if new_gen else '<= 1.13 (x, y, z)'}")
    return _signal(role, c, t, clock, vals, notes)


_PX4_ODOM_FIELDS = ("timestamp", "timestamp_sample", "pose_frame", "local_frame", "position",
                    "x", "y", "z", "q", "velocity_frame", "velocity", "vx", "vy", "vz",
                    "angular_velocity", "rollspeed", "pitchspeed", "yawspeed")


# ------------------------------------------------------------------- world vectors
def _world_vector(prefix: str, names: tuple[str, str] = ("vx", "vy")) -> Convert:
    def convert(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
        t, clock, notes = _header_time(c, cfg)
        fid = str(c.first.get("header.frame_id") or "")
        if any(b in fid.lower() for b in ("base_link", "base_footprint", "body", "_flu",
                                          "_frd")):
            raise LogError(
                f"{c.topic} ({c.schema}) is in the body frame {fid!r}; sttlog reads a ground "
                "velocity or wind in the world frame only: publish it in map/odom (ENU) or "
                "use nav_msgs/Odometry, whose twist sttlog rotates by the attitude"
            )
        world = _world(c, cfg)
        a, b = _to_paper(world, _f(c, f"{prefix}.x"), _f(c, f"{prefix}.y"))
        notes.append(f"world {world.upper()} (frame_id {fid!r})")
        return _signal(role, c, t, clock, {names[0]: a, names[1]: b}, notes)

    return convert


def _px4_wind(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
    t, clock, notes = _px4_time(c, cfg)
    vals = {"wx": _f(c, "windspeed_north"), "wy": _f(c, "windspeed_east")}
    return _signal(role, c, t, clock, vals, [*notes, "px4 NED wind"])


# --------------------------------------------------------------------- deflection
def _scaled(c: TopicColumns, cfg: ReadConfig, raw: np.ndarray, unit: str,
            default_scale: float | None) -> tuple[np.ndarray, str]:
    scale = cfg.rudder_scale if cfg.rudder_scale is not None else default_scale
    if scale is None:
        raise LogError(
            f"{c.topic} ({c.schema}) gives the surface in {unit}: set [rudder] scale "
            "(rad per unit) in the --config file"
        )
    return raw * scale + cfg.rudder_offset, f"delta_r = {scale} * value + {cfg.rudder_offset} rad"


def _float_value(role: str) -> Convert:
    def convert(c: TopicColumns, cfg: ReadConfig, role_: str) -> RoleSignal:
        t, clock, notes = _log_time(c, cfg)
        raw = _f(c, "data")
        if role == "rudder":
            v, note = _scaled(c, cfg, raw, "its own units", 1.0)
            return _signal(role_, c, t, clock, {"delta_r": v}, [*notes, note])
        return _signal(role_, c, t, clock, {"airspeed": raw}, [*notes, "m/s"])

    return convert


def _joint_state(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
    t, clock, notes = _header_time(c, cfg)
    names, pos = c.get("name"), c.get("position")
    assert isinstance(names, Ragged) and isinstance(pos, Ragged)
    first = [str(n) for n in names.row(0)] if len(names) else []
    joint = cfg.rudder_joint
    if joint is None:
        if len(first) != 1:
            raise LogError(f"{c.topic} (JointState) has joints {first}: name the side-force "
                           "surface with [rudder] joint = \"...\" in the --config file")
        joint = first[0]
    width = np.diff(names.offsets)
    same = len(width) and np.all(width == width[0]) and np.array_equal(
        names.uniform("name"), np.broadcast_to(np.asarray(first, dtype=object),
                                               (len(names), len(first))))
    if same and joint in first and np.all(np.diff(pos.offsets) == len(first)):
        v = pos.uniform("position")[:, first.index(joint)].astype(float)
    else:  # names vary between messages: look the joint up in each
        v = np.full(len(names), np.nan)
        for i in range(len(names)):
            row = [str(n) for n in names.row(i)]
            if joint in row:
                v[i] = float(pos.row(i)[row.index(joint)])
    if np.all(np.isnan(v)):
        raise LogError(f"{c.topic}: no joint named {joint!r}; joints are {first}")
    v, note = _scaled(c, cfg, v, "rad", 1.0)
    return _signal(role, c, t, clock, {"delta_r": v}, [*notes, f"joint {joint!r}", note])


def _servos(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
    t, clock, notes = _px4_time(c, cfg)
    ctl = c.get("control")
    arr = np.asarray(ctl.uniform("control") if isinstance(ctl, Ragged) else ctl, dtype=float)
    if cfg.servo_index is None:
        raise LogError(
            f"{c.topic} (ActuatorServos) has {arr.shape[1]} channels: set [rudder] "
            "servo_index (the channel whose CA_SV_CS<i>_TYPE parameter is 4, Rudder) and "
            "scale (rad at control = 1) in the --config file"
        )
    if cfg.servo_index >= arr.shape[1]:
        raise LogError(f"{c.topic}: servo_index {cfg.servo_index} out of range: this PX4 "
                       f"generation has control[{arr.shape[1]}]")
    v, note = _scaled(c, cfg, arr[:, cfg.servo_index], "normalised control (-1..1)", None)
    gen = "<= 1.17 (control[8])" if arr.shape[1] == 8 else f"control[{arr.shape[1]}]"
    return _signal(role, c, t, clock, {"delta_r": v},
                   [*notes, f"servo {cfg.servo_index}, {gen}; NaN = disarmed", note])


# ----------------------------------------------------------------------- airspeed
def _airspeed_validated(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
    t, clock, notes = _px4_time(c, cfg)
    if c.has("true_airspeed_m_s"):
        v, which = _f(c, "true_airspeed_m_s"), "true_airspeed_m_s"
    else:
        v, which = _f(c, "calibrated_airspeed_m_s"), "calibrated_airspeed_m_s"
    gen = (">= 1.17 fields" if c.has("airspeed_source") or c.has("calibraded_airspeed_synth_m_s")
           else "<= 1.16 fields")
    return _signal(role, c, t, clock, {"airspeed": v}, [*notes, f"{which} ({gen})"])


# ---------------------------------------------------------------------- waypoints
def _waypoints(prefix: str) -> Convert:
    def convert(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
        t, clock, notes = _header_time(c, cfg)
        xs, ys = c.get(f"{prefix}.x"), c.get(f"{prefix}.y")
        assert isinstance(xs, Ragged) and isinstance(ys, Ragged)
        world = _world(c, cfg)
        a, b = _to_paper(world, np.asarray(xs.row(-1), float), np.asarray(ys.row(-1), float))
        notes.append(f"last of {len(xs)} message(s), world {world.upper()}")
        return _signal(role, c, t[-1:], clock, {"x": a, "y": b}, notes)

    return convert


ODOM, POSE, POSECOV, PX4ODOM = ("nav_msgs/msg/Odometry", "geometry_msgs/msg/PoseStamped",
                                "geometry_msgs/msg/PoseWithCovarianceStamped",
                                "px4_msgs/msg/VehicleOdometry")
TWIST, TWISTCOV, VEC3 = ("geometry_msgs/msg/TwistStamped",
                         "geometry_msgs/msg/TwistWithCovarianceStamped",
                         "geometry_msgs/msg/Vector3Stamped")
F64, F32, JOINTS, SERVOS = ("std_msgs/msg/Float64", "std_msgs/msg/Float32",
                            "sensor_msgs/msg/JointState", "px4_msgs/msg/ActuatorServos")
PX4WIND, AIRSPEED = "px4_msgs/msg/Wind", "px4_msgs/msg/AirspeedValidated"
PATH, POSEARRAY = "nav_msgs/msg/Path", "geometry_msgs/msg/PoseArray"

_odom = Adapter(FieldRequest(_ODOM_FIELDS, (*FRAME, "child_frame_id")),
                _pose_generic("pose.pose", with_twist=True))
_px4 = Adapter(FieldRequest(_PX4_ODOM_FIELDS), _px4_odometry)

#: The registry: (role, ROS type) -> Adapter. The supported types of a role are its keys.
ADAPTERS: dict[tuple[str, str], Adapter] = {
    ("pose", ODOM): _odom,
    ("pose", POSE): Adapter(FieldRequest(_POSE_FIELDS, FRAME), _pose_generic("pose", False)),
    ("pose", POSECOV): Adapter(FieldRequest(_POSECOV_FIELDS, FRAME),
                               _pose_generic("pose.pose", False)),
    ("pose", PX4ODOM): _px4,
    ("velocity", ODOM): _odom,
    ("velocity", TWIST): Adapter(FieldRequest((*HDR, "twist.linear.x", "twist.linear.y"), FRAME),
                                 _world_vector("twist.linear")),
    ("velocity", PX4ODOM): _px4,
    ("wind", VEC3): Adapter(FieldRequest((*HDR, "vector.x", "vector.y"), FRAME),
                            _world_vector("vector", ("wx", "wy"))),
    ("wind", TWIST): Adapter(FieldRequest((*HDR, "twist.linear.x", "twist.linear.y"), FRAME),
                             _world_vector("twist.linear", ("wx", "wy"))),
    ("wind", TWISTCOV): Adapter(
        FieldRequest((*HDR, "twist.twist.linear.x", "twist.twist.linear.y"), FRAME),
        _world_vector("twist.twist.linear", ("wx", "wy"))),
    ("wind", PX4WIND): Adapter(FieldRequest(("timestamp", "timestamp_sample", "windspeed_north",
                                             "windspeed_east")), _px4_wind),
    ("rudder", F64): Adapter(FieldRequest(("data",)), _float_value("rudder")),
    ("rudder", F32): Adapter(FieldRequest(("data",)), _float_value("rudder")),
    ("rudder", JOINTS): Adapter(FieldRequest((*HDR, "name", "position")), _joint_state),
    ("rudder", SERVOS): Adapter(FieldRequest(("timestamp", "timestamp_sample", "control")),
                                _servos),
    ("airspeed", F32): Adapter(FieldRequest(("data",)), _float_value("airspeed")),
    ("airspeed", F64): Adapter(FieldRequest(("data",)), _float_value("airspeed")),
    ("airspeed", AIRSPEED): Adapter(
        FieldRequest(("timestamp", "true_airspeed_m_s", "calibrated_airspeed_m_s",
                      "airspeed_source", "calibraded_airspeed_synth_m_s")),
        _airspeed_validated),
    ("waypoints", PATH): Adapter(
        FieldRequest((*HDR, "poses[].pose.position.x", "poses[].pose.position.y"), FRAME),
        _waypoints("poses[].pose.position")),
    ("waypoints", POSEARRAY): Adapter(
        FieldRequest((*HDR, "poses[].position.x", "poses[].position.y"), FRAME),
        _waypoints("poses[].position")),
}


def supported_types(role: str) -> tuple[str, ...]:
    """ROS types that can play ``role``, in registry order."""
    return tuple(t for r, t in ADAPTERS if r == role)


def merged_request(reqs: list[FieldRequest]) -> FieldRequest:
    """Union of several requests on one topic (order kept)."""
    arrays = tuple(dict.fromkeys(a for r in reqs for a in r.arrays))
    first = tuple(dict.fromkeys(a for r in reqs for a in r.first))
    return FieldRequest(arrays, first)

