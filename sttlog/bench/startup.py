"""Start-up benchmark: wall-clock time of short sttlog commands, each in a new process.

Every command runs ``runs`` times as ``python -c "from sttlog.cli import main; main()"
ARGS`` (what the ``sttlog`` console script does: start Python, import sttlog.cli, run the
command). The median wall-clock time is reported with the median CPU time of the process
(user + system) and the load average: on a shared machine the load moves the wall-clock
numbers more than any change does, the CPU time much less. ``python -c pass`` and
``import typer`` are timed the same way as the floor that no change to sttlog goes below.

The planner's numba functions are compiled once and cached (``cache=True``, in
``__pycache__`` beside the sources or in ``NUMBA_CACHE_DIR``); ``cold_plan`` times one
``sttlog plan`` with an empty cache folder: what the first run after an install costs.
Never run by the test suite (timings are asserted nowhere).
"""

from __future__ import annotations

import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from sttlog.errors import InputError

#: Table 1, case 1 of the paper (x north, y east in m, psi in rad, wind in m/s).
PLAN_ARGS: tuple[str, ...] = (
    "plan", "--start", "0,0,0", "--goal", "100,-100,-0.785398", "--wind", "-2,-4",
    "--airspeed", "10", "--a-psi", "1", "--a-beta", "-1", "--delta-max", "0.174533",
)


#: The body of the ``sttlog`` console script (the entry point of pyproject.toml).
CONSOLE_SCRIPT = ("import sys; from sttlog.cli import main; sys.argv[0] = 'sttlog'; "
                  "sys.exit(main())")


def default_log() -> Path:
    """The shipped sample log (sample_logs/demo.mcap of the source tree)."""
    return Path(__file__).resolve().parents[2] / "sample_logs" / "demo.mcap"


def commands(log: Path) -> dict[str, list[str]]:
    """Name -> full argv of every timed command."""
    py = [sys.executable, "-P"]  # -P: like the console script, no current folder on sys.path
    cli = [*py, "-c", CONSOLE_SCRIPT]
    return {
        "python -c pass": [*py, "-c", "pass"],
        "import typer": [*py, "-c", "import typer"],
        "sttlog --help": [*cli, "--help"],
        "sttlog plan (Table 1 case 1)": [*cli, *PLAN_ARGS],
        f"sttlog info {log.name}": [*cli, "info", str(log)],
    }


def _cpu_children() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def user_env(**extra: str) -> dict[str, str]:
    """The environment of a timed child: this one, without ``PYTHONDONTWRITEBYTECODE``.

    An installed package has its bytecode compiled (pip does it at install; an editable
    install writes it at the first import); a shell that sets PYTHONDONTWRITEBYTECODE (CI
    images, some containers) would make every timed run compile all of sttlog's sources
    again, a cost no user's run pays twice.
    """
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env.update(extra)
    return env


def _time_once(argv: Sequence[str], env: dict[str, str] | None = None) -> tuple[float, float]:
    """(wall-clock s, CPU s of the child) of one run of ``argv`` (environment: ``env``,
    default :func:`user_env`)."""
    c0, t0 = _cpu_children(), time.perf_counter()
    proc = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                          env=env if env is not None else user_env(), check=False)
    dt, dc = time.perf_counter() - t0, _cpu_children() - c0
    if proc.returncode != 0:
        last = proc.stderr.decode(errors="replace").strip().splitlines()[-1:]
        raise InputError(f"{' '.join(argv[1:])} failed (exit {proc.returncode}): {last}")
    return dt, dc


def run_startup_bench(runs: int = 5, log: str | os.PathLike[str] | None = None,
                      cold: bool = True) -> dict[str, Any]:
    """Time each command ``runs`` times (after one untimed warm-up run).

    Parameters
    ----------
    runs : int
        Timed runs per command; the median is reported.
    log : path, optional
        Log for ``sttlog info``; default sample_logs/demo.mcap.
    cold : bool
        Also time one ``sttlog plan`` with an empty numba cache.

    Returns
    -------
    dict
        JSON-ready: per command the median wall-clock and CPU times and all wall-clock
        times (s), the load average before and after, the CPU count.
    """
    if runs < 1:
        raise InputError(f"runs must be >= 1, got {runs}", setting="runs")
    p = Path(log) if log is not None else default_log()
    if not p.exists():
        raise InputError(f"log {p} not found", setting="log")
    load_before = os.getloadavg()
    out: dict[str, Any] = {}
    for name, argv in commands(p).items():
        _time_once(argv)  # warm the file cache and the numba cache
        times = [_time_once(argv) for _ in range(runs)]
        out[name] = {"median_s": statistics.median(t for t, _ in times),
                     "cpu_median_s": statistics.median(c for _, c in times),
                     "all_s": [t for t, _ in times]}
    if cold:
        with tempfile.TemporaryDirectory() as cache:
            env = user_env(NUMBA_CACHE_DIR=cache)
            wall, cpu = _time_once([sys.executable, "-P", "-c", CONSOLE_SCRIPT, *PLAN_ARGS],
                                   env)
            out["sttlog plan, empty numba cache (1 run)"] = {
                "median_s": wall, "cpu_median_s": cpu, "all_s": []}
    return {"runs": runs, "commands": out, "cpus": os.cpu_count(),
            "load_average_before": list(load_before),
            "load_average_after": list(os.getloadavg())}


def format_startup_bench(r: dict[str, Any]) -> str:
    """Human-readable lines of :func:`run_startup_bench`'s result."""
    width = max(len(k) for k in r["commands"])
    lines = [f"{'command':<{width}}  wall s   CPU s   (median of {r['runs']}; wall min, max)"]
    for name, c in r["commands"].items():
        spread = (f"  ({min(c['all_s']):.3f}, {max(c['all_s']):.3f})" if c["all_s"] else "")
        lines.append(f"{name:<{width}}  {c['median_s']:6.3f}  {c['cpu_median_s']:6.3f}{spread}")
    b, a = r["load_average_before"], r["load_average_after"]
    lines.append(f"load average (1, 5, 15 min): before {b[0]:.2f} {b[1]:.2f} {b[2]:.2f}, "
                 f"after {a[0]:.2f} {a[1]:.2f} {a[2]:.2f}; {r['cpus']} CPUs")
    return "\n".join(lines)
