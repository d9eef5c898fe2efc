"""sttlog.sim.ulog_writer against pyulog: what pyulog reads back, and what its own writer
(ULog.write_ulog) writes for the same log, byte for byte."""

from __future__ import annotations

import io

import numpy as np
import pytest
from pyulog import ULog

from sttlog.sim import SimConfig, simulate
from sttlog.sim import ulog_writer as uw
from sttlog.sim.ulog_out import default_params, ulog_bytes, ulog_columns
from sttlog.sim.ulog_writer import Field

SENSOR = [Field("uint64_t", "timestamp"), Field("float", "v", 3), Field("double", "d"),
          Field("int8_t", "i"), Field("bool", "ok"), Field("uint16_t", "n")]
STATUS = [Field("uint64_t", "timestamp"), Field("uint32_t", "mode"), Field("float", "x")]


def _columns(ts, k):
    n = len(ts)
    return {"timestamp": np.asarray(ts), "v": np.arange(3 * n, dtype=float).reshape(n, 3) + k,
            "d": np.linspace(0.1, 9.9, n) * (k + 1), "i": np.arange(n) % 7 - 3 - k,
            "ok": np.arange(n) % 2, "n": np.arange(n) * 100 + k}


@pytest.fixture(scope="module")
def small():
    """A ULog with every field kind, two instances of one topic, info and parameters, in
    the section order pyulog's writer uses (formats, info, parameters, subscriptions,
    data by timestamp then message id)."""
    a, b = [1000, 2000, 3000, 4000], [1500, 2000, 3500]
    subs = [(0, "sensor", 0, SENSOR, _columns(a, 0)), (1, "sensor", 1, SENSOR, _columns(b, 1)),
            (2, "status", 0, STATUS, {"timestamp": np.array([2000, 5000]),
                                      "mode": np.array([3, 4]), "x": np.array([0.5, -2.25])})]
    items = []
    for msg_id, _, _, fields, cols in subs:
        items += [(ts, msg_id, m) for ts, m in uw.data_block(msg_id, fields, cols)]
    items.sort(key=lambda x: (x[0], x[1]))
    data = b"".join([uw.header(123), uw.flag_bits(), uw.fmt("sensor", SENSOR),
                     uw.fmt("status", STATUS), uw.info("sys_name", "sttlog sim"),
                     uw.info("ver_sw", "abc"), uw.parameter("CA_SV_CS0_TYPE", 4),
                     uw.parameter("FW_AIRSPD_TRIM", 15.5),
                     *(uw.add_logged(i, name, multi) for i, name, multi, _, _ in subs),
                     *(m for _, _, m in items)])
    return data, subs


def test_pyulog_reads_back_every_field_instance_info_and_parameter(small):
    data, subs = small
    log = ULog(io.BytesIO(data))
    assert log.start_timestamp == 123
    assert log.msg_info_dict == {"sys_name": "sttlog sim", "ver_sw": "abc"}
    assert log.initial_parameters == {"CA_SV_CS0_TYPE": 4, "FW_AIRSPD_TRIM": 15.5}
    assert isinstance(log.initial_parameters["CA_SV_CS0_TYPE"], int)
    assert log.message_formats["sensor"].fields[1] == ("float", 3, "v")
    got = {(d.name, d.multi_id): d for d in log.data_list}
    assert sorted(got) == [("sensor", 0), ("sensor", 1), ("status", 0)]
    for _, name, multi, _, cols in subs:
        d = got[(name, multi)].data
        np.testing.assert_array_equal(d["timestamp"], cols["timestamp"])
        if name == "sensor":
            for j in range(3):
                np.testing.assert_array_equal(d[f"v[{j}]"], cols["v"][:, j].astype(np.float32))
            np.testing.assert_array_equal(d["d"], cols["d"])
            np.testing.assert_array_equal(d["i"], cols["i"])
            np.testing.assert_array_equal(d["ok"], cols["ok"])
            np.testing.assert_array_equal(d["n"], cols["n"])
        else:
            np.testing.assert_array_equal(d["x"], [0.5, -2.25])
    assert not log.file_corruption


def test_pyulogs_writer_writes_the_same_bytes(small):
    data, _ = small
    out = io.BytesIO()
    ULog(io.BytesIO(data)).write_ulog(out)
    assert out.getvalue() == data


def test_the_simulators_ulog_survives_a_pyulog_rewrite(tmp_path):
    cols = ulog_columns(simulate(SimConfig(seed=2, duration=6.0)))
    data = ulog_bytes(cols, default_params())
    log = ULog(io.BytesIO(data))
    out = io.BytesIO()
    log.write_ulog(out)
    again = ULog(io.BytesIO(out.getvalue()))
    assert again.data_list == log.data_list and again.initial_parameters == log.initial_parameters
    assert len(out.getvalue()) == len(data)  # the same messages, the info moved before 'F'
    pos = {d.name: d for d in log.data_list}["vehicle_local_position"].data
    np.testing.assert_array_equal(pos["x"], cols["vehicle_local_position"]["x"].astype(np.float32))


def test_the_released_pyulog_cannot_build_a_log():
    """Why sttlog.sim.ulog_writer is hand-written: pyulog (1.3.0, the latest release) writes
    only a ULog it has parsed; a public builder (ULog.create, add_message_format,
    add_data_message) exists in pyulog's repository but not in a release. When this fails,
    rebuild ulog_writer on it."""
    assert not any(hasattr(ULog, k) for k in ("create", "add_message_format",
                                               "add_data_message", "add_parameter"))
