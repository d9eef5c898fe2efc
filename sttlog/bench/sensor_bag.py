"""Camera and lidar topics beside a simulated flight: the big bags of the ingest benchmark.

:func:`add_sensor_topics` copies every record of an MCAP flight (written by
:func:`sttlog.sim.write_mcap`) into a new MCAP and interleaves, in log-time order as a
recorder would, a ``sensor_msgs/msg/Image`` camera topic and a ``sensor_msgs/msg/PointCloud2``
lidar topic. Chunks then hold the flight's messages and the sensors' side by side, as in a
bag recorded by ``ros2 bag record -s mcap`` (chunks of 768 KiB, uncompressed, no CRC). The
flight's messages are copied byte for byte, so a reader must give the same FlightLog from
both files.

The CDR payloads are built here (little endian, ROS 2 XCDR1 alignment) instead of through
mcap_ros2's encoder: a 640x480 rgb8 image is one 921,600-byte ``data`` field, written as it
is.
"""

from __future__ import annotations

import heapq
import os
import struct
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sttlog.atomic import atomic_output
from sttlog.errors import InputError

_SEP = "=" * 80
_HEADER = "builtin_interfaces/Time stamp\nstring frame_id\n"
_TIME = "int32 sec\nuint32 nanosec\n"
#: ROS 2 schema texts (rosbag2 layout: own text, then each dependency).
IMAGE_SCHEMA = (
    "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\n"
    "uint8 is_bigendian\nuint32 step\nuint8[] data\n"
    f"{_SEP}\nMSG: std_msgs/Header\n{_HEADER}{_SEP}\nMSG: builtin_interfaces/Time\n{_TIME}")
POINTCLOUD2_SCHEMA = (
    "std_msgs/Header header\nuint32 height\nuint32 width\nPointField[] fields\n"
    "bool is_bigendian\nuint32 point_step\nuint32 row_step\nuint8[] data\nbool is_dense\n"
    f"{_SEP}\nMSG: std_msgs/Header\n{_HEADER}{_SEP}\nMSG: builtin_interfaces/Time\n{_TIME}"
    f"{_SEP}\nMSG: sensor_msgs/PointField\n"
    "uint8 INT8 = 1\nuint8 UINT8 = 2\nuint8 INT16 = 3\nuint8 UINT16 = 4\nuint8 INT32 = 5\n"
    "uint8 UINT32 = 6\nuint8 FLOAT32 = 7\nuint8 FLOAT64 = 8\n"
    "string name\nuint32 offset\nuint8 datatype\nuint32 count\n")


@dataclass(frozen=True)
class SensorSpec:
    """The sensor topics to add.

    camera_hz : image rate, Hz (0: no camera); width, height : pixels (rgb8, 3 bytes each);
    lidar_hz : point cloud rate, Hz (0: no lidar); lidar_points : points per cloud (x, y, z,
    intensity float32: 16 bytes each); seed : the pixel and point noise.
    """

    camera_hz: float = 10.0
    width: int = 640
    height: int = 480
    lidar_hz: float = 10.0
    lidar_points: int = 30_000
    seed: int = 0

    def __post_init__(self) -> None:
        if self.camera_hz < 0 or self.lidar_hz < 0:
            raise InputError("sensor rates must be >= 0 Hz")
        if self.width <= 0 or self.height <= 0 or self.lidar_points <= 0:
            raise InputError("image size and lidar points must be > 0")

    def bytes_per_second(self) -> float:
        """Sensor payload written per second of flight, bytes."""
        return (self.camera_hz * self.width * self.height * 3
                + self.lidar_hz * self.lidar_points * 16)


