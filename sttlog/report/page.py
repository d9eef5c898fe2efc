"""The page shell of every report: render a jinja2 page template and write it atomically.

Each report page (``identification.html.j2``, ``analysis.html.j2``, ``fleet.html.j2`` in
``sttlog/report/templates/``) extends ``base.html.j2``: the head with the one stylesheet
(``report.css``, inlined), a header with the title and subtitle, the page's sections and a
footer naming the sttlog version and the source log. Pages are single self-contained HTML
files: the stylesheet is inlined and every figure is inline SVG (:mod:`sttlog.report.svg`,
its bitmaps data: URIs) or a data: URI PNG (:mod:`sttlog.report.plotting`, the fleet
page); nothing is loaded from a file or the network.

Context every page template takes (see :func:`render_page`): ``title``, ``source`` (the
log, or the logs, the page is about), and optionally ``subtitle`` and ``sections`` (a
sequence of :class:`Section`, rendered in order by the base template's default content).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

import jinja2

from sttlog.atomic import write_text

#: The shell every page template extends.
BASE_TEMPLATE = "base.html.j2"


@dataclass(frozen=True)
class Section:
    """One report section: ``id`` (HTML anchor), ``title`` and its ``html`` fragment."""

    id: str
    title: str
    html: str


class _Bytecode(jinja2.FileSystemBytecodeCache):
    """jinja2's compiled templates kept beside the templates (``templates/__pycache__``,
    as Python keeps its bytecode): compiling the five templates from source took 0.09 s of
    every new process's first report. Keyed by each template's source (an edited template
    is compiled anew) and written atomically by jinja2; where the folder cannot be written
    (a read-only install), templates are compiled each time, as without it."""

    def dump_bytecode(self, bucket: jinja2.bccache.Bucket) -> None:
        try:
            super().dump_bytecode(bucket)
        except OSError:
            pass

    def load_bytecode(self, bucket: jinja2.bccache.Bucket) -> None:
        try:
            super().load_bytecode(bucket)
        except Exception:  # unreadable, cut short, of another Python: compiled anew
            bucket.reset()


def _bytecode_cache() -> jinja2.BytecodeCache | None:
    folder = Path(str(resources.files("sttlog.report").joinpath("templates"))) / "__pycache__"
    try:
        folder.mkdir(exist_ok=True)
    except OSError:
        return None
    return _Bytecode(str(folder), "jinja2-%s.cache")


@lru_cache(maxsize=1)
def environment() -> jinja2.Environment:
    """The jinja2 environment of the report templates (autoescaping, strict undefined)."""
    return jinja2.Environment(
        loader=jinja2.PackageLoader("sttlog.report", "templates"),
        bytecode_cache=_bytecode_cache(),
        autoescape=jinja2.select_autoescape(["html", "j2"]),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
    )


def report_css() -> str:
    """The one stylesheet of every report (CSS text)."""
    return resources.files("sttlog.report").joinpath("templates/report.css").read_text()


def macros() -> Any:
    """The shared macros (``sections.html.j2``) as a module: ``macros().kv(rows)`` etc."""
    return environment().get_template("sections.html.j2").module


def render_page(template: str, context: Mapping[str, Any]) -> str:
    """Render one whole page.

    Parameters
    ----------
    template : str
        Template name under ``sttlog/report/templates/``; it extends ``base.html.j2``.
    context : mapping
        ``title`` and ``source`` (required), ``subtitle``, ``sections`` and whatever the
        page template itself uses. ``css`` and ``version`` are filled in.

    Returns
    -------
    str
        The HTML text, ending in a newline.
    """
    import sttlog

    full = {"subtitle": "", "sections": (), "css": report_css(),
            "version": sttlog.__version__, **context}
    return environment().get_template(template).render(full).rstrip("\n") + "\n"


def write_page(path: str | os.PathLike[str], template: str,
               context: Mapping[str, Any]) -> Path:
    """Render ``template`` with ``context`` (see :func:`render_page`) and write it to
    ``path`` atomically (temporary file + os.replace); return the path."""
    return write_text(path, render_page(template, context))
