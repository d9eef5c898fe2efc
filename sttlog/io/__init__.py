"""Flight logs in: ROS 2 MCAP bags (file or rosbag2 folder) to one aligned FlightLog.

>>> from sttlog.io import read_flightlog
>>> log = read_flightlog("sample_logs/demo.mcap")
"""

from sttlog.io.config import ROLES, ReadConfig, load_config
from sttlog.io.reader import LogWarning, decode_topics, read_flightlog
from sttlog.io.summary import ChannelInfo, LogSummary, summarize

__all__ = [
    "ROLES",
    "ChannelInfo",
    "LogSummary",
    "LogWarning",
    "ReadConfig",
    "decode_topics",
    "load_config",
    "read_flightlog",
    "summarize",
]
