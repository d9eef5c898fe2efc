"""Small folders: no package of sttlog/ holds more than 12 modules besides __init__.py."""

from __future__ import annotations

from pathlib import Path

MAX_MODULES = 12
SRC = Path(__file__).resolve().parents[2] / "sttlog"


def test_no_folder_of_sttlog_holds_more_than_12_modules():
    folders = [SRC, *(p.parent for p in SRC.rglob("__init__.py"))]
    counts = {str(d.relative_to(SRC.parent)): len([f for f in d.glob("*.py")
                                                   if f.name != "__init__.py"])
              for d in set(folders)}
    assert "sttlog/io/mcap" in counts and counts["sttlog"] >= 5
    too_big = {d: n for d, n in counts.items() if n > MAX_MODULES}
    assert not too_big, f"folders over {MAX_MODULES} modules: {too_big}"


def test_every_folder_with_modules_is_a_package():
    loose = [str(d.relative_to(SRC.parent)) for d in {f.parent for f in SRC.rglob("*.py")}
             if not (d / "__init__.py").exists()]
    assert not loose, f"folders with modules but no __init__.py: {loose}"
