"""Simulated ULogs of older PX4 generations, with the topics and field names each logs.

Field lists follow PX4's msg/ definitions of the release (checked against px4_msgs and a
PX4 1.11.3 flight log); topics and parameters:

- ``1.11``: ``vehicle_local_position`` and ``vehicle_attitude`` without
  ``timestamp_sample``, ``sensor_combined`` (``gyro_rad``, the only body rate logged by
  default), ``wind_estimate`` (WindEstimate, with ``tas_scale``), ``airspeed`` (the sensor
  topic: ``indicated_airspeed_m_s``, ``true_airspeed_m_s``), ``actuator_controls_0``
  (``control[2]``: the yaw command, normalized) and ``actuator_outputs`` (PWM: the AERT
  mixer's order, aileron, elevator, rudder, throttle on outputs 1-4), no mission topic.
  Parameters ``PWM_MIN``/``PWM_MAX``/``PWM_DISARMED``, ``PWM_MAIN_MIN<n>``/``MAX<n>`` (-1:
  the global, except the rudder's own 1100/1900 us), ``PWM_MAIN_TRIM<n>`` (rudder 0.05) and
  ``PWM_MAIN_REV<n>`` (rudder reversed).
- ``1.12``: local position and attitude with ``timestamp_sample``,
  ``vehicle_angular_velocity`` (``xyz``), ``wind`` and ``airspeed_wind`` (AirspeedWind,
  ``source``), ``airspeed_validated`` with the 1.12 names (``calibrated_airspeed_m_s``),
  ``actuator_controls_0``, ``actuator_outputs``, ``position_setpoint_triplet`` (nested
  ``previous``/``current``/``next`` PositionSetpoint) and ``vehicle_gps_position``
  (``time_utc_usec``, ``timestamp_time_relative``). Parameters renamed ``PWM_MAIN_MIN``/
  ``PWM_MAIN_MAX``/``PWM_MAIN_DISARM``; rudder trim -0.04, not reversed.

Both carry one ``parameter_update`` message stamped 0, as real logs do. The rudder's
normalized command is ``control = delta_r / full_throw``; its PWM is PX4's mixer output
``pwm = mid + u (max - min) / 2`` with ``u = +-clip(control + trim, -1, 1)`` (- when
reversed).
"""

from __future__ import annotations

import struct

import numpy as np

from sttlog.frames import quaternion_from_euler, world_to_body
from sttlog.geodetic import reproject
from sttlog.sim import ulog_writer as uw
from sttlog.sim.result import SimResult
from sttlog.sim.ulog_writer import Field

GENERATIONS = ("1.11", "1.12", "current")
REF = (47.397742, 8.545594)  # ref_lat, ref_lon, deg
BOOT_S = 20.0
#: UTC, us, at boot time 0 of the 1.12 log (2021-06-15T10:00:00Z).
UTC_AT_BOOT_US = 1_623_751_200_000_000
#: The GPS fix's age at publication, us (timestamp_time_relative).
GPS_FIX_AGE_US = -20_000
#: Output (0-based) of the rudder in the AERT mixer: aileron, elevator, rudder, throttle.
RUDDER_OUTPUT = 2
#: Rudder output PWM parameters of each generation: (min, max, trim, reversed).
RUDDER_PWM = {"1.11": (1100, 1900, 0.05, True), "1.12": (1000, 2000, -0.04, False)}

_F, _U64, _U8, _B = "float", "uint64_t", "uint8_t", "bool"


def _floats(*names: str) -> list[Field]:
    return [Field(_F, k) for k in names]


_LPOS_FLOATS = _floats("x", "y", "z", "vx", "vy", "vz", "heading", "ref_alt")
_LPOS_FLAGS = [Field(_B, k) for k in ("xy_valid", "z_valid", "v_xy_valid", "v_z_valid")]
_SETPOINT = [Field(_U64, "timestamp"), Field("double", "lat"), Field("double", "lon"),
             *_floats("vx", "vy", "vz", "alt", "yaw", "yawspeed", "loiter_radius",
                      "acceptance_radius", "cruising_speed", "cruising_throttle"),
             Field(_B, "valid"), Field(_U8, "type"), Field(_B, "velocity_valid"),
             Field(_U8, "velocity_frame"), Field(_B, "alt_valid"), Field(_B, "yaw_valid"),
             Field(_B, "yawspeed_valid"), Field("int8_t", "landing_gear"),
             Field("int8_t", "loiter_direction"), Field(_B, "disable_weather_vane")]
