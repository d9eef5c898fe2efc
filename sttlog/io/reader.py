"""The facade: a flight log of any supported format -> FlightLog.

Formats (detected from the content, :mod:`sttlog.io.detect`): ROS 2 MCAP (file or rosbag2
folder), ROS 1 bag and rosbag2 sqlite3 (:mod:`sttlog.io.rosbag.source`), PX4 ULog
(:mod:`sttlog.io.ulog.source`), ArduPilot DataFlash (:mod:`sttlog.io.dataflash.source`); each
decodes into the same TopicColumns.

Summary -> roles (schema names, hints, overrides) -> decode the role topics (the Rust
reader; mcap_ros2 where it cannot) -> role signals in the paper's frame -> one clock ->
uniform table (:mod:`sttlog.io.build`).
"""

from __future__ import annotations

import os
import warnings
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from sttlog.errors import LogError
from sttlog.flightlog import FlightLog
from sttlog.io.adapters.base import RoleSignal
from sttlog.io.adapters.registry import ADAPTERS, merged_request
from sttlog.io.build import build_table, median_period
from sttlog.io.columns import FieldRequest, TopicColumns
from sttlog.io.config import ReadConfig, TimeWindow
from sttlog.io.damage import boundary, screen
from sttlog.io.detect import DATAFLASH, NAMES, ULOG
from sttlog.io.families import decoder_name, family, summarize
from sttlog.io.readinfo import (
    DecodeNote,
    Px4Info,
    ReadInfo,
    ReadWarning,
    RoleInfo,
    StackInfo,
    TimeBase,
    WarningKind,
    WindowInfo,
)
from sttlog.io.roles import RoleChoice, choose_roles
from sttlog.io.ros.stacks import stack_defaults
from sttlog.io.summary import LogSummary
from sttlog.io.ulog.roles import format_defaults, relabel, rudder_channel

ENGINES = ("auto", "rerun", "index", "mcap_ros2")


class LogWarning(UserWarning):
    """A log was read with a caveat (cut short, decoded by the fallback, ...)."""


def decode_topics(
    summary: LogSummary, requests: dict[str, FieldRequest], engine: str = "auto"
) -> tuple[dict[str, TopicColumns], list[DecodeNote]]:
    """Decode ``requests`` (topic -> fields) from every file of the log, with its family's
    decoder (:mod:`sttlog.io.families`).

    The notes are text, or a :class:`~sttlog.io.readinfo.ReadWarning` where the decoder
    stopped early (the messages before are kept).

    For MCAP, ``engine="auto"`` reads a file by its indexes with numpy where it can and
    uses the Rust reader for the rest, ``"rerun"`` uses the Rust reader, and any file or topic
    these cannot decode is decoded with mcap_ros2 instead (said in the returned notes);
    ``"mcap_ros2"`` uses the reference decoder only. Other formats have one decoder each
    (rosbags, pyulog).
    """
    if engine not in ENGINES:
        raise LogError(f"engine must be one of {ENGINES}, got {engine!r}")
    schemas = {t: summary.schema_of(t) for t in requests}
    src = summary.extra.get("source") or (summary.files[0] if summary.files else "log")
    with boundary(src, NAMES.get(summary.fmt, summary.fmt), summary.fmt,
                  "decoding the messages"):
        out, notes = family(summary.fmt).decode(summary, requests, schemas, engine)
    return out, list(notes)


