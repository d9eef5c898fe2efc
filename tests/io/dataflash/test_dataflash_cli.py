"""`sttlog simulate --format bin`, `sttlog info`, `identify` and `analyze` on a simulated
ArduPlane .bin, read with nothing but `[rudder] full_throw` in the config."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from sttlog.cli import app
from sttlog.sim import DEFAULT_WAYPOINTS, SimConfig, simulate, write_dataflash

runner = CliRunner()


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    """A three-leg ArduPlane flight (truth a_psi 1.2, a_beta -0.8) and its config file."""
    d = tmp_path_factory.mktemp("dfcli")
    sim = simulate(SimConfig(seed=5, waypoints=DEFAULT_WAYPOINTS[:4]))
    log = write_dataflash(sim, d / "plane.bin")
    cfg = d / "sttlog.toml"
    cfg.write_text("[rudder]\nfull_throw = 0.35\n")
    return sim, log, cfg


def test_simulate_bin_and_info_show_format_roles_and_the_surface_mapping(tmp_path):
    p = tmp_path / "f.bin"
    res = runner.invoke(app, ["simulate", "--out", str(p), "--duration", "6", "--seed", "2"])
    assert res.exit_code == 0, res.output
    assert f"wrote {p} (bin," in res.output and "[rudder] full_throw = 0.35" in res.output
    cfg = tmp_path / "c.toml"
    cfg.write_text("[rudder]\nfull_throw = 0.3\n")
    info = runner.invoke(app, ["info", str(p), "--config", str(cfg)])
    assert info.exit_code == 0, info.output
    out = info.output
    assert "format    ArduPilot DataFlash (.bin) (magic bytes b'\\xa3\\x95\\x80')" in out
    assert "span      6.00 s from boot 30.000" in out
    assert "  pose      XKF1[0] (ardupilot/XKF1, detected (ArduPilot message))" in out
    assert "  velocity  XKF1[0] (ardupilot/XKF1, pose)" in out
    assert "UTC of boot 2025-10-09T08:52:50.000Z" in out
    assert "origin    ORGN Type 0 (EKF origin): -35.3632610, 149.1652300 deg" in out
    assert ("rudder    RCOU C4: SERVO4_FUNCTION = 21 (rudder), the rudder function (from the "
            "log's parameters)") in out
    assert ("  range   min 1100 us, max 1900 us, trim 1500 us, reversed 0 (from "
            "SERVO4_MIN/MAX/TRIM/REVERSED (log parameters))") in out
    assert "then delta_r = 0.3 rad * normalized" in out
    assert "full_throw from [rudder] full_throw (config)" in out
    doc = json.loads(runner.invoke(app, ["info", str(p), "--json"]).output)
    assert doc["format"] == "dataflash" and doc["start_boot_s"] == pytest.approx(30.0)
    assert doc["ardupilot"]["rudder"]["mapping"] is None  # no full_throw given
    assert any("set [rudder] full_throw" in q for q in doc["problems"])


def test_identify_recovers_the_coefficients_with_only_full_throw(flown, tmp_path):
    _, log, cfg = flown
    res = runner.invoke(app, ["identify", str(log), "--config", str(cfg), "--out",
                              str(tmp_path / "id")])
    assert res.exit_code == 0, res.output
    js = json.loads((tmp_path / "id" / "coefficients.json").read_text())
    assert js["a_psi"]["value"] == pytest.approx(1.2, rel=0.02)
    assert js["a_beta"]["value"] == pytest.approx(-0.8, rel=0.05)


@pytest.mark.slow
def test_analyze_gives_every_leg_of_the_mission_from_the_cmd_items(flown, tmp_path):
    sim, log, cfg = flown
    before = log.read_bytes()
    out = tmp_path / "an"
    res = runner.invoke(app, ["analyze", str(log), "--config", str(cfg), "--out", str(out),
                              "--acceptance-radius", "15", "--no-rigorous", "--no-dubins",
                              "--no-recording"])
    assert res.exit_code == 0, res.output
    assert log.read_bytes() == before
    legs = json.loads((out / "legs.json").read_text())
    assert [(lg["waypoint_from"], lg["waypoint_to"]) for lg in legs] == [
        (a.index, b.index) for a, b in zip(sim.passes[:-1], sim.passes[1:], strict=True)]
    assert len(legs) == 3
    for lg in legs:
        assert lg["fast_time_s"] <= 1.05 * lg["flown_time_s"]


@pytest.mark.slow
def test_bench_ingest_compares_with_dfreader_message_by_message(tmp_path):
    p = tmp_path / "b.bin"
    assert runner.invoke(app, ["simulate", "--out", str(p), "--duration", "4"]).exit_code == 0
    cfg = tmp_path / "c.toml"
    cfg.write_text("[rudder]\nfull_throw = 0.35\n")
    res = runner.invoke(app, ["bench", "ingest", str(p), "--runs", "1", "--baseline-runs", "1",
                              "--config", str(cfg), "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.output)
    assert doc["baseline"] == "dfreader"
    # pymavlink counts every message it parses: the same messages sttlog's summary lists
    assert doc["dfreader"]["messages"] == doc["messages_in_log"]
