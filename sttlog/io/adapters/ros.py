"""Adapters for the standard ROS message types (nav_msgs, geometry_msgs, std_msgs,
sensor_msgs): ENU/FLU by REP-103 unless the frame_id ends in ``_ned``.

An Odometry twist is in its child (body) frame and is rotated into the world by the
attitude. A generic array (std_msgs Float32MultiArray / Float64MultiArray) gives the rudder
as its element ``[rudder] servo_index``, mapped by ``full_throw`` (normalized) or
``scale``/``offset``.
"""

from __future__ import annotations

import numpy as np

from sttlog.errors import LogError
from sttlog.io.adapters.base import (
    FRAME,
    HDR,
    Adapter,
    Convert,
    RoleSignal,
    body_to_world,
    f64,
    header_time,
    log_time,
    psi_of,
    quat,
    scaled,
    signal,
    to_paper,
    world_of,
)
from sttlog.io.adapters.mavros import WORLD_DESPITE_FRAME_ID, array_element, surface_mapping
from sttlog.io.columns import FieldRequest, Ragged, TopicColumns
from sttlog.io.config import ReadConfig

ODOM, POSE, POSECOV = ("nav_msgs/msg/Odometry", "geometry_msgs/msg/PoseStamped",
                       "geometry_msgs/msg/PoseWithCovarianceStamped")
TWIST, TWISTCOV, VEC3 = ("geometry_msgs/msg/TwistStamped",
                         "geometry_msgs/msg/TwistWithCovarianceStamped",
                         "geometry_msgs/msg/Vector3Stamped")
F64, F32, JOINTS = "std_msgs/msg/Float64", "std_msgs/msg/Float32", "sensor_msgs/msg/JointState"
PATH, POSEARRAY = "nav_msgs/msg/Path", "geometry_msgs/msg/PoseArray"
F32ARRAY, F64ARRAY = "std_msgs/msg/Float32MultiArray", "std_msgs/msg/Float64MultiArray"


