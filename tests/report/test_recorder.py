"""The recording's child process (sttlog.report.recorder).

The child is forked only from a process with one thread, and a pytest-xdist worker has
several, so the forking cases run in a fresh interpreter (one per module, a few checks
each) and report back as JSON; the .rrd files it writes are compared here with Rerun's
own reader, column by column, against the same recording written in process.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from sttlog.report import recorder as rmod
from sttlog.report.recorder import Recorder

SCRIPT = r"""
import json, os, signal, sys, threading
from pathlib import Path

from sttlog.analysis.outputs import write_outputs
from sttlog.analysis.pipeline import AnalyzeOptions, analyze
from sttlog.errors import InputError
from sttlog.report import recorder as rmod
from sttlog.report.recording import save_recording
from sttlog.sim import SimConfig, simulate

out = Path(sys.argv[1])
report = {"threads_at_start": threading.active_count()}
config = SimConfig(seed=3, waypoints=((0.0, 0.0), (250.0, 60.0), (300.0, 330.0),
                                      (60.0, 380.0)))

# 1. the same recording in the child and in process
child = rmod.Recorder.start()
report["forked"] = child is not None
log = simulate(config).flightlog()
a = analyze(log, AnalyzeOptions(acceptance_radius=15.0, rigorous=False))
kwargs = dict(log=log, results=a.results, ident=a.identification,
              waypoints=a.cut.waypoints, uncertainty=a.uncertainty, mission=a.mission,
              recording_id="same")
child.submit(out / "child.rrd", **kwargs)
report["child_path"] = str(child.result())
child.close()
save_recording(out / "here.rrd", **kwargs)

# 2. the child's error, raised here with its type and setting; the file still written
child = rmod.Recorder.start()
child.submit(out / "unreachable.rrd", **{**kwargs, "connect": "rerun+http://127.0.0.1:9/proxy"})
try:
    child.result()
    report["error"] = None
except InputError as err:
    report["error"] = {"type": type(err).__name__, "setting": err.setting, "text": str(err)}
report["unreachable_written"] = (out / "unreachable.rrd").is_file()

# 3. a child that dies: a clear error, no hang
child = rmod.Recorder.start()
os.kill(child._pid, signal.SIGKILL)
child.submit(out / "killed.rrd", **kwargs)
try:
    child.result()
    report["killed"] = None
except rmod.RecorderError as err:
    report["killed"] = [str(err), err.setting]
report["killed_left"] = sorted(p.name for p in out.iterdir() if "killed" in p.name)

# 4. closed unused: the child exits and is reaped
child = rmod.Recorder.start()
pid = child._pid
child.close()
try:
    os.waitpid(pid, 0)
    report["reaped"] = False
except ChildProcessError:
    report["reaped"] = True

# 5. write_outputs with a child, and with a log too long for it (recorded in process)
for name, limit in (("outputs_child", rmod.MAX_ROWS), ("outputs_long", 10)):
    rmod.MAX_ROWS = limit
    child = rmod.Recorder.start()
    pid = child._pid
    w = write_outputs(a, out / name, recorder=child)
    child.close()
    try:
        os.waitpid(pid, 0)
        gone = False
    except ChildProcessError:
        gone = True
    report[name] = {"files": sorted(p.name for p in (out / name).iterdir()),
                    "timings": sorted(w.timings), "child_gone": gone}
# 6. begun (the log's part written during the analysis), then the analysis fails: the
#    half-written file and the folder the child made are removed
try:
    with rmod.recorder() as child:
        child.begin(out / "abandoned" / "recording.rrd", log)
        raise RuntimeError("the analysis failed")
except RuntimeError:
    pass
report["abandoned_left"] = (out / "abandoned").exists()
child = rmod.Recorder.start()  # closed without the block failing: the folder is kept
child.begin(out / "kept" / "recording.rrd", log)
child.close()
report["kept"] = sorted(p.name for p in (out / "kept").iterdir())

