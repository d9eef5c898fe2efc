"""Damaged MCAP files are refused with a clear error before any decoder reads them.

The Rust reader span forever on a garbled uncompressed chunk, and returned garbage from a
garbled zstd chunk without a word; both are now caught by the chunk scan.
"""

import functools
import random
import struct
import tracemalloc

import pytest
from mcap.reader import make_reader

from sttlog.errors import LogError
from sttlog.io import LogWarning, read_flightlog
from sttlog.io.mcap.integrity import MAGIC, OP_CHUNK, RecordWalk, check_mcap, scan_mcap
from sttlog.io.mcap.salvage import salvage_partial_chunk
from sttlog.sim import SimConfig, simulate, write_mcap


@pytest.fixture(scope="module", params=["none", "zstd", "lz4"])
def log(request, tmp_path_factory):
    path = tmp_path_factory.mktemp("integ") / f"f_{request.param}.mcap"
    write_mcap(simulate(SimConfig(seed=4, duration=40.0)), path, compression=request.param,
               chunk_size=64 << 10)
    return path


def _chunks(data: bytes) -> list[tuple[int, int]]:
    """(offset, length) of the top-level chunk records."""
    out, off = [], len(MAGIC)
    while off + 9 <= len(data):
        op, ln = struct.unpack_from("<BQ", data, off)
        if op == OP_CHUNK:
            out.append((off, ln))
        if op == 0x02:  # footer
            break
        off += 9 + ln
    return out


def _garble(src, dst, n=3000, which=1):
    data = bytearray(src.read_bytes())
    off, ln = _chunks(bytes(data))[which]
    start = off + 9 + ln // 2
    rng = random.Random(1)
    for i in range(start, start + min(n, ln // 3)):
        data[i] = rng.randrange(256)
    dst.write_bytes(bytes(data))
    return off


def test_a_clean_file_passes_the_scan(log):
    res = scan_mcap(log)
    assert res.clean and res.n_chunks >= 3 and not res.truncated


def test_a_garbled_chunk_is_a_clear_error_naming_it(log, tmp_path):
    bad = tmp_path / "bad.mcap"
    off = _garble(log, bad)
    res = scan_mcap(bad)
    assert [b.offset for b in res.bad_chunks] == [off]
    with pytest.raises(LogError, match=rf"damaged: 1 of {res.n_chunks} chunks .* byte {off}"):
        read_flightlog(bad, engine="rerun")  # the scan of every chunk
    with pytest.raises(LogError, match=rf"damaged: the chunk at byte {off} "):
        read_flightlog(bad)  # the index read checks the chunks it reads
    with pytest.raises(LogError, match="damaged"):
        read_flightlog(bad, engine="mcap_ros2")


def test_a_truncated_file_passes_and_its_complete_part_loads(log, tmp_path):
    data = log.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.6)])
    res = scan_mcap(cut)
    assert res.truncated and res.clean
    with pytest.warns(LogWarning, match="cut short"):
        flight = read_flightlog(cut)
    assert 0 < len(flight.table) < len(read_flightlog(log).table)


def test_records_are_walked_when_no_crc_was_stored(tmp_path):
    path = tmp_path / "nocrc.mcap"
    write_mcap(simulate(SimConfig(seed=4, duration=20.0)), path, compression="none",
               chunk_size=32 << 10)
    data = bytearray(path.read_bytes())
    off, _ = _chunks(bytes(data))[1]
    crc_at = off + 9 + 24  # opcode+length, then start/end time and uncompressed size
    data[crc_at : crc_at + 4] = b"\0\0\0\0"  # "no CRC"
    path.write_bytes(bytes(data))
    assert scan_mcap(path).clean  # still consistent without its CRC
    # a first record inside the chunk now claims far more bytes than the chunk holds
    rec = off + 9 + 24 + 4 + 4 + 0 + 8  # ... crc, compression "" (u32 0), records length
    data[rec + 1 : rec + 9] = struct.pack("<Q", 1 << 40)
    path.write_bytes(bytes(data))
    with pytest.raises(LogError, match="runs past"):
        check_mcap(path)
    # why the scan walks them itself: mcap's breakup_chunk takes the length as given and
    # returns one "message" holding the rest of the chunk, without a word
    from mcap.reader import breakup_chunk
    from mcap.records import Chunk

    with open(path, "rb") as fh:
        walk = RecordWalk(fh, path.stat().st_size)
        chunk = dict(walk.chunks())[off]
    assert isinstance(chunk, Chunk)
    recs = breakup_chunk(chunk, validate_crc=True)
    assert len(recs) == 1 and len(recs[0].data) == chunk.uncompressed_size - 9 - 22


