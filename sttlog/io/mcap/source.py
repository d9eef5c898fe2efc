"""The MCAP source family: ROS 2 .mcap files and rosbag2 folders of split .mcap files.

Summary: the ``mcap`` package's summary section where there is one; a file without (cut
short, or written without a summary) is scanned record by record, and the summary says so.
Decoding (``engine="auto"``, the default): a file with chunk and message indexes is read
through them, only where the role topics are, and decoded from CDR with numpy, a whole
chunk's messages of a topic at once (:mod:`sttlog.io.mcap.indexed`); a topic whose layout
changes from message to message, and a file without indexes, go to the Rust reader (rerun),
with mcap_ros2 for what it cannot decode; damaged chunks are refused first
(:mod:`sttlog.io.mcap.integrity`).
"""

from __future__ import annotations

import os
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from mcap.exceptions import McapError
from mcap.reader import breakup_chunk, make_reader
from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import StreamReader
from mcap.summary import Summary

from sttlog.errors import LogError
from sttlog.io import progress
from sttlog.io.columns import FieldRequest, TopicColumns, join_parts
from sttlog.io.detect import Detected
from sttlog.io.mcap.files import ends_with_magic, resolve_files
from sttlog.io.mcap.integrity import check_mcap
from sttlog.io.mcap.salvage import salvage_partial_chunk
from sttlog.io.mcap.summary_records import Unparsed, read_summary
from sttlog.io.readinfo import ReadWarning, WarningKind
from sttlog.io.summary import ChannelInfo, LogSummary

ENGINES = ("auto", "rerun", "index", "mcap_ros2")
#: In the index read of ``engine="auto"``, a topic whose messages do not share one byte
#: layout is left to the Rust reader when it has more messages than this (rosbags'
#: message-by-message decoding is ~20x slower than the Rust reader's).
PER_MESSAGE_MAX = 2000


def summarize(det: Detected, type_paths: Sequence[str | os.PathLike[str]] = ()
              ) -> LogSummary:
    """Summarize a detected MCAP file or rosbag2 MCAP folder (``type_paths`` is for bags: the log
    carries its own definitions)."""
    return summarize_mcap(det.path)


@dataclass(frozen=True)
class _FileSummary:
    channels: dict[str, tuple[str, int]]
    start_ns: int
    end_ns: int
    compression: set[str]
    note: str | None
    truncated: bool
    index: Summary | None = None  # the mcap package's summary, for the index read


def _one(path: Path) -> _FileSummary:
    summary = None
    try:
        with open(path, "rb") as fh:
            try:
                summary = read_summary(fh, path.stat().st_size)  # fast
            except Unparsed:  # not what the fast parser expects: the mcap package's
                fh.seek(0)
                summary = make_reader(fh).get_summary()
    except (McapError, ValueError, OSError, EOFError):
        summary = None
    truncated = not ends_with_magic(path)
    if summary is not None and summary.statistics is not None:
        st = summary.statistics
        chans: dict[str, tuple[str, int]] = {}
        for cid, ch in summary.channels.items():
            sch = summary.schemas.get(ch.schema_id)
            prev = chans.get(ch.topic, ("", 0))
            chans[ch.topic] = (sch.name if sch else "",
                               prev[1] + st.channel_message_counts.get(cid, 0))
        comp = {ci.compression or "none" for ci in summary.chunk_indexes}
        return _FileSummary(chans, st.message_start_time, st.message_end_time, comp, None,
                            truncated, summary if not truncated else None)
    chans, start, end, comp, complete = _scan(path)
    why = "cut short (no summary, no end magic)" if truncated or not complete \
        else "written without a summary"
    note = (f"{path.name}: {why}; scanned front to back, counting the messages of the "
            f"complete chunks ({sum(n for _, n in chans.values())})")
    cut = salvage_partial_chunk(path) if truncated or not complete else None
    if cut is not None and cut.messages:
        note += (f"; the chunk cut at byte {cut.offset} holds {len(cut.messages)} more "
                 "complete messages (read too)")
    return _FileSummary(chans, start, end, comp or {"none"}, note, truncated or not complete)


