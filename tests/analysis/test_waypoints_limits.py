"""A waypoints file is checked before it is parsed: kind, size, encoding, count and range;
an error names the file and, for a bad row, its line."""

from __future__ import annotations

import os

import pytest

from sttlog.analysis.waypoints import read_waypoints
from sttlog.errors import InputError
from sttlog.inputs import MAX_WAYPOINTS, WAYPOINTS_BYTES


def _err(path) -> str:
    with pytest.raises(InputError) as err:
        read_waypoints(path)
    msg = str(err.value)
    assert "\n" not in msg and str(path.name) in msg
    return msg


def test_a_million_waypoints_are_refused_by_size_before_they_are_parsed(tmp_path):
    p = tmp_path / "wp.csv"
    with p.open("w") as fh:
        fh.write("north,east\n")
        fh.writelines(f"{i},{i}\n" for i in range(1_000_000))
    assert p.stat().st_size > WAYPOINTS_BYTES
    assert f"at most {WAYPOINTS_BYTES:,} are read" in _err(p)


def test_more_waypoints_than_a_mission_has_are_refused_by_count(tmp_path):
    p = tmp_path / "wp.csv"
    p.write_text("north,east\n" + "".join(f"{i},0\n" for i in range(MAX_WAYPOINTS + 1)))
    assert f"at most {MAX_WAYPOINTS:,} are planned" in _err(p)
    q = tmp_path / "wp.toml"
    q.write_text('frame = "ned"\npoints = [' + ",".join(["[1, 2]"] * (MAX_WAYPOINTS + 1))
                 + "]\n")
    assert f"at most {MAX_WAYPOINTS:,} are planned" in _err(q)


@pytest.mark.parametrize("name, body, says", [
    ("bin.csv", b"north,east\n\xff\xfe\x00\x01", "is not UTF-8 text"),
    ("row.csv", b"north,east\n1,2\n3,x\n", "line 3: every row needs two numbers"),
    ("far.csv", b"north,east\n1,2\n3,1e17\n", "waypoint 2 is 1e+17 m from the origin"),
    ("field.csv", b'north,east\n"' + b"a" * 200_000 + b'",1\n', "line 2: not CSV"),
    ("deep.toml", b'frame = "ned"\npoints = ' + b"[" * 1000 + b"]" * 1000 + b"\n",
     "nested too deeply"),
    ("bool.toml", b'frame = "ned"\npoints = [[true, 1], [2, 3]]\n', "number pairs"),
    ("bad.toml", b'frame = "ned"\npoints = [[1, 2]\n', "not valid TOML"),
])
def test_bad_waypoints_files_are_one_line(tmp_path, name, body, says):
    p = tmp_path / name
    p.write_bytes(body)
    assert says in _err(p)


def test_a_folder_or_a_fifo_is_refused_before_any_read(tmp_path):
    d = tmp_path / "wp.csv"
    d.mkdir()
    assert "is a folder" in _err(d)
    f = tmp_path / "pipe.csv"
    os.mkfifo(f)
    assert "not a regular file" in _err(f)  # a plain open would wait for a writer forever


def test_good_files_still_read(tmp_path):
    p = tmp_path / "wp.csv"
    p.write_text("east,north\n10,0\n20,5\n\n")
    assert read_waypoints(p).tolist() == [[0.0, 10.0], [5.0, 20.0]]
