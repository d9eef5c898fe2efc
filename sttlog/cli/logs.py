"""`sttlog info LOG`, `sttlog simulate --out FILE [--format mcap|bag|db3|ulg]`,
`sttlog bench ingest LOG`.

Thin wrappers: each validates its options, calls one library function, prints the result.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated, Any

import typer

from sttlog.cli._app import app, bench_app, describe, reports_errors
from sttlog.errors import InputError, LogError


def _topic_opt(role: str) -> Any:
    return typer.Option(f"--{role}-topic", help=f"Topic of the {role} role (overrides detection).")


@app.command()
@reports_errors
def info(
    log: Annotated[Path, typer.Argument(
        help="Flight log: .mcap, rosbag2 folder (mcap or sqlite3), .db3, ROS 1 .bag or PX4 "
             ".ulg (detected from the content).")],
    config: Annotated[Path | None, typer.Option("--config", help="TOML reader config.")] = None,
    pose_topic: Annotated[str | None, _topic_opt("pose")] = None,
    velocity_topic: Annotated[str | None, _topic_opt("velocity")] = None,
    wind_topic: Annotated[str | None, _topic_opt("wind")] = None,
    rudder_topic: Annotated[str | None, _topic_opt("rudder")] = None,
    airspeed_topic: Annotated[str | None, _topic_opt("airspeed")] = None,
    waypoints_topic: Annotated[str | None, _topic_opt("waypoints")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Topics, types, message counts and rates, detected roles and time span of a log."""
    from sttlog.io.config import ReadConfig, load_config
    from sttlog.io.detect import NAMES
    from sttlog.io.families import summarize
    from sttlog.io.roles import choose_roles, missing_role_error
    from sttlog.io.ulog.roles import format_defaults, relabel, rudder_channel

    cfg = (load_config(config) if config else ReadConfig()).with_topics(
        pose=pose_topic, velocity=velocity_topic, wind=wind_topic, rudder=rudder_topic,
        airspeed=airspeed_topic, waypoints=waypoints_topic)
    s = summarize(log)
    if s.fmt == "mcap":  # damaged chunks: the same clear error as reading the log gives
        from sttlog.io.mcap.integrity import check_mcap

        for f in s.files:
            check_mcap(f)
    problems: list[str] = []
    fd = format_defaults(s, cfg)
    px4: dict[str, Any] = {}
    try:
        roles = relabel(choose_roles(s, ReadConfig(**{**fd.cfg.__dict__, "required": ()})),
                        fd.defaulted)
        _, px4 = rudder_channel(s, roles, fd.cfg)
    except LogError as err:
        roles, problems = {}, [describe(err, info)]
    for role in cfg.required:
        if role not in roles and not problems:
            problems.append(describe(missing_role_error(role, s), info))
    boot = s.fmt == "ulog"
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
        "problems": problems,
        "notes": list(s.notes),
    }
    if boot:
        doc["start_boot_s"] = doc.pop("start_unix_s")
    if px4:
        doc["px4_rudder_channel"] = px4
    if as_json:
        print(json.dumps(doc, indent=2))
        return
    chunks = f", {', '.join(s.compression)} chunks" if s.fmt in ("mcap", "ros1") else ""
    print(f"log       {log}  ({len(s.files)} file{'s' if len(s.files) > 1 else ''}{chunks})")
    print(f"format    {NAMES.get(s.fmt, s.fmt)} ({s.detected})")
    print(f"span      {s.duration:.2f} s from {'boot' if boot else 'unix'} "
          f"{s.start_ns / 1e9:.3f}, {s.message_count} messages")
    width = max([len(c.topic) for c in s.channels] + [5])
    tw = max([len(c.schema) for c in s.channels] + [4])
    print(f"\n{'topic':<{width}}  {'type':<{tw}}  {'count':>8}  {'rate Hz':>8}")
    for c in s.channels:
        rate = f"{c.rate_hz:8.2f}" if c.rate_hz else f"{'-':>8}"
        print(f"{c.topic:<{width}}  {c.schema:<{tw}}  {c.count:>8}  {rate}")
    print("\nroles")
    from sttlog.io.config import ROLES

    for r in ROLES:
        rc = roles.get(r)
        print(f"  {r:<9} " + (f"{rc.topic} ({rc.schema}, {rc.how})" if rc else "-"))
    if px4:
        src = {"parameters": "proposed from the log's parameters", "config": "from --config",
               None: "not found: set [rudder] servo_index"}[px4.get("source")]
        print(f"\nrudder channel  {px4['rudder_topic']} {px4['why']} ({src})")
    for p in problems:
        print(f"\nproblem: {p}")
    for n in s.notes:
        print(f"note: {n}")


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
        "--out", help="Output: .mcap, .bag, .ulg, or a folder for db3 (truth JSON beside it).")],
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
        "--format", help="mcap, bag (ROS 1), db3 (rosbag2 sqlite3 folder) or ulg (PX4 ULog); "
        "default: from the --out suffix.")] = None,
) -> None:
    """Simulate a skid-to-turn flight; write it as a log with its truth JSON.

    Log formats: MCAP, ROS 1 bag, rosbag2 sqlite3 or PX4 ULog.
    """
    from sttlog.model import VehicleModel
    from sttlog.sim import DEFAULT_MODEL, WRITERS, NoiseConfig, SimConfig, truth_path
    from sttlog.sim import simulate as run

    fmt = _out_format(out, fmt)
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
    WRITERS[fmt](res, out, airspeed=airspeed_topic, **kw)
    passes = len(res.passes)
    size = (sum(f.stat().st_size for f in out.iterdir()) if out.is_dir()
            else out.stat().st_size)
    print(f"wrote {out} ({fmt}, {size / 1e6:.2f} MB, {res.truth.t[-1]:.1f} s, "
          f"{passes} waypoint passes, max miss {max(p.distance for p in res.passes):.1f} m)")
    if fmt == "ulg":
        print(f"  read it with [rudder] scale = {vm.delta_max} (rad at servo control = 1)")
    print(f"wrote {truth_path(out)}")


