"""Opening logs: rosbag2 folders, split files, truncated and unindexed files, bad paths."""

from __future__ import annotations

import hashlib

import numpy as np
import pandas as pd
import pytest
from mcap.reader import make_reader
from mcap_bags import T0, odometry, rudder, times, wind_vec, write_bag

from sttlog.errors import LogError
from sttlog.io import LogWarning, read_flightlog, summarize

TS = times(600, rate=50.0)  # 12 s at 50 Hz


def topics(ts):
    return {"/odom": ("nav_msgs/msg/Odometry", odometry(ts)),
            "/rudder": ("std_msgs/msg/Float64", rudder(ts)),
            "/wind": ("geometry_msgs/msg/Vector3Stamped", wind_vec(ts[::5]))}


@pytest.fixture(scope="module")
def whole(tmp_path_factory):
    p = write_bag(tmp_path_factory.mktemp("whole") / "whole.mcap", topics(TS),
                  chunk_size=16_000)
    return p, read_flightlog(p)


def test_rosbag2_folder_reads_split_files_in_metadata_order(tmp_path, whole):
    d = tmp_path / "bag"
    d.mkdir()
    # names sort the wrong way round: only metadata.yaml gives the order
    write_bag(d / "b_0.mcap", topics(TS[:300]))
    write_bag(d / "a_1.mcap", topics(TS[300:]))
    (d / "metadata.yaml").write_text(
        "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: mcap\n"
        "  relative_file_paths:\n    - b_0.mcap\n    - a_1.mcap\n"
        "  files:\n    - path: b_0.mcap\n    - path: a_1.mcap\n")
    s = summarize(d)
    assert [f.name for f in s.files] == ["b_0.mcap", "a_1.mcap"]
    assert {c.topic: c.count for c in s.channels}["/odom"] == 600
    log = read_flightlog(d)
    pd.testing.assert_frame_equal(log.table, whole[1].table)


def test_folder_without_metadata_uses_sorted_mcap_files(tmp_path, whole):
    d = tmp_path / "bag"
    d.mkdir()
    write_bag(d / "part_0.mcap", topics(TS[:300]))
    write_bag(d / "part_1.mcap", topics(TS[300:]))
    pd.testing.assert_frame_equal(read_flightlog(d).table, whole[1].table)


def test_rosbag2_sqlite_storage_is_refused(tmp_path):
    d = tmp_path / "bag"
    d.mkdir()
    (d / "metadata.yaml").write_text(
        "rosbag2_bagfile_information:\n  storage_identifier: sqlite3\n"
        "  relative_file_paths: [x_0.db3]\n")
    with pytest.raises(LogError, match="storage 'sqlite3' is not supported"):
        read_flightlog(d)


@pytest.mark.parametrize("engine", ["rerun", "mcap_ros2"])
def test_truncated_file_loads_complete_messages_with_a_warning(tmp_path, whole, engine):
    src, full = whole
    data = src.read_bytes()
    with open(src, "rb") as fh:
        summ = make_reader(fh).get_summary()
    cut = int(len(data) * 0.55)
    # expected: every message of the chunks that end before the cut
    odom = next(c.id for c in summ.channels.values() if c.topic == "/odom")
    done = [ci for ci in summ.chunk_indexes if ci.chunk_start_offset + ci.chunk_length <= cut]
    last_t = max(ci.message_end_time for ci in done)
    with open(src, "rb") as fh:
        expected = sum(1 for _, ch, m in make_reader(fh).iter_messages(topics=["/odom"])
                       if ch.id == odom and m.log_time <= last_t)
    p = tmp_path / "cut.mcap"
    p.write_bytes(data[:cut])
    before = hashlib.sha256(p.read_bytes()).hexdigest()
    with pytest.warns(LogWarning, match="cut short") as rec:
        log = read_flightlog(p, engine=engine)
    assert len(rec) == 1
    assert hashlib.sha256(p.read_bytes()).hexdigest() == before  # input untouched
    assert log.read.role("pose").messages == expected > 100
    n = len(log.table)
    assert n == expected
    head = full.table.iloc[:n]
    for c in ("x", "y", "psi", "vx", "vy", "r"):
        np.testing.assert_allclose(log.table[c], head[c], atol=1e-12, err_msg=c)
    # the other topics may end a few pose samples earlier (wind is at 10 Hz): NaN there,
    # never extrapolated, and equal to the whole log before
    for c in ("delta_r", "wx"):
        v = log.table[c].to_numpy()
        assert np.isnan(v[-5:]).sum() <= 4 and np.isfinite(v[:-5]).all()
        np.testing.assert_allclose(v[:-5], head[c].to_numpy()[:-5], atol=1e-12, err_msg=c)
    assert summarize(p).truncated == (p,)


