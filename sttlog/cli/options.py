"""Typer options and log loading shared by the commands that read a flight log.

The definitions are those of ``sttlog analyze`` (:mod:`sttlog.cli.analyze`), as reusable
``Annotated`` aliases, so that ``sttlog fleet`` and ``sttlog analyze`` spell, default and
document every option the same way. :func:`analyze_options` and :func:`role_topics` turn
the parsed values into the library's inputs.

Only typer is imported at the top: the library is imported inside the functions that use
it, so that ``sttlog --help`` does not load numpy, pandas or numba.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from sttlog.analysis import DEFAULT_ACCEPTANCE_RADIUS
from sttlog.errors import InputError

if TYPE_CHECKING:
    from sttlog.analysis.pipeline import AnalyzeOptions
    from sttlog.flightlog import FlightLog

__all__ = [
    "DEFAULT_ACCEPTANCE_RADIUS",
    "ABeta",
    "APsi",
    "AcceptanceRadius",
    "Airspeed",
    "AirspeedTopic",
    "Config",
    "DeltaMax",
    "Dubins",
    "End",
    "LogArg",
    "MsgPath",
    "PoseTopic",
    "Recording",
    "Rigorous",
    "RudderTopic",
    "Start",
    "VelocityTopic",
    "Waypoints",
    "WaypointsTopic",
    "WindTopic",
    "analyze_options",
    "config_airframe",
    "default_out_dir",
    "given_coefficients",
    "load_log",
    "out_folder",
    "required_roles",
    "role_topics",
    "split_config",
    "topic_option",
    "with_msg_paths",
    "with_window",
]

def topic_option(role: str) -> Any:
    """The --<role>-topic option."""
    return typer.Option(
        f"--{role}-topic", help=f"Topic that plays the {role} role (overrides detection)."
    )


def default_out_dir(log_path: Path) -> Path:
    """``<stem>_sttlog`` beside a log file or a rosbag2 folder."""
    p = log_path.resolve()
    stem = p.name if p.is_dir() else p.stem
    return p.parent / f"{stem}_sttlog"


def out_folder(out: Path, log: Path | None = None) -> Path:
    """``out`` checked as the --out folder before anything is read: it is a folder or can
    be made one (not a file such as /dev/null, nothing inside a file), and not the log.

    Raises
    ------
    InputError
        One line naming --out and what is in the way.
    """
    if log is not None and out.resolve() == log.resolve():
        raise InputError(f"--out {out} is the log itself; choose another folder")
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out} is a file, not a folder; give a folder (it is made "
                         "if missing)")
    for parent in out.absolute().parents:
        if parent.exists():
            if not parent.is_dir():
                raise InputError(f"--out {out}: {parent} is a file, so no folder can be made "
                                 "inside it")
            break
    return out


def given_coefficients(a_psi: float | None = None, a_beta: float | None = None,
                       delta_max: float | None = None, airspeed: float | None = None,
                       acceptance_radius: float | None = None) -> None:
    """Check the given coefficients (--a-psi ...) against the model's limits before any
    log is read (sttlog.inputs); None is not given."""
    from sttlog import inputs as lim

    for name, value, limit in (("a_psi", a_psi, lim.A_PSI), ("a_beta", a_beta, lim.A_BETA),
                               ("delta_max", delta_max, lim.DELTA_MAX),
                               ("airspeed", airspeed, lim.AIRSPEED),
                               ("acceptance_radius", acceptance_radius,
                                lim.ACCEPTANCE_RADIUS)):
        if value is not None:
            lim.number(name, value, limit)


def split_config(path: Path | None) -> tuple[dict[str, Any], float | None]:
    """Parse a --config TOML: (the reader's part, [vehicle] delta_max or None).

    The reader's sections are documented in :mod:`sttlog.io.config`; identification adds
    one optional section::

        [vehicle]
        delta_max = 0.35     # rad, the side-force surface limit delta_r_max (eq. 26)
        airframe = "AF-07"   # sttlog fleet: the airframe these logs were flown by

    (``airframe`` is read by :func:`config_airframe`.)
    """
    if path is None:
        return {}, None
    from sttlog.inputs import DELTA_MAX, number
    from sttlog.io.config import config_from_dict, read_toml, relative_to

    doc = relative_to(read_toml(path), path.parent)
    vehicle = _vehicle_table(doc.pop("vehicle", {}) or {}, path)
    dmax = vehicle.get("delta_max")
    if dmax is not None:
        try:
            dmax = number("vehicle.delta_max", dmax, DELTA_MAX)
        except InputError as err:
            raise InputError(f"{path}: {err}", setting=err.settings) from None
    config_from_dict(doc, str(path))  # every key checked before any log is read
    return doc, dmax


_VEHICLE_KEYS = ("airframe", "delta_max")


def _vehicle_table(vehicle: Any, path: Path) -> dict[str, Any]:
    if not isinstance(vehicle, dict):
        raise InputError(f"{path}: [vehicle] must be a table")
    unknown = sorted(set(vehicle) - set(_VEHICLE_KEYS))
    if unknown:
        raise InputError(f"{path}: unknown key(s) {unknown} in [vehicle]; known: "
                         f"{list(_VEHICLE_KEYS)}")
    return vehicle


def config_airframe(path: Path | None) -> str | None:
    """``[vehicle] airframe`` of a --config TOML (None: not given): the airframe every log
    of a ``sttlog fleet`` run belongs to."""
    if path is None:
        return None
    from sttlog.io.config import read_toml

    vehicle = _vehicle_table(read_toml(path).get("vehicle", {}) or {}, path)
    name = vehicle.get("airframe")
    if name is not None and not (isinstance(name, str) and name.strip()):
        raise InputError(f"{path}: [vehicle] airframe must be a non-empty name, got {name!r}")
    return name.strip() if name is not None else None


def with_msg_paths(reader_doc: dict[str, Any], msg_paths: list[Path] | None) -> dict[str, Any]:
    """The reader's config with the ``--msg-path`` folders added to ``[types] paths``."""
    if not msg_paths:
        return reader_doc
    types = dict(reader_doc.get("types") or {})
    have = types.get("paths") or []
    have = [have] if isinstance(have, str) else list(have)
    types["paths"] = have + [str(p) for p in msg_paths]
    return {**reader_doc, "types": types}


def with_window(reader_doc: dict[str, Any], start: str | None, end: str | None
                ) -> dict[str, Any]:
    """The reader's config with ``[window]`` set from --start/--end (they replace a window of
    --config); checked here, so that a bad value fails before any log is read.

    Raises
    ------
    InputError
        A bound is neither seconds nor an ISO 8601 UTC time, or start >= end.
    """
    if start is None and end is None:
        return reader_doc
    from sttlog.io.config import TimeWindow

    try:
        TimeWindow.parse(start, end)
    except InputError as err:
        raise InputError(f"--start/--end: {err}") from None
    return {**reader_doc, "window": {k: v for k, v in (("start", start), ("end", end))
                                     if v is not None}}


def required_roles(options: AnalyzeOptions) -> tuple[str, ...] | None:
    """The roles a log must have for these options: the pose alone when a_psi, a_beta and
    delta_max are given (nothing to identify, no deflection needed); None: the reader's
    default (pose and rudder)."""
    return ("pose",) if options.coefficients.complete else None


def load_log(path: Path, reader_doc: dict[str, Any], topics: dict[str, str | None],
             required: tuple[str, ...] | None = None, bar: Any = None) -> FlightLog:
    """Read the log with sttlog.io's reader, role topics overridden by ``topics``;
    ``required``: the roles it must have (None: the reader's default). A read longer than a
    second shows a progress bar on a terminal (on ``bar``, a command's rich Progress, if
    given)."""
    from dataclasses import replace

    from sttlog.cli.progressbar import read_progress
    from sttlog.io import read_flightlog
    from sttlog.io.config import config_from_dict

    cfg = config_from_dict(reader_doc, "config").with_topics(**topics)
    if required is not None:
        cfg = replace(cfg, required=required)
    with read_progress(bar):
        return read_flightlog(path, config=cfg)


LogArg = Annotated[Path, typer.Argument(
    help="Flight log: MCAP, ROS 1 .bag, rosbag2 folder (mcap or db3), PX4 .ulg or "
         "ArduPilot .bin.")]
APsi = Annotated[float | None, typer.Option(
    "--a-psi", help="a_psi, 1/s (default: identified).")]
ABeta = Annotated[float | None, typer.Option(
    "--a-beta", help="a_beta (default: identified).")]
DeltaMax = Annotated[float | None, typer.Option(
    "--delta-max", help="delta_r_max, rad (default: vehicle.delta_max of --config, "
    "else the observed 99.5th percentile of |delta_r|).")]
Airspeed = Annotated[float | None, typer.Option(
    "--airspeed", help="V, m/s (default: median airspeed of the log).")]
AcceptanceRadius = Annotated[float, typer.Option(
    "--acceptance-radius", help="A waypoint is passed at the closest approach within "
    "this distance, m.")]
Waypoints = Annotated[Path | None, typer.Option(
    "--waypoints", help="Waypoints file (CSV with header north,east or east,north; or "
    "TOML with frame and points) when the log has no waypoints topic.")]
Rigorous = Annotated[bool, typer.Option(
    "--rigorous/--no-rigorous", help="Also solve the rigorous optimum per leg.")]
Dubins = Annotated[bool, typer.Option(
    "--dubins/--no-dubins", help="Also plan with a_beta = 0 (Fig. 11).")]
Recording = Annotated[bool, typer.Option(
    "--recording/--no-recording", help="Write recording.rrd.")]
Config = Annotated[Path | None, typer.Option(
    "--config", help="TOML: the reader's options and an optional vehicle table with "
    "delta_max (rad) and airframe (fleet).")]
MsgPath = Annotated[list[Path] | None, typer.Option(
    "--msg-path", help="Folder of .msg/.idl definitions for a bag that stores none (adds to "
    "[types] paths of --config; repeatable).")]
Start = Annotated[str | None, typer.Option(
    "--start", help="Read the log from here: seconds from its start (as `sttlog info` shows "
    "it), or an ISO 8601 UTC time such as 2024-03-18T14:49:20Z (a ULog/DataFlash log needs "
    "GPS time for that).")]
End = Annotated[str | None, typer.Option(
    "--end", help="Read the log up to here: seconds from its start, or an ISO 8601 UTC "
    "time.")]
PoseTopic = Annotated[str | None, topic_option("pose")]
VelocityTopic = Annotated[str | None, topic_option("velocity")]
WindTopic = Annotated[str | None, topic_option("wind")]
RudderTopic = Annotated[str | None, topic_option("rudder")]
AirspeedTopic = Annotated[str | None, topic_option("airspeed")]
WaypointsTopic = Annotated[str | None, topic_option("waypoints")]


def role_topics(
    pose: str | None = None,
    velocity: str | None = None,
    wind: str | None = None,
    rudder: str | None = None,
    airspeed: str | None = None,
    waypoints: str | None = None,
) -> dict[str, str | None]:
    """The role -> topic overrides of :func:`sttlog.cli.identify.load_log`."""
    return {"pose": pose, "velocity": velocity, "wind": wind, "rudder": rudder,
            "airspeed": airspeed, "waypoints": waypoints}


def analyze_options(
    *,
    a_psi: float | None = None,
    a_beta: float | None = None,
    delta_max: float | None = None,
    airspeed: float | None = None,
    config_delta_max: float | None = None,
    acceptance_radius: float = DEFAULT_ACCEPTANCE_RADIUS,
    waypoints: Path | None = None,
    rigorous: bool = True,
    dubins: bool = True,
) -> AnalyzeOptions:
    """The :class:`~sttlog.analysis.pipeline.AnalyzeOptions` the analyze options ask for.

    Parameters
    ----------
    a_psi, a_beta, delta_max, airspeed : float or None
        Given coefficients (None: identify). ``delta_max`` falls back to
        ``config_delta_max`` (the [vehicle] delta_max of --config).
    acceptance_radius : float
        m.
    waypoints : Path or None
        Waypoints file (read here), for logs without a waypoints topic.
    rigorous, dubins : bool
        Also run the rigorous planner / the a_beta = 0 model.

    Raises
    ------
    InputError
        A given coefficient is out of its range (sttlog.inputs), or the waypoints file
        cannot be read.
    """
    from sttlog.analysis.pipeline import AnalyzeOptions, Coefficients
    from sttlog.analysis.waypoints import read_waypoints

    given_coefficients(a_psi, a_beta, delta_max, airspeed, acceptance_radius)
    wp = read_waypoints(waypoints) if waypoints is not None else None
    coefs = Coefficients(a_psi, a_beta, delta_max if delta_max is not None else config_delta_max,
                         airspeed)
    return AnalyzeOptions(acceptance_radius=acceptance_radius, waypoints=wp,
                          rigorous=rigorous, dubins=dubins, coefficients=coefs)