def _scan(path: Path) -> tuple[dict[str, tuple[str, int]], int, int, set[str], bool]:
    """Count messages per topic by reading every record (no summary needed, no decoding).

    Returns (topic -> (type, count), first and last log time ns, chunk compressions, whether
    the scan reached the end of the file cleanly).
    """
    schemas: dict[int, str] = {}
    topic_of: dict[int, str] = {}
    counts: dict[int, int] = {}
    comp: set[str] = set()
    start, end = 2**63 - 1, 0
    complete = True

    def take(rec: object) -> None:
        nonlocal start, end
        if isinstance(rec, Message):
            counts[rec.channel_id] = counts.get(rec.channel_id, 0) + 1
            start, end = min(start, rec.log_time), max(end, rec.log_time)
        elif isinstance(rec, Schema):
            schemas[rec.id] = rec.name
        elif isinstance(rec, Channel):
            topic_of[rec.id] = rec.topic
            schemas.setdefault(-rec.id - 1, "")
            counts.setdefault(rec.id, 0)
            chan_schema[rec.id] = rec.schema_id

    chan_schema: dict[int, int] = {}
    with open(path, "rb") as fh:
        try:
            for rec in StreamReader(fh, emit_chunks=True).records:
                if isinstance(rec, Chunk):
                    comp.add(rec.compression or "none")
                    for inner in breakup_chunk(rec):
                        take(inner)
                else:
                    take(rec)
        except Exception:  # cut short or corrupt tail: keep what was complete
            complete = False
    out: dict[str, tuple[str, int]] = {}
    for cid, topic in topic_of.items():
        prev = out.get(topic, ("", 0))
        out[topic] = (schemas.get(chan_schema.get(cid, -1), ""), prev[1] + counts.get(cid, 0))
    if end == 0:
        start = 0
    return out, start, end, comp, complete


def summarize_mcap(path: str | os.PathLike[str]) -> LogSummary:
    """Summarize a .mcap file or rosbag2 folder (see :func:`resolve_files`)."""
    files = resolve_files(path)
    parts = [_one(f) for f in files]
    counts: dict[str, list] = {}
    for p in parts:
        for topic, (schema, n) in p.channels.items():
            if topic in counts and counts[topic][0] != schema:
                raise LogError(f"topic {topic} changes type between split files: "
                               f"{counts[topic][0]} then {schema}")
            counts.setdefault(topic, [schema, 0])[1] += n
    starts = [p.start_ns for p in parts if p.end_ns > 0]
    ends = [p.end_ns for p in parts if p.end_ns > 0]
    start, end = (min(starts), max(ends)) if starts else (0, 0)
    span = (end - start) / 1e9
    channels = tuple(
        ChannelInfo(t, s, n, (n - 1) / span if span > 0 and n > 1 else None)
        for t, (s, n) in sorted(counts.items())
    )
    truncated = tuple(f for f, p in zip(files, parts, strict=True) if p.truncated)
    return LogSummary(
        files=files, channels=channels, start_ns=start, end_ns=end,
        compression=tuple(sorted(set().union(*(p.compression for p in parts)))),
        truncated=truncated,
        notes=tuple(p.note for p in parts if p.note),
        file_counts=tuple({t: n for t, (_, n) in p.channels.items()} for p in parts),
        warnings=tuple(ReadWarning(WarningKind.CUT_SHORT, f"{f.name} was cut short (no "
                                   "summary, no end magic): loaded the complete messages "
                                   "before the cut") for f in truncated),
        # per file, the parsed summary section (None: none), so that the index read does not
        # parse it again
        extra={"mcap_index": tuple(p.index for p in parts)},
    )


def check(summary: LogSummary, topics: Collection[str]) -> None:
    """Check the files for damage as reading ``topics`` would (``sttlog info``): the index
    read's checks where the default reader takes that path (a file with its indexes: it
    reads those topics' records), else the scan of every chunk.

    Raises
    ------
    LogError
        A damaged chunk (its byte offset and what failed).
    """
    from sttlog.io.mcap import indexed

    index = summary.extra.get("mcap_index", ())
    wanted = dict.fromkeys(topics)
    for i, f in enumerate(summary.files):
        idx = index[i] if i < len(index) else None
        if wanted and f not in summary.truncated and indexed.usable(idx):
            indexed.read_raw(f, idx, wanted)
        else:
            check_mcap(f)


def _concat_files(parts: list[TopicColumns]) -> TopicColumns:
    first = parts[0]
    if len(parts) == 1:
        return first  # one file: its columns as they are (no copy)
    return join_parts(first.topic, first.schema, " + ".join(dict.fromkeys(p.engine for p in parts)),
                      [p.log_time for p in parts], [dict(p.arrays) for p in parts],
                      dict(first.first))


def _rust_decode(f: Path, requests: Mapping[str, FieldRequest], schemas: Mapping[str, str],
                 notes: list[str]) -> dict[str, TopicColumns]:
    """The Rust reader's columns of ``requests`` in ``f`` ({} and a note if it fails; the
    caller decodes what is missing with mcap_ros2). Imports rerun only when called."""
    from sttlog.io.mcap import rerun_engine

    try:
        return dict(rerun_engine.decode(f, requests, schemas))
    except rerun_engine.EngineError as err:
        notes.append(f"{f.name}: the Rust reader failed ({err}); decoded with mcap_ros2")
        return {}

