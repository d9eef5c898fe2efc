"""Write a simulated flight as an ArduPlane DataFlash log (.bin), with the messages and
rates an ArduPlane logs (formats of AP_Logger LogStructure.h, ArduPilot 4.x).

Order: FMT records, UNIT/MULT/FMTU, PARM (servo functions and ranges: SERVO4 is the
rudder, ``SERVO4_FUNCTION = 21``), MSG, ORGN (EKF origin and home), CMD (the mission:
CMD 0 home at the first waypoint, then one NAV_WAYPOINT per waypoint), then in TimeUS
order: ATT, POS, XKF1, XKF2 (EKF core 0) and RCOU at 25 Hz, IMU at the simulation's
output rate, ARSP at 10 Hz, GPS at 5 Hz. NED world, FRD body, degrees and centi-units as
the formats say; the rudder's PWM is the inverse of :func:`sttlog.io.surface.pwm_to_normalized`
of ``delta_r / full_throw``. TimeUS: us since boot, boot :data:`BOOT_S` before the flight;
GPS week/ms from the flight's Unix start time. Latitude/longitude (POS, CMD, GPS) are
the local positions offset from the origin as ArduPilot does (:func:`sttlog.geodetic.
ardupilot_offset`).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from sttlog.atomic import atomic_output
from sttlog.frames import ned_attitude_from_euler_deg, world_to_body
from sttlog.geodetic import ardupilot_offset
from sttlog.io.surface import ServoRange
from sttlog.sim.dataflash_writer import MsgDef, encode, header_records, interleave
from sttlog.sim.mcap_out import truth_path, write_truth
from sttlog.sim.result import SimResult

BOOT_S = 30.0
#: The EKF origin and home: ArduPilot SITL's default location (CMAC), deg, deg, m AMSL.
ORIGIN = (-35.363261, 149.165230, 584.0)
#: SERVOn_FUNCTION of outputs 1..4: aileron, elevator, throttle, rudder.
SERVO_FUNCTIONS = (4, 19, 70, 21)
RUDDER_SERVO = 4
DEFAULT_SERVO = ServoRange(1100.0, 1900.0, 1500.0, False, "simulated SERVO4_*")
GPS_EPOCH_UNIX, LEAP_S = 315_964_800, 18

_C14 = tuple(f"C{i}" for i in range(1, 15))
DEFS: dict[str, MsgDef] = {d.name: d for d in (
    MsgDef(0x84, "PARM", "QNff", ("TimeUS", "Name", "Value", "Default"), "s---", "F---"),
    MsgDef(0x85, "MSG", "QZ", ("TimeUS", "Message"), "s-", "F-"),
    MsgDef(0x86, "ORGN", "QBLLe", ("TimeUS", "Type", "Lat", "Lng", "Alt"), "s#DUm", "F-GGB"),
    MsgDef(0x87, "CMD", "QHHHffffLLfB", ("TimeUS", "CTot", "CNum", "CId", "Prm1", "Prm2",
                                         "Prm3", "Prm4", "Lat", "Lng", "Alt", "Frame"),
           "s-------DUm-", "F-------GG0-"),
    MsgDef(0x88, "ATT", "QffffffB", ("TimeUS", "DesRoll", "Roll", "DesPitch", "Pitch",
                                     "DesYaw", "Yaw", "AEKF"), "sddddhh-", "F000000-"),
    MsgDef(0x89, "POS", "QLLfff", ("TimeUS", "Lat", "Lng", "Alt", "RelHomeAlt",
                                   "RelOriginAlt"), "sDUmmm", "FGG000"),
    MsgDef(0x8A, "XKF1", "QBccCfffffffccce", ("TimeUS", "C", "Roll", "Pitch", "Yaw", "VN",
                                              "VE", "VD", "dPD", "PN", "PE", "PD", "GX", "GY",
                                              "GZ", "OH"),
           "s#ddhnnnnmmmkkkm", "F-BBB0000000BBBB"),
    MsgDef(0x8B, "XKF2", "QBccccchhhhhhfff", ("TimeUS", "C", "AX", "AY", "AZ", "VWN", "VWE",
                                              "MN", "ME", "MD", "MX", "MY", "MZ", "IDX", "IDY",
                                              "IS"),
           "s#---nnGGGGGGoor", "F----BBCCCCCC000"),
    MsgDef(0x8C, "ARSP", "QBffcffBBffB", ("TimeUS", "I", "Airspeed", "DiffPress", "Temp",
                                          "RawPress", "Offset", "U", "H", "Hp", "TR", "Pri"),
           "s#nPOPP-----", "F-00B00-----"),
    MsgDef(0x8D, "IMU", "QBffffffIIfBBHH", ("TimeUS", "I", "GyrX", "GyrY", "GyrZ", "AccX",
                                            "AccY", "AccZ", "EG", "EA", "T", "GH", "AH", "GHz",
                                            "AHz"),
           "s#EEEooo--O--zz", "F-000000-----00"),
    MsgDef(0x8E, "RCOU", "Q" + "H" * 14, ("TimeUS", *_C14), "s" + "Y" * 14, "F" + "-" * 14),
    MsgDef(0x8F, "GPS", "QBBIHBcLLeffffB", ("TimeUS", "I", "Status", "GMS", "GWk", "NSats",
                                            "HDop", "Lat", "Lng", "Alt", "Spd", "GCrs", "VZ",
                                            "Yaw", "U"),
           "s#-s-S-DUmnhnh-", "F--C-0BGGB000--"),
)}


def normalized_to_pwm(n: np.ndarray, rng: ServoRange) -> np.ndarray:
    """Normalized command in [-1, 1] -> PWM us, the inverse of ``pwm_to_normalized``
    (piecewise about the trim; reversed first); whole microseconds, as RCOU logs them."""
    v = np.clip(np.asarray(n, dtype=float), -1.0, 1.0)
    v = -v if rng.reversed else v
    pwm = np.where(v >= 0, rng.trim_us + v * (rng.max_us - rng.trim_us),
                   rng.trim_us + v * (rng.trim_us - rng.min_us))
    return np.rint(pwm)


def servo_params(rudder: ServoRange) -> dict[str, float]:
    """SERVO1..14_FUNCTION and SERVO1..4_MIN/MAX/TRIM/REVERSED of the simulated airframe."""
    p: dict[str, float] = {}
    for n in range(1, 15):
        f = SERVO_FUNCTIONS[n - 1] if n <= len(SERVO_FUNCTIONS) else 0
        p[f"SERVO{n}_FUNCTION"] = float(f)
        if n <= len(SERVO_FUNCTIONS):
            r = rudder if n == RUDDER_SERVO else DEFAULT_SERVO
            p.update({f"SERVO{n}_MIN": r.min_us, f"SERVO{n}_MAX": r.max_us,
                      f"SERVO{n}_TRIM": r.trim_us, f"SERVO{n}_REVERSED": float(r.reversed)})
    p.update({"AHRS_EKF_TYPE": 3.0, "EK3_ENABLE": 1.0, "ARSPD_TYPE": 1.0, "LOG_BITMASK": 65535.0})
    return p


def _every(rate: float, want_hz: float) -> int:
    return max(1, round(rate / want_hz))


def dataflash_bytes(result: SimResult, *, full_throw: float | None = None,
                    rudder: ServoRange = DEFAULT_SERVO, airspeed: bool = True,
                    params: dict[str, float] | None = None,
                    messages: tuple[str, ...] | None = None) -> bytes:
    """The whole .bin of ``result``'s measured signals.

    ``full_throw``: rad at normalized +1 (default: the model's delta_max); ``rudder``: the
    rudder's SERVO4 range; ``params``: replace the PARM records; ``messages``: only these
    message types (the tests' logs without one).
    """
    cfg, me = result.config, result.measured
    throw = full_throw if full_throw is not None else cfg.model.delta_max
    n = len(me.t)
    us = np.round((BOOT_S + me.t) * 1e6).astype(np.int64)
    t_start = int(us[0])  # the log starts with the flight: PARM, ORGN, CMD first
    lat0, lon0, alt0 = ORIGIN
    lat, lon = ardupilot_offset(me.x, me.y, lat0, lon0)  # as the AHRS logs POS
    alt = np.full(n, alt0 + cfg.altitude)
    yaw = np.degrees(np.mod(me.psi, 2 * math.pi))
    pitch = np.full(n, math.degrees(cfg.pitch))
    q = ned_attitude_from_euler_deg(np.zeros(n), pitch, yaw)
    gyro = world_to_body(q, np.stack([np.zeros(n), np.zeros(n), me.r], axis=-1))
    keep = set(messages) if messages is not None else set(DEFS)
    if not airspeed:
        keep.discard("ARSP")
    blocks = header_records([DEFS[k] for k in DEFS if k in keep], t_start)

    def add(name: str, rows: np.ndarray | slice, cols: dict[str, object]) -> None:
        if name not in keep:
            return
        k = len(us[rows])
        blocks.append((us[rows], encode(DEFS[name], k, {"TimeUS": us[rows], **cols})))

    p = servo_params(rudder) if params is None else params
    if "PARM" in keep:
        blocks.append((np.full(len(p), t_start), encode(DEFS["PARM"], len(p), {
            "TimeUS": t_start, "Name": [k.encode() for k in p], "Value": list(p.values()),
            "Default": list(p.values())})))
    if "MSG" in keep:
        blocks.append((np.array([t_start]), encode(DEFS["MSG"], 1, {
            "TimeUS": t_start, "Message": b"ArduPlane V4.5.7 (sttlog simulate)"})))
    if "ORGN" in keep:
        blocks.append((np.full(2, t_start), encode(DEFS["ORGN"], 2, {
            "TimeUS": t_start, "Type": [0, 1], "Lat": lat0, "Lng": lon0, "Alt": alt0})))
    wp = result.waypoints
    m = len(wp)
    wlat, wlon = ardupilot_offset(wp[:, 0], wp[:, 1], lat0, lon0)
    if "CMD" in keep:
        blocks.append((np.full(m, t_start + 1000), encode(DEFS["CMD"], m, {
            "TimeUS": t_start + 1000, "CTot": m, "CNum": np.arange(m), "CId": 16,
            "Lat": wlat, "Lng": wlon, "Alt": np.r_[alt0, np.full(m - 1, cfg.altitude)],
            "Frame": np.r_[0, np.full(m - 1, 3)]})))
    rate = cfg.rate_hz
    s25 = slice(None, None, _every(rate, 25.0))
    add("ATT", s25, {"DesPitch": pitch[s25], "Pitch": pitch[s25], "DesYaw": yaw[s25],
                     "Yaw": yaw[s25], "AEKF": 3})
    add("POS", s25, {"Lat": lat[s25], "Lng": lon[s25], "Alt": alt[s25],
                     "RelHomeAlt": cfg.altitude, "RelOriginAlt": cfg.altitude})
    add("XKF1", s25, {"C": 0, "Pitch": pitch[s25], "Yaw": yaw[s25], "VN": me.vx[s25],
                      "VE": me.vy[s25], "PN": me.x[s25], "PE": me.y[s25], "PD": -cfg.altitude,
                      "OH": alt0})
    add("XKF2", s25, {"C": 0, "VWN": me.wx[s25], "VWE": me.wy[s25]})
    pwm = normalized_to_pwm(me.delta_r[s25] / throw, rudder)
    out = {c: (1500.0 if i < 3 else 0.0) for i, c in enumerate(_C14)}
    out["C3"] = 1400.0
    add("RCOU", s25, {**out, f"C{RUDDER_SERVO}": pwm})
    add("IMU", slice(None), {"I": 0, "GyrX": gyro[:, 0], "GyrY": gyro[:, 1],
                             "GyrZ": gyro[:, 2], "AccZ": -9.80665, "T": 45.0, "GH": 1, "AH": 1,
                             "GHz": 1000, "AHz": 1000})
    s10 = slice(None, None, _every(rate, 10.0))
    add("ARSP", s10, {"I": 0, "Airspeed": me.airspeed[s10], "Temp": 25.0, "U": 1, "H": 1,
                      "Hp": 1.0})
    s5 = slice(None, None, _every(rate, 5.0))
    gps_s = cfg.t0 + me.t[s5] + LEAP_S - GPS_EPOCH_UNIX
    week = np.floor(gps_s / 604_800.0)
    add("GPS", s5, {"I": 0, "Status": 3, "GMS": gps_s - week * 604_800.0,  # s (ms stored)
                    "GWk": week, "NSats": 14, "HDop": 0.7, "Lat": lat[s5], "Lng": lon[s5],
                    "Alt": alt[s5], "Spd": np.hypot(me.vx[s5], me.vy[s5]),
                    "GCrs": np.degrees(np.mod(np.arctan2(me.vy[s5], me.vx[s5]), 2 * math.pi)),
                    "U": 1})
    return interleave(blocks)


def write_dataflash(result: SimResult, path: str | os.PathLike[str], *,
                    full_throw: float | None = None, rudder: ServoRange = DEFAULT_SERVO,
                    airspeed: bool = True, truth_json: bool = True) -> Path:
    """Write ``result`` as an ArduPlane DataFlash log at ``path`` (.bin), atomically, truth
    JSON beside it. Read it back with ``[rudder] full_throw = <full_throw>`` (default: the
    model's delta_max)."""
    data = dataflash_bytes(result, full_throw=full_throw, rudder=rudder, airspeed=airspeed)
    out = Path(path)
    with atomic_output(out) as fh:
        fh.write(data)
    if truth_json:
        write_truth(result, truth_path(out))
    return out
