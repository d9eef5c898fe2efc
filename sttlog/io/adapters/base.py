"""What every adapter shares: the role signal record, the adapter record, clocks and frame
helpers.

Frame rules: ROS messages are ENU world (REP-103) unless their frame_id ends in ``_ned`` or
the config says ``[frames] world``; px4_msgs are NED world / FRD body. The rotations
themselves are :mod:`sttlog.frames`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from sttlog import frames
from sttlog.errors import LogError
from sttlog.io.columns import FieldRequest, Ragged, TopicColumns
from sttlog.io.config import ReadConfig
from sttlog.io.surface import ServoRange, SurfaceMapping


@dataclass(frozen=True)
class RoleSignal:
    """One role's samples in the paper's frame (x north, y east, psi clockwise, SI, rad).

    ``t_ns``: sample times, ns, on ``clock``: "header" (header stamps, Unix time), "log"
    (MCAP log time) or "px4" (px4 ``timestamp_sample``, since boot: mapped onto log time
    later). ``log_ns``: the log times of the same samples. ``values``: name -> float array.
    """

    role: str
    topic: str
    schema: str
    t_ns: np.ndarray
    log_ns: np.ndarray
    clock: str
    values: dict[str, np.ndarray]
    notes: tuple[str, ...] = ()
    engine: str = ""


Convert = Callable[[TopicColumns, ReadConfig, str], RoleSignal]


@dataclass(frozen=True)
class Adapter:
    """Fields to decode and how to turn them into a RoleSignal."""

    request: FieldRequest
    convert: Convert


HDR = ("header.stamp.sec", "header.stamp.nanosec")
FRAME = ("header.frame_id",)


#: Rows rotated at a time by :func:`body_to_world`: bounds the rotation's temporaries (a
#: dozen arrays of the rows) to a few MB whatever the log's length.
ROTATE_ROWS = 1 << 16


def body_to_world(q_xyzw: np.ndarray, v: np.ndarray) -> np.ndarray:
    """:func:`sttlog.frames.body_to_world` of (n, 4) quaternions and (n, 3) vectors, in
    blocks of :data:`ROTATE_ROWS` rows (the same values: the rotation is row by row)."""
    n = len(v)
    if n <= ROTATE_ROWS:
        return frames.body_to_world(q_xyzw, v)
    out = np.empty((n, 3))
    for a in range(0, n, ROTATE_ROWS):
        out[a : a + ROTATE_ROWS] = frames.body_to_world(q_xyzw[a : a + ROTATE_ROWS],
                                                        v[a : a + ROTATE_ROWS])
    return out


def f64(c: TopicColumns, path: str) -> np.ndarray:
    """The column as float64, contiguous: a column that is a strided view of a decoder's
    buffer (several fields of a message side by side) is copied, so that the signal does not
    hold the whole buffer."""
    return np.ascontiguousarray(c.get(path), dtype=float)


def header_time(c: TopicColumns, cfg: ReadConfig) -> tuple[np.ndarray, str, list[str]]:
    if cfg.clock == "log":
        return c.log_time, "log", ["log time (config clock = log)"]
    sec = np.asarray(c.get("header.stamp.sec"), dtype=np.int64)
    nsec = np.asarray(c.get("header.stamp.nanosec"), dtype=np.int64)
    t = sec * 1_000_000_000 + nsec
    if len(t) and not np.any(t):
        return c.log_time, "log", ["header stamps are all zero: log time used"]
    return t, "header", ["header stamps"]


def log_time(c: TopicColumns, cfg: ReadConfig) -> tuple[np.ndarray, str, list[str]]:
    return c.log_time, "log", ["log time (the type has no header)"]


def px4_time(c: TopicColumns, cfg: ReadConfig) -> tuple[np.ndarray, str, list[str]]:
    if cfg.clock == "log":
        return c.log_time, "log", ["log time (config clock = log)"]
    name = "timestamp_sample" if c.has("timestamp_sample") else "timestamp"
    us = np.asarray(c.get(name), dtype=np.int64)
    if len(us) and not np.any(us):
        return c.log_time, "log", [f"px4 {name} all zero: log time used"]
    return us * 1000, "px4", [f"px4 {name} (us since boot), mapped onto log time"]


def world_of(c: TopicColumns, cfg: ReadConfig) -> str:
    if cfg.world_frame != "auto":
        return cfg.world_frame
    fid = str(c.first.get("header.frame_id") or "")
    return "ned" if fid.lower().endswith("_ned") else "enu"


def to_paper(world: str, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return frames.enu_to_paper(a, b) if world == "enu" else frames.ned_to_paper(a, b)


def psi_of(world: str, q_xyzw: np.ndarray) -> np.ndarray:
    yaw = frames.quaternion_yaw(q_xyzw)
    return frames.yaw_enu_to_psi(yaw) if world == "enu" else frames.yaw_ned_to_psi(yaw)


def signal(role: str, c: TopicColumns, t: np.ndarray, clock: str,
            values: dict[str, np.ndarray], notes: list[str]) -> RoleSignal:
    return RoleSignal(role, c.topic, c.schema, np.asarray(t, dtype=np.int64), c.log_time,
                      clock, values, tuple(notes), c.engine)


def quat(c: TopicColumns, prefix: str) -> np.ndarray:
    return np.stack([f64(c, f"{prefix}.{k}") for k in "xyzw"], axis=-1)


def vec3(c: TopicColumns, new: str, old: tuple[str, str, str]) -> np.ndarray | None:
    if c.has(new):
        col = c.get(new)
        return np.asarray(col.uniform(new) if isinstance(col, Ragged) else col, dtype=float)
    if all(c.has(k) for k in old):
        return np.stack([f64(c, k) for k in old], axis=-1)
    return None


def scaled(c: TopicColumns, cfg: ReadConfig, raw: np.ndarray, unit: str,
            default_scale: float | None) -> tuple[np.ndarray, str]:
    scale = cfg.rudder_scale if cfg.rudder_scale is not None else default_scale
    if scale is None:
        raise LogError(
            f"{c.topic} ({c.schema}) gives the surface in {unit}: set [rudder] scale "
            "(rad per unit) in the config", setting="rudder.scale"
        )
    return raw * scale + cfg.rudder_offset, f"delta_r = {scale} * value + {cfg.rudder_offset} rad"


def surface_mapping(cfg: ReadConfig, kind: str, servo: ServoRange | None = None,
                    servo_source: str = "") -> SurfaceMapping | None:
    """The mapping of a rudder whose raw values are ``kind`` ("normalized" or "pwm").

    ``[rudder] full_throw`` set: normalized * full_throw, PWM through ``servo`` first (None
    for PWM: no mapping); else ``[rudder] scale``/``offset`` (None when no scale is set).
    """
    if cfg.full_throw is not None and (kind == "normalized" or servo is not None):
        src = (("full_throw", "[rudder] full_throw"),)
        if kind == "pwm":
            assert servo is not None
            return SurfaceMapping("pwm", cfg.full_throw, servo,
                                  sources=(("min/max/trim", servo_source or servo.source),
                                           *src))
        return SurfaceMapping("normalized", cfg.full_throw, sources=src)
    if cfg.rudder_scale is not None:
        return SurfaceMapping("scaled", scale=cfg.rudder_scale, offset=cfg.rudder_offset,
                              sources=(("scale", "[rudder] scale"),
                                       ("offset", "[rudder] offset")))
    return None


def surface_rad(c: TopicColumns, cfg: ReadConfig, raw: np.ndarray, kind: str, unit: str
                ) -> tuple[np.ndarray, str]:
    """``raw`` rudder values -> delta_r, rad, by ``cfg.surface`` (the log's own mapping) or
    :func:`surface_mapping`; the note says which numbers came from where."""
    m = cfg.surface or surface_mapping(cfg, kind)
    if m is None:
        need = ("[rudder] full_throw (rad at normalized +1), or scale (rad per unit) and "
                "offset" if kind == "normalized" else
                "[rudder] full_throw (rad at the servo's max) with the log's PWM range, or "
                "scale and offset (rad = scale * PWM + offset)")
        raise LogError(f"{c.topic} ({c.schema}) gives the surface in {unit}: set {need} in "
                       "the config", setting=("rudder.full_throw", "rudder.scale"))
    return m.to_rad(raw), m.describe()
