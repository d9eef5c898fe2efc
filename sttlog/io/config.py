"""How to read a log: topic choices, deflection scaling, frames and time base (TOML file).

Example ``sttlog.toml`` (every key optional)::

    [topics]            # pick the topic of a role (same as --pose-topic etc.)
    pose = "/odom"
    velocity = "/vel"
    wind = "/wind"
    rudder = "/rudder"
    airspeed = "/airspeed"
    waypoints = "/mission"

    home = "/mavros/home_position/home"       # geo reference of a lat/lon mission
    global = "/mavros/global_position/global" # (MAVROS: home, else NavSatFix + pose)
    yaw_rate = "/mavros/imu/data"             # sensor_msgs/Imu, where the pose has no rate

    [rudder]
    joint = "rudder_joint"   # sensor_msgs/JointState: which joint is the surface
    servo_index = 3          # array types (ActuatorServos control[], RCOut channels[],
                             # ActuatorControl controls[], Float64MultiArray data[]): the
                             # element that is the surface; ArduPilot: 0-based output
                             # (3 = SERVO4, RCOU C4)
    servo_function = 21      # ArduPilot: the SERVOn_FUNCTION of the surface (21 rudder)
    full_throw = 0.35        # rad at normalized +1 (PWM and normalized commands: one
                             # mapping, sttlog.io.surface)
    pwm_min = 1100           # PWM topics (MAVROS rc/out): the servo's range, us
    pwm_max = 1900
    pwm_trim = 1500
    reversed = false         # the servo's reversed flag (SERVOn_REVERSED)
    scale = 0.35             # rad per unit of the topic's value (other types)
    offset = 0.0             # rad added after scaling

    [types]
    paths = ["msgs/"]        # folders of .msg/.idl files for custom packages, used where a
                             # bag stores no definitions (relative to this file)

    [frames]
    world = "auto"           # ROS world frame: "auto" (ENU unless frame_id ends in _ned),
                             # "enu" or "ned"

    [timebase]
    rate_hz = 50.0           # uniform table rate; default: the pose topic's median rate
    max_gap_s = 0.5          # a gap longer than this (or 2.5 sample periods) stays NaN
    clock = "auto"           # "auto": header stamps where present, else log time; "log"

    [window]                 # read a part of the log only (TimeWindow)
    start = 300.0            # s from the log's start (its first message), or a UTC time:
    end = 2024-03-18T14:59:20Z   # TOML date-times (or strings) with Z / an offset
"""

from __future__ import annotations

import datetime as dt
import math
import os
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sttlog.errors import InputError

if TYPE_CHECKING:
    from sttlog.io.readinfo import WindowInfo
    from sttlog.io.summary import LogSummary
    from sttlog.io.surface import SurfaceMapping

ROLES: tuple[str, ...] = ("pose", "velocity", "wind", "rudder", "airspeed", "waypoints")
#: Roles that only serve another: the geo reference of a latitude/longitude mission (home
#: position; a NavSatFix paired with the pose) and a yaw rate where the pose has none.
AUX_ROLES: tuple[str, ...] = ("home", "global", "yaw_rate")

#: A bound of a :class:`TimeWindow`: seconds from the log's start, or a UTC time.
Bound = float | dt.datetime


