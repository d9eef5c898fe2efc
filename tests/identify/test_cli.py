"""`sttlog identify LOG`: files written atomically beside the log, errors with a report."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from sttlog.cli import app
from sttlog.cli import identify as cli_identify

from .logs import sim, straight_log

runner = CliRunner()


@pytest.fixture
def fake_log(tmp_path, monkeypatch):
    """A log file on disk whose reading is replaced by an in-memory simulated FlightLog."""
    path = tmp_path / "flight.mcap"
    path.write_bytes(b"not read: load_log is replaced")
    logs = {"log": sim(2).flightlog()}
    seen = {}

    def load(p, doc, topics):
        seen.update(path=p, doc=doc, topics=topics)
        return logs["log"]

    monkeypatch.setattr(cli_identify, "load_log", load)
    return path, logs, seen


def test_identify_writes_coefficients_and_report_beside_the_log(fake_log):
    path, _, seen = fake_log
    before = path.read_bytes()
    result = runner.invoke(app, ["identify", str(path), "--wind-topic", "/w"])
    assert result.exit_code == 0, result.output
    out = path.parent / "flight_sttlog"
    assert sorted(p.name for p in out.iterdir()) == ["coefficients.json", "report.html"]
    js = json.loads((out / "coefficients.json").read_text())
    for key in ("a_psi", "a_beta"):
        assert set(js[key]) >= {"value", "ci95", "r2", "n"}
        assert js[key]["ci95"][0] < js[key]["value"] < js[key]["ci95"][1]
    assert js["a_psi"]["value"] == pytest.approx(1.2, rel=0.02)
    assert js["a_beta"]["value"] == pytest.approx(-0.8, rel=0.05)
    for key in ("airspeed", "delta_max", "rho", "lag_s"):
        assert isinstance(js[key], float)
    assert path.read_bytes() == before
    assert seen["topics"]["wind"] == "/w"
    assert "a_psi  =" in result.output


def test_delta_max_from_the_config_file_is_named_config(fake_log, tmp_path):
    path, _, seen = fake_log
    cfg = tmp_path / "sttlog.toml"
    cfg.write_text('[vehicle]\ndelta_max = 0.3\n[topics]\npose = "/odom"\n')
    out = tmp_path / "o"
    result = runner.invoke(app, ["identify", str(path), "--config", str(cfg), "--out", str(out)])
    assert result.exit_code == 0, result.output
    js = json.loads((out / "coefficients.json").read_text())
    assert js["delta_max"] == 0.3 and js["delta_max_source"] == "config"
    assert seen["doc"] == {"topics": {"pose": "/odom"}}  # the reader gets its own part only
    result = runner.invoke(app, ["identify", str(path), "--config", str(cfg), "--out", str(out),
                                 "--delta-max", "0.25"])
    js = json.loads((out / "coefficients.json").read_text())
    assert js["delta_max"] == 0.25 and js["delta_max_source"] == "argument"


def test_not_identifiable_exits_2_with_the_reason_and_a_report(fake_log):
    path, logs, _ = fake_log
    logs["log"] = straight_log(3000, delta=0.05)
    result = runner.invoke(app, ["identify", str(path)])
    assert result.exit_code == 2
    assert "delta_r is constant" in result.output
    out = path.parent / "flight_sttlog"
    assert not (out / "coefficients.json").exists()
    html = (out / "report.html").read_text()
    assert "Not identifiable" in html and "delta_r is constant" in html


def test_no_wind_topic_fits_the_flights_own_wind_and_says_so(fake_log):
    path, logs, _ = fake_log
    log = logs["log"]
    table = log.table.copy()
    table[["wx", "wy"]] = np.nan
    logs["log"] = type(log)(table, log.waypoints, log.read)
    result = runner.invoke(app, ["identify", str(path)])
    assert result.exit_code == 0, result.output
    js = json.loads((path.parent / "flight_sttlog" / "coefficients.json").read_text())
    assert js["a_beta"]["value"] == pytest.approx(-0.8, rel=0.05)
    w = js["wind_estimate"]
    assert w["source"] == "flight"
    for comp, truth in (("north", 3.0), ("east", -2.0)):  # the simulated wind, 0.3 m/s gusts
        lo, hi = w[comp]["ci95"]
        assert lo < w[comp]["value"] < hi and abs(w[comp]["value"] - truth) < 0.4
    assert any("no wind topic in the log" in m for m in js["warnings"])
    assert "wind (flight's own)" in result.output


def test_no_wind_and_no_ground_velocity_fits_a_psi_alone_and_says_so(fake_log):
    path, logs, _ = fake_log
    log = logs["log"]
    table = log.table.copy()
    table[["wx", "wy", "vx", "vy"]] = np.nan
    logs["log"] = type(log)(table, log.waypoints, log.read)
    result = runner.invoke(app, ["identify", str(path)])
    assert result.exit_code == 0, result.output
    js = json.loads((path.parent / "flight_sttlog" / "coefficients.json").read_text())
    assert js["a_beta"] is None and js["beta_hat"] is None and js["wind_estimate"] is None
    assert any("no wind" in w for w in js["warnings"])
    assert "a_beta = not identified (no wind in the log)" in result.output


def test_a_missing_log_is_a_one_line_error(tmp_path):
    result = runner.invoke(app, ["identify", str(tmp_path / "nope.mcap")])
    assert result.exit_code == 2
    assert "not found" in result.output


def test_end_to_end_on_a_simulated_mcap_read_by_sttlog_io(tmp_path):
    from sttlog.sim import write_mcap

    res = sim(8)
    log_path = write_mcap(res, tmp_path / "card.mcap")
    before = log_path.read_bytes()
    result = runner.invoke(app, ["identify", str(log_path), "--delta-max", "0.35"])
    assert result.exit_code == 0, result.output
    js = json.loads((tmp_path / "card_sttlog" / "coefficients.json").read_text())
    truth = res.config.model
    assert js["a_psi"]["value"] == pytest.approx(truth.a_psi, rel=0.02)
    assert js["a_beta"]["value"] == pytest.approx(truth.a_beta, rel=0.05)
    assert js["a_psi"]["ci95"][0] <= truth.a_psi <= js["a_psi"]["ci95"][1]
    assert js["rho"] == pytest.approx(js["airspeed"] / (js["a_psi"]["value"] * 0.35))
    assert log_path.read_bytes() == before
    html = (tmp_path / "card_sttlog" / "report.html").read_text()
    assert "/odom" in html  # the roles the reader chose are in the data summary
