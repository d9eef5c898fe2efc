"""ArduPilot DataFlash (.bin): the simulator's ArduPlane log read back by pymavlink's DFReader
(an independent reader) and by sttlog, the rudder from SERVOn_* parameters, damaged files."""

from __future__ import annotations

import math
import warnings
from dataclasses import replace

import numpy as np
import pytest

from sttlog.errors import LogError
from sttlog.io import LogWarning, read_flightlog
from sttlog.io.config import ReadConfig
from sttlog.io.detect import DATAFLASH, detect
from sttlog.io.surface import ServoRange
from sttlog.sim import SimConfig, simulate
from sttlog.sim.dataflash_out import dataflash_bytes, servo_params, write_dataflash

THROW = 0.35
CFG = ReadConfig(full_throw=THROW)


@pytest.fixture(scope="module")
def flight():
    return simulate(SimConfig(seed=11, duration=40.0))


@pytest.fixture(scope="module")
def bin_path(flight, tmp_path_factory):
    return write_dataflash(flight, tmp_path_factory.mktemp("df") / "flight.bin")


@pytest.fixture(scope="module")
def log(bin_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a clean file reads without any warning
        return read_flightlog(bin_path, config=CFG)


def _wrap_deg(a):
    return (np.asarray(a) + 180.0) % 360.0 - 180.0


def test_a_bin_is_detected_by_its_first_fmt_header(bin_path, tmp_path):
    assert bin_path.read_bytes()[:3] == b"\xa3\x95\x80"
    det = detect(bin_path)
    assert det.fmt == DATAFLASH and det.name == "ArduPilot DataFlash (.bin)"
    short = tmp_path / "two.bin"
    short.write_bytes(b"\xa3\x95")
    with pytest.raises(LogError, match="first 2 bytes of a ArduPilot DataFlash"):
        detect(short)


def test_the_writer_output_reads_back_with_pymavlink(flight, bin_path):
    from pymavlink import DFReader

    dfr = DFReader.DFReader_binary(str(bin_path))
    me, c = flight.measured, flight.config
    xkf = []
    while (m := dfr.recv_match(type="XKF1")) is not None:
        xkf.append(m)
    k = 2  # 50 Hz simulation, XKF1 at 25 Hz
    assert len(xkf) == len(me.t[::k])
    pn = np.array([m.PN for m in xkf])
    yaw = np.array([m.Yaw for m in xkf])  # DFReader applies the 'C' centidegree scale
    np.testing.assert_allclose(pn, me.x[::k], atol=1e-3)
    assert np.max(np.abs(_wrap_deg(yaw - np.degrees(me.psi[::k])))) < 0.0051
    # DFReader's own clock (from the GPS week/ms and the leap seconds) gives Unix time
    ts = np.array([m._timestamp for m in xkf])
    np.testing.assert_allclose(ts, c.t0 + me.t[::k], atol=2e-3)
    assert dfr.formats[dfr.name_to_id["XKF1"]].get_unit("Yaw") == "degheading"
    dfr.rewind()
    rcou = []
    while (m := dfr.recv_match(type="RCOU")) is not None:
        rcou.append(m.C4)
    # SERVO4 1100..1900 us about 1500: delta_r = (C4 - 1500) / 400 * full_throw
    dr = (np.array(rcou) - 1500.0) / 400.0 * THROW
    assert np.max(np.abs(dr - np.clip(me.delta_r[::k], -THROW, THROW))) <= THROW / 800 + 1e-9
    dfr.rewind()
    cmd = []
    while (m := dfr.recv_match(type="CMD")) is not None:
        cmd.append((m.CNum, m.CId))
    assert cmd == [(i, 16) for i in range(len(flight.waypoints))]
    assert dfr.params["SERVO4_FUNCTION"] == 21
    dfr.close()


def test_the_flight_reads_back_in_the_paper_frame(flight, log):
    me = flight.measured
    t = log.table
    assert log.read.to_json()["format"] == "dataflash"
    assert log.read.to_json()["time_base"]["rate_hz"] == pytest.approx(25.0)
    k = 2
    np.testing.assert_allclose(t["t"], me.t[::k] - me.t[0], atol=1e-9)
    for col, tol in (("x", 1e-3), ("y", 1e-3), ("vx", 1e-5), ("vy", 1e-5), ("r", 1e-5)):
        np.testing.assert_allclose(t[col], getattr(me, col)[::k], atol=tol, err_msg=col)
    # ARSP at 10 Hz: every 5th row of the 25 Hz table is on one of its samples
    np.testing.assert_allclose(t["airspeed"][::5], me.airspeed[::10][: len(t[::5])], atol=1e-5)
    assert np.max(np.abs(t["psi"] - me.psi[::k])) < math.radians(0.0051)
    np.testing.assert_allclose(t["wx"], me.wx[::k], atol=0.0051)  # centi-m/s in XKF2
    np.testing.assert_allclose(t["wy"], me.wy[::k], atol=0.0051)
    dr = np.clip(me.delta_r[::k], -THROW, THROW)
    assert np.max(np.abs(t["delta_r"] - dr)) <= THROW / 800 + 1e-9  # 1 us PWM rounding
    np.testing.assert_allclose(log.waypoints, flight.waypoints, atol=0.02)  # 1e-7 deg ints


def test_info_meta_says_where_each_number_came_from(log):
    ap = log.read.to_json()["ardupilot"]
    assert ap["origin"]["how"] == "ORGN Type 0 (EKF origin)"
    assert ap["boot_utc"] == "2025-10-09T08:52:50.000Z"  # t0 1760000000 - 30 s boot
    rud = ap["rudder"]
    assert (rud["column"], rud["servo"], rud["source"]) == ("C4", 4, "parameters")
    assert rud["sources"] == {
        "RCOU C4": "SERVO4_FUNCTION = 21 (rudder), the rudder function (log parameters)",
        "min/max/trim/reversed": "SERVO4_MIN/MAX/TRIM/REVERSED (log parameters)",
        "full_throw": "[rudder] full_throw (config)"}
    roles = log.read.to_json()["roles"]
    assert {r: roles[r]["topic"] for r in roles} == {
        "pose": "XKF1[0]", "velocity": "XKF1[0]", "wind": "XKF2[0]", "rudder": "RCOU",
        "airspeed": "ARSP[0]", "waypoints": "CMD"}
    assert log.read.yaw_rate_measured


def test_reversed_servo_with_an_offset_trim_gives_the_same_deflection(flight, tmp_path, log):
    p = tmp_path / "rev.bin"
    rng = ServoRange(1000.0, 2000.0, 1400.0, True)
    p.write_bytes(dataflash_bytes(flight, rudder=rng))
    other = read_flightlog(p, config=CFG)
    assert other.read.to_json()["ardupilot"]["rudder"]["range"]["trim_us"] == 1400.0
    # 1 us is 0.35/600 rad below the trim and 0.35/400 rad above it
    assert np.max(np.abs(other.table["delta_r"] - log.table["delta_r"])) <= THROW / 800 \
        + THROW / 1200 + 1e-9


def test_servo_index_and_servo_function_pick_another_output(bin_path):
    aileron = read_flightlog(bin_path, config=replace(CFG, servo_index=0))
    assert aileron.read.to_json()["ardupilot"]["rudder"]["source"] == "config"
    assert "SERVO1_FUNCTION = 4 (aileron)" in aileron.read.to_json()["ardupilot"]["rudder"]["why"]
    assert float(np.abs(aileron.table["delta_r"]).max()) == 0.0  # C1 stays at its trim
    by_fn = read_flightlog(bin_path, config=replace(CFG, servo_function=4))
    assert by_fn.read.to_json()["ardupilot"]["rudder"]["column"] == "C1"


def test_rudder_errors_name_what_to_set(flight, tmp_path, bin_path):
    with pytest.raises(LogError, match=r"set \[rudder\] full_throw"):
        read_flightlog(bin_path)
    p = tmp_path / "nofn.bin"
    params = {k: v for k, v in servo_params(ServoRange(1100, 1900, 1500)).items()
              if k != "SERVO4_FUNCTION"}
    p.write_bytes(dataflash_bytes(flight, params=params))
    with pytest.raises(LogError, match=r"no servo output has SERVOn_FUNCTION = 21 \(rudder\)"
                       r".*set \[rudder\] servo_index"):
        read_flightlog(p, config=CFG)
    log = read_flightlog(p, config=replace(CFG, servo_index=3))
    assert log.read.to_json()["ardupilot"]["rudder"]["column"] == "C4"


def test_pos_and_att_give_the_same_pose_as_xkf1(bin_path, log):
    other = read_flightlog(bin_path, config=replace(CFG, topics={"pose": "POS"}))
    assert other.read.to_json()["roles"]["pose"]["type"] == "ardupilot/POS"
    # POS is int32 1e-7 deg: 1.1 cm north, 0.9 cm east at 35 deg S
    for c in ("x", "y"):
        np.testing.assert_allclose(other.table[c], log.table[c], atol=0.015)
    np.testing.assert_allclose(other.table["psi"], log.table["psi"], atol=math.radians(0.0051))
    assert other.read.to_json()["roles"]["velocity"]["topic"] == "XKF1[0]"


def test_a_log_cut_short_loads_the_messages_before_the_cut(bin_path, tmp_path, log):
    data = bin_path.read_bytes()
    p = tmp_path / "cut.bin"
    p.write_bytes(data[: len(data) // 2 + 7])
    with pytest.warns(LogWarning, match="cut short"):
        half = read_flightlog(p, config=CFG)
    n = len(half.table)
    assert 0.4 * len(log.table) < n < 0.6 * len(log.table)
    np.testing.assert_array_equal(half.table["x"][: n - 2], log.table["x"][: n - 2])


def test_damaged_bytes_are_skipped_and_said(bin_path, tmp_path, log):
    data = bytearray(bin_path.read_bytes())
    mid = len(data) // 2
    data[mid: mid + 200] = b"\x00" * 200
    p = tmp_path / "damaged.bin"
    p.write_bytes(bytes(data))
    with pytest.warns(LogWarning, match="damaged bytes found and skipped"):
        got = read_flightlog(p, config=CFG)
    assert abs(len(got.table) - len(log.table)) <= 1


def test_a_log_without_xkf1_and_pos_has_no_pose(flight, tmp_path):
    p = tmp_path / "nopose.bin"
    p.write_bytes(dataflash_bytes(flight, messages=("PARM", "RCOU", "IMU")))
    with pytest.raises(LogError, match="no topic for the required pose role"):
        read_flightlog(p, config=CFG)
