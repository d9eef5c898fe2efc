"""ROS 2 message definitions (.msg text) of the types sttlog reads and writes.

Used to write MCAP schema records (and, in tests, bags of every supported type). Readers do
not need them: they use the definitions embedded in each log's schema records. A schema is
the type's own text followed by each dependency, separated as rosbag2 does::

    ================================================================================
    MSG: geometry_msgs/Pose
"""

from __future__ import annotations

import re

from sttlog.errors import InputError

_SEP = "=" * 80

#: Own text of each message type (px4_msgs of the current main branch unless suffixed).
MSG: dict[str, str] = {
    "builtin_interfaces/msg/Time": "int32 sec\nuint32 nanosec\n",
    "std_msgs/msg/Header": "builtin_interfaces/Time stamp\nstring frame_id\n",
    "std_msgs/msg/Float64": "float64 data\n",
    "std_msgs/msg/Float32": "float32 data\n",
    "geometry_msgs/msg/Point": "float64 x\nfloat64 y\nfloat64 z\n",
    "geometry_msgs/msg/Vector3": "float64 x\nfloat64 y\nfloat64 z\n",
    "geometry_msgs/msg/Quaternion": "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
    "geometry_msgs/msg/Pose": "Point position\nQuaternion orientation\n",
    "geometry_msgs/msg/PoseWithCovariance": "Pose pose\nfloat64[36] covariance\n",
    "geometry_msgs/msg/Twist": "Vector3 linear\nVector3 angular\n",
    "geometry_msgs/msg/TwistWithCovariance": "Twist twist\nfloat64[36] covariance\n",
    "geometry_msgs/msg/PoseStamped": "std_msgs/Header header\nPose pose\n",
    "geometry_msgs/msg/PoseWithCovarianceStamped": (
        "std_msgs/Header header\nPoseWithCovariance pose\n"
    ),
    "geometry_msgs/msg/TwistStamped": "std_msgs/Header header\nTwist twist\n",
    "geometry_msgs/msg/TwistWithCovarianceStamped": (
        "std_msgs/Header header\nTwistWithCovariance twist\n"
    ),
    "geometry_msgs/msg/Vector3Stamped": "std_msgs/Header header\nVector3 vector\n",
    "geometry_msgs/msg/PoseArray": "std_msgs/Header header\ngeometry_msgs/Pose[] poses\n",
    "nav_msgs/msg/Odometry": (
        "std_msgs/Header header\nstring child_frame_id\n"
        "geometry_msgs/PoseWithCovariance pose\ngeometry_msgs/TwistWithCovariance twist\n"
    ),
    "nav_msgs/msg/Path": "std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses\n",
    "sensor_msgs/msg/JointState": (
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\n"
        "float64[] effort\n"
    ),
    "px4_msgs/msg/VehicleOdometry": (
        "uint32 MESSAGE_VERSION = 0\nuint64 timestamp\nuint64 timestamp_sample\n"
        "uint8 POSE_FRAME_UNKNOWN = 0\nuint8 POSE_FRAME_NED = 1\nuint8 POSE_FRAME_FRD = 2\n"
        "uint8 pose_frame\nfloat32[3] position\nfloat32[4] q\n"
        "uint8 VELOCITY_FRAME_UNKNOWN = 0\nuint8 VELOCITY_FRAME_NED = 1\n"
        "uint8 VELOCITY_FRAME_FRD = 2\nuint8 VELOCITY_FRAME_BODY_FRD = 3\n"
        "uint8 velocity_frame\nfloat32[3] velocity\nfloat32[3] angular_velocity\n"
        "float32[3] position_variance\nfloat32[3] orientation_variance\n"
        "float32[3] velocity_variance\nuint8 reset_counter\nint8 quality\n"
    ),
    # PX4 up to 1.13: scalar x, y, z and vx, vy, vz, rollspeed, pitchspeed, yawspeed.
    "px4_msgs/msg/VehicleOdometry@1.13": (
        "uint64 timestamp\nuint64 timestamp_sample\nuint8 LOCAL_FRAME_NED = 0\n"
        "uint8 LOCAL_FRAME_FRD = 1\nuint8 local_frame\nfloat32 x\nfloat32 y\nfloat32 z\n"
        "float32[4] q\nfloat32[4] q_offset\nfloat32[21] pose_covariance\n"
        "uint8 BODY_FRAME_FRD = 3\nuint8 velocity_frame\nfloat32 vx\nfloat32 vy\nfloat32 vz\n"
        "float32 rollspeed\nfloat32 pitchspeed\nfloat32 yawspeed\n"
        "float32[21] velocity_covariance\n"
    ),
    "px4_msgs/msg/Wind": (
        "uint64 timestamp\nuint64 timestamp_sample\nfloat32 windspeed_north\n"
        "float32 windspeed_east\nfloat32 variance_north\nfloat32 variance_east\n"
        "float32 tas_innov\nfloat32 tas_innov_var\nfloat32 beta_innov\nfloat32 beta_innov_var\n"
    ),
    "px4_msgs/msg/ActuatorServos": (
        "uint32 MESSAGE_VERSION = 0\nuint64 timestamp\nuint64 timestamp_sample\n"
        "uint8 NUM_CONTROLS = 15\nfloat32[15] control\n"
    ),
    # PX4 up to 1.17: eight servo channels.
    "px4_msgs/msg/ActuatorServos@1.17": (
        "uint64 timestamp\nuint64 timestamp_sample\nuint8 NUM_CONTROLS = 8\nfloat32[8] control\n"
    ),
    "px4_msgs/msg/AirspeedValidated": (
        "uint32 MESSAGE_VERSION = 1\nuint64 timestamp\nfloat32 indicated_airspeed_m_s\n"
        "float32 calibrated_airspeed_m_s\nfloat32 true_airspeed_m_s\nint8 airspeed_source\n"
        "float32 calibrated_ground_minus_wind_m_s\nfloat32 calibraded_airspeed_synth_m_s\n"
        "float32 airspeed_derivative_filtered\nfloat32 throttle_filtered\n"
        "float32 pitch_filtered\n"
    ),
    # PX4 up to 1.16.
    "px4_msgs/msg/AirspeedValidated@1.16": (
        "uint64 timestamp\nfloat32 indicated_airspeed_m_s\nfloat32 calibrated_airspeed_m_s\n"
        "float32 true_airspeed_m_s\nfloat32 calibrated_ground_minus_wind_m_s\n"
        "float32 true_ground_minus_wind_m_s\nbool airspeed_sensor_measurement_valid\n"
        "int8 selected_airspeed_index\n"
    ),
}

