"""Big bags: the index read decodes the role topics only, and reads only where they are.

Bags: a simulated flight with camera (sensor_msgs/Image) and lidar (sensor_msgs/PointCloud2)
topics interleaved as a recorder writes them (:func:`sttlog.bench.sensor_bag.add_sensor_topics`),
in each chunk layout a writer produces. References: the same file read by mcap_ros2 (the
reference decoder, every chunk), the flight without the sensors read by the Rust reader,
and the mcap package's own parse of the summary.
"""

from __future__ import annotations

import itertools
import os
import struct

import numpy as np
import pandas as pd
import pytest
from mcap.reader import make_reader

from sttlog.bench.sensor_bag import SensorSpec, add_sensor_topics
from sttlog.errors import LogError
from sttlog.io import read_flightlog, summarize
from sttlog.io.mcap import fixed, indexed
from sttlog.io.mcap.integrity import check_mcap
from sttlog.io.mcap.summary_records import read_summary
from sttlog.io.progress import reporting
from sttlog.sim import SimConfig, simulate, write_mcap

ROLE_TOPICS = {"/odom", "/rudder", "/airspeed", "/wind", "/waypoints"}
#: Frames and clouds larger than indexed.RUN_GAP, so that reading around them does not pay.
SMALL = SensorSpec(camera_hz=5.0, width=128, height=96, lidar_hz=5.0, lidar_points=2500)
LAYOUTS = {  # name -> add_sensor_topics keywords
    "rosbag2": {},  # uncompressed chunks without CRC, interleaved (ros2 bag record -s mcap)
    "zstd_crc": {"compression": "zstd", "crc": True},
    "lz4": {"compression": "lz4"},
    "none_crc": {"crc": True},
    "separate": {"separate_chunks": True},
}


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    d = tmp_path_factory.mktemp("bigbag")
    return d, write_mcap(simulate(SimConfig(seed=12, duration=20.0)), d / "flight.mcap",
                         truth_json=False)


@pytest.fixture(scope="module")
def bags(flight):
    d, src = flight
    return {name: add_sensor_topics(src, d / f"{name}.mcap", SMALL, chunk_size=16 << 10, **kw)
            for name, kw in LAYOUTS.items()}


@pytest.fixture(scope="module")
def reference(flight):
    return read_flightlog(flight[1])


