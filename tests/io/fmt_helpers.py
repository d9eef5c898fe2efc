"""Shared bits of the format tests (imported by name, as tests/io/mcap_bags.py is)."""

from __future__ import annotations

from pathlib import Path

from sttlog.io.config import ReadConfig

#: The ULog stores the servo control; this scale (rad at control = 1) reads it back.
SCALE = 0.35
ULOG_CFG = ReadConfig(rudder_scale=SCALE)


def db3_file(folder: Path) -> Path:
    """The one .db3 file of a rosbag2 sqlite3 folder."""
    (f,) = sorted(Path(folder).glob("*.db3"))
    return f
