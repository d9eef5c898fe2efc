"""How a FlightLog was read: the typed record every stage after the reader consults.

:func:`sttlog.io.read_flightlog` fills a :class:`ReadInfo` (source, files, format, decoder,
the topic of each role, the time base, the signals derived where none was logged, warnings
with their kind); :meth:`sttlog.sim.SimResult.flightlog` fills one for a simulated flight;
a FlightLog built from a table alone carries :meth:`ReadInfo.in_memory`.

Source families hand over what the reader must act on as :class:`ReadWarning` records (a
kind and the human text), so that no stage reads another stage's strings.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import Any

#: Frame statement of every log read from a file.
PAPER_FRAMES = ("paper: x north, y east, psi clockwise from north; ROS ENU/FLU and px4 "
                "NED/FRD converted (see roles[...].notes)")
#: How the reader picks each sample's time.
TIME_RULE = ("header stamps where the type has a header, else the log time of the message "
             "(MCAP/bag record time; ULog timestamp, us since boot); px4 timestamp_sample "
             "mapped onto log time")
#: ``ReadInfo.format`` of a simulated flight and of a table built in memory.
SIMULATED = "sim"
IN_MEMORY = "memory"


class WarningKind(Enum):
    """What a reader warning is about (each one is also a ``LogWarning``)."""

    CUT_SHORT = "cut short"  # the file ends early: the complete messages before the cut read
    DAMAGED = "damaged"  # damaged bytes skipped: messages in them are missing
    DECODE_STOPPED = "decode stopped"  # the decoder stopped early: the messages before kept
    EMPTY_ROLE = "empty role"  # an optional role's topic has no messages: ignored
    IMPLAUSIBLE = "implausible"  # values no aircraft flies (damaged bytes): left out


@dataclass(frozen=True)
class ReadWarning:
    """A caveat on the data read: its kind and the sentence shown to the user."""

    kind: WarningKind
    message: str

    def __str__(self) -> str:
        return self.message


#: A note of a family's ``decode``: plain text, or a ReadWarning the reader also raises.
DecodeNote = str | ReadWarning


class Derived(Enum):
    """A FlightLog column the reader formed itself because no topic gave it.

    The value is the sentence of the record (``derived`` in :meth:`ReadInfo.to_json`).
    """

    VELOCITY_DIFFERENTIATED = "vx, vy: differentiated pose (no velocity topic)"
    YAW_RATE_DERIVED = "r: derivative of the interpolated psi (no measured yaw rate)"
    NO_WIND = "wx, wy: NaN (no wind topic)"
    NO_RUDDER = "delta_r: NaN (no deflection topic)"
    AIRSPEED_DERIVED = "airspeed: |ground velocity - wind| (no airspeed topic)"
    NO_AIRSPEED = "airspeed: NaN (no airspeed topic, and no wind to derive it)"


@dataclass(frozen=True)
class RoleInfo:
    """One role of the log and the topic that filled it.

    ``how``: how the topic was chosen ("detected", "config", ...); ``messages``: decoded
    messages; ``rate_hz``: median rate of its samples (None: fewer than two); ``clock``:
    "header", "log" or "px4" (None: the topic gave no samples); ``decoder``: what decoded
    it; ``notes``: frame and clock decisions of its adapter.
    """

    role: str
    topic: str
    type: str
    how: str
    messages: int = 0
    rate_hz: float | None = None
    clock: str | None = None
    decoder: str | None = None
    notes: tuple[str, ...] = ()

    def to_json(self) -> dict[str, Any]:
        """The role's record as in ``roles`` of :meth:`ReadInfo.to_json`."""
        return {"topic": self.topic, "type": self.type, "how": self.how,
                "messages": self.messages, "rate_hz": self.rate_hz, "clock": self.clock,
                "engine": self.decoder, "notes": list(self.notes)}


@dataclass(frozen=True)
class TimeBase:
    """The table's time base: ``t = 0`` is Unix time ``t0_unix_ns`` (ns; since boot for a
    ULog read without a Unix reference), rows at ``rate_hz``; ``clock`` says whose stamps
    define it and ``rule`` how each sample's time was picked."""

    t0_unix_ns: int
    rate_hz: float
    clock: str
    rule: str = TIME_RULE

    def to_json(self) -> dict[str, Any]:
        return {"t0_unix_ns": self.t0_unix_ns, "rate_hz": self.rate_hz, "clock": self.clock,
                "rule": self.rule}


