"""ArduPilot DataFlash (.bin) as a source family: message types as topics, decoded to
TopicColumns.

Topics: every logged message type is a topic named after it (``ATT``), of type
``ardupilot/<NAME>``; a type with an instance column (FMTU ``#``: the EKF core ``C`` of
XKF1, the sensor ``I`` of IMU and ARSP) is one topic per instance, ``XKF1[0]``,
``XKF1[1]``. A message's log time is its ``TimeUS`` (us since boot).

Fields are the message's columns in their units (:mod:`.records`: FMTU multipliers, else
the format character's scale), plus what the adapters ask for beyond one message:

- ``MSG.Col`` (e.g. ``IMU.GyrZ``, ``ATT.Yaw``): column ``Col`` of message ``MSG`` (its
  lowest instance) interpolated linearly onto this topic's TimeUS, NaN outside its span;
  the angle columns Roll, Pitch, Yaw unwrapped (degrees) first.
- ``north``, ``east`` (m) of a message with ``Lat``/``Lng`` (POS, CMD): projected onto
  the local NED frame about the log's origin (:func:`log_origin`: ORGN Type 0, the EKF
  origin that XKF1's PN/PE are relative to) with ArduPilot's own projection
  (:func:`sttlog.geodetic.ardupilot_ne`), so that they land in XKF1's frame.
- first-message field ``PARM``: the log's parameters (name -> first value).
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sttlog.errors import LogError
from sttlog.io.columns import FieldRequest, TopicColumns, join_parts
from sttlog.io.dataflash.clock import boot_clock
from sttlog.io.dataflash.records import DataFlashLog, load_dataflash
from sttlog.io.detect import Detected
from sttlog.io.readinfo import ReadWarning, WarningKind
from sttlog.io.summary import ChannelInfo, LogSummary

ENGINE = "pymavlink DFReader index + numpy"
PREFIX = "ardupilot/"
ANGLES = frozenset({"Roll", "Pitch", "Yaw"})
_TOPIC = re.compile(r"^([A-Za-z0-9_]+)(?:\[(-?\d+)\])?$")


def schema(name: str) -> str:
    """The type name of message ``name``: ``ardupilot/XKF1``."""
    return PREFIX + name


def split_topic(topic: str) -> tuple[str, int | None]:
    """``XKF1[0]`` -> ("XKF1", 0); ``ATT`` -> ("ATT", None)."""
    m = _TOPIC.match(topic)
    if m is None:
        raise LogError(f"{topic!r} is not a DataFlash topic (NAME or NAME[instance])")
    return m.group(1), (int(m.group(2)) if m.group(2) is not None else None)


# ---------------------------------------------------------------------------- origin
@dataclass(frozen=True)
class Origin:
    """The local frame's origin: WGS-84 ``lat``, ``lon`` (deg), ``alt`` (m) and ``how``."""

    lat: float
    lon: float
    alt: float
    how: str


def log_origin(log: DataFlashLog) -> Origin | None:
    """The EKF origin (ORGN Type 0), else home (ORGN Type 1, else CMD 0), else None."""
    if log.has("ORGN", "Lat"):
        kind = log.raw("ORGN", "Type").astype(int)
        lat, lon, alt = (log.values("ORGN", c) for c in ("Lat", "Lng", "Alt"))
        for k, how in ((0, "ORGN Type 0 (EKF origin)"),
                       (1, "ORGN Type 1 (home; no EKF origin logged)")):
            hit = np.flatnonzero((kind == k) & ((lat != 0) | (lon != 0)))
            if len(hit):
                i = int(hit[0])
                return Origin(float(lat[i]), float(lon[i]), float(alt[i]), how)
    if log.has("CMD", "Lat"):
        num = log.raw("CMD", "CNum").astype(int)
        hit = np.flatnonzero(num == 0)
        if len(hit):
            i = int(hit[0])
            return Origin(float(log.values("CMD", "Lat")[i]), float(log.values("CMD", "Lng")[i]),
                          float(log.values("CMD", "Alt")[i]),
                          "CMD 0 (home; no ORGN logged: XKF1 positions may be about another "
                          "origin)")
    return None


