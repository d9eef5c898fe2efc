"""PX4 ULog (.ulg) through ``pyulog``: topics as px4_msgs types, decoded to TopicColumns.

Each logged uORB topic is a "topic" named after it (``name`` for instance 0, ``name.N`` for
instance N) with the px4_msgs type of its message, so the roles, flags, config and the
px4_msgs adapters of the ROS 2 path apply unchanged. Timestamps are microseconds since boot
(the log time of a message is its ``timestamp``); messages stamped 0 are no samples and are
left out of the span and of every decoded topic (:mod:`sttlog.io.ulog.clock`).

Every PX4 generation since 1.10 is read: the default topic of each role is the first of
:data:`DEFAULT_TOPICS` the log has (docs/formats.md has the table per generation). The pose
and the mission are built from several topics (:mod:`sttlog.io.ulog.derived`).
"""

from __future__ import annotations

import contextlib
import functools
import io
import itertools
import os
import re
import struct
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sttlog.errors import LogError
from sttlog.io.columns import FieldRequest, TopicColumns, join_parts
from sttlog.io.detect import Detected
from sttlog.io.readinfo import ReadWarning, WarningKind
from sttlog.io.summary import ChannelInfo, LogSummary
from sttlog.io.ulog import channels, clock, derived, scan
from sttlog.io.ulog.derived import MISSION_TOPICS, POSE_TOPIC

ENGINE = "pyulog"
#: Read the data section with the compiled scan (:mod:`sttlog.io.ulog.scan`); pyulog reads
#: what it leaves. False: pyulog reads everything (the reference, for tests).
FAST = True
ODOM = "px4_msgs/msg/VehicleOdometry"
CONTROLS = "px4_msgs/msg/ActuatorControls"

#: uORB topic -> px4_msgs type where the topic name is not the type's snake_case name.
TYPES: dict[str, str] = {
    "estimator_wind": "px4_msgs/msg/Wind",
    "vehicle_odometry": ODOM,
    "estimator_odometry": ODOM,
    **{f"actuator_controls_{g}": CONTROLS for g in range(6)},
}

#: Topics a role takes by default in a ULog, in order of preference (a flag or the config
#: file's [topics] wins). Wind: the EKF's selected estimate (``wind``, PX4 >= 1.12), the
#: EKF's of PX4 <= 1.11 (``wind_estimate``), one EKF instance's (``estimator_wind``), the
#: airspeed selector's (``airspeed_wind``). Rudder: the allocated servo command, the yaw
#: control (``actuator_controls_1`` is the fixed-wing group of a VTOL; ``_0`` a plane's),
#: the PWM output.
DEFAULT_TOPICS: dict[str, tuple[str, ...]] = {
    "pose": (POSE_TOPIC, "vehicle_odometry"),
    "wind": ("wind", "wind_estimate", "estimator_wind", "airspeed_wind"),
    "airspeed": ("airspeed_validated", "airspeed"),
    "rudder": ("actuator_servos", "actuator_controls_1", "actuator_controls_0",
               "actuator_outputs"),
    "waypoints": MISSION_TOPICS,
}
#: actuator_controls topics whose control[2] a mixer-era output is matched against.
CONTROL_TOPICS: tuple[str, ...] = ("actuator_controls_1", "actuator_controls_0")


def px4_type(topic: str) -> str:
    """The px4_msgs type of a uORB topic (``vehicle_attitude`` -> ``.../VehicleAttitude``)."""
    if topic in TYPES:
        return TYPES[topic]
    return "px4_msgs/msg/" + "".join(p.capitalize() for p in topic.split("_"))


