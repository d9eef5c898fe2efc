"""Damaged logs (sttlog.io.damage): what is opened, the error boundary of each reader, rows
that follow the samples, and implausible samples left out of identification."""

from __future__ import annotations

import os
import signal
import sqlite3
import struct
import warnings

import numpy as np
import pytest
import yaml
from numpy._core._exceptions import _ArrayMemoryError
from typer.testing import CliRunner

from sttlog.cli import app
from sttlog.errors import LogError
from sttlog.identify import identify
from sttlog.io import read_flightlog
from sttlog.io.adapters.base import RoleSignal
from sttlog.io.build import build_table
from sttlog.io.config import ReadConfig
from sttlog.io.damage import rosbag2_metadata, screen
from sttlog.io.readinfo import WarningKind
from sttlog.sim import SimConfig, simulate, write_db3, write_mcap

runner = CliRunner()


@pytest.fixture(scope="module")
def flight():
    return simulate(SimConfig(seed=5, duration=30.0))


@pytest.fixture(scope="module")
def db3(flight, tmp_path_factory):
    return write_db3(flight, tmp_path_factory.mktemp("d") / "bag_db3", truth_json=False)


@pytest.fixture
def alarm():
    """Fail instead of hanging: an open() of a FIFO would wait for a writer forever."""
    old = signal.signal(signal.SIGALRM, lambda *a: pytest.fail("hung (waited on a FIFO?)"))
    signal.alarm(20)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, old)


def _one_line_error(args) -> str:
    res = runner.invoke(app, args)
    assert res.exit_code == 2, res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("sttlog: error: "), res.output
    return lines[0]


# ------------------------------------------------------------------ what is opened
@pytest.mark.parametrize("kind", ["fifo", "folder", "dev_zero", "dev_null"])
def test_only_regular_files_are_opened(tmp_path, alarm, kind):
    p = tmp_path / "log.mcap"
    if kind == "fifo":
        os.mkfifo(p)
        says = "named pipe"
    elif kind == "folder":
        p = tmp_path / "log.bag"
        p.mkdir()
        says = "folder holds no"
    else:
        p.symlink_to(f"/dev/{kind[4:]}")
        says = "character device"
    with pytest.raises(LogError, match=says):
        read_flightlog(p)
    for cmd in ("info", "identify"):
        assert says in _one_line_error([cmd, str(p)])


def _copy(src, dst):
    import shutil

    shutil.copytree(src, dst)
    (f,) = sorted(dst.glob("*.db3"))
    return dst, f


def test_a_split_file_that_is_not_a_file_is_refused(db3, tmp_path, alarm):
    d, f = _copy(db3, tmp_path / "dir")
    f.unlink()
    f.mkdir()
    with pytest.raises(LogError, match=r"is a folder, not a regular file; expected a split "):
        read_flightlog(d)
    d, f = _copy(db3, tmp_path / "fifo")
    f.unlink()
    os.mkfifo(f)
    assert "named pipe" in _one_line_error(["info", str(d)])
    d, _ = _copy(db3, tmp_path / "meta")
    (d / "metadata.yaml").unlink()
    (d / "metadata.yaml").mkdir()
    with pytest.raises(LogError, match=r"metadata.yaml: is a folder"):
        read_flightlog(d)


