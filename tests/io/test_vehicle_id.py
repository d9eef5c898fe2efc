"""The log's own vehicle identity (ReadInfo.vehicle_id), which groups fleet logs by
airframe: a PX4 ULog's sys_uuid info, an ArduPilot log's BRD_SERIAL_NUM (an MCAP log has
none: tests/pipelines/test_fleet_cli.py groups its logs by folder)."""

from __future__ import annotations

from fmt_helpers import ULOG_CFG

from sttlog.io import read_flightlog
from sttlog.io.config import ReadConfig
from sttlog.sim import SimConfig, simulate
from sttlog.sim import ulog_writer as uw
from sttlog.sim.dataflash_out import DEFAULT_SERVO, dataflash_bytes, servo_params
from sttlog.sim.ulog_out import default_params, ulog_bytes, ulog_columns

SIM = simulate(SimConfig(seed=4, waypoints=((0.0, 0.0), (300.0, 100.0)), rate_hz=25.0,
                         sim_hz=25.0, wind_rate_hz=5.0))


def test_a_ulog_names_its_vehicle_by_sys_uuid(tmp_path):
    data = ulog_bytes(ulog_columns(SIM, ULOG_CFG.rudder_scale), default_params())
    head = len(uw.header(0)) + len(uw.flag_bits())
    uuid = "0001000000003533320a510a33313332"
    path = tmp_path / "f.ulg"
    path.write_bytes(data[:head] + uw.info("sys_uuid", uuid) + data[head:])
    assert read_flightlog(path, config=ULOG_CFG).read.vehicle_id == f"px4 {uuid}"
    plain = tmp_path / "plain.ulg"
    plain.write_bytes(data)
    assert read_flightlog(plain, config=ULOG_CFG).read.vehicle_id is None


def test_an_ardupilot_log_names_its_vehicle_by_brd_serial_num(tmp_path):
    cfg = ReadConfig(full_throw=SIM.config.model.delta_max)
    params = servo_params(DEFAULT_SERVO)
    path = tmp_path / "f.bin"
    path.write_bytes(dataflash_bytes(SIM, params={**params, "BRD_SERIAL_NUM": 4242.0}))
    assert read_flightlog(path, config=cfg).read.vehicle_id == "ardupilot serial 4242"
    unset = tmp_path / "unset.bin"  # 0, the default: no serial number
    unset.write_bytes(dataflash_bytes(SIM, params={**params, "BRD_SERIAL_NUM": 0.0}))
    assert read_flightlog(unset, config=cfg).read.vehicle_id is None

