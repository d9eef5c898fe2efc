"""A rerun skips logs whose outputs are up to date (content hash + settings); --force redoes.

Runs `sttlog fleet --scheduler ADDRESS` against an existing cluster (the fixture's).
"""

from __future__ import annotations

import json
import shutil

import pytest
from typer.testing import CliRunner

from sttlog.cli import app

from .conftest import CORRUPT, simulate_log


def _fleet(client, logs, out, *extra):
    result = CliRunner().invoke(app, ["fleet", *map(str, logs), "--out", str(out),
                                      "--scheduler", client.scheduler.address,
                                      "--no-recording", *extra])
    doc = json.loads((out / "fleet.json").read_text())
    return result, {r["name"]: r for r in doc["logs"]}


def _inode(out, name):
    return (out / name / "coefficients.json").stat().st_ino


BAG_META = ("rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: mcap\n"
            "  relative_file_paths:\n    - sortie_c_0.mcap\n")


@pytest.fixture
def logs(fleet_logs, tmp_path):
    """Copies of a good log, of another as a rosbag2 folder, and of the corrupt one."""
    folder = tmp_path / "logs"
    bag = folder / "sortie_c"
    bag.mkdir(parents=True)
    shutil.copy(fleet_logs.path("sortie_a"), folder / "sortie_a.mcap")
    shutil.copy(fleet_logs.path("sortie_c"), bag / "sortie_c_0.mcap")
    (bag / "metadata.yaml").write_text(BAG_META)
    shutil.copy(fleet_logs.path(CORRUPT), folder / f"{CORRUPT}.mcap")
    return [folder / "sortie_a.mcap", bag, folder / f"{CORRUPT}.mcap"]


def test_second_run_skips_finished_logs_and_force_redoes_them(cluster_client, logs, tmp_path):
    out = tmp_path / "out"
    first, rows1 = _fleet(cluster_client, logs, out)
    assert first.exit_code == 1, first.output
    assert [r["skipped"] for r in rows1.values()] == [False, False, False]
    inodes = {n: _inode(out, n) for n in ("sortie_a", "sortie_c")}

    second, rows2 = _fleet(cluster_client, logs, out)
    assert second.exit_code == 1  # the corrupt log is retried, and fails again
    assert "2 up to date" in second.output
    for name in ("sortie_a", "sortie_c"):
        assert rows2[name]["skipped"] is True and rows2[name]["status"] == "ok"
        assert rows2[name]["a_psi"] == rows1[name]["a_psi"]
        assert _inode(out, name) == inodes[name]  # outputs not rewritten
    assert rows2[CORRUPT]["skipped"] is False and rows2[CORRUPT]["status"] == "failed"

    third, rows3 = _fleet(cluster_client, logs, out, "--force")
    assert third.exit_code == 1
    for name in ("sortie_a", "sortie_c"):
        assert rows3[name]["skipped"] is False
        assert rows3[name]["a_psi"] == pytest.approx(rows1[name]["a_psi"], rel=1e-12)
        assert _inode(out, name) != inodes[name]  # rewritten


def test_changed_log_bytes_or_settings_are_not_up_to_date(cluster_client, logs, tmp_path):
    out = tmp_path / "out"
    good = logs[:2]
    first, rows1 = _fleet(cluster_client, good, out)
    assert first.exit_code == 0, first.output

    assert rows1["sortie_c"]["path"] == str(good[1]) and rows1["sortie_c"]["status"] == "ok"
    truth = simulate_log(good[1] / "sortie_c_0.mcap", seed=7, a_psi=0.9, a_beta=-0.7)  # re-flown
    second, rows2 = _fleet(cluster_client, good, out)
    assert second.exit_code == 0
    assert rows2["sortie_a"]["skipped"] is True
    assert rows2["sortie_c"]["skipped"] is False
    assert rows2["sortie_c"]["sha256"] != rows1["sortie_c"]["sha256"]
    assert rows2["sortie_c"]["a_psi"] == pytest.approx(truth.a_psi, rel=0.02)

    third, rows3 = _fleet(cluster_client, good, out, "--acceptance-radius", "20")
    assert third.exit_code == 0
    assert [r["skipped"] for r in rows3.values()] == [False, False]