class _Cdr:
    """A little-endian CDR buffer (alignment relative to the end of the 4-byte header)."""

    def __init__(self) -> None:
        self.buf = bytearray(b"\x00\x01\x00\x00")

    def _align(self, n: int) -> None:
        self.buf.extend(b"\x00" * ((-(len(self.buf) - 4)) % n))

    def u8(self, v: int) -> None:
        self.buf.append(v)

    def u32(self, v: int) -> None:
        self._align(4)
        self.buf.extend(struct.pack("<I", v))

    def string(self, s: str) -> None:
        raw = s.encode() + b"\x00"
        self.u32(len(raw))
        self.buf.extend(raw)

    def header(self, t_ns: int, frame: str) -> None:
        self.u32(t_ns // 1_000_000_000)
        self.u32(t_ns % 1_000_000_000)
        self.string(frame)

    def blob(self, data: bytes | memoryview) -> None:
        self.u32(len(data))
        self.buf.extend(data)


def image_cdr(t_ns: int, width: int, height: int, pixels: bytes | memoryview) -> bytes:
    """A sensor_msgs/msg/Image (rgb8) in CDR."""
    c = _Cdr()
    c.header(t_ns, "camera")
    c.u32(height)
    c.u32(width)
    c.string("rgb8")
    c.u8(0)
    c.u32(width * 3)
    c.blob(pixels)
    return bytes(c.buf)


def pointcloud2_cdr(t_ns: int, points: np.ndarray) -> bytes:
    """A sensor_msgs/msg/PointCloud2 of (n, 4) float32 x, y, z, intensity, in CDR."""
    pts = np.ascontiguousarray(points, dtype="<f4")
    c = _Cdr()
    c.header(t_ns, "lidar")
    c.u32(1)
    c.u32(len(pts))
    c.u32(4)
    for k, name in enumerate(("x", "y", "z", "intensity")):
        c.string(name)
        c.u32(4 * k)
        c.u8(7)  # FLOAT32
        c.u32(1)
    c.u8(0)
    c.u32(16)
    c.u32(16 * len(pts))
    c.blob(pts.tobytes())
    c.u8(1)
    return bytes(c.buf)


def _sensor_messages(spec: SensorSpec, t0: int, t1: int) -> Iterator[tuple[int, str, bytes]]:
    """(log time ns, topic, CDR) of the camera and lidar between t0 and t1, in time order."""
    rng = np.random.default_rng(spec.seed)
    # a sky-to-ground gradient: the static part of every frame (noise is added per frame)
    rows = np.linspace(40, 200, spec.height, dtype=np.float32)[:, None, None]
    base = np.broadcast_to(rows, (spec.height, spec.width, 3)).astype(np.uint8)

    def camera() -> Iterator[tuple[int, str, bytes]]:
        if spec.camera_hz <= 0:
            return
        step = round(1e9 / spec.camera_hz)
        for t in range(t0, t1 + 1, step):
            noise = rng.integers(0, 16, size=base.shape, dtype=np.uint8)
            yield t, "/camera/image_raw", image_cdr(t, spec.width, spec.height,
                                                    (base + noise).tobytes())

    def lidar() -> Iterator[tuple[int, str, bytes]]:
        if spec.lidar_hz <= 0:
            return
        step = round(1e9 / spec.lidar_hz)
        for t in range(t0 + step // 2, t1 + 1, step):  # half a period after the camera
            pts = rng.normal(0.0, 20.0, size=(spec.lidar_points, 4)).astype("<f4")
            yield t, "/lidar/points", pointcloud2_cdr(t, pts)

    yield from heapq.merge(camera(), lidar(), key=lambda m: m[0])


def add_sensor_topics(
    flight: str | os.PathLike[str],
    out: str | os.PathLike[str],
    spec: SensorSpec | None = None,
    *,
    chunk_size: int = 768 * 1024,
    compression: str = "none",
    crc: bool = False,
    separate_chunks: bool = False,
) -> Path:
    """Write ``out``: every message of the MCAP ``flight`` plus camera and lidar topics.

    Parameters
    ----------
    flight : path-like
        An MCAP file (its schemas, channels, messages and metadata are copied).
    out : path-like
        The new MCAP, written atomically.
    spec : SensorSpec, optional
        Rates and sizes of the sensor topics (default: 640x480 rgb8 at 10 Hz, 30k points at
        10 Hz: about 14 MB per second of flight).
    chunk_size : int
        Target uncompressed chunk size, bytes (768 KiB: the mcap C++ writer's default, which
        ``ros2 bag record`` uses).
    compression : {"none", "zstd", "lz4"}
        Chunk compression. ``ros2 bag record -s mcap`` writes uncompressed chunks without a
        CRC unless told otherwise (rosbag2_storage_mcap's defaults: ``compression: None``,
        ``noChunkCRC: true``); the defaults here are those.
    crc : bool
        Store each chunk's CRC.
    separate_chunks : bool
        Put every sensor message in a chunk of its own (a writer that chunks per topic);
        default: interleaved with the flight's messages, as a recorder writes them.
    """
    from mcap.reader import make_reader
    from mcap.writer import CompressionType, Writer

    comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
            "none": CompressionType.NONE}.get(compression)
    if comp is None:
        raise InputError(f"compression must be zstd, lz4 or none, got {compression!r}")
    spec = spec or SensorSpec()
    dst = Path(out)
    with open(flight, "rb") as src, atomic_output(dst) as fh:
        reader = make_reader(src)
        summary = reader.get_summary()
        if summary is None or summary.statistics is None:
            raise InputError(f"{flight}: needs an MCAP with a summary (written by write_mcap)")
        st = summary.statistics
        w = Writer(fh, chunk_size=chunk_size, compression=comp, enable_crcs=crc)
        w.start(profile="ros2", library="sttlog.bench.sensor_bag")
        sids = {sid: w.register_schema(s.name, s.encoding, s.data)
                for sid, s in summary.schemas.items()}
        cids = {cid: w.register_channel(c.topic, c.message_encoding, sids.get(c.schema_id, 0),
                                        dict(c.metadata))
                for cid, c in summary.channels.items()}
        img_s = w.register_schema("sensor_msgs/msg/Image", "ros2msg", IMAGE_SCHEMA.encode())
        pc_s = w.register_schema("sensor_msgs/msg/PointCloud2", "ros2msg",
                                 POINTCLOUD2_SCHEMA.encode())
        sensor_ch = {"/camera/image_raw": w.register_channel("/camera/image_raw", "cdr", img_s),
                     "/lidar/points": w.register_channel("/lidar/points", "cdr", pc_s)}
        seq = dict.fromkeys(sensor_ch, 0)
        flight_msgs = ((m.log_time, 0, m) for _s, _c, m in
                       reader.iter_messages(log_time_order=True))
        sensor_msgs = ((t, 1, (topic, data)) for t, topic, data in
                       _sensor_messages(spec, st.message_start_time, st.message_end_time))
        item: Any
        for t, kind, item in heapq.merge(flight_msgs, sensor_msgs, key=lambda m: (m[0], m[1])):
            if kind == 0:
                w.add_message(cids[item.channel_id], log_time=t, data=item.data,
                              publish_time=item.publish_time, sequence=item.sequence)
            else:
                topic, data = item
                if separate_chunks:
                    w.flush()  # the flight's messages so far: a chunk of their own
                w.add_message(sensor_ch[topic], log_time=t, data=data, publish_time=t,
                              sequence=seq[topic])
                if separate_chunks:
                    w.flush()
                seq[topic] += 1
        for meta in reader.iter_metadata():
            w.add_metadata(meta.name, dict(meta.metadata))
        w.finish()
    return dst