_PARAM_UPDATE = [Field(_U64, "timestamp"), Field("uint32_t", "instance"),
                 Field("uint32_t", "get_count"), Field("uint32_t", "set_count"),
                 Field("uint32_t", "find_count"), Field("uint32_t", "export_count"),
                 Field("uint16_t", "active"), Field("uint16_t", "changed"),
                 Field("uint16_t", "custom_default")]
_WIND_TAIL = ("variance_north", "variance_east", "tas_innov", "tas_innov_var")

FORMATS: dict[str, dict[str, list[Field]]] = {
    "1.11": {
        "vehicle_local_position": [
            Field(_U64, "timestamp"), Field(_U64, "ref_timestamp"), Field("double", "ref_lat"),
            Field("double", "ref_lon"), *_LPOS_FLOATS, *_LPOS_FLAGS],
        "vehicle_attitude": [Field(_U64, "timestamp"), Field(_F, "q", 4),
                             Field(_F, "delta_q_reset", 4), Field(_U8, "quat_reset_counter")],
        "sensor_combined": [
            Field(_U64, "timestamp"), Field(_F, "gyro_rad", 3),
            Field("uint32_t", "gyro_integral_dt"),
            Field("int32_t", "accelerometer_timestamp_relative"),
            Field(_F, "accelerometer_m_s2", 3), Field("uint32_t", "accelerometer_integral_dt"),
            Field(_U8, "accelerometer_clipping")],
        "wind_estimate": [Field(_U64, "timestamp"),
                          *_floats("windspeed_north", "windspeed_east", *_WIND_TAIL,
                                   "tas_scale", "beta_innov", "beta_innov_var")],
        "airspeed": [Field(_U64, "timestamp"),
                     *_floats("indicated_airspeed_m_s", "true_airspeed_m_s",
                              "air_temperature_celsius", "confidence")],
    },
    "1.12": {
        "vehicle_local_position": [
            Field(_U64, "timestamp"), Field(_U64, "timestamp_sample"),
            Field(_U64, "ref_timestamp"), Field("double", "ref_lat"), Field("double", "ref_lon"),
            *_LPOS_FLOATS, *_LPOS_FLAGS],
        "vehicle_attitude": [Field(_U64, "timestamp"), Field(_U64, "timestamp_sample"),
                             Field(_F, "q", 4), Field(_F, "delta_q_reset", 4),
                             Field(_U8, "quat_reset_counter")],
        "vehicle_angular_velocity": [Field(_U64, "timestamp"), Field(_U64, "timestamp_sample"),
                                     Field(_F, "xyz", 3)],
        "wind": [Field(_U64, "timestamp"), Field(_U64, "timestamp_sample"),
                 *_floats("windspeed_north", "windspeed_east", *_WIND_TAIL, "beta_innov",
                          "beta_innov_var")],
        "airspeed_wind": [Field(_U64, "timestamp"), Field(_U64, "timestamp_sample"),
                          *_floats("windspeed_north", "windspeed_east", *_WIND_TAIL,
                                   "tas_scale", "beta_innov", "beta_innov_var"),
                          Field(_U8, "source")],
        "airspeed_validated": [
            Field(_U64, "timestamp"),
            *_floats("indicated_airspeed_m_s", "calibrated_airspeed_m_s", "true_airspeed_m_s",
                     "calibrated_ground_minus_wind_m_s", "true_ground_minus_wind_m_s"),
            Field(_B, "airspeed_sensor_measurement_valid"),
            Field("int8_t", "selected_airspeed_index")],
        "position_setpoint_triplet": [
            Field(_U64, "timestamp"), Field("position_setpoint", "previous"),
            Field("position_setpoint", "current"), Field("position_setpoint", "next")],
        "vehicle_gps_position": [
            Field(_U64, "timestamp"), Field(_U64, "time_utc_usec"),
            *(Field("int32_t", k) for k in ("lat", "lon", "alt", "alt_ellipsoid")),
            *_floats("s_variance_m_s", "c_variance_rad", "eph", "epv", "hdop", "vdop"),
            Field("int32_t", "noise_per_ms"), Field("int32_t", "jamming_indicator"),
            *_floats("vel_m_s", "vel_n_m_s", "vel_e_m_s", "vel_d_m_s", "cog_rad"),
            Field("int32_t", "timestamp_time_relative"), *_floats("heading", "heading_offset"),
            Field(_U8, "fix_type"), Field(_U8, "jamming_state"), Field(_B, "vel_ned_valid"),
            Field(_U8, "satellites_used"), Field(_U8, "selected")],
    },
}
for _g in ("1.11", "1.12"):
    FORMATS[_g].update({
        "actuator_controls_0": [Field(_U64, "timestamp"), Field(_U64, "timestamp_sample"),
                                Field(_F, "control", 8)],
        "actuator_outputs": [Field(_U64, "timestamp"), Field("uint32_t", "noutputs"),
                             Field(_F, "output", 16)],
        "parameter_update": _PARAM_UPDATE,
    })
