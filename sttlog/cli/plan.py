"""`sttlog plan`, `sttlog plan-batch` and `sttlog plan-mission`: the planners from the
command line.

Frame of every number: x north, y east (m), psi clockwise from north (rad), wind (m/s)
north and east.
"""

from __future__ import annotations

import csv
import io
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from sttlog import jsonsafe
from sttlog.cli._app import app, end_without_teardown, reports_errors
from sttlog.errors import InputError
from sttlog.inputs import one_line

if TYPE_CHECKING:
    from sttlog.model import VehicleModel
    from sttlog.planning.plan import Plan

Floats = Sequence[float]

# The model and wind options of plan, plan-batch and plan-mission, spelled once.
Airspeed = Annotated[float, typer.Option(help="Airspeed V, m/s.")]
APsi = Annotated[float, typer.Option(help="a_psi, 1/s (eq. 17).")]
ABeta = Annotated[float, typer.Option(help="a_beta (eq. 18); 0 = bank-to-turn.")]
DeltaMax = Annotated[float, typer.Option(help="delta_r_max, rad (eq. 26).")]
Wind = Annotated[str, typer.Option(help="Wind WX,WY, m/s north and east.")]
AsJson = Annotated[bool, typer.Option("--json", help="Print one JSON object.")]

METHODS = ("fast", "rigorous", "both")


def parse_floats(text: str, n: int, name: str) -> tuple[float, ...]:
    """Parse "a,b,c" into n finite floats; InputError naming the option otherwise."""
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != n:
        raise InputError(f"--{name} needs {n} comma-separated numbers, got {text!r}")
    try:
        vals = tuple(float(p) for p in parts)
    except ValueError:
        raise InputError(f"--{name} needs {n} comma-separated numbers, got {text!r}") from None
    if not all(math.isfinite(v) for v in vals):
        raise InputError(f"--{name} must be finite, got {text!r}")
    return vals


def _method(method: str) -> str:
    if method not in METHODS:
        raise InputError(f"--method must be one of {', '.join(METHODS)}, got {method!r}")
    return method


def _rigorous(start: Floats, goal: Floats, wind: Floats, model: VehicleModel,
              init: Plan | None) -> dict[str, Any]:
    """The rigorous plan's JSON, or a not-converged object naming why."""
    try:
        from sttlog.planning.rigorous import plan_rigorous
    except ImportError as err:  # pragma: no cover - only while the solver is absent
        return {"converged": False, "reason": f"rigorous solver unavailable: {err}"}
    return plan_rigorous(start, goal, wind, model, init=init).to_json()


def case_json(start: Floats, goal: Floats, wind: Floats, model: VehicleModel) -> dict[str, Any]:
    """The "case" object of the JSON output."""
    return {
        "start": list(start), "goal": list(goal), "wind": list(wind),
        "airspeed": model.airspeed, "a_psi": model.a_psi, "a_beta": model.a_beta,
        "delta_max": model.delta_max,
    }


def plan_case(start: Floats, goal: Floats, wind: Floats, model: VehicleModel,
              method: str) -> dict[str, Any]:
    """Plan one case with the chosen method(s); the `sttlog plan --json` object."""
    from sttlog.planning.fast import plan_fast

    out: dict[str, Any] = {"case": case_json(start, goal, wind, model)}
    fast = plan_fast(start, goal, wind, model)  # always: it also seeds the rigorous solver
    out["fast"] = fast.to_json()
    if method in ("rigorous", "both"):
        out["rigorous"] = _rigorous(start, goal, wind, model, fast)
    return out