@dataclass(frozen=True)
class WindowInfo:
    """The part of the log that was read (a :class:`~sttlog.io.config.TimeWindow`).

    ``start_ns``, ``end_ns``: the window on the log's clock (the messages' log times, ns:
    Unix time for ROS logs, time since boot for a ULog or DataFlash log), both included;
    ``start_s``, ``end_s``: seconds from the log's start (its first message);
    ``log_start_ns``, ``log_end_ns``: the whole log's span; ``utc_start``, ``utc_end``: the
    window in ISO 8601 UTC (None: the log has no UTC reference); ``asked``: as given.
    Messages are kept by their log time; the table's ``t = 0`` is the first pose sample in
    the window.
    """

    asked: str
    start_ns: int
    end_ns: int
    log_start_ns: int
    log_end_ns: int
    utc_start: str | None = None
    utc_end: str | None = None

    @property
    def start_s(self) -> float:
        return (self.start_ns - self.log_start_ns) / 1e9

    @property
    def end_s(self) -> float:
        return (self.end_ns - self.log_start_ns) / 1e9

    def describe(self) -> str:
        """One line: the window in seconds of the log (and UTC)."""
        utc = f" ({self.utc_start} to {self.utc_end})" if self.utc_start else ""
        return (f"{self.start_s:.3f} to {self.end_s:.3f} s of the log's "
                f"{(self.log_end_ns - self.log_start_ns) / 1e9:.3f} s{utc}")

    def to_json(self) -> dict[str, Any]:
        return {"asked": self.asked, "start_s": self.start_s, "end_s": self.end_s,
                "start_ns": self.start_ns, "end_ns": self.end_ns,
                "log_start_ns": self.log_start_ns, "log_end_ns": self.log_end_ns,
                "utc_start": self.utc_start, "utc_end": self.utc_end}


@dataclass(frozen=True)
class RudderChannel:
    """The channel of actuator_servos / actuator_outputs read as the rudder (PX4 ULog).

    ``field``: "control" (actuator_servos, actuator_controls) or "output"
    (actuator_outputs); ``channel``: the index into it (None: not found); ``source``:
    "config", "parameters", "data" (the output that follows the yaw control), "message"
    (ActuatorControls' yaw index) or None; ``proposal``: what the log proposes (None: no
    proposal); ``why``: one sentence for the user; ``surface``: the surface mapping's
    description, or what is missing for one.
    """

    rudder_topic: str
    field: str
    proposal: str | None
    channel: int | None
    source: str | None
    why: str
    surface: str | None = None

    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict (``sttlog info --json`` ``px4_rudder_channel``)."""
        out = {"rudder_topic": self.rudder_topic, "field": self.field,
               "proposal": self.proposal, "channel": self.channel, "source": self.source,
               "why": self.why}
        if self.surface is not None:
            out["surface"] = self.surface
        return out


@dataclass(frozen=True)
class Px4Info:
    """PX4 ULog facts: the rudder channel (None: not a servo/output topic, or no
    proposal), the ULog time convention, and the log's info messages (``sys_name``,
    ``ver_hw``, ``ver_sw``, ``sys_uuid``, ``time_ref_utc`` where present)."""

    rudder: RudderChannel | None = None
    time: str = "ULog timestamps, us since boot"
    info: Mapping[str, Any] = field(default_factory=dict)
    utc: Mapping[str, Any] | None = None

    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict (the rudder channel's keys, time, info, utc)."""
        return {**(self.rudder.to_json() if self.rudder else {}), "time": self.time,
                "info": dict(self.info), "utc": None if self.utc is None else dict(self.utc)}


@dataclass(frozen=True)
class StackInfo:
    """The ROS stack recognized from the topic set (:mod:`sttlog.io.ros.stacks`): ``name``
    ("MAVROS", "px4_ros_com / uXRCE-DDS", "REP-105"), its topic ``namespace`` and ``why``."""

    name: str
    namespace: str
    why: str

    def to_json(self) -> dict[str, str]:
        """JSON-ready dict."""
        return {"name": self.name, "namespace": self.namespace, "why": self.why}


@dataclass(frozen=True)
class SimInfo:
    """A simulated flight: which signals the table holds ("measured" or "truth") and the
    JSON-ready truth (:meth:`sttlog.sim.SimResult.truth_dict`)."""

    signals: str
    truth: Mapping[str, Any]


