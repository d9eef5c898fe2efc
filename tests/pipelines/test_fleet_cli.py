"""`sttlog fleet` end to end: four simulated logs, one corrupted, on a local Dask cluster."""

from __future__ import annotations

import base64
import csv
import json
import re
from html import unescape as html_unescape

import pytest
from typer.testing import CliRunner

from pipelines.fleet import EXIT_PARTIAL, EXIT_USAGE
from pipelines.fleet_warm import MODULES, RECORDING_MODULES
from sttlog.cli import app
from sttlog.cli.options import load_log
from sttlog.errors import LogError

from .conftest import CORRUPT, FLIGHTS


@pytest.fixture(scope="module")
def fleet_run(fleet_logs, tmp_path_factory):
    """One `sttlog fleet 'DIR/*.mcap' --out OUT --workers 2` (its own LocalCluster)."""
    out = tmp_path_factory.mktemp("fleet_out")
    result = CliRunner().invoke(app, ["fleet", str(fleet_logs.folder / "*.mcap"), "--out",
                                      str(out), "--workers", "2", "--dashboard-address", ":0"])
    with open(out / "fleet.csv", newline="") as fh:
        rows = {r["name"]: r for r in csv.DictReader(fh)}
    return result, out, rows


def test_partial_failure_exits_1_with_three_ok_rows_and_one_failed(fleet_run):
    result, _, rows = fleet_run
    assert result.exit_code == EXIT_PARTIAL == 1, result.output
    assert sorted(rows) == sorted([*FLIGHTS, CORRUPT])  # the .truth.json files are not logs
    assert [n for n, r in rows.items() if r["status"] == "ok"] == sorted(FLIGHTS)
    assert "3 ok (0 up to date), 1 failed" in result.output


def test_good_rows_recover_each_airframe_within_2_and_5_percent(fleet_run, fleet_logs):
    _, _, rows = fleet_run
    for name in FLIGHTS:
        r, truth = rows[name], fleet_logs.truth[name]
        assert float(r["a_psi"]) == pytest.approx(truth.a_psi, rel=0.02)
        assert float(r["a_beta"]) == pytest.approx(truth.a_beta, rel=0.05)
        assert float(r["a_psi_ci95_lo"]) < float(r["a_psi"]) < float(r["a_psi_ci95_hi"])
        assert float(r["a_beta_ci95_lo"]) < float(r["a_beta"]) < float(r["a_beta_ci95_hi"])
        assert float(r["airspeed"]) == pytest.approx(18.0, rel=0.01)
        assert int(r["n_legs"]) == 3  # 4 waypoints
        assert 0 <= int(r["rigorous_converged"]) <= 3
        assert float(r["time_lost_total_s"]) >= float(r["time_lost_median_s"])
        assert len(r["sha256"]) == 64 and r["skipped"] == "False"


def test_corrupt_log_is_a_failed_row_with_a_readable_reason(fleet_run, fleet_logs):
    _, out, rows = fleet_run
    bad = rows[CORRUPT]
    assert bad["status"] == "failed"
    with pytest.raises(LogError) as what_the_reader_says:
        load_log(fleet_logs.path(CORRUPT), {}, {})
    assert bad["reason"] == str(what_the_reader_says.value)  # the reader's own message
    assert bad["reason"].startswith(f"{fleet_logs.path(CORRUPT)}: ")
    assert "MCAP" in bad["reason"] and "\n" not in bad["reason"]
    assert bad["a_psi"] == "" and bad["n_legs"] == ""
    record = json.loads((out / CORRUPT / "fleet_task.json").read_text())
    assert record["status"] == "failed" and record["outputs"] == []
    assert not (out / CORRUPT / "coefficients.json").exists()


