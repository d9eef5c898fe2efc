"""`sttlog info LOG`, `sttlog simulate --out FILE [--format mcap|bag|db3|ulg|bin]`,
`sttlog bench ingest LOG`.

Thin wrappers: each validates its options, calls one library function, prints the result.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any

import typer

from sttlog import jsonsafe
from sttlog.cli import options as opt
from sttlog.cli._app import app, bench_app, describe, reports_errors
from sttlog.errors import InputError, LogError


def _topic_opt(role: str) -> Any:
    return typer.Option(f"--{role}-topic", help=f"Topic of the {role} role (overrides detection).")


@app.command()
@reports_errors
def info(
    log: Annotated[Path, typer.Argument(
        help="Flight log: .mcap, rosbag2 folder (mcap or sqlite3), .db3, ROS 1 .bag, PX4 "
             ".ulg or ArduPilot .bin (detected from the content).")],
    config: Annotated[Path | None, typer.Option("--config", help="TOML reader config.")] = None,
    pose_topic: Annotated[str | None, _topic_opt("pose")] = None,
    velocity_topic: Annotated[str | None, _topic_opt("velocity")] = None,
    wind_topic: Annotated[str | None, _topic_opt("wind")] = None,
    rudder_topic: Annotated[str | None, _topic_opt("rudder")] = None,
    airspeed_topic: Annotated[str | None, _topic_opt("airspeed")] = None,
    waypoints_topic: Annotated[str | None, _topic_opt("waypoints")] = None,
    msg_path: Annotated[list[Path] | None, typer.Option(
        "--msg-path", help="Folder of .msg/.idl definitions for a bag that stores none "
        "(adds to [types] paths; repeatable).")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    start: opt.Start = None,
    end: opt.End = None,
) -> None:
    """Topics, types, message counts and rates, detected roles and time span of a log
    (with --start/--end: the window too, checked to lie inside the log)."""
    from dataclasses import replace

    from sttlog.io.config import ReadConfig, load_config
    from sttlog.io.detect import NAMES
    from sttlog.io.families import summarize
    from sttlog.io.roles import choose_roles, missing_role_error, role_problems
    from sttlog.io.ros.stacks import stack_defaults
    from sttlog.io.ulog.roles import format_defaults, relabel, rudder_channel

    cfg = (load_config(config) if config else ReadConfig()).with_topics(
        pose=pose_topic, velocity=velocity_topic, wind=wind_topic, rudder=rudder_topic,
        airspeed=airspeed_topic, waypoints=waypoints_topic)
    cfg = replace(cfg, type_paths=cfg.type_paths + tuple(str(p) for p in msg_path or ()))
    if start is not None or end is not None:
        from sttlog.io.config import TimeWindow

        cfg = replace(cfg, window=TimeWindow.parse(start, end))
    s = summarize(log, cfg.type_paths)
    window = cfg.window.resolve(s) if cfg.window is not None else None
    problems: list[str] = []
    fd = format_defaults(s, cfg)
    scfg, by_stack, stack = stack_defaults(s, fd.cfg)
    px4 = None
    ardupilot: dict[str, Any] = {}
    try:
        if s.fmt == "dataflash":
            from sttlog.io.dataflash.roles import dataflash_roles

            roles, ardupilot = dataflash_roles(s, ReadConfig(**{**cfg.__dict__, "required": ()}))
            rcfg = cfg
        else:
            roles = relabel(choose_roles(s, replace(scfg, required=())), fd.defaulted, fd.why)
            if stack is not None:
                roles = {r: (replace(c, how=f"detected ({stack.name} topic)") if r in by_stack
                             else c) for r, c in roles.items()}
            rcfg, px4 = rudder_channel(s, roles, fd.cfg)
    except LogError as err:
        roles, problems, rcfg = {}, [describe(err, info)], fd.cfg
    if ardupilot.get("rudder", {}).get("problem"):
        problems.append(ardupilot["rudder"]["problem"])
    if s.fmt == "mcap":  # damaged chunks: the same clear error as reading the log gives
        from sttlog.cli.progressbar import read_progress
        from sttlog.io.mcap.source import check

        with read_progress():
            check(s, [c.topic for c in roles.values()])
    for role in cfg.required:
        if role not in roles and not problems:
            problems.append(describe(missing_role_error(role, s), info))
    if not problems and s.fmt != "dataflash":
        problems.extend(role_problems(s, roles, rcfg))
    types = s.extra.get("types")
    boot = s.fmt in ("ulog", "dataflash")
    doc = {
        "log": str(log),
        "format": s.fmt,
        "format_name": NAMES.get(s.fmt, s.fmt),
        "detected": s.detected,
        "files": [str(f) for f in s.files],
        "compression": list(s.compression),
        "start_unix_s": s.start_ns / 1e9,
        "duration_s": s.duration,
        "messages": s.message_count,
        "topics": [{"topic": c.topic, "type": c.schema, "count": c.count, "rate_hz": c.rate_hz}
                   for c in s.channels],
        "roles": {r: {"topic": c.topic, "type": c.schema, "how": c.how}
                  for r, c in roles.items()},
        "stack": ({"name": stack.name, "namespace": stack.namespace, "why": stack.why}
                  if stack is not None else None),
        "types": types,
        "problems": problems,
        "notes": list(s.notes),
    }
    utc = s.extra.get("utc") if boot else None
    if boot:
        doc["start_boot_s"] = doc.pop("start_unix_s")
        doc["start_utc"] = utc.iso(s.start_ns // 1000) if utc is not None else None
        doc["utc_source"] = utc.describe(s.start_ns // 1000) if utc is not None else None
    if window is not None:
        doc["window"] = window.to_json()
    if px4 is not None:
        doc["px4_rudder_channel"] = px4.to_json()
    if ardupilot:
        doc["ardupilot"] = ardupilot
    if as_json:
        print(jsonsafe.dumps(doc, indent=2))
        return
    chunks = f", {', '.join(s.compression)} chunks" if s.fmt in ("mcap", "ros1") else ""
    print(f"log       {log}  ({len(s.files)} file{'s' if len(s.files) > 1 else ''}{chunks})")
    print(f"format    {NAMES.get(s.fmt, s.fmt)} ({s.detected})")
    print(f"span      {s.duration:.2f} s from {'boot' if boot else 'unix'} "
          f"{s.start_ns / 1e9:.3f}, {s.message_count} messages")
    if s.fmt == "ulog":  # a DataFlash log's UTC of boot is on its own "time" line below
        print("utc       " + (utc.describe(s.start_ns // 1000) if utc is not None else
                             "- (no GPS time_utc_usec in the log)"))
    if types is not None:
        print(f"types     {types['how']}")
    if stack is not None:
        print(f"stack     {stack.name} ({stack.why})")
    if window is not None:
        print(f"window    {window.describe()} (counts below: the whole log)")
    width = max([len(c.topic) for c in s.channels] + [5])
    tw = max([len(c.schema) for c in s.channels] + [4])
    print(f"\n{'topic':<{width}}  {'type':<{tw}}  {'count':>8}  {'rate Hz':>8}")
    for c in s.channels:
        rate = f"{c.rate_hz:8.2f}" if c.rate_hz else f"{'-':>8}"
        print(f"{c.topic:<{width}}  {c.schema:<{tw}}  {c.count:>8}  {rate}")
    print("\nroles")
    from sttlog.io.config import AUX_ROLES, ROLES

    for r in ROLES + tuple(a for a in AUX_ROLES if a in roles):
        rc = roles.get(r)
        print(f"  {r:<9} " + (f"{rc.topic} ({rc.schema}, {rc.how})" if rc else "-"))
    if px4 is not None:
        src = {"parameters": "proposed from the log's parameters", "config": "from --config",
               None: "not found: set [rudder] servo_index"}.get(px4.source, "")
        src = {"data": "proposed from the log's data", "message": "by the message definition"
               }.get(px4.source or "", src)
        print(f"\nrudder channel  {px4.rudder_topic} {px4.why} ({src})")
        print(f"surface         {px4.surface or '-'}")
    if ardupilot:
        _print_ardupilot(ardupilot)
    for p in problems:
        print(f"\nproblem: {p}")
    for n in s.notes:
        print(f"note: {n}")


def _print_ardupilot(rec: dict[str, Any]) -> None:
    """The DataFlash facts of ``sttlog info``: time, origin, units, the surface mapping."""
    print(f"\ntime      {rec['time']}")
    org = rec.get("origin")
    print("origin    " + (f"{org['how']}: {org['lat']:.7f}, {org['lon']:.7f} deg, "
                          f"{org['alt']:.2f} m" if org else "none (no ORGN, no CMD 0)"))
    print(f"units     {rec['units']}")
    rud = rec.get("rudder") or {}
    if not rud:
        return
    if rud.get("column") is None:
        print(f"rudder    {rud['topic']}: {rud['why']}")
        return
    where = "from --config" if rud["source"] == "config" else "from the log's parameters"
    print(f"rudder    {rud['topic']} {rud['column']}: {rud['why']} ({where})")
    r = rud.get("range")
    if r:
        print(f"  range   min {r['min_us']:g} us, max {r['max_us']:g} us, trim "
              f"{r['trim_us']:g} us, reversed {int(r['reversed'])} (from {r['source']})")
    if rud.get("mapping"):
        print(f"  mapping {rud['mapping']}")


def _pair(text: str, name: str) -> tuple[float, float]:
    try:
        a, b = (float(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"{name} must be two numbers 'A,B', got {text!r}") from None
    return a, b


@app.command()
@reports_errors
def simulate(
    out: Annotated[Path, typer.Option(
        "--out", help="Output: .mcap, .bag, .ulg, .bin, or a folder for db3 (truth JSON "
        "beside it).")],
    seed: Annotated[int, typer.Option(help="Random seed (gusts, excitation, noise).")] = 0,
    duration: Annotated[float | None, typer.Option(
        help="Flight length, s (the mission is flown cyclically); default: one pass of "
             "the mission.")] = None,
    lag: Annotated[float, typer.Option(help="Actuator lag time constant, s.")] = 0.08,
    wind: Annotated[str, typer.Option(help="Constant wind 'WX,WY' (north, east), m/s.")] = "3,-2",
    gust: Annotated[float, typer.Option(help="Gust standard deviation, m/s.")] = 0.3,
    noise: Annotated[float, typer.Option(help="Sensor noise scale (1 = defaults, 0 = none).")]
    = 1.0,
    model: Annotated[str | None, typer.Option(
        help="'V,A_PSI,A_BETA,DELTA_MAX' (m/s, 1/s, rad/rad, rad); default 18,1.2,-0.8,0.35."
    )] = None,
    rate: Annotated[float, typer.Option(help="Output rate of pose/deflection, Hz.")] = 50.0,
    compression: Annotated[str, typer.Option(help="zstd, lz4 or none.")] = "zstd",
    airspeed_topic: Annotated[bool, typer.Option(
        "--airspeed-topic/--no-airspeed-topic", help="Write /airspeed (Float64).")] = True,
    fmt: Annotated[str | None, typer.Option(
        "--format", help="mcap, bag (ROS 1), db3 (rosbag2 sqlite3 folder), ulg (PX4 ULog) or "
        "bin (ArduPilot DataFlash); default: from the --out suffix.")] = None,
    px4_generation: Annotated[str, typer.Option(
        "--px4-generation", help="ULog only: the PX4 release whose topics and field names "
        "are written: current, 1.12 or 1.11.")] = "current",
    stack: Annotated[str, typer.Option(
        "--stack", help="Topics as recorded by: 'plain' (/odom, /wind, /rudder, ...) or "
        "'mavros' (MAVROS under /mavros: bag, db3 as Humble writes it, without "
        "definitions, or mcap).")] = "plain",
) -> None:
    """Simulate a skid-to-turn flight; write it as a log with its truth JSON.

    Log formats: MCAP, ROS 1 bag, rosbag2 sqlite3, PX4 ULog or ArduPilot DataFlash; or as
    MAVROS records it (--stack mavros).
    """
    from sttlog.model import VehicleModel
    from sttlog.sim import DEFAULT_MODEL, WRITERS, NoiseConfig, SimConfig, truth_path
    from sttlog.sim import simulate as run

    fmt = _out_format(out, fmt)
    if px4_generation != "current" and fmt != "ulg":
        raise InputError(f"--px4-generation applies to --format ulg only, got {fmt}")
    if stack not in ("plain", "mavros"):
        raise InputError(f"--stack must be plain or mavros, got {stack!r}")
    if stack == "mavros" and fmt not in ("bag", "db3", "mcap"):
        raise InputError("--stack mavros writes ROS recordings: --format bag, db3 or mcap")
    if noise < 0:
        raise InputError(f"--noise must be >= 0, got {noise}")
    if not rate > 0:
        raise InputError(f"--rate must be > 0 Hz, got {rate}")
    vm = DEFAULT_MODEL
    if model is not None:
        parts = model.split(",")
        if len(parts) != 4:
            raise InputError(f"--model must be 'V,A_PSI,A_BETA,DELTA_MAX', got {model!r}")
        try:
            vm = VehicleModel(*(float(p) for p in parts))
        except ValueError:
            raise InputError(f"--model values must be numbers, got {model!r}") from None
    cfg = SimConfig(model=vm, seed=seed, duration=duration, lag_tau=lag,
                    wind=_pair(wind, "--wind"), gust_std=gust,
                    noise=NoiseConfig().scaled(noise), rate_hz=rate,
                    sim_hz=rate * math.ceil(200.0 / rate),
                    wind_rate_hz=rate / math.ceil(rate / 10.0))
    res = run(cfg)
    kw: dict[str, Any] = {"compression": compression} if fmt == "mcap" else {}
    if fmt == "ulg":
        kw["px4_generation"] = px4_generation
    if stack == "mavros":
        from sttlog.sim.mavros_out import MAVROS_WRITERS

        MAVROS_WRITERS[fmt](res, out, airspeed=airspeed_topic, **kw)
    else:
        WRITERS[fmt](res, out, airspeed=airspeed_topic, **kw)
    passes = len(res.passes)
    size = (sum(f.stat().st_size for f in out.iterdir()) if out.is_dir()
            else out.stat().st_size)
    print(f"wrote {out} ({fmt}, {size / 1e6:.2f} MB, {res.truth.t[-1]:.1f} s, "
          f"{passes} waypoint passes, max miss {max(p.distance for p in res.passes):.1f} m)")
    if fmt == "ulg":
        from sttlog.sim.ulog_out import default_full_throw

        throw = default_full_throw(res, px4_generation)
        print(f"  PX4 {px4_generation} topics; read it with [rudder] full_throw = {throw:g} "
              "(rad at normalized +1)")
    if fmt == "bin":
        print(f"  read it with [rudder] full_throw = {vm.delta_max} (rad at SERVO4_MAX; the "
              "channel and range are in the log's SERVO4_* parameters)")
    if stack == "mavros":
        from sttlog.sim.mavros_out import RUDDER_CONFIG

        for topic, keys in RUDDER_CONFIG.items():
            body = ", ".join(f"{k} = {v:g}" for k, v in keys.items())
            print(f"  read /mavros/{topic} with [rudder] {body}")
    print(f"wrote {truth_path(out)}")


_SUFFIX = {".mcap": "mcap", ".bag": "bag", ".ulg": "ulg", ".bin": "bin"}


def _out_format(out: Path, fmt: str | None) -> str:
    """The output format: ``--format``, else from the suffix; they must agree."""
    if fmt is not None and fmt not in ("mcap", "bag", "db3", "ulg", "bin"):
        raise InputError(f"--format must be mcap, bag, db3, ulg or bin, got {fmt!r}")
    by_suffix = _SUFFIX.get(out.suffix.lower())
    if fmt is None:
        if by_suffix is None:
            raise InputError(f"--out must end in .mcap, .bag, .ulg or .bin (or give --format "
                             f"db3 for a rosbag2 sqlite3 folder), got {out}")
        return by_suffix
    if by_suffix is not None and by_suffix != fmt:
        raise InputError(f"--out {out} does not fit --format {fmt}")
    if fmt != "db3" and by_suffix is None:
        raise InputError(f"--format {fmt} writes a file: --out must end in .{fmt}, got {out}")
    return fmt


@bench_app.command("ingest")
@reports_errors
def bench_ingest(
    log: Annotated[Path, typer.Argument(
        help=".mcap file or rosbag2 folder; an ArduPilot .bin (baseline: pymavlink's "
             "DFReader message by message).")],
    runs: Annotated[int, typer.Option(help="Runs of the FlightLog build (median).")] = 5,
    baseline_runs: Annotated[int, typer.Option(
        help="Runs of the plain decoding (mcap_ros2; DFReader for .bin).")] = 3,
    config: Annotated[Path | None, typer.Option(
        "--config", help="TOML reader config (e.g. [rudder] full_throw for a .bin).")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Messages/s of the whole FlightLog build vs plain decoding (mcap_ros2, or pymavlink's
    DFReader for an ArduPilot .bin), and peak memory."""
    from sttlog.bench.ingest import format_ingest_bench, run_ingest_bench

    result = run_ingest_bench(log, runs=runs, baseline_runs=baseline_runs, config=config)
    print(jsonsafe.dumps(result, indent=2) if as_json else format_ingest_bench(result))
