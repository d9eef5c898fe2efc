"""Library messages name settings, not command-line flags (the CLI adds its flags).

Every string literal of ``sttlog/`` outside the command line (``sttlog/cli``), the
benchmarks (``sttlog/bench``, which are commands themselves) and the simulator's
provenance strings (``sttlog/sim``) is read with ``ast``; docstrings are left out. A
``--flag`` in one is a message that only fits one command line: name the setting instead
and pass ``setting=`` to the error (sttlog.errors), which the CLI turns into its flag.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

SRC = Path(__file__).resolve().parents[2] / "sttlog"
EXEMPT = ("cli", "bench", "sim")
FLAG = re.compile(r"(?<![\w-])--[a-z][a-z-]+")


def _docstrings(tree: ast.AST) -> set[int]:
    out: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                out.add(id(body[0].value))
    return out


def flags_in_library_strings() -> list[str]:
    found: list[str] = []
    for path in sorted(SRC.rglob("*.py")):
        rel = path.relative_to(SRC)
        if rel.parts[0] in EXEMPT:
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        docs = _docstrings(tree)
        for node in ast.walk(tree):
            if (isinstance(node, ast.Constant) and isinstance(node.value, str)
                    and id(node) not in docs):
                for m in FLAG.findall(node.value):
                    found.append(f"sttlog/{rel}:{node.lineno}: {m}")
    return found


def test_the_scan_finds_a_flag():
    # the pattern itself: a flag in a message is found, a dash in prose or a range is not
    assert FLAG.findall("give V with --airspeed") == ["--airspeed"]
    assert FLAG.findall("x -- y, 1--2, a-b, [topics] wind") == []


def test_library_messages_name_no_flags():
    found = flags_in_library_strings()
    assert not found, "library strings that name CLI flags:\n" + "\n".join(found)
