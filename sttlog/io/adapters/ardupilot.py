"""Adapters for ArduPilot DataFlash messages (types ``ardupilot/<NAME>``): NED world, FRD
body, degrees and centi-units already scaled by the DataFlash source (FMTU multipliers or
the format characters), times TimeUS (us since boot, the message's log time).

- pose/velocity ``XKF1`` (EKF3; ``NKF1`` EKF2): ``PN, PE`` m north/east of the EKF origin,
  ``VN, VE`` m/s, ``Yaw`` deg clockwise from north; the yaw rate from ``IMU.GyrX..Z``
  (rad/s, body FRD) rotated into NED by ``Roll, Pitch, Yaw``.
- pose ``POS``: ``Lat, Lng`` projected about the origin (``north``, ``east``), heading
  from ``ATT.Yaw`` (deg) and the yaw rate from the IMU by ``ATT`` Roll/Pitch/Yaw.
- wind ``XKF2`` / ``NKF2``: ``VWN, VWE`` m/s, NED (the air mass's velocity over ground).
- airspeed ``ARSP``: ``Airspeed`` m/s (the sensor's equivalent airspeed).
- rudder ``RCOU``: ``C<n>`` PWM us of the servo :mod:`sttlog.io.dataflash.servo` finds,
  mapped to rad by :class:`sttlog.io.surface.SurfaceMapping`.
- waypoints ``CMD``: mission items ``CId`` 16 (NAV_WAYPOINT), one per ``CNum`` (the last
  logged), ``Lat, Lng`` projected about the origin; CMD 0 is home (ArduPilot stores it as
  a NAV_WAYPOINT): the start of the first leg.
"""

from __future__ import annotations

import numpy as np

from sttlog import frames
from sttlog.errors import LogError
from sttlog.io.adapters.base import Adapter, RoleSignal, body_to_world, f64, log_time, signal
from sttlog.io.columns import FieldRequest, TopicColumns
from sttlog.io.config import ReadConfig

XKF1, NKF1, POS = "ardupilot/XKF1", "ardupilot/NKF1", "ardupilot/POS"
XKF2, NKF2 = "ardupilot/XKF2", "ardupilot/NKF2"
ARSP, RCOU, CMD = "ardupilot/ARSP", "ardupilot/RCOU", "ardupilot/CMD"
NAV_WAYPOINT = 16
GYRO = ("IMU.GyrX", "IMU.GyrY", "IMU.GyrZ")


def _yaw_rate(c: TopicColumns, roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray,
              notes: list[str]) -> np.ndarray | None:
    """World (NED) z rate = psi_dot from the IMU's body FRD gyro and the attitude (deg)."""
    if not all(c.has(k) for k in GYRO):
        notes.append("no IMU message: the yaw rate is derived from the heading")
        return None
    q = frames.ned_attitude_from_euler_deg(roll, pitch, yaw)
    gyro = np.stack([f64(c, k) for k in GYRO], axis=-1)
    notes.append("yaw rate: IMU GyrX..Z (rad/s, body FRD) rotated into NED by Roll, Pitch, "
                 "Yaw")
    return body_to_world(q, gyro)[:, 2]


