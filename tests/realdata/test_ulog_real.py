"""PX4 ULogs recorded by PX4 vehicles and SITL (pyulog's test logs), read by sttlog and by
pyulog directly in the test: topics, counts, time span, and the FlightLog values in the
paper's frame after a hand conversion.

PX4 is NED/FRD: x north, y east and the yaw of the body FRD -> NED quaternion (w, x, y, z)
is already the paper's psi (clockwise from north), so the hand conversion is the identity on
positions and ``psi = atan2(2 (w z + x y), 1 - 2 (y^2 + z^2))`` on the attitude.
"""

from __future__ import annotations

import functools
import json
import warnings

import numpy as np
import pytest
from typer.testing import CliRunner

from sttlog.cli import app
from sttlog.io import read_flightlog
from sttlog.io.config import ReadConfig

from .realdata import real_file

pyulog = pytest.importorskip("pyulog")

runner = CliRunner()

ULOGS = [
    "pyulog/sample.ulg",  # AUAV-X2.1, 2016
    "pyulog/sample_appended_multiple.ulg",  # Pixhawk 4 Pro, 2017
    "pyulog/sample_log_small.ulg",  # Cube Orange VTOL, 2022: airspeed, angular velocity
    "pyulog/sample_logging_tagged_and_default_params.ulg",  # SITL, 2022: timestamp_sample
    "pyulog/sample_px4_events.ulg",  # SITL, 2024: unix-like boot clock
]
#: Logs with a wind estimate topic (``wind_estimate``: its name up to PX4 v1.13).
WIND = {"pyulog/sample_appended_multiple.ulg": "wind_estimate",
        "pyulog/sample_log_small.ulg": "wind_estimate"}
POSE = "vehicle_local_position+vehicle_attitude"
#: The rudder role (actuator_outputs) needs a channel and a scale to be read at all.
CONFIG = ReadConfig(servo_index=0, rudder_scale=1e-3)


@functools.cache
def _ulog(name: str):
    return pyulog.ULog(str(real_file(name)))


def _topics(u) -> dict[str, np.ndarray]:
    """pyulog's topics as sttlog names them (``name``, ``name.N`` for instance N)."""
    return {(d.name if d.multi_id == 0 else f"{d.name}.{d.multi_id}"): d.data
            for d in u.data_list}


def _info(path) -> dict:
    res = runner.invoke(app, ["info", str(path), "--json"])
    assert res.exit_code == 0, res.output
    return json.loads(res.output)


@functools.cache
def _read(name: str):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # px4 clock notes; checked elsewhere
        return read_flightlog(real_file(name), config=CONFIG)


def _yaw_ned(q: np.ndarray) -> np.ndarray:
    """Yaw of body FRD -> NED quaternions (w, x, y, z), rad, clockwise from north."""
    w, x, y, z = q.T
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def _sample_us(d: dict[str, np.ndarray]) -> np.ndarray:
    return np.asarray(d.get("timestamp_sample", d["timestamp"]), dtype=float)


def _table_time_us(name: str) -> np.ndarray:
    """The table's t (s from the first pose sample) as px4 sample time, us."""
    lp = _topics(_ulog(name))["vehicle_local_position"]
    return _sample_us(lp).min() + _read(name).table["t"].to_numpy() * 1e6


# ----------------------------------------------------------------------- sttlog info
@pytest.mark.parametrize("name", ULOGS)
def test_info_lists_every_topic_with_pyulogs_message_count(name):
    u = _ulog(name)
    doc = _info(real_file(name))
    assert doc["format"] == "ulog"
    got = {t["topic"]: t["count"] for t in doc["topics"]}
    want = {t: len(d["timestamp"]) for t, d in _topics(u).items()}
    want[POSE] = want["vehicle_local_position"]  # the joined pose, one per local position
    assert got == want
    types = {t["topic"]: t["type"] for t in doc["topics"]}
    assert types["vehicle_local_position"] == "px4_msgs/msg/VehicleLocalPosition"
    assert types["vehicle_attitude"] == "px4_msgs/msg/VehicleAttitude"
    assert types["actuator_outputs"] == "px4_msgs/msg/ActuatorOutputs"
    assert doc["messages"] == sum(len(d["timestamp"]) for d in _topics(u).values()) + got[POSE]
    assert doc["roles"]["pose"]["topic"] == POSE


@pytest.mark.parametrize("name", ULOGS)
def test_info_time_span_is_that_of_the_logged_messages(name):
    """The span ends at pyulog's last timestamp and starts at the first message that has a
    timestamp: a field left at 0 (never set: sample.ulg's 3271 ekf2_innovations, 9 of
    sample_px4_events.ulg's rtl_time_estimate) is no message at boot time 0."""
    u = _ulog(name)
    doc = _info(real_file(name))
    stamps = np.concatenate([np.asarray(d["timestamp"], np.int64)
                             for d in _topics(u).values()])
    first = stamps[stamps > 0].min()
    end = doc["start_boot_s"] + doc["duration_s"]
    assert end == pytest.approx(u.last_timestamp / 1e6, abs=1e-6)
    # not before the first set timestamp; not after the logger's start (the file header)
    assert first / 1e6 - 1e-6 <= doc["start_boot_s"] <= u.start_timestamp / 1e6 + 1e-6
    rates = {t["topic"]: t["rate_hz"] for t in doc["topics"]}
    for topic in ("vehicle_local_position", "vehicle_attitude"):
        ts = np.asarray(_topics(u)[topic]["timestamp"], float)
        assert rates[topic] == pytest.approx((len(ts) - 1) / ((ts.max() - ts.min()) / 1e6),
                                             rel=1e-9)