def test_a_file_that_is_not_mcap_is_named(tmp_path):
    f = tmp_path / "x.mcap"
    f.write_bytes(b"hello world, not an mcap")
    assert scan_mcap(f).framing_error == "not an MCAP file"


# ------------------------------------------------ three chunks, checked against mcap's index
@functools.cache
def _flight20():
    return simulate(SimConfig(seed=4, duration=20.0))


def _three_chunks(tmp_path, compression="zstd"):
    """A 20 s flight in exactly three chunks, and their index entries (mcap's summary)."""
    path = tmp_path / f"three_{compression}.mcap"
    write_mcap(_flight20(), path, compression=compression, chunk_size=300 << 10)
    with open(path, "rb") as fh:
        idx = sorted(make_reader(fh).get_summary().chunk_indexes,
                     key=lambda c: c.chunk_start_offset)
    assert len(idx) == 3
    return path, idx


def _patch(path, dst, at, value: bytes):
    data = bytearray(path.read_bytes())
    data[at : at + len(value)] = value
    dst.write_bytes(bytes(data))
    return dst


def _records_length_at(ci) -> int:
    """File offset of a chunk's u64 ``records`` length (after opcode, length, times, size,
    CRC and the compression string)."""
    return ci.chunk_start_offset + 9 + 8 + 8 + 8 + 4 + 4 + len(ci.compression)


def test_the_walk_finds_exactly_the_chunks_mcap_indexes(log):
    with open(log, "rb") as fh:
        summary = make_reader(fh).get_summary()
    size = log.stat().st_size
    with open(log, "rb") as fh:
        walk = RecordWalk(fh, size)
        got = [(off, len(chunk.data)) for off, chunk in walk.chunks()]
    assert got == sorted((c.chunk_start_offset, c.compressed_size)
                         for c in summary.chunk_indexes)
    assert walk.end_offset == size - len(MAGIC) and not walk.truncated  # footer, then magic


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_garbled_data_in_the_middle_chunk_is_named_and_no_decoder_sees_it(
        tmp_path, monkeypatch, compression):
    from sttlog.io.mcap import rerun_engine, ros2_decode

    src, idx = _three_chunks(tmp_path, compression)
    mid = idx[1]
    rng = random.Random(3)
    junk = bytes(rng.randrange(256) for _ in range(300))
    bad = _patch(src, tmp_path / "bad.mcap", mid.chunk_start_offset + mid.chunk_length // 2,
                 junk)
    calls = []
    monkeypatch.setattr(rerun_engine, "decode", lambda *a, **k: calls.append("rerun"))
    monkeypatch.setattr(ros2_decode, "decode", lambda *a, **k: calls.append("mcap_ros2"))
    with pytest.raises(LogError, match=rf"damaged: 1 of 3 chunks .*\(first at byte "
                                       rf"{mid.chunk_start_offset}: "):
        read_flightlog(bad, engine="rerun")
    with pytest.raises(LogError, match=rf"damaged: the chunk at byte {mid.chunk_start_offset} "):
        read_flightlog(bad)
    assert calls == []  # the Rust reader never saw the chunk, so it cannot hang on it


def test_a_chunk_whose_records_length_is_garbled_is_named(tmp_path):
    src, idx = _three_chunks(tmp_path)
    mid = idx[1]
    at = _records_length_at(mid)
    (n,) = struct.unpack_from("<Q", src.read_bytes(), at)
    bad = _patch(src, tmp_path / "bad.mcap", at, struct.pack("<Q", n + 100))
    res = scan_mcap(bad)
    assert [(b.offset, b.reason) for b in res.bad_chunks] == [
        (mid.chunk_start_offset, "a length field inside the chunk record runs past its end")]
    assert res.n_chunks == 3 and res.framing_error is None  # the walk went on, aligned
    # why the walk has its own bounds: mcap's StreamReader trusts the field, reads the next
    # 100 bytes (the following records) into the chunk's data without a word, then reads
    # the rest misaligned and ends as if the file had been cut short
    from mcap.exceptions import EndOfFile
    from mcap.records import Chunk
    from mcap.stream_reader import StreamReader

    chunks = []
    with open(bad, "rb") as fh, pytest.raises(EndOfFile):
        for rec in StreamReader(fh, emit_chunks=True).records:
            chunks += [rec] if isinstance(rec, Chunk) else []
    assert len(chunks[1].data) == mid.compressed_size + 100


