"""PX4 ULog (.ulg) through ``pyulog``: topics as px4_msgs types, decoded to TopicColumns.

Each logged uORB topic is a "topic" named after it (``name`` for instance 0, ``name.N`` for
instance N) with the px4_msgs type of its message, so the roles, flags, config and the
px4_msgs adapters of the ROS 2 path apply unchanged. Timestamps are microseconds since boot
(the log time of a message is its ``timestamp``).

The pose comes from two or three topics, joined here into one VehicleOdometry-shaped topic
named :data:`POSE_TOPIC`: ``vehicle_local_position`` (NED x, y, z and vx, vy, vz at its
``timestamp_sample``), ``vehicle_attitude`` (``q[0..3]`` = w, x, y, z, body FRD -> NED) and
``vehicle_angular_velocity`` (body FRD rates, for the yaw rate) if logged, both
interpolated onto the local-position samples (the quaternion component-wise with sign
continuity, then normalised; exact where the samples coincide).
"""

from __future__ import annotations

import contextlib
import functools
import io
import re
import struct
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sttlog.errors import LogError
from sttlog.io.columns import FieldRequest, TopicColumns, join_parts
from sttlog.io.detect import Detected
from sttlog.io.summary import ChannelInfo, LogSummary

ENGINE = "pyulog"
POSE_TOPIC = "vehicle_local_position+vehicle_attitude"
ODOM = "px4_msgs/msg/VehicleOdometry"

#: uORB topic -> px4_msgs type where the topic name is not the type's snake_case name.
TYPES: dict[str, str] = {
    "estimator_wind": "px4_msgs/msg/Wind",
    "vehicle_odometry": ODOM,
    "estimator_odometry": ODOM,
}

#: Topics a role takes by default in a ULog, in order of preference (a flag or the config
#: file's [topics] wins).
DEFAULT_TOPICS: dict[str, tuple[str, ...]] = {
    "pose": (POSE_TOPIC, "vehicle_odometry"),
    "wind": ("wind", "estimator_wind"),
    "airspeed": ("airspeed_validated",),
    "rudder": ("actuator_servos", "actuator_outputs"),
    "waypoints": ("navigator_mission_item",),
}

#: ActuatorServos rudder type in CA_SV_CS<i>_TYPE (PX4 control allocation).
RUDDER_TYPE = 4
#: Output function value of servo i (0-based) in <DRIVER>_FUNC<n> parameters: 201 + i.
SERVO_FUNCTION_BASE = 201


def px4_type(topic: str) -> str:
    """The px4_msgs type of a uORB topic (``vehicle_attitude`` -> ``.../VehicleAttitude``)."""
    if topic in TYPES:
        return TYPES[topic]
    return "px4_msgs/msg/" + "".join(p.capitalize() for p in topic.split("_"))


@dataclass(frozen=True)
class ULogFile:
    """A parsed ULog: per-topic numpy fields, parameters, info and damage.

    ``data``: topic name (see module doc) -> field name -> array (array fields such as
    ``q[0..3]`` joined into 2-D arrays ``q``); ``params``: initial parameters;
    ``cut_at``: byte offset of a message cut by the end of the file (None: ends cleanly);
    ``corrupt``: pyulog found damaged bytes and skipped them.
    """

    path: Path
    data: dict[str, dict[str, np.ndarray]]
    params: dict[str, float]
    info: dict[str, Any]
    cut_at: int | None
    corrupt: bool
    size: int


_ARRAY = re.compile(r"^(.*)\[(\d+)\]$")


