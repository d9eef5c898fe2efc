"""sttlog.jit: the compiled kernels load from numba's cache without numba's full CPU
target (so without scipy.linalg) and give the same plans as after a full load.

Checked in a fresh interpreter (the test process has numba's target loaded already); this
is about what gets imported and computed, not about time (`sttlog bench mission`).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from sttlog import jit
from sttlog.planning import fast
from tests.fresh import run_fresh

CASES = [[0.0, 0.0, 0.0, 100.0, 0.0, 0.0, 1.0, 0.0],
         [0.0, 0.0, 0.3, 40.0, -25.0, 2.5, -3.0, 2.0],  # short: CCC words compete
         [10.0, 5.0, -2.0, 900.0, 400.0, 1.0, 6.0, -4.0]]

PROBE = """
import json, sys
import numpy as np
from sttlog import jit
from sttlog.planning import fast
out = fast.solve_batch(np.array(CASES), 18.0, 0.42, -0.28)
print(json.dumps({"out": out.tolist(), "light": jit.light_loaded(fast._solve_batch),
                  "hits": sum(fast._solve_batch.stats.cache_hits.values()),
                  "loaded": sorted(m for m in ("scipy.linalg", "numba.np.arrayobj",
                                               "numba.np.linalg") if m in sys.modules)}))
"""


# whether the kernels were compiled when fast.py was imported (jit.compiled() tells what a
# later import would do: a test of `sttlog plan` switches it to plain Python in process)
COMPILED = hasattr(fast._solve_batch, "py_func")


@pytest.mark.skipif(not COMPILED, reason="the kernels run as plain Python "
                    "(STTLOG_NO_JIT): nothing is loaded from numba's cache")
def test_a_fresh_process_loads_the_cached_kernel_without_numba_s_target_or_scipy():
    here = fast.solve_batch(np.array(CASES), 18.0, 0.42, -0.28)  # compiles and saves if cold
    assert (here[:, 0] >= 0).all()
    proc = run_fresh(f"CASES = {CASES!r}\n{PROBE}")
    assert proc.returncode == 0, proc.stderr
    got = json.loads(proc.stdout.strip().splitlines()[-1])
    assert got["light"] and got["hits"] == 1  # loaded from the cache the light way
    assert got["loaded"] == []  # no target refresh: no BLAS probe, no array registry
    assert np.array_equal(np.array(got["out"]), here)  # bit for bit the same plans


def test_only_cached_kernels_get_the_light_cache():
    if not COMPILED:
        assert not jit.light_loaded(fast._solve)  # plain Python functions have no cache
        return
    assert jit.light_loaded(fast._solve) and jit.light_loaded(fast._solve_batch)
    from numba import njit

    plain = jit._light_cache(njit(lambda x: x + 1))  # no cache=True: nothing to change
    assert not jit.light_loaded(plain) and plain(1) == 2


def test_available_workers_honours_numba_num_threads(monkeypatch):
    """A fleet worker (NUMBA_NUM_THREADS=1) runs the Monte Carlo in one thread."""
    from sttlog.jit import available_workers

    monkeypatch.delenv("NUMBA_NUM_THREADS", raising=False)
    cores = available_workers()
    assert cores >= 1
    monkeypatch.setenv("NUMBA_NUM_THREADS", "1")
    assert available_workers() == 1
    monkeypatch.setenv("NUMBA_NUM_THREADS", "not a number")
    assert available_workers() == cores


def _tree(root, kernel: str, other: str) -> None:
    (root / "pkg").mkdir(parents=True, exist_ok=True)
    (root / "pkg" / "kern.py").write_text(kernel)
    (root / "pkg" / "other.py").write_text(other)


def test_the_sources_digest_follows_the_kernel_modules_only(tmp_path):
    kernel = "@njit(cache=True)\ndef f(x):\n    return x + 1\n"
    _tree(tmp_path / "a", kernel, "A = 1\n")
    _tree(tmp_path / "b", kernel, "A = 2\n")  # another module changed: same digest
    _tree(tmp_path / "c", kernel.replace("x + 1", "x + 2"), "A = 1\n")  # a kernel changed
    a, b, c = (jit.sources_digest(tmp_path / n) for n in "abc")
    assert a == b and a != c and len(a) == 64


@pytest.mark.skipif(not COMPILED, reason="the kernels run as plain Python "
                    "(STTLOG_NO_JIT=1): there is no numba cache")
def test_a_kernels_cache_key_holds_the_sources_digest():
    from sttlog.angles import wrap_pi_scalar

    wrap_pi_scalar(4.0)
    sig = wrap_pi_scalar.signatures[0]
    key = wrap_pi_scalar._cache._index_key(sig, wrap_pi_scalar.targetctx.codegen())
    assert key[-1] == jit.kernel_sources_digest()
    assert jit.kernel_sources_digest() == jit.sources_digest(
        __import__("pathlib").Path(jit.__file__).resolve().parent)
