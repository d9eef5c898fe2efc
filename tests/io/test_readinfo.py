"""FlightLog.read: the typed record of how a log was read (derived columns, warnings, JSON)."""

from __future__ import annotations

import json
import pickle
import warnings

import numpy as np
import pytest
from mcap_bags import T0, odometry, pose_stamped, rudder, times, truth, wind_vec, write_bag

from sttlog.flightlog import FlightLog
from sttlog.io import LogWarning, ReadConfig, read_flightlog
from sttlog.io.readinfo import IN_MEMORY, SIMULATED, Derived, ReadInfo, WarningKind
from sttlog.sim import SimConfig, simulate

TS = times(40)  # 10 Hz, 3.9 s

#: The keys FlightLog.meta had (read_flightlog), kept by ReadInfo.to_json().
META_KEYS = {"source", "files", "format", "format_name", "engine", "roles", "time_base",
             "frames", "derived", "nan_rows", "decoding", "summary_notes", "warnings",
             "messages_decoded"}


def _read(path, **kw):
    """read_flightlog, and the LogWarning texts it raised."""
    with warnings.catch_warnings(record=True) as got:
        warnings.simplefilter("always")
        log = read_flightlog(path, **kw)
    return log, [str(w.message) for w in got if issubclass(w.category, LogWarning)]


def test_pose_only_log_says_velocity_yaw_rate_were_derived_and_wind_airspeed_are_missing(tmp_path):
    p = write_bag(tmp_path / "p.mcap", {
        "/pose": ("geometry_msgs/msg/PoseStamped", pose_stamped(TS)),
        "/rudder": ("std_msgs/msg/Float64", rudder(TS))})
    log, emitted = _read(p)
    r = log.read
    assert r.derived == (Derived.VELOCITY_DIFFERENTIATED, Derived.YAW_RATE_DERIVED,
                         Derived.NO_WIND, Derived.NO_AIRSPEED)
    assert not r.yaw_rate_measured
    # the flags say what the table holds: velocity from the pose (3, 2 m/s of the recipe),
    # psi constant so its derivative 0, no wind and so no airspeed anywhere
    ref = truth(log.table["t"].to_numpy())
    np.testing.assert_allclose(log.table["vx"], ref["vx"], atol=1e-6)
    np.testing.assert_allclose(log.table["vy"], ref["vy"], atol=1e-6)
    np.testing.assert_allclose(log.table["r"], 0.0, atol=1e-9)
    n = len(log.table)
    assert n == 40
    assert {c: r.nan_rows[c] for c in ("wx", "wy", "airspeed")} == {
        "wx": n, "wy": n, "airspeed": n}
    assert r.warnings == () and emitted == []
    assert [x.role for x in r.roles] == ["pose", "rudder"]
    assert r.role("velocity") is None and r.role("pose").type == "geometry_msgs/msg/PoseStamped"
    assert r.path == p and r.format == "mcap" and r.time_base.t0_unix_ns == T0


def test_odometry_without_rudder_measures_the_yaw_rate_and_flags_the_rest(tmp_path):
    p = write_bag(tmp_path / "o.mcap", {
        "/odom": ("nav_msgs/msg/Odometry", odometry(TS, yaw_rate=0.2))})
    log = read_flightlog(p, config=ReadConfig(required=("pose",)))
    assert log.read.derived == (Derived.NO_WIND, Derived.NO_RUDDER, Derived.NO_AIRSPEED)
    assert log.read.yaw_rate_measured
    np.testing.assert_allclose(log.table["r"], 0.2, atol=1e-9)  # the gyro, not d psi/dt = 0
    assert np.isnan(log.table["delta_r"]).all()


def test_full_log_derives_only_the_airspeed(tmp_path):
    # (an all-zero twist.angular counts as not logged: a yaw rate is given here)
    p = write_bag(tmp_path / "f.mcap", {
        "/odom": ("nav_msgs/msg/Odometry", odometry(TS, yaw_rate=0.2)),
        "/wind": ("geometry_msgs/msg/Vector3Stamped", wind_vec(TS)),
        "/rudder": ("std_msgs/msg/Float64", rudder(TS))})
    log = read_flightlog(p)
    assert log.read.derived == (Derived.AIRSPEED_DERIVED,)  # no airspeed topic
    np.testing.assert_allclose(log.table["airspeed"], np.hypot(3.0 - 1.5, 2.0 + 0.5),
                               atol=1e-6)


def test_an_empty_optional_role_is_an_empty_role_warning(tmp_path):
    p = write_bag(tmp_path / "e.mcap", {
        "/odom": ("nav_msgs/msg/Odometry", odometry(TS)),
        "/wind": ("geometry_msgs/msg/Vector3Stamped", []),
        "/rudder": ("std_msgs/msg/Float64", rudder(TS))})
    log, emitted = _read(p, wind_topic="/wind")
    assert [(w.kind, w.message) for w in log.read.warnings] == [
        (WarningKind.EMPTY_ROLE, "wind topic /wind has no messages: ignored")]
    assert emitted == ["wind topic /wind has no messages: ignored"]
    assert Derived.NO_WIND in log.read.derived


def test_to_json_keeps_the_meta_keys_and_is_json(tmp_path):
    p = write_bag(tmp_path / "j.mcap", {
        "/odom": ("nav_msgs/msg/Odometry", odometry(TS, yaw_rate=0.2)),
        "/rudder": ("std_msgs/msg/Float64", rudder(TS))})
    log = read_flightlog(p)
    doc = json.loads(json.dumps(log.read.to_json(), allow_nan=False))
    assert set(doc) == META_KEYS | {"warning_kinds"}
    assert doc["derived"] == ["wx, wy: NaN (no wind topic)",
                              "airspeed: NaN (no airspeed topic, and no wind to derive it)"]
    assert doc["roles"]["pose"] == {
        "topic": "/odom", "type": "nav_msgs/msg/Odometry", "how": "detected",
        "messages": 40, "rate_hz": pytest.approx(10.0), "clock": "header",
        "engine": log.read.role("pose").decoder, "notes": list(log.read.role("pose").notes)}
    assert doc["time_base"]["t0_unix_ns"] == T0 and doc["time_base"]["rate_hz"] == 10.0
    assert doc["time_base"]["clock"] == "pose topic /odom: header"
    assert doc["files"] == [str(p)] and doc["messages_decoded"] == 80
    # frozen, and it crosses a process boundary (Dask workers) intact
    with pytest.raises(AttributeError):
        log.read.source = "x"  # type: ignore[misc]
    assert pickle.loads(pickle.dumps(log.read)) == log.read


def test_simulated_flightlog_carries_its_rate_t0_and_truth():
    res = simulate(SimConfig(seed=3, duration=5.0, rate_hz=20.0))
    r = res.flightlog().read
    assert (r.source, r.format, r.path) == ("simulated", SIMULATED, None)
    assert r.time_base.rate_hz == 20.0
    assert r.time_base.t0_unix_ns == round(res.config.t0 * 1e9)
    assert r.sim.signals == "measured" and res.flightlog(truth=True).read.sim.signals == "truth"
    assert r.sim.truth["model"]["a_psi"] == res.config.model.a_psi
    assert r.derived == () and r.yaw_rate_measured and r.warnings == ()


def test_a_table_alone_gets_the_in_memory_record():
    res = simulate(SimConfig(seed=3, duration=2.0))
    log = FlightLog(res.flightlog().table)
    assert log.read == ReadInfo.in_memory()
    assert log.read.format == IN_MEMORY and log.read.path is None
    assert log.read.yaw_rate_measured  # nothing says r was derived: it is taken as logged