#: Nested types a generation's topics use: name -> fields.
NESTED: dict[str, dict[str, list[Field]]] = {"1.11": {},
                                             "1.12": {"position_setpoint": _SETPOINT}}


def rudder_pwm(control: np.ndarray, lo: float, hi: float, trim: float, rev: bool
               ) -> np.ndarray:
    """PX4's mixer-era PWM of a normalized command (module docstring)."""
    u = np.clip(np.asarray(control, dtype=float) + trim, -1.0, 1.0)
    return (hi + lo) / 2.0 + (-u if rev else u) * (hi - lo) / 2.0


def _surfaces(result: SimResult, full_throw: float, gen: str
              ) -> tuple[np.ndarray, np.ndarray]:
    """actuator_controls_0 control[8] and actuator_outputs output[16] of the flight."""
    me = result.measured
    n, t = len(me.t), me.t
    ctl = np.zeros((n, 8))
    ctl[:, 0] = 0.3 * np.sin(2 * np.pi * t / 7.3)  # roll: unrelated to the yaw command
    ctl[:, 1] = 0.1 * np.cos(2 * np.pi * t / 11.0)  # pitch
    ctl[:, 2] = me.delta_r / full_throw  # yaw
    ctl[:, 3] = 0.6 + 0.05 * np.sin(2 * np.pi * t / 17.0)  # throttle
    out = np.zeros((n, 16))
    out[:, :8] = 900.0
    out[:, 0] = rudder_pwm(ctl[:, 0], 1000, 2000, 0.0, False)
    out[:, 1] = rudder_pwm(ctl[:, 1], 1000, 2000, 0.0, False)
    out[:, RUDDER_OUTPUT] = rudder_pwm(ctl[:, 2], *RUDDER_PWM[gen])
    out[:, 3] = 1000.0 + 1000.0 * ctl[:, 3]
    return ctl, out


