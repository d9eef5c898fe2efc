"""PX4 ULog specifics: the rudder channel from CA_SV_CS*_TYPE, actuator_outputs, field
generations, estimator_wind, missing topics (ULogs built by sttlog.sim.ulog_out)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from fmt_helpers import SCALE, ULOG_CFG

from sttlog.errors import LogError
from sttlog.io import read_flightlog
from sttlog.io.readinfo import Derived
from sttlog.io.ulog.channels import propose_rudder
from sttlog.sim.ulog_out import default_params, ulog_bytes, ulog_columns


def _ulog(tmp_path, flight, name="f.ulg", *, params=None, drop=(), rename=None, **kw):
    cols = ulog_columns(flight, SCALE)
    for t in drop:
        cols.pop(t)
    for a, b in (rename or {}).items():
        cols[b] = cols.pop(a)
    p = tmp_path / name
    p.write_bytes(ulog_bytes(cols, default_params() if params is None else params, **kw))
    return p


def test_rudder_servo_proposed_from_servo_types():
    p = propose_rudder({"CA_SV_CS0_TYPE": 1, "CA_SV_CS1_TYPE": 2, "CA_SV_CS2_TYPE": 4,
                        "PWM_MAIN_FUNC5": 203, "PWM_AUX_FUNC1": 201})
    assert (p.servo, p.output) == (2, 4)
    assert "CA_SV_CS2_TYPE = 4" in p.why and "PWM_MAIN_FUNC5 = 203" in p.why
    two = propose_rudder({"CA_SV_CS0_TYPE": 4, "CA_SV_CS1_TYPE": 4})
    assert two.servo == 0 and two.output is None and "[0, 1] are all rudders" in two.why
    none = propose_rudder({"CA_SV_CS0_TYPE": 3})
    assert none.servo is None and "CA_SV_CS0_TYPE=3" in none.why
    assert propose_rudder({}).servo is None


def test_servo_index_from_config_wins_over_the_parameters(written, logs):
    cfg = replace(ULOG_CFG, servo_index=0)  # the left aileron: zero in the simulation
    log = read_flightlog(written["ulg"], config=cfg)
    assert log.read.px4.rudder.source == "config" and log.read.px4.rudder.channel == 0
    assert float(np.abs(log.table["delta_r"]).max()) == 0.0
    assert float(np.abs(logs["ulg"].table["delta_r"]).max()) > 0.05


def test_actuator_outputs_pwm_with_scale_and_offset(written, logs):
    # PWM 1500 + 500 control: rad = (SCALE / 500) * pwm - 3 * SCALE
    cfg = replace(ULOG_CFG, rudder_scale=SCALE / 500.0, rudder_offset=-3.0 * SCALE,
                  topics={"rudder": "actuator_outputs"})
    log = read_flightlog(written["ulg"], config=cfg)
    assert log.read.px4.rudder.channel == 3  # PWM_MAIN_FUNC4 = 204 (servo 3)
    assert "PWM_MAIN_FUNC4 = 204" in log.read.px4.rudder.why
    err = np.abs(log.table["delta_r"] - logs["ulg"].table["delta_r"])
    assert float(err.max()) < 1e-6


def test_without_servo_parameters_the_channel_is_asked_for(tmp_path, flight):
    p = _ulog(tmp_path, flight, params={})
    with pytest.raises(LogError, match=r"set \[rudder\] servo_index"):
        read_flightlog(p, config=ULOG_CFG)
    log = read_flightlog(p, config=replace(ULOG_CFG, servo_index=3))
    assert log.read.px4.rudder.source == "config"


def test_old_airspeed_fields_and_estimator_wind(tmp_path, flight, logs):
    p = _ulog(tmp_path, flight, airspeed_generation="old", rename={"wind": "estimator_wind"})
    log = read_flightlog(p, config=ULOG_CFG)
    assert log.read.role("wind").topic == "estimator_wind"
    assert any("<= 1.16" in n for n in log.read.role("airspeed").notes)
    for c in ("airspeed", "wx", "wy"):
        np.testing.assert_array_equal(log.table[c], logs["ulg"].table[c])


def test_no_mission_items_gives_no_waypoints_and_no_attitude_no_pose(tmp_path, flight, logs):
    log = read_flightlog(_ulog(tmp_path, flight, drop=("navigator_mission_item",)),
                         config=ULOG_CFG)
    assert log.waypoints.shape == (0, 2)
    np.testing.assert_array_equal(log.table["x"], logs["ulg"].table["x"])
    no_rate = read_flightlog(_ulog(tmp_path, flight, "r.ulg", drop=("vehicle_angular_velocity",)),
                             config=ULOG_CFG)
    assert Derived.YAW_RATE_DERIVED in no_rate.read.derived
    assert not no_rate.read.yaw_rate_measured
    with pytest.raises(LogError, match="required pose role"):
        read_flightlog(_ulog(tmp_path, flight, "a.ulg", drop=("vehicle_attitude",)),
                       config=ULOG_CFG)


def test_format_comes_from_the_content_not_the_name(written, logs, tmp_path):
    ulg = tmp_path / "flight.bin"
    ulg.write_bytes(written["ulg"].read_bytes())
    bag = tmp_path / "really_a_bag.mcap"
    bag.write_bytes(written["bag"].read_bytes())
    db3 = next(written["db3"].glob("*.db3"))  # the .db3 file alone, without metadata.yaml
    a = read_flightlog(ulg, config=ULOG_CFG)
    b = read_flightlog(bag)
    c = read_flightlog(db3)
    assert (a.read.format, b.read.format, c.read.format) == ("ulog", "ros1", "db3")
    np.testing.assert_array_equal(a.table["x"], logs["ulg"].table["x"])
    np.testing.assert_array_equal(b.table["x"], logs["mcap"].table["x"])
    np.testing.assert_array_equal(c.table["x"], logs["mcap"].table["x"])
