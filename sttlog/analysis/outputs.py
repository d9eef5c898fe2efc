"""The files of an analysis: coefficients.json, legs.json, legs.csv, mission.json, report.html,
recording.rrd.

:mod:`sttlog.analysis.tables` turns an :class:`~sttlog.analysis.pipeline.Analysis` into
plain JSON / CSV; :func:`write_outputs` writes every file into a folder, each atomically
(:mod:`sttlog.atomic`), and returns a :class:`WrittenOutputs` with the paths and the
time each stage took.
"""

from __future__ import annotations

import contextlib
import gc
import json
import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sttlog.analysis.pipeline import Analysis, Progress
from sttlog.analysis.tables import coefficients_json, leg_rows, legs_csv, mission_json
from sttlog.atomic import write_text
from sttlog.errors import InputError
from sttlog.memory import release

if TYPE_CHECKING:
    from sttlog.report.recorder import Recorder

#: Output file names in the analysis folder.
FILES = {
    "coefficients": "coefficients.json",
    "legs_json": "legs.json",
    "legs_csv": "legs.csv",
    "mission": "mission.json",
    "report": "report.html",
    "recording": "recording.rrd",
}


@dataclass(frozen=True)
class WrittenOutputs:
    """What :func:`write_outputs` wrote.

    Attributes
    ----------
    paths : key of :data:`FILES` -> path written.
    timings : wall-clock seconds of the writing stages, "report" and (when the recording
        was written) "rerun"; with a :class:`~sttlog.report.recorder.Recorder` "rerun" is
        the time from handing the recording to the child to its end (it overlaps the
        report).
    """

    paths: Mapping[str, Path]
    timings: Mapping[str, float]
@contextlib.contextmanager
def _collector_paused() -> Iterator[None]:
    """Python's cyclic garbage collector off for a block (and back on as it was after).

    The report and the recording allocate many short-lived objects (tuples, floats) and
    make no garbage cycles worth collecting before they return; every collection they
    trigger would rescan the analysis' long-lived objects instead."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def write_outputs(
    analysis: Analysis,
    out_dir: str | Path,
    *,
    recording: bool = True,
    spawn: bool = False,
    connect: str | None = None,
    progress: Progress | None = None,
    recorder: Recorder | None = None,
) -> WrittenOutputs:
    """Write the analysis files into ``out_dir`` (created if needed), each atomically.

    Parameters
    ----------
    analysis : the result of :func:`sttlog.analysis.pipeline.analyze`.
    out_dir : the folder; it must not be the log itself.
    recording : also write recording.rrd (Rerun); ``spawn`` / ``connect`` also show it
        in a viewer.
    progress : called with (stage, done, total) for "report" and "rerun".
    recorder : a child process started before the log was read
        (:class:`~sttlog.report.recorder.Recorder`): it writes recording.rrd while this
        process writes the report, if the log is short enough
        (:meth:`~sttlog.report.recorder.Recorder.fits`); otherwise it is closed and the
        recording written here. Either way the file is the same.

    Returns
    -------
    WrittenOutputs
        The paths written and the seconds the report and the recording took.

    Raises
    ------
    InputError
        ``out_dir`` is the log.
    """
    from sttlog.report.analysis import render_analysis_report

    out = Path(out_dir)
    src = analysis.log.read.path
    if src is not None and src.resolve() == out.resolve():
        raise InputError(f"the output folder {out} is the log itself; choose another folder")
    out.mkdir(parents=True, exist_ok=True)
    say = progress or (lambda stage, done, total: None)
    paths: dict[str, Path] = {}
    timings: dict[str, float] = {}
    in_child = recording and recorder is not None and recorder.fits(len(analysis.log.table))
    if recorder is not None and not in_child:
        recorder.close()
    recording_args: dict[str, Any] = {
        "log": analysis.log, "results": analysis.results, "ident": analysis.identification,
        "spawn": spawn, "connect": connect, "waypoints": analysis.cut.waypoints,
        "uncertainty": analysis.uncertainty, "mission": analysis.mission}

    def tables() -> None:
        rows = leg_rows(analysis)
        paths["coefficients"] = write_text(
            out / FILES["coefficients"],
            json.dumps(coefficients_json(analysis), indent=2, allow_nan=False) + "\n")
        paths["legs_json"] = write_text(out / FILES["legs_json"],
                                         json.dumps(rows, indent=2, allow_nan=False) + "\n")
        paths["legs_csv"] = write_text(out / FILES["legs_csv"], legs_csv(rows))
        paths["mission"] = write_text(out / FILES["mission"],
                                      json.dumps(mission_json(analysis), indent=2,
                                                 allow_nan=False) + "\n")

    if in_child:
        # the child records first, while the report and then the tables are written here
        # (the tables last: they fill the wait for the child)
        assert recorder is not None
        t_rec = time.perf_counter()
        recorder.submit(out / FILES["recording"], **recording_args)
    else:
        tables()
    t0 = time.perf_counter()
    say("report", 0, 1)
    try:
        with _collector_paused():
            paths["report"] = write_text(out / FILES["report"],
                                         render_analysis_report(analysis))
        timings["report"] = time.perf_counter() - t0
    finally:
        if in_child:
            tables()  # also when the report failed: the tables are not lost
    release()  # the page's strings back to the OS before the recording (sttlog.memory)
    if in_child:
        assert recorder is not None
        say("rerun", 0, 1)
        paths["recording"] = recorder.result()
        timings["rerun"] = time.perf_counter() - t_rec
    elif recording:
        from sttlog.report.recording import save_recording

        t0 = time.perf_counter()
        say("rerun", 0, 1)
        with _collector_paused():
            paths["recording"] = save_recording(out / FILES["recording"], **recording_args)
        timings["rerun"] = time.perf_counter() - t0
    return WrittenOutputs({k: paths[k] for k in FILES if k in paths}, timings)
