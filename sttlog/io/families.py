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
from typing import Protocol, cast

from sttlog.io.columns import FieldRequest, TopicColumns
from sttlog.io.detect import DATAFLASH, DB3, MCAP, ROS1, ULOG, Detected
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