# 7. begun, then submitted: the same file as in process
child = rmod.Recorder.start()
child.begin(out / "two_parts.rrd", log, recording_id="same")
child.identified(a.identification)  # the fits' signals drawn before the plans come
child.submit(out / "two_parts.rrd", **kwargs)
report["two_parts"] = str(child.result())
child.close()
report["threads_at_end"] = threading.active_count()
print(json.dumps(report))
"""


@pytest.fixture(scope="module")
def child_run(tmp_path_factory) -> tuple[dict, Path]:
    if not hasattr(os, "fork"):
        pytest.skip("no os.fork here (Windows): the recording is always written in process")
    out = tmp_path_factory.mktemp("recorder")
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    proc = subprocess.run([sys.executable, "-c", SCRIPT, str(out)], capture_output=True,
                          text=True, timeout=600, env=env, check=False)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1]), out


def _columns(path: Path) -> dict[tuple[str, bool], dict[str, list]]:
    """Entity, static -> column -> values, over all its chunks, without Rerun's row ids
    (random per row)."""
    from rerun.chunk import RrdReader

    out: dict[tuple[str, bool], dict[str, list]] = {}
    for ch in RrdReader(path).stream():
        b = ch.to_record_batch()
        cols = out.setdefault((ch.entity_path, ch.is_static), {})
        for name in b.schema.names:
            if "RowId" not in name and "row_id" not in name:
                cols.setdefault(name, []).extend(b.column(name).to_pylist())
    return out


def test_the_child_writes_the_recording_written_in_process(child_run):
    report, out = child_run
    assert report["threads_at_start"] == 1 and report["forked"]
    assert Path(report["child_path"]) == out / "child.rrd"
    child, here = _columns(out / "child.rrd"), _columns(out / "here.rrd")
    assert set(child) == set(here)
    assert len(child) > 20
    n_values = 0
    for key, cols in here.items():
        assert set(child[key]) == set(cols), key
        for name, values in cols.items():
            if name != "RecordingInfo:start_time":  # when each was written
                assert child[key][name] == values, (key, name)
            n_values += len(values)
    assert n_values > 1000
    assert not list(out.glob(".*.tmp"))


def test_the_recording_in_three_parts_is_the_same(child_run):
    report, out = child_run
    assert Path(report["two_parts"]) == out / "two_parts.rrd"
    two, here = _columns(out / "two_parts.rrd"), _columns(out / "here.rrd")
    assert set(two) == set(here)
    for key, cols in here.items():
        for name, values in cols.items():
            if name != "RecordingInfo:start_time":
                assert two[key][name] == values, (key, name)


def test_a_recording_begun_and_abandoned_leaves_nothing(child_run):
    report, _ = child_run
    assert report["abandoned_left"] is False
    assert report["kept"] == []  # the half-written file removed


def test_the_childs_error_is_raised_in_the_parent_with_its_setting(child_run):
    report, _ = child_run
    err = report["error"]
    assert err is not None and err["type"] == "InputError" and err["setting"] == "connect"
    assert "127.0.0.1:9" in err["text"]
    assert report["unreachable_written"]


def test_a_child_that_dies_is_a_clear_error_and_leaves_no_file(child_run):
    report, _ = child_run
    assert report["killed"] is not None
    text, setting = report["killed"]
    assert "signal 9" in text and "other outputs were written" in text
    assert setting == "recording"
    assert report["killed_left"] == []


def test_an_unused_child_is_reaped(child_run):
    report, _ = child_run
    assert report["reaped"]


def test_write_outputs_uses_the_child_only_for_a_log_it_fits(child_run):
    report, _ = child_run
    files = ["coefficients.json", "legs.csv", "legs.json", "mission.json", "recording.rrd",
             "report.html"]
    for name in ("outputs_child", "outputs_long"):
        assert report[name]["files"] == files, name
        assert report[name]["timings"] == ["report", "rerun"]
        assert report[name]["child_gone"], name
    assert report["threads_at_end"] >= 1


def test_no_child_is_forked_while_another_thread_runs():
    stop = threading.Event()
    t = threading.Thread(target=stop.wait)
    t.start()
    try:
        assert Recorder.start() is None
    finally:
        stop.set()
        t.join()


def test_the_pipe_carries_numpy_buffers_out_of_band():
    read, write = os.pipe()
    payload = {"a": np.arange(300_000, dtype=np.float64), "b": np.zeros((7, 2), np.float32),
               "text": "north", "none": None}
    got: list = []
    reader = threading.Thread(target=lambda: got.append(rmod._receive(read)))
    reader.start()
    rmod._send(write, payload)
    os.close(write)
    reader.join()
    os.close(read)
    assert np.array_equal(got[0]["a"], payload["a"]) and got[0]["b"].dtype == np.float32
    assert got[0]["text"] == "north" and got[0]["none"] is None


def test_a_closed_pipe_is_end_of_file_not_garbage():
    read, write = os.pipe()
    os.write(write, rmod._HEADER.pack(10, 0)[:5])  # a header cut short
    os.close(write)
    with pytest.raises(EOFError):
        rmod._receive(read)
    os.close(read)


CLI_PROBE = r"""
import sys
from sttlog.report import recorder as rmod

