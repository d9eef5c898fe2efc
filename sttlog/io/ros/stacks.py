"""Known ROS stacks: recognized from a log's topic set, each with its preferred topic per role.

- **MAVROS** (ROS 1 and ROS 2): topics under ``<ns>/mavros/``. Pose from
  ``local_position/odom`` (preferred over ``local_position/pose``; its twist gives velocity
  and yaw rate), wind ``wind_estimation``, airspeed ``vfr_hud``, rudder
  ``target_actuator_control`` (or ``rc/out`` when the config gives a PWM servo range),
  mission ``mission/waypoints`` with ``home_position/home`` and ``global_position/global``
  as its geo reference; with a PoseStamped pose, velocity ``local_position/velocity_local``
  and yaw rate ``imu/data``.
- **px4_ros_com / uXRCE-DDS**: px4_msgs topics under ``<ns>/fmu/out/`` (and the older
  microRTPS ``/fmu/<name>/out``): ``vehicle_odometry``, ``wind``, ``airspeed_validated``,
  ``actuator_servos`` (else ``actuator_outputs``).
- **REP-105**: plain ``/odom`` or ``/odometry/filtered`` (robot_localization) with ``/tf``.

The stack's preferred topics are taken for the roles that neither a flag nor the config's
``[topics]`` names (as :mod:`sttlog.io.ulog.roles` does for PX4 ULogs); the rest is left to
the type-based detection of :mod:`sttlog.io.roles`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace

from sttlog.io.adapters.registry import supported_types
from sttlog.io.config import ReadConfig
from sttlog.io.summary import LogSummary

ODOMETRY = ("nav_msgs/msg/Odometry", "nav_msgs/Odometry")


@dataclass(frozen=True)
class Stack:
    """A recognized stack: ``name``, its topic ``namespace`` (``/mavros``, ``/uav1/mavros``,
    ``/fmu``, ``""``), why it was recognized, and role -> the preferred topic present."""

    key: str
    name: str
    namespace: str
    why: str
    preferred: dict[str, str] = field(default_factory=dict)


def _present(summary: LogSummary) -> dict[str, str]:
    """topic -> type, topics with messages."""
    return {c.topic: c.schema for c in summary.channels if c.count > 0}


def _fits(role: str, typ: str) -> bool:
    from sttlog.io.roles import normalize_type

    return normalize_type(typ) in supported_types(role)


def _pick(have: dict[str, str], role: str, names: list[str]) -> str | None:
    return next((n for n in names if n in have and _fits(role, have[n])), None)


def _mavros(have: dict[str, str], cfg: ReadConfig) -> Stack | None:
    spaces: dict[str, int] = {}
    for t in have:
        m = re.match(r"^(.*?/mavros)/", t)
        if m:
            spaces[m.group(1)] = spaces.get(m.group(1), 0) + 1
    if not spaces:
        return None
    if len(spaces) > 1:  # several vehicles: the user picks the topics
        return Stack("mavros", "MAVROS", "", f"several MAVROS namespaces: {sorted(spaces)}; "
                     "no topic preferred (name them with the role flags or [topics])")
    ns, n = next(iter(spaces.items()))

    def p(role: str, *rel: str) -> str | None:
        return _pick(have, role, [f"{ns}/{r}" for r in rel])

    pref: dict[str, str | None] = {"pose": p("pose", "local_position/odom",
                                             "local_position/pose")}
    pose = cfg.topics.get("pose") or pref["pose"]
    odom = have.get(pose or "") in ODOMETRY
    if not odom:
        pref["velocity"] = p("velocity", "local_position/velocity_local")
        pref["yaw_rate"] = p("yaw_rate", "imu/data")
    pref["wind"] = p("wind", "wind_estimation")
    pref["airspeed"] = p("airspeed", "vfr_hud")
    pwm = cfg.pwm_min is not None
    rudders = ("rc/out", "target_actuator_control") if pwm else ("target_actuator_control",
                                                                 "rc/out")
    pref["rudder"] = p("rudder", *rudders)
    pref["waypoints"] = p("waypoints", "mission/waypoints")
    if pref["waypoints"] is not None or "waypoints" in cfg.topics:
        pref["home"] = p("home", "home_position/home")
        if pref["home"] is None and "home" not in cfg.topics:
            pref["global"] = p("global", "global_position/global")
    return Stack("mavros", "MAVROS", ns, f"{n} topics under {ns}/",
                 {r: t for r, t in pref.items() if t is not None})


_PX4_ROLES = {"pose": ("vehicle_odometry",), "wind": ("wind", "estimator_wind"),
              "airspeed": ("airspeed_validated",),
              "rudder": ("actuator_servos", "actuator_outputs")}


def _px4_ros_com(have: dict[str, str]) -> Stack | None:
    by_name: dict[str, str] = {}
    spaces: set[str] = set()
    for t, typ in have.items():
        m = (re.match(r"^(.*?/fmu)/out/([a-z0-9_]+?)(?:_v\d+)?$", t)
             or re.match(r"^(.*?/fmu)/([a-z0-9_]+)/out$", t))
        if m and typ.startswith("px4_msgs/"):
            spaces.add(m.group(1))
            by_name.setdefault(m.group(2), t)
    if not by_name:
        return None
    if len(spaces) > 1:
        return Stack("px4_ros_com", "px4_ros_com / uXRCE-DDS", "",
                     f"several PX4 namespaces: {sorted(spaces)}; no topic preferred")
    pref = {}
    for role, names in _PX4_ROLES.items():
        got = _pick(have, role, [by_name[n] for n in names if n in by_name])
        if got is not None:
            pref[role] = got
    ns = next(iter(spaces))
    return Stack("px4_ros_com", "px4_ros_com / uXRCE-DDS", ns,
                 f"{len(by_name)} px4_msgs topics under {ns}/out/", pref)


def _rep105(have: dict[str, str]) -> Stack | None:
    odoms = [t for t in ("/odometry/filtered", "/odom") if have.get(t) in ODOMETRY]
    if not odoms or not any(t in have for t in ("/tf", "/tf_static")):
        return None
    return Stack("rep105", "REP-105 (odom / tf)", "", f"{odoms[0]} with /tf",
                 {"pose": odoms[0]})


def recognize(summary: LogSummary, cfg: ReadConfig | None = None) -> Stack | None:
    """The stack whose topics the log holds (MAVROS, px4_ros_com, REP-105), or None."""
    have = _present(summary)
    cfg = cfg or ReadConfig()
    return _mavros(have, cfg) or _px4_ros_com(have) or _rep105(have)


def stack_defaults(summary: LogSummary, cfg: ReadConfig
                   ) -> tuple[ReadConfig, tuple[str, ...], Stack | None]:
    """``cfg`` with the recognized stack's preferred topic set for every role neither a flag
    nor ``[topics]`` names; the roles so set; the stack (None: none recognized)."""
    stack = recognize(summary, cfg)
    if stack is None or summary.fmt == "ulog":
        return cfg, (), stack
    topics, done = dict(cfg.topics), []
    for role, topic in stack.preferred.items():
        if role not in topics:
            topics[role] = topic
            done.append(role)
    return replace(cfg, topics=topics), tuple(done), stack