BAD_META = [
    # (how to damage the text, what the message says)
    (lambda t, f: t.replace(f"path: {f}", "path: 5"), r"files\[\]\.path must list file names"),
    (lambda t, f: t.replace(f"- {f}", "- [1, 2]"), "relative_file_paths must list file names"),
    (lambda t, f: t.replace(f"- {f}", "- null"), "relative_file_paths must list file names"),
    (lambda t, f: t.replace("relative_file_paths:\n  - " + f, "relative_file_paths: 7"),
     "relative_file_paths must be a list"),
    (lambda t, f: t.replace("relative_file_paths:\n  - " + f, "relative_file_paths: []")
     .replace(f"path: {f}", f"name: {f}"), "an entry of files has no path"),
    (lambda t, f: "rosbag2_bagfile_information: &a\n  files: [*a]\n", "refers to the node"),
    (lambda t, f: "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{chr(98 + i)}: &{chr(98 + i)} [{', '.join(['*' + chr(97 + i)] * 10)}]\n"
        for i in range(7)) + t, "expand to more than"),
    (lambda t, f: t.replace(f"- {f}", f"- {f}\n  - {f}"), "more than once"),
    (lambda t, f: t.replace(f"- {f}", "- ../../x.db3"), "not a file inside"),
    (lambda t, f: "42\n", "no rosbag2_bagfile_information"),
    (lambda t, f: "rosbag2_bagfile_information: " + "[" * 3000 + "]" * 3000,
     "not a rosbag2 metadata file"),
    (lambda t, f: t.replace("storage_identifier: sqlite3", "storage_identifier: [1]"),
     "storage_identifier must be a string"),
    (lambda t, f: t + "\n  bad: [unclosed\n", r"line \d+, column \d+"),
]


@pytest.mark.parametrize(("damage", "says"), BAD_META, ids=range(len(BAD_META)))
def test_metadata_yaml_is_checked_before_use(db3, tmp_path, damage, says):
    d, f = _copy(db3, tmp_path / "b")
    meta = d / "metadata.yaml"
    meta.write_text(damage(meta.read_text(), f.name))
    with pytest.raises(LogError, match=says):
        read_flightlog(d)
    line = _one_line_error(["info", str(d)])
    assert "metadata.yaml" in line


def test_binary_metadata_yaml_is_one_line(db3, tmp_path):
    d, _ = _copy(db3, tmp_path / "b")
    (d / "metadata.yaml").write_bytes(b"\xff\xfe\x00garbage")
    assert "not UTF-8" in _one_line_error(["info", str(d)])


def test_metadata_with_harmless_aliases_still_reads(db3, tmp_path):
    """yaml.safe_dump writes an alias for an object used twice: bounded, so it is read."""
    d, f = _copy(db3, tmp_path / "b")
    meta = d / "metadata.yaml"
    doc = yaml.safe_load(meta.read_text())
    info = doc["rosbag2_bagfile_information"]
    info["extra"] = info["duration"]  # the same dict twice: an anchor and an alias
    text = yaml.safe_dump(doc)
    assert "*id" in text
    meta.write_text(text)
    assert rosbag2_metadata(d).files == (f.name,)
    assert len(read_flightlog(d).table) > 1000


# ------------------------------------------------------------------ the error boundary
@pytest.mark.parametrize("err", [
    AssertionError(), struct.error("unpack requires a buffer of 8 bytes"), KeyError("op"),
    IndexError("index out of range"), MemoryError(), RecursionError("depth"),
    sqlite3.DatabaseError("database disk image is malformed"),
    UnicodeDecodeError("utf-8", b"\xff", 0, 1, "invalid start byte"),
    _ArrayMemoryError((691404864,), np.dtype(np.float64)),
])
@pytest.mark.parametrize("stage", ["summarize", "decode"])
def test_a_library_failure_on_bad_bytes_is_one_line(db3, monkeypatch, err, stage):
    import sttlog.io.rosbag.source as src

    def boom(*a, **k):
        raise err

    monkeypatch.setattr(src, stage, boom)
    with pytest.raises(LogError) as got:
        read_flightlog(db3)
    msg = str(got.value)
    assert "\n" not in msg and str(db3) in msg
    assert "damaged ROS 2 sqlite3 bag" in msg and type(err).__name__ in msg
    assert "ros2 bag reindex" in msg