_SUFFIX = {".mcap": "mcap", ".bag": "bag", ".ulg": "ulg"}


def _out_format(out: Path, fmt: str | None) -> str:
    """The output format: ``--format``, else from the suffix; they must agree."""
    if fmt is not None and fmt not in ("mcap", "bag", "db3", "ulg"):
        raise InputError(f"--format must be mcap, bag, db3 or ulg, got {fmt!r}")
    by_suffix = _SUFFIX.get(out.suffix.lower())
    if fmt is None:
        if by_suffix is None:
            raise InputError(f"--out must end in .mcap, .bag or .ulg (or give --format db3 "
                             f"for a rosbag2 sqlite3 folder), got {out}")
        return by_suffix
    if by_suffix is not None and by_suffix != fmt:
        raise InputError(f"--out {out} does not fit --format {fmt}")
    if fmt != "db3" and by_suffix is None:
        raise InputError(f"--format {fmt} writes a file: --out must end in .{fmt}, got {out}")
    return fmt


@bench_app.command("ingest")
@reports_errors
def bench_ingest(
    log: Annotated[Path, typer.Argument(help=".mcap file or rosbag2 folder.")],
    runs: Annotated[int, typer.Option(help="Runs of the FlightLog build (median).")] = 5,
    baseline_runs: Annotated[int, typer.Option(help="Runs of plain mcap_ros2 decoding.")] = 3,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Messages/s of the whole FlightLog build vs plain mcap_ros2 decoding, and peak memory."""
    from sttlog.bench.ingest import format_ingest_bench, run_ingest_bench

    result = run_ingest_bench(log, runs=runs, baseline_runs=baseline_runs)
    print(json.dumps(result, indent=2) if as_json else format_ingest_bench(result))
