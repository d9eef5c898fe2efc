"""The typer application objects that every command module registers on, and the error
decorator that turns a domain error into one line naming the flag that fixes it.

Only typer is imported here: ``sttlog --help`` loads this and
the command modules, never the libraries a command uses (see docs/cli.md).
"""

from __future__ import annotations

import functools
import inspect
import sys
from collections.abc import Callable, Iterable
from typing import Any, TypeVar

import typer

from sttlog.errors import SttlogError

#: Help is formatted by click, not rich (``rich_markup_mode=None``): typer's rich help loads
#: rich and markdown-it, which tripled the time of ``sttlog --help`` (docs/cli.md).
HELP_SETTINGS: dict[str, object] = {"max_content_width": 100}

app = typer.Typer(
    name="sttlog",
    help="Flight logs of skid-to-turn UAVs: identification, replanning and review.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
    context_settings=HELP_SETTINGS,
)

#: `sttlog bench ...`: benchmarks (never run by the test suite). The planner benchmark is
#: the group's own callback (`sttlog bench --runs N`); other benchmarks are subcommands.
bench_app = typer.Typer(
    help="Benchmarks: planner latency (default), `ingest LOG`, `analyze LOG`, `startup`, "
    "`mission`.",
    invoke_without_command=True,
    add_completion=False,
    rich_markup_mode=None,
    context_settings=HELP_SETTINGS,
)
app.add_typer(bench_app, name="bench")

F = TypeVar("F", bound=Callable[..., Any])

#: Set by a command whose process holds nothing to clean up (no open files, no workers,
#: no temporary folders) once its output is printed: :func:`sttlog.cli.main` then ends
#: the process without Python's teardown (see :func:`end_without_teardown`).
_END_WITHOUT_TEARDOWN = [False]


def end_without_teardown() -> None:
    """Let :func:`sttlog.cli.main` end this process without Python's teardown, after
    flushing stdout and stderr. Freeing numba's and LLVM's objects one by one at exit
    costs about 0.1 s of CPU, more than `sttlog plan-mission` spends planning
    (docs/cli.md). Only the console script honours it: in-process callers (tests,
    typer's CliRunner) return as usual."""
    _END_WITHOUT_TEARDOWN[0] = True


def teardown_skipped() -> bool:
    """Whether the running command asked for :func:`end_without_teardown`."""
    return _END_WITHOUT_TEARDOWN[0]

#: Library keyword settings whose command-line parameter has another name.
PARAM_OF_SETTING: dict[str, str] = {"out_dir": "out", "gust_std": "gust", "lag_tau": "lag"}


def param_of_setting(setting: str) -> str:
    """The name of the command parameter that sets ``setting`` (see sttlog.errors).

    ``topics.<role>`` is the ``--<role>-topic`` option, every other section of the reader's
    config (``rudder.servo_index``, ``timebase.rate_hz`` ...) is the ``--config`` file, and
    a keyword argument is the option of the same name unless PARAM_OF_SETTING says otherwise.
    """
    section, _, key = setting.partition(".")
    if key:
        return f"{key}_topic" if section == "topics" else "config"
    return PARAM_OF_SETTING.get(setting, setting)


def setting_flags(settings: Iterable[str], params: dict[str, str]) -> list[str]:
    """The flags (``params``: parameter name -> flag) that set ``settings``, in order, once."""
    out: list[str] = []
    for s in settings:
        f = params.get(param_of_setting(s))
        if f is not None and f not in out:
            out.append(f)
    return out


def command_flags(func: Callable[..., Any]) -> dict[str, str]:
    """Parameter name -> its long flag (``pose_topic`` -> ``--pose-topic``) of a command.

    Read the way typer reads ``func`` (``typer.Option("--json")`` in ``Annotated`` or as
    the default), else typer's rule (``a_psi`` -> ``--a-psi``); arguments have no flag.
    """
    from typer.models import ArgumentInfo, OptionInfo
    from typer.utils import get_params_from_function

    out: dict[str, str] = {}
    for name, meta in get_params_from_function(func).items():
        info = meta.default
        if isinstance(info, ArgumentInfo) or info is inspect.Parameter.empty:
            continue
        decls = info.param_decls or () if isinstance(info, OptionInfo) else ()
        longs = [d.split("/")[0] for d in decls if d.startswith("--")]
        out[name] = longs[0] if longs else "--" + name.replace("_", "-")
    return out


def describe(err: SttlogError, command: Callable[..., Any] | None = None) -> str:
    """The error's message, plus the flag(s) of ``command`` that set its settings."""
    msg = str(err)
    if command is None or not err.settings:
        return msg
    try:
        params = command_flags(command)
    except (ImportError, AttributeError, NameError, TypeError):  # typer changed, or an
        # unresolvable annotation: the message alone beats a traceback in its place
        return msg
    flags = setting_flags(err.settings, params)
    if not flags:
        return msg
    if flags == ["--config"]:
        return f"{msg} (in the --config file)"
    return f"{msg} ({'flag' if len(flags) == 1 else 'flags'} {', '.join(flags)})"


def fail(message: str, code: int = 2) -> typer.Exit:
    """Print a one-line error to stderr and return the Exit to raise (a message of several
    lines, such as a parser's with its quoted source, is joined into one:
    :func:`sttlog.inputs.one_line`)."""
    from sttlog.inputs import one_line

    print(f"sttlog: error: {one_line(message)}", file=sys.stderr)
    return typer.Exit(code)


def reports_errors(func: F) -> F:
    """Decorator: turn domain errors (SttlogError) into a one-line message and exit 2.

    The message is the library's, which names the setting (``[topics] pose``); the flag of
    this command that sets it is added (``(flag --pose-topic)``).
    """

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except SttlogError as err:
            raise fail(describe(err, func)) from None

    return wrapper  # type: ignore[return-value]
