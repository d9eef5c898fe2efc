"""The files of an analysis: coefficients.json, legs.json, legs.csv, report.html, recording.rrd.

:func:`leg_rows`, :func:`legs_csv` and :func:`coefficients_json` turn an
:class:`~sttlog.analysis.pipeline.Analysis` into plain JSON / CSV; :func:`write_outputs`
writes every file into a folder, each atomically (:mod:`sttlog.io.atomic`), and returns a
:class:`WrittenOutputs` with the paths and the time each stage took.
"""

from __future__ import annotations

import csv
import io
import json
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sttlog.analysis.pipeline import Analysis, Progress
from sttlog.errors import InputError
from sttlog.io.atomic import write_text
from sttlog.jsonsafe import json_num

#: Output file names in the analysis folder.
FILES = {
    "coefficients": "coefficients.json",
    "legs_json": "legs.json",
    "legs_csv": "legs.csv",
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
        was written) "rerun".
    """

    paths: Mapping[str, Path]
    timings: Mapping[str, float]
def leg_rows(analysis: Analysis) -> list[dict[str, Any]]:
    """legs.json rows (plain JSON types; null where a value does not exist)."""
    rows = []
    for r in analysis.results:
        lg = r.leg
        rig = r.rigorous
        rows.append({
            "index": lg.index,
            "waypoint_from": lg.waypoint_from,
            "waypoint_to": lg.waypoint_to,
            "t_start": lg.t_start,
            "t_end": lg.t_end,
            "start": list(lg.start),
            "end": list(lg.end),
            "wind": list(lg.wind),
            "wind_std": list(lg.wind_std),
            "flown_time_s": lg.flown_time_s,
            "fast_time_s": json_num(r.fast.time_s) if r.fast.converged else None,
            "fast_path_type": r.fast.path_type if r.fast.converged else None,
            "fast_variant": r.fast.detail.get("variant") if r.fast.converged else None,
            "rigorous_time_s": json_num(rig.time_s) if rig is not None and rig.converged else None,
            "rigorous_converged": bool(rig.converged) if rig is not None else None,
            "rigorous_reason": (rig.reason or None) if rig is not None and not rig.converged
            else None,
            "dubins_time_s": json_num(r.dubins.time_s) if r.dubins is not None
            and r.dubins.converged else None,
            "time_lost_s": json_num(r.time_lost_s),
            "optimal_source": r.optimal_source,
            "deviation_mean_m": json_num(r.deviation_mean_m),
            "deviation_max_m": json_num(r.deviation_max_m),
        })
    return rows


CSV_FIELDS = ("index", "waypoint_from", "waypoint_to", "t_start", "t_end", "start_x",
              "start_y", "start_psi", "end_x", "end_y", "end_psi", "wind_x", "wind_y",
              "flown_time_s", "fast_time_s", "fast_path_type", "rigorous_time_s",
              "rigorous_converged", "dubins_time_s", "time_lost_s", "optimal_source",
              "deviation_mean_m", "deviation_max_m")


def legs_csv(rows: list[dict[str, Any]]) -> str:
    """legs.csv text: one row per leg, states and wind split into columns."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_FIELDS, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        flat = dict(r)
        for key, names in (("start", ("start_x", "start_y", "start_psi")),
                           ("end", ("end_x", "end_y", "end_psi")),
                           ("wind", ("wind_x", "wind_y"))):
            flat.update(zip(names, r[key], strict=True))
        w.writerow({k: ("" if flat.get(k) is None else flat[k]) for k in CSV_FIELDS})
    return buf.getvalue()


def coefficients_json(analysis: Analysis) -> dict[str, Any]:
    """coefficients.json: the identification (when it ran) plus the model used."""
    out: dict[str, Any] = analysis.identification.to_json() if analysis.identification else {}
    m = analysis.model
    out["model_used"] = {"airspeed": m.airspeed, "a_psi": m.a_psi, "a_beta": m.a_beta,
                         "delta_max": m.delta_max, "rho": m.rho, "beta_hat": m.beta_hat,
                         "source": analysis.model_source}
    return out


def write_outputs(
    analysis: Analysis,
    out_dir: str | Path,
    *,
    recording: bool = True,
    spawn: bool = False,
    connect: str | None = None,
    progress: Progress | None = None,
) -> WrittenOutputs:
    """Write the analysis files into ``out_dir`` (created if needed), each atomically.

    Parameters
    ----------
    analysis : the result of :func:`sttlog.analysis.pipeline.analyze`.
    out_dir : the folder; it must not be the log itself.
    recording : also write recording.rrd (Rerun); ``spawn`` / ``connect`` also show it
        in a viewer.
    progress : called with (stage, done, total) for "report" and "rerun".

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
    timings["report"] = time.perf_counter() - t0
    if recording:
        from sttlog.report.recording import save_recording

        t0 = time.perf_counter()
        say("rerun", 0, 1)
        paths["recording"] = save_recording(out / FILES["recording"], analysis.log,
                                            analysis.results, analysis.identification,
                                            spawn=spawn, connect=connect,
                                            waypoints=analysis.cut.waypoints)
        timings["rerun"] = time.perf_counter() - t0
    return WrittenOutputs(paths, timings)
