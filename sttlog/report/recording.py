"""The Rerun recording of an analysis: flown, fast and optimal paths on one timeline.

Entities (timeline ``flight_time``, seconds of the FlightLog):

* ``world/flown`` the flown track; ``world/flown/vehicle`` position and
  ``world/flown/heading`` heading arrow moving on the timeline;
* ``world/waypoints`` the mission; ``world/wind`` the mean wind of each leg as an arrow at
  its midpoint, and ``world/flown/wind`` the measured wind at the vehicle;
* ``world/legs/<i>/fast`` and ``world/legs/<i>/optimal`` (i as in legs.json) the re-planned
  paths, with ``.../vehicle`` their planned position over the leg's time span;
  ``world/legs/<i>/dubins`` the a_beta = 0 plan when computed; ``world/legs/<i>/band``
  a band of Monte Carlo paths (drawn coefficients and wind, :mod:`sttlog.analysis.uncertainty`)
  around the optimal one, its label giving the 95 % interval of the optimal time;
* ``world/mission`` the mission optimum (mission.json: the headings at the waypoints
  free), with ``world/mission/vehicle`` its position from the first leg's start on;
* ``signals/delta_r``, ``signals/psi_dot/{measured,derived,mixed}`` (the yaw rate the
  identification used: ``measured`` where the log's r is a gyro, ``derived`` where it is the
  derivative of psi, ``mixed`` where gaps of r are filled so), ``signals/psi_dot/predicted``,
  ``signals/beta/{measured,predicted}``, and ``signals/speed/{airspeed,ground,wind}``
  (m/s: wind speed beside airspeed and ground speed) time series (sent as columns);
* ``signals/wind/{north,east}/{logged,flight,flight_lo95,flight_hi95,leg}`` the wind
  history, m/s: the logged wind, the flight's own estimate per window (steps) with its 95%
  band, and the wind each leg was re-planned in;
* ``description`` a text explaining the frame and the colours.

Map coordinates: the 2D view's x axis points right and its y axis down, so a point of the
paper's frame (x north, y east) is drawn at (east, -north): north is up, east is right.
This display mapping is the only frame change here
(:func:`~sttlog.report.recording_paths.to_view`). The planned paths (``world/legs``,
``world/mission``) are drawn by :mod:`sttlog.report.recording_paths`, and every entity's
chunks built by :mod:`sttlog.report.rerun_chunks`.
"""

from __future__ import annotations

import contextlib
import os
import socket
from collections.abc import Callable, Sequence
from pathlib import Path
from urllib.parse import urlsplit

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from sttlog.analysis.legs import Leg
from sttlog.analysis.replan import LegResult
from sttlog.analysis.uncertainty import Uncertainty
from sttlog.distributions import Z95
from sttlog.errors import InputError
from sttlog.flightlog import FlightLog
from sttlog.identify.core import log_regressors
from sttlog.identify.regressors import (
    PSI_DOT_DERIVED,
    PSI_DOT_MEASURED,
    PSI_DOT_MIXED,
    Regressors,
)
from sttlog.planning.mission import MissionPlan
from sttlog.report.recording_paths import (
    COLORS,
    DRAW_ORDER,
    TIMELINE,
    log_legs,
    log_mission,
    to_view,
)
from sttlog.report.rerun_chunks import MAX_ROWS, Chunks, Component, components, line_strips, one_row

_WIND_ARROW_S = 10.0  # a wind arrow is the drift over this many seconds, m


def _heading_view(psi: np.ndarray, length: float) -> np.ndarray:
    # a vector of ``length`` along psi (cos psi north, sin psi east) in view coordinates
    return to_view(length * np.cos(psi), length * np.sin(psi), np.float32)


