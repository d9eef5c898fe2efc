"""The import graph of sttlog/ and pipelines/ has no cycle."""

from __future__ import annotations

from .import_graph import find_cycle, import_graph


def test_the_import_graph_of_sttlog_and_pipelines_is_acyclic():
    graph = import_graph()
    cycle = find_cycle(graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_the_graph_sees_function_level_and_type_checking_imports():
    graph = import_graph()
    # sttlog/cli/fleet.py imports pipelines.fleet inside fleet_command only
    assert "pipelines.fleet" in graph["sttlog.cli.fleet"]
    # ... and FleetRow under `if TYPE_CHECKING:`
    assert "pipelines.fleet_row" in graph["sttlog.cli.fleet"]
    # `from sttlog.cli import analyze as _analyze` names the module, not the package
    assert "sttlog.cli.analyze" in graph["sttlog.cli"]
    assert len(graph) > 80  # every module of both packages was read


def test_a_planted_cycle_through_relative_and_function_imports_is_found(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from .sub import b\n")
    (pkg / "sub" / "b.py").write_text("def f():\n    from ..c import g\n    return g\n")
    (pkg / "c.py").write_text("import pkg.a\ng = 1\n")
    (pkg / "d.py").write_text("from pkg import c\n")
    graph = import_graph(tmp_path, ("pkg",))
    assert graph["pkg.a"] == {"pkg.sub.b"}
    assert graph["pkg.sub.b"] == {"pkg.c"}
    assert graph["pkg.d"] == {"pkg.c"}
    assert find_cycle(graph) == ["pkg.a", "pkg.sub.b", "pkg.c", "pkg.a"]
    (pkg / "c.py").write_text("g = 1\n")
    assert find_cycle(import_graph(tmp_path, ("pkg",))) is None
