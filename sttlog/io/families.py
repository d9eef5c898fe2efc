"""The source families in one explicit table: each detected format -> the module that
summarizes and decodes it.

A family module (``sttlog/io/<family>/source.py``) provides two functions,
``summarize(det) -> LogSummary`` (with typed ``warnings``: cut short, damaged) and
``decode(summary, requests, schemas, engine) -> (topic -> TopicColumns, notes)`` (text, or
typed warnings). Modules are imported on first use, so that reading a ULog
never loads the MCAP decoders. A new format: its magic in :mod:`sttlog.io.detect`, a family
module, a row here (docs/architecture.md).
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import Protocol, cast

from sttlog.errors import LogError
from sttlog.io.columns import FieldRequest, TopicColumns
from sttlog.io.damage import boundary
from sttlog.io.detect import DATAFLASH, DB3, MCAP, ROS1, ULOG, Detected, detect
from sttlog.io.readinfo import DecodeNote
from sttlog.io.summary import LogSummary


class SourceFamily(Protocol):
    """What a family module provides."""

    def summarize(self, det: Detected, type_paths: Sequence[str | os.PathLike[str]] = ()
                  ) -> LogSummary:
        """Topics, types, counts and span of a detected log (``type_paths``: folders of
        message definitions, for bags that store none)."""
        ...

    def decode(self, summary: LogSummary, requests: Mapping[str, FieldRequest],
               schemas: Mapping[str, str], engine: str
               ) -> tuple[dict[str, TopicColumns], Sequence[DecodeNote]]:
        """The requested fields of the requested topics, and notes on how they were read
        (a :class:`~sttlog.io.readinfo.ReadWarning` among them is also raised as a warning:
        a decoder that stopped early)."""
        ...


#: format -> (family module, decoder name for FlightLog records; None: the MCAP engine chosen)
FAMILIES: dict[str, tuple[str, str | None]] = {
    MCAP: ("sttlog.io.mcap.source", None),
    ROS1: ("sttlog.io.rosbag.source", "rosbags"),
    DB3: ("sttlog.io.rosbag.source", "rosbags"),
    ULOG: ("sttlog.io.ulog.source", "pyulog"),
    DATAFLASH: ("sttlog.io.dataflash.source", "pymavlink"),
}


def family(fmt: str) -> SourceFamily:
    """The family module that reads format ``fmt`` (imported now if it was not)."""
    return cast(SourceFamily, importlib.import_module(FAMILIES[fmt][0]))


def decoder_name(fmt: str, engine: str) -> str:
    """The decoder that reads ``fmt``: the chosen MCAP engine, else the family's library."""
    return FAMILIES[fmt][1] or engine


def summarize(path: str | os.PathLike[str],
              type_paths: Sequence[str | os.PathLike[str]] = ()) -> LogSummary:
    """Summarize a log of any supported format, detected from its content.

    MCAP file or rosbag2 MCAP folder (:func:`sttlog.io.mcap.files.resolve_files`), ROS 1
    bag, rosbag2 sqlite3 (.db3 file or folder), PX4 ULog, ArduPilot DataFlash.
    ``type_paths``: folders of .msg/.idl definitions for a bag that stores none (``[types]
    paths``). Only the family's summary code is loaded (not the decoders, nor pandas):
    ``sttlog info`` starts fast.

    Raises
    ------
    LogError
        Unsupported or unreadable format (names what was expected), damaged file.
    """
    det = detect(path)
    with boundary(det.path, det.name, det.fmt, "reading its summary"):
        s = family(det.fmt).summarize(det, tuple(type_paths))
    if s.message_count == 0 and s.truncated:
        raise LogError(f"{path}: a {det.name} with no complete message (damaged or cut short "
                       f"near its start); notes: {'; '.join(s.notes) or 'none'}")
    return replace(s, fmt=det.fmt, detected=det.how)