submitted = []
begun = []
_begin = rmod.Recorder.begin
def begin(self, path, log, **kwargs):
    begun.append(str(path))
    return _begin(self, path, log, **kwargs)
rmod.Recorder.begin = begin
identified = []
_identified = rmod.Recorder.identified
def identified_(self, ident):
    identified.append(ident is not None)
    return _identified(self, ident)
rmod.Recorder.identified = identified_
_submit = rmod.Recorder.submit
def submit(self, path, **kwargs):
    submitted.append(str(path))
    return _submit(self, path, **kwargs)
rmod.Recorder.submit = submit
from sttlog.cli import main
try:
    main(prog_name="sttlog", args=["analyze", sys.argv[1], "--out", sys.argv[2], *sys.argv[3:]])
except SystemExit as e:
    code = e.code
else:
    code = 0
print("BEGUN", *begun)
print("IDENTIFIED", *identified)
print("SUBMITTED", *submitted)
print("IN PARENT", "pyarrow" in sys.modules, "rerun" in sys.modules)
sys.exit(code)
"""


def _analyze_demo(out: Path, *flags: str) -> subprocess.CompletedProcess[str]:
    """``sttlog analyze sample_logs/demo.mcap --out OUT FLAGS`` in a fresh process (one
    thread: the child is used), through :data:`CLI_PROBE`."""
    if not hasattr(os, "fork"):
        pytest.skip("no os.fork here (Windows): the recording is always written in process")
    root = Path(__file__).resolve().parents[2]
    return subprocess.run([sys.executable, "-c", CLI_PROBE, str(root / "sample_logs/demo.mcap"),
                           str(out), *flags], capture_output=True, text=True, timeout=600,
                          env={**os.environ, "PYTHONPATH": str(root), "COLUMNS": "400"},
                          check=False)


@pytest.mark.slow
def test_sttlog_analyze_records_in_the_child(tmp_path):
    out = tmp_path / "out"
    proc = _analyze_demo(out)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert f"SUBMITTED {out / 'recording.rrd'}" in proc.stdout
    assert "IDENTIFIED True\n" in proc.stdout  # sent once, as soon as it existed
    # the analysing process imported neither Rerun nor pyarrow (pandas' optional import)
    assert "IN PARENT False False" in proc.stdout
    assert f"wrote {out / 'recording.rrd'}" in proc.stdout  # the CLI says so
    assert (out / "recording.rrd").stat().st_size > 10_000
    assert not list(out.glob(".*.tmp"))


@pytest.mark.slow
def test_a_failed_analysis_leaves_no_folder_and_no_file(tmp_path):
    # the child began the recording (the log's part) in the folder the parent made; the
    # analysis then fails (no waypoint passed within 1 cm): both go, the error is the CLI's
    out = tmp_path / "out"
    proc = _analyze_demo(out, "--acceptance-radius", "0.01")
    assert proc.returncode == 2, proc.stderr[-3000:]
    assert "no leg to analyse" in proc.stderr
    assert f"BEGUN {out / 'recording.rrd'}" in proc.stdout
    assert "SUBMITTED\n" in proc.stdout  # nothing was submitted
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []
