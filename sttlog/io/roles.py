"""Which topic plays which role: from the schema names, a topic-name hint for generic types,
and the user's overrides (flags or the config file's [topics])."""

from __future__ import annotations

import re
from dataclasses import dataclass

from sttlog.errors import LogError
from sttlog.io.adapters.px4 import PX4ODOM
from sttlog.io.adapters.registry import supported_types
from sttlog.io.adapters.ros import F32, F64, ODOM, TWIST, TWISTCOV
from sttlog.io.config import ROLES, ReadConfig
from sttlog.io.summary import ChannelInfo, LogSummary

#: Types too generic to trust by name: a topic of these needs the role's hint in its name.
GENERIC: frozenset[str] = frozenset({F64, F32, TWIST, TWISTCOV})

#: Topic-name hints (regex, case-insensitive) per role: they pick generic types and break ties.
HINTS: dict[str, str] = {
    "pose": r"odom|pose|position",
    "velocity": r"vel|twist",
    "wind": r"wind",
    "rudder": r"rudder|deflect|delta|side_?force|surface|servo|actuator|joint",
    "airspeed": r"airspeed|air_speed|\btas\b|true_air",
    "waypoints": r"waypoint|mission|route|path|plan",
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


def flag(role: str) -> str:
    """The command-line flag that picks the topic of ``role``."""
    return f"--{role}-topic"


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


def choose_roles(summary: LogSummary, cfg: ReadConfig) -> dict[str, RoleChoice]:
    """Assign a topic to every role that can be filled.

    Raises
    ------
    LogError
        Two candidate topics for a role (lists them and the flag that picks one); a required
        role with no topic (names it and lists the topics seen); an override naming a topic
        that is absent or of a type the role cannot read.
    """
    chans = [c for c in summary.channels]
    by_topic = {c.topic: c for c in chans}
    out: dict[str, RoleChoice] = {}
    for role in ROLES:
        want = cfg.topics.get(role)
        if want is not None:
            ch = by_topic.get(want)
            if ch is None:
                raise LogError(f"{flag(role)} {want}: no such topic in the log; topics: "
                               f"{_listing(chans)}")
            typ = normalize_type(ch.schema)
            if typ not in supported_types(role):
                raise LogError(f"{flag(role)} {want} is {ch.schema}, which cannot give the "
                               f"{role} role; supported: {', '.join(supported_types(role))}")
            out[role] = RoleChoice(role, want, typ, "flag/config")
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
                f"choose one with {flag(role)} (or [topics] {role} = \"...\" in --config)"
            )
        if cands:
            c = cands[0]
            out[role] = RoleChoice(role, c.topic, normalize_type(c.schema), "detected")
    for role in cfg.required:
        if role not in out:
            raise LogError(missing_role_message(role, summary))
    return out


def missing_role_message(role: str, summary: LogSummary) -> str:
    """The error for a required role that no topic fills."""
    chans = list(summary.channels)
    msg = (f"no topic for the required {role} role (types: {', '.join(supported_types(role))}"
           f"{'; Float32/Float64 and Twist types need a name hint' if role != 'pose' else ''}"
           f"); topics seen: {_listing(chans)}; name one with {flag(role)}")
    if role == "rudder" and any(c.schema.startswith("px4_msgs/") for c in chans):
        msg = ("this PX4 log has no servo outputs, so there is no side-force surface "
               "deflection (delta_r): a default PX4 ROS 2 bridge does not publish "
               "actuator_servos (only /fmu/in/actuator_servos, as an input). Add "
               "actuator_servos to the bridge's dds_topics.yaml publications, or record a "
               f"deflection topic, and pass it with --rudder-topic. Topics seen: "
               f"{_listing(chans)}")
    if role == "rudder":
        msg += (". Without a deflection nothing can be identified; to re-plan the legs with "
                "known coefficients instead, give a_psi, a_beta and delta_max (sttlog "
                "analyze --a-psi --a-beta --delta-max)")
    return msg