DESCRIPTION = """# sttlog analysis

**Map (north up).** The map is the horizontal plane of the paper's frame: **north up, east
right**, metres from the log's origin. Headings are clockwise from north.

| colour | what |
| --- | --- |
| light grey | the **flown** track; white: the vehicle and its heading now |
| yellow | mission **waypoints** |
| orange | the **fast** planner's path of each leg (bang-bang surface) |
| green | the **optimal** path (rigorous; the fast one where it failed) |
| purple | the **Dubins** path (a_beta = 0, as if banking to turn) |
| faint green | a **band** of Monte Carlo paths: the optimal path with drawn coefficients and wind |
| pink | the **mission optimum**: through the same passages, headings free (mission.json) |
| blue | **wind**: leg mean at its midpoint; measured at the vehicle (10 s drift) |

Each leg's planned paths start at the flown state at the waypoint passage; their dots
move over the leg's time so that flown and planned positions can be compared at the same
instant. Time lost = flown time - optimal time (legs.json); hover a path for its 95 %
interval. The mission optimum's dot starts at the first leg's start and runs through
the whole mission.

**Plots.** `delta_r`: side-force surface deflection (rad). `psi_dot`: the yaw rate the fit
used (measured by a gyro, or derived from the heading where the log has no yaw rate) vs
a_psi * delta_r (rad/s, eq. 17). `beta`: sideslip from the air-relative velocity vs
a_beta * delta_r (rad, eq. 18). `speeds`: wind speed beside airspeed and ground speed (m/s).
`wind`: north and east wind (m/s): grey the logged wind (autopilot), green the flight's own
estimate per window with its 95% band, blue the wind each leg was re-planned in.
"""


