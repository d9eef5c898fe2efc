"""ROS 1 bags and rosbag2 sqlite3 (.db3) bags through ``rosbags`` (AnyReader).

Message definitions come from the bag itself (ROS 1 connection records, the rosbag2
``message_definitions`` table or metadata), so no ROS installation is needed; a sqlite3 bag
recorded before Iron stores none and is read with its distro's standard types plus the
user's and sttlog's own definitions (:mod:`sttlog.io.rosbag.definitions`). Messages are
deserialised one by one by rosbags (pure Python, see ``benchmarks``) and gathered into the
same :class:`~sttlog.io.columns.TopicColumns` the MCAP engines hand to the adapters. A ROS 1
bag cut short (no index: the recorder died) is read record by record up to the cut
(:mod:`sttlog.io.rosbag.ros1_salvage`).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader, AnyReaderError

from sttlog.errors import LogError, SttlogError
from sttlog.io import progress
from sttlog.io.columns import FieldRequest, TopicColumns, join_parts
from sttlog.io.detect import DB3, NAMES, ROS1, Detected
from sttlog.io.readinfo import DecodeNote, ReadWarning, WarningKind
from sttlog.io.ros.collect import MISSING, collect, get_path
from sttlog.io.ros.typestore import TypeResolution, typestore_of
from sttlog.io.rosbag.definitions import bag_types
from sttlog.io.summary import ChannelInfo, LogSummary

ENGINE = "rosbags"


def _open_error(path: Path, fmt: str, err: Exception) -> LogError:
    what = NAMES[fmt]
    hint = ""
    text = str(err)
    if fmt == ROS1 and ("index" in text.lower() or "header" in text.lower()):
        hint = ("; a ROS 1 bag cut short has no index: 'rosbag reindex' repairs it (sttlog "
                "reads the complete chunks of an unindexed bag, but found none here)")
    if fmt == DB3 and "malformed" in text:
        hint = "; the sqlite3 file is damaged or cut short ('sqlite3 .recover' may help)"
    if fmt == ROS1:  # said so that a user who named it .mcap sees what it is
        return LogError(f"{path}: not an MCAP file but a {what} that rosbags cannot read: "
                        f"{text}{hint}")
    return LogError(f"{path}: cannot be read as a {what}: {text}{hint}")


class _Named:
    """``path`` under the name rosbags needs: it tells a ROS 1 bag by the ``.bag`` suffix and
    a bare rosbag2 file by ``.db3``; a file named otherwise is linked under such a name."""

    def __init__(self, path: Path, fmt: str) -> None:
        self.path, self.fmt = path, fmt
        self.tmp: tempfile.TemporaryDirectory[str] | None = None

    def __enter__(self) -> Path:
        want = ".bag" if self.fmt == ROS1 else ".db3"
        if self.path.is_dir() or self.path.suffix == want:
            return self.path
        self.tmp = tempfile.TemporaryDirectory(prefix="sttlog-")
        link = Path(self.tmp.name) / (self.path.stem + want)
        link.symlink_to(self.path.resolve())
        return link

    def __exit__(self, *exc: object) -> None:
        if self.tmp is not None:
            self.tmp.cleanup()


class _Reader:
    """AnyReader opened with the definitions of :func:`bag_types`: the bag's own, and for
    the types it lacks those of a typestore and folders (registered after opening, so that a
    bag storing some definitions but not all is read too)."""

    def __init__(self, path: Path, types: TypeResolution) -> None:
        self.types = types
        store = typestore_of(types.fielddefs) if types.store is not None else None
        self.r = AnyReader([path], default_typestore=store)

    def __enter__(self) -> AnyReader:
        r = self.r.__enter__()
        if self.types.store is not None:
            new = {k: v for k, v in self.types.fielddefs.items() if k not in r.typestore.fielddefs}
            if new:
                r.typestore.register(new)
        return r

    def __exit__(self, *exc: object) -> None:
        self.r.__exit__(*exc)  # type: ignore[arg-type]


def _unresolved_note(types: TypeResolution, counts: Mapping[str, list[Any]]) -> str | None:
    if not types.unresolved:
        return None
    which = [f"{t} ({', '.join(tp for tp, (s, _) in counts.items() if s == t) or 'no topic'})"
             for t in types.unresolved]
    return (f"no message definition for {'; '.join(which)}: the bag stores none and "
            f"{types.store} lacks them, so these topics cannot be decoded; add a folder with "
            "their .msg/.idl files to [types] paths in the config")


def summarize_rosbags(path: Path, fmt: str,
                      type_paths: Sequence[str | os.PathLike[str]] = ()) -> LogSummary:
    """Topics, types, counts and span of a ROS 1 bag or rosbag2 sqlite3 bag.

    ``type_paths``: folders of .msg/.idl definitions for the types a bag without stored
    definitions uses beyond its distro's standard ones.

    Raises
    ------
    LogError
        The bag cannot be opened (damaged index or database; says what was expected).
    """
    try:
        with _Named(path, fmt) as named:
            types = bag_types(named, fmt, type_paths)
            with _Reader(named, types) as r:
                counts: dict[str, list[Any]] = {}
                for c in r.connections:
                    counts.setdefault(c.topic, [c.msgtype, 0])[1] += int(c.msgcount)
                n = r.message_count
                start, end = (int(r.start_time), int(r.end_time) - 1) if n else (0, 0)
                files = tuple(sorted(path.glob("*.db3"))) if path.is_dir() else (path,)
                comp = _compression(r, fmt)
    except SttlogError:  # a bad [types] folder, a type without definition: as raised
        raise
    except (AnyReaderError, OSError, ValueError, KeyError) as err:
        if fmt == ROS1:
            from sttlog.io.rosbag.ros1_salvage import summarize_unindexed

            got = summarize_unindexed(path)
            if got is not None:
                return got
        raise _open_error(path, fmt, err) from err
    span = (end - start) / 1e9
    channels = tuple(ChannelInfo(t, s, k, (k - 1) / span if span > 0 and k > 1 else None)
                     for t, (s, k) in sorted(counts.items()))
    note = _unresolved_note(types, counts)
    return LogSummary(files=files, channels=channels, start_ns=start, end_ns=end,
                      compression=comp, truncated=(), notes=(note,) if note else (), fmt=fmt,
                      extra={"source": str(path), "types": types.as_dict(),
                             "type_paths": [str(p) for p in type_paths]})


def _compression(r: AnyReader, fmt: str) -> tuple[str, ...]:
    if fmt == ROS1:
        kinds = {str(getattr(ci, "compression", "none") or "none")
                 for x in r.readers for ci in getattr(x, "chunks", {}).values()}
        return tuple(sorted(kinds)) or ("none",)
    modes = {str(getattr(x, "compression_mode", "") or "none") for x in r.readers}
    return tuple(sorted(m.lower() for m in modes)) or ("none",)


def _guarded(gen: Iterable[tuple[str, str, int, Any]], notes: list[DecodeNote],
             where: str) -> Iterable[tuple[str, str, int, Any]]:
    try:
        yield from gen
    except Exception as err:  # a damaged chunk or page: keep what came before it
        notes.append(ReadWarning(
            WarningKind.DECODE_STOPPED, f"{where}: rosbags stopped at {type(err).__name__}: "
            f"{err}; kept the messages decoded before it"))


def _decode_open(r: AnyReader, fmt: str, requests: Mapping[str, FieldRequest],
                 schemas: Mapping[str, str], notes: list[DecodeNote], where: str
                 ) -> dict[str, TopicColumns]:
    """Raw messages per topic; each topic vectorised where its layout allows, else
    deserialised message by message."""
    from sttlog.io.rosbag.vector import decode_vectorised

    conns = [c for c in r.connections if c.topic in requests]
    raws: dict[str, list[bytes]] = {t: [] for t in requests}
    times: dict[str, list[int]] = {t: [] for t in requests}
    types: dict[str, set[str]] = {t: set() for t in requests}

    def gen() -> Iterable[tuple[str, str, int, Any]]:
        for con, t, raw in r.messages(connections=conns):
            yield con.topic, con.msgtype, int(t), raw

    total, stage = sum(int(c.msgcount) for c in conns), f"reading {Path(where).name}"
    for k, (topic, typ, t, raw) in enumerate(_guarded(gen(), notes, where)):
        if not k & 8191:  # a bar on a terminal (sttlog.io.progress)
            progress.report(stage, k, total)
        raws[topic].append(bytes(raw))
        times[topic].append(t)
        types[topic].add(typ)
    out: dict[str, TopicColumns] = {}
    slow: list[tuple[str, str, int, Any]] = []
    for topic, rr in raws.items():
        if not rr:
            continue
        typ = next(iter(types[topic]))
        req = requests[topic]
        cols = (decode_vectorised(r.typestore.fielddefs, typ, rr, req.arrays, fmt == ROS1)
                if len(types[topic]) == 1 else None)
        if cols is None:
            slow.extend((topic, typ, t, r.deserialize(raw, typ))
                        for t, raw in zip(times[topic], rr, strict=True))
            continue
        msg0 = r.deserialize(rr[0], typ)
        first = {}
        for f in req.first:
            v = get_path(msg0, f.split("."))
            first[f] = None if v is MISSING else v
        out[topic] = join_parts(topic, schemas.get(topic) or typ, ENGINE + " (vectorised)",
                                [np.asarray(times[topic], dtype=np.int64)], [cols], first)
    out.update(collect(slow, requests, schemas, ENGINE))
    return out


def _check_defined(types: TypeResolution, requests: Mapping[str, FieldRequest],
                   schemas: Mapping[str, str]) -> None:
    bad = [(t, schemas.get(t, "")) for t in requests if schemas.get(t, "") in types.unresolved]
    if bad:
        raise LogError(
            f"{', '.join(f'{t} ({s})' for t, s in bad)}: the bag stores no message definitions "
            f"and {types.store} does not define {', '.join(dict.fromkeys(s for _, s in bad))}; "
            "add a folder with the package's .msg/.idl files to [types] paths in the config"
        )


def _by_database(folder: Path, types: TypeResolution, requests: Mapping[str, FieldRequest],
                 schemas: Mapping[str, str], notes: list[DecodeNote]) -> dict[str, TopicColumns]:
    """Topics the folder reader returned no message of although metadata.yaml counts some,
    read from each .db3 file itself: rosbags pairs metadata.yaml's topics with the
    database's by their QoS too, and a converted or re-indexed bag may differ there."""
    parts: dict[str, list[TopicColumns]] = {}
    for db in sorted(folder.glob("*.db3")):
        with _Reader(db, types) as r:
            for t, cols in _decode_open(r, DB3, requests, schemas, notes, str(db)).items():
                parts.setdefault(t, []).append(cols)
    out = {t: join_parts(t, p[0].schema, p[0].engine, [c.log_time for c in p],
                         [dict(c.arrays) for c in p], dict(p[0].first))
           for t, p in parts.items()}
    if out:
        notes.append(f"{', '.join(out)}: read from the .db3 files directly (metadata.yaml's "
                     "topic records do not match the database's, e.g. their QoS)")
    return out