def _project(log: DataFlashLog, name: str, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                                        str]:
    from sttlog.geodetic import ardupilot_ne

    org = log_origin(log)
    if org is None:
        raise LogError(f"{log.path}: {name} gives latitude/longitude, but the log has no "
                       "ORGN (EKF origin or home) and no CMD 0 (home) to place them about")
    lat, lon = log.values(name, "Lat")[rows], log.values(name, "Lng")[rows]
    n, e = ardupilot_ne(lat, lon, org.lat, org.lon)
    return n, e, (f"{name} Lat/Lng projected about {org.how} ({org.lat:.7f}, {org.lon:.7f}) "
                  "deg with ArduPilot's own projection (Location::get_distance_NE), the frame "
                  "of XKF1 PN/PE")


# --------------------------------------------------------------------------- summary
def _rows(log: DataFlashLog, name: str, inst: int | None) -> np.ndarray:
    """Row indices of message ``name`` (instance ``inst``) in time order."""
    ids = log.instances(name)
    rows = np.arange(log.count(name)) if inst is None or ids is None \
        else np.flatnonzero(ids == inst)
    t = log.time_us(name)
    if len(t) == log.count(name) and len(rows) > 1:
        rows = rows[np.argsort(t[rows], kind="stable")]
    return rows


def _damage_warnings(log: DataFlashLog) -> list[ReadWarning]:
    warns = []
    if log.cut_at is not None:
        warns.append(ReadWarning(
            WarningKind.CUT_SHORT, f"{log.path.name}: cut short (a message at byte "
            f"{log.cut_at} of {log.size} ends past the end of the file): loaded the complete "
            "messages before it"))
    skipped = list(log.reader_notes)
    if skipped:
        warns.append(ReadWarning(
            WarningKind.DAMAGED, f"{log.path.name}: damaged bytes found and skipped by "
            f"DFReader (it resyncs on the next message header): {'; '.join(skipped)}"))
    return warns


def summarize_dataflash(path: Path) -> LogSummary:
    """Message types (one topic per instance), counts, span, parameters and GPS time."""
    log = load_dataflash(path)
    chans: list[ChannelInfo] = []
    lo, hi = 2**63 - 1, 0
    for name in sorted(log.formats):
        if log.count(name) == 0:
            continue
        t = log.time_us(name)
        ids = log.instances(name)
        groups = [(name, np.arange(log.count(name)))] if ids is None else [
            (f"{name}[{v}]", np.flatnonzero(ids == v)) for v in np.unique(ids).tolist()]
        for topic, rows in groups:
            tr = t[rows] if len(t) else t
            span = (tr.max() - tr.min()) / 1e6 if len(tr) > 1 else 0.0
            if len(tr):
                lo, hi = min(lo, int(tr.min())), max(hi, int(tr.max()))
            chans.append(ChannelInfo(topic, schema(name), len(rows),
                                     (len(rows) - 1) / span if span > 0 else None))
    if not chans or hi == 0:
        raise LogError(f"{path}: a DataFlash log with no timed messages (only formats"
                       f"{', cut short' if log.cut_at is not None else ''}): expected FMT "
                       "messages followed by data messages with TimeUS")
    params, changed = log.params()
    clock = boot_clock(log)
    org = log_origin(log)
    units = any(f.units for f in log.formats.values())
    extra: dict[str, Any] = {
        "params": params, "param_changes": changed, "boot": clock,
        "origin": org,
        "time": "TimeUS, us since boot" + (f"; UTC of boot {clock.boot_utc} ({clock.how})"
                                           if clock.boot_unix_s is not None
                                           else f" ({clock.how})"),
        "units": ("FMTU/UNIT/MULT messages (units and multipliers per column)" if units else
                  "no FMTU messages (ArduPilot < 3.9): units and scales from the format "
                  "characters and the ArduPilot log documentation"),
        "messages_defined": len(log.formats),
    }
    damage = _damage_warnings(log)
    return LogSummary(files=(path,), channels=tuple(chans), start_ns=lo * 1000,
                      end_ns=hi * 1000, compression=("none",),
                      truncated=(path,) if log.cut_at is not None else (),
                      notes=tuple(w.message for w in damage), fmt="dataflash",
                      extra=extra, warnings=tuple(damage))


