"""Topics built from several logged ULog topics: the joined pose and the mission.

Joined pose (:data:`POSE_TOPIC`, VehicleOdometry-shaped): ``vehicle_local_position`` (NED x,
y, z and vx, vy, vz at its ``timestamp_sample``, or ``timestamp`` up to PX4 1.11, which has
no ``timestamp_sample``), ``vehicle_attitude`` (``q[0..3]`` = w, x, y, z, body FRD -> NED)
and the body FRD angular rate for the yaw rate: ``vehicle_angular_velocity.xyz`` (PX4 >=
1.11), else ``sensor_combined.gyro_rad`` (every generation; the raw gyro, unfiltered), both
interpolated onto the local-position samples (the quaternion component-wise with sign
continuity, then normalised; exact where the samples coincide). The VehicleOdometry adapter
rotates the rate into the world frame with q.

Mission, placed on the local NED frame about ``vehicle_local_position.ref_lat/ref_lon``
(PX4's azimuthal equidistant projection): ``navigator_mission_item`` (latitude/longitude
per ``sequence_current``, PX4 >= 1.12), else ``position_setpoint_triplet`` (``current.lat``/
``current.lon`` where ``current.valid``: each consecutive distinct point, after the first
message's valid ``previous`` point, the start; every generation).

Samples stamped 0 are dropped first (:mod:`sttlog.io.ulog.clock`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from sttlog.errors import LogError
from sttlog.io.ulog.clock import real

POSE_TOPIC = "vehicle_local_position+vehicle_attitude"
#: Topics a waypoint list can come from, in order of preference.
MISSION_TOPICS: tuple[str, ...] = ("navigator_mission_item", "position_setpoint_triplet")
#: Body FRD rate topics for the joined pose's yaw rate: (topic, field), in order.
RATE_TOPICS: tuple[tuple[str, str], ...] = (("vehicle_angular_velocity", "xyz"),
                                           ("sensor_combined", "gyro_rad"))

Fields = Mapping[str, np.ndarray]


def real_rows(f: Fields) -> dict[str, np.ndarray]:
    """The rows of a topic whose ``timestamp`` is not 0."""
    keep = real(f["timestamp"])
    if np.all(keep):
        return dict(f)
    return {k: np.asarray(v)[keep] for k, v in f.items()}


def sample_time(f: Fields) -> np.ndarray:
    """``timestamp_sample`` where the topic has it, else ``timestamp``, us (float)."""
    return np.asarray(f.get("timestamp_sample", f["timestamp"]), dtype=np.float64)


def _interp_rows(t: np.ndarray, ts: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Columns of ``v`` (sampled at ``ts``) at ``t``; NaN outside [ts0, ts-1]."""
    o = np.argsort(ts, kind="stable")
    ts, v = ts[o], np.asarray(v, dtype=np.float64)[o]
    out = np.stack([np.interp(t, ts, v[:, k]) for k in range(v.shape[1])], axis=-1)
    out[(t < ts[0]) | (t > ts[-1])] = np.nan
    return out


def joined_pose(data: Mapping[str, Fields]) -> tuple[dict[str, Any], np.ndarray, list[str]]:
    """The joined pose columns, their log times (ns) and notes."""
    lp = real_rows(data["vehicle_local_position"])
    att = real_rows(data["vehicle_attitude"])
    if len(lp["timestamp"]) == 0 or len(att["timestamp"]) == 0:
        raise LogError("vehicle_local_position or vehicle_attitude has no message with a "
                       "time (all stamped 0): no pose")
    t = sample_time(lp)
    n = len(t)
    q = np.asarray(att["q"], dtype=np.float64)
    flip = np.concatenate([[False], np.sum(q[1:] * q[:-1], axis=1) < 0])
    q = q * np.where(np.logical_xor.accumulate(flip), -1.0, 1.0)[:, None]  # sign continuity
    qi = _interp_rows(t, sample_time(att), q)
    qi /= np.linalg.norm(qi, axis=1, keepdims=True)
    zeros = np.zeros(n)
    cols: dict[str, Any] = {
        "timestamp": np.asarray(lp["timestamp"], dtype=np.int64),
        "timestamp_sample": t.astype(np.int64),
        "pose_frame": np.ones(n, dtype=np.uint8),  # POSE_FRAME_NED
        "position": np.stack([lp["x"], lp["y"], lp.get("z", zeros)], axis=-1),
        "q": qi,
        "velocity_frame": np.ones(n, dtype=np.uint8),  # VELOCITY_FRAME_NED
        "velocity": np.stack([lp["vx"], lp["vy"], lp.get("vz", zeros)], axis=-1),
    }
    which = "timestamp_sample" if "timestamp_sample" in lp else "timestamp (no timestamp_sample)"
    notes = ["pose joined from vehicle_local_position (NED x, y, vx, vy) and "
             f"vehicle_attitude (q w, x, y, z) interpolated onto its {which}"]
    for topic, field in RATE_TOPICS:
        f = data.get(topic)
        if f is None or field not in f:
            continue
        f = real_rows(f)
        if len(f["timestamp"]) < 2:
            continue
        cols["angular_velocity"] = _interp_rows(t, sample_time(f), f[field])
        notes.append(f"yaw rate from {topic}.{field} (body FRD) rotated by q")
        break
    return cols, cols["timestamp"] * 1000, notes


