"""The report templates' compiled-code cache (sttlog.report.page._Bytecode): the same
page from source, from the cache, from a damaged cache and without a writable folder."""

from __future__ import annotations

import jinja2

from sttlog.report import page


def _env(cache: jinja2.BytecodeCache | None) -> jinja2.Environment:
    return jinja2.Environment(loader=jinja2.PackageLoader("sttlog.report", "templates"),
                              autoescape=True, undefined=jinja2.StrictUndefined,
                              bytecode_cache=cache, trim_blocks=True, lstrip_blocks=True)


def _render(env: jinja2.Environment) -> str:
    ctx = {"title": "T", "source": "log.mcap", "subtitle": "", "css": "", "version": "0",
           "sections": (page.Section("a", "A", "<p>x</p>"),)}
    return env.get_template(page.BASE_TEMPLATE).render(ctx)


def test_the_cache_gives_the_page_compiled_from_source(tmp_path):
    plain = _render(_env(None))
    assert "<p>x</p>" in plain
    first = _render(_env(page._Bytecode(str(tmp_path), "jinja2-%s.cache")))
    files = sorted(tmp_path.glob("jinja2-*.cache"))
    assert files and all(f.stat().st_size > 100 for f in files)
    again = _render(_env(page._Bytecode(str(tmp_path), "jinja2-%s.cache")))
    assert first == plain and again == plain


def test_a_damaged_cache_is_compiled_anew(tmp_path):
    plain = _render(_env(None))
    _render(_env(page._Bytecode(str(tmp_path), "jinja2-%s.cache")))
    for f in tmp_path.glob("jinja2-*.cache"):
        f.write_bytes(f.read_bytes()[:20])  # cut short
    assert _render(_env(page._Bytecode(str(tmp_path), "jinja2-%s.cache"))) == plain


def test_a_folder_that_cannot_be_written_only_costs_the_compilation(tmp_path):
    blocked = tmp_path / "a_file"
    blocked.write_text("not a folder")
    cache = page._Bytecode(str(blocked / "cache"), "jinja2-%s.cache")
    assert _render(_env(cache)) == _render(_env(None))
