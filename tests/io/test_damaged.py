"""Damaged and cut-short logs of every format: a clear one-line error, or the complete part
with a warning; never a traceback (library and `sttlog info`)."""

from __future__ import annotations

import random
import warnings

import numpy as np
import pytest
from fmt_helpers import ULOG_CFG, db3_file
from typer.testing import CliRunner

from sttlog.cli import app
from sttlog.errors import LogError
from sttlog.io import LogWarning, read_flightlog

runner = CliRunner()


def _junk(data: bytes, n: int = 2000, at: float = 0.5) -> bytes:
    r = random.Random(1)
    k = int(len(data) * at)
    return data[:k] + bytes(r.randrange(256) for _ in range(n)) + data[k + n:]


def _cut(data: bytes, frac: float) -> bytes:
    return data[: int(len(data) * frac)]


def _bytes(written, fmt: str) -> bytes:
    p = written[fmt]
    return (db3_file(p) if fmt == "db3" else p).read_bytes()


def _info_fails_in_one_line(path) -> str:
    res = runner.invoke(app, ["info", str(path)])
    assert res.exit_code == 2, res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sttlog: error: "), res.output
    assert "Traceback" not in res.output
    return lines[0]


# ------------------------------------------------------------ clear errors
ERRORS = [
    # (format, how to damage, file name, what the message must say)
    ("mcap", lambda b: b[:8] + bytes(3000), "bad.mcap", r"no complete message"),
    ("mcap", lambda b: _junk(b, at=0.1), "junk.mcap", r"damaged"),
    ("bag", lambda b: b[:13] + bytes(4096) + b[4109:], "bad.bag", r"ROS 1 bag .*cannot read"),
    ("bag", lambda b: _cut(b, 0.0002), "head.bag", r"ROS 1 bag .*no index.*found none"),
    ("db3", lambda b: _cut(b, 0.5), "cut.db3", r"sqlite3 bag .*malformed.*cut short"),
    ("db3", lambda b: b[:16] + bytes(5000), "junk.db3", r"sqlite3 bag .*not a database"),
    ("ulg", lambda b: _cut(b, 0.0006), "defs.ulg", r"PX4 ULog with no logged data \(cut short"),
    ("ulg", lambda b: b[:10], "hdr.ulg", r"PX4 ULog whose definitions cannot be parsed"),
]


@pytest.mark.parametrize(("fmt", "damage", "name", "says"), ERRORS,
                         ids=[e[2] for e in ERRORS])
def test_damaged_file_is_a_clear_error(written, tmp_path, fmt, damage, name, says):
    p = tmp_path / name
    p.write_bytes(damage(_bytes(written, fmt)))
    with pytest.raises(LogError, match=says):
        read_flightlog(p, config=ULOG_CFG)
    line = _info_fails_in_one_line(p)
    assert p.name in line


@pytest.mark.parametrize(("name", "data", "says"), [
    ("random.mcap", bytes(range(200, 256)) * 9, r"not a flight log .*expected an MCAP file"),
    ("empty.bag", b"", r"empty file; expected .*ROS 1 bag .*PX4 ULog"),
    ("short.ulg", b"ULog\x01", r"first 5 bytes of a PX4 ULog header: cut short"),
])
def test_unknown_format_names_what_was_expected(tmp_path, name, data, says):
    p = tmp_path / name
    p.write_bytes(data)
    with pytest.raises(LogError, match=says):
        read_flightlog(p)
    _info_fails_in_one_line(p)


# ---------------------------------------------- the complete part, with a warning
@pytest.mark.parametrize("fmt", ["mcap", "bag", "ulg"])
def test_cut_short_loads_the_complete_part_with_a_warning(written, logs, tmp_path, fmt):
    suffix = {"mcap": ".mcap", "bag": ".bag", "ulg": ".ulg"}[fmt]
    p = tmp_path / f"cut{suffix}"
    p.write_bytes(_cut(_bytes(written, fmt), 0.6))
    with pytest.warns(LogWarning, match="cut short"):
        log = read_flightlog(p, config=ULOG_CFG if fmt == "ulg" else None)
    full = logs[fmt].table
    n = len(log.table)
    # about 60 % of the flight survives (the wind and waypoints are written early)
    assert 0.45 * len(full) < n < 0.75 * len(full)
    # and what was loaded is the same flight, row for row
    for c in ("x", "y", "psi", "delta_r"):
        assert log.table[c].iloc[: n - 3].to_numpy() == pytest.approx(
            full[c].iloc[: n - 3].to_numpy(), abs=1e-9)
    res = runner.invoke(app, ["info", str(p)])
    assert res.exit_code == 0 and "cut short" in res.output


def test_damaged_ulog_is_resynced_with_a_warning(written, logs, tmp_path):
    p = tmp_path / "junk.ulg"
    p.write_bytes(_junk(_bytes(written, "ulg")))
    with pytest.warns(LogWarning, match="damaged bytes found and skipped"):
        log = read_flightlog(p, config=ULOG_CFG)
    assert len(log.table) == len(logs["ulg"].table)
    # the rows away from the damaged bytes are those of the intact file
    # (a row in the gap is interpolated, or NaN where the gap is longer than max_gap_s)
    diff = log.table["x"].sub(logs["ulg"].table["x"]).abs()
    off = (diff > 1e-9) | diff.isna()
    assert 0 < int(off.sum()) < 0.02 * len(log.table)


def test_damaged_ros1_chunk_keeps_the_messages_before_it(written, tmp_path):
    p = tmp_path / "junk.bag"
    p.write_bytes(_junk(_bytes(written, "bag")))
    with warnings.catch_warnings(record=True) as got:
        warnings.simplefilter("always")
        log = read_flightlog(p)
    assert any("rosbags stopped at" in str(w.message) for w in got)
    assert 0 < len(log.table) < 2001


@pytest.mark.parametrize("compression", ["lz4", "bz2"])
def test_compressed_ros1_bags_and_their_cut_short_part(flight, logs, tmp_path, compression):
    from sttlog.sim import write_bag

    p = write_bag(flight, tmp_path / f"z_{compression}.bag", compression=compression,
                  truth_json=False)
    log = read_flightlog(p)
    assert log.read.role("pose").decoder == "rosbags (vectorised)"
    assert float((log.table - logs["mcap"].table).abs().max().max()) == 0.0
    cut = tmp_path / f"cut_{compression}.bag"
    cut.write_bytes(_cut(p.read_bytes(), 0.6))
    # the complete chunks (lz4: also the finished blocks of the cut one) load, with a warning
    with pytest.warns(LogWarning, match="cut short or unindexed"):
        part = read_flightlog(cut)
    assert 0.2 * len(log.table) < len(part.table) < 0.8 * len(log.table)
    n = len(part.table) - 3
    np.testing.assert_array_equal(part.table["x"][:n], log.table["x"][:n])