def test_each_log_has_its_own_outputs_matching_its_row(fleet_run):
    _, out, rows = fleet_run
    for name in FLIGHTS:
        folder = out / name
        for f in ("coefficients.json", "legs.json", "legs.csv", "report.html",
                  "recording.rrd", "fleet_task.json"):
            assert (folder / f).is_file(), f"{name}/{f}"
        coef = json.loads((folder / "coefficients.json").read_text())
        assert coef["a_psi"]["value"] == pytest.approx(float(rows[name]["a_psi"]), rel=1e-12)
        assert len(json.loads((folder / "legs.json").read_text())) == int(rows[name]["n_legs"])
        record = json.loads((folder / "fleet_task.json").read_text())
        assert record["sha256"] == rows[name]["sha256"] and record["status"] == "ok"


def test_fleet_json_holds_the_same_rows_and_the_counts(fleet_run):
    _, out, rows = fleet_run
    doc = json.loads((out / "fleet.json").read_text())
    assert doc["counts"] == {"logs": 4, "ok": 3, "failed": 1, "skipped": 0}
    assert doc["complete"] is True and doc["workers"] == 2 and doc["threads"] == 2
    # both workers warmed before their first log (pipelines/fleet_warm.py)
    assert [w["ok"] for w in doc["warm_up"]] == [True, True], doc["warm_up"]
    assert {w["modules"] for w in doc["warm_up"]} == {len(MODULES) + len(RECORDING_MODULES)}
    by_name = {r["name"]: r for r in doc["logs"]}
    for name in FLIGHTS:
        assert by_name[name]["a_beta"] == pytest.approx(float(rows[name]["a_beta"]), rel=1e-12)
        assert len(by_name[name]["time_lost_legs_s"]) == 3


def test_the_logs_of_one_folder_are_one_airframe_whose_changes_are_drift(fleet_run, fleet_logs):
    _, out, rows = fleet_run
    doc = json.loads((out / "fleet.json").read_text())
    (name,) = doc["airframes"]  # no [vehicle] airframe, no vehicle id in MCAP: the folder
    assert name == fleet_logs.folder.name
    hist = doc["airframes"][name]
    assert hist["source"] == "folder"
    # same start time: by name; a_psi 1.2, then 1.0 and 1.4 (three airframes in one folder)
    assert [f["log"] for f in hist["flights"]] == sorted(FLIGHTS)
    assert [f["drift"] for f in hist["flights"]] == [False, True, True]
    assert hist["pooled"]["flights"] == 1
    assert hist["pooled"]["a_psi"]["value"] == pytest.approx(float(rows["sortie_a"]["a_psi"]))
    for f in hist["flights"]:
        r = rows[f["log"]]
        assert f["a_psi"]["ci95"] == [pytest.approx(float(r["a_psi_ci95_lo"])),
                                      pytest.approx(float(r["a_psi_ci95_hi"]))]
        assert float(r["a_psi_stderr"]) > 0 and -1 < float(r["a_psi_a_beta_corr"]) < 1
    html = html_unescape((out / "fleet_report.html").read_text())
    assert '<section id="airframes">' in html and "sortie_b, sortie_c" in html


def test_fleet_report_is_self_contained_with_three_figures_and_the_table(fleet_run):
    _, out, rows = fleet_run
    html = (out / "fleet_report.html").read_text()
    pngs = re.findall(r"src=[\"']data:image/png;base64,([A-Za-z0-9+/=]+)[\"']", html)
    assert len(pngs) == 3  # coefficients, airframes, time lost
    assert all(base64.b64decode(p)[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)
    assert not re.search(r"(src|href)=['\"]https?:", html)
    assert html.count("<tr class=\"ok\">") == 3 and html.count("<tr class=\"failed\">") == 1
    assert rows[CORRUPT]["reason"] in html_unescape(html)  # shown as text, escaped


def test_a_glob_that_matches_nothing_is_bad_usage_naming_it(tmp_path):
    result = CliRunner().invoke(app, ["fleet", str(tmp_path / "none*.mcap"),
                                      "--out", str(tmp_path / "o")])
    assert result.exit_code == EXIT_USAGE == 2
    assert "none*.mcap" in result.output and "matches no log" in result.output
    assert not (tmp_path / "o").exists()
