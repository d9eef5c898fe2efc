"""Where a log's bytes are: one .mcap file, or a rosbag2 folder of split .mcap files."""

from __future__ import annotations

import os
from pathlib import Path

import yaml

from sttlog.errors import LogError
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
    if not p.exists():
        raise LogError(f"{p}: no such file or folder")
    if p.is_file():
        with open(p, "rb") as fh:
            head = fh.read(len(MCAP_MAGIC))
        if head != MCAP_MAGIC:
            hint = " (a ROS 1 bag or a rosbag2 sqlite3 .db3? convert it to MCAP)" \
                if p.suffix in (".bag", ".db3") else ""
            raise LogError(f"{p}: not an MCAP file{hint}")
        return (p,)
    meta = p / "metadata.yaml"
    if meta.is_file():
        try:
            doc = yaml.safe_load(meta.read_text())
            info = doc["rosbag2_bagfile_information"]
            storage = info.get("storage_identifier", "mcap")
            rel = info.get("relative_file_paths") or [f["path"] for f in info.get("files", [])]
        except (yaml.YAMLError, KeyError, TypeError, AttributeError) as err:
            raise LogError(f"{meta}: not a rosbag2 metadata file ({err})") from err
        if storage != "mcap":
            raise LogError(f"{p}: rosbag2 storage {storage!r} is not supported; record with "
                           "'ros2 bag record -s mcap' or convert the bag to MCAP")
        files = [p / r for r in rel]
        missing = [str(f) for f in files if not f.is_file()]
        if missing:
            raise LogError(f"{p}: metadata.yaml lists files that are missing: {missing}")
        if not files:
            raise LogError(f"{meta}: lists no files")
        return tuple(files)
    files = sorted(p.glob("*.mcap"))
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
