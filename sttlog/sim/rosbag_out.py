"""Write a simulated flight as a ROS 1 bag or a rosbag2 sqlite3 (.db3) bag through rosbags.

The same topics, types and frames as :func:`sttlog.sim.write_mcap` (REP-103): ``/odom``
nav_msgs/msg/Odometry (ENU pose in ``map``, FLU twist in ``base_link``), ``/wind``
geometry_msgs/msg/Vector3Stamped (ENU), ``/rudder`` and ``/airspeed`` std_msgs/msg/Float64,
``/waypoints`` nav_msgs/msg/Path. Types and their definitions come from rosbags' typestores
(ROS 1 Noetic for .bag, ROS 2 Humble for .db3) and are stored in the bag. Written in a
temporary sibling, then renamed onto the target, with the truth JSON beside it.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from sttlog.errors import InputError
from sttlog.sim.mcap_out import TOPICS, truth_path, write_truth
from sttlog.sim.result import SimResult
from sttlog.sim.ros_fields import RosSamples, ros_samples


def _messages(s: RosSamples, types: dict[str, Any], ros1: bool, airspeed: bool
              ) -> Any:
    """Yield (role, log time ns, message object) in time order."""
    T = types
    Time = T["builtin_interfaces/msg/Time"]
    Header = T["std_msgs/msg/Header"]
    Point, Quat, Pose = (T["geometry_msgs/msg/Point"], T["geometry_msgs/msg/Quaternion"],
                         T["geometry_msgs/msg/Pose"])
    Vec3, Twist = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Twist"]
    PoseCov, TwistCov = (T["geometry_msgs/msg/PoseWithCovariance"],
                         T["geometry_msgs/msg/TwistWithCovariance"])
    Odom, F64 = T["nav_msgs/msg/Odometry"], T["std_msgs/msg/Float64"]
    V3S, PathMsg, PoseSt = (T["geometry_msgs/msg/Vector3Stamped"], T["nav_msgs/msg/Path"],
                            T["geometry_msgs/msg/PoseStamped"])
    seq = {"seq": 0} if ros1 else {}

    def hdr(ns: int) -> Any:
        return Header(**seq, stamp=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000),
                      frame_id="map")

    ts = s.t_ns.tolist()
    alt = s.altitude
    h0 = hdr(ts[0])
    poses = [PoseSt(header=h0, pose=Pose(position=Point(x=a, y=b, z=alt),
                                         orientation=Quat(x=0.0, y=0.0, z=0.0, w=1.0)))
             for a, b in zip(s.wp_e.tolist(), s.wp_n.tolist(), strict=True)]
    yield "waypoints", ts[0], PathMsg(header=h0, poses=poses)
    xs, ys, q, vb, wb = s.x.tolist(), s.y.tolist(), s.q.tolist(), s.v_body.tolist(), \
        s.w_body.tolist()
    dr, air, we, wn = s.delta_r.tolist(), s.airspeed.tolist(), s.wind_e.tolist(), \
        s.wind_n.tolist()
    pc, tc = s.pose_cov.copy(), s.twist_cov.copy()
    for i, t in enumerate(ts):
        h = hdr(t)
        odom = Odom(
            header=h, child_frame_id="base_link",
            pose=PoseCov(pose=Pose(position=Point(x=xs[i], y=ys[i], z=alt),
                                   orientation=Quat(x=q[i][0], y=q[i][1], z=q[i][2], w=q[i][3])),
                         covariance=pc),
            twist=TwistCov(twist=Twist(linear=Vec3(x=vb[i][0], y=vb[i][1], z=vb[i][2]),
                                       angular=Vec3(x=wb[i][0], y=wb[i][1], z=wb[i][2])),
                           covariance=tc))
        yield "pose", t, odom
        yield "rudder", t, F64(data=dr[i])
        if airspeed:
            yield "airspeed", t, F64(data=air[i])
        if i % s.wind_every == 0:
            yield "wind", t, V3S(header=h, vector=Vec3(x=we[i], y=wn[i], z=0.0))


@contextlib.contextmanager
def _atomic_target(path: Path) -> Any:
    """A temporary sibling path to write; renamed onto ``path`` on success."""
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise InputError(f"output folder {folder} does not exist; create it first")
    tmpdir = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder))
    tmp = tmpdir / path.name
    try:
        yield tmp
        if path.is_dir():
            shutil.rmtree(path)
        os.replace(tmp, path)
    finally:
        shutil.rmtree(tmpdir, ignore_errors=True)


def _write(result: SimResult, path: Path, ros1: bool, airspeed: bool,
           truth_json: bool, compression: str = "none") -> Path:
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    s = ros_samples(result)
    with _atomic_target(path) as tmp:
        if ros1:
            from rosbags.rosbag1 import Writer as W1

            writer: Any = W1(tmp)
            if compression != "none":
                writer.set_compression(W1.CompressionFormat[compression.upper()])
            ser: Callable[[Any, str], bytes | memoryview] = store.serialize_ros1
        else:
            from rosbags.rosbag2 import Writer as W2

            writer = W2(tmp, version=9)
            ser = store.serialize_cdr
        with writer:
            conns = {role: writer.add_connection(topic, typ, typestore=store)
                     for role, (topic, typ) in TOPICS.items() if airspeed or role != "airspeed"}
            for role, t, msg in _messages(s, store.types, ros1, airspeed):
                writer.write(conns[role], t, ser(msg, TOPICS[role][1]))
    if truth_json:
        write_truth(result, truth_path(path), topics={TOPICS[r][0]: TOPICS[r][1] for r in TOPICS
                                                       if airspeed or r != "airspeed"})
    return path


def write_bag(result: SimResult, path: str | os.PathLike[str], *, airspeed: bool = True,
              truth_json: bool = True, compression: str = "none") -> Path:
    """Write ``result`` as a ROS 1 bag (v2.0) at ``path`` (.bag).

    ``compression``: chunk compression, "none", "bz2" or "lz4". Returns the path written;
    ``<stem>.truth.json`` beside it unless ``truth_json=False``.
    """
    if compression not in ("none", "bz2", "lz4"):
        raise InputError(f"ROS 1 bag compression must be none, bz2 or lz4, got {compression!r}")
    return _write(result, Path(path), True, airspeed, truth_json, compression)


def write_db3(result: SimResult, path: str | os.PathLike[str], *, airspeed: bool = True,
              truth_json: bool = True) -> Path:
    """Write ``result`` as a rosbag2 sqlite3 bag: the folder ``path`` (metadata.yaml and
    ``<name>.db3``, storage format version 9)."""
    return _write(result, Path(path), False, airspeed, truth_json)