_PRIMITIVES = frozenset(
    "bool byte char float32 float64 int8 uint8 int16 uint16 int32 uint32 int64 uint64 "
    "string wstring".split()
)


def _deps(name: str) -> list[str]:
    """Direct dependencies of ``name`` (full names pkg/msg/Type), in field order."""
    pkg = name.split("/")[0]
    out: list[str] = []
    for line in MSG[name].splitlines():
        tokens = line.split("#")[0].split()
        if len(tokens) < 2 or "=" in line:  # blank, comment or constant
            continue
        base = re.sub(r"\[.*\]$", "", tokens[0])
        if base in _PRIMITIVES or base.startswith("string<"):
            continue
        parts = base.split("/")
        full = f"{pkg}/msg/{parts[0]}" if len(parts) == 1 else f"{parts[0]}/msg/{parts[-1]}"
        if full not in out:
            out.append(full)
    return out


def schema_text(name: str) -> str:
    """The schema text of message type ``name`` with all its dependencies (rosbag2 format).

    ``name`` is ``pkg/msg/Type`` and may carry a generation suffix such as ``@1.17``.
    """
    if name not in MSG:
        raise InputError(f"no message definition for {name!r}; known: {sorted(MSG)}")
    order: list[str] = []

    def visit(n: str) -> None:
        for d in _deps(n):
            if d not in order:
                order.append(d)
                visit(d)

    visit(name)
    parts = [MSG[name]]
    for d in order:
        pkg, _, typ = d.split("/")
        parts.append(f"{_SEP}\nMSG: {pkg}/{typ}\n{MSG[d]}")
    return "\n".join(parts)


def type_name(name: str) -> str:
    """The ROS type name without a generation suffix (``px4_msgs/msg/Wind@x`` -> ``.../Wind``)."""
    return name.split("@")[0]
