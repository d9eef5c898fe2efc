"""`sttlog info`, `sttlog simulate` and `sttlog bench ingest` through the typer app."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from sttlog.cli import app
from sttlog.io import read_flightlog

runner = CliRunner()


@pytest.fixture(scope="module")
def sim_log(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli") / "flight.mcap"
    res = runner.invoke(app, ["simulate", "--out", str(out), "--seed", "4", "--duration", "30",
                              "--wind", "2,1", "--lag", "0.05", "--compression", "lz4"])
    assert res.exit_code == 0, res.output
    return out, res.output


def test_simulate_writes_the_log_and_its_truth(sim_log):
    out, text = sim_log
    assert "wrote" in text and out.is_file()
    truth = json.loads(out.with_name("flight.truth.json").read_text())
    assert truth["wind"]["wx"] == 2.0 and truth["lag_tau"] == 0.05 and truth["seed"] == 4
    assert not list(out.parent.glob(".*.tmp"))  # no temp file left behind
    log = read_flightlog(out)
    assert log.duration == pytest.approx(30.0)


def test_info_lists_topics_roles_and_span(sim_log):
    res = runner.invoke(app, ["info", str(sim_log[0])])
    assert res.exit_code == 0, res.output
    assert "/odom       nav_msgs/msg/Odometry" in res.output
    assert "rudder    /rudder (std_msgs/msg/Float64, detected)" in res.output
    assert "span      30.00 s" in res.output
    doc = json.loads(runner.invoke(app, ["info", str(sim_log[0]), "--json"]).output)
    assert {t["topic"]: t["count"] for t in doc["topics"]}["/odom"] == 1501
    assert doc["roles"]["wind"]["topic"] == "/wind" and doc["problems"] == []
    assert doc["compression"] == ["lz4"]


def test_info_reports_a_problem_but_still_lists(sim_log):
    res = runner.invoke(app, ["info", str(sim_log[0]), "--rudder-topic", "/nope"])
    assert res.exit_code == 0
    problem = next(ln for ln in res.output.splitlines() if ln.startswith("problem:"))
    assert problem.startswith('problem: [topics] rudder = "/nope": no such topic')
    assert problem.endswith("(flag --rudder-topic)")


@pytest.mark.parametrize(("args", "match"), [
    (["--wind", "3"], "--wind must be two numbers"),
    (["--wind", "30,0"], "must stay below the airspeed 18.0 m/s (the paper's Assumption 1); "
                         "lower wind or gust_std (flags --wind, --gust)"),
    (["--model", "18,1.2,-0.8"], "--model must be"),
    (["--noise", "-1"], "--noise must be >= 0"),
])
def test_simulate_rejects_bad_options(tmp_path, args, match):
    res = runner.invoke(app, ["simulate", "--out", str(tmp_path / "x.mcap"), *args])
    assert res.exit_code == 2
    assert match in res.output
    assert not (tmp_path / "x.mcap").exists()


def test_simulate_needs_an_existing_folder(tmp_path):
    res = runner.invoke(app, ["simulate", "--out", str(tmp_path / "no" / "x.mcap"),
                              "--duration", "5"])
    assert res.exit_code == 2 and "does not exist" in res.output


def test_info_on_a_missing_log_is_a_one_line_error(tmp_path):
    res = runner.invoke(app, ["info", str(tmp_path / "none.mcap")])
    assert res.exit_code == 2 and "no such file" in res.output


def test_bench_ingest_reports_both_engines(sim_log):
    res = runner.invoke(app, ["bench", "ingest", str(sim_log[0]), "--runs", "1",
                              "--baseline-runs", "1", "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.output)
    assert doc["ours"]["messages"] == doc["mcap_ros2"]["messages"] == doc["messages_in_log"]
    assert doc["messages_in_log"] == 1501 * 3 + 301 + 1
    assert doc["ours"]["peak_rss_mb"] > 0 and doc["speedup"] > 0


def test_simulate_at_a_rate_that_10_hz_does_not_divide(tmp_path):
    out = tmp_path / "r25.mcap"
    res = runner.invoke(app, ["simulate", "--out", str(out), "--duration", "10", "--rate", "25"])
    assert res.exit_code == 0, res.output
    log = read_flightlog(out)
    assert len(log.table) == 251
    assert log.read.role("wind").rate_hz == pytest.approx(25 / 3)
    assert log.read.role("pose").rate_hz == pytest.approx(25.0)
