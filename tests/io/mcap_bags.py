"""Build small ROS 2 MCAP bags in tests with the mcap writer and mcap_ros2's CDR encoder."""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
from mcap.writer import CompressionType, IndexType, Writer
from mcap_ros2._dynamic import serialize_dynamic

from sttlog import frames
from sttlog.io.ros.msgdefs import schema_text, type_name

T0 = 1_700_000_000_000_000_000  # ns

Messages = Iterable[tuple[int, dict[str, Any]]]


def write_bag(
    path: Path,
    topics: dict[str, tuple[str, Messages]],
    *,
    compression: str = "zstd",
    summary: bool = True,
    chunked: bool = True,
    chunk_size: int = 1 << 20,
) -> Path:
    """Write ``topics`` (topic -> (type, [(log_time_ns, message dict)])) to ``path``.

    ``type`` may carry a px4 generation suffix (``px4_msgs/msg/ActuatorServos@1.17``).
    Messages are written in log-time order across topics.
    """
    comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
            "none": CompressionType.NONE}[compression]
    with open(path, "wb") as fh:
        w = Writer(fh, chunk_size=chunk_size, compression=comp, use_chunking=chunked,
                   index_types=IndexType.ALL if summary else IndexType.NONE,
                   repeat_channels=summary, repeat_schemas=summary, use_statistics=summary,
                   use_summary_offsets=summary)
        w.start(profile="ros2", library="sttlog-tests")
        queue = []
        for topic, (typ, msgs) in topics.items():
            name = type_name(typ)
            text = schema_text(typ)
            sid = w.register_schema(name, "ros2msg", text.encode())
            cid = w.register_channel(topic, "cdr", sid)
            enc = serialize_dynamic(name, text)[name]
            queue.extend((t, cid, enc(m)) for t, m in msgs)
        for t, cid, data in sorted(queue, key=lambda e: e[0]):
            w.add_message(cid, log_time=t, data=data, publish_time=t)
        w.finish()
    return path


def stamp(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def header(ns: int, frame: str = "map") -> dict[str, Any]:
    return {"stamp": stamp(ns), "frame_id": frame}


def times(n: int, rate: float = 10.0, t0: int = T0) -> list[int]:
    return [t0 + round(i * 1e9 / rate) for i in range(n)]


# A reference flight for type tests: straight and level, in the paper frame.
#   x (north) = 20 + 3 t, y (east) = 10 + 2 t, psi = 60 deg, yaw rate 0,
#   wind (north 1.5, east -0.5), delta_r = 0.1 sin(t), airspeed 17 m/s.
PSI = math.radians(60.0)


def truth(t: np.ndarray) -> dict[str, np.ndarray]:
    one = np.ones_like(t)
    return {"x": 20 + 3 * t, "y": 10 + 2 * t, "psi": PSI * one, "vx": 3.0 * one,
            "vy": 2.0 * one, "wx": 1.5 * one, "wy": -0.5 * one, "delta_r": 0.1 * np.sin(t),
            "airspeed": 17.0 * one}


def enu_quat(psi: float, pitch: float = 0.0, roll: float = 0.0) -> dict[str, float]:
    q = frames.enu_attitude_from_psi(psi, pitch, roll)
    return dict(zip("xyzw", map(float, q), strict=True))


def odometry(ts: list[int], pitch: float = 0.2, roll: float = -0.3,
             yaw_rate: float = 0.0) -> Messages:
    """Odometry of the reference flight, body twist FLU rotated by a rolled, pitched attitude."""
    q = frames.enu_attitude_from_psi(PSI, pitch, roll)
    v_body = frames.world_to_body(q, [2.0, 3.0, 0.0])  # ENU (east 2, north 3)
    w_body = frames.world_to_body(q, [0.0, 0.0, -yaw_rate])
    for ns in ts:
        t = (ns - T0) / 1e9
        yield ns, {
            "header": header(ns), "child_frame_id": "base_link",
            "pose": {"pose": {"position": {"x": 10 + 2 * t, "y": 20 + 3 * t, "z": 50.0},
                              "orientation": enu_quat(PSI, pitch, roll)},
                     "covariance": [0.0] * 36},
            "twist": {"twist": {"linear": dict(zip("xyz", map(float, v_body), strict=True)),
                                "angular": dict(zip("xyz", map(float, w_body), strict=True))},
                      "covariance": [0.0] * 36},
        }


def pose_stamped(ts: list[int], with_cov: bool = False) -> Messages:
    for ns in ts:
        t = (ns - T0) / 1e9
        pose = {"position": {"x": 10 + 2 * t, "y": 20 + 3 * t, "z": 50.0},
                "orientation": enu_quat(PSI, 0.1, 0.4)}
        body = {"pose": pose, "covariance": [0.0] * 36} if with_cov else pose
        yield ns, {"header": header(ns), "pose": body}


def float_msgs(ts: list[int], fn) -> Messages:
    for ns in ts:
        yield ns, {"data": float(fn((ns - T0) / 1e9))}


def rudder(ts: list[int]) -> Messages:
    return float_msgs(ts, lambda t: 0.1 * math.sin(t))


def wind_vec(ts: list[int]) -> Messages:
    for ns in ts:
        yield ns, {"header": header(ns), "vector": {"x": -0.5, "y": 1.5, "z": 0.0}}


def path_msg(ns: int, pts_paper: list[tuple[float, float]]) -> Messages:
    poses = [{"header": header(ns), "pose": {"position": {"x": e, "y": n, "z": 0.0},
                                             "orientation": {"x": 0.0, "y": 0.0, "z": 0.0,
                                                             "w": 1.0}}}
             for n, e in pts_paper]
    yield ns, {"header": header(ns), "poses": poses}