def _summary(obj: dict[str, Any]) -> str:
    c = obj["case"]
    lines = [
        f"start {tuple(c['start'])}  goal {tuple(c['goal'])}  wind {tuple(c['wind'])} m/s",
        f"V = {c['airspeed']} m/s, a_psi = {c['a_psi']} 1/s, a_beta = {c['a_beta']}, "
        f"delta_max = {c['delta_max']} rad",
    ]
    f = obj.get("fast")
    if f is not None:
        if f["converged"]:
            lines.append(f"fast: {f.get('variant') or f['path_type'] or 'zero-length'} "
                         f"in {f['time_s']:.4f} s")
            for s in f["segments"]:
                lines.append(f"  {s['kind']}  delta_r = {s['delta_r']:+.5f} rad  "
                             f"for {s['duration_s']:.4f} s")
        else:
            lines.append(f"fast: not converged ({f.get('reason', '')})")
    r = obj.get("rigorous")
    if r is not None:
        if r.get("converged"):
            lines.append(f"rigorous: {r['time_s']:.4f} s  (lambda_x = {r['lambda_x']:.6g}, "
                         f"lambda_y = {r['lambda_y']:.6g}, "
                         f"lambda_psi0 = {r['lambda_psi0']:.6g})")
            for a in r.get("arcs", []):
                lines.append(f"  {a['kind']:<12} for {a['duration_s']:.4f} s")
            if f is not None and f.get("converged") and f["time_s"]:
                ex = (f["time_s"] - r["time_s"]) / r["time_s"] * 100
                lines.append(f"fast path excess over the optimum: {ex:.3f} %")
        else:
            lines.append(f"rigorous: not converged ({r.get('reason', '')})")
    return "\n".join(lines)


ModelOpts = dict[str, float]


@app.command()
@reports_errors
def plan(
    start: Annotated[str, typer.Option(help="Start X,Y,PSI (m north, m east, rad).")],
    goal: Annotated[str, typer.Option(help="Goal X,Y,PSI (m north, m east, rad).")],
    airspeed: Airspeed,
    a_psi: APsi,
    a_beta: ABeta,
    delta_max: DeltaMax,
    wind: Wind = "0,0",
    method: Annotated[str, typer.Option(help="fast, rigorous or both.")] = "fast",
    as_json: AsJson = False,
) -> None:
    """Plan the minimum-time path between two waypoints in constant wind."""
    if _method(method) == "fast":
        from sttlog.jit import use_python

        use_python()  # one plan: ~10 ms as plain Python, less than loading numba (sttlog.jit)
    from sttlog.model import VehicleModel

    model = VehicleModel(airspeed, a_psi, a_beta, delta_max)
    obj = plan_case(parse_floats(start, 3, "start"), parse_floats(goal, 3, "goal"),
                    parse_floats(wind, 2, "wind"), model, _method(method))
    print(jsonsafe.dumps(obj) if as_json else _summary(obj))


CSV_COLUMNS = ("x0", "y0", "psi0", "xf", "yf", "psif", "wx", "wy")


def batch_row(row: dict[str, str | None], lineno: int, model: VehicleModel, method: str
              ) -> dict[str, Any]:
    """One CSV row's JSON object: the plan, or ``{"line", "error"}`` naming why the row
    cannot be planned (a bad number, a value out of range, wind >= airspeed, or, as
    ``Type: message``, anything a planner raised): a bad row never stops the others."""
    try:
        vals = []
        for c in CSV_COLUMNS:
            text = row.get(c)
            try:
                v = float(text)  # type: ignore[arg-type]
            except (TypeError, ValueError):
                raise InputError(f"{c} must be a number, got {text!r}") from None
            if not math.isfinite(v):
                raise InputError(f"{c} must be finite, got {text!r}")
            vals.append(v)
        return plan_case(tuple(vals[0:3]), tuple(vals[3:6]), tuple(vals[6:8]), model, method)
    except InputError as err:
        return {"line": lineno, "error": one_line(str(err))}
    except Exception as err:  # the row boundary: a planner's bug is this row's error
        return {"line": lineno, "error": one_line(f"{type(err).__name__}: {err}")}


