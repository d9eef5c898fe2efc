"""Adapters for MAVROS recordings (ROS 1 and ROS 2): mavros_msgs types and the standard
types MAVROS publishes where sttlog needs MAVROS' own conventions.

MAVROS converts MAVLink's NED/FRD into REP-103 ENU/FLU before publishing, so its poses,
twists and the wind go through the standard ROS adapters (:mod:`~sttlog.io.adapters.ros`).
Here:

- airspeed: ``/mavros/vfr_hud`` mavros_msgs VfrHud (ROS 2) / VFR_HUD (ROS 1), ``airspeed``
  (m/s; the autopilot's airspeed, calibrated or indicated for most).
- rudder: ``/mavros/target_actuator_control`` ActuatorControl, ``controls[servo_index]``
  (normalized -1..1; the messages of mixer group 0 where several groups are published) or
  ``/mavros/rc/out`` RCOut, ``channels[servo_index]`` (PWM, us). To rad by
  :class:`sttlog.io.surface.SurfaceMapping`: ``[rudder] full_throw`` (and for PWM the servo
  range ``pwm_min/pwm_max/pwm_trim/reversed``), or ``scale``/``offset``.
- waypoints: ``/mavros/mission/waypoints`` WaypointList, the last message, items with
  command 16 (MAV_CMD_NAV_WAYPOINT); global frames give latitude/longitude, put into the
  local frame by :func:`georeference` through ``/mavros/home_position/home`` (HomePosition:
  geodetic home and its local ENU position), else by pairing ``/mavros/global_position/
  global`` (NavSatFix) with the local position.
- yaw rate: ``/mavros/imu/data`` sensor_msgs/Imu (body FLU angular velocity rotated by the
  orientation), where the pose topic carries no rate.

MAVROS' ``local_position/velocity_local`` has ``frame_id`` base_link but holds the ENU
velocity (MAVROS local_position plugin): :data:`WORLD_DESPITE_FRAME_ID` lets the standard
TwistStamped adapter read it as world.
"""

from __future__ import annotations

import re
from dataclasses import replace

import numpy as np

from sttlog import frames
from sttlog.errors import LogError
from sttlog.geodetic import geodetic_to_ned
from sttlog.io.adapters.base import (
    FRAME,
    HDR,
    Adapter,
    RoleSignal,
    body_to_world,
    f64,
    header_time,
    log_time,
    quat,
    signal,
    to_paper,
    world_of,
)
from sttlog.io.columns import FieldRequest, Ragged, TopicColumns
from sttlog.io.config import ReadConfig
from sttlog.io.surface import ServoRange, SurfaceMapping

ACTUATOR, RCOUT = "mavros_msgs/msg/ActuatorControl", "mavros_msgs/msg/RCOut"
VFR, VFR_ROS1 = "mavros_msgs/msg/VfrHud", "mavros_msgs/msg/VFR_HUD"
WPLIST, HOME = "mavros_msgs/msg/WaypointList", "mavros_msgs/msg/HomePosition"
NAVSAT, IMU = "sensor_msgs/msg/NavSatFix", "sensor_msgs/msg/Imu"

#: MAV_CMD_NAV_WAYPOINT: the mission items that are waypoints.
NAV_WAYPOINT = 16
#: MAV_FRAME values: global (latitude/longitude; altitude AMSL or relative) and local.
GLOBAL_FRAMES = {0: "amsl", 5: "amsl", 3: "relative", 6: "relative", 10: "relative",
                 11: "relative"}
LOCAL_FRAMES = {1: "ned", 4: "enu"}
#: Topics whose TwistStamped is ENU world although the header names the body frame.
WORLD_DESPITE_FRAME_ID = re.compile(r"(^|/)mavros/local_position/velocity_local$")


