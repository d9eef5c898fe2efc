"""The vectorised bag decoder: same values as rosbags' per-message deserialisation, and a
refusal (None: the caller decodes message by message) wherever the layout may differ."""

from __future__ import annotations

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from sttlog.io.rosbag.vector import decode_vectorised

ODOM = "nav_msgs/msg/Odometry"
PATHS = ("header.stamp.sec", "header.stamp.nanosec", "pose.pose.position.x",
         "pose.pose.orientation.w", "twist.twist.angular.z", "pose.covariance")


def _odoms(store, ros1: bool, frames: list[str]):
    T = store.types
    rng = np.random.default_rng(0)
    out = []
    for i, fid in enumerate(frames):
        hdr = T["std_msgs/msg/Header"](
            **({"seq": i} if ros1 else {}),
            stamp=T["builtin_interfaces/msg/Time"](sec=1_700_000_000 + i, nanosec=7 * i),
            frame_id=fid)
        v = rng.normal(size=8)
        pose = T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=v[0], y=v[1], z=v[2]),
            orientation=T["geometry_msgs/msg/Quaternion"](x=v[3], y=v[4], z=v[5], w=v[6]))
        vec = T["geometry_msgs/msg/Vector3"]
        twist = T["geometry_msgs/msg/Twist"](linear=vec(x=1.0, y=2.0, z=3.0),
                                             angular=vec(x=0.0, y=0.0, z=v[7]))
        out.append(T[ODOM](
            header=hdr, child_frame_id="base_link",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=rng.normal(
                size=36)),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist,
                                                             covariance=np.zeros(36))))
    ser = store.serialize_ros1 if ros1 else store.serialize_cdr
    return out, [bytes(ser(m, ODOM)) for m in out]


@pytest.mark.parametrize("ros1", [True, False], ids=["ros1", "cdr"])
def test_vectorised_equals_per_message(ros1):
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    msgs, raws = _odoms(store, ros1, ["map"] * 7)
    got = decode_vectorised(store.fielddefs, ODOM, raws, PATHS, ros1)
    assert got is not None
    np.testing.assert_array_equal(got["header.stamp.sec"], [m.header.stamp.sec for m in msgs])
    np.testing.assert_array_equal(got["header.stamp.nanosec"],
                                  [m.header.stamp.nanosec for m in msgs])
    np.testing.assert_array_equal(got["pose.pose.position.x"],
                                  [m.pose.pose.position.x for m in msgs])
    np.testing.assert_array_equal(got["pose.pose.orientation.w"],
                                  [m.pose.pose.orientation.w for m in msgs])
    np.testing.assert_array_equal(got["twist.twist.angular.z"],
                                  [m.twist.twist.angular.z for m in msgs])
    np.testing.assert_array_equal(got["pose.covariance"],
                                  np.stack([m.pose.covariance for m in msgs]))


@pytest.mark.parametrize("ros1", [True, False], ids=["ros1", "cdr"])
def test_layouts_that_may_differ_are_refused(ros1):
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    # frame ids of different lengths: the messages differ in length
    _, raws = _odoms(store, ros1, ["map", "odom", "map"])
    assert decode_vectorised(store.fielddefs, ODOM, raws, PATHS, ros1) is None
    # the same total length but the strings split differently: the prefixes differ
    T = store.types
    hdr = T["std_msgs/msg/Header"]
    tm = T["builtin_interfaces/msg/Time"](sec=1, nanosec=2)
    seq = {"seq": 0} if ros1 else {}
    a = T["sensor_msgs/msg/JointState"](header=hdr(**seq, stamp=tm, frame_id="ab"),
                                        name=["cd"], position=np.ones(1),
                                        velocity=np.zeros(0), effort=np.zeros(0))
    b = T["sensor_msgs/msg/JointState"](header=hdr(**seq, stamp=tm, frame_id="abc"),
                                        name=["d"], position=np.ones(1),
                                        velocity=np.zeros(0), effort=np.zeros(0))
    ser = store.serialize_ros1 if ros1 else store.serialize_cdr
    raws2 = [bytes(ser(m, "sensor_msgs/msg/JointState")) for m in (a, b)]
    assert len(raws2[0]) == len(raws2[1])
    assert decode_vectorised(store.fielddefs, "sensor_msgs/msg/JointState", raws2,
                             ("header.stamp.sec",), ros1) is None
    # a field inside a sequence, or a string, is not vectorised
    same = [raws2[0], raws2[0]]
    assert decode_vectorised(store.fielddefs, "sensor_msgs/msg/JointState", same,
                             ("position",), ros1) is None
    assert decode_vectorised(store.fielddefs, "sensor_msgs/msg/JointState", same,
                             ("header.frame_id",), ros1) is None
    got = decode_vectorised(store.fielddefs, "sensor_msgs/msg/JointState", same,
                            ("header.stamp.sec", "header.stamp.nanosec"), ros1)
    assert got is not None and list(got["header.stamp.nanosec"]) == [2, 2]


def test_the_bags_of_the_flight_were_vectorised(logs):
    for fmt in ("bag", "db3"):
        read = logs[fmt].read
        assert read.role("pose").decoder == "rosbags (vectorised)"
        assert read.role("rudder").decoder == "rosbags (vectorised)"
        assert read.role("waypoints").decoder == "rosbags"  # nav_msgs/Path: a sequence
