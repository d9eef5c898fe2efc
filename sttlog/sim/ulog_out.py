"""Write a simulated flight as a PX4 ULog (.ulg), with the topics a PX4 fixed-wing logs.

Topics (NED world, FRD body, px4 field names and float32 where PX4 has them):
``vehicle_local_position`` (x, y, z, vx, vy, vz, heading, ref_lat/ref_lon),
``vehicle_attitude`` (q = w, x, y, z), ``vehicle_angular_velocity`` (xyz, body FRD),
``wind`` (windspeed_north/east, at the wind rate), ``airspeed_validated`` (either field
generation), ``actuator_servos`` (control[8]; the rudder ``control[i] = delta_r / scale``),
``actuator_outputs`` (output[16] PWM: 1500 + 500 control on the rudder's output),
``navigator_mission_item`` (one per waypoint, float32 latitude/longitude about
``REF``). Parameters ``CA_SV_CS<i>_TYPE`` (servo ``RUDDER_SERVO`` is type 4, Rudder),
``PWM_MAIN_FUNC<n>`` and the outputs' ``PWM_MAIN_MIN<n>``/``PWM_MAIN_MAX<n>`` (1000/2000 us).
Timestamps: microseconds since boot, boot ``BOOT_S`` before the flight.

Older PX4 generations (``px4_generation="1.11"`` or ``"1.12"``): :mod:`sttlog.sim.ulog_generations`.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from sttlog.atomic import atomic_output
from sttlog.errors import InputError
from sttlog.frames import quaternion_from_euler, world_to_body
from sttlog.geodetic import reproject
from sttlog.sim import ulog_writer as uw
from sttlog.sim.mcap_out import truth_path, write_truth
from sttlog.sim.result import SimResult
from sttlog.sim.ulog_writer import Field

#: Servo types of the simulated airframe: left aileron, right aileron, elevator, rudder.
SERVO_TYPES = (1, 2, 3, 4)
RUDDER_SERVO = 3
REF = (47.397742, 8.545594)  # ref_lat, ref_lon, deg
BOOT_S = 20.0

_F, _U64, _B = "float", "uint64_t", "bool"
FORMATS: dict[str, list[Field]] = {
    "vehicle_local_position": [
        Field(_U64, "timestamp"), Field(_U64, "timestamp_sample"), Field(_U64, "ref_timestamp"),
        Field("double", "ref_lat"), Field("double", "ref_lon"),
        *(Field(_F, k) for k in ("x", "y", "z", "vx", "vy", "vz", "heading", "ref_alt")),
        *(Field(_B, k) for k in ("xy_valid", "z_valid", "v_xy_valid", "v_z_valid"))],
    "vehicle_attitude": [
        Field(_U64, "timestamp"), Field(_U64, "timestamp_sample"), Field(_F, "q", 4),
        Field(_F, "delta_q_reset", 4), Field("uint8_t", "quat_reset_counter")],
    "vehicle_angular_velocity": [
        Field(_U64, "timestamp"), Field(_U64, "timestamp_sample"), Field(_F, "xyz", 3),
        Field(_F, "xyz_derivative", 3)],
    "wind": [Field(_U64, "timestamp"), Field(_U64, "timestamp_sample"),
             *(Field(_F, k) for k in ("windspeed_north", "windspeed_east", "variance_north",
                                      "variance_east", "tas_innov", "tas_innov_var",
                                      "beta_innov", "beta_innov_var"))],
    "airspeed_validated": [
        Field(_U64, "timestamp"),
        *(Field(_F, k) for k in ("indicated_airspeed_m_s", "calibrated_airspeed_m_s",
                                 "true_airspeed_m_s", "calibrated_ground_minus_wind_m_s",
                                 "calibraded_airspeed_synth_m_s",
                                 "airspeed_derivative_filtered", "throttle_filtered",
                                 "pitch_filtered")),
        Field("int8_t", "airspeed_source")],
    "actuator_servos": [Field(_U64, "timestamp"), Field(_U64, "timestamp_sample"),
                        Field(_F, "control", 8)],
    "actuator_outputs": [Field(_U64, "timestamp"), Field("uint32_t", "noutputs"),
                         Field(_F, "output", 16)],
    "navigator_mission_item": [
        Field(_U64, "timestamp"), Field("uint32_t", "instance_count"),
        Field("uint16_t", "sequence_current"), Field("uint16_t", "nav_cmd"),
        *(Field(_F, k) for k in ("latitude", "longitude", "time_inside", "acceptance_radius",
                                 "loiter_radius", "yaw", "altitude")),
        Field("uint8_t", "frame"), Field("uint8_t", "origin"), Field(_B, "autocontinue")],
}
FORMATS["estimator_wind"] = FORMATS["wind"]
#: airspeed_validated up to PX4 1.16.
AIRSPEED_OLD: list[Field] = [
    Field(_U64, "timestamp"),
    *(Field(_F, k) for k in ("indicated_airspeed_m_s", "calibrated_airspeed_m_s",
                             "true_airspeed_m_s", "calibrated_ground_minus_wind_m_s",
                             "true_ground_minus_wind_m_s")),
    Field(_B, "airspeed_sensor_measurement_valid"), Field("int8_t", "selected_airspeed_index")]


def ulog_columns(result: SimResult, rudder_scale: float | None = None
                 ) -> dict[str, dict[str, np.ndarray]]:
    """The measured flight as ULog topic columns (NED/FRD, us since boot)."""
    cfg, me = result.config, result.measured
    n = len(me.t)
    scale = rudder_scale if rudder_scale is not None else cfg.model.delta_max
    us = np.round((BOOT_S + me.t) * 1e6).astype(np.int64)
    q_xyzw = quaternion_from_euler(me.psi, -cfg.pitch)  # FRD pitch: nose up positive
    q_wxyz = np.concatenate([q_xyzw[:, 3:], q_xyzw[:, :3]], axis=1)
    rate = world_to_body(q_xyzw, np.stack([np.zeros(n), np.zeros(n), me.r], axis=-1))
    z, one = np.zeros(n), np.ones(n)
    ctl = np.zeros((n, 8))
    ctl[:, RUDDER_SERVO] = me.delta_r / scale
    pwm = np.full((n, 16), 900.0)
    pwm[:, :len(SERVO_TYPES)] = 1500.0
    pwm[:, RUDDER_SERVO] = 1500.0 + 500.0 * ctl[:, RUDDER_SERVO]
    w = slice(None, None, cfg.wind_every)
    wp = result.waypoints
    lat, lon = reproject(wp[:, 0], wp[:, 1], *REF)
    m = len(wp)
    wp_us = np.full(m, us[0])
    return {
        "vehicle_local_position": {
            "timestamp": us, "timestamp_sample": us, "ref_timestamp": np.full(n, us[0]),
            "ref_lat": np.full(n, REF[0]), "ref_lon": np.full(n, REF[1]),
            "x": me.x, "y": me.y, "z": np.full(n, -cfg.altitude), "vx": me.vx, "vy": me.vy,
            "vz": z, "heading": np.angle(np.exp(1j * me.psi)), "ref_alt": np.full(n, 488.0),
            "xy_valid": one, "z_valid": one, "v_xy_valid": one, "v_z_valid": one},
        "vehicle_attitude": {"timestamp": us, "timestamp_sample": us, "q": q_wxyz,
                             "delta_q_reset": np.zeros((n, 4)), "quat_reset_counter": z},
        "vehicle_angular_velocity": {"timestamp": us, "timestamp_sample": us, "xyz": rate,
                                     "xyz_derivative": np.zeros((n, 3))},
        "wind": {"timestamp": us[w], "timestamp_sample": us[w], "windspeed_north": me.wx[w],
                 "windspeed_east": me.wy[w], **{k: z[w] for k in (
                     "variance_north", "variance_east", "tas_innov", "tas_innov_var",
                     "beta_innov", "beta_innov_var")}},
        "airspeed_validated": {
            "timestamp": us, "indicated_airspeed_m_s": me.airspeed,
            "calibrated_airspeed_m_s": me.airspeed, "true_airspeed_m_s": me.airspeed,
            "calibrated_ground_minus_wind_m_s": me.airspeed,
            "true_ground_minus_wind_m_s": me.airspeed,
            "calibraded_airspeed_synth_m_s": me.airspeed,
            "airspeed_derivative_filtered": z, "throttle_filtered": z, "pitch_filtered": z,
            "airspeed_source": one, "airspeed_sensor_measurement_valid": one,
            "selected_airspeed_index": one},
        "actuator_servos": {"timestamp": us, "timestamp_sample": us, "control": ctl},
        "actuator_outputs": {"timestamp": us, "noutputs": np.full(n, 16), "output": pwm},
        "navigator_mission_item": {
            "timestamp": wp_us, "instance_count": np.ones(m), "sequence_current": np.arange(m),
            "nav_cmd": np.full(m, 16), "latitude": lat, "longitude": lon,
            "time_inside": np.zeros(m), "acceptance_radius": np.full(m, cfg.acceptance_radius),
            "loiter_radius": np.full(m, 80.0), "yaw": np.full(m, np.nan),
            "altitude": np.full(m, cfg.altitude), "frame": np.full(m, 3), "origin": np.zeros(m),
            "autocontinue": np.ones(m)},
    }


def ulog_bytes(columns: dict[str, dict[str, np.ndarray]], params: dict[str, float | int],
               *, airspeed_generation: str = "new", topics: tuple[str, ...] | None = None
               ) -> bytes:
    """A whole ULog file from topic columns and parameters (data in timestamp order)."""
    formats = dict(FORMATS)
    if airspeed_generation == "old":
        formats["airspeed_validated"] = AIRSPEED_OLD
    names = [t for t in (topics or tuple(columns)) if t in columns]
    parts = [uw.header(0), uw.flag_bits(), uw.info("sys_name", "sttlog sim"),
             uw.info("ver_sw", "sttlog")]
    parts += [uw.fmt(t, formats[t]) for t in names]
    parts += [uw.parameter(k, v) for k, v in params.items()]
    parts += [uw.add_logged(i, t) for i, t in enumerate(names)]
    items = []
    for i, t in enumerate(names):
        items += [(ts, i, b) for ts, b in uw.data_block(i, formats[t], columns[t])]
    items.sort(key=lambda x: (x[0], x[1]))
    return b"".join(parts) + b"".join(b for _, _, b in items)


def default_params() -> dict[str, float | int]:
    """CA_SV_CS<i>_TYPE of the simulated airframe and its PWM_MAIN_FUNC<n> (201 + i)."""
    p: dict[str, float | int] = {"CA_SV_CS_COUNT": len(SERVO_TYPES), "PWM_MAIN_REV": 0}
    for i, t in enumerate(SERVO_TYPES):
        p[f"CA_SV_CS{i}_TYPE"] = t
        p[f"PWM_MAIN_FUNC{i + 1}"] = 201 + i
        p[f"PWM_MAIN_MIN{i + 1}"] = 1000
        p[f"PWM_MAIN_MAX{i + 1}"] = 2000
    return p


def default_full_throw(result: SimResult, px4_generation: str = "current") -> float:
    """The rudder's rad at normalized +1 a simulated ULog is written with by default: the
    model's delta_max (current); 1.25 delta_max for the mixer-era generations, whose PWM
    has the rudder trim's headroom (``|control| + |trim| < 1``)."""
    dmax = result.config.model.delta_max
    return dmax if px4_generation == "current" else 1.25 * dmax


