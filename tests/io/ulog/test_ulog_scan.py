"""The compiled scan of a ULog's data section (sttlog.io.ulog.scan) gives pyulog's arrays
bit for bit, and leaves to pyulog what pyulog treats as damage or a special case."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from sttlog.io.ulog import scan, source
from sttlog.sim import ulog_writer as uw
from tests.realdata.realdata import real_file


def _pyulog(path):
    """(topics, parameters, info, cut offset) of ``path`` by pyulog alone."""
    old = source.FAST
    source.FAST = False
    source._load_cached.cache_clear()
    try:
        return source.load_ulog(path)
    finally:
        source.FAST = old
        source._load_cached.cache_clear()


def _fast(path):
    buf = path.read_bytes()
    got = scan.gather(buf, source._Bounded(buf))
    assert got is not None, "the scan left the log to pyulog"
    source._load_cached.cache_clear()
    return source.load_ulog(path)


def _assert_same(a, b):
    assert list(a.data) == list(b.data)
    for topic in a.data:
        assert list(a.data[topic]) == list(b.data[topic]), topic
        for k, v in a.data[topic].items():
            w = b.data[topic][k]
            assert v.dtype == w.dtype and v.shape == w.shape, (topic, k)
            assert v.tobytes() == w.tobytes(), (topic, k)  # bit for bit, NaN included
    assert a.params == b.params
    assert a.info == b.info
    assert (a.cut_at, a.corrupt, a.size) == (b.cut_at, b.corrupt, b.size)


def test_the_scan_equals_pyulog_on_a_simulated_log(written):
    got, ref = _fast(written["ulg"]), _pyulog(written["ulg"])
    _assert_same(got, ref)
    assert sum(len(f["timestamp"]) for f in got.data.values()) > 5000


F = uw.Field
#: A nested type, arrays, padding inside (a field to pyulog) and at the end (left out of
#: pyulog's dtype, and of the records, as PX4 writes them).
FORMATS = [
    ("inner", [F("float", "a"), F("int16_t", "b", 2)]),
    ("sensor", [F("uint64_t", "timestamp"), F("inner", "nest", 2), F("double", "v"),
                F("uint8_t", "id"), F("uint8_t", "_padding0", 3), F("float", "w"),
                F("uint8_t", "_padding1", 4)]),
    ("other", [F("uint64_t", "timestamp"), F("float", "q", 4), F("bool", "ok")]),
]


def _record(msg_id: int, ts: int, body: bytes) -> bytes:
    return uw.message(b"D", struct.pack("<HQ", msg_id, ts) + body)


def _log(*, pad_tail: bool = False, before: bytes = b"", extra: bytes = b"",
         flags: bytes | None = None) -> bytes:
    """A ULog with two instances of ``sensor`` (msg_ids 3 and 7), ``other`` (msg_id 1),
    info and log lines and a dropout between the data records; 'sensor' records carry
    their 4 bytes of end padding where ``pad_tail`` (pyulog calls that damage)."""
    out = bytearray(uw.header(1000))
    out += flags if flags is not None else uw.flag_bits()
    out += uw.info("sys_name", "PX4")
    out += uw.parameter("CA_SV_CS0_TYPE", 4)
    out += uw.parameter("FW_AIRSPD_TRIM", 15.5)
    for name, fields in FORMATS:
        out += uw.message(b"F", (name + ":" + "".join(
            (f"{f.typ}[{f.count}] {f.name};" if f.count else f"{f.typ} {f.name};")
            for f in fields)).encode())
    out += uw.add_logged(1, "other", 0)
    out += before
    out += uw.add_logged(3, "sensor", 0)
    rng = np.random.default_rng(3)
    for i in range(40):
        nest = struct.pack("<fhhfhh", *rng.normal(size=1), 1, -i, *rng.normal(size=1), 2, i)
        body = (nest + struct.pack("<dB3xf", rng.normal(), i % 3, rng.normal())
                + (b"\0" * 4 if pad_tail else b""))
        out += _record(3, 10_000 + 100 * i, body)
        if i == 5:
            out += uw.add_logged(7, "sensor", 1)  # a second instance, subscribed later
            out += uw.info("ver_sw", "abc")  # info in the data section
            out += uw.message(b"L", struct.pack("<BQ", 6, 12_000) + b"hello")
            out += uw.message(b"O", struct.pack("<H", 20))
        if i > 5:
            out += _record(7, 10_050 + 100 * i, body)
        q = struct.pack("<4f", *rng.normal(size=4)) + bytes([i % 2])
        out += _record(1, 10_020 + 100 * i, q)
        out += uw.message(b"S", b"\x2f\x73\x13\x20\x25\x0c\xbb\x12")
    return bytes(out) + extra


def test_multi_instance_padding_nested_and_other_records_equal_pyulog(tmp_path):
    p = tmp_path / "multi.ulg"
    p.write_bytes(_log())
    got, ref = _fast(p), _pyulog(p)
    _assert_same(got, ref)
    assert {"sensor", "sensor.1", "other"} <= set(got.data)
    assert len(got.data["sensor.1"]["timestamp"]) == 34
    assert {"nest[1].a", "nest[1].b[0]", "_padding0", "w"} <= set(got.data["sensor"])
    assert "_padding1" not in got.data["sensor"]
    assert got.info["ver_sw"] == "abc"


def test_a_log_cut_short_is_read_to_its_last_whole_record(tmp_path):
    buf = _log()
    p = tmp_path / "cut.ulg"
    p.write_bytes(buf[:-7])
    got, ref = _fast(p), _pyulog(p)
    _assert_same(got, ref)
    assert got.cut_at is not None


@pytest.mark.parametrize("case", ["data_before_its_subscription", "unknown_record",
                                  "record_too_long", "end_padding_in_the_records",
                                  "appended_data", "subscribed_twice"])
def test_what_pyulog_treats_as_damage_is_left_to_pyulog(tmp_path, case):
    if case == "data_before_its_subscription":
        buf = _log(before=_record(3, 5, b"\0" * 32))
    elif case == "unknown_record":
        buf = _log(extra=uw.message(b"X", b"abc"))
    elif case == "record_too_long":
        buf = _log(extra=_record(1, 99_000, b"\0" * 40))
    elif case == "end_padding_in_the_records":
        buf = _log(pad_tail=True)
    elif case == "appended_data":
        flags = uw.message(b"B", bytes(8) + bytes([1]) + bytes(7) + struct.pack("<3Q", 0, 0, 0))
        buf = _log(flags=flags)
    else:
        buf = _log(extra=uw.add_logged(3, "other", 0))
    assert scan.gather(buf, source._Bounded(buf)) is None
    p = tmp_path / f"{case}.ulg"
    p.write_bytes(buf)
    source._load_cached.cache_clear()
    _assert_same(source.load_ulog(p), _pyulog(p))  # pyulog read it: the same file


REAL = ["pyulog/sample.ulg", "pyulog/sample_appended_multiple.ulg",
        "pyulog/sample_log_small.ulg", "pyulog/sample_logging_tagged_and_default_params.ulg",
        "pyulog/sample_px4_events.ulg"]


@pytest.mark.parametrize("name", REAL)
def test_the_scan_equals_pyulog_on_real_logs(name):
    path = real_file(name)  # skips where the real logs are absent
    source._load_cached.cache_clear()
    _assert_same(source.load_ulog(path), _pyulog(path))
