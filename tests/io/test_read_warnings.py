"""The kinds of the reader's warnings (FlightLog.read.warnings), from each source family's
own typed records: every one is also raised, with the same text, as a LogWarning."""

from __future__ import annotations

import random
import warnings

from fmt_helpers import ULOG_CFG

from sttlog.identify import identify
from sttlog.io import LogWarning, read_flightlog
from sttlog.io.readinfo import WarningKind


def _read(path, **kw):
    with warnings.catch_warnings(record=True) as got:
        warnings.simplefilter("always")
        log = read_flightlog(path, **kw)
    return log, [str(w.message) for w in got if issubclass(w.category, LogWarning)]


def _write(tmp_path, name: str, data: bytes):
    p = tmp_path / name
    p.write_bytes(data)
    return p


def _junk(data: bytes, n: int = 2000, at: float = 0.5) -> bytes:
    r = random.Random(1)
    k = int(len(data) * at)
    return data[:k] + bytes(r.randrange(256) for _ in range(n)) + data[k + n:]


def test_cut_short_mcap_is_one_cut_short_warning(written, tmp_path):
    data = written["mcap"].read_bytes()
    p = _write(tmp_path, "cut.mcap", data[: int(0.6 * len(data))])
    log, emitted = _read(p)
    assert [(w.kind, w.message) for w in log.read.warnings] == [
        (WarningKind.CUT_SHORT, "cut.mcap was cut short (no summary, no end magic): loaded "
                                "the complete messages before the cut")]
    assert emitted == [w.message for w in log.read.warnings]
    # the summary note says how the file was scanned; it is a note, not a second warning
    assert any("scanned front to back" in n for n in log.read.summary_notes)
    # identification passes the reader's warnings on, by their text
    ident = identify(log)
    assert ident.warnings[0] == f"log reader: {log.read.warnings[0].message}"


def test_damaged_ulog_is_a_damaged_warning(written, tmp_path):
    p = _write(tmp_path, "junk.ulg", _junk(written["ulg"].read_bytes()))
    log, emitted = _read(p, config=ULOG_CFG)
    assert [w.kind for w in log.read.warnings] == [WarningKind.DAMAGED]
    assert log.read.warned(WarningKind.CUT_SHORT) == ()
    msg = log.read.warnings[0].message
    assert msg.startswith("junk.ulg: damaged bytes found and skipped by pyulog")
    assert emitted == [msg] and msg in log.read.summary_notes


def test_cut_short_ulog_is_a_cut_short_warning(written, tmp_path):
    data = written["ulg"].read_bytes()
    p = _write(tmp_path, "cut.ulg", data[: int(0.6 * len(data))])
    log, emitted = _read(p, config=ULOG_CFG)
    assert [w.kind for w in log.read.warnings] == [WarningKind.CUT_SHORT]
    assert log.read.warnings[0].message.startswith("cut.ulg: cut short (a message at byte ")
    assert emitted == [log.read.warnings[0].message]


def test_cut_short_ros1_bag_is_a_cut_short_warning(written, tmp_path):
    data = written["bag"].read_bytes()
    p = _write(tmp_path, "cut.bag", data[: int(0.6 * len(data))])
    log, emitted = _read(p)
    assert [w.kind for w in log.read.warnings] == [WarningKind.CUT_SHORT]
    assert log.read.warnings[0].message.startswith("cut.bag: cut short or unindexed")
    assert emitted == [log.read.warnings[0].message]


def test_damaged_ros1_chunk_is_a_decode_stopped_warning(written, tmp_path):
    p = _write(tmp_path, "junk.bag", _junk(written["bag"].read_bytes()))
    log, emitted = _read(p)
    stopped = log.read.warned(WarningKind.DECODE_STOPPED)
    assert len(stopped) == 1 and "rosbags stopped at" in stopped[0].message
    assert [w.message for w in log.read.warnings] == emitted
    assert stopped[0].message in log.read.decoding  # also a decoding note, as before


def test_clean_logs_have_no_warning(logs):
    for fmt, log in logs.items():
        assert log.read.warnings == (), fmt
