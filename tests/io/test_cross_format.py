"""One simulated flight as MCAP, ROS 1 bag, rosbag2 sqlite3 and PX4 ULog: one FlightLog."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from sttlog.flightlog import COLUMNS
from sttlog.identify import identify

F32_ULP = 2.0**-23  # float32 relative spacing


@pytest.mark.parametrize("fmt", ["bag", "db3"])
def test_ros_bags_give_the_mcap_flightlog_exactly(logs, fmt):
    # the same float64 message values: bit-identical tables and waypoints
    pd.testing.assert_frame_equal(logs[fmt].table, logs["mcap"].table, check_exact=True)
    np.testing.assert_array_equal(logs[fmt].waypoints, logs["mcap"].waypoints)
    assert logs[fmt].read.time_base.t0_unix_ns == logs["mcap"].read.time_base.t0_unix_ns
    assert logs[fmt].read.format == {"bag": "ros1", "db3": "db3"}[fmt]
    assert logs[fmt].read.decoder == "rosbags"


def test_ulog_gives_the_mcap_flightlog_within_float32_rounding(logs):
    ref, got = logs["mcap"].table, logs["ulg"].table
    assert got.shape == ref.shape == (2001, len(COLUMNS))
    np.testing.assert_array_equal(got["t"].to_numpy(), ref["t"].to_numpy())
    assert not got.isna().to_numpy().any()
    for c in COLUMNS[1:]:
        scale = float(np.max(np.abs(ref[c])))
        err = float(np.max(np.abs(got[c] - ref[c])))
        # PX4 stores these as float32: a few units in the last place at the column's scale
        assert err <= 4 * F32_ULP * max(scale, 1.0), (c, err, scale)
    # and they did go through float32 (not a copy of the float64 values)
    assert float(np.max(np.abs(got["x"] - ref["x"]))) > 0
    # waypoints: float32 latitude/longitude (PX4's navigator_mission_item): < 0.5 m
    wp_err = np.abs(logs["ulg"].waypoints - logs["mcap"].waypoints)
    assert logs["ulg"].waypoints.shape == (7, 2) and float(wp_err.max()) < 0.5


def test_same_identified_coefficients_in_every_format(logs, flight):
    ids = {fmt: identify(log) for fmt, log in logs.items()}
    ref = ids["mcap"]
    truth = flight.config.model
    assert ref.a_psi.value == pytest.approx(truth.a_psi, rel=0.05)
    assert ref.a_beta.value == pytest.approx(truth.a_beta, rel=0.05)
    for fmt in ("bag", "db3"):
        assert ids[fmt].a_psi.value == ref.a_psi.value
        assert ids[fmt].a_beta.value == ref.a_beta.value
    assert ids["ulg"].a_psi.value == pytest.approx(ref.a_psi.value, rel=1e-5, abs=1e-7)
    assert ids["ulg"].a_beta.value == pytest.approx(ref.a_beta.value, rel=1e-5, abs=1e-7)


def test_roles_and_frames_said_in_the_read_record(logs):
    u = logs["ulg"].read
    assert u.format == "ulog" and u.decoder == "pyulog"
    assert u.role("pose").topic == "vehicle_local_position+vehicle_attitude"
    assert u.role("velocity").how == "pose"
    assert u.role("wind").topic == "wind"
    assert u.role("rudder").topic == "actuator_servos"
    assert u.role("pose").clock == "px4"
    assert u.px4.rudder.channel == 3 and u.px4.rudder.source == "parameters"
    assert "CA_SV_CS3_TYPE = 4" in u.px4.rudder.why
    for fmt in ("bag", "db3"):
        assert logs[fmt].read.role("pose").clock == "header"
        assert logs[fmt].read.role("rudder").clock == "log"
