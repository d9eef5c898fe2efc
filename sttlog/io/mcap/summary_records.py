"""An MCAP file's summary section, parsed with ``struct`` into the ``mcap`` package's records.

``mcap.reader.make_reader(fh).get_summary()`` reads each field of each record with its own
Python call: about 25 us per chunk index, so 40 ms for a 2 GB bag of 1,500 chunks, which is
as long as decoding its flight topics. This reads the section in one piece and unpacks the
records the readers use (Schema, Channel, Statistics, ChunkIndex) with ``struct``, into the
same ``mcap.records`` types in an ``mcap.summary.Summary``. Anything it does not expect
(an unknown opcode in the summary section, a record that does not parse) raises
:class:`Unparsed`, and the caller uses the ``mcap`` package's own parser.

MCAP format (https://mcap.dev/spec): Footer (opcode 0x02) = summary_start u64,
summary_offset_start u64, summary_crc u32; strings are u32 length + UTF-8; maps are u32
byte length + entries.
"""

from __future__ import annotations

import struct
from typing import BinaryIO

from mcap.records import Channel, ChunkIndex, Schema, Statistics
from mcap.summary import Summary

_MAGIC_LEN = 8
_FOOTER_LEN = 1 + 8 + 8 + 8 + 4
_SCHEMA, _CHANNEL, _CHUNK_INDEX, _STATISTICS = 0x03, 0x04, 0x08, 0x0B
#: Summary records this parser skips (attachment and metadata indexes, summary offsets).
_SKIPPED = {0x0A, 0x0D, 0x0E, 0x02}


class Unparsed(ValueError):
    """This parser cannot read the summary section (the ``mcap`` package's parser may)."""




def _str(buf: bytes, p: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", buf, p)
    return buf[p + 4 : p + 4 + n].decode(), p + 4 + n


def _map_str(buf: bytes, p: int) -> tuple[dict[str, str], int]:
    (n,) = struct.unpack_from("<I", buf, p)
    end, p = p + 4 + n, p + 4
    out = {}
    while p < end:
        k, p = _str(buf, p)
        v, p = _str(buf, p)
        out[k] = v
    if p != end:
        raise Unparsed
    return out, end


def _records(buf: bytes) -> Summary:
    s = Summary()
    p, n = 0, len(buf)
    unpack = struct.unpack_from
    while p < n:
        op, ln = unpack("<BQ", buf, p)
        c, p = p + 9, p + 9 + ln
        if p > n:
            raise Unparsed
        if op == _CHUNK_INDEX:
            t0, t1, start, length, mlen = unpack("<QQQQI", buf, c)
            c += 36
            if mlen % 10:
                raise Unparsed
            offsets = dict(struct.iter_unpack("<HQ", buf[c : c + mlen]))
            c += mlen
            mi_len, clen = unpack("<QI", buf, c)
            c += 12
            comp = buf[c : c + clen].decode()
            csize, usize = unpack("<QQ", buf, c + clen)
            s.chunk_indexes.append(ChunkIndex(
                chunk_length=length, chunk_start_offset=start, compression=comp,
                compressed_size=csize, message_end_time=t1, message_index_length=mi_len,
                message_index_offsets=offsets, message_start_time=t0,
                uncompressed_size=usize))
        elif op == _CHANNEL:
            cid, sid = unpack("<HH", buf, c)
            topic, c = _str(buf, c + 4)
            enc, c = _str(buf, c)
            meta, c = _map_str(buf, c)
            s.channels[cid] = Channel(id=cid, topic=topic, message_encoding=enc,
                                      metadata=meta, schema_id=sid)
        elif op == _SCHEMA:
            (sid,) = unpack("<H", buf, c)
            name, c = _str(buf, c + 2)
            enc, c = _str(buf, c)
            (dlen,) = unpack("<I", buf, c)
            s.schemas[sid] = Schema(id=sid, data=buf[c + 4 : c + 4 + dlen], encoding=enc,
                                    name=name)
        elif op == _STATISTICS:
            mc, sc, chc, ac, mdc, ckc, t0, t1, clen = unpack("<QHIIIIQQI", buf, c)
            c += 46
            if clen % 10:
                raise Unparsed
            counts = dict(struct.iter_unpack("<HQ", buf[c : c + clen]))
            s.statistics = Statistics(
                attachment_count=ac, channel_count=chc, channel_message_counts=counts,
                chunk_count=ckc, message_count=mc, message_end_time=t1, message_start_time=t0,
                metadata_count=mdc, schema_count=sc)
        elif op not in _SKIPPED:
            raise Unparsed
    return s


def read_summary(fh: BinaryIO, size: int) -> Summary | None:
    """The summary of the MCAP file open as ``fh`` (``size`` bytes): attachment and
    metadata indexes left empty; None when the file has no summary section.

    Raises
    ------
    Unparsed
        This parser cannot read it (no footer where expected, a record it does not expect):
        use ``mcap``'s.
    """
    if size < 2 * _MAGIC_LEN + _FOOTER_LEN:
        raise Unparsed("too short for a footer")
    fh.seek(size - _MAGIC_LEN - _FOOTER_LEN)
    foot = fh.read(_FOOTER_LEN)
    if len(foot) != _FOOTER_LEN or foot[0] != 0x02:
        raise Unparsed("no footer")
    start, offsets, _crc = struct.unpack_from("<QQI", foot, 9)
    if start == 0:
        return None
    end = offsets if offsets else size - _MAGIC_LEN - _FOOTER_LEN
    if not (_MAGIC_LEN <= start <= end <= size):
        raise Unparsed("summary offsets outside the file")
    fh.seek(start)
    try:
        return _records(fh.read(end - start))
    except (struct.error, UnicodeDecodeError) as err:
        raise Unparsed(str(err)) from None