@dataclass(frozen=True)
class ReadInfo:
    """How a FlightLog was read.

    Attributes
    ----------
    source : str
        The path given to the reader; "simulated"; or "in-memory FlightLog".
    format, format_name : str
        Detected format (:mod:`sttlog.io.detect`: "mcap", "ros1", "db3", "ulog"; or
        :data:`SIMULATED`, :data:`IN_MEMORY`) and its human name.
    decoder : str
        What decoded the messages ("rerun", "mcap_ros2", "rosbags", "pyulog", ...).
    files : tuple of str
        The files read, in order.
    roles : tuple of RoleInfo
        One per role found (pose first as chosen); see :meth:`role`.
    time_base : TimeBase or None
        None for a table built in memory.
    frames : str
        The frame statement.
    derived : tuple of Derived
        Columns the reader formed itself, in table order.
    nan_rows : mapping column -> int
        Rows that are NaN, for each column with any.
    decoding : tuple of str
        How the messages were decoded (fallback decoder, salvaged chunks, clock offsets).
    summary_notes : tuple of str
        How the summary was obtained (no summary section, cut short, joined topics).
    warnings : tuple of ReadWarning
        Caveats on the data, each also raised as a ``LogWarning``.
    messages_decoded : int
        Messages decoded over all role topics.
    px4 : Px4Info or None
        PX4 ULog facts (None for other formats).
    ardupilot : mapping or None
        ArduPilot DataFlash facts (rudder channel, servo range and their parameters, origin,
        UTC; :func:`sttlog.io.dataflash.roles.dataflash_roles`), None for other formats.
    stack : StackInfo or None
        The ROS stack recognized from the topics (MAVROS, px4_ros_com, REP-105).
    sim : SimInfo or None
        The simulator's truth (None for a log read from a file).
    window : WindowInfo or None
        The part of the log read (None: all of it).
    """

    source: str
    format: str
    format_name: str
    decoder: str
    files: tuple[str, ...] = ()
    roles: tuple[RoleInfo, ...] = ()
    time_base: TimeBase | None = None
    frames: str = PAPER_FRAMES
    derived: tuple[Derived, ...] = ()
    nan_rows: Mapping[str, int] = field(default_factory=dict)
    decoding: tuple[str, ...] = ()
    summary_notes: tuple[str, ...] = ()
    warnings: tuple[ReadWarning, ...] = ()
    messages_decoded: int = 0
    px4: Px4Info | None = None
    ardupilot: Mapping[str, Any] | None = None
    stack: StackInfo | None = None
    sim: SimInfo | None = None
    window: WindowInfo | None = None

    @classmethod
    def in_memory(cls) -> ReadInfo:
        """The record of a FlightLog built from a table: nothing is known to be derived."""
        return cls(source="in-memory FlightLog", format=IN_MEMORY,
                   format_name="in-memory table", decoder="none",
                   frames="paper: x north, y east, psi clockwise from north")

    @property
    def path(self) -> Path | None:
        """The log read (file or folder); None for a simulated or in-memory FlightLog."""
        return None if self.format in (SIMULATED, IN_MEMORY) else Path(self.source)

    @property
    def yaw_rate_measured(self) -> bool:
        """False when the table's ``r`` is the reader's derivative of psi, not a gyro."""
        return Derived.YAW_RATE_DERIVED not in self.derived

    @property
    def vehicle_id(self) -> str | None:
        """The log's own vehicle identity, where its format has one: a PX4 ULog's
        ``sys_uuid`` info ("px4 <uuid>"), an ArduPilot log's BRD_SERIAL_NUM parameter when
        set ("ardupilot serial <n>"); None for other formats (ROS logs carry none)."""
        if self.px4 is not None and self.px4.info.get("sys_uuid"):
            return f"px4 {self.px4.info['sys_uuid']}"
        serial = (self.ardupilot or {}).get("serial_number")
        return f"ardupilot serial {serial}" if serial else None

    def role(self, name: str) -> RoleInfo | None:
        """The record of role ``name`` (None: the log has no such role)."""
        return next((r for r in self.roles if r.role == name), None)

    def warned(self, kind: WarningKind) -> tuple[ReadWarning, ...]:
        """The warnings of one kind."""
        return tuple(w for w in self.warnings if w.kind is kind)

    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict of the record (the keys the old ``FlightLog.meta`` had)."""
        doc: dict[str, Any] = {
            "source": self.source,
            "files": list(self.files),
            "format": self.format,
            "format_name": self.format_name,
            "engine": self.decoder,
            "roles": {r.role: r.to_json() for r in self.roles},
            "time_base": self.time_base.to_json() if self.time_base else None,
            "frames": self.frames,
            "derived": [d.value for d in self.derived],
            "nan_rows": dict(self.nan_rows),
            "decoding": list(self.decoding),
            "summary_notes": list(self.summary_notes),
            "warnings": [w.message for w in self.warnings],
            "warning_kinds": [w.kind.name for w in self.warnings],
            "messages_decoded": self.messages_decoded,
        }
        if self.px4 is not None:
            doc["px4"] = self.px4.to_json()
        if self.ardupilot is not None:
            doc["ardupilot"] = dict(self.ardupilot)
        if self.stack is not None:
            doc["stack"] = self.stack.to_json()
        if self.window is not None:
            doc["window"] = self.window.to_json()
        if self.sim is not None:
            doc["signals"] = self.sim.signals
            doc["truth"] = dict(self.sim.truth)
        return doc