@app.command("plan-batch")
@reports_errors
def plan_batch(
    cases: Annotated[Path, typer.Argument(help="CSV with columns x0,y0,psi0,xf,yf,psif,wx,wy.")],
    airspeed: Airspeed,
    a_psi: APsi,
    a_beta: ABeta,
    delta_max: DeltaMax,
    method: Annotated[str, typer.Option(help="fast, rigorous or both.")] = "fast",
) -> None:
    """Plan every row of a CSV; one JSON object per line on stdout.

    A row that cannot be planned (bad numbers, wind >= airspeed) gets an object with
    "error" naming the problem; the other rows are planned. Exit status 1 if any row
    failed, 0 otherwise.
    """
    from sttlog.inputs import CASES_BYTES, read_text
    from sttlog.model import VehicleModel

    model = VehicleModel(airspeed, a_psi, a_beta, delta_max)
    _method(method)
    text = read_text(cases, "cases file", CASES_BYTES)
    failed = 0
    reader = csv.DictReader(io.StringIO(text, newline=""))
    missing = [c for c in CSV_COLUMNS if c not in (reader.fieldnames or [])]
    if missing:
        raise InputError(
            f"{cases} lacks the column(s) {', '.join(missing)}; "
            f"the header must name {','.join(CSV_COLUMNS)}"
        )
    for row in reader:
        obj = batch_row(row, reader.line_num, model, method)
        failed += "error" in obj
        sys.stdout.write(jsonsafe.dumps(obj) + "\n")
        sys.stdout.flush()
    if failed:
        print(f"sttlog: {failed} row(s) could not be planned (see their \"error\")",
              file=sys.stderr)
        raise typer.Exit(1)


def plan_mission_file(path: Path, start: Floats, wind: Floats,
                      model: VehicleModel) -> dict[str, Any]:
    """The `sttlog plan-mission --json` object for the waypoints file ``path``.

    The mission starts at ``start`` and passes the file's waypoints in order; a first
    waypoint at the start position (within 1 mm) is the start itself and is not a leg.
    """
    from sttlog.analysis.waypoints import read_waypoints
    from sttlog.planning.mission import plan_mission

    wp = read_waypoints(path, xy_north_east=True)
    if math.hypot(wp[0, 0] - start[0], wp[0, 1] - start[1]) < 1e-3:
        wp = wp[1:]
    return plan_mission(start, wp, wind, model).to_json()


def _mission_summary(obj: dict[str, Any]) -> str:
    m = obj["model"]
    lines = [f"V = {m['airspeed']} m/s, a_psi = {m['a_psi']} 1/s, a_beta = {m['a_beta']}, "
             f"delta_max = {m['delta_max']} rad; {len(obj['legs'])} legs, fast planner"]
    for lg in obj["legs"]:
        x, y, psi = lg["end"]
        lines.append(f"  leg {lg['index']:>3}: to ({x:.1f}, {y:.1f}) m, heading "
                     f"{math.degrees(psi):7.2f} deg, {lg['path_type'] or '-':<3} "
                     f"{lg['time_s']:8.3f} s")
    lines.append(f"mission optimal total {obj['mission_optimal_total_s']:.3f} s "
                 "(headings at the waypoints free)")
    return "\n".join(lines)


@app.command("plan-mission")
@reports_errors
def plan_mission_command(
    waypoints: Annotated[Path, typer.Argument(
        help="CSV of the waypoints in order, header x,y (m north, m east; or north,east, "
        "or east,north for ENU).")],
    start: Annotated[str, typer.Option(help="Start X,Y,PSI (m north, m east, rad).")],
    airspeed: Airspeed,
    a_psi: APsi,
    a_beta: ABeta,
    delta_max: DeltaMax,
    wind: Wind = "0,0",
    as_json: AsJson = False,
) -> None:
    """Plan the fastest path through waypoints in order, the heading at each one free."""
    from sttlog.model import VehicleModel

    model = VehicleModel(airspeed, a_psi, a_beta, delta_max)
    obj = plan_mission_file(waypoints, parse_floats(start, 3, "start"),
                            parse_floats(wind, 2, "wind"), model)
    print(jsonsafe.dumps(obj) if as_json else _mission_summary(obj))
    end_without_teardown()  # nothing to clean up: skip freeing numba's objects at exit
