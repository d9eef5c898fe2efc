"""The analysis pipeline: FlightLog -> coefficients -> legs -> plans -> outputs.

:func:`analyze` is pure (no files): identify the coefficients (or take them as given),
cut the legs, re-plan each with the fast and the rigorous planner (and the a_beta = 0
model), and time each stage. :func:`write_outputs` writes coefficients.json, legs.json,
legs.csv, report.html and recording.rrd into a folder, each atomically.
"""

from __future__ import annotations

import csv
import io
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sttlog.analysis.legs import DEFAULT_ACCEPTANCE_RADIUS, LegCut, cut_legs
from sttlog.analysis.replan import LegResult, replan_leg
from sttlog.errors import IdentificationError, InputError
from sttlog.flightlog import FlightLog
from sttlog.identify import Identification, identify
from sttlog.io.atomic import write_text
from sttlog.jsonsafe import json_num
from sttlog.model import VehicleModel

#: Output file names in the analysis folder.
FILES = {
    "coefficients": "coefficients.json",
    "legs_json": "legs.json",
    "legs_csv": "legs.csv",
    "report": "report.html",
    "recording": "recording.rrd",
}

Progress = Callable[[str, int, int], None]  # (stage, done, total)


@dataclass(frozen=True)
class Coefficients:
    """Model coefficients given by the user instead of identified (None: identify)."""

    a_psi: float | None = None
    a_beta: float | None = None
    delta_max: float | None = None
    airspeed: float | None = None

    @property
    def complete(self) -> bool:
        """True when a_psi, a_beta and delta_max are all given."""
        return None not in (self.a_psi, self.a_beta, self.delta_max)


@dataclass(frozen=True)
class AnalyzeOptions:
    """Options of :func:`analyze`.

    acceptance_radius : m; waypoints : (N, 2) x north / y east, m, or None for the log's;
    rigorous, dubins : also run the rigorous planner and the a_beta = 0 model;
    coefficients : given coefficients (any not given are identified).
    """

    acceptance_radius: float = DEFAULT_ACCEPTANCE_RADIUS
    waypoints: np.ndarray | None = None
    rigorous: bool = True
    dubins: bool = True
    coefficients: Coefficients = field(default_factory=Coefficients)


@dataclass(frozen=True)
class Analysis:
    """Everything an analysis found.

    model_source says where each coefficient came from ("identified" or "given").
    timings are wall-clock seconds per stage.
    identification_skipped: the reason when identification was not run (the coefficients
    were given and the log has no deflection to identify from).
    """

    log: FlightLog
    identification: Identification | None
    model: VehicleModel
    model_source: dict[str, str]
    cut: LegCut
    results: tuple[LegResult, ...]
    timings: dict[str, float]
    warnings: tuple[str, ...] = ()
    #: Why identification did not run (None: it ran, or failed and said so in warnings).
    identification_skipped: str | None = None


def _model(log: FlightLog, ident: Identification | None, given: Coefficients
           ) -> tuple[VehicleModel, dict[str, str]]:
    src: dict[str, str] = {}

    def pick(name: str, identified: float | None) -> float:
        v = getattr(given, name)
        if v is not None:
            src[name] = "given"
            return float(v)
        if identified is None or not math.isfinite(identified):
            raise IdentificationError(
                f"{name} could not be identified from this log; give it with "
                f"--{name.replace('_', '-')}"
            )
        src[name] = "identified"
        return float(identified)

    a_psi = pick("a_psi", ident.a_psi.value if ident else None)
    a_beta = pick("a_beta", ident.a_beta.value if ident and ident.a_beta else None)
    dmax = pick("delta_max", ident.delta_max if ident else None)
    if given.airspeed is not None:
        v = float(given.airspeed)
        src["airspeed"] = "given"
    elif ident is not None:
        v = float(ident.airspeed)
        src["airspeed"] = "identified (median)"
    else:
        air = log.table["airspeed"].to_numpy(float)
        if not np.isfinite(air).any():
            raise InputError(
                "the log has no airspeed topic and no wind topic (airspeed = |ground velocity "
                "- wind| needs the wind), so the airspeed is unknown: give it (the airspeed "
                "coefficient, --airspeed V in m/s)")
        v = float(np.nanmedian(air))
        src["airspeed"] = "median of the log"
    return VehicleModel(v, a_psi, a_beta, dmax), src


def analyze(log: FlightLog, options: AnalyzeOptions | None = None,
            progress: Progress | None = None) -> Analysis:
    """Identify, cut legs and re-plan every leg of ``log``.

    Identification is skipped when a_psi, a_beta and delta_max are all given and the log
    has no deflection data (``Analysis.identification_skipped`` says so).

    Raises
    ------
    IdentificationError
        Coefficients neither identifiable nor given.
    InputError
        The airspeed is neither given nor in the log (no airspeed and no wind topic).
    LogError
        No legs (no waypoints, fewer than two passages, no wind).
    """
    opt = options or AnalyzeOptions()
    timings: dict[str, float] = {}
    warnings: list[str] = []
    say = progress or (lambda stage, done, total: None)

    t0 = time.perf_counter()
    say("identify", 0, 1)
    ident: Identification | None = None
    skipped = None
    if opt.coefficients.complete and not np.isfinite(log.table["delta_r"].to_numpy(float)).any():
        # nothing to identify from (no deflection topic), nothing needed: the coefficients
        # are given
        skipped = ("identification skipped: a_psi, a_beta and delta_max are given and the log "
                   "has no deflection (delta_r) to identify from")
    else:
        try:
            ident = identify(log, delta_max=opt.coefficients.delta_max)
        except IdentificationError as err:
            if not opt.coefficients.complete:
                raise
            warnings.append(f"identification failed, using the given coefficients: {err}")
    model, source = _model(log, ident, opt.coefficients)
    timings["identify"] = time.perf_counter() - t0
    say("identify", 1, 1)

    t0 = time.perf_counter()
    cut = cut_legs(log, opt.waypoints, opt.acceptance_radius)
    if cut.missed:
        warnings.append(f"waypoint(s) {', '.join(map(str, cut.missed))} not passed within "
                        f"{cut.acceptance_radius:g} m: skipped")
    timings["legs"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    xy = log.table[["x", "y"]].to_numpy(float)
    results = []
    n = len(cut.legs)
    for k, leg in enumerate(cut.legs):
        say("replan", k, n)
        results.append(replan_leg(leg, model, xy[leg.row_start : leg.row_end + 1],
                                  rigorous=opt.rigorous, dubins=opt.dubins))
    say("replan", n, n)
    timings["replan"] = time.perf_counter() - t0
    return Analysis(log, ident, model, source, cut, tuple(results), timings, tuple(warnings),
                    skipped)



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
    if analysis.identification_skipped:
        out["identification_skipped"] = analysis.identification_skipped
    if analysis.log.read.window is not None:
        out["window"] = analysis.log.read.window.to_json()
    return out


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
    src = analysis.log.read.path
    if src is not None and src.resolve() == out.resolve():
        raise InputError(f"--out {out} is the log itself; choose another folder")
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
