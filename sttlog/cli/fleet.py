"""`sttlog fleet LOGS... --out DIR`: the analyze pipeline on many logs, on Dask.

One Dask task per log (a local cluster sized to the machine, or ``--scheduler`` for an
existing one); each log's outputs go to DIR/<log name>/ as its task finishes, the fleet's
table to DIR/fleet.csv and DIR/fleet.json, the figures to DIR/fleet_report.html.

Exit status: 0 every log ok (analysed, or up to date and skipped); 1 some logs failed (the
others' outputs are written, the table says why each failed); 2 bad usage or input (a glob
that matches nothing, a missing path, a bad --config, an unreachable scheduler).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from sttlog.cli import options as opt
from sttlog.cli._app import app, reports_errors
from sttlog.errors import InputError

if TYPE_CHECKING:
    from pipelines.fleet_row import FleetRow


def _row_line(r: FleetRow) -> str:
    """One line per finished log (rich markup; the log's name and reason escaped)."""
    from rich.markup import escape

    name = escape(r.name)
    if not r.ok:
        return f"[red]failed[/red] {name}: {escape(r.reason or '')}"
    tag = "up to date" if r.skipped else f"{r.wall_time_s:.1f} s"
    a_psi = "—" if r.a_psi is None else f"{r.a_psi:.4g}"
    a_beta = "—" if r.a_beta is None else f"{r.a_beta:.4g}"
    return (f"[green]ok[/green] {name}: a_psi {a_psi} 1/s, a_beta {a_beta}, "
            f"{r.n_legs} legs ({tag})")


@app.command("fleet")
@reports_errors
def fleet_command(
    logs: Annotated[list[str], typer.Argument(
        help="Logs: .mcap files, rosbag2 folders or globs (quote them: 'flights/*.mcap').",
        show_default=False)],
    out: Annotated[Path, typer.Option(
        "--out", help="Output folder: DIR/<log name>/ per log, fleet.csv, fleet.json, "
        "fleet_report.html.")],
    scheduler: Annotated[str | None, typer.Option(
        "--scheduler", help="Address of a running Dask scheduler (tcp://host:8786); "
        "default: a local cluster.")] = None,
    workers: Annotated[int | None, typer.Option(
        "--workers", min=1, help="Worker processes of the local cluster, one thread each "
        "(default: one per CPU, at most one per log).")] = None,
    force: Annotated[bool, typer.Option(
        "--force", help="Re-analyse logs whose outputs are up to date.")] = False,
    hang_timeout: Annotated[float | None, typer.Option(
        "--hang-timeout", min=1.0, help="A log whose task makes no progress for this long, "
        "s of its own time (time spent waiting for a busy CPU does not count), has its worker "
        "restarted; it is retried once, then failed (default: 300 s).")] = None,
    dashboard_address: Annotated[str, typer.Option(
        "--dashboard-address", help="Dashboard of the local cluster (':0': any free "
        "port).")] = ":8787",
    a_psi: opt.APsi = None,
    a_beta: opt.ABeta = None,
    delta_max: opt.DeltaMax = None,
    airspeed: opt.Airspeed = None,
    acceptance_radius: opt.AcceptanceRadius = opt.DEFAULT_ACCEPTANCE_RADIUS,
    waypoints: opt.Waypoints = None,
    rigorous: opt.Rigorous = True,
    dubins: opt.Dubins = True,
    recording: opt.Recording = True,
    config: opt.Config = None,
    start: opt.Start = None,
    end: opt.End = None,
    pose_topic: opt.PoseTopic = None,
    velocity_topic: opt.VelocityTopic = None,
    wind_topic: opt.WindTopic = None,
    rudder_topic: opt.RudderTopic = None,
    airspeed_topic: opt.AirspeedTopic = None,
    waypoints_topic: opt.WaypointsTopic = None,
) -> None:
    """Analyse many logs on Dask: one task per log, one table of coefficients.

    Exit status 0: all ok; 1: some logs failed (partial); 2: bad usage or input.
    """
    from rich.console import Console
    from rich.markup import escape
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
    )

    from pipelines.fleet import (
        DEFAULT_HANG_TIMEOUT_S,
        FleetSpec,
        default_workers,
        exit_status,
        expand_logs,
        fleet_client,
        plan_tasks,
        run_fleet,
        run_meta,
        warm_workers,
        write_fleet_report,
        write_fleet_tables,
    )
    from pipelines.fleet_row import summary_counts

    if scheduler is not None and workers is not None:
        raise InputError("--workers sizes the local cluster; with --scheduler, size the "
                         "cluster with its `dask worker` commands")
    opt.out_folder(out)
    paths = expand_logs(logs)
    reader_doc, config_dmax = opt.split_config(config)
    reader_doc = opt.with_window(reader_doc, start, end)  # seconds: from each log's start
    options = opt.analyze_options(
        a_psi=a_psi, a_beta=a_beta, delta_max=delta_max, airspeed=airspeed,
        config_delta_max=config_dmax, acceptance_radius=acceptance_radius,
        waypoints=waypoints, rigorous=rigorous, dubins=dubins)
    topics = opt.role_topics(pose_topic, velocity_topic, wind_topic, rudder_topic,
                             airspeed_topic, waypoints_topic)
    spec = FleetSpec(out_dir=out, reader_doc=reader_doc, topics=topics, options=options,
                     recording=recording, force=force, airframe=opt.config_airframe(config))
    tasks = plan_tasks(paths, spec)
    err = Console(stderr=True, highlight=False)
    t0 = time.perf_counter()
    n_workers = workers or (None if scheduler else default_workers(len(tasks)))
    with fleet_client(scheduler, n_workers, dashboard_address=dashboard_address) as client:
        where = scheduler or f"local cluster, {n_workers} worker(s) x 1 thread"
        err.print(f"{len(tasks)} log(s) on {where}", soft_wrap=True)
        err.print(f"dashboard: {client.dashboard_link}", soft_wrap=True)
        warm = warm_workers(client, spec.recording)
        for w in warm:
            if not w.ok:  # a speed-up only: the worker's first log imports what it needs
                where = escape(w.worker or "the cluster")
                err.print(f"[yellow]warm-up failed[/yellow] on {where}: "
                          f"{escape(w.error or '')}", soft_wrap=True)
        meta = run_meta(spec, client, warm_up=[w.to_json() for w in warm])
        with Progress(TextColumn("logs"), BarColumn(), MofNCompleteColumn(),
                      TimeElapsedColumn(), console=err, transient=False,
                      disable=not sys.stderr.isatty()) as bar:
            job = bar.add_task("logs", total=len(tasks))

            def on_row(row: FleetRow, done: int, total: int) -> None:
                bar.console.print(_row_line(row))
                bar.update(job, completed=done)

            rows = run_fleet(client, tasks, out, meta, on_row=on_row,
                             hang_timeout_s=hang_timeout or DEFAULT_HANG_TIMEOUT_S)
    meta = {**meta, "complete": True, "wall_time_s": time.perf_counter() - t0}
    written = write_fleet_tables(rows, out, meta)
    written["report"] = write_fleet_report(rows, out, meta)
    c = summary_counts(rows)
    status = exit_status(rows)
    stdout = Console(highlight=False)
    stdout.print(f"{c['logs']} logs: {c['ok']} ok ({c['skipped']} up to date), "
                 f"{c['failed']} failed; {meta['wall_time_s']:.1f} s")
    for p in written.values():
        stdout.print(f"wrote {p}")
    if status:
        raise typer.Exit(status)