@pytest.mark.parametrize("chunked", [True, False])
def test_file_without_summary_or_index_loads_everything(tmp_path, whole, chunked):
    p = write_bag(tmp_path / "raw.mcap", topics(TS), summary=False, chunked=chunked)
    s = summarize(p)
    assert "written without a summary" in s.notes[0]
    assert {c.topic: c.count for c in s.channels} == {"/odom": 600, "/rudder": 600, "/wind": 120}
    log = read_flightlog(p)
    pd.testing.assert_frame_equal(log.table, whole[1].table)


def test_not_an_mcap_file(tmp_path):
    p = tmp_path / "flight.bag"
    p.write_bytes(b"#ROSBAG V2.0\n" + bytes(100))
    with pytest.raises(LogError, match=r"not an MCAP file .*ROS 1 bag"):
        read_flightlog(p)
    with pytest.raises(LogError, match="no such file"):
        read_flightlog(tmp_path / "missing.mcap")
    (tmp_path / "empty").mkdir()
    with pytest.raises(LogError, match=r"holds no \.mcap file"):
        read_flightlog(tmp_path / "empty")


def test_summary_counts_rates_and_span(whole):
    s = summarize(whole[0])
    by = {c.topic: c for c in s.channels}
    assert by["/odom"].count == 600 and by["/wind"].count == 120
    assert by["/odom"].schema == "nav_msgs/msg/Odometry"
    assert by["/odom"].rate_hz == pytest.approx(50.0, rel=1e-3)
    assert s.duration == pytest.approx(11.98)
    assert s.start_ns == T0 and s.truncated == ()
    assert np.isclose(whole[1].duration, 11.98)


def test_topic_names_without_slash_or_with_spaces_use_the_fast_reader(tmp_path):
    p = write_bag(tmp_path / "names.mcap", {
        "odom": ("nav_msgs/msg/Odometry", odometry(TS[:50])),
        "/a b/rudder-x.1": ("std_msgs/msg/Float64", rudder(TS[:50]))})
    log = read_flightlog(p, rudder_topic="/a b/rudder-x.1", engine="rerun")
    assert log.read.decoding == ()
    assert log.read.role("rudder").decoder.startswith("rerun")
    assert log.read.role("pose").decoder.startswith("rerun")
    np.testing.assert_allclose(log.table["delta_r"], 0.1 * np.sin(log.table["t"]), atol=1e-12)
    auto = read_flightlog(p, rudder_topic="/a b/rudder-x.1")  # the default: by the indexes
    assert auto.read.role("rudder").decoder.startswith("mcap index")
    np.testing.assert_array_equal(auto.table["delta_r"], log.table["delta_r"])


def test_parallel_time_slices_give_the_same_table(whole, monkeypatch):
    from sttlog.io.mcap import rerun_engine as rerun_mcap

    monkeypatch.setattr(rerun_mcap, "PARALLEL_MIN_BYTES", 0)
    monkeypatch.setattr(rerun_mcap, "available_workers", lambda: 3)
    assert len(rerun_mcap._time_slices(whole[0])) == 3
    log = read_flightlog(whole[0])
    pd.testing.assert_frame_equal(log.table, whole[1].table)
    assert log.read.role("pose").messages == 600


@pytest.mark.parametrize("compression", ["none", "lz4", "zstd"])
def test_complete_messages_of_the_chunk_cut_in_the_middle_are_salvaged(tmp_path, compression):
    ts = times(3000, rate=50.0)
    src = write_bag(tmp_path / f"s_{compression}.mcap", topics(ts), compression=compression,
                    chunk_size=400_000)
    full = read_flightlog(src)
    with open(src, "rb") as fh:
        summ = make_reader(fh).get_summary()
    chunks = sorted(summ.chunk_indexes, key=lambda c: c.chunk_start_offset)
    assert len(chunks) >= 3
    cut_chunk = chunks[-2]
    cut = cut_chunk.chunk_start_offset + cut_chunk.chunk_length // 2
    p = tmp_path / "cut.mcap"
    p.write_bytes(src.read_bytes()[:cut])
    with open(src, "rb") as fh:
        reader = make_reader(fh)
        in_complete = sum(1 for _, ch, m in reader.iter_messages(topics=["/odom"])
                          if m.log_time <= chunks[-3].message_end_time)
        in_cut = sum(1 for _, ch, m in reader.iter_messages(topics=["/odom"])
                     if cut_chunk.message_start_time <= m.log_time
                     <= cut_chunk.message_end_time)
    with pytest.warns(LogWarning, match="cut short"):
        log = read_flightlog(p)
    got = log.read.role("pose").messages
    if compression == "none":  # every record before the cut byte: about half the chunk
        assert 0.35 * in_cut < got - in_complete < 0.65 * in_cut
        assert any("salvaged" in n for n in log.read.decoding)
    else:  # the finished compression blocks: never fewer than the complete chunks hold
        assert in_complete <= got < in_complete + in_cut
    n = len(log.table)
    for c in ("x", "y", "psi", "vx", "r"):
        np.testing.assert_allclose(log.table[c], full.table[c].iloc[:n], atol=1e-12, err_msg=c)