# ------------------------------------------------------------------ plausibility
def _signals(flight, n=None):
    m = flight.measured
    t = np.asarray(m.t, dtype=float)
    ns = (t * 1e9).astype(np.int64) + 1_760_000_000_000_000_000
    pose = RoleSignal("pose", "/odom", "nav_msgs/msg/Odometry", ns.copy(), ns.copy(), "header",
                      {"x": np.array(m.x, float), "y": np.array(m.y, float),
                       "psi": np.array(m.psi, float), "r": np.array(m.r, float)})
    rud = RoleSignal("rudder", "/rudder", "std_msgs/msg/Float64", ns.copy(), ns.copy(), "log",
                     {"delta_r": np.array(m.delta_r, float)})
    return {"pose": pose, "rudder": rud}, {"pose": ns.copy(), "rudder": ns.copy()}


def test_one_wild_timestamp_is_dropped_not_allocated(flight):
    sigs, t_abs = _signals(flight)
    t_abs["pose"][700] += int(1e9 * 1e9)  # a flipped bit: 1e9 s later
    t_abs["rudder"][10] -= int(3e5 * 1e9)  # and one 3.5 days early
    scr = screen(sigs, t_abs)
    (p, r) = scr.found
    assert (p.role, p.count, r.role, r.count) == ("pose", 1, "rudder", 1)
    assert "wild timestamp" in p.message() and "t = 13.9" in p.message()
    assert len(scr.t_abs["pose"]) == len(t_abs["pose"]) - 1
    t0 = scr.t_abs["pose"].min()
    table, _ = build_table(scr.signals, {k: (v - t0) / 1e9 for k, v in scr.t_abs.items()},
                           ReadConfig())
    assert len(table) == len(t_abs["pose"])  # the rows follow the samples


@pytest.mark.parametrize("damage", [None, "jump", "wild_time"])
def test_a_signal_in_two_roles_is_screened_as_twice(flight, damage):
    # Odometry as pose and velocity: one signal object in two roles; the screen reuses the
    # pose's outcome for the velocity only where that is what screening it again gives
    from dataclasses import replace

    sigs, t_abs = _signals(flight)
    pose = sigs["pose"]
    pose.values["vx"] = np.array(flight.measured.vx, float)
    pose.values["vy"] = np.array(flight.measured.vy, float)
    if damage == "jump":
        pose.values["x"][400] += 3000.0
    elif damage == "wild_time":
        t_abs["pose"][300] += int(1e9 * 1e6)
    shared = {**sigs, "velocity": replace(pose, role="velocity")}
    apart = {**sigs, "velocity": replace(pose, role="velocity", values=dict(pose.values))}
    t_shared = {**t_abs, "velocity": t_abs["pose"]}
    t_apart = {**t_abs, "velocity": t_abs["pose"].copy()}
    a, b = screen(shared, t_shared), screen(apart, t_apart)
    assert [f.message() for f in a.found] == [f.message() for f in b.found]
    assert len(a.found) == (0 if damage is None else 1)
    for role in b.signals:
        np.testing.assert_array_equal(a.t_abs[role], b.t_abs[role])
        assert a.signals[role].role == b.signals[role].role == role
        assert a.signals[role].values.keys() == b.signals[role].values.keys()
        for k, v in b.signals[role].values.items():
            assert np.asarray(a.signals[role].values[k]).tobytes() == np.asarray(v).tobytes()


def test_a_span_far_longer_than_the_samples_is_refused_not_allocated(flight):
    sigs, t_abs = _signals(flight)
    t = (t_abs["pose"] - t_abs["pose"][0]) / 1e9
    t[-1] = 1e9  # unscreened: 5e10 rows at 50 Hz, 400 GB
    with pytest.raises(LogError, match=r"would need 5e\+10 rows for 1501 samples"):
        build_table(sigs, {"pose": t, "rudder": t}, ReadConfig())


def test_time_going_backwards_is_flagged(flight):
    sigs, t_abs = _signals(flight)
    t_abs["pose"][300:303] -= int(120e9)  # three samples stamped two minutes early
    (f,) = screen(sigs, t_abs).found
    assert f.count == 3 and "time going backwards" in f.message()