# ---------------------------------------------------------------------------- decode
def _interp(t: np.ndarray, ts: np.ndarray, v: np.ndarray, angle: bool) -> np.ndarray:
    """``v`` sampled at ``ts`` (us) at times ``t`` (us): linear, NaN outside [ts0, ts-1]."""
    if len(ts) == 0:
        return np.full(len(t), np.nan)
    o = np.argsort(ts, kind="stable")
    ts, v = ts[o].astype(np.float64), v[o]
    keep = np.concatenate([[True], np.diff(ts) > 0])
    ts, v = ts[keep], v[keep]
    if angle:
        v = np.unwrap(v, period=360.0)
    out = np.interp(t.astype(np.float64), ts, v)
    out[(t < ts[0]) | (t > ts[-1])] = np.nan
    return out


def _joined(log: DataFlashLog, path: str, t: np.ndarray) -> tuple[np.ndarray | None, str]:
    name, col = path.split(".", 1)
    if not log.has(name, col):
        return None, ""
    ids = log.instances(name)
    inst = None if ids is None else int(np.min(ids))
    rows = _rows(log, name, inst)
    src = name if inst is None else f"{name}[{inst}]"
    v = _interp(t, log.time_us(name)[rows], log.values(name, col)[rows], col in ANGLES)
    return v, src


def decode_dataflash(path: Path, requests: Mapping[str, FieldRequest],
                     schemas: Mapping[str, str]) -> tuple[dict[str, TopicColumns], list[str]]:
    """Decode the requested topics (fields by name; absent fields are left out).

    Returns
    -------
    (dict topic -> TopicColumns, notes)
        ``log_time`` is TimeUS in ns since boot.
    """
    log = load_dataflash(path)
    out: dict[str, TopicColumns] = {}
    notes: list[str] = []
    for topic, req in requests.items():
        name, inst = split_topic(topic)
        if not log.has(name):
            continue
        rows = _rows(log, name, inst)
        t = log.time_us(name)[rows]
        cols: dict[str, Any] = {}
        joined: dict[str, list[str]] = {}
        fmt = log.formats[name]
        for f in req.arrays:
            if f == "TimeUS":
                cols[f] = t
            elif f in fmt.columns:
                cols[f] = log.values(name, f)[rows]
            elif f in ("north", "east") and "Lat" in fmt.columns and "north" not in cols:
                cols["north"], cols["east"], how = _project(log, name, rows)
                notes.append(f"{topic}: {how}")
            elif "." in f:
                v, src = _joined(log, f, t)
                if v is not None:
                    cols[f] = v
                    joined.setdefault(src, []).append(f.split(".", 1)[1])
        for src, fs in joined.items():
            notes.append(f"{topic}: {src} {', '.join(fs)} interpolated onto its TimeUS")
        first: dict[str, Any] = {}
        for f in req.first:
            if f == "PARM":
                first[f] = log.params()[0]
            elif f in fmt.columns and len(rows):
                first[f] = log.values(name, f)[rows[0]]
        lt = t * 1000
        arrays = {k: np.asarray(v) for k, v in cols.items() if k in req.arrays
                  or k in ("north", "east")}
        out[topic] = join_parts(topic, schemas.get(topic, schema(name)), ENGINE, [lt],
                                [arrays], first)
    return out, notes


def summarize(det: Detected, type_paths: Sequence[str | os.PathLike[str]] = ()
              ) -> LogSummary:
    """Summarize a detected DataFlash log (``type_paths`` is for bags: the log
    carries its own definitions)."""
    return summarize_dataflash(det.path)


def decode(summary: LogSummary, requests: Mapping[str, FieldRequest],
           schemas: Mapping[str, str], engine: str = "dfreader",
           ) -> tuple[dict[str, TopicColumns], list[str]]:
    """Decode a summarized DataFlash log (``engine`` is ignored: one decoder reads it)."""
    return decode_dataflash(summary.files[0], requests, schemas)
