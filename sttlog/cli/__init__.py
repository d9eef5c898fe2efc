"""Command-line interface: thin wrappers over the library (``sttlog --help``)."""

from __future__ import annotations

from sttlog.cli._app import app

__all__ = ["app", "main"]


def main() -> None:
    """Console-script entry point."""
    app()