@dataclass(frozen=True)
class ULogFile:
    """A parsed ULog: per-topic numpy fields, parameters, info and damage.

    ``data``: topic name (see module doc) -> field name -> array (array fields such as
    ``q[0..3]`` joined into 2-D arrays ``q``; nested fields as ``current.lat``); ``params``:
    initial parameters;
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
        vs = [v for _, v in items]
        out[k] = _side_by_side(vs)
    return out


def _side_by_side(vs: list[np.ndarray]) -> np.ndarray:
    """``np.stack(vs, axis=-1)``; where the columns are consecutive fields of one record
    array (pyulog's, the scan's: ``q[0]``, ``q[1]``, ... one after the other in each row),
    the same values as a view of it (no copy)."""
    v0 = vs[0]
    size = v0.dtype.itemsize
    addr = [v.__array_interface__["data"][0] for v in vs]
    if (v0.ndim == 1 and len(v0) and all(v.dtype == v0.dtype and v.shape == v0.shape
                                         and v.strides == v0.strides for v in vs)
            and all(b - a == size for a, b in itertools.pairwise(addr))):
        return np.lib.stride_tricks.as_strided(v0, shape=(len(v0), len(vs)),
                                               strides=(v0.strides[0], size),
                                               writeable=False)
    return np.stack(vs, axis=-1)


def ulog_cut_offset(buf: bytes) -> int | None:
    """Offset of a ULog message cut by the end of ``buf`` (None: the last one is whole).

    Walks the message headers (uint16 size, uint8 type) after the 16-byte file header
    (compiled: :func:`sttlog.io.ulog.scan.cut_offset`).
    """
    cut = int(scan.cut_offset(np.frombuffer(buf, dtype=np.uint8)))
    return None if cut < 0 else cut


class NoProgress(Exception):
    """pyulog read the file over and over (a damaged size near the end makes it seek back
    past where it was): not a subclass of the errors pyulog catches, so it stops it."""


class _Bounded(io.BytesIO):
    """The log's bytes for pyulog, with a bound on how much it may read in all (a few
    passes over the file: the definitions, the data, the resyncs after damage)."""

    def __init__(self, buf: bytes) -> None:
        super().__init__(buf)
        self.budget = 8 * len(buf) + (1 << 20)

    def read(self, size: int | None = -1, /) -> bytes:
        out = super().read(size)
        self.budget -= len(out) + 1
        if self.budget < 0:
            raise NoProgress(f"pyulog made no progress near byte {self.tell()}")
        return out

    end = 0  # where pyulog stopped reading, kept when it closes the file

    def close(self) -> None:
        self.end = self.tell()
        super().close()


@functools.lru_cache(maxsize=4)
def _load_cached(path: str, mtime_ns: int, size: int) -> ULogFile:
    from pyulog import ULog
    from pyulog.core import ULogException

    buf = Path(path).read_bytes()
    try:
        fast = scan.gather(buf, _Bounded(buf)) if FAST else None
        if fast is not None:
            return ULogFile(Path(path), {(name if multi == 0 else f"{name}.{multi}"):
                                         _fields(fields) for name, multi, fields in fast.data},
                            {k: float(v) for k, v in fast.initial_parameters.items()},
                            fast.msg_info_dict, fast.cut_at, False, len(buf))
        with contextlib.redirect_stdout(io.StringIO()):  # pyulog prints its warnings
            ulog = ULog(_Bounded(buf))
    except NoProgress as err:
        raise LogError(f"{path}: a damaged PX4 ULog: {err} (a message size there points "
                       "past the end of the file); download the log again from the "
                       "vehicle") from err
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


# ------------------------------------------------------------------------ summary
def _damage_warnings(u: ULogFile) -> list[ReadWarning]:
    warns = []
    if u.cut_at is not None and not u.corrupt:
        warns.append(ReadWarning(
            WarningKind.CUT_SHORT, f"{u.path.name}: cut short (a message at byte {u.cut_at} "
            f"of {u.size} ends past the end of the file): loaded the complete messages "
            "before it"))
    if u.corrupt:
        warns.append(ReadWarning(
            WarningKind.DAMAGED, f"{u.path.name}: damaged bytes found and skipped by pyulog "
            "(it resyncs on the next valid message): loaded the complete messages around "
            "them; those in the damaged bytes are missing"))
    return warns


def _channel(name: str, f: dict[str, np.ndarray]) -> tuple[ChannelInfo, int]:
    """The topic's ChannelInfo (rate over its real samples) and its count stamped 0."""
    t = np.asarray(f.get("timestamp", np.zeros(0)), dtype=np.int64)
    r = t[clock.real(t)]
    span = (r.max() - r.min()) / 1e6 if len(r) > 1 else 0.0
    info = ChannelInfo(name, px4_type(name.split(".")[0]), len(t),
                       (len(r) - 1) / span if span > 0 else None)
    return info, len(t) - len(r)


def _output_proposal(u: ULogFile, prop: channels.RudderProposal) -> channels.RudderProposal:
    """Mixer era: the actuator_outputs channel that follows the yaw control, from the data."""
    if prop.output is not None:
        return prop
    outs = sorted(t for t in u.data if t.split(".")[0] == "actuator_outputs")
    best: tuple[str, str, int, float] | None = None
    for ctl_topic in (t for t in CONTROL_TOPICS if t in u.data):
        ctl = derived.real_rows(u.data[ctl_topic])
        if "control" not in ctl or len(ctl["timestamp"]) < 10:
            continue
        for topic in outs:
            f = derived.real_rows(u.data[topic])
            if "output" not in f or len(f["timestamp"]) < 10:
                continue
            hit = channels.output_following(f["output"], f["timestamp"],
                                            ctl["control"][:, channels.INDEX_YAW],
                                            derived.sample_time(ctl))
            if hit is not None and (best is None or abs(hit[1]) > abs(best[3])):
                best = (ctl_topic, topic, *hit)
    if best is None:
        return prop
    ctl_topic, topic, k, r = best
    driver = next((d for d, t in channels.DRIVER_TOPICS.items() if t == topic), None)
    why = (f"output[{k}] of {topic} follows {ctl_topic}.control[{channels.INDEX_YAW}] "
           f"(yaw) with r = {r:.5f}: the mixer's rudder output (no parameter names it)")
    return channels.RudderProposal(prop.servo, k, why, driver, topic, source="data")