def _fields(raw: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """pyulog's flat fields (``q[0]``, ``q[1]``, ...) -> ``q`` as an (n, width) array."""
    out: dict[str, np.ndarray] = {}
    arrays: dict[str, list[tuple[int, np.ndarray]]] = {}
    for k, v in raw.items():
        m = _ARRAY.match(k)
        if m and "." not in m.group(1):
            arrays.setdefault(m.group(1), []).append((int(m.group(2)), v))
        else:
            out[k] = v
    for k, items in arrays.items():
        items.sort(key=lambda kv: kv[0])
        out[k] = np.stack([v for _, v in items], axis=-1)
    return out


def ulog_cut_offset(buf: bytes) -> int | None:
    """Offset of a ULog message cut by the end of ``buf`` (None: the last one is whole).

    Walks the message headers (uint16 size, uint8 type) after the 16-byte file header.
    """
    pos, n = 16, len(buf)
    while pos + 3 <= n:
        (size,) = struct.unpack_from("<H", buf, pos)
        if pos + 3 + size > n:
            return pos
        pos += 3 + size
    return pos if pos < n else None


@functools.lru_cache(maxsize=4)
def _load_cached(path: str, mtime_ns: int, size: int) -> ULogFile:
    from pyulog import ULog
    from pyulog.core import ULogException

    buf = Path(path).read_bytes()
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # pyulog prints its warnings
            ulog = ULog(io.BytesIO(buf))
    except (ULogException, struct.error, ValueError, IndexError, KeyError,
            UnicodeDecodeError) as err:
        raise LogError(f"{path}: a PX4 ULog whose definitions cannot be parsed "
                       f"({type(err).__name__}: {err}); expected a ULog header, flag bits, "
                       "then format/info/parameter messages") from err
    data: dict[str, dict[str, np.ndarray]] = {}
    for d in ulog.data_list:
        name = d.name if d.multi_id == 0 else f"{d.name}.{d.multi_id}"
        data[name] = _fields(d.data)
    params = {k: float(v) for k, v in ulog.initial_parameters.items()}
    return ULogFile(Path(path), data, params, dict(ulog.msg_info_dict), ulog_cut_offset(buf),
                    bool(ulog.file_corruption), len(buf))


def load_ulog(path: Path) -> ULogFile:
    """Parse the ULog at ``path`` (cached on path, mtime and size)."""
    st = path.stat()
    return _load_cached(str(path), st.st_mtime_ns, st.st_size)


# ------------------------------------------------------------------ rudder channel
@dataclass(frozen=True)
class RudderProposal:
    """The rudder channel proposed from the log's parameters.

    ``servo``: 0-based index i of the servo whose ``CA_SV_CS<i>_TYPE`` is 4 (Rudder), the
    ``control[i]`` of actuator_servos; ``output``: 0-based index into
    ``actuator_outputs.output[]`` from ``<DRIVER>_FUNC<n> = 201 + i`` (None: not found);
    ``why``: one sentence for meta and ``sttlog info``.
    """

    servo: int | None
    output: int | None
    why: str


def propose_rudder(params: dict[str, float]) -> RudderProposal:
    """Which servo is the rudder, from ``CA_SV_CS*_TYPE`` (4 = Rudder) and ``*_FUNC*``."""
    types = {int(m.group(1)): int(v) for k, v in params.items()
             if (m := re.fullmatch(r"CA_SV_CS(\d+)_TYPE", k))}
    if not types:
        return RudderProposal(None, None, "no CA_SV_CS*_TYPE parameters in the log: set "
                              "[rudder] servo_index in the config")
    rud = sorted(i for i, t in types.items() if t == RUDDER_TYPE)
    if not rud:
        listing = ", ".join(f"CA_SV_CS{i}_TYPE={t}" for i, t in sorted(types.items()))
        return RudderProposal(None, None, f"no servo has type 4 (Rudder) ({listing}): set "
                              "[rudder] servo_index in the config")
    i = rud[0]
    why = f"servo {i} (CA_SV_CS{i}_TYPE = 4, Rudder)"
    if len(rud) > 1:
        why += f"; servos {rud} are all rudders: the first taken, [rudder] servo_index picks"
    funcs = sorted((m.group(1), int(m.group(2))) for k, v in params.items()
                   if (m := re.fullmatch(r"([A-Z0-9_]+?)_FUNC(\d+)", k))
                   and int(v) == SERVO_FUNCTION_BASE + i)
    output = None
    if funcs:
        drv, n = funcs[0]
        output = n - 1
        why += f"; on actuator_outputs output[{output}] ({drv}_FUNC{n} = {201 + i})"
    return RudderProposal(i, output, why)


# ------------------------------------------------------------------------ summary
def _times(fields: dict[str, np.ndarray]) -> np.ndarray:
    return np.asarray(fields.get("timestamp", np.zeros(0)), dtype=np.int64)


def _damage_notes(u: ULogFile) -> list[str]:
    notes = []
    if u.cut_at is not None and not u.corrupt:
        notes.append(f"{u.path.name}: cut short (a message at byte {u.cut_at} of {u.size} "
                     "ends past the end of the file): loaded the complete messages before it")
    if u.corrupt:
        notes.append(f"{u.path.name}: damaged bytes found and skipped by pyulog (it resyncs "
                     "on the next valid message): loaded the complete messages around them; "
                     "those in the damaged bytes are missing")
    return notes


def summarize_ulog(path: Path) -> LogSummary:
    """Topics (px4_msgs types), counts and span of a ULog; the proposed rudder channel."""
    u = load_ulog(path)
    if not u.data:
        cut = f" (cut short at byte {u.cut_at} of {u.size})" if u.cut_at is not None else ""
        raise LogError(f"{path}: a PX4 ULog with no logged data{cut}: expected format and "
                       "add-logged definitions followed by data messages")
    chans: list[ChannelInfo] = []
    lo, hi = 2**63 - 1, 0
    for name, f in u.data.items():
        t = _times(f)
        if len(t):
            lo, hi = min(lo, int(t.min())), max(hi, int(t.max()))
        span = (t.max() - t.min()) / 1e6 if len(t) > 1 else 0.0
        chans.append(ChannelInfo(name, px4_type(name.split(".")[0]), len(t),
                                 (len(t) - 1) / span if span > 0 else None))
    if "vehicle_local_position" in u.data and "vehicle_attitude" in u.data:
        base = next(c for c in chans if c.topic == "vehicle_local_position")
        chans.append(ChannelInfo(POSE_TOPIC, ODOM, base.count, base.rate_hz))
        joined = [f"{POSE_TOPIC}: not a logged topic: the pose joined from "
                  "vehicle_local_position and vehicle_attitude (and vehicle_angular_velocity)"]
    else:
        joined = []
    if hi == 0:
        lo = 0
    notes = _damage_notes(u) + joined
    prop = propose_rudder(u.params)
    extra = {"rudder_proposal": prop, "params": len(u.params),
             "time": "us since boot (ULog timestamps)",
             "info": {k: v for k, v in u.info.items() if k in ("sys_name", "ver_hw", "ver_sw",
                                                               "sys_uuid", "time_ref_utc")}}
    return LogSummary(files=(path,), channels=tuple(sorted(chans, key=lambda c: c.topic)),
                      start_ns=lo * 1000, end_ns=hi * 1000, compression=("none",),
                      truncated=(path,) if u.cut_at is not None else (), notes=tuple(notes),
                      fmt="ulog", extra=extra)


# ------------------------------------------------------------------------- decode
def _sample_time(f: dict[str, np.ndarray]) -> np.ndarray:
    return np.asarray(f.get("timestamp_sample", f["timestamp"]), dtype=np.float64)


def _interp_rows(t: np.ndarray, ts: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Columns of ``v`` (sampled at sorted ``ts``) at ``t``; NaN outside [ts0, ts-1]."""
    o = np.argsort(ts, kind="stable")
    ts, v = ts[o], np.asarray(v, dtype=np.float64)[o]
    out = np.stack([np.interp(t, ts, v[:, k]) for k in range(v.shape[1])], axis=-1)
    out[(t < ts[0]) | (t > ts[-1])] = np.nan
    return out


def _joined_pose(u: ULogFile) -> tuple[dict[str, Any], np.ndarray, list[str]]:
    lp, att = u.data["vehicle_local_position"], u.data["vehicle_attitude"]
    t = _sample_time(lp)
    n = len(t)
    q = np.asarray(att["q"], dtype=np.float64)
    flip = np.concatenate([[False], np.sum(q[1:] * q[:-1], axis=1) < 0])
    q = q * np.where(np.logical_xor.accumulate(flip), -1.0, 1.0)[:, None]  # sign continuity
    qi = _interp_rows(t, _sample_time(att), q)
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
    notes = ["pose joined from vehicle_local_position (NED x, y, vx, vy) and "
             "vehicle_attitude (q w, x, y, z) interpolated onto its timestamp_sample"]
    av = u.data.get("vehicle_angular_velocity")
    if av is not None and "xyz" in av:
        cols["angular_velocity"] = _interp_rows(t, _sample_time(av), av["xyz"])
        notes.append("yaw rate from vehicle_angular_velocity (body FRD) rotated by q")
    return cols, np.asarray(lp["timestamp"], dtype=np.int64) * 1000, notes


def _mission_local(u: ULogFile) -> tuple[dict[str, Any], np.ndarray, list[str]]:
    """navigator_mission_item with ``north``/``east`` (m) about the local frame's origin."""
    from sttlog.geodetic import project

    f = u.data["navigator_mission_item"]
    lp = u.data.get("vehicle_local_position")
    if lp is None or "ref_lat" not in lp or len(lp["ref_lat"]) == 0:
        raise LogError(f"{u.path}: navigator_mission_item without vehicle_local_position "
                       "ref_lat/ref_lon: the waypoints cannot be placed; give them as a "
                       "waypoints file (waypoints=)", setting="waypoints")
    ref_lat, ref_lon = float(lp["ref_lat"][-1]), float(lp["ref_lon"][-1])
    north, east = project(f["latitude"], f["longitude"], ref_lat, ref_lon)
    cols = {"timestamp": f["timestamp"], "sequence_current": f["sequence_current"],
            "north": north, "east": east}
    lt = np.asarray(f["timestamp"], dtype=np.int64) * 1000
    return cols, lt, [f"mission items projected about ref ({ref_lat:.7f}, {ref_lon:.7f}) deg"]


def decode_ulog(path: Path, requests: dict[str, FieldRequest], schemas: dict[str, str]
                ) -> tuple[dict[str, TopicColumns], list[str]]:
    """Decode the requested topics (fields by name; absent fields are left out).

    Returns
    -------
    (dict topic -> TopicColumns, notes)
        ``log_time`` is the ``timestamp`` in ns since boot.
    """
    u = load_ulog(path)
    out: dict[str, TopicColumns] = {}
    notes: list[str] = []
    for topic, req in requests.items():
        if topic == POSE_TOPIC:
            cols, lt, n = _joined_pose(u)
            notes.extend(n)
        elif topic == "navigator_mission_item" and topic in u.data:
            cols, lt, n = _mission_local(u)
            notes.extend(n)
        elif topic in u.data:
            f = u.data[topic]
            cols = {k: f[k] for k in req.arrays if k in f}
            lt = np.asarray(f["timestamp"], dtype=np.int64) * 1000
        else:
            continue
        arrays = {k: v for k, v in cols.items() if k in req.arrays or topic == POSE_TOPIC}
        first = {k: (cols[k][0] if k in cols and len(lt) else None) for k in req.first}
        out[topic] = join_parts(topic, schemas.get(topic, ""), ENGINE, [lt], [arrays], first)
    return out, notes


def summarize(det: Detected) -> LogSummary:
    """Summarize a detected PX4 ULog."""
    return summarize_ulog(det.path)


def decode(summary: LogSummary, requests: Mapping[str, FieldRequest],
           schemas: Mapping[str, str], engine: str = "pyulog",
           ) -> tuple[dict[str, TopicColumns], list[str]]:
    """Decode a summarized ULog (``engine`` is ignored: pyulog reads every ULog)."""
    return decode_ulog(summary.files[0], dict(requests), dict(schemas))
