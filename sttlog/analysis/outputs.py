"""The analysis folder: coefficients.json, legs.json, legs.csv, report.html and
recording.rrd, each written atomically.

Above both :mod:`sttlog.analysis.pipeline` (the data) and :mod:`sttlog.report` (which
renders it), so that neither imports the other's caller.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from sttlog.analysis.pipeline import (
    FILES,
    Analysis,
    Progress,
    coefficients_json,
    leg_rows,
    legs_csv,
)
from sttlog.errors import InputError
from sttlog.io.atomic import write_text

__all__ = ["FILES", "write_outputs"]


def write_outputs(
    analysis: Analysis,
    out_dir: str | Path,
    *,
    recording: bool = True,
    spawn: bool = False,
    connect: str | None = None,
    progress: Progress | None = None,
) -> dict[str, Path]:
    """Write the analysis files into ``out_dir`` (created if needed), each atomically.

    Returns the paths written. ``analysis.timings`` gains "report" and "rerun".
    """
    from sttlog.report.analysis import render_analysis_report

    out = Path(out_dir)
    src = analysis.log.meta.get("path")
    if src and Path(src).resolve() == out.resolve():
        raise InputError(f"the output folder {out} is the log itself; choose another folder",
                         setting="out_dir")
    out.mkdir(parents=True, exist_ok=True)
    say = progress or (lambda stage, done, total: None)
    paths: dict[str, Path] = {}
    rows = leg_rows(analysis)
    paths["coefficients"] = write_text(
        out / FILES["coefficients"],
        json.dumps(coefficients_json(analysis), indent=2, allow_nan=False) + "\n")
    paths["legs_json"] = write_text(out / FILES["legs_json"],
                                     json.dumps(rows, indent=2, allow_nan=False) + "\n")
    paths["legs_csv"] = write_text(out / FILES["legs_csv"], legs_csv(rows))
    t0 = time.perf_counter()
    say("report", 0, 1)
    paths["report"] = write_text(out / FILES["report"], render_analysis_report(analysis))
    analysis.timings["report"] = time.perf_counter() - t0
    if recording:
        from sttlog.report.recording import save_recording

        t0 = time.perf_counter()
        say("rerun", 0, 1)
        paths["recording"] = save_recording(out / FILES["recording"], analysis.log,
                                            analysis.results, analysis.identification,
                                            spawn=spawn, connect=connect,
                                            waypoints=analysis.cut.waypoints)
        analysis.timings["rerun"] = time.perf_counter() - t0
    return paths