def summarize_ulog(path: Path) -> LogSummary:
    """Topics (px4_msgs types), counts and span of a ULog; the proposed rudder channel and
    the UTC reference (``extra``)."""
    u = load_ulog(path)
    if not u.data:
        cut = f" (cut short at byte {u.cut_at} of {u.size})" if u.cut_at is not None else ""
        raise LogError(f"{path}: a PX4 ULog with no logged data{cut}: expected format and "
                       "add-logged definitions followed by data messages")
    chans: list[ChannelInfo] = []
    unstamped: dict[str, int] = {}
    for name, f in u.data.items():
        info, zeros = _channel(name, f)
        chans.append(info)
        if zeros:
            unstamped[name] = zeros
    if "vehicle_local_position" in u.data and "vehicle_attitude" in u.data:
        base = next(c for c in chans if c.topic == "vehicle_local_position")
        chans.append(ChannelInfo(POSE_TOPIC, ODOM, base.count, base.rate_hz))
        joined = [f"{POSE_TOPIC}: not a logged topic: the pose joined from "
                  "vehicle_local_position and vehicle_attitude (and the angular rate)"]
    else:
        joined = []
    span = clock.span_us(u.data)
    lo, hi = span if span is not None else (0, 0)
    damage = _damage_warnings(u)
    notes = [w.message for w in damage] + joined
    if unstamped:
        listing = ", ".join(f"{t} {n}" for t, n in sorted(unstamped.items()))
        notes.append(f"{sum(unstamped.values())} message(s) stamped 0 are no samples: left out "
                     f"of the span and of the signals ({listing})")
    utc = clock.utc_reference(u.data)
    prop = _output_proposal(u, channels.propose_rudder(u.params))
    extra = {"rudder_proposal": prop, "params": len(u.params), "parameters": dict(u.params),
             "time": "us since boot (ULog timestamps)", "utc": utc,
             "info": {k: v for k, v in u.info.items() if k in ("sys_name", "ver_hw", "ver_sw",
                                                               "ver_sw_release", "sys_uuid",
                                                               "time_ref_utc")}}
    return LogSummary(files=(path,), channels=tuple(sorted(chans, key=lambda c: c.topic)),
                      start_ns=lo * 1000, end_ns=hi * 1000, compression=("none",),
                      truncated=(path,) if u.cut_at is not None else (), notes=tuple(notes),
                      fmt="ulog", extra=extra, warnings=tuple(damage))


# ------------------------------------------------------------------------- decode
def decode_ulog(path: Path, requests: dict[str, FieldRequest], schemas: dict[str, str]
                ) -> tuple[dict[str, TopicColumns], list[str]]:
    """Decode the requested topics (fields by name; absent fields are left out).

    Returns
    -------
    (dict topic -> TopicColumns, notes)
        ``log_time`` is the ``timestamp`` in ns since boot; messages stamped 0 are left out.
    """
    u = load_ulog(path)
    out: dict[str, TopicColumns] = {}
    notes: list[str] = []
    for topic, req in requests.items():
        if topic == POSE_TOPIC:
            cols, lt, n = derived.joined_pose(u.data)
            notes.extend(n)
        elif topic in MISSION_TOPICS and topic in u.data:
            cols, lt, n = derived.mission(str(u.path), u.data, topic)
            notes.extend(n)
        elif topic in u.data:
            f = derived.real_rows(u.data[topic])
            if len(f["timestamp"]) < len(u.data[topic]["timestamp"]):
                notes.append(f"{topic}: {len(u.data[topic]['timestamp']) - len(f['timestamp'])}"
                             " messages stamped 0 left out")
            cols = {k: f[k] for k in req.arrays if k in f}
            lt = np.asarray(f["timestamp"], dtype=np.int64) * 1000
        else:
            continue
        arrays = {k: v for k, v in cols.items() if k in req.arrays or topic == POSE_TOPIC}
        first = {k: (cols[k][0] if k in cols and len(lt) else None) for k in req.first}
        out[topic] = join_parts(topic, schemas.get(topic, ""), ENGINE, [lt], [arrays], first)
    return out, notes


def summarize(det: Detected, type_paths: Sequence[str | os.PathLike[str]] = ()
              ) -> LogSummary:
    """Summarize a detected PX4 ULog (``type_paths`` is for bags: the log
    carries its own definitions)."""
    return summarize_ulog(det.path)


def decode(summary: LogSummary, requests: Mapping[str, FieldRequest],
           schemas: Mapping[str, str], engine: str = "pyulog",
           ) -> tuple[dict[str, TopicColumns], list[str]]:
    """Decode a summarized ULog (``engine`` is ignored: pyulog reads every ULog)."""
    return decode_ulog(summary.files[0], dict(requests), dict(schemas))
