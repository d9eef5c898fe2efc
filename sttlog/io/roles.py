"""Which topic plays which role: from the schema names, a topic-name hint for generic types,
and the user's overrides (the config's [topics], which the command line's --<role>-topic
flags fill).

Errors name the setting that fixes them as ``[topics] <role>`` and carry it as
``settings=("topics.<role>",)`` (sttlog.errors), so that the CLI can add its flag.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from sttlog.errors import LogError
from sttlog.io.adapters.mavros import WPLIST
from sttlog.io.adapters.px4 import PX4ODOM
from sttlog.io.adapters.registry import supported_types
from sttlog.io.adapters.ros import F32, F32ARRAY, F64, F64ARRAY, ODOM, TWIST, TWISTCOV
from sttlog.io.config import AUX_ROLES, ROLES, ReadConfig
from sttlog.io.summary import ChannelInfo, LogSummary

#: Types too generic to trust by name: a topic of these needs the role's hint in its name.
GENERIC: frozenset[str] = frozenset({F64, F32, TWIST, TWISTCOV, F32ARRAY, F64ARRAY})
#: Array types whose element ``[rudder] servo_index`` is the surface.
ARRAYS = {"std_msgs/msg/Float32MultiArray": "data[]", "std_msgs/msg/Float64MultiArray": "data[]",
          "mavros_msgs/msg/RCOut": "channels[] (PWM)",
          "mavros_msgs/msg/ActuatorControl": "controls[] (normalized)",
          "px4_msgs/msg/ActuatorServos": "control[]", "px4_msgs/msg/ActuatorOutputs": "output[]"}

#: Topic-name hints (regex, case-insensitive) per role: they pick generic types and break ties.
HINTS: dict[str, str] = {
    "pose": r"odom|pose|position",
    "velocity": r"vel|twist",
    "wind": r"wind",
    "rudder": r"rudder|deflect|delta|side_?force|surface|servo|actuator|joint",
    "airspeed": r"airspeed|air_speed|\btas\b|true_air",
    "waypoints": r"waypoint|mission|route|path|plan",
    "home": r"home",
    "global": r"global|fix|gps|gnss",
    "yaw_rate": r"imu",
}
#: Names that keep a topic out of a role even when its type fits.
EXCLUDE: dict[str, str] = {"velocity": r"wind", "rudder": r"airspeed|wind"}


@dataclass(frozen=True)
class RoleChoice:
    """The topic chosen for a role and why (``how``: "flag/config", "detected", "pose")."""

    role: str
    topic: str
    schema: str
    how: str


def setting(role: str) -> str:
    """The setting that picks the topic of ``role``: ``topics.<role>`` ([topics] <role>)."""
    return f"topics.{role}"


#: Type-name prefixes that are not ROS packages (left as they are by normalize_type).
NOT_ROS: tuple[str, ...] = ("ardupilot/",)


def normalize_type(name: str) -> str:
    """``pkg/Type`` -> ``pkg/msg/Type`` (ROS 1 style names in some schema records)."""
    parts = name.split("/")
    if name.startswith(NOT_ROS):
        return name
    return f"{parts[0]}/msg/{parts[1]}" if len(parts) == 2 else name


def _listing(chans: list[ChannelInfo]) -> str:
    return ", ".join(f"{c.topic} ({c.schema})" for c in chans) or "none"


def _fits(role: str, ch: ChannelInfo) -> bool:
    typ = normalize_type(ch.schema)
    if typ not in supported_types(role):
        return False
    if role in EXCLUDE and re.search(EXCLUDE[role], ch.topic, re.IGNORECASE):
        return False
    return typ not in GENERIC or bool(re.search(HINTS[role], ch.topic, re.IGNORECASE))


def _override(role: str, cfg: ReadConfig, by_topic: dict[str, ChannelInfo],
              chans: list[ChannelInfo]) -> RoleChoice | None:
    """The topic the config's ``[topics] <role>`` names, checked (None: none named).

    Raises LogError when the topic is absent or of a type the role cannot read.
    """
    want = cfg.topics.get(role)
    if want is None:
        return None
    ch = by_topic.get(want)
    if ch is None:
        raise LogError(f"[topics] {role} = \"{want}\": no such topic in the log; "
                       f"topics: {_listing(chans)}", setting=setting(role))
    typ = normalize_type(ch.schema)
    if typ not in supported_types(role):
        raise LogError(unsupported_message(role, want, ch.schema), setting=setting(role))
    return RoleChoice(role, want, typ, "flag/config")


def choose_roles(summary: LogSummary, cfg: ReadConfig) -> dict[str, RoleChoice]:
    """Assign a topic to every role that can be filled.

    Raises
    ------
    LogError
        Two candidate topics for a role (lists them and the setting that picks one); a required
        role with no topic (names it and lists the topics seen); an override naming a topic
        that is absent or of a type the role cannot read.
    """
    chans = [c for c in summary.channels]
    by_topic = {c.topic: c for c in chans}
    out: dict[str, RoleChoice] = {}
    for role in ROLES:
        if (chosen := _override(role, cfg, by_topic, chans)) is not None:
            out[role] = chosen
            continue
        if role == "velocity" and "pose" in out and out["pose"].schema in (ODOM, PX4ODOM):
            p = out["pose"]
            out[role] = RoleChoice(role, p.topic, p.schema, "pose")
            continue
        taken = {c.topic for c in out.values()}
        cands = [c for c in chans if c.topic not in taken and _fits(role, c) and c.count > 0]
        if role == "velocity":  # an Odometry that is not the pose is a second pose source
            cands = [c for c in cands if normalize_type(c.schema) not in (ODOM, PX4ODOM)]
        if len(cands) > 1:
            hinted = [c for c in cands if re.search(HINTS[role], c.topic, re.IGNORECASE)]
            if len(hinted) == 1:
                cands = hinted
        if len(cands) > 1:
            raise LogError(
                f"{len(cands)} candidate topics for the {role} role: {_listing(cands)}; "
                f"choose one with [topics] {role} = \"...\" in the config",
                setting=setting(role),
            )
        if cands:
            c = cands[0]
            out[role] = RoleChoice(role, c.topic, normalize_type(c.schema), "detected")
    out.update(_aux_roles(chans, cfg, out))
    for role in cfg.required:
        if role not in out:
            raise missing_role_error(role, summary)
    return out


def _aux_wanted(role: str, out: dict[str, RoleChoice]) -> bool:
    """Whether an auxiliary role serves a chosen role: the geo reference of a WaypointList
    mission, an IMU yaw rate for a pose without one."""
    if role in ("home", "global"):
        return ("waypoints" in out and out["waypoints"].schema == WPLIST
                and (role == "home" or "home" not in out))
    pose = out.get("pose")
    return pose is not None and pose.schema not in (ODOM, PX4ODOM)


def _aux_roles(chans: list[ChannelInfo], cfg: ReadConfig, out: dict[str, RoleChoice]
               ) -> dict[str, RoleChoice]:
    """The auxiliary roles (:data:`sttlog.io.config.AUX_ROLES`): those the config names, and
    where wanted the one topic of the role's type (hinted by name if several; none if that
    does not single one out: these roles are optional)."""
    by_topic = {c.topic: c for c in chans}
    got: dict[str, RoleChoice] = {}
    for role in AUX_ROLES:
        if (chosen := _override(role, cfg, by_topic, chans)) is not None:
            got[role] = chosen
            continue
        if not _aux_wanted(role, {**out, **got}):
            continue
        cands = [c for c in chans if c.count > 0
                 and normalize_type(c.schema) in supported_types(role)]
        if len(cands) > 1:
            cands = [c for c in cands if re.search(HINTS[role], c.topic, re.IGNORECASE)
                     and "raw" not in c.topic.lower()]
        if len(cands) == 1:
            got[role] = RoleChoice(role, cands[0].topic, normalize_type(cands[0].schema),
                                   "detected")
    return got


def unsupported_message(role: str, topic: str, schema: str, setting: str | None = None) -> str:
    """The error for a topic named for a role whose type that role cannot read: the
    supported types, and which setting maps a generic array."""
    msg = (f"{setting or '[topics] ' + role} = \"{topic}\" is {schema}, which cannot give the "
           f"{role} role; "
           f"supported: {', '.join(supported_types(role))}")
    if role == "rudder":
        msg += ("; an array type (" + ", ".join(f"{t.split('/')[-1]} {f}" for t, f in
                                                ARRAYS.items())
                + ") gives the rudder as its element [rudder] servo_index, in rad by [rudder] "
                "full_throw (normalized; PWM with pwm_min/pwm_max/pwm_trim) or scale/offset")
    return msg


def missing_role_error(role: str, summary: LogSummary) -> LogError:
    """The error for a required role that no topic fills."""
    chans = list(summary.channels)
    msg = (f"no topic for the required {role} role (types: {', '.join(supported_types(role))}"
           f"{'; Float32/Float64 and Twist types need a name hint' if role != 'pose' else ''}"
           f"); topics seen: {_listing(chans)}; name one with [topics] {role} in the config")
    if role == "rudder":
        msg += ("; an array topic (RCOut channels[], ActuatorControl controls[], "
                "Float32/Float64MultiArray data[], ...) is read as its element [rudder] "
                "servo_index")
    if role == "rudder" and any(c.schema.startswith("px4_msgs/") for c in chans):
        msg = ("this PX4 log has no servo outputs, so there is no side-force surface "
               "deflection (delta_r): a default PX4 ROS 2 bridge does not publish "
               "actuator_servos (only /fmu/in/actuator_servos, as an input). Add "
               "actuator_servos to the bridge's dds_topics.yaml publications, or record a "
               f"deflection topic, and name it with [topics] rudder in the config. Topics "
               f"seen: {_listing(chans)}")
    if role == "rudder":
        msg += (". Without a deflection nothing can be identified; to re-plan the legs with "
                "known coefficients instead, give a_psi, a_beta and delta_max")
        return LogError(msg, setting=(setting(role), "a_psi", "a_beta", "delta_max"))
    return LogError(msg, setting=setting(role))


def mapping_problem(ch: RoleChoice, cfg: ReadConfig) -> str | None:
    """What the config still lacks to turn the rudder topic ``ch`` into radians (None: it
    has what it needs, as far as can be told before decoding)."""
    from sttlog.io.adapters.mavros import ACTUATOR, RCOUT, surface_mapping

    if ch.schema in ARRAYS and cfg.servo_index is None:
        return (f"rudder topic {ch.topic} ({ch.schema}) is an array, {ARRAYS[ch.schema]}: set "
                "[rudder] servo_index (the element that drives the side-force surface) in the "
                "config")
    if ch.schema in (RCOUT, ACTUATOR, F32ARRAY, F64ARRAY):
        try:
            surface_mapping(cfg, "pwm" if ch.schema == RCOUT else "normalized",
                            f"rudder topic {ch.topic} ({ch.schema})")
        except LogError as err:
            return str(err)
    if ch.schema.startswith("px4_msgs/") and cfg.rudder_scale is None:
        return (f"rudder topic {ch.topic} ({ch.schema}) gives the servo command: set [rudder] "
                "scale (rad at control = 1; for PWM outputs with offset) in the config")
    return None


def role_problems(summary: LogSummary, choices: dict[str, RoleChoice], cfg: ReadConfig
                  ) -> list[str]:
    """What identify or analyze would stop on with these roles, before reading the data:
    a rudder without its mapping, no wind, no airspeed, no waypoints, a role topic whose type
    has no definition."""
    out: list[str] = []
    types = summary.extra.get("types") or {}
    unresolved = set(types.get("unresolved") or ())
    for role, ch in choices.items():
        if ch.schema in unresolved:
            out.append(f"{role} topic {ch.topic} ({ch.schema}): no message definition (the bag "
                       "stores none); add a folder with its .msg/.idl files to [types] paths")
    if "rudder" in choices and (p := mapping_problem(choices["rudder"], cfg)):
        out.append(f"identify, analyze: {p}")
    if "wind" not in choices:
        out.append("analyze: no wind topic: a_beta cannot be identified and the legs cannot be "
                   "re-planned (both need the wind); name one with [topics] wind")
        if "airspeed" not in choices:
            out.append(airspeed_problem())
    if "waypoints" not in choices:
        out.append("analyze: no waypoints topic: name one with [topics] waypoints, or give the "
                   "waypoints as a file")
    elif choices["waypoints"].schema == WPLIST and not ({"home", "global"} & set(choices)):
        out.append(f"analyze: the mission {choices['waypoints'].topic} is in latitude/longitude "
                   "and the log has no home position and no NavSatFix to put it in the local "
                   "frame: name one with [topics] home or [topics] global, or give the "
                   "waypoints as a file")
    return out


def airspeed_problem() -> str:
    """The message for a log with neither an airspeed topic nor a wind topic."""
    return ("no airspeed topic and no wind topic: the airspeed V cannot be derived "
            "(|ground velocity - wind| needs the wind); name an airspeed topic with [topics] "
            "airspeed, or give V (m/s) as the analysis' airspeed coefficient")
