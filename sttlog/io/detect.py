"""Which log format a path holds, from its content (magic bytes), not its name.

Files: MCAP (``\\x89MCAP0\\r\\n``), ROS 1 bag (``#ROSBAG V2.0``), SQLite (``SQLite format 3\\0``:
a rosbag2 .db3), PX4 ULog (``ULog\\x01\\x12\\x35``) and ArduPilot DataFlash (``\\xa3\\x95\\x80``:
the message header 0xA3 0x95 of the first message, an FMT, type 0x80). Folders: rosbag2, by the
``storage_identifier`` of ``metadata.yaml`` (else the files inside).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from sttlog.errors import LogError
from sttlog.io.damage import file_kind, rosbag2_metadata

MCAP, ROS1, DB3, ULOG = "mcap", "ros1", "db3", "ulog"
DATAFLASH = "dataflash"

#: Magic bytes at the start of a file of each format.
MAGIC: dict[str, bytes] = {
    MCAP: b"\x89MCAP0\r\n",
    ROS1: b"#ROSBAG V2.0",
    DB3: b"SQLite format 3\x00",
    ULOG: b"ULog\x01\x12\x35",
    DATAFLASH: b"\xa3\x95\x80",  # message header, then FMT's type: every .bin starts so
}

#: Human names, for messages.
NAMES: dict[str, str] = {
    MCAP: "ROS 2 MCAP", ROS1: "ROS 1 bag (v2.0)", DB3: "ROS 2 sqlite3 bag (.db3)",
    ULOG: "PX4 ULog", DATAFLASH: "ArduPilot DataFlash (.bin)",
}

EXPECTED = ("an MCAP file (starts with \\x89MCAP0), a ROS 1 bag (#ROSBAG V2.0), a rosbag2 "
            "sqlite3 .db3 (SQLite format 3) or folder (metadata.yaml), a PX4 ULog "
            "(ULog\\x01\\x12\\x35) or an ArduPilot DataFlash .bin (\\xa3\\x95\\x80)")


@dataclass(frozen=True)
class Detected:
    """A log's format and where its bytes are.

    ``fmt``: one of ``mcap``, ``ros1``, ``db3``, ``ulog``, ``dataflash``; ``path``: what was given;
    ``how``: how the format was recognised (for ``sttlog info``).
    """

    fmt: str
    path: Path
    how: str

    @property
    def name(self) -> str:
        """Human name of the format."""
        return NAMES[self.fmt]


def sniff(path: Path) -> str | None:
    """The format whose magic bytes start the file ``path`` (None: none of them)."""
    with open(path, "rb") as fh:
        head = fh.read(16)
    return next((f for f, m in MAGIC.items() if head.startswith(m)), None)


def _folder(p: Path) -> Detected:
    meta = p / "metadata.yaml"
    if os.path.lexists(meta):
        info = rosbag2_metadata(p)  # checked: types, keys, no aliases, regular files
        if info.storage == "sqlite3":
            missing = [r for r in info.files if not (p / r).exists()]
            if missing or not info.files:
                raise LogError(f"{p}: rosbag2 storage 'sqlite3' is not supported without its "
                               f"database files: metadata.yaml lists {list(info.files)}, "
                               f"missing {missing}")
            return Detected(DB3, p, "rosbag2 metadata.yaml storage_identifier sqlite3")
        if info.storage == "mcap":
            return Detected(MCAP, p, "rosbag2 metadata.yaml storage_identifier mcap")
        raise LogError(f"{p}: rosbag2 storage {info.storage!r:.60} is not supported; expected "
                       "'mcap' or 'sqlite3'")
    if any(p.glob("*.mcap")):
        return Detected(MCAP, p, "folder of .mcap files")
    if any(p.glob("*.db3")):
        raise LogError(f"{p}: .db3 files without a rosbag2 metadata.yaml; open the .db3 file "
                       "itself, or restore metadata.yaml ('ros2 bag reindex')")
    raise LogError(f"{p}: folder holds no .mcap file and no rosbag2 metadata.yaml; expected "
                   f"{EXPECTED}")


def detect(path: str | os.PathLike[str]) -> Detected:
    """Detect the format of the log at ``path``.

    Raises
    ------
    LogError
        No such path; an empty file; a file of none of the formats (the message names
        what was expected and how the file starts).
    """
    p = Path(path)
    kind = file_kind(p)  # os.stat before any open: a FIFO would block the open forever
    if kind == "a folder":
        return _folder(p)
    if kind is not None:
        raise LogError(f"{p}: is {kind}, not a log file; expected {EXPECTED}")
    try:
        fmt = sniff(p)
    except OSError as err:
        raise LogError(f"{p}: cannot be read ({err.strerror or err})") from err
    if fmt is not None:
        return Detected(fmt, p, f"magic bytes {MAGIC[fmt]!r}")
    size = p.stat().st_size
    if size == 0:
        raise LogError(f"{p}: empty file; expected {EXPECTED}")
    with open(p, "rb") as fh:
        head = fh.read(16)
    hint = ""
    for f, m in MAGIC.items():
        if len(head) < len(m) and m.startswith(head):
            hint = f" (it is only the first {len(head)} bytes of a {NAMES[f]} header: cut short)"
    raise LogError(f"{p}: not a flight log sttlog can read{hint}: it starts with {head!r}; "
                   f"expected {EXPECTED}")
