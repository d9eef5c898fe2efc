"""Flight logs in: ROS 2 MCAP bags (file or rosbag2 folder), ROS 1 bags, rosbag2 sqlite3
bags, PX4 ULogs and ArduPilot DataFlash .bin logs (format detected from the content by
:func:`sttlog.io.detect.detect`; docs/formats.md) to one aligned FlightLog.

>>> from sttlog.io import read_flightlog
>>> log = read_flightlog("sample_logs/demo.mcap")

The public names are loaded on first use, so that importing a light submodule (for example
``sttlog.atomic``) does not load the MCAP decoders.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from sttlog.io.config import ROLES, ReadConfig, TimeWindow, load_config
    from sttlog.io.families import summarize
    from sttlog.io.reader import LogWarning, decode_topics, read_flightlog
    from sttlog.io.readinfo import Derived, ReadInfo, ReadWarning, WarningKind
    from sttlog.io.summary import ChannelInfo, LogSummary

_WHERE = {
    "ROLES": "config", "ReadConfig": "config", "TimeWindow": "config", "load_config": "config",
    "LogWarning": "reader", "decode_topics": "reader", "read_flightlog": "reader",
    "ChannelInfo": "summary", "LogSummary": "summary", "summarize": "families",
    "Derived": "readinfo", "ReadInfo": "readinfo", "ReadWarning": "readinfo",
    "WarningKind": "readinfo",
}

__all__ = [
    "ROLES",
    "ChannelInfo",
    "Derived",
    "LogSummary",
    "LogWarning",
    "ReadConfig",
    "ReadInfo",
    "ReadWarning",
    "TimeWindow",
    "WarningKind",
    "decode_topics",
    "load_config",
    "read_flightlog",
    "summarize",
]


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        return getattr(importlib.import_module(f"sttlog.io.{_WHERE[name]}"), name)
    raise AttributeError(f"module 'sttlog.io' has no attribute {name!r}")
