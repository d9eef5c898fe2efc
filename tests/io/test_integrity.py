"""Damaged MCAP files are refused with a clear error before any decoder reads them.

The Rust reader span forever on a garbled uncompressed chunk, and returned garbage from a
garbled zstd chunk without a word; both are now caught by the chunk scan.
"""

import random
import struct

import pytest

from sttlog.errors import LogError
from sttlog.io import LogWarning, read_flightlog
from sttlog.io.mcap.integrity import MAGIC, OP_CHUNK, check_mcap, scan_mcap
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
        read_flightlog(bad)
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


def test_a_file_that_is_not_mcap_is_named(tmp_path):
    f = tmp_path / "x.mcap"
    f.write_bytes(b"hello world, not an mcap")
    assert scan_mcap(f).framing_error == "not an MCAP file"
