"""The typer application objects that every command module registers on."""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable
from typing import Any, TypeVar

import typer

from sttlog.errors import SttlogError

app = typer.Typer(
    name="sttlog",
    help="Flight logs of skid-to-turn UAVs: identification, replanning and review.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

#: `sttlog bench ...`: benchmarks (never run by the test suite). The planner benchmark is
#: the group's own callback (`sttlog bench --runs N`); other benchmarks are subcommands.
bench_app = typer.Typer(
    help="Benchmarks: planner latency (default), `ingest LOG`, `analyze LOG`.",
    invoke_without_command=True,
    add_completion=False,
)
app.add_typer(bench_app, name="bench")

F = TypeVar("F", bound=Callable[..., Any])


def fail(message: str, code: int = 2) -> typer.Exit:
    """Print a one-line error to stderr and return the Exit to raise."""
    print(f"sttlog: error: {message}", file=sys.stderr)
    return typer.Exit(code)


def reports_errors(func: F) -> F:
    """Decorator: turn domain errors (SttlogError) into a one-line message and exit 2."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except SttlogError as err:
            raise fail(str(err)) from None

    return wrapper  # type: ignore[return-value]
