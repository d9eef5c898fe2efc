"""Command-line interface: thin wrappers over the library (``sttlog --help``).

Start-up is kept short: the command modules import only typer at their top and the library
(numpy, pandas, numba, rerun, dask, matplotlib ...) inside each command's function, so that
``sttlog --help`` and the light commands do not pay for what they do not use
(tests/structure/test_cli_imports.py holds this; benchmarks/startup.py measures it).
"""

from __future__ import annotations

import os
import sys
import warnings

# Importing a command module registers its commands on ``app``.
from sttlog.cli import analyze as _analyze  # noqa: F401
from sttlog.cli import bench as _bench  # noqa: F401
from sttlog.cli import fleet as _fleet  # noqa: F401
from sttlog.cli import identify as _identify  # noqa: F401
from sttlog.cli import logs as _logs  # noqa: F401
from sttlog.cli import plan as _plan  # noqa: F401
from sttlog.cli._app import app, teardown_skipped

__all__ = ["BLAS_THREAD_ENV", "app", "main", "run", "show_warning"]

#: Environment that gives the BLAS libraries one thread, read when they load (after main()
#: starts, since the commands import numpy lazily).
BLAS_THREAD_ENV: tuple[str, ...] = ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                                    "VECLIB_MAXIMUM_THREADS", "BLIS_NUM_THREADS")


def main(prog_name: str | None = None, args: list[str] | None = None) -> None:
    """Console-script entry point.

    BLAS is limited to one thread (unless the environment sets its thread count): sttlog's
    linear algebra works on long vectors and small matrices, where a multi-threaded
    OpenBLAS only adds synchronisation, and on a busy 2-core machine it made a 180k-element
    dot product 200 times slower (7.5 ms vs 0.04 ms). The limit is set in the environment,
    before any command imports numpy, so it needs no library loaded to apply.

    Every message is one line on stderr: an error (``sttlog: error: ...``, exit 2 for bad
    usage such as ``--airspeed abc``, instead of click's usage block) and a warning
    (``sttlog: warning: ...``, instead of Python's two-line form). The Rust MCAP reader's
    own log is limited to errors (``RUST_LOG=error`` unless set): what it warns about, the
    reader reports as a warning already.

    ``prog_name``: the name shown in usage lines (default: from ``sys.argv[0]``); ``args``:
    the command line (default ``sys.argv[1:]``).
    """
    for key in BLAS_THREAD_ENV:
        os.environ.setdefault(key, "1")
    os.environ.setdefault("RUST_LOG", "error")
    warnings.showwarning = show_warning
    code = run(prog_name, args)
    if teardown_skipped():  # the command holds nothing to clean up (_app.end_without_teardown)
        try:
            sys.stdout.flush()
            sys.stderr.flush()
        except (OSError, ValueError):  # a closed or broken pipe: the usual exit reports it
            pass
        else:
            os._exit(code)
    sys.exit(code)


def show_warning(message: Warning | str, category: type[Warning], filename: str, lineno: int,
                 file: object = None, line: str | None = None) -> None:
    """``warnings.showwarning`` of the command line: ``sttlog: warning: <message>``, one
    line, no source line."""
    from sttlog.inputs import one_line

    print(f"sttlog: warning: {one_line(str(message))}", file=sys.stderr)


def run(prog_name: str | None = None, args: list[str] | None = None) -> int:
    """Run the command line; its exit status. Usage errors are one line (exit 2)."""
    from typer import Abort
    from typer._click.exceptions import (  # typer's own click
        ClickException,
        NoArgsIsHelpError,
        UsageError,
    )

    from sttlog.inputs import one_line

    try:
        rv = app(prog_name=prog_name, args=args, standalone_mode=False)
    except NoArgsIsHelpError as err:  # `sttlog` alone: the help
        err.show()
        return err.exit_code
    except UsageError as err:
        where = err.ctx.command_path if err.ctx is not None else (prog_name or "sttlog")
        print(f"sttlog: error: {one_line(err.format_message())} (see '{where} --help')",
              file=sys.stderr)
        return 2
    except ClickException as err:
        print(f"sttlog: error: {one_line(err.format_message())}", file=sys.stderr)
        return err.exit_code
    except Abort:
        print("sttlog: aborted", file=sys.stderr)
        return 1
    return rv if isinstance(rv, int) else 0