def test_implausible_values_are_flagged_and_left_out_of_identification(flight):
    sigs, t_abs = _signals(flight)
    x = sigs["pose"].values["x"]
    x[400] += 7000.0  # a position jump of 7 km in one sample
    d = sigs["rudder"].values["delta_r"]
    d[500], d[900:904] = np.nan, 1e30
    scr = screen(sigs, t_abs)
    got = {(f.role, f.count): f for f in scr.found}
    assert "position jump" in got[("pose", 1)].message()
    assert "delta_r NaN or beyond" in got[("rudder", 5)].message()
    assert "between t = 10.000 and 18.060 s" in got[("rudder", 5)].message()
    assert np.isnan(scr.signals["pose"].values["x"][400])
    assert np.isnan(scr.signals["rudder"].values["delta_r"][900:904]).all()


def test_a_damaged_log_read_end_to_end_warns_and_identifies_as_the_intact_one(flight, tmp_path):
    """A 1e30 deflection, a NaN deflection and a 7 km position jump written into an MCAP:
    the reader warns (IMPLAUSIBLE, with counts), and a_psi is the intact log's within 1 %."""
    from dataclasses import replace

    clean = write_mcap(flight, tmp_path / "c.mcap", truth_json=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ref = identify(read_flightlog(clean))
    m = flight.measured
    d, x = m.delta_r.copy(), m.x.copy()
    d[800], d[801], x[400] = 1e30, np.nan, x[400] + 7000.0
    bad = write_mcap(replace(flight, measured=replace(m, delta_r=d, x=x)), tmp_path / "b.mcap",
                     truth_json=False)
    with warnings.catch_warnings(record=True) as got:
        warnings.simplefilter("always")
        log = read_flightlog(bad)
    said = [str(w.message) for w in got]
    assert any("2 sample(s) with delta_r NaN or beyond" in s for s in said), said
    assert any("1 sample(s) with a position jump" in s for s in said), said
    assert len(log.read.warned(WarningKind.IMPLAUSIBLE)) == 2
    assert np.isnan(log.table["delta_r"].to_numpy()[799:803]).any()
    assert abs(identify(log).a_psi.value - ref.a_psi.value) < 0.01 * abs(ref.a_psi.value)


def test_a_velocity_jump_of_one_message_is_left_out(flight):
    """benchmarks/fuzz.py found it: a sqlite3 page with 512 bytes of another page zeroed one
    Odometry twist (vx 19.6 m/s -> 0, r -> 0); fitted, it moved a_beta by 9 %."""
    sigs, t_abs = _signals(flight)
    m = flight.measured
    pose = sigs["pose"]
    vals = {**pose.values, "vx": np.array(m.vx, float), "vy": np.array(m.vy, float)}
    vals["vx"][700], vals["r"][700] = 0.0, 0.0
    sigs["pose"] = RoleSignal(pose.role, pose.topic, pose.schema, pose.t_ns, pose.log_ns,
                              pose.clock, vals)
    (f,) = screen(sigs, t_abs).found
    assert f.count == 1 and "velocity jump of more than 10 m/s" in f.message()
    out = screen(sigs, t_abs).signals["pose"].values
    assert np.isnan(out["vx"][700]) and np.isnan(out["r"][700]) and np.isfinite(out["x"][700])
    assert np.isfinite(out["vx"]).sum() == len(m.vx) - 1


def test_the_rust_reader_does_not_repeat_a_warning_in_colour():
    """A cut-short MCAP was said twice: sttlog's LogWarning, then the Rust reader's WARN and
    ERROR lines with terminal colours (fuzz: 'error on more lines'). RUST_LOG is off unless
    the user sets it."""
    import subprocess
    import sys
    from pathlib import Path

    import sttlog

    code = ("import os; os.environ.pop('RUST_LOG', None); import sttlog.io.mcap.rerun_engine; "
            "print(os.environ['RUST_LOG'])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": str(Path(sttlog.__file__).parents[1])},
                         check=True)
    assert out.stdout.strip() == "off"


