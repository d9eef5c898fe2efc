"""`sttlog --help` loads no numerical library: the commands import theirs when they run.

Checked in a fresh interpreter (the test process has them all loaded); this is about what
gets imported, not about time (benchmarks/startup.py measures time).
"""

from __future__ import annotations

import json

from tests.fresh import run_fresh

HEAVY = ("numpy", "pandas", "numba", "rerun", "dask", "distributed", "matplotlib", "scipy",
         "statsmodels", "pyarrow")

PROBE = """
import json, sys
import sttlog.cli
loaded = {"import": sorted(m for m in HEAVY if m in sys.modules)}
from sttlog.cli import app
for args in HELPS:
    try:
        app(args, prog_name="sttlog", standalone_mode=False)
    except SystemExit:
        pass
loaded["help"] = sorted(m for m in HEAVY if m in sys.modules)
print(json.dumps(loaded))
"""

HELPS = [["--help"], *([c, "--help"] for c in ("analyze", "identify", "fleet", "info",
                                                "simulate", "plan", "plan-batch", "plan-mission",
                                                "bench")),
         ["bench", "ingest", "--help"], ["bench", "analyze", "--help"],
         ["bench", "startup", "--help"], ["bench", "mission", "--help"]]


def _probe() -> dict[str, list[str]]:
    proc = run_fresh(f"HEAVY = {HEAVY!r}\nHELPS = {HELPS!r}\n{PROBE}", timeout=120)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_importing_sttlog_cli_and_every_help_load_no_numerical_library():
    loaded = _probe()
    assert loaded["import"] == [], f"`import sttlog.cli` loads {loaded['import']}"
    assert loaded["help"] == [], f"`sttlog ... --help` loads {loaded['help']}"


def test_the_probe_sees_a_heavy_import():
    code = "import sys, sttlog.cli, sttlog.planning.plan; print('numpy' in sys.modules)"
    proc = run_fresh(code, timeout=120)
    assert proc.stdout.strip() == "True", proc.stderr


#: Modules an analysis must not load: each costs start-up of every `sttlog analyze` and is
#: not needed (the fits and the wind solver are numpy and compiled kernels; chi-square and t
#: come from sttlog/distributions.py; the filters, FFT convolution, running median and the
#: polyline distance are written out). scipy.special alone costs a fifth of a second.
NOT_IN_ANALYSIS = ("statsmodels", "scipy", "formulaic")

ANALYSIS_PROBE = """
import json, sys, tempfile
from sttlog.analysis.outputs import write_outputs
from sttlog.analysis.pipeline import analyze
from sttlog.io import read_flightlog
a = analyze(read_flightlog("sample_logs/demo.mcap"))
with tempfile.TemporaryDirectory() as tmp:
    write_outputs(a, tmp, recording=False)
print(json.dumps(sorted(m for m in NOT_IN_ANALYSIS if m in sys.modules)))
"""


def test_an_analysis_loads_neither_statsmodels_nor_scipy():
    # twice: the first run may compile kernels (a fresh clone), and numba's compiler loads
    # scipy.linalg; the second loads them from the cache, as every later run does
    code = f"NOT_IN_ANALYSIS = {NOT_IN_ANALYSIS!r}\n{ANALYSIS_PROBE}"
    first = run_fresh(code, timeout=600)
    assert first.returncode == 0, first.stderr
    proc = run_fresh(code, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout.strip().splitlines()[-1]) == []


def test_reading_an_indexed_mcap_does_not_load_rerun():
    """The Rust reader (rerun) is imported only for topics that need it: the shipped
    sample's topics all have a fixed layout. (pyarrow comes with pandas.)"""
    code = ("import json, sys; from sttlog.io import read_flightlog; "
            "read_flightlog('sample_logs/demo.mcap'); "
            "print(json.dumps(sorted(m for m in ('rerun',) if m in sys.modules)))")
    proc = run_fresh(code, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout.strip().splitlines()[-1]) == []