def generation_columns(result: SimResult, gen: str, full_throw: float
                       ) -> dict[str, dict[str, np.ndarray]]:
    """The measured flight as the ULog topic columns of PX4 ``gen`` (NED/FRD, us since boot)."""
    cfg, me = result.config, result.measured
    n = len(me.t)
    us = np.round((BOOT_S + me.t) * 1e6).astype(np.int64)
    q_xyzw = quaternion_from_euler(me.psi, -cfg.pitch)  # FRD pitch: nose up positive
    q_wxyz = np.concatenate([q_xyzw[:, 3:], q_xyzw[:, :3]], axis=1)
    rate = world_to_body(q_xyzw, np.stack([np.zeros(n), np.zeros(n), me.r], axis=-1))
    z, one = np.zeros(n), np.ones(n)
    ctl, out = _surfaces(result, full_throw, gen)
    w = slice(None, None, cfg.wind_every)
    lpos = {"timestamp": us, "timestamp_sample": us, "ref_timestamp": np.full(n, us[0]),
            "ref_lat": np.full(n, REF[0]), "ref_lon": np.full(n, REF[1]), "x": me.x,
            "y": me.y, "z": np.full(n, -cfg.altitude), "vx": me.vx, "vy": me.vy, "vz": z,
            "heading": np.angle(np.exp(1j * me.psi)), "ref_alt": np.full(n, 488.0),
            "xy_valid": one, "z_valid": one, "v_xy_valid": one, "v_z_valid": one}
    wind = {"timestamp": us[w], "timestamp_sample": us[w], "windspeed_north": me.wx[w],
            "windspeed_east": me.wy[w], "tas_scale": one[w], "source": one[w],
            **{k: z[w] for k in (*_WIND_TAIL, "beta_innov", "beta_innov_var")}}
    cols: dict[str, dict[str, np.ndarray]] = {
        "vehicle_local_position": lpos,
        "vehicle_attitude": {"timestamp": us, "timestamp_sample": us, "q": q_wxyz,
                             "delta_q_reset": np.zeros((n, 4)), "quat_reset_counter": z},
        "actuator_controls_0": {"timestamp": us, "timestamp_sample": us, "control": ctl},
        "actuator_outputs": {"timestamp": us, "noutputs": np.full(n, 8), "output": out},
        "parameter_update": {"timestamp": np.zeros(1, dtype=np.int64),
                             **{k.name: np.zeros(1) for k in _PARAM_UPDATE[1:]}},
    }
    if gen == "1.11":
        cols["sensor_combined"] = {
            "timestamp": us, "gyro_rad": rate, "gyro_integral_dt": np.full(n, 4000),
            "accelerometer_timestamp_relative": z, "accelerometer_integral_dt": np.full(n, 4000),
            "accelerometer_m_s2": np.tile([0.0, 0.0, -9.81], (n, 1)),
            "accelerometer_clipping": z}
        cols["wind_estimate"] = wind
        cols["airspeed"] = {"timestamp": us, "indicated_airspeed_m_s": me.airspeed,
                            "true_airspeed_m_s": me.airspeed,
                            "air_temperature_celsius": np.full(n, 15.0), "confidence": one}
        return cols
    cols["vehicle_angular_velocity"] = {"timestamp": us, "timestamp_sample": us, "xyz": rate}
    cols["wind"] = wind
    cols["airspeed_wind"] = wind
    cols["airspeed_validated"] = {
        "timestamp": us, **{k: me.airspeed for k in (
            "indicated_airspeed_m_s", "calibrated_airspeed_m_s", "true_airspeed_m_s",
            "calibrated_ground_minus_wind_m_s", "true_ground_minus_wind_m_s")},
        "airspeed_sensor_measurement_valid": one, "selected_airspeed_index": one}
    cols["position_setpoint_triplet"] = _triplet(result, us)
    g = slice(None, None, 10)
    lat, lon = reproject(me.x[g], me.y[g], *REF)
    m = len(lat)
    cols["vehicle_gps_position"] = {
        "timestamp": us[g], "time_utc_usec": UTC_AT_BOOT_US + us[g] + GPS_FIX_AGE_US,
        "timestamp_time_relative": np.full(m, GPS_FIX_AGE_US),
        "lat": np.round(lat * 1e7), "lon": np.round(lon * 1e7),
        "alt": np.full(m, 500_000), "fix_type": np.full(m, 3), "satellites_used": np.full(m, 12),
        **{k: np.zeros(m) for k in ("alt_ellipsoid", "s_variance_m_s", "c_variance_rad", "eph",
                                    "epv", "hdop", "vdop", "noise_per_ms", "jamming_indicator",
                                    "vel_m_s", "vel_n_m_s", "vel_e_m_s", "vel_d_m_s",
                                    "cog_rad", "heading", "heading_offset", "jamming_state",
                                    "vel_ned_valid", "selected")}}
    return cols


def _triplet(result: SimResult, us: np.ndarray) -> dict[str, np.ndarray]:
    """position_setpoint_triplet at 1 Hz: previous / current / next waypoint of the leg."""
    wp = result.waypoints
    lat, lon = reproject(wp[:, 0], wp[:, 1], *REF)
    t_pass = np.array([p.t for p in result.passes])
    idx_pass = np.array([p.index for p in result.passes])
    me_t = result.measured.t
    ts = np.arange(me_t[0], me_t[-1], 1.0)
    k = np.searchsorted(t_pass, ts, side="right") - 1  # the last waypoint passed
    prev = idx_pass[np.clip(k, 0, None)]
    cur = (prev + 1) % len(wp)
    nxt = (prev + 2) % len(wp)
    n = len(ts)
    cols: dict[str, np.ndarray] = {"timestamp": np.round((BOOT_S + ts) * 1e6).astype(np.int64)}
    for name, i in (("previous", prev), ("current", cur), ("next", nxt)):
        cols[f"{name}.timestamp"] = cols["timestamp"]
        cols[f"{name}.lat"], cols[f"{name}.lon"] = lat[i], lon[i]
        cols[f"{name}.valid"] = np.ones(n)
        cols[f"{name}.alt"] = np.full(n, 500.0)
        cols[f"{name}.acceptance_radius"] = np.full(n, result.config.acceptance_radius)
    return cols