# ----------------------------------------------------------------------------- pose
def _pose_generic(prefix: str, with_twist: bool) -> Convert:
    def convert(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
        t, clock, notes = header_time(c, cfg)
        world = world_of(c, cfg)
        q = quat(c, f"{prefix}.orientation")
        x, y = to_paper(world, f64(c, f"{prefix}.position.x"), f64(c, f"{prefix}.position.y"))
        vals = {"x": x, "y": y, "psi": psi_of(world, q)}
        notes.append(f"world {world.upper()} (frame_id {c.first.get('header.frame_id')!r}); "
                     "psi from the quaternion's body-x heading")
        if with_twist:
            child = c.first.get("child_frame_id")
            v = np.stack([f64(c, f"twist.twist.linear.{k}") for k in "xyz"], axis=-1)
            w = np.stack([f64(c, f"twist.twist.angular.{k}") for k in "xyz"], axis=-1)
            if np.any(v != 0.0):
                v_w = body_to_world(q, v)
                vals["vx"], vals["vy"] = to_paper(world, v_w[:, 0], v_w[:, 1])
                notes.append(f"twist in child frame {child!r} rotated by the attitude into "
                             "the world (nav_msgs/Odometry definition)")
            else:
                notes.append("twist.linear all zero (not filled by the publisher): ignored")
            if np.any(w != 0.0):
                w_w = body_to_world(q, w)
                vals["r"] = -w_w[:, 2] if world == "enu" else w_w[:, 2]
            else:
                notes.append("twist.angular all zero (not filled by the publisher): ignored")
        return signal(role, c, t, clock, vals, notes)

    return convert


_ODOM_FIELDS = (*HDR, *(f"pose.pose.position.{k}" for k in "xy"),
                *(f"pose.pose.orientation.{k}" for k in "xyzw"),
                *(f"twist.twist.linear.{k}" for k in "xyz"),
                *(f"twist.twist.angular.{k}" for k in "xyz"))
_POSE_FIELDS = (*HDR, *(f"pose.position.{k}" for k in "xy"),
                *(f"pose.orientation.{k}" for k in "xyzw"))
_POSECOV_FIELDS = (*HDR, *(f"pose.pose.position.{k}" for k in "xy"),
                   *(f"pose.pose.orientation.{k}" for k in "xyzw"))


# ------------------------------------------------------------------- world vectors
def _world_vector(prefix: str, names: tuple[str, str] = ("vx", "vy")) -> Convert:
    def convert(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
        t, clock, notes = header_time(c, cfg)
        fid = str(c.first.get("header.frame_id") or "")
        if WORLD_DESPITE_FRAME_ID.search(c.topic):
            notes.append(f"MAVROS {c.topic}: ENU world velocity (frame_id {fid!r} as MAVROS "
                         "writes it)")
            fid = ""
        elif any(b in fid.lower() for b in ("base_link", "base_footprint", "body", "_flu",
                                            "_frd")):
            raise LogError(
                f"{c.topic} ({c.schema}) is in the body frame {fid!r}; sttlog reads a ground "
                "velocity or wind in the world frame only: publish it in map/odom (ENU) or "
                "use nav_msgs/Odometry, whose twist sttlog rotates by the attitude"
            )
        world = world_of(c, cfg)
        a, b = to_paper(world, f64(c, f"{prefix}.x"), f64(c, f"{prefix}.y"))
        notes.append(f"world {world.upper()} (frame_id {fid!r})")
        return signal(role, c, t, clock, {names[0]: a, names[1]: b}, notes)

    return convert


# --------------------------------------------------------------------- deflection
def _float_value(role: str) -> Convert:
    def convert(c: TopicColumns, cfg: ReadConfig, role_: str) -> RoleSignal:
        t, clock, notes = log_time(c, cfg)
        raw = f64(c, "data")
        if role == "rudder":
            v, note = scaled(c, cfg, raw, "its own units", 1.0)
            return signal(role_, c, t, clock, {"delta_r": v}, [*notes, note])
        return signal(role_, c, t, clock, {"airspeed": raw}, [*notes, "m/s"])

    return convert


def _joint_state(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
    t, clock, notes = header_time(c, cfg)
    names, pos = c.get("name"), c.get("position")
    assert isinstance(names, Ragged) and isinstance(pos, Ragged)
    first = [str(n) for n in names.row(0)] if len(names) else []
    joint = cfg.rudder_joint
    if joint is None:
        if len(first) != 1:
            raise LogError(f"{c.topic} (JointState) has joints {first}: name the side-force "
                           "surface with [rudder] joint = \"...\" in the config",
                           setting="rudder.joint")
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
    v, note = scaled(c, cfg, v, "rad", 1.0)
    return signal(role, c, t, clock, {"delta_r": v}, [*notes, f"joint {joint!r}", note])


def _multi_array(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
    t, clock, notes = log_time(c, cfg)
    raw = array_element(c, cfg, "data", "a generic array")
    m = surface_mapping(cfg, "normalized", f"{c.topic} ({c.schema})")
    return signal(role, c, t, clock, {"delta_r": m.to_rad(raw)},
                  [*notes, f"data[{cfg.servo_index}]", m.describe()])


# ---------------------------------------------------------------------- waypoints
def _waypoints(prefix: str) -> Convert:
    def convert(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
        t, clock, notes = header_time(c, cfg)
        xs, ys = c.get(f"{prefix}.x"), c.get(f"{prefix}.y")
        assert isinstance(xs, Ragged) and isinstance(ys, Ragged)
        world = world_of(c, cfg)
        a, b = to_paper(world, np.asarray(xs.row(-1), float), np.asarray(ys.row(-1), float))
        notes.append(f"last of {len(xs)} message(s), world {world.upper()}")
        return signal(role, c, t[-1:], clock, {"x": a, "y": b}, notes)

    return convert


_odom = Adapter(FieldRequest(_ODOM_FIELDS, (*FRAME, "child_frame_id")),
                _pose_generic("pose.pose", with_twist=True))

#: (role, ROS type) -> Adapter for the standard ROS types.
TABLE: dict[tuple[str, str], Adapter] = {
    ("pose", ODOM): _odom,
    ("pose", POSE): Adapter(FieldRequest(_POSE_FIELDS, FRAME), _pose_generic("pose", False)),
    ("pose", POSECOV): Adapter(FieldRequest(_POSECOV_FIELDS, FRAME),
                               _pose_generic("pose.pose", False)),
    ("velocity", ODOM): _odom,
    ("velocity", TWIST): Adapter(FieldRequest((*HDR, "twist.linear.x", "twist.linear.y"), FRAME),
                                 _world_vector("twist.linear")),
    ("wind", VEC3): Adapter(FieldRequest((*HDR, "vector.x", "vector.y"), FRAME),
                            _world_vector("vector", ("wx", "wy"))),
    ("wind", TWIST): Adapter(FieldRequest((*HDR, "twist.linear.x", "twist.linear.y"), FRAME),
                             _world_vector("twist.linear", ("wx", "wy"))),
    ("wind", TWISTCOV): Adapter(
        FieldRequest((*HDR, "twist.twist.linear.x", "twist.twist.linear.y"), FRAME),
        _world_vector("twist.twist.linear", ("wx", "wy"))),
    ("rudder", F64): Adapter(FieldRequest(("data",)), _float_value("rudder")),
    ("rudder", F32): Adapter(FieldRequest(("data",)), _float_value("rudder")),
    ("rudder", JOINTS): Adapter(FieldRequest((*HDR, "name", "position")), _joint_state),
    ("rudder", F32ARRAY): Adapter(FieldRequest(("data",)), _multi_array),
    ("rudder", F64ARRAY): Adapter(FieldRequest(("data",)), _multi_array),
    ("airspeed", F32): Adapter(FieldRequest(("data",)), _float_value("airspeed")),
    ("airspeed", F64): Adapter(FieldRequest(("data",)), _float_value("airspeed")),
    ("waypoints", PATH): Adapter(
        FieldRequest((*HDR, "poses[].pose.position.x", "poses[].pose.position.y"), FRAME),
        _waypoints("poses[].pose.position")),
    ("waypoints", POSEARRAY): Adapter(
        FieldRequest((*HDR, "poses[].position.x", "poses[].position.y"), FRAME),
        _waypoints("poses[].position")),
}