def _project(u_path: str, data: Mapping[str, Fields], lat: np.ndarray, lon: np.ndarray,
             topic: str) -> tuple[np.ndarray, np.ndarray, str]:
    from sttlog.geodetic import project

    lp = data.get("vehicle_local_position")
    if lp is None or "ref_lat" not in lp or len(lp["ref_lat"]) == 0:
        raise LogError(f"{u_path}: {topic} without vehicle_local_position ref_lat/ref_lon: "
                       "the waypoints cannot be placed; give the waypoints as a file",
                       setting="waypoints")
    ref_lat, ref_lon = float(lp["ref_lat"][-1]), float(lp["ref_lon"][-1])
    north, east = project(lat, lon, ref_lat, ref_lon)
    return north, east, f"projected about ref ({ref_lat:.7f}, {ref_lon:.7f}) deg"


def mission(u_path: str, data: Mapping[str, Fields], topic: str
            ) -> tuple[dict[str, Any], np.ndarray, list[str]]:
    """Mission points of ``topic`` (one of :data:`MISSION_TOPICS`) with ``north``/``east``
    (m) on the local NED frame; the columns, their log times (ns) and notes."""
    f = real_rows(data[topic])
    if topic == "navigator_mission_item":
        north, east, how = _project(u_path, data, f["latitude"], f["longitude"], topic)
        cols = {"timestamp": f["timestamp"], "sequence_current": f["sequence_current"],
                "north": north, "east": east}
        return cols, np.asarray(f["timestamp"], dtype=np.int64) * 1000, [f"mission items {how}"]
    lat = np.asarray(f["current.lat"], dtype=np.float64)
    lon = np.asarray(f["current.lon"], dtype=np.float64)
    ok = np.isfinite(lat) & np.isfinite(lon) & ((lat != 0) | (lon != 0))
    if "current.valid" in f:
        ok &= np.asarray(f["current.valid"]) != 0
    idx = np.flatnonzero(ok)
    plat, plon, ts = lat[idx], lon[idx], np.asarray(f["timestamp"], dtype=np.int64)[idx]
    start = ""
    if len(idx) and _valid(f, "previous", idx[0]):
        # the first current point's predecessor: where the vehicle came from (the start)
        i = idx[0]
        plat = np.concatenate([[f["previous.lat"][i]], plat])
        plon = np.concatenate([[f["previous.lon"][i]], plon])
        ts = np.concatenate([[ts[0]], ts])
        start = ", after the first message's previous point"
    if len(plat):  # consecutive distinct points (the triplet is re-published on any change)
        pts = np.stack([plat, plon], axis=-1)
        new = np.concatenate([[True], np.any(np.abs(np.diff(pts, axis=0)) > 1e-7, axis=1)])
        plat, plon, ts = plat[new], plon[new], ts[new]
    north, east, how = _project(u_path, data, plat, plon, topic)
    cols = {"timestamp": ts, "sequence_current": np.arange(len(ts)), "north": north,
            "east": east}
    return cols, ts * 1000, [
        f"{len(ts)} waypoints: each consecutive distinct position_setpoint_triplet "
        f"current.lat/lon (valid){start}, {how}"]


def _valid(f: Fields, which: str, i: int) -> bool:
    """Whether setpoint ``which`` (previous, current, next) of row ``i`` holds a position."""
    if f"{which}.lat" not in f:
        return False
    lat, lon = float(f[f"{which}.lat"][i]), float(f[f"{which}.lon"][i])
    ok = np.isfinite(lat) and np.isfinite(lon) and (lat != 0 or lon != 0)
    return bool(ok and (f"{which}.valid" not in f or f[f"{which}.valid"][i] != 0))