def nested_block(msg_id: int, fields: list[Field], nested: dict[str, list[Field]],
                 columns: dict[str, np.ndarray]) -> list[tuple[int, bytes]]:
    """'D' messages of a topic with nested-type fields; ``columns`` keyed ``outer.inner``."""
    def dtype(fs: list[Field]) -> np.dtype:
        return np.dtype([(f.name, dtype(nested[f.typ])) if f.typ in nested else f.dtype
                         for f in fs])

    dt = dtype(fields)
    n = len(columns["timestamp"])
    rec = np.zeros(n, dtype=dt)
    for f in fields:
        if f.typ in nested:
            for g in nested[f.typ]:
                key = f"{f.name}.{g.name}"
                if key in columns:
                    rec[f.name][g.name] = columns[key]
        elif f.name in columns:
            rec[f.name] = columns[f.name]
    raw, size = rec.tobytes(), dt.itemsize
    ts = np.asarray(columns["timestamp"], dtype=np.int64)
    return [(int(ts[i]), uw.message(b"D", struct.pack("<H", msg_id)
                                    + raw[i * size:(i + 1) * size])) for i in range(n)]


def generation_params(gen: str) -> dict[str, float | int]:
    """The PWM parameters of ``gen`` (module docstring)."""
    lo, hi, trim, rev = RUDDER_PWM[gen]
    glob = ({"PWM_MIN": 1000, "PWM_MAX": 2000, "PWM_DISARMED": 900} if gen == "1.11" else
            {"PWM_MAIN_MIN": 1000, "PWM_MAIN_MAX": 2000, "PWM_MAIN_DISARM": 900})
    p: dict[str, float | int] = {**glob, "SYS_AUTOSTART": 2100}
    for k in range(1, 9):
        own = k == RUDDER_OUTPUT + 1
        p[f"PWM_MAIN_MIN{k}"] = lo if own and gen == "1.11" else -1
        p[f"PWM_MAIN_MAX{k}"] = hi if own and gen == "1.11" else -1
        p[f"PWM_MAIN_DIS{k}"] = -1
        p[f"PWM_MAIN_TRIM{k}"] = float(trim) if own else 0.0
        p[f"PWM_MAIN_REV{k}"] = int(rev) if own else 0
    return p


def generation_bytes(columns: dict[str, dict[str, np.ndarray]], gen: str,
                     params: dict[str, float | int]) -> bytes:
    """A whole ULog of generation ``gen`` (data in timestamp order)."""
    formats, nested = FORMATS[gen], NESTED[gen]
    names = [t for t in formats if t in columns]
    release = {"1.11": 0x010B0300, "1.12": 0x010C0300}[gen]
    parts = [uw.header(0), uw.flag_bits(), uw.info("sys_name", "PX4"),
             uw.info("ver_sw", f"sttlog sim, PX4 {gen} topics"),
             uw.message(b"I", _uint32_info("ver_sw_release", release))]
    parts += [uw.fmt(k, v) for k, v in nested.items()]
    parts += [uw.fmt(t, formats[t]) for t in names]
    parts += [uw.parameter(k, v) for k, v in params.items()]
    parts += [uw.add_logged(i, t) for i, t in enumerate(names)]
    items: list[tuple[int, int, bytes]] = []
    for i, t in enumerate(names):
        if any(f.typ in nested for f in formats[t]):
            block = nested_block(i, formats[t], nested, columns[t])
        else:
            block = uw.data_block(i, formats[t], columns[t])
        items += [(ts, i, b) for ts, b in block]
    items.sort(key=lambda x: (x[0], x[1]))
    return b"".join(parts) + b"".join(b for _, _, b in items)


def _uint32_info(name: str, value: int) -> bytes:
    key = f"uint32_t {name}".encode()
    return bytes([len(key)]) + key + struct.pack("<I", value)