@dataclass(frozen=True)
class TimeWindow:
    """The part of a log to read: from ``start`` to ``end`` (both included).

    Each bound is seconds from the log's start (its first message, the start ``sttlog
    info`` shows) or a UTC time (a ``datetime`` with a time zone); None is the log's start
    or end. A UTC time needs a log whose clock has a UTC reference: ROS logs are on Unix
    time; a PX4 ULog or an ArduPilot DataFlash log needs GPS time in it. Whether the window
    lies inside the log is checked when it is read (:func:`sttlog.io.read_flightlog`).
    """

    start: Bound | None = None
    end: Bound | None = None

    def __post_init__(self) -> None:
        for name in ("start", "end"):
            v = getattr(self, name)
            if v is None:
                continue
            if isinstance(v, dt.datetime):
                if v.utcoffset() is None:
                    raise InputError(f"window {name} {v.isoformat()} has no time zone: give "
                                     "it in UTC, e.g. 2024-03-18T14:49:20Z")
                continue
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise InputError(f"window {name} must be seconds from the log's start or a "
                                 f"UTC time, got {v!r}")
            if v < 0:
                raise InputError(f"window {name} must be >= 0 s from the log's start, got {v}")
            if v > 1e9:  # sttlog.inputs.WINDOW_S: keeps the bound's ns within int64
                raise InputError(f"window {name} must be at most 1e9 s (31 years) from the "
                                 f"log's start, got {v}")
            object.__setattr__(self, name, float(v))
        if self.start is None and self.end is None:
            raise InputError("a time window needs a start, an end or both")
        a, b = self.start, self.end
        if (isinstance(a, float) and isinstance(b, float)) or (
                isinstance(a, dt.datetime) and isinstance(b, dt.datetime)):
            if not a < b:  # type: ignore[operator]
                raise InputError(f"window start ({self.text(a)}) must be before its end "
                                 f"({self.text(b)})")

    @staticmethod
    def bound(value: str | float | dt.datetime | None, name: str = "bound") -> Bound | None:
        """A bound from text (``"300"``, ``"2024-03-18T14:49:20Z"``), a number or a
        datetime (what TOML gives); None stays None."""
        if value is None or isinstance(value, dt.datetime | int | float):
            return value
        if isinstance(value, dt.date):
            raise InputError(f"window {name} {value} is a date: give a time, e.g. "
                             f"{value}T14:49:20Z")
        if not isinstance(value, str):
            raise InputError(f"window {name} must be seconds or an ISO 8601 UTC time, got "
                             f"{value!r}")
        text = value.strip()
        try:
            return float(text)
        except ValueError:
            pass
        try:
            t = dt.datetime.fromisoformat(text)
        except ValueError:
            raise InputError(f"window {name} {value!r} is neither seconds from the log's start "
                             "nor an ISO 8601 UTC time such as 2024-03-18T14:49:20Z") from None
        if t.utcoffset() is None:
            raise InputError(f"window {name} {value!r} has no time zone: end it with Z (UTC) "
                             "or an offset such as +01:00")
        return t

    @classmethod
    def parse(cls, start: str | float | dt.datetime | None,
              end: str | float | dt.datetime | None) -> TimeWindow | None:
        """The window of two bounds given as text or values (None when both are None)."""
        if start is None and end is None:
            return None
        return cls(cls.bound(start, "start"), cls.bound(end, "end"))

    @staticmethod
    def text(v: Bound | None) -> str:
        """A bound as the user writes it."""
        if v is None:
            return "-"
        if isinstance(v, dt.datetime):
            return v.astimezone(dt.UTC).isoformat().replace("+00:00", "Z")
        return f"{v:g} s"

    def __str__(self) -> str:
        a = self.text(self.start) if self.start is not None else "the start"
        b = self.text(self.end) if self.end is not None else "the end"
        return f"{a} to {b}"

    def resolve(self, summary: LogSummary) -> WindowInfo:
        """The window on the log's clock, checked to lie inside the log.

        Raises
        ------
        LogError
            The window is not inside the log (says the log's span), or a UTC time is given
            for a log on a boot clock without a UTC reference.
        """
        from sttlog.errors import LogError
        from sttlog.io.readinfo import WindowInfo

        lo, hi = summary.start_ns, summary.end_ns
        offset = utc_offset_ns(summary)
        name = summary.files[0].name if summary.files else "the log"

        def utc(ns: int) -> str | None:
            if offset is None:
                return None
            t = dt.datetime.fromtimestamp((ns + offset) // 1000 / 1e6, tz=dt.UTC)
            return t.isoformat(timespec="milliseconds").replace("+00:00", "Z")

        span = f"0 to {(hi - lo) / 1e9:.3f} s" + (f" ({utc(lo)} to {utc(hi)})" if offset
                                                   is not None else "")

        def ns(v: Bound | None, default: int, which: str) -> int:
            if v is None:
                return default
            if isinstance(v, dt.datetime):
                if offset is None:
                    raise LogError(
                        f"{name}: its clock is time since boot and it has no UTC reference "
                        f"(no GPS time in the log), so the window {which} cannot be a UTC "
                        f"time; give it in seconds from the log's start ({span})")
                us = (v - dt.datetime(1970, 1, 1, tzinfo=dt.UTC)) // dt.timedelta(
                    microseconds=1)
                return us * 1000 - offset
            return lo + round(v * 1e9)

        a, b = ns(self.start, lo, "start"), ns(self.end, hi, "end")
        if a < lo or a >= hi or b > hi or b <= lo:
            raise LogError(f"{name}: the window {self} is not inside the log, which spans "
                           f"{span} from its first message")
        if not a < b:
            raise LogError(f"{name}: the window {self} ends before it starts")
        return WindowInfo(asked=str(self), start_ns=a, end_ns=b, log_start_ns=lo,
                          log_end_ns=hi, utc_start=utc(a), utc_end=utc(b))


