"""`sttlog bench`: the planner benchmarks (Table 2 of the paper, the rigorous solver, the
mission optimum)."""

from __future__ import annotations

from typing import Annotated

import typer

from sttlog import jsonsafe
from sttlog.cli._app import bench_app, reports_errors
from sttlog.errors import InputError


@bench_app.callback()
@reports_errors
def bench(
    ctx: typer.Context,
    runs: Annotated[int, typer.Option(help="Number of random eq. 83 cases.")] = 100_000,
    seed: Annotated[int, typer.Option(help="Random seed.")] = 1,
    method: Annotated[str, typer.Option(help="fast or rigorous.")] = "fast",
    ompl_runs: Annotated[int, typer.Option(help="Cases for the OMPL side-by-side.")] = 2000,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Planner benchmark on the paper's random runs (eq. 83): latency and convergence."""
    if ctx.invoked_subcommand is not None:
        return
    if runs < 1:
        raise InputError(f"--runs must be >= 1, got {runs}")
    if method == "fast":
        from sttlog.bench.fast import format_fast_bench, run_fast_bench

        result = run_fast_bench(runs, seed, ompl_runs=ompl_runs)
        print(jsonsafe.dumps(result) if as_json else format_fast_bench(result))
    elif method == "rigorous":
        from sttlog.bench.rigorous import format_rigorous_bench, run_rigorous_bench

        result = run_rigorous_bench(runs, seed)
        print(jsonsafe.dumps(result) if as_json else format_rigorous_bench(result))
    else:
        raise InputError(f"--method must be fast or rigorous, got {method!r}")


@bench_app.command("analyze")
@reports_errors
def bench_analyze(
    log: Annotated[str, typer.Argument(help="Flight log (.mcap file or rosbag2 folder).")],
    repeats: Annotated[int, typer.Option(help="Runs; the median of each stage is shown.")] = 3,
    acceptance_radius: Annotated[float, typer.Option(help="m")] = 25.0,
    new_process: Annotated[bool, typer.Option(
        "--new-process/--no-new-process",
        help="Also time `sttlog analyze` as a new process (start-up included).")] = True,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Time `sttlog analyze` on LOG: by stage with each stage's peak RSS, and as a new
    process (start-up included); outputs to a temp folder."""
    from sttlog.bench.analyze import format_analyze_bench, run_analyze_bench

    if repeats < 1:
        raise InputError(f"--repeats must be >= 1, got {repeats}")
    result = run_analyze_bench(log, repeats=repeats, acceptance_radius=acceptance_radius,
                               new_process=new_process)
    print(jsonsafe.dumps(result) if as_json else format_analyze_bench(result))


@bench_app.command("startup")
@reports_errors
def bench_startup(
    runs: Annotated[int, typer.Option(help="Timed runs per command; the median is shown.")] = 5,
    log: Annotated[str | None, typer.Option(
        help="Log for `sttlog info` (default: sample_logs/demo.mcap).")] = None,
    cold: Annotated[bool, typer.Option(
        "--cold/--no-cold", help="Also time one `sttlog plan` with an empty numba cache.")]
    = True,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Start-up time of `sttlog --help`, `sttlog plan` and `sttlog info`, new process each."""
    from sttlog.bench.startup import format_startup_bench, run_startup_bench

    result = run_startup_bench(runs, log, cold=cold)
    print(jsonsafe.dumps(result) if as_json else format_startup_bench(result))


@bench_app.command("mission")
@reports_errors
def bench_mission(
    waypoints: Annotated[int, typer.Option(help="Waypoints of the random mission.")] = 100,
    runs: Annotated[int, typer.Option(help="Timed runs; the median is shown.")] = 5,
    seed: Annotated[int, typer.Option(help="Random seed of the mission.")] = 1,
    process: Annotated[bool, typer.Option(
        "--process/--no-process", help="Also time the command in a new process.")] = True,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Time `sttlog plan-mission` on a random mission, in process and as a new process."""
    from sttlog.bench.mission import format_mission_bench, run_mission_bench

    result = run_mission_bench(waypoints, runs, seed, process=process)
    print(jsonsafe.dumps(result) if as_json else format_mission_bench(result))
