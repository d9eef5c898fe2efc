"""The FlightLog build: uniform time base, unwrapped angles, gaps kept NaN, derived signals,
and the fallback to mcap_ros2 where the Rust reader comes back short."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from mcap_bags import T0, enu_quat, header, odometry, rudder, times, write_bag

from sttlog.io import ReadConfig, read_flightlog
from sttlog.io.build import resample
from sttlog.io.mcap import rerun_engine as rerun_mcap

TS = times(100)  # 10 Hz, 9.9 s


def test_resample_interpolates_and_keeps_gaps_nan():
    t = np.array([0.0, 1.0, 2.0, 5.0, 6.0])
    v = np.array([0.0, 10.0, 20.0, 50.0, 60.0])
    grid = np.arange(0.0, 7.0, 0.5)
    out = resample(t, {"v": v}, grid, max_gap=1.5)["v"]
    expect = np.array([0, 5, 10, 15, 20, np.nan, np.nan, np.nan, np.nan, np.nan, 50, 55, 60,
                       np.nan])
    np.testing.assert_array_equal(np.isnan(out), np.isnan(expect))
    np.testing.assert_allclose(out[~np.isnan(out)], expect[~np.isnan(expect)])


def test_resample_sorts_and_drops_duplicate_times():
    out = resample(np.array([2.0, 0.0, 1.0, 1.0]), {"v": np.array([2.0, 0.0, 1.0, 9.0])},
                   np.array([0.5, 1.5]), 5.0)["v"]
    np.testing.assert_allclose(out, [0.5, 1.5])


def test_rudder_gap_stays_nan_and_a_dropped_sample_is_bridged(tmp_path):
    keep = [ns for i, ns in enumerate(TS) if not (30 <= i < 60) and i != 80]  # 3 s gap, 1 drop
    p = write_bag(tmp_path / "g.mcap", {"/odom": ("nav_msgs/msg/Odometry", odometry(TS)),
                                        "/rudder": ("std_msgs/msg/Float64", rudder(keep))})
    log = read_flightlog(p)
    d = log.table["delta_r"].to_numpy()
    assert np.isnan(d[30:60]).all() and np.isfinite(d[:30]).all() and np.isfinite(d[60:]).all()
    assert d[80] == pytest.approx(0.5 * (0.1 * math.sin(7.9) + 0.1 * math.sin(8.1)))
    assert log.read.nan_rows["delta_r"] == 30


def test_heading_through_south_is_unwrapped_before_interpolation(tmp_path):
    # psi goes 170 deg -> 190 deg (ENU yaw wraps from -80 deg to +100 deg... through +-180)
    ts = times(21)
    psi = np.radians(np.linspace(170.0, 190.0, 21))
    msgs = [(ns, {"header": header(ns), "pose": {"position": {"x": 0.0, "y": 0.0, "z": 0.0},
                                                 "orientation": enu_quat(float(a))}})
            for ns, a in zip(ts, psi, strict=True)]
    p = write_bag(tmp_path / "u.mcap", {"/pose": ("geometry_msgs/msg/PoseStamped", msgs),
                                        "/rudder": ("std_msgs/msg/Float64", rudder(ts))})
    log = read_flightlog(p, config=ReadConfig(rate_hz=20.0))
    got = np.degrees(log.table["psi"].to_numpy())
    got -= 360.0 * np.round((got[0] - 170.0) / 360.0)
    np.testing.assert_allclose(got, np.linspace(170.0, 190.0, 41), atol=1e-9)
    np.testing.assert_allclose(log.table["r"], math.radians(10.0), atol=1e-9)  # derived


def test_clock_log_ignores_header_stamps(tmp_path):
    msgs = [(ns + 50_000_000, m) for ns, m in odometry(TS)]  # logged 50 ms after the stamp
    p = write_bag(tmp_path / "c.mcap", {"/odom": ("nav_msgs/msg/Odometry", msgs),
                                        "/rudder": ("std_msgs/msg/Float64", rudder(TS))})
    by_header = read_flightlog(p)
    by_log = read_flightlog(p, config=ReadConfig(clock="log"))
    assert by_header.read.time_base.t0_unix_ns == T0
    assert by_log.read.time_base.t0_unix_ns == T0 + 50_000_000
    assert by_header.read.role("pose").clock == "header"
    assert by_log.read.role("pose").clock == "log"
    # on header stamps the rudder (log time = its sample time) lines up with the pose
    t = by_header.table["t"].to_numpy()
    np.testing.assert_allclose(by_header.table["delta_r"], 0.1 * np.sin(t), atol=1e-12)


def test_zero_header_stamps_fall_back_to_log_time(tmp_path):
    msgs = []
    for ns, m in odometry(TS):
        m["header"]["stamp"] = {"sec": 0, "nanosec": 0}
        msgs.append((ns, m))
    p = write_bag(tmp_path / "z.mcap", {"/odom": ("nav_msgs/msg/Odometry", msgs),
                                        "/rudder": ("std_msgs/msg/Float64", rudder(TS))})
    log = read_flightlog(p)
    assert "header stamps are all zero: log time used" in log.read.role("pose").notes
    assert log.read.time_base.t0_unix_ns == T0


@pytest.fixture
def bag(tmp_path):
    return write_bag(tmp_path / "f.mcap", {"/odom": ("nav_msgs/msg/Odometry", odometry(TS)),
                                           "/rudder": ("std_msgs/msg/Float64", rudder(TS))})


def test_topic_the_rust_reader_returns_short_is_decoded_with_mcap_ros2(bag, monkeypatch):
    ref = read_flightlog(bag, engine="rerun")
    real = rerun_mcap.decode

    def drops_rudder(path, requests, schemas):
        out = real(path, requests, schemas)
        out.pop("/rudder")
        return out

    monkeypatch.setattr(rerun_mcap, "decode", drops_rudder)
    log = read_flightlog(bag, engine="rerun")
    pd.testing.assert_frame_equal(log.table, ref.table)
    assert log.read.role("rudder").decoder == "mcap_ros2"
    assert log.read.role("pose").decoder.startswith("rerun")
    assert any("/rudder: the Rust reader returned 0 of 100 messages; decoded with mcap_ros2"
               in n for n in log.read.decoding)


def test_file_the_rust_reader_cannot_open_is_decoded_with_mcap_ros2(bag, monkeypatch):
    ref = read_flightlog(bag, engine="rerun")

    def fails(path, requests, schemas):
        raise rerun_mcap.EngineError("unsupported")

    monkeypatch.setattr(rerun_mcap, "decode", fails)
    log = read_flightlog(bag, engine="rerun")
    pd.testing.assert_frame_equal(log.table, ref.table)
    assert any("the Rust reader failed (unsupported); decoded with mcap_ros2" in n
               for n in log.read.decoding)