def blueprint() -> rrb.Blueprint:
    """Map on the left; the four signal plots and the description on the right."""
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial2DView(origin="world", name="Map (north up, east right)"),
            rrb.Vertical(
                rrb.TimeSeriesView(origin="signals/delta_r", name="delta_r (rad)"),
                rrb.TimeSeriesView(origin="signals/psi_dot", name="psi_dot (rad/s)"),
                rrb.TimeSeriesView(origin="signals/beta", name="beta (rad)"),
                rrb.TimeSeriesView(origin="signals/wind", name="wind north / east (m/s)"),
                rrb.TimeSeriesView(origin="signals/speed",
                                   name="wind, airspeed, ground speed (m/s)"),
                rrb.TextDocumentView(origin="description", name="What you see"),
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


def _log_static(out: Chunks, waypoints: np.ndarray, legs: Sequence[Leg]) -> None:
    wp = np.asarray(waypoints, dtype=float).reshape(-1, 2)
    if len(wp):
        out.static("world/waypoints", components(rr.Points2D(
            to_view(wp[:, 0], wp[:, 1]), radii=-5.0, colors=COLORS["waypoints"],
            draw_order=DRAW_ORDER["points"],
            labels=[f"WP{i}" for i in range(len(wp))], show_labels=True)))
    if legs:
        mid = np.array([[(lg.start[0] + lg.end[0]) / 2, (lg.start[1] + lg.end[1]) / 2]
                        for lg in legs])
        w = np.array([lg.wind for lg in legs]) * _WIND_ARROW_S
        out.static("world/wind", components(rr.Arrows2D(
            origins=to_view(mid[:, 0], mid[:, 1]), vectors=to_view(w[:, 0], w[:, 1]),
            colors=COLORS["wind"], radii=-1.5)))


_STRIPS = rr.LineStrips2D.descriptor_strips()
_POSITIONS = rr.Points2D.descriptor_positions()
_ORIGINS = rr.Arrows2D.descriptor_origins()
_VECTORS = rr.Arrows2D.descriptor_vectors()
_SCALARS = rr.Scalars.descriptor_scalars()


def _view_points(x: np.ndarray, y: np.ndarray, ok: np.ndarray) -> np.ndarray:
    """The rows ``ok`` of (x, y) in view coordinates, float32, converted a piece at a time
    (no full-length float64 copies of a long log)."""
    out = np.empty((int(np.count_nonzero(ok)), 2), dtype=np.float32)
    j = 0
    for a in range(0, len(ok), MAX_ROWS):
        sl = slice(a, a + MAX_ROWS)
        m = ok[sl]
        k = int(np.count_nonzero(m))
        out[j:j + k] = to_view(x[sl][m], y[sl][m], np.float32)
        j += k
    return out


def _log_flown(out: Chunks, log: FlightLog) -> None:
    tab = log.table
    t = tab["t"].to_numpy(float)
    x, y, psi = (tab[c].to_numpy(float) for c in ("x", "y", "psi"))
    ok = np.isfinite(x) & np.isfinite(y) & np.isfinite(t)
    xy = _view_points(x, y, ok)
    out.static("world/flown", [one_row(_STRIPS, line_strips([xy])), *components(
        rr.LineStrips2D.from_fields(colors=COLORS["flown"], radii=-1.0,
                                    draw_order=DRAW_ORDER["flown"]))])
    out.static("world/flown/vehicle", components(rr.Points2D.from_fields(
        colors=COLORS["vehicle"], radii=-5.0, draw_order=DRAW_ORDER["points"])))
    out.columns("world/flown/vehicle", TIMELINE, t[ok], [(_POSITIONS, xy)])
    del xy
    okh = ok & np.isfinite(psi)

    def heading(sl: slice) -> tuple[np.ndarray, list[Component]]:
        m = okh[sl]
        return t[sl][m], [(_ORIGINS, to_view(x[sl][m], y[sl][m], np.float32)),
                          (_VECTORS, _heading_view(psi[sl][m], 30.0))]

    out.static("world/flown/heading", components(rr.Arrows2D.from_fields(
        colors=COLORS["vehicle"], radii=-1.5)))
    out.series("world/flown/heading", TIMELINE, len(t), heading)
    wx, wy = tab["wx"].to_numpy(float), tab["wy"].to_numpy(float)
    okw = ok & np.isfinite(wx) & np.isfinite(wy)

    def wind(sl: slice) -> tuple[np.ndarray, list[Component]]:
        m = okw[sl]
        return t[sl][m], [(_ORIGINS, to_view(x[sl][m], y[sl][m], np.float32)),
                          (_VECTORS, to_view(wx[sl][m] * _WIND_ARROW_S,
                                             wy[sl][m] * _WIND_ARROW_S, np.float32))]

    if okw.any():
        out.static("world/flown/wind", components(rr.Arrows2D.from_fields(
            colors=COLORS["wind"], radii=-1.5)))
        out.series("world/flown/wind", TIMELINE, len(t), wind)


def _series(out: Chunks, path: str, t: np.ndarray,
            v: np.ndarray | Callable[[slice], np.ndarray], name: str, color,
            finite: np.ndarray | None = None) -> None:
    """The finite rows of ``v`` at ``t`` (s) as a time series. ``v``: an array like ``t``, or
    a function of a row slice giving those rows (computed a piece at a time) whose finite
    rows are those of ``finite``."""
    if callable(v):
        values = v
        probe = v(slice(None)) if finite is None else finite
    else:
        arr = np.asarray(v)
        values, probe = (lambda sl: arr[sl]), arr
    ok = np.isfinite(probe) & np.isfinite(t)
    if not ok.any():
        return
    out.static(path, components(rr.SeriesLines(colors=color, names=name)))

    def piece(sl: slice) -> tuple[np.ndarray, list[Component]]:
        m = ok[sl]
        return t[sl][m], [(_SCALARS, np.asarray(values(sl), dtype=float)[m])]

    out.series(path, TIMELINE, len(t), piece)


#: psi_dot_source of the regressors -> (entity under signals/psi_dot, series name)
PSI_DOT_SERIES = {
    PSI_DOT_MEASURED: ("measured", "measured r"),
    PSI_DOT_DERIVED: ("derived", "derived: d psi/dt (no measured yaw rate)"),
    PSI_DOT_MIXED: ("mixed", "measured r, d psi/dt in its gaps"),
}


def psi_dot_series(reg: Regressors) -> tuple[str, str]:
    """Entity (under ``signals/psi_dot``) and series name of the yaw rate ``reg`` holds."""
    return PSI_DOT_SERIES[reg.psi_dot_source]


def signal_regressors(log: FlightLog, ident) -> Regressors:
    """The regressors the identification used (``ident.data``); without one, those
    :func:`~sttlog.identify.core.log_regressors` forms by the same rule."""
    if ident is not None and ident.data is not None:
        return ident.data.regressors
    return log_regressors(log)


def _log_deflection(out: Chunks, log: FlightLog) -> None:
    tab = log.table
    _series(out, "signals/delta_r", tab["t"].to_numpy(float), tab["delta_r"].to_numpy(float),
            "delta_r", COLORS["fast"])


def _log_signals(out: Chunks, log: FlightLog, ident) -> None:
    """The yaw rate and sideslip the identification used, and their predictions."""
    reg = signal_regressors(log, ident)
    delta_eff = reg.delta_r
    if ident is not None and ident.data is not None:
        delta_eff = ident.data.delta_eff
    entity, name = psi_dot_series(reg)
    _series(out, f"signals/psi_dot/{entity}", reg.t, reg.psi_dot, name, COLORS["flown"])
    beta = reg.beta
    beta_name = "measured"
    if ident is not None and ident.data is not None and ident.data.beta is not None:
        beta = ident.data.beta
        if reg.beta is None:
            beta_name = "with the flight's own wind"
    if beta is not None:
        _series(out, "signals/beta/measured", reg.t, beta, beta_name, COLORS["flown"])
    if ident is None:
        return
    trim = ident.trim or {}
    a_psi, c_psi = ident.a_psi.value, trim.get("psi_dot") or 0.0
    _series(out, "signals/psi_dot/predicted", reg.t,
            lambda sl: a_psi * delta_eff[sl] + c_psi, "a_psi * delta_r", COLORS["optimal"],
            finite=a_psi * delta_eff + c_psi)
    if ident.a_beta is not None and beta is not None:
        a_beta, c_beta = ident.a_beta.value, trim.get("beta") or 0.0
        _series(out, "signals/beta/predicted", reg.t,
                lambda sl: a_beta * delta_eff[sl] + c_beta, "a_beta * delta_r",
                COLORS["optimal"], finite=a_beta * delta_eff + c_beta)


def _steps(spans: Sequence[tuple[float, float, float]]) -> tuple[np.ndarray, np.ndarray]:
    """(t_start, t_end, value) spans -> a step series (two points per span)."""
    t = np.array([v for a, b, _ in spans for v in (a, b)], dtype=float)
    y = np.array([v for _, _, val in spans for v in (val, val)], dtype=float)
    return t, y


def _log_logged_wind(out: Chunks, log: FlightLog) -> None:
    """The log's own wind, m/s."""
    tab = log.table
    t = tab["t"].to_numpy(float)
    for col, name in (("wx", "north"), ("wy", "east")):
        _series(out, f"signals/wind/{name}/logged", t, tab[col].to_numpy(float),
                f"{name}: logged", COLORS["flown"])


def _log_flight_wind(out: Chunks, ident) -> None:
    """The flight's own wind per window, with its 95% band (m/s)."""
    fw = getattr(ident, "flight_wind", None) if ident is not None else None
    if fw is None or not fw.windows:
        return
    for comp, name in ((0, "north"), (1, "east")):
        ws = [w for w in fw.windows if np.isfinite(w.value[comp])]
        for key, off, label in (("flight", 0.0, "flight's own"),
                                ("flight_lo95", -1.0, "flight's own, 95% low"),
                                ("flight_hi95", 1.0, "flight's own, 95% high")):
            ts, ys = _steps([(w.t_start, w.t_end, w.value[comp] + off * Z95 * w.std[comp])
                             for w in ws])
            _series(out, f"signals/wind/{name}/{key}", ts, ys, f"{name}: {label}",
                    COLORS["optimal"])


def _log_leg_wind(out: Chunks, results: Sequence[LegResult]) -> None:
    """The wind each leg was re-planned in (m/s), a step per leg."""
    if not results:
        return
    for comp, name in ((0, "north"), (1, "east")):
        ts, ys = _steps([(r.leg.t_start, r.leg.t_end, r.leg.wind[comp]) for r in results])
        _series(out, f"signals/wind/{name}/leg", ts, ys, f"{name}: leg (re-planned in)",
                COLORS["wind"])


def _log_speeds(out: Chunks, log: FlightLog) -> None:
    """Wind speed beside airspeed and ground speed, m/s."""
    tab = log.table
    t = tab["t"].to_numpy(float)
    vx, vy, wx, wy = (tab[c].to_numpy(float) for c in ("vx", "vy", "wx", "wy"))
    _series(out, "signals/speed/airspeed", t, tab["airspeed"].to_numpy(float), "airspeed",
            COLORS["vehicle"])
    # |v| and |w| a piece at a time; finite where both components are
    _series(out, "signals/speed/ground", t, lambda sl: np.hypot(vx[sl], vy[sl]),
            "ground speed", COLORS["flown"], finite=vx + vy)
    _series(out, "signals/speed/wind", t, lambda sl: np.hypot(wx[sl], wy[sl]),
            "wind speed", COLORS["wind"], finite=wx + wy)


class RecordingFile:
    """A recording.rrd being written, in parts: what the log alone gives
    (:meth:`log_flight`: the flown track, the deflection, the logged wind, the speeds),
    what the identification adds (:meth:`log_identification`) and what the re-planning
    adds (:meth:`log_plans`; the two: :meth:`log_analysis`), then :meth:`close`. The parts
    may come at different times (:mod:`sttlog.report.recorder` sends the first while the analysis
    runs); the file is the same.

    It is written to a temporary file beside ``path`` (the folder made if missing) and
    renamed to ``path`` by :meth:`close`; :meth:`abort` removes it (and the folder, if this
    made it and it is still empty). With ``spawn`` a viewer is started as well, with
    ``connect`` (a Rerun gRPC URL such as rerun+http://127.0.0.1:9876/proxy) the data
    also streams to a running viewer; a viewer that cannot be reached is reported by
    :meth:`close`, after the file is written.
    """

    def __init__(self, path: str | os.PathLike[str], *, recording_id: str | None = None,
                 spawn: bool = False, connect: str | None = None) -> None:
        self.path = Path(path)
        self._connect = connect
        self._unreachable = _unreachable(connect) if connect else None
        self._made_folder = not self.path.parent.exists()
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._tmp = self.path.with_name(f".{self.path.name}.tmp")
        rec = rr.RecordingStream("sttlog", recording_id=recording_id)
        sinks: list = [rr.FileSink(str(self._tmp))]
        if spawn:
            rec.spawn(connect=False)  # start a viewer; the GrpcSink below streams to it
            sinks.append(rr.GrpcSink())
        if connect and not self._unreachable:
            sinks.append(rr.GrpcSink(connect))
        try:
            rec.set_sinks(*sinks, default_blueprint=blueprint())
            self._rec: rr.RecordingStream | None = rec
            self._out = Chunks(rec)
            self._out.static("description", components(rr.TextDocument(
                DESCRIPTION, media_type=rr.MediaType.MARKDOWN)))
        except BaseException:
            self._rec = rec
            self.abort()
            raise

    def _guarded(self, fill: Callable[[Chunks], None]) -> None:
        if self._rec is None:
            raise RuntimeError(f"the recording {self.path} is closed")
        try:
            fill(self._out)
        except BaseException:
            self.abort()
            raise

    def log_flight(self, log: FlightLog) -> None:
        """The log's own series: the flown track and vehicle, the deflection, the logged
        wind, the speeds (the full-rate series first: Rerun encodes them for the file in
        its own thread while the rest is made)."""
        def fill(out: Chunks) -> None:
            _log_flown(out, log)
            _log_deflection(out, log)
            _log_logged_wind(out, log)
            _log_speeds(out, log)
            out.send()

        self._guarded(fill)

    def log_identification(self, log: FlightLog, ident=None) -> None:
        """What the identification adds: the yaw rate and sideslip its fits used with
        their predictions, and the flight's own wind (``ident`` None: the log's
        regressors alone)."""
        def fill(out: Chunks) -> None:
            _log_signals(out, log, ident)
            _log_flight_wind(out, ident)
            out.send()

        self._guarded(fill)

    def log_plans(self, log: FlightLog, results: Sequence[LegResult], *,
                  waypoints: np.ndarray | None = None,
                  uncertainty: Uncertainty | None = None,
                  mission: MissionPlan | None = None, plan_rate_hz: float = 10.0) -> None:
        """What the re-planning adds: the mission and the legs' winds, the legs' plans and
        bands, the mission optimum (module docstring)."""
        def fill(out: Chunks) -> None:
            _log_static(out, log.waypoints if waypoints is None else waypoints,
                        [r.leg for r in results])
            _log_leg_wind(out, results)
            log_legs(out, results, plan_rate_hz, uncertainty)
            log_mission(out, mission, results[0].leg.t_start if results else 0.0,
                        plan_rate_hz)
            out.send()

        self._guarded(fill)

    def log_analysis(self, log: FlightLog, results: Sequence[LegResult], ident=None, *,
                     waypoints: np.ndarray | None = None,
                     uncertainty: Uncertainty | None = None,
                     mission: MissionPlan | None = None,
                     plan_rate_hz: float = 10.0) -> None:
        """What the analysis adds: :meth:`log_identification`, then :meth:`log_plans`."""
        self.log_identification(log, ident)
        self.log_plans(log, results, waypoints=waypoints, uncertainty=uncertainty,
                       mission=mission, plan_rate_hz=plan_rate_hz)

    def close(self) -> Path:
        """Flush, rename the file to ``path`` and return it; then raise the unreachable
        viewer's error, if ``connect`` named one."""
        if self._rec is None:
            raise RuntimeError(f"the recording {self.path} is closed")
        try:
            self._rec.flush()
            self._rec.disconnect()
            os.replace(self._tmp, self.path)
        except BaseException:
            self.abort()
            raise
        self._rec = None
        if self._unreachable:
            # Rerun's gRPC client waits for a viewer that is not there (a flush never
            # returns): the file is written without the stream, then the user is told
            raise InputError(
                f"the Rerun viewer at {self._connect} cannot be reached ({self._unreachable}); "
                f"{self.path} was written: open it with `rerun {self.path}`, or start the "
                "viewer (`rerun`) before streaming to it", setting="connect")
        return self.path

    def abort(self, *, folder: bool = True) -> None:
        """Stop writing and remove the temporary file, and (``folder``) the folder this
        made, if it is empty."""
        rec, self._rec = self._rec, None
        if rec is not None:
            with contextlib.suppress(Exception):
                rec.disconnect()
        self._tmp.unlink(missing_ok=True)
        if folder and self._made_folder:
            with contextlib.suppress(OSError):
                self.path.parent.rmdir()  # only if empty


def save_recording(
    path: str | os.PathLike[str],
    log: FlightLog,
    results: Sequence[LegResult],
    ident=None,
    *,
    recording_id: str | None = None,
    spawn: bool = False,
    connect: str | None = None,
    waypoints: np.ndarray | None = None,
    uncertainty: Uncertainty | None = None,
    mission: MissionPlan | None = None,
) -> Path:
    """Write the analysis to an .rrd file atomically (temporary file, then rename): both
    parts of a :class:`RecordingFile` at once.

    ``uncertainty`` (the analysis' Monte Carlo) adds each leg's band of drawn paths.
    With ``spawn`` a viewer is started as well, with ``connect`` (a Rerun gRPC URL such as
    rerun+http://127.0.0.1:9876/proxy) the data also streams to a running viewer.
    ``mission``: the mission optimum to show (world/mission), timed from the first leg's
    start.

    Raises
    ------
    InputError
        ``connect`` names a viewer that cannot be reached (the file is written first).
    """
    rec = RecordingFile(path, recording_id=recording_id, spawn=spawn, connect=connect)
    rec.log_flight(log)
    rec.log_analysis(log, results, ident, waypoints=waypoints, uncertainty=uncertainty,
                     mission=mission)
    return rec.close()


def _unreachable(url: str, timeout_s: float = 3.0) -> str | None:
    """Why a Rerun gRPC URL (``rerun+http://HOST:PORT/proxy``) cannot be streamed to, or
    None when its host accepts a TCP connection within ``timeout_s``."""
    u = urlsplit(url.removeprefix("rerun+"))
    if u.scheme not in ("http", "https") or not u.hostname:
        return "not a URL of the form rerun+http://HOST:PORT/proxy"
    port = u.port or (443 if u.scheme == "https" else 80)
    try:
        with socket.create_connection((u.hostname, port), timeout=timeout_s):
            return None
    except OSError as err:
        return f"{u.hostname}:{port}: {err.strerror or err}"
