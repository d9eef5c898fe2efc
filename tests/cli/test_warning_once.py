"""A damaged log's warning is printed once, on one line, without terminal colours (the
Rust MCAP reader's own WARN log is left out by the command line)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from sttlog.sim import SimConfig, simulate, write_mcap

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_a_cut_short_mcap_warns_once_on_one_line(tmp_path):
    full = write_mcap(simulate(SimConfig(seed=5, duration=40.0)), tmp_path / "full.mcap")
    cut = tmp_path / "cut.mcap"
    data = full.read_bytes()
    cut.write_bytes(data[: len(data) * 9 // 10])  # no summary, no end magic: the Rust reader
    env = {k: v for k, v in os.environ.items() if k != "RUST_LOG"}
    env["PYTHONPATH"] = str(ROOT)
    res = subprocess.run([sys.executable, "-m", "sttlog.cli", "identify", str(cut), "--out",
                          str(tmp_path / "out")], capture_output=True, text=True, env=env,
                         timeout=600, check=False)
    assert res.returncode == 0, res.stderr
    lines = res.stderr.splitlines()
    assert "\x1b" not in res.stderr  # no terminal colours
    cut_lines = [ln for ln in lines if "cut short" in ln or "truncated" in ln]
    assert len(cut_lines) == 1, lines
    assert cut_lines[0].startswith("sttlog: warning: cut.mcap was cut short")
    assert "cut short" not in res.stdout  # the summary does not repeat it
    assert all(ln.startswith("sttlog: warning: ") for ln in lines), lines
