"""`sttlog analyze LOG`: the main job.

Reads the log, identifies the coefficients (or takes them), cuts the legs, re-plans every
leg with the fast and the rigorous planner, plans the mission optimum (headings at the
waypoints free), and writes coefficients.json, legs.json, legs.csv, mission.json,
report.html and recording.rrd into ``--out`` (default ``<log stem>_sttlog/``
beside the log). The log is only read; every output is written atomically.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from sttlog.cli import options as opt
from sttlog.cli._app import app, reports_errors
from sttlog.errors import InputError

if TYPE_CHECKING:
    from rich.progress import TaskID
    from rich.table import Table

    from sttlog.analysis.pipeline import Analysis

STAGES = {"load": "reading the log", "identify": "identifying a_psi, a_beta",
          "replan": "re-planning legs", "uncertainty": "95 % intervals (Monte Carlo)",
          "mission": "planning the mission optimum",
          "report": "writing report.html",
          "rerun": "writing the Rerun recording"}


def _summary_table(a: Analysis) -> Table:
    from rich.table import Table

    tab = Table(title="Legs (times in s)", show_lines=False)
    for col in ("leg", "WP", "flown", "fast", "type", "optimal", "lost", "rigorous"):
        tab.add_column(col, justify="right")

    def f(v: float | None) -> str:
        return "—" if v is None or not math.isfinite(v) else f"{v:.2f}"

    for r in a.results:
        rig = r.rigorous
        tab.add_row(
            str(r.leg.index), f"{r.leg.waypoint_from}→{r.leg.waypoint_to}",
            f(r.leg.flown_time_s), f(r.fast.time_s) if r.fast.converged else "—",
            r.fast.detail.get("variant", "") if r.fast.converged else "—",
            f(r.optimal.time_s), f(r.time_lost_s),
            "—" if rig is None else ("converged" if rig.converged else "failed"),
        )
    return tab


def _mission_line(a: Analysis) -> str:
    """The three totals of mission.json, one line."""
    from sttlog.analysis.tables import mission_totals_text

    return "mission: " + mission_totals_text(a)


@app.command("analyze")
@reports_errors
def analyze_command(
    log: opt.LogArg,
    out: Annotated[Path | None, typer.Option(
        "--out", help="Output folder; default <log stem>_sttlog/ beside the log.")] = None,
    a_psi: opt.APsi = None,
    a_beta: opt.ABeta = None,
    delta_max: opt.DeltaMax = None,
    airspeed: opt.Airspeed = None,
    acceptance_radius: opt.AcceptanceRadius = opt.DEFAULT_ACCEPTANCE_RADIUS,
    waypoints: opt.Waypoints = None,
    rigorous: opt.Rigorous = True,
    dubins: opt.Dubins = True,
    recording: opt.Recording = True,
    spawn: Annotated[bool, typer.Option("--spawn", help="Open the Rerun viewer too.")] = False,
    connect: Annotated[str | None, typer.Option(
        "--connect", help="Also stream to a running Rerun viewer at this URL "
        "(e.g. rerun+http://127.0.0.1:9876/proxy).")] = None,
    config: opt.Config = None,
    start: opt.Start = None,
    end: opt.End = None,
    pose_topic: opt.PoseTopic = None,
    velocity_topic: opt.VelocityTopic = None,
    wind_topic: opt.WindTopic = None,
    rudder_topic: opt.RudderTopic = None,
    airspeed_topic: opt.AirspeedTopic = None,
    waypoints_topic: opt.WaypointsTopic = None,
    msg_path: opt.MsgPath = None,
) -> None:
    """Re-plan every flown leg with the fast and the rigorous planner; review in Rerun."""
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        Progress,
        TaskProgressColumn,
        TextColumn,
        TimeElapsedColumn,
    )

    from sttlog.jit import module_hidden

    # pandas imports pyarrow when it is installed (35 MB and 0.05-0.1 s), for features
    # the analysis does not use; Rerun, which needs it, runs in the recording's child,
    # which imports pyarrow itself (sttlog.report.recorder)
    with module_hidden("pyarrow"):
        from sttlog.analysis.outputs import FILES, write_outputs
        from sttlog.analysis.pipeline import analyze
    from sttlog.report.recorder import recorder as recording_process

    if not log.exists():
        raise InputError(f"log {log} not found")
    reader_doc, config_dmax = opt.split_config(config)
    reader_doc = opt.with_msg_paths(reader_doc, msg_path)
    reader_doc = opt.with_window(reader_doc, start, end)
    topics = opt.role_topics(pose_topic, velocity_topic, wind_topic, rudder_topic,
                             airspeed_topic, waypoints_topic)
    opts = opt.analyze_options(
        a_psi=a_psi, a_beta=a_beta, delta_max=delta_max, airspeed=airspeed,
        config_delta_max=config_dmax, acceptance_radius=acceptance_radius,
        waypoints=waypoints, rigorous=rigorous, dubins=dubins)
    out_dir = opt.out_folder(out if out is not None else opt.default_out_dir(log), log)
    console = Console(stderr=True)
    # the recording's child is forked before the progress bar starts its thread: it
    # imports Rerun while this process reads and analyses (sttlog.report.recorder)
    with recording_process(recording) as child, \
            Progress(TextColumn("{task.description}"), BarColumn(), TaskProgressColumn(),
                     TimeElapsedColumn(), console=console, transient=False,
                     disable=not sys.stderr.isatty()) as bar:
        tasks: dict[str, TaskID] = {}

        def progress(stage: str, done: int, total: int) -> None:
            if stage not in tasks:
                tasks[stage] = bar.add_task(STAGES.get(stage, stage), total=max(total, 1))
            bar.update(tasks[stage], completed=done, total=max(total, 1))

        progress("load", 0, 1)
        flight = opt.load_log(log, reader_doc, topics, opt.required_roles(opts), bar=bar)
        progress("load", 1, 1)
        if child is not None and not child.fits(len(flight.table)):
            child.close()  # a long log: recorded here, and the child's memory freed now
            child = None
        elif child is not None and recording:
            # the child imports Rerun and records the log's part during the analysis
            child.begin(out_dir / FILES["recording"], flight, spawn=spawn, connect=connect)
        result = analyze(flight, opts, progress,
                         identified=child.identified if child is not None else None)
        written = write_outputs(result, out_dir, recording=recording, spawn=spawn,
                                connect=connect, progress=progress, recorder=child)
        for stage in ("report", "rerun"):
            if stage in tasks:
                progress(stage, 1, 1)
    out_console = Console()
    out_console.print(_summary_table(result))
    legs = result.leg_summary
    m = result.model
    lost = "n/a" if legs.time_lost_total_s is None else f"{legs.time_lost_total_s:.2f} s"
    unc = result.uncertainty
    if legs.time_lost_total_s is not None and unc is not None and unc.time_lost_total_ci95:
        lo, hi = unc.time_lost_total_ci95
        lost += f" (95 %: {lo:.2f} to {hi:.2f} s)"
    out_console.print(
        f"model: V = {m.airspeed:.2f} m/s, a_psi = {m.a_psi:.4g} 1/s, a_beta = {m.a_beta:.4g}, "
        f"delta_max = {m.delta_max:.4g} rad; {legs.n_legs} legs, rigorous converged "
        f"on {legs.n_rigorous_converged}; time lost total {lost}")
    out_console.print(_mission_line(result))
    if flight.read.window is not None:
        out_console.print(f"window: {flight.read.window.describe()}")
    if result.identification_skipped:
        out_console.print(result.identification_skipped)
    for w in result.warnings:
        out_console.print(f"warning: {w}")
    for p in written.paths.values():
        out_console.print(f"wrote {p}")
