"""Where a log's bytes are: one .mcap file, or a rosbag2 folder of split .mcap files."""

from __future__ import annotations

import os
from pathlib import Path

from sttlog.errors import LogError
from sttlog.io.damage import file_kind, rosbag2_metadata
from sttlog.io.detect import MAGIC, MCAP

MCAP_MAGIC = MAGIC[MCAP]


def resolve_files(path: str | os.PathLike[str]) -> tuple[Path, ...]:
    """The .mcap files of a log, in recording order.

    Parameters
    ----------
    path : path-like
        A ``.mcap`` file, or a rosbag2 folder: ``metadata.yaml`` lists the split files in
        order (``rosbag2_bagfile_information.relative_file_paths``); without it, the folder's
        ``*.mcap`` files sorted by name.

    Raises
    ------
    LogError
        If the path does not exist, is not MCAP, or the folder holds no .mcap file.
    """
    p = Path(path)
    kind = file_kind(p)
    if kind is None:
        with open(p, "rb") as fh:
            head = fh.read(len(MCAP_MAGIC))
        if head != MCAP_MAGIC:
            hint = " (a ROS 1 bag or a rosbag2 sqlite3 .db3? convert it to MCAP)" \
                if p.suffix in (".bag", ".db3") else ""
            raise LogError(f"{p}: not an MCAP file{hint}")
        return (p,)
    if kind != "a folder":
        raise LogError(f"{p}: is {kind}, not an MCAP file or a rosbag2 folder")
    if os.path.lexists(p / "metadata.yaml"):
        info = rosbag2_metadata(p)  # checked: types, keys, no aliases, regular files
        if info.storage != "mcap":
            raise LogError(f"{p}: rosbag2 storage {info.storage!r:.60} is not supported; "
                           "record with 'ros2 bag record -s mcap' or convert the bag to MCAP")
        files = [p / r for r in info.files]
        missing = [str(f) for f in files if not f.exists()]
        if missing:
            raise LogError(f"{p}: metadata.yaml lists files that are missing: {missing}")
        if not files:
            raise LogError(f"{p / 'metadata.yaml'}: lists no files")
        return tuple(files)
    files = sorted(f for f in p.glob("*.mcap") if file_kind(f) is None)
    if not files:
        raise LogError(f"{p}: folder holds no .mcap file and no rosbag2 metadata.yaml")
    return tuple(files)


def ends_with_magic(path: Path) -> bool:
    """Whether the file ends with the MCAP magic (False: cut short while recording)."""
    size = path.stat().st_size
    if size < 2 * len(MCAP_MAGIC):
        return False
    with open(path, "rb") as fh:
        fh.seek(size - len(MCAP_MAGIC))
        return fh.read() == MCAP_MAGIC
