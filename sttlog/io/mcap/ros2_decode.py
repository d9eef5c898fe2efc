"""The reference decoder: mcap + mcap_ros2, one Python object per message.

Slow (tens of thousands of messages per second) but independent of the Rust reader: used
where that reader cannot decode a topic or a file, and in tests to prove both engines give
the same FlightLog.
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from mcap.reader import NonSeekingReader, make_reader
from mcap.records import Channel, Schema
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory

from sttlog.io.columns import FieldRequest, TopicColumns
from sttlog.io.mcap.files import ends_with_magic
from sttlog.io.mcap.salvage import Salvage
from sttlog.io.ros.collect import collect

ENGINE = "mcap_ros2"


def decode(
    path: str | os.PathLike[str], requests: Mapping[str, FieldRequest],
    schemas: Mapping[str, str] | None = None,
) -> tuple[dict[str, TopicColumns], list[str]]:
    """Decode the requested fields of the requested topics of one .mcap file with mcap_ros2.

    Returns the topics (those with at least one message) and warnings; a file cut short
    yields every message decoded before the cut, with a warning.
    """
    warnings: list[str] = []

    def messages(reader: Any) -> Iterator[tuple[str, str, int, Any]]:
        try:
            for schema, channel, message, ros in reader.iter_decoded_messages(
                topics=list(requests), log_time_order=False  # sorted by join_parts
            ):
                yield (channel.topic, schema.name if schema is not None else "",
                       message.log_time, ros)
        except Exception as err:  # truncated or corrupt: keep what was decoded
            warnings.append(f"{os.fspath(path)}: mcap_ros2 stopped at {type(err).__name__}: "
                            f"{err}; kept the messages decoded before it")

    with open(path, "rb") as fh:
        factories = [DecoderFactory()]
        # a file cut short has no summary to seek with: read it front to back
        reader = (make_reader(fh, decoder_factories=factories) if ends_with_magic(Path(path))
                  else NonSeekingReader(fh, decoder_factories=factories))
        out = collect(messages(reader), requests, schemas or {}, ENGINE)
    return out, warnings


def decode_salvaged(
    path: str | os.PathLike[str], salvage: Salvage, requests: Mapping[str, FieldRequest],
    schemas: Mapping[str, str] | None = None,
) -> dict[str, TopicColumns]:
    """Decode the messages salvaged from a cut chunk (:mod:`sttlog.io.mcap.salvage`).

    Channel and schema definitions come from the complete part of the file (read front to
    back) and from the partial chunk itself.
    """
    chans: dict[int, tuple[str, int, str]] = {}
    defs: dict[int, Schema] = {}
    with open(path, "rb") as fh:
        try:
            for rec in StreamReader(fh).records:
                if isinstance(rec, Channel):
                    chans[rec.id] = (rec.topic, rec.schema_id, rec.message_encoding)
                elif isinstance(rec, Schema):
                    defs[rec.id] = rec
        except Exception:  # the cut: everything before it has been seen
            pass
    chans.update(salvage.channels)
    for sid, (name, enc, data) in salvage.schemas.items():
        defs[sid] = Schema(id=sid, name=name, encoding=enc, data=data)
    factory = DecoderFactory()
    decoders: dict[int, Any] = {}

    def messages() -> Iterator[tuple[str, str, int, Any]]:
        for cid, log_time, data in salvage.messages:
            topic, sid, enc = chans.get(cid, ("", 0, ""))
            if topic not in requests or sid not in defs:
                continue
            if cid not in decoders:
                decoders[cid] = factory.decoder_for(enc, defs[sid])
            if decoders[cid] is not None:
                yield topic, defs[sid].name, log_time, decoders[cid](data)

    return collect(messages(), requests, schemas or {}, ENGINE + " (salvaged)")