@pytest.mark.parametrize("layout", list(LAYOUTS))
def test_the_index_read_gives_the_flightlog_of_the_reference_decoder(bags, reference, layout):
    got = read_flightlog(bags[layout], engine="index")
    ref = read_flightlog(bags[layout], engine="mcap_ros2")
    pd.testing.assert_frame_equal(got.table, ref.table, check_exact=False, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(got.waypoints, ref.waypoints)
    # and the same table as the flight alone: the sensor topics change nothing
    pd.testing.assert_frame_equal(got.table, reference.table, check_exact=False, rtol=0,
                                  atol=1e-12)
    assert got.read.role("pose").decoder == "mcap index + rosbags CDR (vectorised)"
    assert got.read.role("waypoints").decoder == "mcap index + rosbags CDR"  # a sequence
    assert got.read.messages_decoded == ref.read.messages_decoded


def _chunks_with(path, topics) -> tuple[int, int]:
    """(chunks holding any of ``topics``, all chunks), from the mcap package's summary."""
    with open(path, "rb") as fh:
        s = make_reader(fh).get_summary()
    ids = {c for c, ch in s.channels.items() if ch.topic in topics}
    return sum(bool(ids & set(ci.message_index_offsets)) for ci in s.chunk_indexes), \
        len(s.chunk_indexes)


def test_chunks_without_a_role_topic_are_not_read(bags):
    s = summarize(bags["separate"])
    raw, info = indexed.read_raw(bags["separate"], s.extra["mcap_index"][0],
                                 dict.fromkeys(ROLE_TOPICS))
    assert (info.chunks_read, info.chunks_total) == _chunks_with(bags["separate"], ROLE_TOPICS)
    counts = {c.topic: c.count for c in s.channels}
    assert info.chunks_total - info.chunks_read == (counts["/camera/image_raw"]
                                                    + counts["/lidar/points"])
    sensor_bytes = os.path.getsize(bags["separate"]) - os.path.getsize(
        bags["rosbag2"].with_name("flight.mcap"))
    assert info.bytes_read < 0.2 * sensor_bytes
    assert {t: len(r) for t, r in raw.items()} == {
        c.topic: c.count for c in s.channels if c.topic in ROLE_TOPICS}


def test_in_uncompressed_chunks_only_the_role_records_are_read(bags):
    s = summarize(bags["rosbag2"])
    assert _chunks_with(bags["rosbag2"], ROLE_TOPICS)[0] == len(s.extra["mcap_index"][0]
                                                               .chunk_indexes)  # interleaved
    _, info = indexed.read_raw(bags["rosbag2"], s.extra["mcap_index"][0],
                               dict.fromkeys(ROLE_TOPICS))
    sizes = {c.topic: c.count for c in s.channels}
    sensors = (sizes["/camera/image_raw"] * SMALL.width * SMALL.height * 3
               + sizes["/lidar/points"] * SMALL.lidar_points * 16)
    flight = os.path.getsize(bags["rosbag2"]) - sensors
    assert info.bytes_read < flight + 0.1 * sensors
    # compressed or CRC'd chunks are read whole to decompress and check them
    s2 = summarize(bags["zstd_crc"])
    _, whole = indexed.read_raw(bags["zstd_crc"], s2.extra["mcap_index"][0],
                                dict.fromkeys(ROLE_TOPICS))
    assert whole.bytes_read > 0.9 * sum(ci.compressed_size for ci in
                                        s2.extra["mcap_index"][0].chunk_indexes)


def _chunk_of(path, topic, which=3):
    """(file offset of the chunk's records, uncompressed size, one message record offset of
    ``topic`` in it): the ``which``-th chunk holding ``topic``."""
    with open(path, "rb") as fh:
        s = make_reader(fh).get_summary()
        cid = next(c for c, ch in s.channels.items() if ch.topic == topic)
        ci = [ci for ci in s.chunk_indexes if cid in ci.message_index_offsets][which]
        fh.seek(ci.message_index_offsets[cid] + 9 + 2 + 4)
        _t, off = struct.unpack("<QQ", fh.read(16))
    base = ci.chunk_start_offset + 9 + 8 + 8 + 8 + 4 + 4 + len(ci.compression) + 8
    return base, ci, off


def _garbled(src, dst, at: int, n: int = 8):
    data = bytearray(src.read_bytes())
    for i in range(at, at + n):
        data[i] ^= 0xA5
    dst.write_bytes(bytes(data))
    return dst


def test_damage_in_a_role_record_is_refused_with_the_chunk_offset(bags, tmp_path):
    base, ci, off = _chunk_of(bags["rosbag2"], "/odom")
    bad = _garbled(bags["rosbag2"], tmp_path / "bad_odom.mcap", base + off + 9, 2)  # channel
    with pytest.raises(LogError, match=rf"is damaged: the chunk at byte {ci.chunk_start_offset}"
                                       r" has a garbled message record"):
        read_flightlog(bad, engine="index")
    base, ci, off = _chunk_of(bags["zstd_crc"], "/odom")
    bad = _garbled(bags["zstd_crc"], tmp_path / "bad_zstd.mcap", base + 100, 50)
    with pytest.raises(LogError, match=rf"the chunk at byte {ci.chunk_start_offset} (does not "
                                       r"decompress|fails its CRC)"):
        read_flightlog(bad, engine="index")


def test_damage_outside_what_is_read_does_not_stop_the_read(bags, reference, tmp_path):
    # a chunk that holds only a camera frame, its first record's framing garbled: the scan
    # of every chunk refuses the file; the index read does not read that chunk
    with open(bags["separate"], "rb") as fh:
        s = make_reader(fh).get_summary()
    cam = next(c for c, ch in s.channels.items() if ch.topic == "/camera/image_raw")
    ci = [ci for ci in s.chunk_indexes if set(ci.message_index_offsets) == {cam}][2]
    base = ci.chunk_start_offset + 9 + 8 + 8 + 8 + 4 + 4 + len(ci.compression) + 8
    bad = _garbled(bags["separate"], tmp_path / "bad_camera_chunk.mcap", base, 9)
    with pytest.raises(LogError, match=f"first at byte {ci.chunk_start_offset}"):
        check_mcap(bad)
    got = read_flightlog(bad, engine="index")
    pd.testing.assert_frame_equal(got.table, reference.table, check_exact=False, rtol=0,
                                  atol=1e-12)
    # an image payload inside a chunk that also holds role topics (no CRC): not read
    base, _ci, off = _chunk_of(bags["rosbag2"], "/camera/image_raw")
    bad = _garbled(bags["rosbag2"], tmp_path / "bad_image.mcap", base + off + 200, 64)
    got = read_flightlog(bad, engine="index")
    pd.testing.assert_frame_equal(got.table, reference.table, check_exact=False, rtol=0,
                                  atol=1e-12)


def test_the_rerun_engine_takes_the_index_read_where_the_role_topics_are_a_small_part(
        flight, reference):
    d, src = flight
    big = add_sensor_topics(src, d / "camera.mcap", SensorSpec(  # 7 kB per flight message
        camera_hz=10.0, width=240, height=160, lidar_hz=0.0))
    small = summarize(src).extra["mcap_index"][0]
    assert not indexed.worthwhile(small, ROLE_TOPICS)
    assert indexed.worthwhile(summarize(big).extra["mcap_index"][0], ROLE_TOPICS)
    log = read_flightlog(big, engine="rerun")
    assert log.read.decoder == "rerun"  # the engine asked for; each role says what decoded
    assert log.read.role("pose").decoder.startswith("mcap index")
    assert any("read by its chunk and message indexes" in n for n in log.read.decoding)
    pd.testing.assert_frame_equal(log.table, reference.table, check_exact=False, rtol=0,
                                  atol=1e-12)
    assert read_flightlog(src, engine="rerun").read.role("pose").decoder.startswith("rerun")


def test_the_default_engine_reads_by_the_indexes_and_equals_the_rust_reader(flight):
    _d, src = flight
    auto = read_flightlog(src)
    rust = read_flightlog(src, engine="rerun")
    assert auto.read.decoder == "auto"
    assert auto.read.role("pose").decoder == "mcap index + rosbags CDR (vectorised)"
    assert auto.read.role("rudder").decoder == "mcap index + rosbags CDR (vectorised)"
    assert rust.read.role("pose").decoder.startswith("rerun")
    pd.testing.assert_frame_equal(auto.table, rust.table, check_exact=True)


def test_a_topic_of_changing_layout_goes_to_the_rust_reader(flight, monkeypatch):
    # a topic that cannot be vectorised and has more than PER_MESSAGE_MAX messages is left
    # to the Rust reader (rosbags' message-by-message decoding is far slower)
    from sttlog.io.mcap import source

    _d, src = flight
    monkeypatch.setattr(indexed, "_decode_blocks", lambda *a, **k: None)
    monkeypatch.setattr(fixed, "row_layout", lambda *a, **k: None)
    monkeypatch.setattr(source, "PER_MESSAGE_MAX", 10)
    log = read_flightlog(src)
    assert log.read.role("pose").decoder.startswith("rerun")
    monkeypatch.setattr(source, "PER_MESSAGE_MAX", 10**9)  # else rosbags, message by message
    assert read_flightlog(src).read.role("pose").decoder == "mcap index + rosbags CDR"
    pd.testing.assert_frame_equal(log.table, read_flightlog(src, engine="rerun").table,
                                  check_exact=True)


@pytest.mark.parametrize("layout", list(LAYOUTS))
def test_the_fast_summary_parse_equals_the_mcap_packages(bags, flight, layout):
    for path in (bags[layout], flight[1]):
        with open(path, "rb") as fh:
            fast = read_summary(fh, os.path.getsize(path))
            fh.seek(0)
            ref = make_reader(fh).get_summary()
        assert fast.chunk_indexes == ref.chunk_indexes
        assert fast.channels == ref.channels and fast.schemas == ref.schemas
        assert fast.statistics == ref.statistics


def test_the_read_reports_its_progress(bags):
    seen = []
    with reporting(lambda stage, done, total: seen.append((stage, done, total))):
        read_flightlog(bags["zstd_crc"], engine="index")
    stages = {s for s, _, _ in seen}
    assert stages == {"reading zstd_crc.mcap"}
    assert seen[-1][1] == seen[-1][2] > 1  # ends at done == total (chunks)
    assert all(a[1] <= b[1] for a, b in itertools.pairwise(seen))
    read_flightlog(bags["zstd_crc"], engine="index")  # no reporter: nothing to call


def _frame_id_changes(src, dst, topic="/wind", frame=b"odom"):
    """A copy of ``src`` (zstd chunks of 64 kB) whose ``topic`` (Vector3Stamped) messages of
    the second half name the 5-byte ``frame``: another payload length and field offsets."""
    from mcap.writer import CompressionType, Writer

    with open(src, "rb") as fh, open(dst, "wb") as out:
        reader = make_reader(fh)
        msgs = list(reader.iter_messages())
        w = Writer(out, chunk_size=64 << 10, compression=CompressionType.ZSTD)
        w.start()
        sch_ids, ch_ids = {}, {}
        n_topic = sum(ch.topic == topic for _s, ch, _m in msgs)
        k = 0
        for sch, ch, m in msgs:
            if sch.id not in sch_ids:
                sch_ids[sch.id] = w.register_schema(sch.name, sch.encoding, sch.data)
            if ch.id not in ch_ids:
                ch_ids[ch.id] = w.register_channel(ch.topic, ch.message_encoding,
                                                   sch_ids[sch.id], ch.metadata)
            data = m.data
            if ch.topic == topic:
                k += 1
                if k > n_topic // 2:
                    name = frame + b"\0"
                    head = data[:12] + struct.pack("<I", len(name)) + name
                    head += b"\0" * ((-(len(head) - 4)) % 8)
                    data = head + data[-24:]
            w.add_message(ch_ids[ch.id], m.log_time, data, m.publish_time, m.sequence)
        w.finish()
    return dst


def test_a_layout_that_changes_midway_is_read_again_the_general_way(flight, tmp_path):
    # the chunk-by-chunk gather of a fixed layout meets a longer frame id: that topic is
    # read again (as raw payloads), the others keep their gathered columns
    src = _frame_id_changes(flight[1], tmp_path / "frames.mcap")
    got = read_flightlog(src)
    ref = read_flightlog(src, engine="mcap_ros2")
    assert got.read.role("pose").decoder == "mcap index + rosbags CDR (vectorised)"
    assert got.read.role("wind").decoder == "mcap index + rosbags CDR"
    pd.testing.assert_frame_equal(got.table, ref.table, check_exact=False, rtol=0, atol=1e-12)
    assert got.read.role("wind").messages == ref.read.role("wind").messages > 10
