"""`sttlog identify LOG`: a_psi and a_beta with intervals, coefficients.json and report.html.

Writes into ``--out`` (default: ``<log stem>_sttlog/`` beside the log), each file atomically
(temporary file in the same folder, then os.replace); the log itself is only read.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from sttlog.cli import options as opt
from sttlog.cli._app import app, reports_errors
from sttlog.cli.options import default_out_dir, load_log, split_config
from sttlog.cli.options import topic_option as _topic
from sttlog.errors import IdentificationError, InputError

if TYPE_CHECKING:
    from sttlog.flightlog import FlightLog
    from sttlog.identify import Identification

COEFFICIENTS_NAME = "coefficients.json"


#: How identification passes the reader's warnings on (sttlog.identify).
READER_PREFIX = "log reader: "


def summary_lines(ident: Identification) -> list[str]:
    """Human-readable result lines for the terminal."""
    a = ident.a_psi
    out = [f"a_psi  = {a.value:.5g} 1/s  95% [{a.ci95[0]:.5g}, {a.ci95[1]:.5g}]  "
           f"R2 {a.r2:.4f}  n {a.n}"]
    if ident.a_beta is not None:
        b = ident.a_beta
        out.append(f"a_beta = {b.value:.5g}      95% [{b.ci95[0]:.5g}, {b.ci95[1]:.5g}]  "
                   f"R2 {b.r2:.4f}  n {b.n}")
    else:
        out.append("a_beta = not identified (no wind in the log)")
    fw = ident.flight_wind
    if fw is not None:
        (nlo, nhi), (elo, ehi) = fw.wind.ci95
        out.append(f"wind (flight's own) = ({fw.wind.north:.2f}, {fw.wind.east:.2f}) m/s "
                   f"north/east, 95% [{nlo:.2f}, {nhi:.2f}] / [{elo:.2f}, {ehi:.2f}] "
                   f"({fw.model})")
    if ident.logged_wind is not None:
        lw = ident.logged_wind
        out.append(f"wind (logged) = ({lw.north:.2f}, {lw.east:.2f}) m/s north/east")
    out.append(f"V = {ident.airspeed:.3f} m/s, delta_max = {ident.delta_max:.4g} rad "
               f"({ident.delta_max_source}), rho = {ident.rho:.1f} m, "
               f"lag = {ident.lag_s:.3f} s ({ident.lag_model})")
    # the reader's own warnings were shown as it read (sttlog: warning: ...): once
    out += [f"warning: {w}" for w in ident.warnings if not w.startswith(READER_PREFIX)]
    return out


def run_identify(
    log: FlightLog,
    log_path: Path,
    out_dir: Path,
    *,
    delta_max: float | None = None,
    delta_max_source: str = "argument",
    lag_s: float | None = None,
) -> tuple[Identification, Path, Path]:
    """Identify and write coefficients.json and report.html into ``out_dir``.

    Raises IdentificationError (after writing a report.html that says why) when the
    log is not identifiable.
    """
    from sttlog.atomic import write_text
    from sttlog.identify import identify
    from sttlog.report.identification import write_failure_report, write_report

    if out_dir.resolve() == log_path.resolve():
        raise InputError(f"--out {out_dir} is the log itself; choose another folder")
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise InputError(f"cannot make the --out folder {out_dir}: {err.strerror or err}",
                         setting="out_dir") from None
    try:
        ident = identify(log, delta_max=delta_max, delta_max_source=delta_max_source,
                         lag_s=lag_s)
    except IdentificationError as err:
        report = write_failure_report(log, str(err), out_dir)
        raise IdentificationError(f"{err} (report: {report})", setting=err.settings) from err
    text = json.dumps(ident.to_json(), indent=2, allow_nan=False) + "\n"
    coef = write_text(out_dir / COEFFICIENTS_NAME, text)
    report = write_report(ident, log, out_dir)
    return ident, coef, report


@app.command("identify")
@reports_errors
def identify_command(
    log: opt.LogArg,
    out: Annotated[
        Path | None, typer.Option("--out", help="Output folder; default <log stem>_sttlog/.")
    ] = None,
    delta_max: Annotated[
        float | None,
        typer.Option("--delta-max", help="delta_r_max, rad; default vehicle.delta_max of "
                     "--config, else the observed 99.5th percentile of |delta_r|."),
    ] = None,
    lag: Annotated[
        float | None,
        typer.Option("--lag", help="Actuator lag time constant to apply, s (default: estimate)."),
    ] = None,
    config: Annotated[
        Path | None,
        typer.Option("--config", help="TOML file: the reader's options plus an optional "
                     "vehicle table with delta_max (rad)."),
    ] = None,
    start: opt.Start = None,
    end: opt.End = None,
    pose_topic: Annotated[str | None, _topic("pose")] = None,
    velocity_topic: Annotated[str | None, _topic("velocity")] = None,
    wind_topic: Annotated[str | None, _topic("wind")] = None,
    rudder_topic: Annotated[str | None, _topic("rudder")] = None,
    airspeed_topic: Annotated[str | None, _topic("airspeed")] = None,
    waypoints_topic: Annotated[str | None, _topic("waypoints")] = None,
    msg_path: opt.MsgPath = None,
) -> None:
    """Identify a_psi and a_beta (paper, equations 17-18) with 95% intervals.

    Writes coefficients.json and a self-contained report.html.
    """
    if not log.exists():
        raise InputError(f"log {log} not found")
    out_dir = opt.out_folder(out if out is not None else default_out_dir(log), log)
    opt.given_coefficients(delta_max=delta_max)
    if lag is not None:
        from sttlog.inputs import LAG_S, number

        number("lag", lag, LAG_S)
    reader_doc, config_dmax = split_config(config)
    reader_doc = opt.with_msg_paths(reader_doc, msg_path)
    reader_doc = opt.with_window(reader_doc, start, end)
    topics = {
        "pose": pose_topic, "velocity": velocity_topic, "wind": wind_topic,
        "rudder": rudder_topic, "airspeed": airspeed_topic, "waypoints": waypoints_topic,
    }
    flight = load_log(log, reader_doc, topics)
    dmax = delta_max if delta_max is not None else config_dmax
    # a value from --config is named "config" in the result, not "argument"
    source = "config" if delta_max is None and config_dmax is not None else "argument"
    ident, coef, report = run_identify(flight, log, out_dir, delta_max=dmax,
                                       delta_max_source=source, lag_s=lag)
    if flight.read.window is not None:
        typer.echo(f"window: {flight.read.window.describe()}")
    for line in summary_lines(ident):
        typer.echo(line)
    typer.echo(f"wrote {coef}")
    typer.echo(f"wrote {report}")


__all__ = ["default_out_dir", "identify_command", "run_identify", "split_config"]
