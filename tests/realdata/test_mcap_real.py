"""ROS 2 MCAP logs recorded by others (evo's TurtleBot/Nav2 recording, rosbag2's test bags),
read by sttlog (both engines) and, in the test, by the ``mcap`` reader with the
``mcap_ros2`` decoder.

ROS is ENU/FLU (REP-103). Hand conversion to the paper's frame: x north = ENU y, y east =
ENU x, ``psi = pi/2 - yaw_ENU``; nav_msgs/Odometry's twist is in the child (body FLU) frame,
so the world velocity is ``R(q) v`` and the paper's yaw rate (clockwise) is ``-(R(q) w)_up``.
"""

from __future__ import annotations

import functools
import json
import math
import warnings
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from sttlog.cli import app
from sttlog.io import read_flightlog
from sttlog.io.config import ReadConfig

from .realdata import listing, real_file, real_folder

runner = CliRunner()
NAV2 = "evo/test/data/nav2_turtlebot.mcap"
POSE_ONLY = ReadConfig(required=("pose",))


def _info(path: Path, *args: str) -> dict:
    res = runner.invoke(app, ["info", str(path), "--json", *args])
    assert res.exit_code == 0, res.output
    return json.loads(res.output)


@functools.cache
def _mcap_summary(files: tuple[Path, ...]) -> tuple[dict[str, tuple[str, int]], int, int]:
    """topic -> (schema name, count) and first/last log time (ns), over every message."""
    from mcap.reader import make_reader

    topics: dict[str, tuple[str, int]] = {}
    lo, hi = 2**63, 0
    for path in files:
        with path.open("rb") as f:
            r = make_reader(f)
            summary = r.get_summary()  # channels without messages are topics too
            for ch in (summary.channels.values() if summary else ()):
                topics.setdefault(ch.topic, (summary.schemas[ch.schema_id].name, 0))
            for sch, ch, m in r.iter_messages():
                name, n = topics.get(ch.topic, (sch.name, 0))
                topics[ch.topic] = (name, n + 1)
                lo, hi = min(lo, m.log_time), max(hi, m.log_time)
    return topics, lo, hi


def _check_info(path: Path, files: tuple[Path, ...]) -> dict:
    before = listing(path if path.is_dir() else path.parent)
    doc = _info(path)
    topics, lo, hi = _mcap_summary(files)
    assert doc["format"] == "mcap"
    assert {t["topic"]: (t["type"], t["count"]) for t in doc["topics"]} == topics
    assert doc["messages"] == sum(n for _, n in topics.values())
    assert doc["start_unix_s"] == pytest.approx(lo / 1e9, abs=1e-9)
    assert doc["duration_s"] == pytest.approx((hi - lo) / 1e9, abs=1e-9)
    assert listing(path if path.is_dir() else path.parent) == before
    return doc


def test_nav2_info_matches_the_mcap_reader():
    path = real_file(NAV2)
    doc = _check_info(path, (path,))
    # /odom and /amcl_pose both fit the pose role; the REP-105 stack (/odom with /tf) picks
    # /odom, and what is left to stop an analysis is the missing rudder
    assert doc["stack"]["name"].startswith("REP-105")
    assert doc["roles"]["pose"] == {"topic": "/odom", "type": "nav_msgs/msg/Odometry",
                                    "how": "detected (REP-105 (odom / tf) topic)"}
    assert "no topic for the required rudder role" in doc["problems"][0]
    rates = {t["topic"]: t["rate_hz"] for t in doc["topics"]}
    topics, lo, hi = _mcap_summary((path,))
    assert rates["/odom"] == pytest.approx((topics["/odom"][1] - 1) / ((hi - lo) / 1e9),
                                           rel=1e-9)


@pytest.mark.parametrize("folder", [
    "rosbag2/rosbag2_py/test/resources/mcap/talker",
    "rosbag2/rosbag2_tests/resources/mcap/cdr_test",
    "rosbag2/rosbag2_tests/resources/mcap/bag_with_topics_and_service_events",
    "rosbag2/rosbag2_py/test/resources/mcap/wbag",  # split in 5 files
])
def test_rosbag2_mcap_folder_info_matches_the_mcap_reader(folder):
    path = real_folder(folder)
    _check_info(path, tuple(sorted(path.glob("*.mcap"))))


# ---------------------------------------------------------------------- Odometry values
def _rot(q_xyzw: np.ndarray) -> np.ndarray:
    """Rotation matrices (n, 3, 3) of unit quaternions (x, y, z, w): body -> world."""
    x, y, z, w = q_xyzw.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], axis=-2)


@functools.cache
def _decoded(path: Path, topic: str) -> dict[str, np.ndarray]:
    """Header stamp (ns), ENU position, quaternion (x y z w) and, for Odometry, the body
    twist, decoded by mcap_ros2."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out: dict[str, list] = {"t": [], "p": [], "q": [], "v": [], "w": []}
    with path.open("rb") as f:
        r = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, _, _, m in r.iter_decoded_messages(topics=[topic]):
            out["t"].append(m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec)
            pose = m.pose.pose
            out["p"].append((pose.position.x, pose.position.y))
            o = pose.orientation
            out["q"].append((o.x, o.y, o.z, o.w))
            if hasattr(m, "twist"):
                lin, ang = m.twist.twist.linear, m.twist.twist.angular
                out["v"].append((lin.x, lin.y, lin.z))
                out["w"].append((ang.x, ang.y, ang.z))
    return {k: np.array(v, dtype=np.int64 if k == "t" else float) for k, v in out.items()}


def _expected(d: dict[str, np.ndarray], t: np.ndarray) -> dict[str, np.ndarray]:
    """The paper-frame columns by hand, interpolated onto the table's t."""
    ts = (d["t"] - d["t"].min()) / 1e9
    o = np.argsort(ts, kind="stable")
    ts = ts[o]
    q = d["q"][o] / np.linalg.norm(d["q"][o], axis=1, keepdims=True)
    x, y, z, w = q.T
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    cols = {"x": d["p"][o, 1], "y": d["p"][o, 0], "psi": math.pi / 2 - np.unwrap(yaw)}
    if len(d["v"]):
        r = _rot(q)
        v = np.einsum("nij,nj->ni", r, d["v"][o])
        cols.update(vx=v[:, 1], vy=v[:, 0], r=-np.einsum("nj,nj->n", r[:, 2], d["w"][o]))
    return {k: np.interp(t, ts, v) for k, v in cols.items()}


@pytest.mark.parametrize("engine", ["rerun", "mcap_ros2"])
@pytest.mark.parametrize("topic", ["/odom", "/amcl_pose"])
def test_nav2_pose_is_the_enu_pose_turned_into_the_paper_frame_by_hand(topic, engine):
    path = real_file(NAV2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        log = read_flightlog(path, config=POSE_ONLY, pose_topic=topic, engine=engine)
    tab = log.table
    want = _expected(_decoded(path, topic), tab["t"].to_numpy())
    ok = tab["x"].notna().to_numpy()
    assert ok.mean() > 0.8
    # the robot drives: a frame or sign slip cannot hide in a still log
    assert np.ptp(want["x"][ok]) > 3 and np.ptp(want["y"][ok]) > 3
    assert np.ptp(want["psi"][ok]) > 3
    for col, v in want.items():
        got = tab[col].to_numpy()
        err = got[ok] - v[ok]
        if col == "psi":
            err = (err + np.pi) % (2 * np.pi) - np.pi
        assert np.max(np.abs(err)) < 1e-6, col