def _short_topics(path: Path, out: Mapping[str, TopicColumns], counts: Mapping[str, int],
                  fmt: str) -> list[ReadWarning]:
    """One warning naming the topics read with fewer messages than the bag's index counts:
    bytes the decoder skipped without a word (a bit flip in a ROS 1 bag's index or chunk),
    so that such a read is never taken for a whole one."""
    short = [f"{t} {len(c)} of {counts[t]}" for t, c in out.items()
             if len(c) < counts.get(t, 0)]
    if not short:
        return []
    fix = ("copy the bag again, or `rosbag reindex` a copy of it" if fmt == ROS1
           else "copy the bag again")
    return [ReadWarning(WarningKind.DAMAGED,
                        f"{path}: fewer messages read than the bag's index counts "
                        f"({', '.join(short)}): the others are missing (damaged?); {fix}")]


def decode_rosbags(
    path: Path, fmt: str, requests: Mapping[str, FieldRequest], schemas: Mapping[str, str],
    type_paths: Sequence[str | os.PathLike[str]] = (),
) -> tuple[dict[str, TopicColumns], list[DecodeNote]]:
    """Decode the requested fields of the requested topics of a ROS 1 or sqlite3 bag.

    Returns
    -------
    (dict topic -> TopicColumns, notes)
        Topics with at least one message, in log-time order; notes say where decoding
        stopped early (a ``DECODE_STOPPED`` ReadWarning: the messages before are kept).

    Raises
    ------
    LogError
        A requested topic whose type has no definition (stored, standard or given).
    """
    notes: list[DecodeNote] = []
    try:
        with _Named(path, fmt) as named:
            types = bag_types(named, fmt, type_paths)
            _check_defined(types, requests, schemas)
            with _Reader(named, types) as r:
                out = _decode_open(r, fmt, requests, schemas, notes, str(path))
                counts: dict[str, int] = {}
                for c in r.connections:  # a topic may have a connection per publisher
                    counts[c.topic] = counts.get(c.topic, 0) + int(c.msgcount)
                compressed = any(getattr(x, "compression_mode", None) for x in r.readers)
            lost = {t: q for t, q in requests.items() if t not in out and counts.get(t, 0)}
            if lost and fmt == DB3 and named.is_dir() and not compressed:
                out.update(_by_database(named, types, lost, schemas, notes))
    except SttlogError:  # a bad [types] folder, a type without definition: as raised
        raise
    except (AnyReaderError, OSError, ValueError, KeyError) as err:
        if fmt == ROS1:
            from sttlog.io.rosbag.ros1_salvage import decode_unindexed

            got = decode_unindexed(path, requests, schemas)
            if got is not None:
                return got
        raise _open_error(path, fmt, err) from err
    return out, notes


def summarize(det: Detected, type_paths: Sequence[str | os.PathLike[str]] = ()) -> LogSummary:
    """Summarize a detected ROS 1 bag or rosbag2 sqlite3 bag (file or folder)."""
    return summarize_rosbags(det.path, det.fmt, type_paths)


def decode(summary: LogSummary, requests: Mapping[str, FieldRequest],
           schemas: Mapping[str, str], engine: str = "rosbags",
           ) -> tuple[dict[str, TopicColumns], list[DecodeNote]]:
    """Decode a summarized bag (``engine`` is ignored: rosbags reads every bag)."""
    src = summary.extra.get("source")
    path = Path(src) if src else summary.files[0]
    out, notes = decode_rosbags(path, summary.fmt, requests, schemas,
                                summary.extra.get("type_paths", ()))
    counts: dict[str, int] = {}
    for c in summary.channels:
        counts[c.topic] = counts.get(c.topic, 0) + int(c.count)
    # the index read or the record-by-record salvage: either may return less than the index
    # counts without an error
    return out, [*notes, *_short_topics(path, out, counts, summary.fmt)]