def decode(
    summary: LogSummary, requests: Mapping[str, FieldRequest], schemas: Mapping[str, str],
    engine: str = "auto",
) -> tuple[dict[str, TopicColumns], list[str]]:
    """Decode ``requests`` (topic -> fields) from every file of the log.

    ``engine="auto"``: the index read (:mod:`sttlog.io.mcap.indexed`) wherever the file has
    its indexes, with the Rust reader for the topics it cannot vectorise (more than
    :data:`PER_MESSAGE_MAX` messages of changing layout) and for files without indexes;
    ``"rerun"``: the Rust reader, or the index read for a file whose role topics are a small
    part of its bytes; ``"index"``: the index read wherever the file has its indexes;
    ``"mcap_ros2"``: the reference decoder only. Any file or topic the others cannot decode
    is decoded with mcap_ros2 (said in the notes).
    """
    # the decoders load numba and mcap_ros2: here, so that summarize() needs none; the Rust
    # reader (rerun, pyarrow: 0.35 s of imports) only where a topic needs it (_rust_decode)
    from sttlog.io.mcap import indexed, ros2_decode

    if engine not in ENGINES:
        raise LogError(f"engine must be one of {ENGINES}, got {engine!r}")
    per_topic: dict[str, list[TopicColumns]] = {t: [] for t in requests}
    notes: list[str] = []
    index = summary.extra.get("mcap_index", ())
    for i, f in enumerate(summary.files):
        if len(summary.files) > 1:
            progress.report("decoding the split files", i, len(summary.files))
        expected = summary.file_counts[i] if summary.file_counts else {}
        got: dict[str, TopicColumns] = {}
        idx = index[i] if i < len(index) else None
        by_index = engine != "mcap_ros2" and (
            indexed.usable(idx) if engine in ("index", "auto")
            else indexed.worthwhile(idx, requests))
        if engine == "index" and not by_index:
            notes.append(f"{f.name}: no chunk and message indexes to read by; decoded with "
                         "the Rust reader")
        if by_index:
            # the index read checks what it reads (indexed module docstring); the full scan
            # would read every chunk, which is what this path avoids
            got, info = indexed.decode(f, idx, requests, schemas,
                                       PER_MESSAGE_MAX if engine == "auto" else None)
            notes.append(info.note(f.name))
            rest = {t: r for t, r in requests.items()
                    if (len(got[t]) if t in got else 0) < expected.get(t, 0)}
            if engine == "auto" and rest:
                # topics of changing layout: the Rust reader, after the scan of every chunk
                # (it reads them all)
                check_mcap(f)
                got.update(_rust_decode(f, rest, schemas, notes))
        else:
            # refuse damaged chunks before any decoder sees them: the Rust reader can spin
            # forever on a garbled chunk, and either engine can return garbage from one. It
            # reads every chunk, whatever its topic filter, so every chunk is checked.
            check_mcap(f)
            if engine != "mcap_ros2":
                got = _rust_decode(f, requests, schemas, notes)
        # topics the first engine returned fewer messages of than the file holds (a type it
        # cannot reflect, chunks without message indexes, ...): decode those with mcap_ros2
        if engine != "mcap_ros2":
            todo = {t: r for t, r in requests.items()
                    if (len(got[t]) if t in got else 0) < expected.get(t, 0)}
        else:
            todo = dict(requests)
        if todo:
            more, warns = ros2_decode.decode(f, todo, schemas)
            notes.extend(warns)
            if engine != "mcap_ros2":
                what = "the index read" if by_index else "the Rust reader"
                notes.extend(f"{f.name} {t}: {what} returned "
                             f"{len(got[t]) if t in got else 0} of {expected.get(t, 0)} "
                             "messages; decoded with mcap_ros2" for t in more)
            got.update(more)
        if f in summary.truncated:
            cut = salvage_partial_chunk(f)
            if cut is not None and cut.messages:
                more = ros2_decode.decode_salvaged(f, cut, requests, schemas)
                for t, cols in more.items():
                    got[t] = _concat_files([got[t], cols]) if t in got else cols
                notes.append(f"{f.name}: salvaged {len(cut.messages)} complete messages "
                             f"from the chunk cut at byte {cut.offset}")
        for t, cols in got.items():
            per_topic[t].append(cols)
    out = {t: _concat_files(p) for t, p in per_topic.items() if p}
    return out, notes