def utc_offset_ns(summary: LogSummary) -> int | None:
    """Add this to a log time (ns) of ``summary``'s log to get Unix time (UTC), ns.

    ROS logs (MCAP, bags) are on Unix time: 0. A PX4 ULog or ArduPilot DataFlash log is on
    time since boot: the GPS-derived UTC reference of its summary (``extra["utc"]``, a ULog
    ``UtcReference``; ``extra["boot"]``, a DataFlash ``BootClock``), None without one.
    """
    from sttlog.io.detect import DATAFLASH, ULOG

    if summary.fmt not in (ULOG, DATAFLASH):
        return 0
    ref = summary.extra.get("utc")
    if ref is not None and getattr(ref, "offset_us", None) is not None:
        return int(ref.offset_us) * 1000
    boot = summary.extra.get("boot")
    if boot is not None and getattr(boot, "boot_unix_s", None) is not None:
        return round(float(boot.boot_unix_s) * 1e9)
    return None


@dataclass(frozen=True)
class ReadConfig:
    """Options of :func:`sttlog.io.read_flightlog` (see the module docstring for the TOML)."""

    topics: dict[str, str] = field(default_factory=dict)
    rudder_joint: str | None = None
    servo_index: int | None = None
    servo_function: int | None = None
    rudder_scale: float | None = None
    rudder_offset: float = 0.0
    full_throw: float | None = None
    pwm_min: float | None = None
    pwm_max: float | None = None
    pwm_trim: float | None = None
    servo_reversed: bool = False
    type_paths: tuple[str, ...] = ()
    world_frame: str = "auto"
    rate_hz: float | None = None
    max_gap_s: float = 0.5
    clock: str = "auto"
    required: tuple[str, ...] = ("pose", "rudder")
    #: The rudder's mapping to rad as the log's own parameters give it (a PX4 ULog's PWM
    #: range): set by the source family's defaults, never from TOML (sttlog.io.surface).
    surface: SurfaceMapping | None = None
    #: Read this part of the log only (None: all of it).
    window: TimeWindow | None = None

    def __post_init__(self) -> None:
        bad = sorted(set(self.topics) - set(ROLES) - set(AUX_ROLES))
        if bad:
            raise InputError(f"unknown role(s) {bad} in topics; roles are "
                             f"{list(ROLES + AUX_ROLES)}")
        for r, t in self.topics.items():
            if not isinstance(t, str) or not t:
                raise InputError(f"topic for role {r!r} must be a non-empty string, got {t!r}")
        if self.world_frame not in ("auto", "enu", "ned"):
            raise InputError(f"frames.world must be auto, enu or ned, got {self.world_frame!r}",
                             setting="frames.world")
        if self.clock not in ("auto", "log"):
            raise InputError(f"timebase.clock must be auto or log, got {self.clock!r}",
                             setting="timebase.clock")
        from sttlog import inputs as lim

        def num(key: str, attr: str, limit: lim.Limit) -> None:
            v = getattr(self, attr)
            if v is not None:
                lim.number(key, v, limit)

        def text(key: str, attr: str) -> None:
            v = getattr(self, attr)
            if v is not None and (not isinstance(v, str) or not v):
                raise InputError(f"{key} must be a non-empty string, got {v!r}", setting=key)

        num("timebase.rate_hz", "rate_hz", lim.RATE_HZ)
        num("timebase.max_gap_s", "max_gap_s", lim.MAX_GAP_S)
        num("rudder.scale", "rudder_scale", lim.RUDDER_SCALE)
        num("rudder.offset", "rudder_offset", lim.RUDDER_OFFSET)
        num("rudder.servo_index", "servo_index", lim.SERVO_INDEX)
        num("rudder.full_throw", "full_throw", lim.Limit(1e-3, math.pi, "rad", magnitude=True))
        num("rudder.servo_function", "servo_function", lim.Limit(1, 255, integer=True))
        text("rudder.joint", "rudder_joint")
        for key in ("pwm_min", "pwm_max", "pwm_trim"):
            num(f"rudder.{key}", key, lim.PWM_US)
        pwm = (self.pwm_min, self.pwm_max, self.pwm_trim)
        if any(v is not None for v in pwm):
            if None in pwm:
                raise InputError("rudder.pwm_min, pwm_max and pwm_trim go together: give all "
                                 f"three (us), got {pwm}", setting="rudder.pwm_min")
            lo, hi, trim = (float(v) for v in pwm)  # type: ignore[arg-type]
            if not lo < hi or not lo <= trim <= hi:
                raise InputError("rudder.pwm_min < pwm_max with pwm_trim between them (us), "
                                 f"got {pwm}", setting="rudder.pwm_min")
        if not isinstance(self.servo_reversed, bool):
            raise InputError(f"rudder.reversed must be true or false, got {self.servo_reversed!r}",
                             setting="rudder.reversed")
        if not all(isinstance(p, str) and p for p in self.type_paths):
            raise InputError(f"types.paths must be a list of folder names, got "
                             f"{list(self.type_paths)!r}", setting="types.paths")
        bad = sorted(set(self.required) - set(ROLES))
        if bad:
            raise InputError(f"unknown required role(s) {bad}; roles are {list(ROLES)}")
        if self.window is not None and not isinstance(self.window, TimeWindow):
            raise InputError(f"window must be a TimeWindow, got {self.window!r}")

    def with_topics(self, **overrides: str | None) -> ReadConfig:
        """A copy with the given role topics set (None values are ignored)."""
        topics = dict(self.topics)
        topics.update({k: v for k, v in overrides.items() if v is not None})
        return replace(self, topics=topics)