# ------------------------------------------------------------------------------ airspeed
def _vfr_hud(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
    t, clock, notes = header_time(c, cfg)
    return signal(role, c, t, clock, {"airspeed": f64(c, "airspeed")},
                  [*notes, "VFR_HUD airspeed, m/s (the autopilot's airspeed)"])


# -------------------------------------------------------------------------------- rudder
def surface_mapping(cfg: ReadConfig, kind: str, where: str) -> SurfaceMapping:
    """The :class:`SurfaceMapping` the config gives a rudder of ``kind`` ("pwm" or
    "normalized"): ``full_throw`` (with the PWM range for "pwm"), else ``scale``/``offset``.

    Raises
    ------
    LogError
        Neither is set, both are, or a PWM rudder's range is missing (names the settings).
    """
    if cfg.full_throw is not None and cfg.rudder_scale is not None:
        raise LogError(f"{where}: set either [rudder] full_throw or [rudder] scale/offset in "
                       "the config, not both")
    if cfg.full_throw is None and cfg.rudder_scale is None:
        unit = "PWM, us" if kind == "pwm" else "normalized, -1..1"
        extra = (" and the servo range pwm_min, pwm_max, pwm_trim (us; reversed = true if "
                 "the servo is reversed)" if kind == "pwm" else "")
        raise LogError(f"{where} gives the surface in {unit}: set [rudder] full_throw (rad at "
                       f"normalized +1){extra} in the config, or [rudder] scale (rad per unit) "
                       "and offset")
    if cfg.rudder_scale is not None:
        return SurfaceMapping("scaled", scale=cfg.rudder_scale, offset=cfg.rudder_offset,
                              sources=(("scale", "[rudder] scale"),))
    if kind == "normalized":
        return SurfaceMapping("normalized", full_throw=cfg.full_throw,
                              sources=(("full_throw", "[rudder] full_throw"),))
    if cfg.pwm_min is None or cfg.pwm_max is None or cfg.pwm_trim is None:
        raise LogError(f"{where} gives the surface in PWM (us): set the servo range [rudder] "
                       "pwm_min, pwm_max and pwm_trim (us; the autopilot's SERVOn_MIN/MAX/TRIM "
                       "or PWM_*_MIN/MAX/TRIM) in the config, with full_throw (rad at the max)")
    servo = ServoRange(cfg.pwm_min, cfg.pwm_max, cfg.pwm_trim, cfg.servo_reversed,
                       "[rudder] pwm_min/pwm_max/pwm_trim/reversed")
    return SurfaceMapping("pwm", full_throw=cfg.full_throw, servo=servo,
                          sources=(("full_throw", "[rudder] full_throw"),
                                   ("servo range", servo.source)))


def array_element(c: TopicColumns, cfg: ReadConfig, name: str, what: str) -> np.ndarray:
    """Element ``servo_index`` of the array field ``name`` of every message (NaN where a
    message is shorter)."""
    col = c.get(name)
    if cfg.servo_index is None:
        width = (np.diff(col.offsets).max(initial=0) if isinstance(col, Ragged)
                 else np.shape(col)[1] if np.ndim(col) == 2 else 0)
        raise LogError(f"{c.topic} ({c.schema}) has {name}[{width}] ({what}): set [rudder] "
                       "servo_index (the element that drives the side-force surface) in the "
                       "config")
    i = cfg.servo_index
    if isinstance(col, Ragged):
        widths = np.diff(col.offsets)
        v = np.full(len(col), np.nan)
        ok = widths > i
        v[ok] = col.values[col.offsets[:-1][ok] + i]
    else:
        arr = np.asarray(col, dtype=float)
        if arr.ndim != 2 or arr.shape[1] <= i:
            raise LogError(f"{c.topic}: servo_index {i} out of range: {name} has "
                           f"{arr.shape[1] if arr.ndim == 2 else 0} elements")
        v = arr[:, i]
    if not np.any(np.isfinite(v)):
        raise LogError(f"{c.topic}: servo_index {i} out of range: {name} has fewer elements "
                       "in every message")
    return np.asarray(v, dtype=float)


def _actuator_control(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
    t, clock, notes = header_time(c, cfg)
    raw = array_element(c, cfg, "controls", "normalized actuator controls")
    if c.has("group_mix"):
        groups = np.asarray(c.get("group_mix"), dtype=int)
        kinds = np.unique(groups)
        if len(kinds) > 1:
            keep = groups == (0 if 0 in kinds else kinds[0])
            t, raw = t[keep], raw[keep]
            c = replace(c, log_time=c.log_time[keep])
            notes.append(f"mixer groups {kinds.tolist()} on one topic: group "
                         f"{int(groups[keep][0])} kept")
    m = surface_mapping(cfg, "normalized", f"{c.topic} (ActuatorControl)")
    return signal(role, c, t, clock, {"delta_r": m.to_rad(raw)},
                  [*notes, f"controls[{cfg.servo_index}]", m.describe()])


def _rc_out(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
    t, clock, notes = header_time(c, cfg)
    raw = array_element(c, cfg, "channels", "servo outputs, PWM us")
    unused = (raw <= 0) | (raw >= 65535)  # MAVLink: 0 or UINT16_MAX = channel not used
    raw = np.where(unused, np.nan, raw)
    m = surface_mapping(cfg, "pwm", f"{c.topic} (RCOut)")
    if np.all(unused):
        raise LogError(f"{c.topic}: channels[{cfg.servo_index}] is never used (0 or 65535 in "
                       "every message): check [rudder] servo_index")
    return signal(role, c, t, clock, {"delta_r": m.to_rad(raw)},
                  [*notes, f"channels[{cfg.servo_index}] (PWM us; 0/65535 = unused: NaN)",
                   m.describe()])


# ------------------------------------------------------------------------------ yaw rate
def _imu(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
    t, clock, notes = header_time(c, cfg)
    q = quat(c, "orientation")
    w = np.stack([f64(c, f"angular_velocity.{k}") for k in "xyz"], axis=-1)
    if np.all(np.linalg.norm(q, axis=1) < 0.5):  # data_raw: orientation not given
        w_world = w
        notes.append("no orientation: body z rate taken as the world z rate (level flight)")
    else:
        w_world = body_to_world(q, w)
    world = world_of(c, cfg)
    r = frames.enu_yaw_rate_to_psi_rate(w_world[:, 2]) if world == "enu" else w_world[:, 2]
    return signal(role, c, t, clock, {"r": r},
                  [*notes, "yaw rate: body angular velocity rotated by the orientation"])


# ----------------------------------------------------------------------------- geodesy
def _home(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
    t, clock, notes = header_time(c, cfg)
    x, y = to_paper("enu", f64(c, "position.x"), f64(c, "position.y"))
    vals = {"lat": f64(c, "geo.latitude"), "lon": f64(c, "geo.longitude"),
            "alt": f64(c, "geo.altitude"), "x": x, "y": y}
    return signal(role, c, t, clock, vals,
                  [*notes, "home: WGS-84 geo and its local ENU position"])


def _navsat(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
    t, clock, notes = header_time(c, cfg)
    lat, lon, alt = f64(c, "latitude"), f64(c, "longitude"), f64(c, "altitude")
    if c.has("status.status"):
        nofix = np.asarray(c.get("status.status"), dtype=int) < 0  # STATUS_NO_FIX = -1
        lat, lon = np.where(nofix, np.nan, lat), np.where(nofix, np.nan, lon)
    return signal(role, c, t, clock, {"lat": lat, "lon": lon, "alt": alt},
                  [*notes, "NavSatFix, fixes without a fix (status -1) dropped"])


# ----------------------------------------------------------------------------- mission
_WP = "waypoints[]."
_WP_FIELDS = ("frame", "command", "x_lat", "y_long", "z_alt")


def _mission(c: TopicColumns, cfg: ReadConfig, role: str) -> RoleSignal:
    t, clock, notes = log_time(c, cfg)
    cols = {k: c.get(_WP + k) for k in _WP_FIELDS}
    if not all(isinstance(v, Ragged) for v in cols.values()):
        raise LogError(f"{c.topic}: WaypointList without waypoints[] fields")
    last = {k: np.asarray(v.row(-1)) for k, v in cols.items()}  # type: ignore[union-attr]
    cmd, frame = last["command"].astype(int), last["frame"].astype(int)
    is_wp = cmd == NAV_WAYPOINT
    glob = is_wp & np.isin(frame, list(GLOBAL_FRAMES))
    local = is_wp & np.isin(frame, list(LOCAL_FRAMES))
    keep = glob | local
    skipped = sorted(set(cmd[~is_wp].tolist()))
    if skipped:
        notes.append(f"{int((~is_wp).sum())} mission item(s) that are not NAV_WAYPOINT "
                     f"(commands {skipped}) skipped")
    if np.any(is_wp & ~keep):
        notes.append(f"waypoints in frames {sorted(set(frame[is_wp & ~keep].tolist()))} "
                     "(body or unknown) skipped")
    x = np.full(len(cmd), np.nan)
    y = np.full(len(cmd), np.nan)
    for f, kind in LOCAL_FRAMES.items():
        sel = is_wp & (frame == f)
        x[sel], y[sel] = to_paper(kind, last["x_lat"][sel], last["y_long"][sel])
    rel = np.array([GLOBAL_FRAMES.get(int(f)) == "relative" for f in frame], dtype=bool)
    vals = {"x": x[keep], "y": y[keep],
            "lat": np.where(glob, last["x_lat"], np.nan)[keep],
            "lon": np.where(glob, last["y_long"], np.nan)[keep],
            "alt": last["z_alt"].astype(float)[keep], "relative_alt": rel[keep].astype(float)}
    notes.append(f"last of {len(cols['command'])} WaypointList message(s): {int(keep.sum())} "
                 "waypoint(s)")
    return signal(role, c, t[-1:], clock, vals, notes)


def _pair_offset(fix: RoleSignal, pose: RoleSignal) -> tuple[float, float, float, float,
                                                              float, str]:
    """(ref lat, lon, alt, north offset, east offset, note): the local position of the
    reference fix, from every fix paired with the pose interpolated at its time."""
    same = fix.clock == pose.clock
    tf = fix.t_ns if same else fix.log_ns
    tp = pose.t_ns if same else pose.log_ns
    ok = np.isfinite(fix.values["lat"]) & np.isfinite(fix.values["lon"]) & \
        (tf >= tp.min()) & (tf <= tp.max())
    if ok.sum() < 1:
        raise LogError(f"{fix.topic}: no fix during the pose topic's span: cannot tie the "
                       "mission's latitude/longitude to the local frame")
    o = np.argsort(tp, kind="stable")
    px = np.interp(tf[ok], tp[o], pose.values["x"][o])
    py = np.interp(tf[ok], tp[o], pose.values["y"][o])
    lat, lon, alt = (fix.values[k][ok] for k in ("lat", "lon", "alt"))
    ref = (float(lat[0]), float(lon[0]), float(alt[0]))
    n, e, _ = geodetic_to_ned(lat, lon, alt, *ref)
    dn, de = px - n, py - e
    on, oe = float(np.median(dn)), float(np.median(de))
    rms = float(np.sqrt(np.mean((dn - on) ** 2 + (de - oe) ** 2)))
    note = (f"no home position: local frame tied to {fix.topic} by {int(ok.sum())} fixes "
            f"paired with the pose (median offset; residual {rms:.2f} m rms)")
    return *ref, on, oe, note


def georeference(wp: RoleSignal, home: RoleSignal | None, fix: RoleSignal | None,
                 pose: RoleSignal) -> RoleSignal:
    """The mission's latitude/longitude waypoints in the local frame (paper x north, y east).

    Through the home position (the last HomePosition: geodetic and local), as
    ``geodetic_to_ned(waypoint, home) + home local``; without one, through the NavSatFix
    topic paired with the pose. ArduPilot's mission item 0 is the home position: a first
    waypoint within 1 m of home is dropped.

    Raises
    ------
    LogError
        Latitude/longitude waypoints and neither a home position nor a NavSatFix topic.
    """
    lat, lon = wp.values["lat"], wp.values["lon"]
    geo = np.isfinite(lat) & np.isfinite(lon)
    x, y = wp.values["x"].copy(), wp.values["y"].copy()
    notes = list(wp.notes)
    if np.any(geo):
        if home is not None and len(home.t_ns):
            ref = (float(home.values["lat"][-1]), float(home.values["lon"][-1]),
                   float(home.values["alt"][-1]))
            on, oe = float(home.values["x"][-1]), float(home.values["y"][-1])
            notes.append(f"latitude/longitude about the home position of {home.topic} "
                         f"({ref[0]:.7f}, {ref[1]:.7f}; local {on:.2f} m N, {oe:.2f} m E), "
                         "WGS-84 to local NED (pymap3d)")
        elif fix is not None and len(fix.t_ns):
            *ref_l, on, oe, note = _pair_offset(fix, pose)
            ref = (ref_l[0], ref_l[1], ref_l[2])
            notes.append(note)
        else:
            raise LogError(
                f"{wp.topic}: the mission is in latitude/longitude but the log has no home "
                "position (mavros_msgs/HomePosition) and no NavSatFix topic to tie it to the "
                "local frame; name one with [topics] home or [topics] global in the config, or "
                "give the waypoints as a file")
        alt = np.where(wp.values["relative_alt"] > 0, ref[2] + wp.values["alt"],
                       wp.values["alt"])
        n, e, _ = geodetic_to_ned(lat[geo], lon[geo], alt[geo], *ref)
        x[geo], y[geo] = n + on, e + oe
        if home is not None and geo[0] and len(x) > 1 and \
                np.hypot(x[0] - on, y[0] - oe) < 1.0:
            x, y, geo = x[1:], y[1:], geo[1:]
            notes.append("first item at the home position (ArduPilot's mission item 0): "
                         "dropped")
    return replace(wp, values={"x": x, "y": y}, notes=tuple(notes))


#: (role, type) -> Adapter for MAVROS.
TABLE: dict[tuple[str, str], Adapter] = {
    ("airspeed", VFR): Adapter(FieldRequest((*HDR, "airspeed")), _vfr_hud),
    ("airspeed", VFR_ROS1): Adapter(FieldRequest((*HDR, "airspeed")), _vfr_hud),
    ("rudder", ACTUATOR): Adapter(FieldRequest((*HDR, "group_mix", "controls")),
                                  _actuator_control),
    ("rudder", RCOUT): Adapter(FieldRequest((*HDR, "channels")), _rc_out),
    ("waypoints", WPLIST): Adapter(FieldRequest(tuple(_WP + k for k in _WP_FIELDS)), _mission),
    ("home", HOME): Adapter(FieldRequest((*HDR, "geo.latitude", "geo.longitude",
                                          "geo.altitude", "position.x", "position.y")), _home),
    ("global", NAVSAT): Adapter(FieldRequest((*HDR, "latitude", "longitude", "altitude",
                                              "status.status")), _navsat),
    ("yaw_rate", IMU): Adapter(FieldRequest((*HDR, *(f"orientation.{k}" for k in "xyzw"),
                                             *(f"angular_velocity.{k}" for k in "xyz")), FRAME),
                               _imu),
}
