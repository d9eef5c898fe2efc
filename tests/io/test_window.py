"""Time windows: a log whose two halves are flown by different vehicles; a window reads one.

The halves are two simulated flights with different a_psi and a_beta written one after the
other into one MCAP (the second starts 2 s after the first ends), so the truth of each
window is known: identification over a window must give that half's coefficients, and over
the whole log neither.
"""

from __future__ import annotations

import datetime as dt
import json
import tomllib

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import Writer
from typer.testing import CliRunner

from sttlog.cli import app
from sttlog.errors import InputError, LogError
from sttlog.identify import identify
from sttlog.io import TimeWindow, read_flightlog
from sttlog.io.config import config_from_dict
from sttlog.model import VehicleModel
from sttlog.sim import SimConfig, simulate, write_dataflash, write_mcap, write_ulog

T0 = 1_760_000_000.0  # s, Unix time of the first half's first message
HALF_S = 90.0
GAP_S = 2.0
FIRST = VehicleModel(18.0, 1.2, -0.8, 0.35)
SECOND = VehicleModel(18.0, 0.75, -0.5, 0.35)
runner = CliRunner()


def _merge(parts: list, out) -> None:
    """Copy the messages of the MCAP files ``parts`` (one after the other in time) into one
    MCAP, one channel per topic."""
    with open(out, "wb") as fh:
        w = Writer(fh)
        w.start(profile="ros2", library="sttlog-tests")
        schemas: dict[str, int] = {}
        channels: dict[str, int] = {}
        for part in parts:
            with open(part, "rb") as src:
                for sch, ch, msg in make_reader(src).iter_messages(log_time_order=True):
                    if sch.name not in schemas:
                        schemas[sch.name] = w.register_schema(sch.name, sch.encoding, sch.data)
                    if ch.topic not in channels:
                        channels[ch.topic] = w.register_channel(ch.topic, ch.message_encoding,
                                                                schemas[sch.name])
                    w.add_message(channels[ch.topic], log_time=msg.log_time, data=msg.data,
                                  publish_time=msg.publish_time)
        w.finish()


@pytest.fixture(scope="module")
def halves(tmp_path_factory):
    """The two-vehicle log: (path, start of the second half in s from the log's start)."""
    d = tmp_path_factory.mktemp("window")
    a = simulate(SimConfig(model=FIRST, duration=HALF_S, seed=3, t0=T0))
    b = simulate(SimConfig(model=SECOND, duration=HALF_S, seed=4, t0=T0 + HALF_S + GAP_S))
    write_mcap(a, d / "a.mcap", truth_json=False)
    write_mcap(b, d / "b.mcap", truth_json=False)
    _merge([d / "a.mcap", d / "b.mcap"], d / "two.mcap")
    return d / "two.mcap", HALF_S + GAP_S


def test_each_window_identifies_its_own_half_within_2_percent(halves):
    path, second = halves
    one = read_flightlog(path, window=TimeWindow(0.0, HALF_S))
    two = read_flightlog(path, window=TimeWindow(second, None))
    for log, truth in ((one, FIRST), (two, SECOND)):
        ident = identify(log)
        assert ident.a_psi.value == pytest.approx(truth.a_psi, rel=0.02)
        assert ident.a_beta is not None
        assert ident.a_beta.value == pytest.approx(truth.a_beta, rel=0.05)
    # the whole log mixes the two vehicles: its a_psi is neither's
    whole = identify(read_flightlog(path)).a_psi.value
    assert abs(whole - FIRST.a_psi) > 0.05 * FIRST.a_psi
    assert abs(whole - SECOND.a_psi) > 0.05 * SECOND.a_psi


def test_the_table_covers_the_window_only_and_the_record_says_where(halves):
    path, _ = halves
    log = read_flightlog(path, window=TimeWindow(10.0, 40.0))
    w = log.read.window
    assert (w.start_s, w.end_s) == (10.0, 40.0)
    assert w.start_ns == int(T0 * 1e9) + 10_000_000_000
    assert w.utc_start == "2025-10-09T08:53:30.000Z"  # T0 + 10 s
    # t = 0 at the first pose sample in the window: 10 s into the log (50 Hz samples)
    assert log.read.time_base.t0_unix_ns == int(T0 * 1e9) + 10_000_000_000
    assert log.duration == pytest.approx(30.0)
    assert log.read.to_json()["window"]["end_s"] == 40.0
    assert len(log.waypoints) == 7  # the mission, published before the window


def test_a_utc_window_is_the_same_as_the_seconds_it_names(halves):
    path, second = halves
    utc = dt.datetime.fromtimestamp(T0 + second, tz=dt.UTC)
    by_utc = read_flightlog(path, window=TimeWindow.parse(utc.isoformat().replace(
        "+00:00", "Z"), None))
    by_s = read_flightlog(path, window=TimeWindow(second, None))
    assert (by_utc.read.window.start_ns, by_utc.read.window.end_ns) == (
        by_s.read.window.start_ns, by_s.read.window.end_ns)
    np.testing.assert_array_equal(by_utc.table.to_numpy(), by_s.table.to_numpy())


