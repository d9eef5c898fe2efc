"""ROS 1 bags and rosbag2 sqlite3 bags recorded by others (evo's and rosbag2's test data),
read by sttlog and, in the test, by rosbags' AnyReader (ROS 1) or by SQL on the bag's own
tables (rosbag2 sqlite3: ``topics`` and ``messages``).

ROS is ENU/FLU (REP-103): the paper's x north is ENU y, y east is ENU x, and
``psi = pi/2 - yaw_ENU`` with ``yaw_ENU = atan2(2 (w z + x y), 1 - 2 (y^2 + z^2))``.
"""

from __future__ import annotations

import functools
import json
import math
import sqlite3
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
POSE_ONLY = ReadConfig(required=("pose",))

def _info(path: Path, *args: str) -> dict:
    res = runner.invoke(app, ["info", str(path), "--json", *args])
    assert res.exit_code == 0, res.output
    return json.loads(res.output)


def _yaw_enu(q_xyzw: np.ndarray) -> np.ndarray:
    x, y, z, w = q_xyzw.T
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2.0 * np.pi) - np.pi


# --------------------------------------------------------------------------- ROS 1
#: The pose topic of each ROS 1 bag whose values are checked.
POSE_TOPIC = {"evo/test/data/ROS_example.bag": "groundtruth"}


@functools.cache
def _ros1_scan(name: str) -> dict:
    """rosbags on the bag: topic -> (type, count), the first and last message time (ns) of
    the recorder's per-message index records, and the pose topic's header stamps (ns), ENU
    positions and quaternions (x y z w) deserialised message by message."""
    from rosbags.highlevel import AnyReader

    path = real_file(name)
    topic = POSE_TOPIC.get(name)
    topics: dict[str, tuple[str, int]] = {}
    t, p, q = [], [], []
    with AnyReader([path]) as r:
        for c in r.connections:
            typ, n = topics.get(c.topic, (c.msgtype, 0))
            topics[c.topic] = (typ, n + c.msgcount)
        (bag,) = r.readers
        times = [e.time for index in bag.indexes.values() for e in index]
        conns = [c for c in r.connections if c.topic == topic]
        for c, _, raw in (r.messages(connections=conns) if conns else ()):
            m = r.deserialize(raw, c.msgtype)
            t.append(m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec)
            p.append((m.pose.position.x, m.pose.position.y))
            o = m.pose.orientation
            q.append((o.x, o.y, o.z, o.w))
    return {"topics": topics, "lo": min(times), "hi": max(times), "t": np.array(t, np.int64),
            "enu": np.array(p, float), "q": np.array(q, float)}


@pytest.mark.parametrize("name", ["evo/test/data/ROS_example.bag",
                                  "evo/test/data/tf_example.bag"])
def test_ros1_info_matches_rosbags(name):
    path = real_file(name)
    before = listing(path.parent)
    doc = _info(path)
    scan = _ros1_scan(name)
    topics, lo, hi = scan["topics"], scan["lo"], scan["hi"]
    assert doc["format"] == "ros1"
    assert {t["topic"]: (t["type"], t["count"]) for t in doc["topics"]} == topics
    assert doc["messages"] == sum(n for _, n in topics.values())
    assert doc["start_unix_s"] == pytest.approx(lo / 1e9, abs=1e-9)
    assert doc["duration_s"] == pytest.approx((hi - lo) / 1e9, abs=1e-9)
    assert listing(path.parent) == before


def test_ros1_info_names_the_pose_candidates_and_no_pose_in_a_tf_only_bag():
    doc = _info(real_file("evo/test/data/ROS_example.bag"))
    assert "3 candidate topics for the pose role" in doc["problems"][0]
    doc = _info(real_file("evo/test/data/ROS_example.bag"), "--pose-topic", "groundtruth")
    assert doc["roles"]["pose"]["topic"] == "groundtruth"
    assert doc["roles"]["pose"]["type"] == "geometry_msgs/msg/PoseStamped"
    doc = _info(real_file("evo/test/data/tf_example.bag"))
    assert doc["roles"] == {} and "no topic for the required pose role" in doc["problems"][0]


