"""A fresh Python interpreter, for the tests that check what a new process imports or loads
(the test process has every library loaded already)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run_fresh(code: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    """Run ``python -c code`` in the source tree, with this checkout first on PYTHONPATH;
    output captured as text, the exit status not checked."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get(
        "PYTHONPATH", "")])}
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=env, cwd=ROOT, timeout=timeout, check=False)