def _ekf(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
    t, _, _ = log_time(c, cfg)
    notes = ["TimeUS (us since boot)"]
    x, y = frames.ned_to_paper(f64(c, "PN"), f64(c, "PE"))
    vx, vy = frames.ned_to_paper(f64(c, "VN"), f64(c, "VE"))
    yaw = f64(c, "Yaw")
    vals = {"x": x, "y": y, "psi": frames.psi_from_ned_yaw_deg(yaw), "vx": vx, "vy": vy}
    r = _yaw_rate(c, f64(c, "Roll"), f64(c, "Pitch"), yaw, notes)
    if r is not None:
        vals["r"] = r
    notes.append(f"{c.schema.split('/')[-1]}: PN, PE (m, NED about the EKF origin), VN, VE, "
                 "Yaw (deg clockwise from north)")
    return signal(role, c, t, "log", vals, notes)


def _pos(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
    t, _, _ = log_time(c, cfg)
    notes = ["TimeUS (us since boot)"]
    if not c.has("ATT.Yaw"):
        raise LogError(f"{c.topic} (POS) gives the position only: the heading comes from "
                       "ATT, which the log does not have; choose XKF1 with [topics] pose",
                       setting="topics.pose")
    x, y = frames.ned_to_paper(f64(c, "north"), f64(c, "east"))
    yaw = f64(c, "ATT.Yaw")
    vals = {"x": x, "y": y, "psi": frames.psi_from_ned_yaw_deg(yaw)}
    r = _yaw_rate(c, f64(c, "ATT.Roll"), f64(c, "ATT.Pitch"), yaw, notes)
    if r is not None:
        vals["r"] = r
    notes.append("POS Lat/Lng projected about the origin; heading ATT Yaw (deg clockwise "
                 "from north) interpolated onto POS")
    return signal(role, c, t, "log", vals, notes)


def _wind(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
    t, _, _ = log_time(c, cfg)
    wx, wy = frames.ned_to_paper(f64(c, "VWN"), f64(c, "VWE"))
    return signal(role, c, t, "log", {"wx": wx, "wy": wy},
                  ["TimeUS (us since boot)", "VWN, VWE: EKF wind, NED m/s"])


def _airspeed(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
    t, _, _ = log_time(c, cfg)
    return signal(role, c, t, "log", {"airspeed": f64(c, "Airspeed")},
                  ["TimeUS (us since boot)", "ARSP Airspeed (m/s, equivalent airspeed)"])


def _rudder(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
    from sttlog.io.dataflash.servo import rudder_servo, surface_mapping

    t, _, _ = log_time(c, cfg)
    params = c.first.get("PARM") or {}
    rs = rudder_servo(params, cfg)
    mapping = surface_mapping(rs, cfg)
    col = rs.column
    assert col is not None  # surface_mapping raises when no servo was found
    if not c.has(col):
        raise LogError(f"{c.topic} has no column {col} ({rs.why})")
    pwm = f64(c, col)
    pwm = np.where(pwm > 0, pwm, np.nan)  # 0: the output is not driven (disarmed, no PWM)
    return signal(role, c, t, "log", {"delta_r": mapping.to_rad(pwm)},
                  ["TimeUS (us since boot)", f"RCOU {col} (PWM us): {mapping.describe()}"])


def _mission(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
    t, _, _ = log_time(c, cfg)
    num = np.asarray(c.get("CNum"), dtype=np.int64)
    cid = np.asarray(c.get("CId"), dtype=np.int64)
    north, east = f64(c, "north"), f64(c, "east")
    tot = np.asarray(c.get("CTot"), dtype=np.int64)
    last: dict[int, int] = {}
    for i, n in enumerate(num.tolist()):
        last[n] = i  # the last logged item of each number: the mission as last uploaded
    limit = int(tot[-1]) if len(tot) else 0
    keep = np.asarray([last[n] for n in sorted(last) if n < limit and cid[last[n]] == NAV_WAYPOINT],
                      dtype=np.int64)
    x, y = frames.ned_to_paper(north[keep], east[keep])
    notes = [f"{len(keep)} mission items CId 16 (NAV_WAYPOINT) of {limit} (CTot), CMD 0 = "
             "home included; Lat/Lng projected about the origin"]
    return signal(role, c, t[keep[-1:]] if len(keep) else t[:0], "log", {"x": x, "y": y},
                  notes)


_EKF_FIELDS = ("TimeUS", "PN", "PE", "VN", "VE", "Yaw", "Roll", "Pitch", *GYRO)
_POS_FIELDS = ("TimeUS", "north", "east", "ATT.Yaw", "ATT.Roll", "ATT.Pitch", *GYRO)
_WIND = Adapter(FieldRequest(("TimeUS", "VWN", "VWE")), _wind)
_EKF = Adapter(FieldRequest(_EKF_FIELDS), _ekf)

#: (role, ardupilot/<NAME>) -> Adapter.
TABLE: dict[tuple[str, str], Adapter] = {
    ("pose", XKF1): _EKF,
    ("velocity", XKF1): _EKF,
    ("pose", NKF1): _EKF,
    ("velocity", NKF1): _EKF,
    ("pose", POS): Adapter(FieldRequest(_POS_FIELDS), _pos),
    ("wind", XKF2): _WIND,
    ("wind", NKF2): _WIND,
    ("airspeed", ARSP): Adapter(FieldRequest(("TimeUS", "Airspeed")), _airspeed),
    ("rudder", RCOU): Adapter(
        FieldRequest(("TimeUS", *(f"C{i}" for i in range(1, 15))), ("PARM",)), _rudder),
    ("waypoints", CMD): Adapter(
        FieldRequest(("TimeUS", "CTot", "CNum", "CId", "north", "east")), _mission),
}