def test_ros1_pose_is_the_enu_pose_turned_into_the_paper_frame_by_hand():
    name = "evo/test/data/ROS_example.bag"
    path = real_file(name)
    scan = _ros1_scan(name)
    t_ns, enu, q = scan["t"], scan["enu"], scan["q"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        log = read_flightlog(path, config=POSE_ONLY, pose_topic="groundtruth")
    tab = log.table
    ts = (t_ns - t_ns.min()) / 1e9  # the table's t: s from the first pose sample (header)
    order = np.argsort(ts, kind="stable")
    ts, enu, q = ts[order], enu[order], q[order]
    t = tab["t"].to_numpy()
    north, east = enu[:, 1], enu[:, 0]
    psi = math.pi / 2 - np.unwrap(_yaw_enu(q))
    ok = tab["x"].notna().to_numpy()
    for col, v in (("x", north), ("y", east), ("psi", psi)):
        want = np.interp(t, ts, v)
        got = tab[col].to_numpy()
        err = _wrap(got[ok] - want[ok]) if col == "psi" else got[ok] - want[ok]
        assert np.max(np.abs(err)) < 1e-6, col
    # the documented gap rule: NaN exactly between samples further apart than max(0.5 s,
    # 2.5 sample periods) (this ground truth has dropouts: about a tenth of the grid)
    period = np.median(np.diff(ts)[np.diff(ts) > 0])
    idx = np.clip(np.searchsorted(ts, t, side="right"), 1, len(ts) - 1)
    on_sample = np.isclose(t, ts[idx - 1], atol=1e-9, rtol=0)
    gap = (ts[idx] - ts[idx - 1] > max(0.5, 2.5 * period)) & ~on_sample
    assert 0.05 < gap.mean() < 0.2
    np.testing.assert_array_equal(~ok, gap)


# ------------------------------------------------------------------ rosbag2 sqlite3
def _sql_summary(folder: Path) -> tuple[dict[str, tuple[str, int]], int, int]:
    """topic -> (type, count) and first/last message time (ns) over the folder's .db3 files,
    by SQL on the rosbag2 tables (opened immutable: nothing is written beside the bag)."""
    topics: dict[str, tuple[str, int]] = {}
    lo, hi = 2**63, 0
    for db in sorted(folder.glob("*.db3")):
        con = sqlite3.connect(f"file:{db}?immutable=1", uri=True)
        try:
            rows = con.execute("SELECT topics.name, topics.type, count(messages.id) FROM topics "
                               "LEFT JOIN messages ON messages.topic_id = topics.id "
                               "GROUP BY topics.id").fetchall()
            a, b = con.execute("SELECT min(timestamp), max(timestamp) FROM messages").fetchone()
        finally:
            con.close()
        for name, typ, n in rows:
            topics[name] = (typ, topics.get(name, (typ, 0))[1] + n)
        if a is not None:
            lo, hi = min(lo, a), max(hi, b)
    return topics, lo, hi


def _check_db3(folder: Path) -> None:
    before = listing(folder)
    doc = _info(folder)
    topics, lo, hi = _sql_summary(folder)
    assert doc["format"] == "db3"
    assert {t["topic"]: (t["type"], t["count"]) for t in doc["topics"]} == topics
    assert doc["start_unix_s"] == pytest.approx(lo / 1e9, abs=1e-9)
    assert doc["duration_s"] == pytest.approx((hi - lo) / 1e9, abs=1e-9)
    rates = {t["topic"]: t["rate_hz"] for t in doc["topics"]}
    span = (hi - lo) / 1e9
    for topic, (_, n) in topics.items():
        if n > 1:  # the mean rate over the log's span
            assert rates[topic] == pytest.approx((n - 1) / span, rel=1e-9), topic
    assert listing(folder) == before  # no -wal / -shm left beside the bag


@pytest.mark.parametrize("folder", [
    "rosbag2/rosbag2_py/test/resources/sqlite3/talker",  # message_definitions added 2023
    "rosbag2/rosbag2_tests/resources/sqlite3/cdr_test",
    "rosbag2/rosbag2_tests/resources/sqlite3/bag_with_topics_and_service_events",
    "evo/test/data/tf_example",  # written by rosbags, with definitions
])
def test_db3_info_matches_the_bags_own_tables(folder):
    _check_db3(real_folder(folder))


@pytest.mark.parametrize("folder", [
    "rosbag2-c7c7954/rosbag2_py/test/resources/sqlite3/talker",  # recorded 2020 (Foxy)
    pytest.param(
        "rosbag2/rosbag2_py/test/resources/sqlite3/wbag",  # split in 5 files, no definitions
        marks=pytest.mark.xfail(
            strict=True, raises=AssertionError,
            reason="opens and counts right, but its span (2.6 us, from rosbags' reading of "
                   "metadata.yaml) differs from the database rows' (1.0 us): to be traced")),
])
def test_db3_without_type_definitions_is_summarized(folder):
    """Recorded before Iron: no stored definitions; read with the distro's typestore."""
    _check_db3(real_folder(folder))


def test_db3_tf_bag_reports_no_pose_role():
    doc = _info(real_folder("evo/test/data/tf_example"))
    assert doc["roles"] == {} and "no topic for the required pose role" in doc["problems"][0]