@pytest.mark.parametrize("name", sorted(WIND))
def test_info_takes_the_wind_role_from_the_logged_wind_estimate(name):
    doc = _info(real_file(name))
    assert doc["roles"].get("wind", {}).get("topic") == WIND[name], doc["roles"]


# ---------------------------------------------------------------------- FlightLog values
@pytest.mark.parametrize("name", ULOGS)
def test_positions_and_velocities_are_the_local_position_north_east(name):
    lp = _topics(_ulog(name))["vehicle_local_position"]
    tab = _read(name).table
    tl, tt = _sample_us(lp), _table_time_us(name)
    t = tab["t"].to_numpy()
    assert t[0] == 0.0
    # the grid spans the pose samples: from the first to within one period of the last
    assert -1e-3 <= tl.max() - tt[-1] < (t[1] - t[0]) * 1e6 + 1.0
    ok = tab["x"].notna().to_numpy()
    assert ok.mean() > 0.95
    for col, field in (("x", "x"), ("y", "y"), ("vx", "vx"), ("vy", "vy")):
        want = np.interp(tt, tl, np.asarray(lp[field], float))
        np.testing.assert_allclose(tab[col].to_numpy()[ok], want[ok], atol=1e-6, err_msg=col)


@pytest.mark.parametrize("name", ULOGS)
def test_heading_is_the_attitude_yaw_by_hand_and_px4s_own_heading(name):
    topics = _topics(_ulog(name))
    lp, att = topics["vehicle_local_position"], topics["vehicle_attitude"]
    q = np.stack([np.asarray(att[f"q[{i}]"], float) for i in range(4)], axis=-1)
    tl, ta = _sample_us(lp), _sample_us(att)
    # the yaw at the attitude samples, at the pose samples, then on the table's grid
    yaw_lp = np.interp(tl, ta, np.unwrap(_yaw_ned(q)))
    yaw_lp[(tl < ta.min()) | (tl > ta.max())] = np.nan
    tt = _table_time_us(name)
    want = np.interp(tt, tl, yaw_lp)
    psi = _read(name).table["psi"].to_numpy()
    ok = np.isfinite(psi) & np.isfinite(want)
    assert ok.mean() > 0.95
    assert np.max(np.abs(_wrap(psi[ok] - want[ok]))) < 1e-4
    # PX4's own heading of the local position (``yaw`` before v1.11, ``heading`` after)
    px4 = np.asarray(lp["heading"] if "heading" in lp else lp["yaw"], float)
    d = np.abs(_wrap(psi[ok] - np.interp(tt, tl, np.unwrap(px4))[ok]))
    assert np.median(d) < 1e-4 and d.max() < 0.02


@pytest.mark.parametrize("name", [n for n in ULOGS if n != "pyulog/sample.ulg"
                                  and n != "pyulog/sample_appended_multiple.ulg"])
def test_yaw_rate_is_the_body_rate_rotated_into_ned_by_hand(name):
    topics = _topics(_ulog(name))
    lp, att = topics["vehicle_local_position"], topics["vehicle_attitude"]
    av = topics["vehicle_angular_velocity"]
    ta, tv, tl = _sample_us(att), _sample_us(av), _sample_us(lp)
    q = np.stack([np.interp(tv, ta, np.asarray(att[f"q[{i}]"], float)) for i in range(4)], -1)
    w, x, y, z = (q / np.linalg.norm(q, axis=1, keepdims=True)).T
    wb = [np.asarray(av[f"xyz[{i}]"], float) for i in range(3)]
    # third row of the FRD -> NED rotation matrix times the body rates: rate about down
    r = 2 * (x * z - w * y) * wb[0] + 2 * (y * z + w * x) * wb[1] + (1 - 2 * (x * x + y * y)) \
        * wb[2]
    want = np.interp(_table_time_us(name), tl, np.interp(tl, tv, r))
    got = _read(name).table["r"].to_numpy()
    ok = np.isfinite(got)
    assert ok.mean() > 0.9
    np.testing.assert_allclose(got[ok], want[ok], atol=1e-5)


@pytest.mark.parametrize("name", sorted(WIND))
def test_wind_is_the_logged_wind_estimate_north_east(name):
    est = _topics(_ulog(name))[WIND[name]]
    tab = _read(name).table
    assert "timestamp_sample" not in _topics(_ulog(name))["vehicle_local_position"]
    tw = np.asarray(est["timestamp"], float)  # one clock: no timestamp_sample in these logs
    tt = _table_time_us(name)
    inside = (tt >= tw.min()) & (tt <= tw.max())
    for col, field in (("wx", "windspeed_north"), ("wy", "windspeed_east")):
        got = tab[col].to_numpy()
        assert np.isfinite(got[inside]).all(), col
        np.testing.assert_allclose(got[inside], np.interp(tt, tw, est[field])[inside],
                                   atol=1e-6, err_msg=col)


def test_airspeed_is_the_validated_true_airspeed():
    name = "pyulog/sample_log_small.ulg"
    topics = _topics(_ulog(name))
    air = topics["airspeed_validated"]
    assert "timestamp_sample" not in topics["vehicle_local_position"]  # one clock
    ts = np.asarray(air["timestamp"], float)
    tt = _table_time_us(name)
    got = _read(name).table["airspeed"].to_numpy()
    inside = (tt >= ts.min()) & (tt <= ts.max())
    assert inside.sum() > 100
    np.testing.assert_allclose(got[inside], np.interp(tt, ts, air["true_airspeed_m_s"])[inside],
                               atol=1e-6)