def _clock_offsets(sigs: dict[str, RoleSignal]) -> tuple[dict[str, np.ndarray], list[str]]:
    """Every signal on Unix time, ns: px4 boot times shifted by the median log-time offset."""
    notes = []
    px4 = [s for s in sigs.values() if s.clock == "px4" and len(s.t_ns)]
    offset = 0
    if px4:
        d = np.concatenate([s.log_ns.astype(np.int64) - s.t_ns for s in px4])
        offset = int(np.sort(d)[len(d) // 2])  # integer median: ns survive at 1.7e18
        notes.append(f"px4 timestamps mapped onto log time: + {offset / 1e9:.6f} s "
                     "(median log time - timestamp_sample over the px4 topics)")
    return {r: (s.t_ns + offset if s.clock == "px4" else s.t_ns) for r, s in sigs.items()}, notes


def _in_order(t: np.ndarray) -> bool:
    """Whether the times are non-decreasing (then no sort is needed)."""
    return len(t) < 2 or bool(np.all(np.diff(t) >= 0))


def _in_window(decoded: dict[str, TopicColumns], choices: dict[str, RoleChoice],
               window: WindowInfo) -> dict[str, TopicColumns]:
    """The messages logged inside the window; of the waypoints topic, those up to the
    window's end (the mission flown then; all of them if it was published later)."""
    wp = choices["waypoints"].topic if "waypoints" in choices else None
    out = {}
    for topic, cols in decoded.items():
        if topic == wp:
            early = cols.within(cols.log_time.min() if len(cols) else 0, window.end_ns)
            out[topic] = early if len(early) else cols
        else:
            out[topic] = cols.within(window.start_ns, window.end_ns)
    return out


def read_flightlog(
    path: str | os.PathLike[str],
    *,
    config: ReadConfig | None = None,
    pose_topic: str | None = None,
    velocity_topic: str | None = None,
    wind_topic: str | None = None,
    rudder_topic: str | None = None,
    airspeed_topic: str | None = None,
    waypoints_topic: str | None = None,
    engine: str = "auto",
    window: TimeWindow | None = None,
) -> FlightLog:
    """Read a flight log into a FlightLog (paper frame, uniform time base).

    Parameters
    ----------
    path : path-like
        A .mcap file or a rosbag2 folder (metadata.yaml + split .mcap files or a .db3), a
        ROS 1 .bag, a rosbag2 .db3 file or a PX4 .ulg; the format is detected from the
        content.
    config : ReadConfig, optional
        Topics, deflection scaling, frames, time base (see :mod:`sttlog.io.config`).
    pose_topic, velocity_topic, wind_topic, rudder_topic, airspeed_topic, waypoints_topic
        Override the detected topic of a role (take precedence over ``config.topics``).
    engine : {"auto", "rerun", "index", "mcap_ros2"}
        MCAP decoder. "auto" (default): the index read (:mod:`sttlog.io.mcap.indexed`,
        numpy over whole chunks) where the file has its indexes, the Rust reader for the
        topics it cannot vectorise and for files without indexes. "rerun": the Rust reader
        (a big file whose role topics are a small part of it is read by its indexes
        instead); "index": the index read wherever it can; "mcap_ros2": the reference
        decoder. Every engine falls back per topic to mcap_ros2. Other formats have one
        decoder each (rosbags, pyulog, pymavlink).
    window : TimeWindow, optional
        Read this part of the log only (overrides ``config.window``): legs, identification
        and recording then cover it alone. Recorded in ``read.window``.

    Returns
    -------
    FlightLog
        ``read`` (:class:`~sttlog.io.readinfo.ReadInfo`) holds the files, decoder, role
        topics/types/rates/clocks, frame decisions, time base, derived signals and
        warnings. A log cut short loads the complete messages before the cut and warns
        (``LogWarning``, and ``read.warnings`` with kind ``CUT_SHORT``).

    Raises
    ------
    LogError
        Unreadable file, ambiguous or missing roles, unusable message contents.
    """
    cfg = (config or ReadConfig()).with_topics(
        pose=pose_topic, velocity=velocity_topic, wind=wind_topic, rudder=rudder_topic,
        airspeed=airspeed_topic, waypoints=waypoints_topic,
    )
    if window is not None:
        cfg = replace(cfg, window=window)
    summary = summarize(path, cfg.type_paths)
    if summary.fmt == DATAFLASH:
        from sttlog.io.dataflash.roles import dataflash_roles

        choices, ardupilot = dataflash_roles(summary, cfg)
        return _read(summary, choices, cfg, engine, Path(path), None, ardupilot)
    fd = format_defaults(summary, cfg)
    scfg, by_stack, stack = stack_defaults(summary, fd.cfg)
    choices = relabel(choose_roles(summary, scfg), fd.defaulted, fd.why)
    if stack is not None:
        choices = {r: (replace(c, how=f"detected ({stack.name} topic)") if r in by_stack else c)
                   for r, c in choices.items()}
    cfg, rudder = rudder_channel(summary, choices, fd.cfg)
    stack_info = (StackInfo(stack.name, stack.namespace, stack.why) if stack is not None
                  else None)
    px4 = None
    if summary.fmt == ULOG:
        utc = summary.extra.get("utc")
        px4 = Px4Info(rudder=rudder, info=dict(summary.extra.get("info", {})),
                      utc=None if utc is None else {
                          "topic": utc.topic, "offset_us": utc.offset_us, "fixes": utc.fixes,
                          "start": utc.iso(summary.start_ns // 1000)})
    return _read(summary, choices, cfg, engine, Path(path), px4, stack=stack_info)


def _read(summary: LogSummary, choices: dict[str, RoleChoice], cfg: ReadConfig, engine: str,
          path: Path, px4: Px4Info | None,
          ardupilot: dict[str, Any] | None = None, stack: StackInfo | None = None
          ) -> FlightLog:
    warn: list[ReadWarning] = list(summary.warnings)
    window = cfg.window.resolve(summary) if cfg.window is not None else None  # before reading
    by_topic: dict[str, list[FieldRequest]] = {}
    for role, ch in choices.items():
        by_topic.setdefault(ch.topic, []).append(ADAPTERS[(role, ch.schema)].request)
    requests = {t: merged_request(r) for t, r in by_topic.items()}
    decoded, dec_notes = decode_topics(summary, requests, engine)
    if window is not None:
        decoded = _in_window(decoded, choices, window)
    warn.extend(n for n in dec_notes if isinstance(n, ReadWarning))

    sigs: dict[str, RoleSignal] = {}
    converted: dict[tuple[str, int], RoleSignal] = {}  # Odometry as pose and velocity: once
    counts = {t: (len(c), c.engine) for t, c in decoded.items()}  # for the read info
    last_use = {ch.topic: role for role, ch in choices.items()}
    cols = None
    for role, ch in choices.items():
        # a topic's decoded columns go once its last role is converted (a long log's
        # columns are several times its table)
        cols = (decoded.pop(ch.topic, None) if last_use[ch.topic] == role
                else decoded.get(ch.topic))
        if cols is None or len(cols) == 0:
            if role in cfg.required:
                raise LogError(f"{role} topic {ch.topic} ({ch.schema}) has no decodable "
                               "messages" + ("; the file was cut short" if summary.truncated
                                             else ""))
            warn.append(ReadWarning(WarningKind.EMPTY_ROLE,
                                    f"{role} topic {ch.topic} has no messages: ignored"))
            continue
        adapter = ADAPTERS[(role, ch.schema)]
        key = (ch.topic, id(adapter))
        if key in converted:
            sigs[role] = replace(converted[key], role=role)
        else:
            sigs[role] = converted[key] = adapter.convert(cols, cfg, role)

    del decoded, cols  # what no role took (a topic's other fields)
    wp_sig = sigs.pop("waypoints", None)
    geo: dict[str, RoleSignal] = {r: sigs.pop(r) for r in ("home", "global") if r in sigs}
    if wp_sig is not None and "lat" in wp_sig.values:  # a latitude/longitude mission
        from sttlog.io.adapters.mavros import georeference

        wp_sig = georeference(wp_sig, geo.get("home"), geo.get("global"), sigs["pose"])
    t_abs, clock_notes = _clock_offsets(sigs)
    if "pose" in sigs:
        scr = screen(sigs, t_abs)
        sigs, t_abs = scr.signals, scr.t_abs
        warn.extend(ReadWarning(WarningKind.IMPLAUSIBLE, m) for m in scr.messages())
    t0 = int(np.min(t_abs["pose"])) if len(t_abs["pose"]) else 0
    t_rel = {r: (t - t0) / 1e9 for r, t in t_abs.items()}
    table, built = build_table(sigs, t_rel, cfg)

    waypoints = (np.stack([wp_sig.values["x"], wp_sig.values["y"]], axis=-1)
                 if wp_sig is not None else np.zeros((0, 2)))
    roles: list[RoleInfo] = []
    for role, ch in choices.items():
        s = sigs.get(role, geo.get(role)) if role != "waypoints" else wp_sig
        got = counts.get(ch.topic)
        tr = t_rel.get(role)
        if tr is not None and not _in_order(tr):
            tr = np.sort(tr)
        roles.append(RoleInfo(
            role=role, topic=ch.topic, type=ch.schema, how=ch.how,
            messages=got[0] if got is not None else 0,
            rate_hz=(1.0 / p if tr is not None and np.isfinite(p := median_period(tr))
                     and p > 0 else None),
            clock=s.clock if s is not None else None,
            decoder=got[1] if got is not None else None,
            notes=tuple(s.notes) if s is not None else (),
        ))
    pose = choices["pose"]
    pose_clock = sigs["pose"].clock if "pose" in sigs else None
    info = ReadInfo(
        source=str(path),
        files=tuple(str(f) for f in summary.files),
        format=summary.fmt,
        format_name=NAMES.get(summary.fmt, summary.fmt),
        decoder=decoder_name(summary.fmt, engine),
        roles=tuple(roles),
        time_base=TimeBase(t0_unix_ns=t0, rate_hz=built.rate_hz,
                           clock=f"pose topic {pose.topic}: {pose_clock}"),
        derived=built.derived,
        nan_rows=dict(built.nan_rows),
        decoding=tuple(str(n) for n in dec_notes) + tuple(clock_notes),
        summary_notes=tuple(summary.notes),
        warnings=tuple(warn),
        messages_decoded=int(sum(n for n, _e in counts.values())),
        px4=px4,
        ardupilot=ardupilot,
        stack=stack,
        window=window,
    )
    for w in warn:
        warnings.warn(w.message, LogWarning, stacklevel=3)
    return FlightLog(table=table, waypoints=waypoints, read=info)
