"""Which message definitions a rosbag2 sqlite3 bag is read with.

A bag recorded by Iron or later stores every definition (the ``message_definitions`` table);
one recorded by Foxy, Galactic or Humble stores none. For the types without a stored
definition, the recorded distro is looked up (metadata.yaml ``ros_distro``, version 8 on;
else the ``schema`` table of the .db3, which Humble writes) and the definitions are resolved
by :func:`sttlog.io.ros.typestore.resolve` (that distro's typestore, the user's folders,
the definitions shipped with sttlog). ROS 1 bags always carry their definitions.
"""

from __future__ import annotations

import os
import sqlite3
from collections.abc import Sequence
from pathlib import Path

from sttlog.errors import LogError
from sttlog.io.damage import rosbag2_metadata
from sttlog.io.detect import ROS1
from sttlog.io.ros.typestore import TypeResolution, resolve, stored


def recorded_distro(path: Path) -> tuple[str | None, str]:
    """(ROS distro that recorded the bag, where that was read), or (None, "")."""
    folder = path if path.is_dir() else None
    meta = folder / "metadata.yaml" if folder is not None else None
    if meta is not None and meta.is_file() and folder is not None:
        try:
            distro = rosbag2_metadata(folder).distro or ""
        except LogError:
            distro = ""
        if distro:
            return distro, "metadata.yaml"
    dbs = sorted(folder.glob("*.db3")) if folder is not None else [path]
    for db in dbs:
        try:
            con = sqlite3.connect(f"file:{db.resolve()}?mode=ro&immutable=1", uri=True)
            try:
                row = con.execute("SELECT ros_distro FROM schema").fetchone()
            finally:
                con.close()
        except sqlite3.Error:  # no schema table (before Humble 0.15.4), or not readable
            continue
        if row and row[0]:
            return str(row[0]), "the .db3 schema table"
    return None, ""


def _db3_types(db: Path) -> tuple[set[str], set[str]] | None:
    """(types of the topics, types with a stored definition) of one .db3; None if the file
    cannot be read as a rosbag2 database."""
    try:
        con = sqlite3.connect(f"file:{db.resolve()}?mode=ro&immutable=1", uri=True)
        try:
            types = {r[0] for r in con.execute("SELECT type FROM topics")}
            tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE "
                                                "type = 'table'")}
            defined = ({r[0] for r in con.execute(
                "SELECT topic_type FROM message_definitions WHERE "
                "encoded_message_definition != ''")}
                if "message_definitions" in tables else set())
        finally:
            con.close()
    except sqlite3.Error:
        return None
    return types, defined


def bag_types(path: Path, fmt: str, user_paths: Sequence[str | os.PathLike[str]] = ()
              ) -> TypeResolution:
    """The definitions to read the bag at ``path`` (a rosbag2 folder or a .db3) with.

    The topics' types and the stored definitions are read from the .db3 tables directly
    (cheap; rosbags' reader parses every topic's QoS YAML). A bag that cannot be read here
    gives "stored in the bag": rosbags' reader then says what is wrong with it.
    """
    if fmt == ROS1:
        return stored(())
    dbs = sorted(path.glob("*.db3")) if path.is_dir() else [path]
    types: set[str] = set()
    defined: set[str] = set()
    for db in dbs:
        got = _db3_types(db)
        if got is None:
            return stored(())
        types |= got[0]
        defined |= got[1]
    missing = sorted(types - defined)
    if not missing:
        return stored(types)
    distro, where = recorded_distro(path)
    return resolve(missing, distro, where, user_paths)
