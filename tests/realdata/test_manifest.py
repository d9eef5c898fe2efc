"""The real-data manifest is complete, and the look-up skips an absent file and fails an
altered one (these run without the real logs)."""

from __future__ import annotations

import hashlib
import re

import pytest

from . import realdata

FIELDS = {"name", "repository", "path", "commit", "licence", "size", "sha256", "checks"}


def test_every_entry_says_where_it_came_from_and_what_it_checks():
    entries = realdata.manifest()
    assert len(entries) >= 30
    for name, e in entries.items():
        assert set(e) == FIELDS, name
        assert re.fullmatch(r"[\w.-]+/[\w.-]+", e["repository"]), name
        assert re.fullmatch(r"[0-9a-f]{40}", e["commit"]), name
        assert re.fullmatch(r"[0-9a-f]{64}", e["sha256"]), name
        assert e["size"] > 0 and e["licence"] and len(e["checks"]) > 20, name
        assert name.endswith(e["path"].split("/")[-1]), name


@pytest.fixture
def fake_root(tmp_path, monkeypatch):
    monkeypatch.setenv(realdata.ENV, str(tmp_path))
    return tmp_path


def test_an_absent_file_skips_with_the_reason(fake_root):
    with pytest.raises(pytest.skip.Exception, match=r"real log pyulog/sample\.ulg from "
                       r"PX4/pyulog not present: set STTLOG_REALDATA or put the files of "
                       r"tests/realdata/manifest\.toml in shared/realdata"):
        realdata.real_file("pyulog/sample.ulg")


def test_an_altered_file_fails(fake_root):
    name = "evo/test/data/tf_example/metadata.yaml"
    path = fake_root / name
    path.parent.mkdir(parents=True)
    path.write_text("rosbag2_bagfile_information: {}\n")
    with pytest.raises(pytest.fail.Exception, match="not the file these tests were written for"):
        realdata.real_file(name)


def test_an_intact_file_is_found(fake_root, monkeypatch):
    name = "pyulog/sample.ulg"
    content = b"ULog stand-in"
    entry = {**realdata.manifest()[name], "sha256": hashlib.sha256(content).hexdigest()}
    monkeypatch.setitem(realdata.manifest(), name, entry)
    (fake_root / "pyulog").mkdir()
    (fake_root / name).write_bytes(content)
    assert realdata.real_file(name) == fake_root / name


def test_the_default_root_is_shared_realdata_beside_the_repository(monkeypatch):
    monkeypatch.delenv(realdata.ENV, raising=False)
    assert realdata.root() == realdata.REPO.parent / "shared" / "realdata"
