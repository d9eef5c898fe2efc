"""`sttlog analyze` end to end on a simulated log, as a user runs it."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from sttlog.cli import app
from sttlog.sim import SimConfig, simulate, write_mcap

runner = CliRunner()
RERUN = shutil.which("rerun", path=str(Path(sys.executable).parent)) or shutil.which("rerun")


@pytest.fixture(scope="module")
def analyzed(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("analyze")
    sim = simulate(SimConfig(seed=5))
    log = tmp / "flight.mcap"
    write_mcap(sim, log)
    before = log.read_bytes()
    res = runner.invoke(app, ["analyze", str(log), "--acceptance-radius", "15"])
    assert res.exit_code == 0, res.output
    assert log.read_bytes() == before, "the input log must never be modified"
    return sim, tmp / "flight_sttlog", res


def test_every_leg_is_present_and_no_planner_is_slower_than_the_flight(analyzed):
    sim, out, _ = analyzed
    legs = json.loads((out / "legs.json").read_text())
    assert [lg["index"] for lg in legs] == list(range(len(sim.passes) - 1))
    assert [(lg["waypoint_from"], lg["waypoint_to"]) for lg in legs] == [
        (a.index, b.index) for a, b in zip(sim.passes[:-1], sim.passes[1:], strict=True)]
    for lg in legs:
        # the flown path is feasible for the same model, so the optimum cannot be slower
        assert lg["fast_time_s"] <= 1.05 * lg["flown_time_s"]
        assert lg["rigorous_converged"] is True
        assert lg["rigorous_time_s"] <= 1.02 * lg["flown_time_s"]
        assert lg["rigorous_time_s"] <= lg["fast_time_s"] + 1e-6
        assert lg["time_lost_s"] == pytest.approx(lg["flown_time_s"] - lg["rigorous_time_s"])
        assert lg["fast_path_type"] in {"RSR", "LSL", "RSL", "LSR", "RLR", "LRL"}
        assert lg["dubins_time_s"] > 0


def test_outputs_are_all_written(analyzed):
    sim, out, res = analyzed
    names = {p.name for p in out.iterdir()}
    assert {"coefficients.json", "legs.json", "legs.csv", "report.html",
            "recording.rrd"} <= names
    assert not [n for n in names if n.endswith(".tmp")]
    coef = json.loads((out / "coefficients.json").read_text())
    assert coef["a_psi"]["value"] == pytest.approx(sim.config.model.a_psi, rel=0.02)
    assert coef["model_used"]["source"]["a_psi"] == "identified"
    csv_lines = (out / "legs.csv").read_text().splitlines()
    assert len(csv_lines) == len(sim.passes)  # header + one row per leg
    html = (out / "report.html").read_text()
    assert "Legs, re-planned paths and time lost" in html and "http://" not in html
    assert "time lost" in res.stdout


def test_the_summary_line_and_the_report_state_the_legs_totals(analyzed):
    _, out, res = analyzed
    legs = json.loads((out / "legs.json").read_text())
    lost = sorted(lg["time_lost_s"] for lg in legs)
    total = sum(lost)
    mid = len(lost) // 2
    median = lost[mid] if len(lost) % 2 else (lost[mid - 1] + lost[mid]) / 2
    line = " ".join(res.stdout.split())  # rich wraps long lines
    assert f"{len(legs)} legs, rigorous converged on {len(legs)}; " in line
    assert f"time lost total {total:.2f} s" in line
    html = (out / "report.html").read_text()
    assert f"Rigorous solver converged on {len(legs)} of {len(legs)} legs." in html
    assert f"Time lost: total {total:.2f} s, median {median:.2f} s per leg." in html


def test_the_summary_prints_the_three_mission_totals_of_mission_json(analyzed):
    _, out, res = analyzed
    obj = json.loads((out / "mission.json").read_text())
    line = " ".join(res.stdout.split())
    assert (f"mission: flown {obj['flown_total_s']:.2f} s, legs optimal (flown headings) "
            f"{obj['legs_optimal_total_s']:.2f} s, mission optimal (headings free) "
            f"{obj['mission_optimal_total_s']:.2f} s") in line
    assert obj["mission_optimal_total_s"] <= obj["legs_optimal_total_s"]


@pytest.mark.skipif(RERUN is None, reason="the rerun CLI ships with rerun-sdk; not on PATH")
def test_recording_verifies_and_holds_the_documented_entities(analyzed):
    sim, out, _ = analyzed
    rrd = out / "recording.rrd"
    subprocess.run([RERUN, "rrd", "verify", str(rrd)], check=True, capture_output=True)
    printed = subprocess.run([RERUN, "rrd", "print", "-vv", str(rrd)], check=True,
                             capture_output=True, text=True).stdout
    n_legs = len(sim.passes) - 1
    expected = ["/world/flown", "/world/flown/vehicle", "/world/flown/heading",
                "/world/waypoints", "/world/wind", "/signals/delta_r",
                "/signals/psi_dot/measured", "/signals/psi_dot/predicted",
                "/signals/beta/measured", "/signals/beta/predicted", "/description"]
    for i in range(n_legs):
        expected += [f"/world/legs/{i}/fast", f"/world/legs/{i}/optimal",
                     f"/world/legs/{i}/fast/vehicle", f"/world/legs/{i}/optimal/vehicle"]
    for path in expected:
        assert f" - {path} " in printed, path
    assert "flight_time" in printed


def test_given_coefficients_are_used(tmp_path):
    sim = simulate(SimConfig(seed=6))
    log = tmp_path / "f.mcap"
    write_mcap(sim, log)
    res = runner.invoke(app, ["analyze", str(log), "--out", str(tmp_path / "o"),
                              "--a-psi", "1.2", "--a-beta", "-0.8", "--delta-max", "0.35",
                              "--no-rigorous", "--no-recording", "--acceptance-radius", "15"])
    assert res.exit_code == 0, res.output
    coef = json.loads((tmp_path / "o" / "coefficients.json").read_text())
    assert coef["model_used"]["a_beta"] == -0.8
    assert coef["model_used"]["source"]["a_beta"] == "given"
    legs = json.loads((tmp_path / "o" / "legs.json").read_text())
    assert all(lg["rigorous_converged"] is None for lg in legs)
    assert not (tmp_path / "o" / "recording.rrd").exists()


def test_missing_log_and_bad_waypoints_file_are_one_line_errors(tmp_path):
    res = runner.invoke(app, ["analyze", str(tmp_path / "nope.mcap")])
    assert res.exit_code == 2 and "not found" in res.stderr
    wp = tmp_path / "wp.csv"
    wp.write_text("a,b\n0,0\n1,1\n")
    log = tmp_path / "f.mcap"
    log.write_bytes(b"")
    res = runner.invoke(app, ["analyze", str(log), "--waypoints", str(wp)])
    assert res.exit_code == 2 and "north,east" in res.stderr