_SECTIONS: dict[str, dict[str, str]] = {
    "topics": {r: r for r in ROLES + AUX_ROLES},
    "rudder": {"joint": "rudder_joint", "servo_index": "servo_index",
               "servo_function": "servo_function", "scale": "rudder_scale",
               "offset": "rudder_offset", "full_throw": "full_throw", "pwm_min": "pwm_min",
               "pwm_max": "pwm_max", "pwm_trim": "pwm_trim", "reversed": "servo_reversed"},
    "types": {"paths": "type_paths"},
    "frames": {"world": "world_frame"},
    "timebase": {"rate_hz": "rate_hz", "max_gap_s": "max_gap_s", "clock": "clock"},
    "window": {"start": "start", "end": "end"},
}


def config_from_dict(doc: dict[str, Any], origin: str = "config") -> ReadConfig:
    """Build a ReadConfig from a parsed TOML document; unknown keys are errors."""
    kwargs: dict[str, Any] = {}
    topics: dict[str, str] = {}
    window: dict[str, Any] = {}
    for sec, body in doc.items():
        if sec not in _SECTIONS:
            raise InputError(f"{origin}: unknown section [{sec}]; known: {sorted(_SECTIONS)}")
        if not isinstance(body, dict):
            raise InputError(f"{origin}: [{sec}] must be a table")
        for key, value in body.items():
            if key not in _SECTIONS[sec]:
                raise InputError(f"{origin}: unknown key {key!r} in [{sec}]; known: "
                                 f"{sorted(_SECTIONS[sec])}")
            if sec == "topics":
                topics[key] = value
            elif sec == "types":
                if not isinstance(value, str | list):
                    raise InputError(f"{origin}: [types] paths must be a list of folders, got "
                                     f"{value!r}")
                kwargs["type_paths"] = tuple([value] if isinstance(value, str) else value)
            elif sec == "window":
                window[key] = value
            else:
                kwargs[_SECTIONS[sec][key]] = value
    try:
        if window:
            kwargs["window"] = TimeWindow.parse(window.get("start"), window.get("end"))
        return ReadConfig(topics=topics, **kwargs)
    except InputError as err:
        raise InputError(f"{origin}: {err}", setting=err.settings) from None
    except TypeError as err:
        raise InputError(f"{origin}: {err}") from err


def parse_toml(text: str, origin: str) -> dict[str, Any]:
    """The TOML document in ``text``; InputError (one line, naming ``origin``) if it is not
    valid TOML or is nested too deeply to parse (a thousand levels of arrays or tables)."""
    from sttlog.inputs import one_line

    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise InputError(f"{origin}: not valid TOML: {one_line(str(err))}") from None
    except RecursionError:
        raise InputError(f"{origin}: not valid TOML for sttlog: nested too deeply (arrays or "
                         "tables within each other hundreds of levels deep)") from None


def read_toml(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The TOML document at ``path``.

    Raises
    ------
    InputError
        Missing, not a regular file (a folder, a FIFO ...), over 1 MiB, not UTF-8, not valid
        TOML, or nested too deeply (:func:`sttlog.inputs.read_text`).
    """
    from sttlog.inputs import CONFIG_BYTES, read_text

    p = Path(path)
    return parse_toml(read_text(p, "config file", CONFIG_BYTES), str(p))


def relative_to(doc: dict[str, Any], base: str | os.PathLike[str]) -> dict[str, Any]:
    """``doc`` with its ``[types] paths`` taken relative to the folder ``base`` (the config
    file's), as the config file means them."""
    types = doc.get("types")
    if not isinstance(types, dict) or "paths" not in types:
        return doc
    paths = types["paths"]
    paths = [paths] if isinstance(paths, str) else paths
    if not isinstance(paths, list):
        return doc
    fixed = [str(Path(base) / p) if isinstance(p, str) and p and not Path(p).is_absolute()
             else p for p in paths]
    return {**doc, "types": {**types, "paths": fixed}}


def load_config(path: str | os.PathLike[str]) -> ReadConfig:
    """Read a TOML config file (format in this module's docstring)."""
    return config_from_dict(relative_to(read_toml(path), Path(path).parent), str(path))