@pytest.mark.parametrize("value", [2**63, 2**34])
@pytest.mark.parametrize("field", ["record", "records", "uncompressed_size"])
def test_a_length_field_of_2_63_is_an_error_not_an_allocation(tmp_path, field, value):
    src, idx = _three_chunks(tmp_path)
    off = idx[1].chunk_start_offset
    at = {"record": off + 1, "records": _records_length_at(idx[1]),
          "uncompressed_size": off + 9 + 16}[field]
    bad = _patch(src, tmp_path / "bad.mcap", at, struct.pack("<Q", value))
    tracemalloc.start()
    try:
        with pytest.raises(LogError, match=rf"damaged: .*\b{off}\b"):
            check_mcap(bad)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    # (a plain file read of 2**34 bytes asks for 16 GiB, and the OS grants it)
    assert peak < 16 << 20


def test_a_cut_short_file_is_not_an_excuse_for_an_absurd_length(tmp_path):
    src, idx = _three_chunks(tmp_path)
    last = idx[2]
    data = bytearray(src.read_bytes()[: last.chunk_start_offset + last.chunk_length // 2])
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(bytes(data))
    res = scan_mcap(cut)  # a plain cut: the complete part is readable
    assert res.clean and res.truncated and res.end_offset == last.chunk_start_offset
    data[last.chunk_start_offset + 1 : last.chunk_start_offset + 9] = struct.pack("<Q", 2**62)
    cut.write_bytes(bytes(data))
    with pytest.raises(LogError, match=rf"damaged: record at offset {last.chunk_start_offset}"):
        check_mcap(cut)


def test_a_chunk_running_past_the_end_of_a_complete_file_is_damage_not_a_cut(tmp_path):
    src, idx = _three_chunks(tmp_path)
    mid = idx[1]
    size = src.stat().st_size
    bad = _patch(src, tmp_path / "bad.mcap", mid.chunk_start_offset + 1,
                 struct.pack("<Q", size))  # plausible, but past the end magic
    with pytest.raises(LogError, match=rf"record at offset {mid.chunk_start_offset} claims "
                                       rf"{size} bytes, past the end of the file"):
        check_mcap(bad)


@pytest.mark.parametrize("compression", ["none", "zstd"])
def test_salvage_returns_the_leading_messages_of_the_cut_chunk(tmp_path, compression):
    from mcap.exceptions import EndOfFile
    from mcap.reader import breakup_chunk
    from mcap.records import Chunk, Message
    from mcap.stream_reader import StreamReader

    src, idx = _three_chunks(tmp_path, compression)
    mid = idx[1]
    with open(src, "rb") as fh:
        chunks = [r for r in StreamReader(fh, emit_chunks=True).records if isinstance(r, Chunk)]
    whole = [(m.channel_id, m.log_time, m.data) for m in breakup_chunk(chunks[1])
             if isinstance(m, Message)]
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(src.read_bytes()[: mid.chunk_start_offset + mid.chunk_length // 2])
    # mcap's own reader drops the cut chunk whole: only the first chunk's messages
    n_first = sum(isinstance(m, Message) for m in breakup_chunk(chunks[0]))
    seen = 0
    with open(cut, "rb") as fh, pytest.raises(EndOfFile):
        for rec in StreamReader(fh).records:
            seen += isinstance(rec, Message)
    assert seen == n_first
    got = salvage_partial_chunk(cut)
    assert got is not None and got.offset == mid.chunk_start_offset
    assert got.messages == whole[: len(got.messages)]  # byte for byte, in order
    if compression == "none":  # every record before the cut byte: about half the chunk
        assert 0.4 * len(whole) < len(got.messages) < 0.6 * len(whole)
    else:  # the finished zstd blocks only
        assert len(got.messages) < len(whole)


def test_a_file_cut_in_a_message_index_longer_than_the_file_is_cut_short(tmp_path):
    from mcap_bags import times, write_bag

    # one zstd chunk of small alike messages: its message index (16 bytes a message) is
    # longer than the compressed chunk, so a cut inside it leaves a record longer than the
    # file (as in rosbag2's own short test bags)
    msgs = [(t, {"data": 1.0}) for t in times(20000, rate=50.0)]
    src = write_bag(tmp_path / "one.mcap", {"/rudder": ("std_msgs/msg/Float64", msgs)},
                    chunk_size=1 << 24)
    with open(src, "rb") as fh:
        (ci,) = make_reader(fh).get_summary().chunk_indexes
    (mi_at,) = ci.message_index_offsets.values()
    cut_at = mi_at + ci.message_index_length // 2
    assert ci.message_index_length > cut_at  # the record claims more than the cut file
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(src.read_bytes()[:cut_at])
    res = check_mcap(cut)
    assert res.truncated and res.n_chunks == 1 and res.end_offset == mi_at
