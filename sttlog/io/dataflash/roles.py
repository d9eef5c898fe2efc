"""Which DataFlash message plays which role by default, and the record of the choices for
``ReadInfo.ardupilot`` and ``sttlog info``.

A log has several candidates for some roles (XKF1 of each EKF core; XKF1 and POS for the
pose): the first present of :data:`DEFAULTS` is taken, the lowest instance of an
instanced message (EKF core 0, IMU 0, airspeed sensor 0), unless a flag or the config's
``[topics]`` names one (``XKF1[1]``, ``POS``). The velocity comes with the pose from the
same XKF1/NKF1. The rudder channel and its mapping come from the log's SERVOn_*
parameters (:mod:`sttlog.io.dataflash.servo`).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from sttlog.errors import LogError
from sttlog.io.adapters.ardupilot import NKF1, RCOU, XKF1
from sttlog.io.config import ReadConfig
from sttlog.io.dataflash.servo import rudder_servo, surface_mapping
from sttlog.io.dataflash.source import split_topic
from sttlog.io.roles import RoleChoice, choose_roles
from sttlog.io.summary import LogSummary

#: Role -> messages in order of preference (each at its lowest instance).
DEFAULTS: dict[str, tuple[str, ...]] = {
    "pose": ("XKF1", "NKF1", "POS"),
    "wind": ("XKF2", "NKF2"),
    "airspeed": ("ARSP",),
    "rudder": ("RCOU",),
    "waypoints": ("CMD",),
}
DETECTED = "detected (ArduPilot message)"


def default_topic(summary: LogSummary, names: tuple[str, ...]) -> str | None:
    """The first of ``names`` the log has, at its lowest instance (``XKF1[0]``)."""
    have: dict[str, list[tuple[int, str]]] = {}
    for c in summary.channels:
        if c.count > 0:
            name, inst = split_topic(c.topic)
            have.setdefault(name, []).append((inst if inst is not None else -1, c.topic))
    for n in names:
        if n in have:
            return min(have[n])[1]
    return None


def _rudder_record(summary: LogSummary, choices: dict[str, RoleChoice], cfg: ReadConfig
                   ) -> dict[str, Any]:
    ch = choices.get("rudder")
    if ch is None or ch.schema != RCOU:
        return {}
    rs = rudder_servo(summary.extra.get("params", {}), cfg, summary.extra.get("param_changes"))
    rec: dict[str, Any] = {"topic": ch.topic, "column": rs.column, "servo": rs.servo,
                           "source": rs.source, "why": rs.why}
    if rs.servo_range is not None:
        r = rs.servo_range
        rec["range"] = {"min_us": r.min_us, "max_us": r.max_us, "trim_us": r.trim_us,
                        "reversed": r.reversed, "source": rs.range_source}
    try:
        m = surface_mapping(rs, cfg)
        rec["mapping"] = m.describe()
        rec["sources"] = dict(m.sources)
    except LogError as err:
        rec["mapping"], rec["problem"] = None, str(err)
    return rec


def _serial_number(params: dict[str, Any]) -> int | None:
    """BRD_SERIAL_NUM, the user's serial number of the vehicle (None: unset, 0)."""
    v = params.get("BRD_SERIAL_NUM")
    try:
        n = int(v) if v is not None else 0
    except (TypeError, ValueError):
        return None
    return n or None


def dataflash_roles(summary: LogSummary, cfg: ReadConfig
                    ) -> tuple[dict[str, RoleChoice], dict[str, Any]]:
    """The role choices of a DataFlash log and the record for ``ReadInfo.ardupilot``.

    Raises
    ------
    LogError
        As :func:`sttlog.io.roles.choose_roles` (a named topic absent or of the wrong type,
        a required role unfilled), or the rudder servo's calibration unusable.
    """
    topics, defaulted = dict(cfg.topics), []
    for role, names in DEFAULTS.items():
        if role not in topics and (pick := default_topic(summary, names)) is not None:
            topics[role] = pick
            defaulted.append(role)
    pose = topics.get("pose")
    by_pose = False
    if "velocity" not in topics and pose is not None and summary.schema_of(pose) in (XKF1, NKF1):
        topics["velocity"] = pose
        by_pose = True
    choices = choose_roles(summary, replace(cfg, topics=topics))
    for r, c in list(choices.items()):
        if r == "velocity" and by_pose:
            choices[r] = replace(c, how="pose")
        elif r in defaulted:
            choices[r] = replace(c, how=DETECTED)
    ex = summary.extra
    boot = ex.get("boot")
    org = ex.get("origin")
    record: dict[str, Any] = {
        "time": ex.get("time"),
        "boot_utc": boot.boot_utc if boot is not None else None,
        "boot_unix_s": boot.boot_unix_s if boot is not None else None,
        "origin": ({"lat": org.lat, "lon": org.lon, "alt": org.alt, "how": org.how}
                   if org is not None else None),
        "units": ex.get("units"),
        "params": len(ex.get("params", {})),
        "rudder": _rudder_record(summary, choices, cfg),
        "serial_number": _serial_number(ex.get("params", {})),
    }
    return choices, record