def test_a_window_outside_the_log_names_the_log_span(halves):
    path, _ = halves
    with pytest.raises(LogError, match=r"not inside the log, which spans 0 to 182\.000 s "
                                       r"\(2025-10-09T08:53:20\.000Z to"):
        read_flightlog(path, window=TimeWindow(100.0, 500.0))
    with pytest.raises(LogError, match="not inside the log"):
        read_flightlog(path, window=TimeWindow.parse("2020-01-01T00:00:00Z", None))
    with pytest.raises(LogError, match="ends before it starts"):
        read_flightlog(path, window=TimeWindow.parse("2025-10-09T08:54:00Z", "10"))


@pytest.mark.parametrize(("start", "end", "match"), [
    ("50", "20", "must be before its end"),
    ("-1", None, ">= 0 s"),
    ("nan", None, "seconds from the log's start or a UTC time"),
    ("yesterday", None, "neither seconds from the log's start nor an ISO 8601"),
    ("2024-03-18T14:49:20", None, "no time zone"),
    (None, None, None),
])
def test_window_bounds_are_checked_when_given(start, end, match):
    if match is None:
        assert TimeWindow.parse(start, end) is None
        return
    with pytest.raises(InputError, match=match):
        TimeWindow.parse(start, end)


def test_a_window_in_the_toml_config():
    doc = tomllib.loads("[window]\nstart = 12.5\nend = 2025-10-09T08:55:00Z\n")
    w = config_from_dict(doc).window
    assert w.start == 12.5
    assert w.end == dt.datetime(2025, 10, 9, 8, 55, tzinfo=dt.UTC)


@pytest.fixture(scope="module")
def boot_clock_logs(tmp_path_factory):
    """The same short flight as a ULog (no GPS time in the simulator's ULog) and as an
    ArduPilot DataFlash log (GPS week and ms: a UTC reference)."""
    d = tmp_path_factory.mktemp("boot")
    res = simulate(SimConfig(duration=40.0, seed=8, t0=T0))
    return write_ulog(res, d / "f.ulg"), write_dataflash(res, d / "f.bin")


def test_a_boot_clock_log_without_utc_takes_seconds_only(boot_clock_logs):
    ulg, _ = boot_clock_logs
    cfg = config_from_dict({"rudder": {"full_throw": 0.35}})
    log = read_flightlog(ulg, config=cfg, window=TimeWindow(5.0, 25.0))
    assert log.duration == pytest.approx(20.0, abs=0.05)
    with pytest.raises(LogError, match=r"no UTC reference .* give it in seconds from the log's "
                                       r"start"):
        read_flightlog(ulg, config=cfg, window=TimeWindow.parse("2025-10-09T08:53:30Z", None))


def test_a_dataflash_window_in_utc_uses_its_gps_time(boot_clock_logs):
    _, bin_ = boot_clock_logs
    cfg = config_from_dict({"rudder": {"full_throw": 0.35}})
    by_s = read_flightlog(bin_, config=cfg, window=TimeWindow(5.0, 25.0))
    start = by_s.read.window.utc_start  # the UTC the log's GPS gives 5 s into it
    assert start is not None
    by_utc = read_flightlog(bin_, config=cfg, window=TimeWindow.parse(start, by_s.read.window
                                                                     .utc_end))
    # the UTC strings are to the ms: the same window within 1 ms
    assert abs(by_utc.read.window.start_ns - by_s.read.window.start_ns) <= 1_000_000
    assert len(by_utc.table) == pytest.approx(len(by_s.table), abs=1)


def test_cli_identify_and_info_take_start_and_end(halves, tmp_path):
    path, second = halves
    res = runner.invoke(app, ["info", str(path), "--start", "10", "--end", "40"])
    assert res.exit_code == 0, res.output
    assert "window    10.000 to 40.000 s of the log's 182.000 s" in res.output
    res = runner.invoke(app, ["identify", str(path), "--out", str(tmp_path / "o"),
                              "--start", str(second)])
    assert res.exit_code == 0, res.output
    assert f"window: {second:.3f} to 182.000 s" in res.output
    coef = json.loads((tmp_path / "o" / "coefficients.json").read_text())
    assert coef["a_psi"]["value"] == pytest.approx(SECOND.a_psi, rel=0.02)
    res = runner.invoke(app, ["identify", str(path), "--out", str(tmp_path / "o"),
                              "--start", "500"])
    assert res.exit_code == 2 and "not inside the log" in res.output
    res = runner.invoke(app, ["info", str(path), "--start", "x"])
    assert res.exit_code == 2 and "neither seconds from the log's start" in res.output


def test_fleet_carries_the_window_in_the_reader_config_and_its_fingerprint():
    from pipelines.fleet_task import settings_fingerprint
    from sttlog.analysis.pipeline import AnalyzeOptions
    from sttlog.cli.options import with_window

    doc = with_window({"rudder": {"scale": 1.0}}, "10", "2025-10-09T08:55:00Z")
    assert doc == {"rudder": {"scale": 1.0},
                   "window": {"start": "10", "end": "2025-10-09T08:55:00Z"}}
    w = config_from_dict(doc).window
    assert w.start == 10.0 and w.end == dt.datetime(2025, 10, 9, 8, 55, tzinfo=dt.UTC)
    opts = AnalyzeOptions()
    assert settings_fingerprint(doc, {}, opts, True) != settings_fingerprint(
        with_window({"rudder": {"scale": 1.0}}, "20", None), {}, opts, True)
    assert with_window(doc, None, None) is doc
    with pytest.raises(InputError, match="--start/--end: window start"):
        with_window({}, "later", None)