def write_ulog(result: SimResult, path: str | os.PathLike[str], *,
               rudder_scale: float | None = None, airspeed: bool = True,
               airspeed_generation: str = "new", truth_json: bool = True,
               px4_generation: str = "current") -> Path:
    """Write ``result`` as a PX4 ULog at ``path`` (.ulg), atomically, truth JSON beside it.

    Parameters
    ----------
    rudder_scale : float, optional
        Radians at normalized command 1 (servo control = 1, the PWM max): read it back
        with ``[rudder] full_throw`` (or ``scale``) in the config; default
        :func:`default_full_throw`.
    airspeed : bool
        Write airspeed_validated (``airspeed`` for 1.11).
    airspeed_generation : {"new", "old"}
        Field names of PX4 >= 1.17 or <= 1.16 (current generation only).
    px4_generation : {"current", "1.12", "1.11"}
        The PX4 release whose topics and field names are written
        (:mod:`sttlog.sim.ulog_generations`).
    """
    from sttlog.sim import ulog_generations as gens

    if airspeed_generation not in ("new", "old"):
        raise InputError(f"airspeed_generation must be new or old, got {airspeed_generation!r}")
    if px4_generation not in gens.GENERATIONS:
        raise InputError(f"px4_generation must be one of {', '.join(gens.GENERATIONS)}, got "
                         f"{px4_generation!r}")
    throw = rudder_scale if rudder_scale is not None else default_full_throw(
        result, px4_generation)
    if px4_generation == "current":
        cols = ulog_columns(result, throw)
        if not airspeed:
            cols.pop("airspeed_validated")
        data = ulog_bytes(cols, default_params(), airspeed_generation=airspeed_generation)
    else:
        cols = gens.generation_columns(result, px4_generation, throw)
        if not airspeed:
            cols.pop("airspeed", None)
            cols.pop("airspeed_validated", None)
        data = gens.generation_bytes(cols, px4_generation,
                                     gens.generation_params(px4_generation))
    out = Path(path)
    with atomic_output(out) as fh:
        fh.write(data)
    if truth_json:
        write_truth(result, truth_path(out))  # (its "topics"/"frames" keys describe ROS logs)
    return out
