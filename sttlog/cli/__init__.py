"""Command-line interface: thin wrappers over the library (``sttlog --help``)."""

from __future__ import annotations

# Importing a command module registers its commands on ``app``.
from sttlog.cli import analyze as _analyze  # noqa: F401
from sttlog.cli import bench as _bench  # noqa: F401
from sttlog.cli import fleet as _fleet  # noqa: F401
from sttlog.cli import identify as _identify  # noqa: F401
from sttlog.cli import logs as _logs  # noqa: F401
from sttlog.cli import plan as _plan  # noqa: F401
from sttlog.cli._app import app

__all__ = ["app", "main"]


def main() -> None:
    """Console-script entry point."""
    app()