def test_the_running_median_equals_numpys_nanmedian_of_each_window():
    # the screen's running median (a compiled sorted-buffer kernel); numpy's nanmedian of
    # each window is the reference
    import warnings

    from sttlog.io.damage import _median_filter

    rng = np.random.default_rng(1)
    for i in range(300):
        n = int(rng.integers(3, 200))
        x = rng.normal(size=n) * 10.0 ** rng.integers(-3, 6)
        if i % 2:  # with NaN (left out of their windows), else without
            x[rng.random(n) < rng.random() * 0.6] = np.nan
        for k in (7, 9):
            kk = min(k, n if n % 2 else n - 1)
            pad = np.concatenate([np.full(kk // 2, np.nan), x, np.full(kk // 2, np.nan)])
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                ref = np.nanmedian(np.lib.stride_tricks.sliding_window_view(pad, kk), axis=1)
            np.testing.assert_array_equal(_median_filter(x, k), ref)


def test_the_running_median_of_a_long_series_equals_scipys_median_filter():
    # a long series (100,000 samples: the buffer's insertions and removals over many
    # steps); scipy.ndimage is the reference inside, the shrinking windows at the ends
    from scipy.ndimage import median_filter

    from sttlog.io.damage import _median_filter

    x = np.cumsum(np.random.default_rng(4).normal(size=100_000))
    x[::97] = x[::97].round()  # ties
    for k in (7, 9):
        h = k // 2
        got = _median_filter(x, k)
        np.testing.assert_array_equal(got[h:-h], median_filter(x, size=k)[h:-h])
        assert got[0] == np.median(x[: h + 1]) and got[-1] == np.median(x[-h - 1:])


def test_a_bag_read_with_fewer_messages_than_its_index_counts_warns(flight, tmp_path,
                                                                     monkeypatch):
    # rosbags can skip a damaged ROS 1 chunk without a word (a bit flip seen in the fuzz
    # campaign gave 909 of 2001 poses and a_beta 7 % off); the index's count tells
    from sttlog.io.reader import LogWarning
    from sttlog.io.rosbag import source
    from sttlog.sim import write_bag

    bag = write_bag(flight, tmp_path / "f.bag", truth_json=False)
    whole = read_flightlog(bag)
    assert not [w for w in whole.read.warnings if w.kind is WarningKind.DAMAGED]
    real = source._decode_open

    def drops_half(r, fmt, requests, schemas, notes, where):
        out = real(r, fmt, requests, schemas, notes, where)
        pose = whole.read.role("pose").topic
        c = out[pose]
        out[pose] = c.within(int(c.log_time.min()), int(np.median(c.log_time)))
        return out

    monkeypatch.setattr(source, "_decode_open", drops_half)
    with pytest.warns(LogWarning, match=r"fewer messages read than the bag's index counts "
                                        r"\(/\w+ \d+ of \d+\)"):
        log = read_flightlog(bag)
    [w] = [w for w in log.read.warnings if w.kind is WarningKind.DAMAGED]
    assert "rosbag reindex" in w.message


def test_the_fuzz_campaigns_silent_ros1_case_now_warns(tmp_path):
    # found by `benchmarks/fuzz.py --seed 21 --forms mcap,mcapraw,bag` (bag:83): 13 bit
    # flips in an uncompressed ROS 1 bag; the record-by-record salvage read 455 of 2001
    # messages and said nothing, and a_beta came out 7 % off
    from sttlog.bench.mutate import mutate_log
    from sttlog.io.reader import LogWarning
    from sttlog.sim import write_bag

    src = write_bag(simulate(SimConfig(seed=11, duration=40.0)), tmp_path / "f.bag",
                    truth_json=False)
    data, _name, what = mutate_log(src.read_bytes(), "bag", 21657342)
    assert what.startswith("bits flipped")
    bad = tmp_path / "bad.bag"
    bad.write_bytes(data)
    with pytest.warns(LogWarning, match=r"fewer messages read than the bag's index counts"):
        log = read_flightlog(bad)
    assert len(log.table) < 2001
