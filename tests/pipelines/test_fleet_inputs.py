"""Which logs a run takes, their output folders, content hashes, rows and exit status."""

from __future__ import annotations

import hashlib

import pytest

from pipelines.fleet import exit_status
from pipelines.fleet_inputs import content_hash, expand_logs, output_names
from pipelines.fleet_row import CSV_FIELDS, FleetRow, failed_row, fleet_csv
from sttlog.errors import InputError

META = ("rosbag2_bagfile_information:\n  storage_identifier: mcap\n"
        "  relative_file_paths: [bag_0.mcap, bag_1.mcap]\n")


@pytest.fixture
def tree(tmp_path):
    (tmp_path / "b.mcap").write_bytes(b"B")
    (tmp_path / "a.mcap").write_bytes(b"A")
    (tmp_path / "a.truth.json").write_text("{}")
    (tmp_path / "c.bag").write_bytes(b"#ROSBAG V2.0\n")
    (tmp_path / "d.bin").write_bytes(b"ULog\x01\x12\x35\x01")  # a ULog by its bytes
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "metadata.yaml").write_text(META)
    (bag / "bag_0.mcap").write_bytes(b"part0")
    (bag / "bag_1.mcap").write_bytes(b"part1")
    return tmp_path


def test_globs_are_expanded_sorted_deduplicated_and_keep_only_logs(tree):
    got = expand_logs([str(tree / "*"), str(tree / "a.mcap"), str(tree / "b*")])
    assert got == (tree / "a.mcap", tree / "b.mcap", tree / "bag", tree / "c.bag",
                   tree / "d.bin")


def test_a_glob_without_logs_or_a_missing_path_is_an_error_naming_it(tree):
    with pytest.raises(InputError, match=r"'.*\*\.json' matches no log"):
        expand_logs([str(tree / "*.mcap"), str(tree / "*.json")])
    with pytest.raises(InputError, match=r"log .*nope\.mcap not found"):
        expand_logs([str(tree / "nope.mcap")])
    with pytest.raises(InputError, match="no logs given"):
        expand_logs([])


def test_output_names_are_unique_and_stable(tmp_path):
    paths = (tmp_path / "d1" / "flight.mcap", tmp_path / "d2" / "flight.mcap",
             tmp_path / "other.mcap")
    names = output_names(paths)
    assert names[2] == "other"
    assert names[0] != names[1] and all(n.startswith("flight-") for n in names[:2])
    assert output_names((paths[0], tmp_path / "d3" / "flight.mcap"))[0] == names[0]


def test_content_hash_follows_the_bytes_of_every_split_file_only(tree):
    bag = tree / "bag"
    h0 = content_hash(bag)
    (bag / "notes.txt").write_text("not part of the bag")
    assert content_hash(bag) == h0
    (bag / "bag_1.mcap").write_bytes(b"part1!")
    assert content_hash(bag) != h0
    assert content_hash(tree / "a.mcap") == hashlib.sha256(b"A").hexdigest()  # = sha256sum


def test_rows_round_trip_and_the_exit_status_counts_failures():
    ok = FleetRow(name="f", path="/f.mcap", sha256="0" * 64, status="ok", a_psi=1.2,
                  n_legs=3, time_lost_legs_s=(0.1, 0.2), warnings=("w",))
    assert FleetRow.from_json(ok.to_json()) == ok
    bad = failed_row("g", "/g.mcap", None, "not an MCAP file")
    assert exit_status([ok]) == 0 and exit_status([ok, bad]) == 1
    assert exit_status([ok.as_skipped()]) == 0
    lines = fleet_csv([ok, bad]).splitlines()
    assert lines[0].split(",") == list(CSV_FIELDS)
    assert lines[2].startswith("g,/g.mcap,,failed,not an MCAP file,False,")
