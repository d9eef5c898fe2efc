"""`sttlog simulate --format ...` and `sttlog info` on every format."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from sttlog.cli import app

runner = CliRunner()


@pytest.mark.parametrize(("fmt", "out", "name"), [
    ("bag", "f.bag", "ROS 1 bag (v2.0)"),
    ("db3", "f_db3", "ROS 2 sqlite3 bag (.db3)"),
    ("ulg", "f.ulg", "PX4 ULog"),
    ("mcap", "f.mcap", "ROS 2 MCAP"),
])
def test_simulate_each_format_and_info_reads_it(tmp_path, fmt, out, name):
    p = tmp_path / out
    res = runner.invoke(app, ["simulate", "--out", str(p), "--format", fmt, "--duration", "6",
                              "--seed", "2"])
    assert res.exit_code == 0, res.output
    assert f"wrote {p} ({fmt}," in res.output
    info = runner.invoke(app, ["info", str(p)])
    assert info.exit_code == 0, info.output
    assert f"format    {name}" in info.output
    assert "span      6.00 s" in info.output
    doc = json.loads(runner.invoke(app, ["info", str(p), "--json"]).output)
    assert doc["roles"]["pose"]["topic"] in ("/odom", "vehicle_local_position+vehicle_attitude")
    if fmt == "ulg":  # the servo command's scale to rad is not in the ULog
        assert len(doc["problems"]) == 1 and "set [rudder] scale" in doc["problems"][0]
    else:
        assert doc["problems"] == []
    if fmt == "ulg":
        assert "rudder channel  actuator_servos control[3]: servo 3 (CA_SV_CS3_TYPE = 4, " \
               "Rudder); on output[3] (PWM_MAIN_FUNC4 = 204) of actuator_outputs (proposed " \
               "from the log's parameters)" in info.output
        assert doc["px4_rudder_channel"]["channel"] == 3
        assert doc["start_boot_s"] == pytest.approx(20.0)
    else:
        assert doc["start_unix_s"] == pytest.approx(1_760_000_000.0)


@pytest.mark.parametrize(("args", "says"), [
    (["--out", "x.txt"], "--out must end in .mcap, .bag, .ulg or .bin"),
    (["--out", "x.mcap", "--format", "bag"], "does not fit --format bag"),
    (["--out", "x", "--format", "ulg"], "--out must end in .ulg"),
    (["--out", "x.bag", "--format", "rosbag"], "--format must be mcap, bag, db3, ulg or bin"),
])
def test_simulate_format_errors(tmp_path, args, says):
    args = [a if not a.startswith("x") else str(tmp_path / a) for a in args]
    res = runner.invoke(app, ["simulate", *args, "--duration", "2"])
    assert res.exit_code == 2 and says in res.output
