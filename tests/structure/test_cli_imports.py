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


#: Modules the analysis pipeline must not load: each costs start-up of every `sttlog analyze`
#: and is not needed (the fits are numpy, sttlog/identify/fit.py; chi-square and t
#: quantiles come from scipy.special; the filters and the FFT convolution are written out).
NOT_IN_ANALYSIS = ("statsmodels", "scipy.stats", "scipy.signal", "formulaic")


def test_the_analysis_pipeline_loads_neither_statsmodels_nor_scipy_stats_or_signal():
    code = ("import json, sys; import sttlog.analysis.pipeline, sttlog.identify; "
            f"print(json.dumps(sorted(m for m in {NOT_IN_ANALYSIS!r} if m in sys.modules)))")
    proc = run_fresh(code, timeout=120)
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
